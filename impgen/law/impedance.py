"""Eq. (15): the full second-order impedance with inertia shaping and force feedback,
for square arms (J solved in C by the LU kernel) and redundant ones (the dynamically
consistent inverse, three equivalent forms of which the cheapest is generated)."""

import casadi as cs

from ..arm import dynamics
from .. import exact
from ..spec.description import Nonlinear
from ..contracts import Status, builds
from ..arm.kinematics import task_rows
from ..arm.linalg import (cheapest, householder, householder_q, ldl, ldl_solve, qr_regular,
                          tree_sum)
from .choice import inertia
from . import limits
from .function import Hold, Kernel, Solve, hold_note

__all__ = ["impedance", "torque"]


@builds("impedance")
def impedance(s):
    tau, status, kernel = torque(s)
    hold = Hold(s.D, s.spec.gravity_compensation)
    return s.law("impedance", tau, status, (s.comp + s.brake, hold), kernel,
                 notes=[*_gravity(s.spec), hold_note(hold), *_notes(s.spec),
                        *limits.notes(s.spec), *s.gain_notes("KB")])


def _gravity(spec):
    """Said only when the law leaves gravity out (a spec that compensates it, as every
    spec did before gravity_compensation applied here, keeps its header)."""
    if spec.gravity_compensation:
        return []
    return ["Gravity compensation S(q) is not added (gravity_compensation: false): the "
            "robot's own controller adds it."]


def _notes(spec):
    """The header's account of what the law computes."""
    linear = not any(isinstance(getattr(spec.impedance, k), Nonlinear) for k in "KB")
    notes = [
        "Commands a* = M^-1.(" + ("K.e + B.(V0 - V)" if linear else "F_K(e) + F_B(V0 - V)")
        + " + F_int) and returns the torque under",
        "which the plant I.qdd + C + V + S = T + J'.F_int obeys J.qdd + Jdot.qd = a*.",
    ]
    if spec.m < spec.n:
        notes += [
            "Redundant arm: tau = J'.L.(a* - G - J.Y.tau0) + C + V + S - J'.F_int + tau0,",
            "with Y = I^-1, L = (J.Y.J')^-1 (dynamically consistent inverse) and the",
            "posture torque tau0 = Kn.(q_rest - q) - Bn.qd, which adds no end-point",
            "acceleration." if spec.null_space else
            "acceleration (tau0 = 0: no null_space in the spec).",
        ]
    notes.append(f"Singular below {spec.singular_threshold:g}: "
                 + ("the Hadamard ratio |det J| / prod_j ||J_j|| (J solved by LU with "
                    "partial pivoting)." if spec.m == spec.n else
                    "min|R_ii|/max|R_ii| of J' = Q.R (unpivoted Householder)."))
    return notes


def torque(s):
    """Eq. (15) torque, status (0 or 4) and kernel (a :class:`Solve` or None), the task
    Jacobian in ``s.arm``'s frame, on the setting's symbols (the stateful step substitutes
    the parameters it applies for c, M, B, K)."""
    spec, model, arm, sym = s.spec, s.model, s.arm, s.sym
    qd = sym["qd"]
    gc = spec.gravity_compensation  # false: the robot's own firmware adds S(q)
    J = arm.J_frame
    G = task_rows(model.task, arm.tool_acceleration(qd, in_frame=True))
    spring_damper = s.FK + s.FB  # F_K(e) + F_B(de), base frame
    a_star = _commanded_acceleration(s, spring_damper + sym["f_int"])
    rhs = arm.to_frame(a_star) - G  # J·qdd* = a* − G, in the Jacobian's frame
    fric = dynamics.friction(model, qd)
    kernel = None
    if model.m == model.n:
        # J·qdd* = rhs is solved in C with partial pivoting (see Kernel), which also
        # decides `regular` from the Hadamard ratio of J
        qdd, regular = cs.SX.sym(Kernel.INPUTS[0], model.n), cs.SX.sym(Kernel.INPUTS[1])
        kernel = Solve(qdd, regular, J, rhs, spec.singular_threshold)
        regular = regular > 0.5
    else:
        qr = householder(J.T)
        regular = qr_regular(qr[1], spec.singular_threshold)
    # Where J is singular the same Newton–Euler pass runs with zero commanded acceleration
    # and the eq. (4)+(7) wrench in place of -f_int: tau = C + V + S + Jᵀ(K e + B(V0 − V)).
    wrench = cs.if_else(regular, sym["f_int"], -spring_damper)
    if model.m == model.n:
        tau = dynamics.rnea(arm, qd, qdd, gravity=gc, wrench=wrench) + fric
    else:
        tau = _redundant_torque(s, qr, rhs, regular, wrench, fric)
    tau = limits.added(s, tau)  # the joint-limit potential (SINGULAR's fallback too)
    return tau, cs.if_else(regular, Status.OK, Status.SINGULAR), kernel


