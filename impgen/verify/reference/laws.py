"""The generated laws in the numeric reference: the statuses, the torques of eq. (4), (7)
and (15), the joint-limit potential, the safe hold and the torque limits."""

import numpy as np

from .dynamics import bias, friction, gravity_torque, mass_matrix
from .kinematics import jacobian, jdot_qd, task_error
from .targets import (PARAMS, command_env, commands_ok, gain_matrix, is_expr, matrix_param,
                      param, reads_commands, runtime_gain_ok, target_force)


STATUS_OK = 0
STATUS_NONFINITE_INPUT = 1
STATUS_BAD_QUATERNION = 2
STATUS_ORIENTATION_FLIP = 3
STATUS_SINGULAR = 4
STATUS_NONFINITE_OUTPUT = 5
STATUS_BAD_IMPEDANCE = 6
STATUS_BAD_COMMAND = 7
STATUS_SATURATED = 8
STATUS_MEANINGS = {
    STATUS_OK: "ok",
    STATUS_NONFINITE_INPUT: "an input is NaN or infinite; tau = hold (0 if q or qd is not)",
    STATUS_BAD_QUATERNION: "desired quaternion norm differs from 1 by more than 1e-3; tau = hold",
    STATUS_ORIENTATION_FLIP: "orientation error within 1e-3 rad of 180 degrees; tau = hold",
    STATUS_SINGULAR: "Jacobian near singular; tau = stiffness + damping + C + V + S",
    STATUS_NONFINITE_OUTPUT: "the torque came out NaN or infinite; tau = hold (0 if not finite)",
    STATUS_BAD_IMPEDANCE: "a run-time M, B or K is not symmetric to 1e-5 of its largest "
                          "diagonal entry, M not positive definite or B, K not semidefinite; "
                          "tau = hold",
    STATUS_BAD_COMMAND: "a command is outside its [min, max]; tau = hold",
    STATUS_SATURATED: "ok, but a torque exceeded its limit; tau = the law, clipped",
}
QUATERNION_TOLERANCE = 1e-3  # allowed | ‖quat‖ − 1 |
FLIP_MARGIN = 1e-3  # rad; orientation errors above π − FLIP_MARGIN are flagged

# rows of the 6-row geometric Jacobian (v, ω) that each task keeps




# ---------------------------------------------------------------- the torques

def _stiffness_torque(model, params, q, x0, env):
    """Eq. (4): Jᵀ·F_K[X0 − L(q)]."""
    return jacobian(model, q).T @ target_force(params, "K", task_error(model, x0, q), env)


def _damping_torque(model, params, q, qd, v0, env):
    """Eq. (7): Jᵀ·F_B[V0 − J·qd]."""
    jac = jacobian(model, q)
    return jac.T @ target_force(params, "B", np.asarray(v0, dtype=float) - jac @ qd, env)


def _impedance_torque(model, params, q, qd, x0, v0, f_int, env):
    """Eq. (15) regrouped; for m < n the task-space form with a projected posture torque."""
    jac, f_int = jacobian(model, q), np.asarray(f_int, dtype=float)
    force = (target_force(params, "K", task_error(model, x0, q), env)
             + target_force(params, "B", np.asarray(v0, dtype=float) - jac @ qd, env) + f_int)
    accel = np.linalg.solve(gain_matrix(params, "M", env), force) - jdot_qd(model, q, qd)  # a* − G
    inertia = mass_matrix(model, q)
    gravity = gravity_torque(model, q) if param(params, "gravity_compensation", True) else 0.0
    rest = bias(model, q, qd) + friction(model, qd) + gravity - jac.T @ f_int
    if model.m == model.n:
        return inertia @ np.linalg.solve(jac, accel) + rest
    null = param(params, "null_space")
    tau0 = np.zeros(model.n)
    if null is not None:
        tau0 = (np.asarray(param(null, "K"), dtype=float)
                @ (np.asarray(param(null, "q_rest"), dtype=float) - q)
                - np.asarray(param(null, "B"), dtype=float) @ qd)
    mobility = jac @ np.linalg.solve(inertia, jac.T)  # W = J·Y·Jᵀ
    accel = accel - jac @ np.linalg.solve(inertia, tau0)
    return jac.T @ np.linalg.solve(mobility, accel) + rest + tau0


