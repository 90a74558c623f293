"""What a closed-loop run returns: its set-up, the arm's samples, the target model's, and the
deviation between them; the printed summary and the CSV. Arrays have one row per recorded
sample (every control period, or every RK4 step in continuous mode), base frame, SI."""

import csv
from dataclasses import dataclass

import numpy as np

from ..contracts import Status
from .budget import summary_lines
from .observed import summary_lines as observer_lines
from .integrate import Stepping
from .taskspace import coords, difference, forces, is_angular, velocities

__all__ = ["Setup", "Samples", "TargetSamples", "Deviation", "Result", "deviation_of",
           "write_csv"]


@dataclass(frozen=True)
class Setup:
    """How the run was made: spec and law names, scenario, plant ("impgen" or "mujoco"),
    controller rate (Hz, 0 = continuous), integration, duration (s), q_init (n,), the joint
    names, the task axes of the deviation and the spec's joint-limit potential (a
    JointLimitPotential, or None)."""

    spec: str
    law: str
    scenario: str
    description: str
    plant: str
    task: object  # contracts.Task
    rate: float
    stepping: Stepping
    duration: float
    q_init: np.ndarray
    joints: tuple
    axes: tuple
    limits: object = None
    commands: tuple = ()  # the names of the spec's commands, in the order of c

    @property
    def step(self):
        """The plant's integration step (s)."""
        return self.stepping.h


