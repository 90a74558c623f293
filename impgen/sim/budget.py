"""The energy budget of a run (docs/simulate.md, "The energy budget"): the target model's
storage H = ½·ṽᵀ·M·ṽ + P(e; c) at each row's state (the arm's measured one, or the target
model's own) and applied commands, the tank T, the energy that entered through the port
and the energy the commanded motion put in, and the excess
H + T − (H(0) + T(0) + port + motion), which the tank keeps at or below zero
(docs/conventions.md, "The energy tank"). Joules throughout; e = X0 ⊖ X and ṽ = V − V0 as
the laws compute them."""

from dataclasses import dataclass

import numpy as np

from .fast import Fast
from .target import task_error

__all__ = ["Budget", "budget", "hold_excess", "summary_lines"]


@dataclass(frozen=True)
class Budget:
    """Per row (J): ``H`` after the row's tick (its measured state, its applied commands),
    ``T`` the tank (0 without one), ``port`` = ∫(V − V0)ᵀ·F_int dt from the start (the
    energy that entered through the port; ∫F_int·V dt where V0 = 0) and ``motion`` the
    energy the commanded X0 and V0 put in by moving; ``start`` = H(0) + T(0) before the first
    tick (with the step_init's commands and tank; without stages, the first tick's). For
    the arm, ``hold`` (rows,) is the energy the zero-order hold injects, predicted
    (:func:`hold_excess`), an upper bound of the excess where the step's refill, capped at
    what H lost, does not bank it; None for the target model."""

    H: np.ndarray
    T: np.ndarray
    port: np.ndarray
    motion: np.ndarray
    start: float
    hold: np.ndarray = None

    @property
    def allowed(self):
        """H(0) + T(0) + port + motion (rows,), J: what H + T may reach."""
        return self.start + self.port + self.motion

    @property
    def excess(self):
        """H + T − (H(0) + T(0) + port + motion) (rows,), J."""
        return self.H + self.T - self.allowed

    @property
    def relative(self):
        """The largest excess over the largest energy allowed (its scale), 1."""
        return float(np.max(self.excess) / max(self.start, np.max(self.allowed)))


def _trapezoid(power, t):
    """∫ power dt from t[0] to each row (rows,), the trapezoid rule."""
    out = np.zeros(len(t))
    out[1:] = np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(t))
    return out


def budget(target, task, scenario, t, p, R, V, c, T, c_start, T_start, port=None, f=None):
    """The :class:`Budget` of rows ``t`` (rows,) at tool positions ``p`` (rows, 3),
    orientations ``R`` (rows, 3, 3), end-point velocities ``V`` (rows, m), applied commands
    ``c`` (rows, k) and tank ``T`` (rows,; NaN: none). ``port`` (rows,) the energy through the
    port where it was integrated with the state; else the trapezoid rule over the rows of
    (V − V0)ᵀ·``f`` (F_int, rows × m). The motion's energy is the change of H, with the row's
    state and commands held, from X0, V0 at one row to those at the next: the mean of that
    change at the two rows' states (the trapezoid rule of ∂H/∂t; exactly 0 where X0 and V0
    stay)."""
    rows = len(t)
    x0, v0 = [scenario.x0(tk) for tk in t], [scenario.v0(tk) for tk in t]

    def H(j, i, cc):  # X0 and V0 of row j, the state of row i
        e = task_error(task, scenario, t[j], p[i], R[i])
        return target.energy(e, V[i] - v0[j], cc)

    energy = np.array([H(k, k, c[k]) for k in range(rows)])
    tank = np.where(np.isnan(T), 0.0, T)
    motion = np.zeros(rows)
    for k in range(rows - 1):
        step = 0.0
        if not (np.array_equal(x0[k], x0[k + 1]) and np.array_equal(v0[k], v0[k + 1])):
            step = 0.5 * (H(k + 1, k, c[k]) - energy[k] + H(k + 1, k + 1, c[k])
                          - H(k, k + 1, c[k]))
        motion[k + 1] = motion[k] + step
    if port is None:
        port = _trapezoid(np.einsum("ij,ij->i", V - np.array(v0), f), t)
    start = H(0, 0, c_start) + (0.0 if np.isnan(T_start) else T_start)
    return Budget(energy, tank, np.asarray(port, dtype=float), motion, float(start))


