"""The target model, eq. (11) ``M·dV/dt = K[X0 − X] + B[V0 − V] + F_int`` in task space, and
what it predicts: the deviation the zero-order hold adds, and the wall's contact forces.
K[·] and B[·] are a :class:`~impgen.sim.parameters.Target`'s forces (linear or not).
Base frame, SI units; the orientation of a pose target lives on SO(3)."""

from typing import NamedTuple

import casadi as cs
import numpy as np

from ..verify import reference
from ..contracts import Task
from ..arm.geometry import dexpinv, expm, planar_angle, rot_z, wrap
from .fast import Fast
from .integrate import rk4
from .taskspace import difference, lift

__all__ = ["TargetRun", "task_error", "run_target", "hold_prediction", "contact"]


def task_error(task, scenario, t, p, r):
    """e = X0(t) ⊖ X (m,) of the end-point (p (3,), r (3×3)), as the laws compute it: a
    planar angle from X0's unwrapped angle, wrapped; for pose the rotation vector of R0·Rᵀ."""
    p0, r0 = scenario.move.pose(t)
    e = difference(task, p0, r0, p, r)
    if task.planar and task.angular:  # X0's angle unwrapped vs the target's: wrapped
        e[2] = wrap(scenario.x0(t)[2] - planar_angle(r))
    return e


class TargetRun(NamedTuple):
    """The target model per row: tool position p (3,), orientation R (3×3), V (m,), the
    environment's F_int on it (m,), the energy that entered through the port up to the row,
    ∫(V − V0)ᵀ·F_int dt (J), and the commands c (k,) held from the row on."""

    p: np.ndarray
    R: np.ndarray
    V: np.ndarray
    f_int: np.ndarray
    port: np.ndarray
    c: np.ndarray


def run_target(model, target, scenario, t_rows, h, substeps, progress=None, tick=None):
    """Eq. (11) alone, from the arm's initial end-point at rest, integrated by RK4 with step
    ``h`` (``substeps`` per row): the position part directly, R on SO(3) for pose by
    Runge–Kutta–Munthe-Kaas (RK4 on the local coordinate Θ, R(t + s) = exp(Θ(s))·R,
    Θ̇ = dexp⁻¹_Θ(ω)); a planar angle unwrapped; the port's energy ∫(V − V0)ᵀ·F_int dt
    integrated with the state. ``tick(k, t, p, R, V, f_int)``, where given, returns the
    commands c (k,) held over row k's interval (a controller's tick); else the target's own.
    ``progress``: optional callable(fraction in [0, 1]), told every 50 rows. Returns a
    :class:`TargetRun`."""
    task, m, sc = model.task, model.m, scenario
    Minv, P, lin = np.linalg.inv(target.M), lift(task), task.linear
    force = Fast(sc.force)
    frame = reference.tool_frame(model, sc.q_init)
    p_start, r_start = frame[:3, 3].copy(), frame[:3, :3].copy()

    def accel(t, p_, r_, V_, c):
        f = force(t, p_, P @ V_)[0]
        e = task_error(task, sc, t, p_, r_)
        return Minv @ (target.force(e, sc.v0(t) - V_, c) + f), f

    # the state: y = (position rows, angle or Θ, V, port energy); planar tasks keep the
    # tool's z
    def unpack(y, r_base):
        p_ = p_start.copy()
        p_[:lin] = y[:lin]
        if task is Task.POSE:
            return p_, expm(y[3:6]) @ r_base, y[6:6 + m]
        if task.angular:
            return p_, rot_z(y[lin]), y[lin + 1:lin + 1 + m]
        return p_, r_start, y[lin:lin + m]

    def deriv(tt, y, r_base, c):
        p_, r_, V_ = unpack(y, r_base)
        a, f = accel(tt, p_, r_, V_, c)
        turn = dexpinv(y[3:6], V_[3:]) if task is Task.POSE else V_[lin:]
        return np.concatenate([V_[:lin], turn, a, [(V_ - sc.v0(tt)) @ f]])

    if task is Task.POSE:
        turned = np.zeros(3)  # Θ, relative to r
    else:
        turned = np.full(task.angular, planar_angle(r_start))  # φ, or nothing
    y = np.concatenate([p_start[:lin], turned, np.zeros(m), [0.0]])
    r = r_start
    rows = len(t_rows)
    out = TargetRun(np.zeros((rows, 3)), np.zeros((rows, 3, 3)), np.zeros((rows, m)),
                    np.zeros((rows, m)), np.zeros(rows), np.zeros((rows, len(target.c))))
    for k in range(rows):
        t = t_rows[k]
        out.p[k], out.R[k], out.V[k] = unpack(y, r)
        out.f_int[k], out.port[k] = force(t, out.p[k], P @ out.V[k])[0], y[-1]
        c = target.c if tick is None else tick(k, t, out.p[k], out.R[k], out.V[k],
                                                out.f_int[k])
        out.c[k] = c
        if k == rows - 1:
            break
        if progress and k % 50 == 0:
            progress(k / (rows - 1))
        for i in range(substeps):
            y = rk4(lambda tt, yy: deriv(tt, yy, r, c), t + i * h, y, h)
            if task is Task.POSE:  # re-base R, restart Θ at 0
                r = expm(y[3:6]) @ r
                y[3:6] = 0.0
    return out