@dataclass(frozen=True)
class Samples:
    """The arm: joint state q, qd (rad or m, per joint kind), torque tau (N·m or N), C status
    per sample and counts of each, F_int (m,), task coordinates x (task.nx,), commanded X0
    (task.nx,), tool position p (3,) and orientation R (3×3), commanded V0 (m,); the
    commands c (k,) the law applied (after the stateful step's filter and tank), those it
    was given where they vary over the run (``c_request``, else None) and the step's tank
    T (J; NaN without one); with a momentum observer, its estimates against the truth
    (``observed``)."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    status: np.ndarray
    status_counts: dict
    f_int: np.ndarray
    x: np.ndarray
    x0: np.ndarray
    p: np.ndarray
    R: np.ndarray
    v0: np.ndarray = None
    c: np.ndarray = None
    c_request: np.ndarray = None
    tank: np.ndarray = None
    observed: object = None  # an :class:`~impgen.sim.observed.Observed`, or None


@dataclass(frozen=True)
class TargetSamples:
    """The target model (eq. 11) on the same rows: x (task.nx,), p (3,), R (3×3), V (m,),
    the environment's F_int (m,) on it, the commands c (k,) it held from each row on and,
    where its own stateful step ran, its tank (J; else None)."""

    x: np.ndarray
    p: np.ndarray
    R: np.ndarray
    V: np.ndarray
    f_int: np.ndarray
    c: np.ndarray = None
    tank: np.ndarray = None


@dataclass(frozen=True)
class Deviation:
    """Target ⊖ arm per task axis (``values``, rows × m): position in m, orientation in rad
    (the planar angle difference, or the rotation vector of R_target·R_armᵀ).

    ``stats[axis] = (max |dev|, rms)``; ``relative[block] = max_t ‖dev_block‖ /
    excursion[block]`` for the blocks "position" and "orientation", the excursion being
    ``max_t ‖X_target(t) ⊖ X_target(0)‖``. For sampled control of the impedance law,
    ``predicted`` is the first-order hold-delay prediction of ``values``
    (:func:`impgen.sim.target.hold_prediction`) and ``predicted_stats`` its stats.
    """

    values: np.ndarray
    stats: dict
    excursion: dict
    relative: dict
    predicted: np.ndarray = None
    predicted_stats: dict = None


@dataclass(frozen=True)
class Result:
    """One closed-loop run. ``target`` and ``deviation`` are None when the spec gives no M;
    ``contact`` (N: arm and target peak and final normal force, static estimate) and
    ``wall`` (its point, normal, k, b) only for the wall scenarios; ``budget`` and
    ``target_budget`` (:class:`~impgen.sim.budget.Budget`, J) the energy budget at the arm's
    measured state and at the target model's, where the stateful step ran or the commands
    varied (and K has a potential), else None."""

    setup: Setup
    arm: Samples
    target: TargetSamples = None
    deviation: Deviation = None
    contact: dict = None
    wall: dict = None
    model: object = None
    budget: object = None
    target_budget: object = None

    def summary(self):
        """A printable report: set-up, the deviation table, statuses, contact forces."""
        s, dev = self.setup, self.deviation
        ctl = (f"{s.rate:g} Hz, zero-order hold" if s.rate > 0
               else "continuous (every RK4 stage)")
        lines = [f"{s.spec}: law {s.law}, scenario {s.scenario} ({s.description})",
                 f"plant {s.plant}, {s.stepping.name} step {s.step * 1e3:.4g} ms, "
                 f"controller {ctl}, {s.duration:g} s",
                 "q_init = [" + ", ".join(f"{v:.4f}" for v in s.q_init) + "]"]
        if dev is None:
            lines.append("no target model: the spec gives no desired inertia M")
        else:
            head = f"{'axis':<6}{'unit':<6}{'max |dev|':>12}{'rms':>12}"
            if dev.predicted_stats:
                head += f"{'predicted':>12}"
            lines += ["end-point deviation, target model minus arm:", head]
            for axis in s.axes:
                mx, rms = dev.stats[axis]
                row = f"{axis:<6}{'rad' if is_angular(axis) else 'm':<6}{mx:>12.3e}{rms:>12.3e}"
                if dev.predicted_stats:
                    row += f"{dev.predicted_stats[axis][0]:>12.3e}"
                lines.append(row)
            for block, rel in dev.relative.items():
                unit = "m" if block == "position" else "rad"
                lines.append(f"relative {block} deviation {rel:.3e} "
                             f"(excursion {dev.excursion[block]:.4g} {unit})")
            if dev.predicted_stats:
                lines.append("predicted: first-order effect of the hold (delay of half a "
                             "period), see docs/simulate.md")
        counts = self.arm.status_counts
        bad = {k: v for k, v in counts.items() if k != Status.OK}
        lines.append(f"controller calls {sum(counts.values())}, " + (
            "all status 0" if not bad else "non-zero statuses " + ", ".join(
                f"{k} ({Status(k).name}): {v}" for k, v in sorted(bad.items()))))
        if s.limits is not None:
            lines.append(self._limits_line())
        if self.arm.observed is not None:
            lines += observer_lines(self.arm.observed, self.arm.t)
        if self.contact:
            c = self.contact
            lines.append(f"contact force along the wall normal: arm peak {c['peak']:.4g} N, "
                         f"final {c['final']:.4g} N; target peak {c['target_peak']:.4g} N, "
                         f"final {c['target_final']:.4g} N; static {c['static']:.4g} N")
        if self.budget is not None:
            lines += self._commands() + summary_lines(self.budget, self.target_budget,
                                                      self.arm.t)
        return "\n".join(lines)

    def _commands(self):
        """Lines on the commands applied (their range, and the values requested) and the
        tank's range over the run."""
        arm, names = self.arm, self.command_names
        out = []
        for i, name in enumerate(names):
            text = f"command {name} applied: {arm.c[:, i].min():.4g} to {arm.c[:, i].max():.4g}"
            if arm.c_request is not None:
                asked = np.unique(arm.c_request[:, i])
                text += (f" (requested: {', '.join(f'{v:g}' for v in asked)})" if len(asked) <= 4
                         else f" (requested: {asked.min():.4g} to {asked.max():.4g})")
            out.append(text)
        if arm.tank is not None and not np.all(np.isnan(arm.tank)):
            tanks = [("arm", arm.tank)] + ([("target model", self.target.tank)]
                                           if self.target.tank is not None else [])
            out.append("tank T: " + "; ".join(f"{who} {np.nanmin(T):.4g} to {np.nanmax(T):.4g} J"
                                              for who, T in tanks))
        return out

    @property
    def command_names(self):
        """The names of the spec's commands, in the order of ``c``."""
        return self.setup.commands

    def _limits_line(self):
        """Where the joints went against their limits, for a spec with the potential."""
        lp, q = self.setup.limits, self.arm.q
        lower, upper, margin = (np.array(v) for v in (lp.lower, lp.upper, lp.margin))
        within = np.any((q > upper - margin) | (q < lower + margin), axis=1)
        gap = np.minimum(upper - q, q - lower)  # to the nearer limit, negative past it
        k, j = np.unravel_index(np.argmin(gap), gap.shape)
        unit = self.model.bodies[j].kind.units[0] if self.model is not None else "rad or m"
        side = "upper" if upper[j] - q[k, j] < q[k, j] - lower[j] else "lower"
        return (f"joint-limit potential: a joint within its margin on {int(within.sum())} "
                f"of {len(q)} rows; closest to a limit: {self.setup.joints[j]}, "
                f"{gap[k, j]:.4g} {unit} from its {side} limit at t = {self.arm.t[k]:.4g} s "
                "(the target model leaves the potential out)")