def hold_excess(law, quantities, arm, M, rate):
    """The energy the zero-order hold adds to the arm's H, predicted (rows,), J.

    Between ticks the arm gets the torque τ_k of its tick where the law, at the tick's
    commands, would give τ_k + (t − t_k)·τ̇: the end-point acceleration is off by
    δa = J·I⁻¹·(τ_k − τ(t)), and the storage H grows by ṽᵀ·M·δa beyond the target's, a mean of
    −(T/2)·ṽᵀ·M·J·I⁻¹·τ̇ over the period T = 1/rate (first order in T: a delay of half a
    period, as :func:`~impgen.sim.target.hold_prediction`). τ̇ is the law's (``law``, a
    :class:`~impgen.sim.plant.Law`) at the row's applied commands, by the mean of the
    differences to the neighbouring rows' states (so a change of the commands, paid for at
    the tick, is not counted); integrated by the trapezoid rule. Where a torque-rate limit
    held τ_k away from the law's, the torque is not the law's and this is not its effect."""
    rows, T = len(arm.t), 1.0 / rate
    J, I = Fast(quantities["J"]), Fast(quantities["I"])
    m, n = M.shape[0], arm.q.shape[1]

    def tau(k, c):
        return law(arm.q[k], arm.qd[k], arm.x0[k], arm.v0[k], arm.f_int[k], c)[0]

    power = np.zeros(rows)
    for k in range(rows):
        c = arm.c[k] if arm.c.size else None
        slopes = [(tau(j, c) - arm.tau[k]) / (j - k) / T for j in (k - 1, k + 1)
                  if 0 <= j < rows]
        Jq = J(arm.q[k])[0].reshape(m, n, order="F")
        vt = Jq @ arm.qd[k] - arm.v0[k]
        power[k] = -0.5 * T * vt @ M @ Jq @ np.linalg.solve(
            I(arm.q[k])[0].reshape(n, n, order="F"), np.mean(slopes, axis=0))
    return _trapezoid(power, arm.t)


def summary_lines(arm, target, t, count=6):
    """The text of the budgets of a run: the arm's and the target model's at ``count``
    instants of ``t`` (rows,), then the largest excess of each, absolute and relative."""
    head = (f"{'t [s]':>7}{'H':>11}{'T':>11}{'in':>11}{'excess':>11}{'H target':>11}"
            f"{'T target':>11}{'excess':>11}")
    lines = ["energy budget, J: H = 1/2 v~'.M.v~ + P(e; c) at the arm's measured state (then "
             "at the target model's), T the tank,",
             "in = port + motion (the energy through the port, and the commanded motion's), "
             "excess = H + T - (H(0) + T(0) + in)", head]
    for k in np.unique(np.linspace(0, len(t) - 1, count).round().astype(int)):
        a, g = (arm.H[k], arm.T[k], arm.port[k] + arm.motion[k], arm.excess[k]), target
        lines.append(f"{t[k]:>7.3f}" + "".join(f"{v:>11.4g}" for v in a)
                     + "".join(f"{v:>11.4g}" for v in (g.H[k], g.T[k], g.excess[k])))
    for name, b in (("arm", arm), ("target model", target)):
        lines.append(f"largest excess, {name}: {np.max(b.excess):.3e} J, {b.relative:.3e} of "
                     f"the largest energy allowed (H(0) + T(0) = {b.start:.4g} J)")
    if arm.hold is not None:
        lines.append(f"the zero-order hold's injection, predicted (an upper bound of the arm's "
                     f"excess, docs/simulate.md): {np.max(arm.hold):.3e} J")
    return lines
