"""The safe hold S(q) − D·qd as the docs define it, from quantities computed outside
impgen.law: D by the documented default rule on reference.mass_matrix, S passed in (the
reference's gravity torque or Pinocchio's)."""

import numpy as np

from impgen.spec import sampling
from impgen.verify import reference as ref

# The tests compare holds with cases.close (1e-9 relative, floored at 1 N·m): the rounding
# of S(q) and D·qd only, each a short sum of products of O(1) terms.


def default_damping(spec, model):
    """D (n,): 10/s · I_jj(q_nom), three significant digits, q_nom the middle of each
    joint's range (sampling.middle, its rule tested in test_sampling), as docs/spec.md
    states it."""
    q_nom = sampling.middle(spec)
    diag = np.diag(ref.mass_matrix(model, q_nom))
    return np.array([float(f"{10.0 * d:.3g}") for d in diag])


def damping(spec, model):
    """The spec's hold_damping, else the default."""
    if spec.hold_damping is not None:
        return np.array(spec.hold_damping, dtype=float)
    return default_damping(spec, model)


def expected(law, gravity_compensation, D, S, qd):
    """The hold of ``law`` given S(q) (n,), D (n,) and qd (n,; ignored by stiffness, which
    has no qd input): S where the law compensates gravity, minus D·qd where it reads qd."""
    gravity = law != "damping" and gravity_compensation
    tau = np.array(S, dtype=float) if gravity else np.zeros(len(S))
    if law != "stiffness":
        tau = tau - np.asarray(D, dtype=float) * np.asarray(qd, dtype=float)
    return tau


def clipped(tau, limits):
    """``tau`` (n,) with each entry moved into [-limit_i, limit_i] (``limits`` n numbers,
    or None: unchanged), as the torque limits of docs/spec.md clip every returned torque."""
    tau = np.array(tau, dtype=float)
    if limits is None:
        return tau
    return np.minimum(np.maximum(tau, -np.asarray(limits)), np.asarray(limits))


def of_spec(law, spec, model, S, qd):
    """:func:`expected` with the spec's gravity compensation and hold damping, clipped to
    its torque limits."""
    return clipped(expected(law, spec.gravity_compensation, damping(spec, model), S, qd),
                   spec.torque_limits)


def reference_hold(law, spec, model, q, qd):
    """The hold with S from impgen.verify.reference (an independent gravity torque)."""
    return of_spec(law, spec, model, ref.gravity_torque(model, q), qd)