def _stats(values, axes):
    return {a: (float(np.max(np.abs(values[:, i]))), float(np.sqrt(np.mean(values[:, i] ** 2))))
            for i, a in enumerate(axes)}


def deviation_of(task, axes, arm, target, predicted=None):
    """The :class:`Deviation` of ``arm`` (:class:`Samples`) from ``target``."""
    pt, rt, lin = target.p, target.R, task.linear
    rows = len(pt)
    values = np.array([difference(task, pt[k], rt[k], arm.p[k], arm.R[k]) for k in range(rows)])
    blocks = {"position": slice(0, lin)}
    excursion = {"position": float(np.max(np.linalg.norm(pt[:, :lin] - pt[0, :lin], axis=1)))}
    if task.angular:
        blocks["orientation"] = slice(lin, None)
        excursion["orientation"] = float(max(
            np.linalg.norm(difference(task, pt[k], rt[k], pt[0], rt[0])[lin:])
            for k in range(rows)))
    relative = {}
    for block, sl in blocks.items():
        worst = float(np.max(np.linalg.norm(values[:, sl], axis=1)))
        if excursion[block] > 0:
            relative[block] = worst / excursion[block]
    return Deviation(values, _stats(values, axes), excursion, relative, predicted,
                     None if predicted is None else _stats(predicted, axes))


def write_csv(result, path):
    """Write t, q, qd, tau, X0, V0, X, X_target and F_int, one row per sample, with a
    header: ``t``, ``q_<joint>``, ``qd_<joint>``, ``tau_<joint>``, ``x0_<c>``, ``v0_<v>``,
    ``x_<c>``, ``x_target_<c>``, ``f_int_<f>``, c, v, f the names of
    :func:`~impgen.sim.taskspace.coords`, ``velocities`` and ``forces`` (x_target NaN
    without a target model). A run with an energy budget adds ``c_<command>`` (applied),
    ``c_request_<command>`` (requested, where the commands vary) and the budget's
    ``H``, ``T``, ``port``, ``motion``, ``excess`` (J, at the arm's measured state), the
    same of the target model, ``H_target`` to ``excess_target``, and ``hold``, the
    hold's predicted share of the arm's excess. A run of the step with a momentum observer
    adds its estimates ``tau_ext_<joint>`` and ``f_ext_<f>`` (the truth is f_int)."""
    joints, task, arm = result.setup.joints, result.setup.task, result.arm
    names = coords(task)
    header = (["t"] + [f"q_{j}" for j in joints] + [f"qd_{j}" for j in joints]
              + [f"tau_{j}" for j in joints] + [f"x0_{c}" for c in names]
              + [f"v0_{c}" for c in velocities(task)] + [f"x_{c}" for c in names]
              + [f"x_target_{c}" for c in names] + [f"f_int_{c}" for c in forces(task)])
    target = result.target.x if result.target is not None else np.full_like(arm.x, np.nan)
    columns = [arm.t, arm.q, arm.qd, arm.tau, arm.x0, arm.v0, arm.x, target, arm.f_int]
    if arm.observed is not None:
        header += [f"tau_ext_{j}" for j in joints] + [f"f_ext_{c}" for c in forces(task)]
        columns += [arm.observed.tau_ext, arm.observed.f_ext]
    if result.budget is not None:
        header += [f"c_{c}" for c in result.command_names]
        columns.append(arm.c)
        if arm.c_request is not None:
            header += [f"c_request_{c}" for c in result.command_names]
            columns.append(arm.c_request)
        for suffix, b in (("", result.budget), ("_target", result.target_budget)):
            header += [name + suffix for name in ("H", "T", "port", "motion", "excess")]
            columns += [b.H, b.T, b.port, b.motion, b.excess]
        header.append("hold")  # the arm's: the zero-order hold's predicted injection
        columns.append(result.budget.hold)
    data = np.column_stack(columns)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for row in data:
            w.writerow([repr(float(v)) for v in row])
    return path
