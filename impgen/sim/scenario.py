"""Scenarios of the closed loop: X0(t), V0(t), the environment wrench F_int, and the default
starting configuration. Everything is in the base frame, SI units (docs/simulate.md)."""

from dataclasses import dataclass, replace

import casadi as cs
import numpy as np

from ..verify import reference
from ..contracts import Task
from ..spec import sampling
from ..errors import ImpgenError
from ..spec.commands import outside
from ..arm.geometry import expm, planar_angle
from .taskspace import lift, task_x
from .trajectory import Sampled

__all__ = ["SCENARIOS", "OFFSET", "ANGLE", "AXIS", "MOVE_START", "MOVE_TIME", "PUSH",
           "PUSH_START", "PUSH_WIDTH", "WALL", "Move", "Scenario", "make_scenario",
           "default_q_init"]

SCENARIOS = ("step", "trajectory", "push", "wall", "free", "pump", "pump_wall")
MOVES = ("step", "trajectory", "pump", "pump_wall")  # they make X0 themselves
# planar tasks use the first two position components
OFFSET = (0.05, -0.04, 0.03)  # m, step / trajectory displacement of X0
ANGLE = 0.2  # rad, step / trajectory rotation of X0 (about AXIS; about z for planar_pose)
AXIS = (1.0, 2.0, -1.0)  # rotation axis for pose (normalised)
MOVE_START, MOVE_TIME = 0.1, 1.0  # s, minimum-jerk trajectory
PUSH = {Task.PLANAR: (10.0, -6.0), Task.PLANAR_POSE: (10.0, -6.0, 0.5),  # N, N*m
        Task.POSITION: (10.0, -6.0, 8.0), Task.POSE: (10.0, -6.0, 8.0, 0.3, -0.2, 0.25)}
PUSH_START, PUSH_WIDTH = 0.2, 0.3  # s
WALL = {"gap": 0.03, "depth": 0.03, "k": 5000.0, "b": 20.0, "start": 0.1, "time": 0.5}


class Move:
    """X0(t), V0(t): from the initial end-point (p, R), a minimum-jerk move of the position by
    ``offset`` and of the orientation by ``angle`` about ``axis`` (base frame) during
    [start, start + duration]; ``duration = 0`` is a step at ``start``."""

    def __init__(self, task, p, r, offset, angle, axis, start, duration):
        self.task, self.p, self.r = task, np.asarray(p, float), np.asarray(r, float)
        lin = task.linear
        self.offset = np.zeros(3)
        self.offset[:lin] = np.asarray(offset, float)[:lin]
        axis = np.array([0.0, 0.0, 1.0]) if task.planar else np.asarray(axis, float)
        angle = angle if task.angular else 0.0
        self.turn = angle * axis / np.linalg.norm(axis)
        self.start, self.duration = float(start), float(duration)
        self._P = lift(task)
        self._turns = bool(np.any(self.turn))

    def _s(self, t):
        if self.duration <= 0.0:
            return (1.0 if t >= self.start else 0.0), 0.0
        tau = min(max((t - self.start) / self.duration, 0.0), 1.0)
        s = tau ** 3 * (10.0 - 15.0 * tau + 6.0 * tau * tau)
        sd = 30.0 * tau * tau * (1.0 - tau) ** 2 / self.duration
        return s, sd

    def pose(self, t):
        """Commanded position (3,) and orientation (3×3) at time t."""
        s, _ = self._s(t)
        return self.p + s * self.offset, (expm(s * self.turn) @ self.r if self._turns
                                          else self.r)

    def x0(self, t):
        """X0 as the C takes it (task.nx,); a planar angle is unwrapped, as the target
        integrates it."""
        p, r = self.pose(t)
        x = task_x(self.task, p, r)
        if self.task.planar and self.task.angular:
            x[2] = planar_angle(self.r) + self._s(t)[0] * self.turn[2]
        return x

    def v0(self, t):
        """V0 (task.m,): the move's twist in task rows."""
        _, sd = self._s(t)
        return self._P.T @ np.concatenate([sd * self.offset, sd * self.turn])


@dataclass(frozen=True)
class Scenario:
    """A closed-loop test case, everything in the base frame and SI units.

    ``move`` gives X0(t) (``move.x0``: 7 numbers for pose) and V0(t) (``move.v0``, m,), and
    the commanded pose (``move.pose``: p (3,), R (3×3)): a :class:`Move` or a
    :class:`~impgen.sim.trajectory.Sampled` trajectory;
    ``force`` is a ``casadi.Function`` ``(t, p (3,), twist (6,)) -> F_int (m,)``: the wrench
    of the environment on the tool point given the tool position and twist (v, ω).
    """

    name: str
    q_init: np.ndarray  # (n,), rad or m: the arm starts there, at rest
    move: Move
    force: cs.Function
    description: str
    rate_hint: float = 0.0  # rad/s, fastest rate the inputs introduce (bounds the step)
    wall: dict = None  # {"point", "normal", "k", "b", "x0_depth"} for the wall scenarios
    pump: dict = None  # {"index", "name", "low", "high"}: the command the pump switches

    def x0(self, t):
        return self.move.x0(t)

    def v0(self, t):
        return self.move.v0(t)