def singularity_measure(jac):
    """The impedance law's measure of how regular J is, in [0, 1].

    Square J: the Hadamard ratio |det J| / Π_j ‖J_j‖ over its columns. Wide (redundant) J:
    min |R_ii| / max |R_ii| of the unpivoted QR factorisation Jᵀ = Q·R. NaN if J = 0.
    """
    if jac.shape[0] == jac.shape[1]:
        return abs(np.linalg.det(jac)) / np.prod(np.linalg.norm(jac, axis=0))
    diag = np.abs(np.diag(np.linalg.qr(jac.T, mode="r")))
    return diag.min() / diag.max()


# ---------------------------------------------------------------- joint-limit potential

LIMIT_REACH = 0.99  # the barrier holds to this fraction of the margin, a quadratic beyond


def _limit_energy(potential, q):
    """U_i (n,; J) at q (n,, real or complex: the complex step differentiates it).

    With d the depth of q_i into the margin at either limit and s = d/margin:
    U_i = gain·margin²/6 · s³/(1 − s)² up to s = LIMIT_REACH, beyond it the value, slope and
    curvature there continued as a quadratic in d; 0 outside the margins."""
    out = []
    for qi, lo, hi, margin, gain in zip(q, potential.lower, potential.upper,
                                        potential.margin, potential.gain):
        if qi.real > hi - margin:
            d = qi - (hi - margin)
        elif qi.real < lo + margin:
            d = (lo + margin) - qi
        else:
            out.append(0.0 * qi)
            continue
        s = d / margin
        scale = gain * margin * margin / 6.0
        if s.real <= LIMIT_REACH:
            out.append(scale * s ** 3 / (1.0 - s) ** 2)
            continue
        u = 1.0 - LIMIT_REACH  # U = scale·(1/u² − 3/u + 2 + s), u = 1 − s: its derivatives
        value = scale * LIMIT_REACH ** 3 / u ** 2
        slope = scale * (2.0 / u ** 3 - 3.0 / u ** 2 + 1.0) / margin
        curvature = scale * (6.0 / u ** 4 - 6.0 / u ** 3) / margin ** 2
        e = d - LIMIT_REACH * margin
        out.append(value + slope * e + 0.5 * curvature * e * e)
    return np.array(out)


def joint_limit_energy(params, q):
    """The potential U(q) = Σ_i U_i (J) of ``params.joint_limit_potential`` at ``q`` (n,)."""
    return float(np.sum(_limit_energy(param(params, "joint_limit_potential"),
                                      np.asarray(q, dtype=float))))


def joint_limit_torque(model, params, q):
    """−∂U/∂q (n,; N·m or N), by the complex step (exact to rounding: U_i depends on q_i
    alone); with ``null_space_only`` projected as the posture torque is, (1 − Jᵀ·Λ·J·Y)·τ
    (Y = I⁻¹, Λ = (J·Y·Jᵀ)⁻¹), and zero where J is singular (the impedance law's measure
    below the threshold). Zeros without ``params.joint_limit_potential``."""
    potential = param(params, "joint_limit_potential")
    if potential is None:
        return np.zeros(model.n)
    step = 1e-100
    q = np.asarray(q, dtype=float)
    tau = -_limit_energy(potential, q + 1j * step).imag / step
    if not param(potential, "null_space_only", False):
        return tau
    jac = jacobian(model, q)
    if not singularity_measure(jac) >= float(param(params, "singular_threshold", 1e-4)):
        return np.zeros(model.n)
    # (1 − Jᵀ·Λ·J·Y)·τ = I·N·(Nᵀ·I·N)⁻¹·Nᵀ·τ for any basis N of J's null space (here
    # from the SVD); the Λ form would square J's condition number
    null = np.linalg.svd(jac)[2][model.m:].T
    inertia = mass_matrix(model, q)
    return inertia @ null @ np.linalg.solve(null.T @ inertia @ null, null.T @ tau)