def _commanded_acceleration(s, force):
    """a* = M⁻¹·``force`` (m×1 SX, base frame): a run-time M by its LDLᵀ (checked by
    gains_ok, BAD_IMPEDANCE), a compile-time one by its exact inverse."""
    if "M" in s.spec.impedance.runtime:
        return ldl_solve(ldl(s.sym["M"]), force)
    return cs.mtimes(cs.DM(exact.inv(s.spec.impedance.M)), force)


def _redundant_torque(s, qr, rhs, regular, wrench, fric):
    """Eq. (15) for m < n: the cheapest of three forms of the same torque, each with the
    null-space posture torque where the spec has one; ``qr`` the QR of Jᵀ, ``rhs`` =
    a* − G in the Jacobian's frame, ``fric`` the friction V(qd)."""
    spec, arm, sym = s.spec, s.arm, s.sym
    q, qd, n, J = sym["q"], sym["qd"], s.model.n, arm.J_frame
    gc = spec.gravity_compensation
    if spec.null_space is not None:
        ns = spec.null_space
        tau0 = cs.mtimes(cs.DM(ns.K), cs.DM(ns.q_rest) - q) - cs.mtimes(cs.DM(ns.B), qd)
    else:
        tau0 = None
    h = dynamics.rnea(arm, qd, None, gravity=gc, wrench=wrench)
    zero = cs.SX.zeros(n, 1)
    candidates = []
    # The two mobility forms run on the rows of P·J = Q₁ᵀ (P = R⁻ᵀ, Jᵀ = Q₁·R the QR
    # above), so that W does not square J's conditioning (see _mobility_basis):
    # Jᵀ·(J·Y·Jᵀ)⁻¹·r = (P·J)ᵀ·W⁻¹·(P·r), W = P·J·Y·(P·J)ᵀ. The CRBA form has P·J already
    # (for L⁻¹·(P·J)ᵀ); the articulated-body form has not, and takes Jᵀ·(Pᵀ·λ), fewer
    # operations.
    P = _mobility_basis(qr[2])
    PJ, Prhs = cs.mtimes(P, J), _forward_substitution(qr[2], rhs)
    crba, aba = dynamics.mobility_forms(arm, inertia(arm), tau0, rows=P)
    for (W, w0), back in ((crba, lambda lam: cs.mtimes(PJ.T, lam)),
                          (aba, lambda lam: cs.mtimes(J.T, cs.mtimes(P.T, lam)))):
        lam = ldl_solve(ldl(W), Prhs if w0 is None else Prhs - w0)
        task = back(lam) + (0 if tau0 is None else tau0)
        candidates.append(cs.if_else(regular, task, zero) + h + fric)
    qdd = _null_space_qdd(arm, qr, rhs, tau0)
    candidates.append(dynamics.rnea(arm, qd, cs.if_else(regular, qdd, zero), gravity=gc,
                                    wrench=wrench)
                      + fric)
    # the same torque three ways (they share different parts of the law)
    return cheapest(candidates)