def _force_function(m, expr_fn):
    t, p, tw = cs.SX.sym("t"), cs.SX.sym("p", 3), cs.SX.sym("twist", 6)
    f = expr_fn(t, p, tw) if expr_fn else cs.SX.zeros(m, 1)
    return cs.Function("f_int", [t, p, tw], [cs.densify(cs.vec(f))], ["t", "p", "twist"],
                       ["f_int"])


def _check_options(m, lin, offset, angle, push, push_start, push_width, wall_gap, wall_depth,
                   k_wall, b_wall):
    """ImpgenError unless the scenario options are usable numbers (units as
    :func:`make_scenario` says)."""
    def number(name, v, low=-np.inf, strict=False, what="finite"):
        v = float(v)
        if not np.isfinite(v) or v < low or (strict and v == low):
            raise ImpgenError(f"{name} must be {what}, not {v:g}")

    offset = np.asarray(offset, dtype=float).reshape(-1)
    if offset.size not in (lin, 3) or not np.all(np.isfinite(offset)):
        raise ImpgenError(f"offset must be {lin}{' or 3' if lin < 3 else ''} finite numbers "
                          f"(m), not {offset.tolist()}")
    number("angle", angle)
    if push is not None:
        push = np.asarray(push, dtype=float).reshape(-1)
        if push.shape != (m,) or not np.all(np.isfinite(push)):
            raise ImpgenError(f"push must be {m} finite numbers (N, then N*m), not "
                              f"{push.tolist()}")
    number("push_start", push_start)
    number("push_width", push_width, 0.0, True, "positive (s)")
    number("wall_gap", wall_gap, 0.0, False, "a distance >= 0 (m)")
    number("wall_depth", wall_depth)
    number("k_wall (the wall stiffness)", k_wall, 0.0, True, "positive (N/m)")
    number("b_wall (the wall damping)", b_wall, 0.0, False, ">= 0 (N*s/m)")