# inputs each law reads, and the parameters it reads
_INPUTS = {"stiffness": ("q", "x0"), "damping": ("q", "qd", "v0"),
           "stiffness_damping": ("q", "qd", "x0", "v0"),
           "impedance": ("q", "qd", "x0", "v0", "f_int")}


def _hold(law, model, params, q, qd):
    """The safe hold (n,): S(q) where ``law`` compensates gravity, minus D·qd where it
    reads qd, D = ``params.hold_damping`` (n,; absent: no damping); zeros where q or that
    qd is not finite or the hold is not (docs/conventions.md, "Status codes")."""
    zeros = np.zeros(model.n)
    q = np.asarray(q, dtype=float)
    if not np.all(np.isfinite(q)):
        return zeros
    with np.errstate(all="ignore"):
        gravity = law != "damping" and param(params, "gravity_compensation", True)
        hold = gravity_torque(model, q) if gravity else zeros
        if "qd" in _INPUTS[law]:
            qd = np.asarray(qd, dtype=float)
            if not np.all(np.isfinite(qd)):
                return zeros
            hold = hold - np.asarray(param(params, "hold_damping", zeros), dtype=float) * qd
    return hold if np.all(np.isfinite(hold)) else zeros


def _run(law, model, params, inputs):
    """:func:`_unlimited`, then the torque limits: returns (tau (n,), status)."""
    tau, status = _unlimited(law, model, params, inputs)
    limits = param(params, "torque_limits")
    if limits is None:
        return tau, status
    limits = np.asarray(limits, dtype=float)
    over = np.abs(tau) > limits
    if np.any(over):
        tau = np.where(over, np.sign(tau) * limits, tau)
        status = STATUS_SATURATED if status == STATUS_OK else status
    return tau, status


def _unlimited(law, model, params, inputs):
    """Shared status logic of the laws; returns (tau (n,), status) before torque limits.

    Checked in priority order: non-finite input (the law's inputs, its K/B/M arrays, the
    null-space parameters for impedance, and c where the law reads it), bad quaternion and
    orientation flip (pose tasks, laws that read x0), a command out of range (laws that read
    c), a run-time M, B or K refused (those in ``params.runtime`` the law reads), singular
    Jacobian (impedance only: fall back to stiffness + damping + C + V + S, the inverse
    dynamics at zero commanded acceleration), non-finite output. Every status but OK and
    SINGULAR returns the safe hold (:func:`_hold`) instead of tau; a torque that would be
    returned non-finite gives status 5, whatever else applies.
    """
    hold = _hold(law, model, params, inputs["q"], inputs["qd"])
    reads_c = reads_commands(law, params)
    env = command_env(params, inputs["c"]) if reads_c else {}
    values = [np.asarray(inputs[k], dtype=float) for k in _INPUTS[law]]
    values += [matrix_param(params, k) for k in PARAMS[law] if not is_expr(param(params, k))]
    values += [np.array(list(env.values()))]
    null = param(params, "null_space")
    if law == "impedance" and null is not None and model.m < model.n:
        values += [np.asarray(param(null, k), dtype=float) for k in ("K", "B", "q_rest")]
    if not all(np.all(np.isfinite(v)) for v in values):
        return hold, STATUS_NONFINITE_INPUT
    q, qd, x0, v0 = (None if inputs[k] is None else np.asarray(inputs[k], dtype=float)
                     for k in ("q", "qd", "x0", "v0"))
    if model.task == "pose" and "x0" in _INPUTS[law]:
        if abs(np.linalg.norm(x0[3:7]) - 1.0) > QUATERNION_TOLERANCE:
            return hold, STATUS_BAD_QUATERNION
        if np.linalg.norm(task_error(model, x0, q)[3:]) > np.pi - FLIP_MARGIN:
            return hold, STATUS_ORIENTATION_FLIP
    if not commands_ok(params, env):
        return hold, STATUS_BAD_COMMAND
    runtime = tuple(param(params, "runtime", ()) or ())
    if not all(runtime_gain_ok(k, gain_matrix(params, k, env)) for k in PARAMS[law] if k in runtime):
        return hold, STATUS_BAD_IMPEDANCE
    status = STATUS_OK
    with np.errstate(all="ignore"):
        if law == "impedance":
            threshold = float(param(params, "singular_threshold", 1e-4))
            if not singularity_measure(jacobian(model, q)) >= threshold:
                status = STATUS_SINGULAR
                tau = (_stiffness_torque(model, params, q, x0, env)
                       + _damping_torque(model, params, q, qd, v0, env)
                       + bias(model, q, qd) + friction(model, qd))
                if param(params, "gravity_compensation", True):
                    tau = tau + gravity_torque(model, q)
            else:
                tau = _impedance_torque(model, params, q, qd, x0, v0, inputs["f_int"], env)
        else:
            tau = np.zeros(model.n)
            if "x0" in _INPUTS[law]:
                tau = tau + _stiffness_torque(model, params, q, x0, env)
            if "v0" in _INPUTS[law]:
                tau = tau + _damping_torque(model, params, q, qd, v0, env)
            if law != "damping" and param(params, "gravity_compensation", True):
                tau = tau + gravity_torque(model, q)
        tau = tau + joint_limit_torque(model, params, q)
    if not np.all(np.isfinite(tau)):
        return hold, STATUS_NONFINITE_OUTPUT
    return tau, status