def _forward_substitution(R, b):
    """y (m×1 SX) with Rᵀ·y = b, for R (m×m upper triangular, a list of rows), b (m×1)."""
    y = []
    for i in range(len(R)):
        y.append((b[i] - tree_sum([R[s][i] * y[s] for s in range(i)] or [0])) / R[i][i])
    return cs.vertcat(*y)


def _mobility_basis(R):
    """P = R⁻ᵀ (m×m SX, lower triangular, structural zeros above the diagonal) for the
    R of the QR Jᵀ = Q₁·R: the rows of P·J = Q₁ᵀ are an orthonormal basis of J's.

    Why: W = J·Y·Jᵀ (Y = I⁻¹) has a condition number up to κ(J)²·κ(I), and solving with
    it loses that many rounding units; the law accepts a measure down to its threshold
    (1e-4 by default, κ(J) near 1e4), where the torque of the CRBA and articulated-body
    forms was off by up to 7e-7 of |tau|∞ against a 40-digit reference (the null-space
    form, on the QR, by 1e-11). Jᵀ·W⁻¹·r equals Q₁·(Q₁ᵀ·Y·Q₁)⁻¹·R⁻ᵀ·r exactly, with
    κ(Q₁ᵀ·Y·Q₁) ≤ κ(I) and R⁻ᵀ·r a triangular solve: κ(J) enters once, as in the
    null-space form, and all three forms are within 2e-11 there
    (tests/law/test_accuracy.py). It costs P, P·r and P·J or Pᵀ·λ: where a W form is the
    cheapest, 0.3–2.1 % more instructions for the law on position chains and 1.1–6.6 %
    on pose chains of up to 24 joints (docs/benchmarks.md); always taking the null-space
    form instead would have cost up to 5.3× (24 joints).
    """
    m = len(R)
    P = cs.SX(m, m)
    for i in range(m):
        inv = 1 / R[i][i]
        P[i, i] = inv
        for j in range(i):
            P[i, j] = -tree_sum([R[s][i] * P[s, j] for s in range(j, i)]) * inv
    return P


def _null_space_qdd(arm, qr, rhs, tau0):
    """The redundant law's joint acceleration by the null-space method, from the QR of Jᵀ.

    qdd* = Y·(Jᵀ·λ + tau0) with J·qdd* = rhs is the minimiser of ½·qddᵀ·I·qdd − tau0ᵀ·qdd
    on J·qdd = rhs. With Jᵀ = Q·R, the least-norm solution x = Q·[R⁻ᵀ·rhs; 0] and the
    null-space basis N = Q·[0; 1] (n×r, r = n − m), qdd* = x + N·z where
    (Nᵀ·I·N)·z = Nᵀ·(tau0 − I·x); I·x is never formed: Nᵀ·I·x = (I·N)ᵀ·x, and each
    column of I·N is one Newton–Euler pass at zero velocity. O(n·r) passes, so this is the
    cheap form when the redundancy r is small (a 7-joint arm on a pose task: one pass).
    """
    n = arm.model.n
    reflectors, _, R = qr
    m = len(R)
    y = _forward_substitution(R, rhs)  # Rᵀ·y = rhs
    x = householder_q(reflectors, [y[i] for i in range(m)] + [0] * (n - m))
    N, IN, G = dynamics.null_space_inertia(arm, reflectors, m)
    r = len(N)
    b = [tree_sum(IN[k][t] * x[t] for t in range(n)) for k in range(r)]
    if tau0 is not None:
        b = [tree_sum(N[k][t] * tau0[t] for t in range(n)) - b[k] for k in range(r)]
    else:
        b = [-bk for bk in b]
    z = ldl_solve(ldl(G), cs.vertcat(*b))
    return cs.vertcat(*[x[t] + tree_sum(N[k][t] * z[k] for k in range(r)) for t in range(n)])