def make_scenario(name, model, q_init, offset=OFFSET, angle=ANGLE, axis=AXIS,
                  move_start=MOVE_START, move_time=MOVE_TIME, push=None, push_start=PUSH_START,
                  push_width=PUSH_WIDTH, push_shape="smooth", wall_normal=None,
                  wall_gap=WALL["gap"], wall_depth=WALL["depth"], k_wall=WALL["k"],
                  b_wall=WALL["b"], trajectory=None, commands=(), pump_low=None,
                  pump_high=None):
    """The scenario ``name`` (one of :data:`SCENARIOS`) for ``model`` starting at ``q_init``.

    - ``step``: X0 jumps at t = 0 from the initial end-point by ``offset`` (m) and, for
      orientation tasks, by ``angle`` (rad) about ``axis``; V0 = 0.
    - ``trajectory``: the same displacement as a minimum-jerk move over
      [move_start, move_start + move_time], with its V0.
    - ``push``: X0 fixed; an external wrench ``push`` (m,; default :data:`PUSH`) on the
      end-point, a sin² pulse (``push_shape="smooth"``) or a rectangle (``"rect"``) from
      ``push_start`` lasting ``push_width`` s.
    - ``wall``: a plane ``wall_gap`` m from the initial end-point, normal ``wall_normal``
      (pointing out of the wall; default +y for planar tasks, +z otherwise) pushes back
      with ``F = n·max(0, k_wall·d + b_wall·ḋ)`` at penetration d > 0; X0 moves by
      minimum jerk over [0.1, 0.6] s to ``wall_depth`` m beyond the wall surface.
    - ``free``: X0 held at the start, no environment.
    - ``pump``: X0 as for ``step``; the first of the spec's ``commands`` (Command) switched
      to ``pump_high`` while the spring gives energy back, to ``pump_low`` while it stores
      it (default the command's max and min). ``pump_wall``: against the wall's wall, X0
      stepped at t = 0 to ``wall_depth`` beyond it (and by ``angle``).

    With a ``trajectory`` (a checked :class:`~impgen.sim.trajectory.Trajectory`), X0 and V0
    are the trajectory's instead of the scenario's (``free``, ``push`` or ``wall``; the
    step and trajectory scenarios are only a motion of X0, so they refuse one), and its
    f_ext is added to the environment's F_int.
    """
    task, m = model.task, model.m
    _check_options(m, task.linear, offset, angle, push, push_start, push_width, wall_gap,
                   wall_depth, k_wall, b_wall)
    q_init = np.array(q_init, dtype=float)
    frame = reference.tool_frame(model, q_init)
    p, r = frame[:3, 3], frame[:3, :3]
    if trajectory is not None:
        if name in MOVES:
            raise ImpgenError(f"the {name} scenario moves X0 itself; with a trajectory the "
                              "scenario is free, push or wall (its environment)")
        if name not in SCENARIOS:
            raise ImpgenError(f"unknown scenario {name!r}; expected one of "
                              f"{', '.join(SCENARIOS)}")
        sampled = Sampled(task, trajectory, p, r)
        sc = make_scenario(name, model, q_init, axis=axis, push=push, push_start=push_start,
                           push_width=push_width, push_shape=push_shape,
                           wall_normal=wall_normal, wall_gap=wall_gap, wall_depth=wall_depth,
                           k_wall=k_wall, b_wall=b_wall)
        return _following(sc, sampled, m)
    if name == "free":
        return Scenario(name, q_init, Move(task, p, r, np.zeros(3), 0.0, axis, 0.0, 0.0),
                        _force_function(m, None), "X0 held at the start")
    if name in ("step", "trajectory"):
        step = name == "step"
        move = Move(task, p, r, offset, angle, axis, 0.0 if step else move_start,
                    0.0 if step else move_time)
        return Scenario(name, q_init, move, _force_function(m, None), _moved(move, step, angle))
    if name == "push":
        return _push(model, q_init, Move(task, p, r, np.zeros(3), 0.0, axis, 0.0, 0.0),
                     push, push_start, push_width, push_shape)
    if name == "wall":
        return _wall(model, q_init, p, r, axis, wall_normal, wall_gap, wall_depth, k_wall,
                     b_wall)
    if name in ("pump", "pump_wall"):
        wall = (wall_normal, wall_gap, wall_depth, k_wall, b_wall)
        return _pumped(_pump_move(name, model, q_init, p, r, offset, angle, axis, wall),
                       commands, pump_low, pump_high)
    raise ImpgenError(f"unknown scenario {name!r}; expected one of {', '.join(SCENARIOS)}")


def _following(sc, sampled, m):
    """Scenario ``sc`` (free, push or wall) with the X0 and V0 of ``sampled`` (a
    :class:`Sampled` trajectory) and its f_ext added to the environment's F_int."""
    env = sc.force
    force = _force_function(m, lambda t, p, tw: env(t, p, tw) + sampled.f_ext(t))
    what = sampled.describe()
    desc = what if sc.name == "free" else f"{sc.description.split('; X0')[0]}; {what}"
    return replace(sc, move=sampled, force=force, description=desc)


def _moved(move, step, angle):
    """The description of a ``step`` of X0 or a minimum-jerk ``move`` of it."""
    task = move.task
    what = "a step of X0" if step else f"a {move.duration:g} s minimum-jerk move of X0"
    desc = f"{what} by {np.round(move.offset[:task.linear], 4).tolist()} m"
    return desc + (f" and {angle:g} rad" if task.angular else "")


def _push(model, q_init, move, push, t0, w, shape):
    m = model.m
    peak = np.asarray(PUSH[model.task] if push is None else push, dtype=float)
    if peak.shape != (m,):
        raise ImpgenError(f"push: the wrench must have {m} components for task {model.task!r}")
    t0, w = float(t0), float(w)
    if shape not in ("smooth", "rect"):
        raise ImpgenError(f"push_shape must be 'smooth' or 'rect', not {shape!r}")

    def pulse(t, p_, tw):
        inside = cs.logic_and(t >= t0, t < t0 + w)
        level = cs.sin(np.pi * (t - t0) / w) ** 2 if shape == "smooth" else 1.0
        return cs.if_else(inside, level, 0.0) * cs.DM(peak)

    desc = f"a {shape} {w:g} s pulse of F_int = {peak.tolist()} from t = {t0:g} s"
    return Scenario("push", q_init, move, _force_function(m, pulse), desc,
                    rate_hint=2 * np.pi / w)


def _pump_move(name, model, q_init, p, r, offset, angle, axis, wall):
    """The pump's X0 and environment: a step (``pump``) or the wall's (``pump_wall``,
    ``wall`` its normal, gap, depth, k and b)."""
    if name == "pump":
        move = Move(model.task, p, r, offset, angle, axis, 0.0, 0.0)
        return Scenario(name, q_init, move, _force_function(model.m, None),
                        _moved(move, True, angle))
    return replace(_wall(model, q_init, p, r, axis, *wall, angle), name=name)


