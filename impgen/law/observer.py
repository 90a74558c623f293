"""The stateful step's generalized-momentum observer (docs/conventions.md, "The momentum
observer"; De Luca and Mattone 2003): the external joint torque tau_ext from the momentum
p = I(q)·qd, whose rate under eq. (14) is ṗ = tau + Cᵀ(q, qd)·qd − S(q) − V(qd) + tau_ext,
and the wrench f_ext at the tool with Jᵀ·f_ext = tau_ext.

Continuous time, r = K_O·(p − p(0) − ∫(tau + Cᵀ·qd − S − V + r) dt) obeys
ṙ = K_O·(tau_ext − r). Per tick (t_(k−1), t_k], dt long, the step knows the torque it
applied over the tick, tau_(k−1) (held, as the arm's drives hold it), and the terms at both
ends, so the tick's mean of tau_ext is measured as
w_k = (p_k − p_(k−1))/dt − tau_(k−1) − ½·(β_(k−1) + β_k), β = Cᵀ·qd − S − V, and r follows
the filter's exact discretization for an input held over the tick:
r_k = r_(k−1) + (1 − exp(−K_O·dt))·(w_k − r_(k−1)). A constant tau_ext at rest gives
w_k = tau_ext exactly, the fixed point r = tau_ext, and r reaches it with the time
constant 1/K_O exactly, for every dt (no stability bound on K_O·dt). The state keeps
p_(k−1), β_(k−1) and r: bounded numbers, where p(0) and the running integral would grow
with time and lose the digits r is made of.
"""

import casadi as cs

from ..arm import dynamics
from ..arm.linalg import householder, tree_sum
from .blocks import momentum_unit
from .function import Arg

__all__ = ["fields", "outputs", "observe", "wrench"]


def fields(spec, model, tau_unit):
    """The observer's state fields (name, shape, unit, doc), in the order of the layout."""
    n, m = model.n, model.m
    gc = "S" if spec.gravity_compensation else "S (0: the robot's controller adds it)"
    return [("observer_valid", (1,), "1", "1 when observer_p and observer_beta are the last "
                                          "step's (the next step integrates from them); 0 "
                                          "after step_init or a step that returned the hold "
                                          "(the next one starts afresh, r kept)"),
            ("observer_p", (n,), momentum_unit(model), "generalized momentum p = I(q).qd at "
                                                       "the last step, base to tip"),
            ("observer_beta", (n,), tau_unit, f"beta = C'(q, qd).qd - {gc} - V(qd) at the "
                                              "last step, base to tip"),
            ("observer_r", (n,), tau_unit, "r, the estimate of tau_ext, the external joint "
                                           "torque (J'.F_int of the environment), base to tip"),
            ("observer_f", (m,), model.task.units()["f"], "f_ext, r as a wrench ON the "
                                                          "end-point BY the environment at the "
                                                          "tool point, base frame (0 where J "
                                                          "is singular)")]


def outputs(spec, model, docs):
    """The step's outputs after tau: tau_ext (n) and f_ext (m), as the law's ``docs``
    give the units of tau and f_int."""
    held = ("; on a status that returns the hold, the last estimate (0 for BAD_STATE)")
    feed = (", the F_int the law used" if spec.stages.observer.feed else "")
    return (Arg("tau_ext", (model.n,), docs["tau"].unit,
                "the momentum observer's estimate of the external joint torque J'.F_int "
                "(and whatever the model leaves out: friction, payload), base to tip" + held),
            Arg("f_ext", (model.m,), docs["f_int"].unit,
                "tau_ext as a wrench ON the end-point BY the environment at the tool point, "
                "base frame, least squares of J'.f_ext = tau_ext (0 where J is singular)"
                + feed + held))


def _solve_transposed(J, r, threshold):
    """The least-squares f of Jᵀ·f = r (J m×n SX, m ≤ n) by the Householder
    QR Jᵀ = Q₁·R, f = R⁻¹·Q₁ᵀ·r, 0 where J is singular by the laws' measure: for a square J
    the Hadamard ratio |det J| / Π_j ‖J_j‖ (|det J| = Π|R_ii|), else min|R_ii| / max|R_ii|,
    below ``threshold`` (or J zero)."""
    m, n = J.shape
    reflectors, diag, R = householder(J.T)
    x = [r[i] for i in range(n)]
    for j, v, beta2, half in reflectors:  # Qᵀ·r = H_(m−1)·…·H_0·r
        scale = beta2 * tree_sum(v[t] * x[j + t] for t in range(len(v)))
        x[j:] = [x[j + t] - scale * half[t] for t in range(len(v))]
    f = [None] * m
    for i in reversed(range(m)):
        f[i] = (x[i] - tree_sum([R[i][k] * f[k] for k in range(i + 1, m)] or [0])) / R[i][i]
    size = [cs.fabs(d) for d in diag]
    if m == n:
        det, norms = size[0], cs.sqrt(cs.sumsqr(J[:, 0]))
        for i in range(1, n):
            det, norms = det * size[i], norms * cs.sqrt(cs.sumsqr(J[:, i]))
        regular = cs.logic_and(det > 0, det >= threshold * norms)
    else:
        big = size[0]
        for d in size[1:]:
            big = cs.fmax(big, d)
        regular = cs.logic_and(big > 0, size[0] >= threshold * big)
        for d in size[1:]:
            regular = cs.logic_and(regular, d >= threshold * big)
    return cs.if_else(regular, cs.vertcat(*f), cs.SX.zeros(m, 1))


def wrench(s, r):
    """f_ext (m×1 SX, base frame) with J(q)ᵀ·f_ext = ``r`` in least squares, 0 where J is
    singular (:func:`_solve_transposed`), on the setting ``s``'s Jacobian."""
    return s.arm.from_frame(_solve_transposed(s.arm.J_frame, r, s.spec.singular_threshold))


def observe(s, read, dt):
    """The observer's part of the step on the setting ``s`` (its q, qd): ({field: SX} of
    the state the step leaves, f_ext), from the state's fields (``read(name)``), the
    torque the last step applied (its ``tau``) and ``dt`` (s)."""
    spec, model = s.spec, s.model
    qd = s.sym["qd"]
    p, ctqd = dynamics.momentum(s.arm, qd)
    beta = ctqd - dynamics.friction(model, qd)
    if spec.gravity_compensation:  # else the robot's controller adds S to the torque
        beta = beta - s.S
    r_old = read("observer_r")
    w = (p - read("observer_p")) / dt - read("tau") - 0.5 * (read("observer_beta") + beta)
    gain = cs.DM(spec.stages.observer.gain)
    r = r_old + (1 - cs.exp(-gain * dt)) * (w - r_old)
    r = cs.if_else(read("observer_valid")[0] == 1, r, r_old)
    f = wrench(s, r)
    return {"observer_valid": cs.SX(1), "observer_p": p, "observer_beta": beta,
            "observer_r": r, "observer_f": f}, f
