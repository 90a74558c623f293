"""The impedance of one closed-loop run: the values of the spec's run-time gains and commands
{c}, checked, and the target model's M and forces F_K(e) + F_B(de) (eq. 11) at them, with
their Jacobians (the local stiffness and damping). Base frame, SI units; e = X0 ⊖ X and
de = V0 − V in the task's coordinates, as the laws define them (docs/conventions.md)."""

import casadi as cs
import numpy as np

from ..spec import matrix
from ..spec.commands import command_vector
from ..spec.description import Nonlinear
from ..errors import ImpgenError
from .fast import Fast

__all__ = ["Target", "impedance"]


class Target:
    """The target model's impedance at this run's commands: ``M`` (m×m); ``force(e, de)``
    = F_K(e) + F_B(de) (m,); ``stiffness(e)`` = ∂F_K/∂e and ``damping(de)`` = ∂F_B/∂de
    (m×m); ``energy(e, vt)`` = H = ½·ṽᵀ·M·ṽ + P(e) (J), None where K is a force form
    (no potential). Each takes the commands ``c`` (k,) to evaluate at, default the run's
    ``c``. A linear spec keeps its matrices ``K`` and ``B`` and computes K·e + B·de as
    before; a nonlinear one evaluates :class:`impgen.law.forces.Forces`, the laws' own
    expressions, through one CasADi Function built here."""

    def __init__(self, spec, M, B, K, c):
        self.M, self.B, self.K, self.c = M, B, K, np.asarray(c, dtype=float)
        self.linear = not any(isinstance(v, Nonlinear) for v in (B, K))
        self.has_potential = not (isinstance(K, Nonlinear) and K.kind == "force")
        if self.linear:
            return
        from ..law.forces import Forces

        m = spec.m
        sym = {"c": cs.SX.sym("c", len(spec.commands))}
        for key, value in (("B", B), ("K", K)):
            if key in spec.impedance.runtime:
                sym[key] = cs.DM(value)
        forces = Forces(spec, sym)
        e, de = cs.SX.sym("e", m), cs.SX.sym("de", m)
        FK, FB = forces.force("K", e), forces.force("B", de)
        P = (forces.potential(e, sym["c"], sym.get("K")) if self.has_potential
             else cs.SX(0.0))
        fn = cs.Function("target_forces", [e, de, sym["c"]],
                         [FK + FB, cs.jacobian(FK, e), cs.jacobian(FB, de), FK, P])
        self._fn, self.m = Fast(fn), m

    def _c(self, c):
        return self.c if c is None else c

    def force(self, e, de, c=None):
        """F_K(e) + F_B(de) (m,), N or N·m."""
        if self.linear:
            return self.K @ e + self.B @ de
        return self._fn(e, de, self._c(c))[0]

    def spring(self, e, c=None):
        """F_K(e) (m,), N or N·m: the spring's force alone."""
        if self.linear:
            return self.K @ e
        return self._fn(e, np.zeros(self.m), self._c(c))[3]

    def stiffness(self, e, c=None):
        """∂F_K/∂e at e (m×m): K for a linear spec."""
        if self.linear:
            return self.K
        return self._fn(e, np.zeros(self.m), self._c(c))[1].reshape(self.m, self.m, order="F")

    def damping(self, de, c=None):
        """∂F_B/∂de at de (m×m): B for a linear spec."""
        if self.linear:
            return self.B
        return self._fn(np.zeros(self.m), de, self._c(c))[2].reshape(self.m, self.m, order="F")

    def energy(self, e, vt, c=None):
        """H = ½·ṽᵀ·M·ṽ + P(e; c) (J) at the task error e and velocity error ṽ = V − V0 (the
        stateful step's storage, docs/conventions.md); None without a potential."""
        if not self.has_potential:
            return None
        kinetic = 0.5 * vt @ self.M @ vt
        if self.linear:
            return kinetic + 0.5 * e @ self.K @ e
        return kinetic + float(self._fn(e, np.zeros(self.m), self._c(c))[4][0])


def _gain(key, value, m):
    """A run-time gain as m×m (:func:`impgen.spec.matrix.square`): M symmetric positive
    definite, B and K positive semidefinite."""
    rule = matrix.DEFINITE if key == "M" else matrix.SEMIDEFINITE
    return matrix.square(value, m, rule, lambda message: ImpgenError(f"gain {key}: {message}"))


def impedance(spec, gains=None, commands=None):
    """(inputs, target) of a run: ``inputs`` the C's fixed inputs besides the state (the
    run-time gains M, B, K as m×m, and ``c``, the commands, when the spec declares any);
    ``target`` a :class:`Target`, or None when the spec gives no M."""
    m = spec.m
    gains = dict(gains or {})
    for key in gains:
        if key not in spec.impedance.runtime:
            raise ImpgenError(f"gain {key} is compiled into the controller; only run-time "
                              f"gains ({', '.join(spec.impedance.runtime) or 'none'}) can be set")
    missing = [key for key in spec.impedance.runtime if key not in gains]
    if missing:
        several = len(missing) > 1
        what = " and ".join(missing) + (" run-time inputs" if several else " a run-time input")
        raise ImpgenError(f"the spec declares {what}: "
                          f"give {'their values' if several else 'its value'} ("
                          + " ".join(f"--gain {k}=..." for k in missing) + ", or simulate(..., "
                          f"gains={{{', '.join(repr(k) + ': ...' for k in missing)}}}))")
    inputs = {key: _gain(key, gains[key], m) for key in spec.impedance.runtime}
    c = command_vector(spec, commands)
    mats = {k: inputs.get(k, getattr(spec.impedance, k)) for k in ("M", "B", "K")}
    if spec.commands:
        inputs["c"] = c
    if mats["M"] is None:
        return inputs, None
    mats = {k: v if isinstance(v, Nonlinear) else np.asarray(v, dtype=float)
            for k, v in mats.items()}
    return inputs, Target(spec, mats["M"], mats["B"], mats["K"], c)