def stiffness(model, params, q, qd, x0, v0, f_int, c=None):
    """Eq. (4): tau = Jᵀ·F_K[X0 − L(q)] (+ S(q) if ``params.gravity_compensation``), F_K = K·e
    for a matrix K.

    Reads q (n,), x0 (task coordinates; 7 numbers for pose), K and c (module docstring); qd,
    v0 and f_int are unused (may be None). Returns (tau (n,), N·m or N; status code).
    """
    return _run("stiffness", model, params,
                dict(q=q, qd=qd, x0=x0, v0=v0, f_int=f_int, c=c))


def damping(model, params, q, qd, x0, v0, f_int, c=None):
    """Eq. (7): tau = Jᵀ·F_B[V0 − J·qd], F_B = B·de for a matrix B; no gravity compensation.

    Reads q, qd (n,), v0 (m,, base frame), B and c; x0 and f_int are unused.
    Returns (tau (n,), status code).
    """
    return _run("damping", model, params, dict(q=q, qd=qd, x0=x0, v0=v0, f_int=f_int, c=c))


def stiffness_damping(model, params, q, qd, x0, v0, f_int, c=None):
    """Eqs. (4) + (7): Jᵀ·(F_K[X0 − L(q)] + F_B[V0 − J·qd]) (+ S(q) if gravity compensation).

    f_int is unused. Returns (tau (n,), status code).
    """
    return _run("stiffness_damping", model, params,
                dict(q=q, qd=qd, x0=x0, v0=v0, f_int=f_int, c=c))


def impedance(model, params, q, qd, x0, v0, f_int, c=None):
    """Eq. (15): the full impedance law, needs m <= n.

    a* = M⁻¹·(F_K(e) + F_B(V0 − J·qd) + F_int). Square (m = n): qdd* = J⁻¹·(a* − G),
    tau = I·qdd* + C + V + S − Jᵀ·F_int. Redundant (m < n): with Y = I⁻¹, Λ = (J·Y·Jᵀ)⁻¹
    and tau0 = K_n·(q_rest − q) − B_n·qd (0 without ``params.null_space``),
    tau = Jᵀ·Λ·(a* − G − J·Y·tau0) + C + V + S − Jᵀ·F_int + tau0, so that J·qdd + G = a*
    and tau0 adds no end-point acceleration. S(q) is in the torque (and in the hold and
    the singular fallback) unless ``params.gravity_compensation`` is false.
    Returns (tau (n,), status code); status 4 (singular) returns the stiffness + damping +
    C + V + S torque instead.
    """
    if model.m > model.n:
        raise ValueError(f"law 'impedance' needs m <= n (task {model.task!r}, n = {model.n})")
    return _run("impedance", model, params,
                dict(q=q, qd=qd, x0=x0, v0=v0, f_int=f_int, c=c))
