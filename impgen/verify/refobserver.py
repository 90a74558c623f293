"""Independent implementation of the stateful step's momentum observer (numpy, float64),
for the tests: the update docs/conventions.md ("The momentum observer") states, on the
reference's own dynamics.

It imports nothing of impgen but :mod:`impgen.verify.reference`, and takes its quantities
from there by that module's algorithms: p = I(q)·qd with I summed link by link, Cᵀ·qd from
the Christoffel-symbol Coriolis matrix (transposed), S and V; the wrench by numpy's
least squares (an SVD) where the law's measure of J says regular. Its state is a dict of
named arrays, compared with the C's fields by name.
"""

import numpy as np

from . import reference

__all__ = ["RefObserver", "FIELDS"]

FIELDS = ("observer_valid", "observer_p", "observer_beta", "observer_r", "observer_f")


def _regular(jac, threshold):
    """The laws' test of J: Hadamard ratio |det J| / Π_j ‖J_j‖ (square), else
    min |R_ii| / max |R_ii| of the QR of Jᵀ, at least ``threshold``; J = 0 is singular."""
    if not np.any(jac):
        return False
    if jac.shape[0] == jac.shape[1]:
        det = abs(np.linalg.det(jac))
        return det > 0 and det >= threshold * np.prod(np.linalg.norm(jac, axis=0))
    diag = np.abs(np.diag(np.linalg.qr(jac.T, mode="r")))
    return diag.min() >= threshold * diag.max()


class RefObserver:
    """The observer of an arm ``model`` with gain K_O (n numbers, 1/s): ``gravity``
    whether the law's torque holds S(q) (gravity_compensation; else the robot adds it),
    ``threshold`` the spec's singular_threshold."""

    def __init__(self, model, gain, gravity=True, threshold=1e-4):
        self.model, self.gain = model, np.asarray(gain, dtype=float)
        self.gravity, self.threshold = gravity, threshold

    def start(self):
        """The fields step_init sets: all zero (no last step to integrate from)."""
        n, m = self.model.n, self.model.m
        return {"observer_valid": np.zeros(1), "observer_p": np.zeros(n),
                "observer_beta": np.zeros(n), "observer_r": np.zeros(n),
                "observer_f": np.zeros(m)}

    def terms(self, q, qd):
        """(p, beta): I(q)·qd and Cᵀ(q, qd)·qd − S(q) − V(qd) (S left out where the robot
        adds it)."""
        md = self.model
        p = reference.mass_matrix(md, q) @ qd
        beta = reference.coriolis_matrix(md, q, qd).T @ qd - reference.friction(md, qd)
        if self.gravity:
            beta = beta - reference.gravity_torque(md, q)
        return p, beta

    def wrench(self, q, r):
        """f_ext: least squares of J(q)ᵀ·f = r, base frame; 0 where J is singular."""
        jac = reference.jacobian(self.model, q)
        if not _regular(jac, self.threshold):
            return np.zeros(self.model.m)
        return np.linalg.lstsq(jac.T, r, rcond=None)[0]

    def update(self, state, dt, q, qd):
        """The fields after one good step at (q, qd), ``dt`` s after the last, from
        ``state`` (its tau the torque held over the tick)."""
        p, beta = self.terms(q, qd)
        r = state["observer_r"]
        if state["observer_valid"][0] == 1:
            w = (p - state["observer_p"]) / dt - state["tau"] - 0.5 * (state["observer_beta"]
                                                                       + beta)
            r = r - np.expm1(-self.gain * dt) * (w - r)
        return {"observer_valid": np.ones(1), "observer_p": p, "observer_beta": beta,
                "observer_r": r, "observer_f": self.wrench(q, r)}