def _pumped(sc, commands, low, high):
    """``sc`` with the pump on the first of ``commands``: low and high checked (finite,
    low < high, within the command's range; the range's ends by default)."""
    if not commands:
        raise ImpgenError("the pump switches the spec's first command, and the spec declares "
                          "none (docs/spec.md, commands)")
    cmd = commands[0]
    low = cmd.low if low is None else float(low)
    high = cmd.high if high is None else float(high)
    if low is None or high is None:
        raise ImpgenError(f"command {cmd.name} has an open range: give the pump's values "
                          "(--pump-low, --pump-high)")
    for value in (low, high):
        if outside(cmd, value):
            raise ImpgenError(f"pump: {outside(cmd, value)}")
    if not low <= high:
        raise ImpgenError(f"pump: the low value {low:g} is above the high one {high:g}")
    desc = (f"{sc.description}; {cmd.name} pumped: {high:g} while the spring gives energy "
            f"back, {low:g} while it stores it")
    return replace(sc, description=desc, pump={"index": 0, "name": cmd.name, "low": low,
                                               "high": high})


def _wall(model, q_init, p, r, axis, wall_normal, gap, depth, k_wall, b_wall, angle=None):
    """The wall scenario (``angle`` None), or the pump's: X0 stepped at t = 0 to ``depth``
    beyond the wall and by ``angle`` about ``axis``."""
    task = model.task
    normal = np.zeros(3)
    default = (0.0, 1.0, 0.0) if task.planar else (0.0, 0.0, 1.0)
    given = np.asarray(default if wall_normal is None else wall_normal, dtype=float)
    normal[:len(given)] = given
    normal /= np.linalg.norm(normal)
    point = p - gap * normal
    if angle is None:
        move = Move(task, p, r, -(gap + depth) * normal, 0.0, axis, WALL["start"],
                    WALL["time"])
    else:
        move = Move(task, p, r, -(gap + depth) * normal, angle, axis, 0.0, 0.0)
    n_dm, pt, P = cs.DM(normal), cs.DM(point), cs.DM(lift(task))

    def spring(t, p_, tw):
        d = cs.dot(n_dm, pt - p_)
        push_ = cs.fmax(0.0, k_wall * d - b_wall * cs.dot(n_dm, tw[0:3]))
        return cs.mtimes(P.T, cs.vertcat(n_dm * cs.if_else(d > 0, push_, 0.0),
                                         cs.DM.zeros(3, 1)))

    desc = (f"a wall {gap:g} m away (normal {np.round(normal, 4).tolist()}, "
            f"k = {k_wall:g} N/m, b = {b_wall:g} N*s/m); X0 "
            + (f"moves {depth:g} m beyond it" if angle is None else
               f"steps {depth:g} m beyond it" + (f" and {angle:g} rad" if task.angular
                                                 else "")))
    wall = {"point": point, "normal": normal, "k": float(k_wall), "b": float(b_wall),
            "x0_depth": float(depth)}
    return Scenario("wall", q_init, move, _force_function(model.m, spring), desc, wall=wall)


def _reach(model):
    """A length scale of the arm (m): the sum of joint and tool offsets, at least 0.1 m."""
    total = sum(np.linalg.norm(b.origin[:3, 3]) for b in model.bodies)
    return max(total + np.linalg.norm(model.tool[:3, 3]), 0.1)


def _conditioning(model, q):
    """σ_min/σ_max of J(q), its linear rows divided by the arm's reach."""
    jac = reference.jacobian(model, q).copy()
    jac[:model.task.linear] /= _reach(model)
    sv = np.linalg.svd(jac, compute_uv=False)
    return sv[-1] / sv[0]


def default_q_init(spec, model, samples=256):
    """A documented, deterministic, well-conditioned starting configuration (n,).

    The middle of each joint's range (:func:`impgen.spec.sampling.joint_ranges`: its
    limits, 0 where a joint has none); if J is poorly conditioned there (score below half
    the best found), the best-conditioned of ``samples`` configurations drawn (seed 0)
    within the middle half of the ranges (±π/2 for unlimited revolute joints, ±0.1 m for
    unlimited prismatic ones). The score is σ_min/σ_max of J with its linear rows divided
    by the arm's reach.
    """
    lo, hi = sampling.joint_ranges(spec)
    mid, quarter = sampling.middle(spec), 0.25 * (hi - lo)
    rng = np.random.default_rng(0)
    cands = mid + quarter * rng.uniform(-1.0, 1.0, (samples, model.n))
    scores = [_conditioning(model, q) for q in cands]
    best = int(np.argmax(scores))
    return mid if _conditioning(model, mid) >= 0.5 * scores[best] else cands[best]
