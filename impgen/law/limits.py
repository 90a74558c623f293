"""The joint-limit potential (docs/conventions.md, "Joint-limit potential"): every law's
torque gets −∂U/∂q, U(q) = Σ_i U_i(d_i) with d_i the depth of q_i into the margin next to
either of its limits (rad or m):

    U_i = gain·margin²/6 · s³/(1 − s)²,  s = d/margin,  for 0 <= s <= 1 − DELTA,

zero outside the margin (d = 0), C² at its inner edge (U, U', U'' are 0 there) and a
barrier that grows without bound towards the limit; from s = 1 − DELTA on it is continued
by its second-order Taylor polynomial (U stays C², its torque finite and linear in q past
the limit). With ``null_space_only`` (redundant arms) the torque is projected into the
null space of J by the posture impedance's projector, 1 − Jᵀ·Λ·J·Y.

The torque is exactly +0 where no joint is in its margin, so that a law's torque is then
the law without the potential bit for bit (tau − (+0) is tau, signed zeros included).
"""

from dataclasses import dataclass

import casadi as cs

from ..arm import dynamics
from ..arm.linalg import householder, ldl, ldl_solve, qr_regular, tree_sum

__all__ = ["DELTA", "Side", "sides", "gradient", "added", "notes"]

DELTA = 0.01  # the barrier holds up to depth (1 − DELTA)·margin, its Taylor polynomial beyond


@dataclass(frozen=True)
class Side:
    """The constants of one joint's U_i (rad or m; N·m or N; N·m/rad or N/m): the middle
    ``mid`` of its range, the half-width ``half`` of the part outside the margins, 1/margin
    ``scale``, the depth ``reach`` = (1 − DELTA)·margin where the continuation starts, the
    barrier's factor ``c`` = gain/6, its slope ``torque`` and curvature ``stiffness`` at
    ``reach``, and ``at_limit``, |∂U_i/∂q_i| at the limit."""

    mid: float
    half: float
    scale: float
    reach: float
    c: float
    torque: float
    stiffness: float
    at_limit: float


def sides(potential):
    """The :class:`Side` of each joint of ``potential`` (a JointLimitPotential), computed
    with plain float arithmetic (the same bits on every machine)."""
    out = []
    for lo, hi, margin, gain in zip(potential.lower, potential.upper, potential.margin,
                                    potential.gain):
        s = 1.0 - DELTA
        torque = gain * margin / 6.0 * s * s * (3.0 - s) / (DELTA * DELTA * DELTA)
        stiffness = gain * s / (DELTA * DELTA * DELTA * DELTA)
        out.append(Side(0.5 * lo + 0.5 * hi, (0.5 * hi - 0.5 * lo) - margin, 1.0 / margin,
                        s * margin, gain / 6.0, torque, stiffness,
                        torque + stiffness * DELTA * margin))
    return tuple(out)


def gradient(potential, q):
    """∂U/∂q (n×1 SX, N·m or N per joint) at the joint positions ``q`` (n×1 SX); +0 for a
    joint outside its margins.

    Per joint, x = w − clamp(w, −half, half) (w = q − mid) is the signed depth (+0
    outside the margins), x_c its clamp to ±reach and s = |x_c|/margin:
    ∂U/∂q = c·x_c·s·(3 − s)/(1 − s)³ + stiffness·(x − x_c).
    """
    rows = []
    for i, side in enumerate(sides(potential)):
        w = q[i] - side.mid
        x = w - cs.fmax(cs.fmin(w, side.half), -side.half)
        xc = cs.fmax(cs.fmin(x, side.reach), -side.reach)
        s = cs.fabs(xc) * side.scale
        t = 1 - s
        rows.append(side.c * (xc * s) * (3 - s) / (t * t * t) + side.stiffness * (x - xc))
    return cs.vertcat(*rows)


def added(s, tau):
    """``tau`` (n×1 SX) of a law on the setting ``s`` with the potential's torque: tau −
    ∂U/∂q, or tau − P·∂U/∂q with ``null_space_only``; ``tau`` itself without the key."""
    potential = s.spec.joint_limit_potential
    if potential is None:
        return tau
    grad = gradient(potential, s.sym["q"])
    if potential.null_space_only:
        grad = _null_space(s, grad)
    return tau - grad


def _null_space(s, grad):
    """P·grad (n×1 SX), P = 1 − Jᵀ·Λ·J·Y the projector of the posture impedance
    (Y = I⁻¹, Λ = (J·Y·Jᵀ)⁻¹; impgen.law.impedance), in its null-space form: with N an
    orthonormal basis of J's null space (the last n − m columns of Q in Jᵀ = Q·R),
    P·grad = I·N·(Nᵀ·I·N)⁻¹·Nᵀ·grad, which adds no end-point acceleration (J·Y·P = 0).
    Zero where J is singular (the impedance law's measure min|R_ii|/max|R_ii| below the
    threshold, where it drops its posture torque too) and, exactly +0, where no joint is in
    its margin."""
    n = s.model.n
    reflectors, diag, _ = householder(s.arm.J_frame.T)
    N, IN, G = dynamics.null_space_inertia(s.arm, reflectors, s.model.m)
    r = len(N)
    z = ldl_solve(ldl(G), cs.vertcat(*[tree_sum(N[k][t] * grad[t] for t in range(n))
                                      for k in range(r)]))
    projected = cs.vertcat(*[tree_sum(IN[k][t] * z[k] for k in range(r)) for t in range(n)])
    keep = qr_regular(diag, s.spec.singular_threshold)
    inside = grad[0] != 0
    for i in range(1, n):
        inside = cs.logic_or(inside, grad[i] != 0)
    return cs.if_else(cs.logic_and(keep, inside), projected, cs.SX.zeros(n, 1))


def notes(spec):
    """The header's sentence on the potential's torque in a law (none without the key)."""
    potential = spec.joint_limit_potential
    if potential is None:
        return []
    if not potential.null_space_only:
        return ["Joint-limit potential: tau gets -dU/dq (U: see Compiled in; the safe hold "
                "does not); where no joint is within its margin of a limit, tau is the law "
                "without it, bit for bit."]
    return ["Joint-limit potential, null space only: tau gets P.(-dU/dq) (U: see Compiled "
            "in), P = 1 - J'.L.J.Y the posture impedance's projector (Y = I^-1, L = "
            "(J.Y.J')^-1), which adds no end-point acceleration; not in the safe hold, and "
            "none where J is singular (min|R_ii|/max|R_ii| of J' = Q.R below "
            f"{spec.singular_threshold:g}); where no joint is within its margin of a limit, "
            "tau is the law without it, bit for bit."]