def hold_prediction(model, quantities, target, scenario, rate, t, q, tau, p_target, r_target,
                    v_target, c=None):
    """First-order prediction of the deviation due to the zero-order hold, (rows, m).

    Between samples the C's torque is held: tau_k − tau(t) ≈ −(t − t_k)·τ̇, which adds
    δa = J·I⁻¹·(tau_k − tau(t)) to the end-point acceleration the continuous law would
    impose exactly; its mean over a period is −(T/2)·J·I⁻¹·τ̇ (a delay of half a period).
    The deviation e = X_arm − X_target then obeys the target's error dynamics,
    M·ë + (B + B_env)·ė + (K + K_env)·e = M·δa, with K_env, B_env the environment's
    stiffness and damping (−∂F_int/∂p, −∂F_int/∂V) and K, B the target's local stiffness
    and damping (∂F_K/∂e, ∂F_B/∂de: K and B when linear) along the target trajectory; integrated
    by RK4 over the rows, the drive interpolated linearly between them (zero-mean ripple
    of the hold neglected: O(T²)); at the commands ``c`` (rows, k) of each row, where
    given. Returns −e (target ⊖ arm, like the deviation).
    """
    M, task, m, n, T = target.M, model.task, model.m, model.n, 1.0 / rate
    P, lin = lift(task), task.linear
    J, I = Fast(quantities["J"]), Fast(quantities["I"])
    taud = np.gradient(tau, t, axis=0)
    drive = np.array([
        M @ (J(qk)[0].reshape(m, n, order="F")
             @ np.linalg.solve(I(qk)[0].reshape(n, n, order="F"), -0.5 * T * td))
        for qk, td in zip(q, taud)])
    ts, ps, tws = cs.SX.sym("t"), cs.SX.sym("p", 3), cs.SX.sym("tw", 6)
    f = scenario.force(ts, ps, tws)
    jac = Fast(cs.Function("dF", [ts, ps, tws], [cs.jacobian(f, ps), cs.jacobian(f, tws)]))
    Kt, Bt = [], []
    for k in range(len(t)):
        dp, dtw = jac(t[k], p_target[k], P @ v_target[k])
        Ke = np.zeros((m, m))
        Ke[:, :lin] = -dp.reshape(m, 3, order="F")[:, :lin]
        e = task_error(task, scenario, t[k], p_target[k], r_target[k])
        ck = None if c is None else c[k]
        Kt.append(target.stiffness(e, ck) + Ke)
        Bt.append(target.damping(scenario.v0(t[k]) - v_target[k], ck)
                  - dtw.reshape(m, 6, order="F") @ P)
    Minv = np.linalg.inv(M)
    y = np.zeros(2 * m)
    out = np.zeros((len(t), m))
    for k in range(len(t) - 1):
        out[k] = y[:m]

        def deriv(s, y_, k=k):  # s in {0, T/2, T} within row k
            w = s / T
            d = drive[k] + w * (drive[k + 1] - drive[k])
            j = k + 1 if w == 1.0 else k
            return np.concatenate([y_[m:], Minv @ (d - Bt[j] @ y_[m:] - Kt[j] @ y_[:m])])

        y = rk4(deriv, 0.0, y, T)
    out[-1] = y[:m]
    return -out


def _equilibrium(target, x0, wall, lin, m):
    """The position x (lin,) where the target rests against the wall spring, its orientation
    at X0's: F_K(e)[:lin] + k·n·(nᵀ(point − x)) = 0, e = (x0 − x, 0). Linear K in closed
    form; otherwise Newton's method from the linear answer at K = ∂F_K/∂e(0), each step
    halved until the residual shrinks (the wall's k·nnᵀ keeps its Jacobian regular)."""
    k, nl, point = wall["k"], wall["normal"][:lin], wall["point"][:lin]

    def solve(K, rhs):
        return np.linalg.solve(K + k * np.outer(nl, nl), rhs)

    K0 = target.stiffness(np.zeros(m))[:lin, :lin]
    x = solve(K0, K0 @ x0 + k * nl * (nl @ point))
    if target.linear:
        return x

    def error(x_):
        return np.concatenate([x0 - x_, np.zeros(m - lin)])

    def residual(x_):
        d = nl @ (point - x_)
        return target.force(error(x_), np.zeros(m))[:lin] + k * nl * max(d, 0.0)

    r = residual(x)
    for _ in range(100):
        if np.linalg.norm(r) <= 1e-12 * (1.0 + k * np.linalg.norm(x0 - point)):
            break
        Kl = target.stiffness(error(x))[:lin, :lin]
        wall_k = k * np.outer(nl, nl) if nl @ (point - x) > 0 else 0.0
        dx = np.linalg.solve(Kl + wall_k, r)
        for _ in range(60):
            r_new = residual(x + dx)
            if np.linalg.norm(r_new) < np.linalg.norm(r):
                break
            dx = 0.5 * dx
        x, r = x + dx, r_new
    return x


def contact(model, target, scenario, t_end, f_arm, f_target):
    """Normal contact force (N) of the arm and of the target, and the static estimate:
    the equilibrium of the position part of F_K against the wall spring with X0 beyond it
    (:func:`_equilibrium`)."""
    wall, lin = scenario.wall, model.task.linear
    P, n = lift(model.task), wall["normal"]

    def normal_force(f):
        return (f @ P.T)[:, :3] @ n

    nl = n[:lin]
    x0 = scenario.move.pose(t_end)[0][:lin]
    x_eq = _equilibrium(target, x0, wall, lin, model.m)
    static = wall["k"] * nl @ (wall["point"][:lin] - x_eq)
    fa, ft = normal_force(f_arm), normal_force(f_target)
    return {"peak": float(fa.max()), "final": float(fa[-1]), "target_peak": float(ft.max()),
            "target_final": float(ft[-1]), "static": float(static)}
