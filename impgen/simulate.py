"""Closed-loop simulation: the arm under its generated controller, against the target model.

The plant is the arm's own dynamics, eq. (14) ``I·qdd + C + V + S = tau + Jᵀ·F_int`` with
the spec's friction and gravity (``quantities(model)["qdd"]``), integrated by classical
fixed-step RK4. The controller is the generated C, compiled into a cache folder and loaded
by :func:`impgen.load`; it is sampled at ``rate`` Hz with a zero-order hold, as firmware
runs it, or, with ``rate=0``, evaluated at every RK4 stage (continuous control, for
verification). The same scenario is run on the target model alone, eq. (11)
``M·dV/dt = K[X0 − X] + B[V0 − V] + F_int`` in task space (orientation on SO(3)), with the
same environment, and the end-point deviation between the two is reported per task axis.

RK4 step (:func:`rk4_step`): ``h = min(1 ms, 0.02/ω)``, ω the fastest rate of the loop
(target modes with any contact stiffness, joint friction, input pulses), shrunk so that it
divides the control period. At ``h·ω = 0.02`` RK4's relative phase error is
``(h·ω)⁴/120 ≈ 1.3e-9`` per radian, far below the 1e-6 the closed-loop test asks for; the
test halves ``h`` to show it. See docs/simulate.md for the scenarios and tolerances.
"""

import csv
import sys
import time
from dataclasses import dataclass, field

import casadi as cs
import numpy as np

from . import reference
from .contracts import JointKind
from .errors import ImpgenError
from .paths import OutputFile

__all__ = ["SCENARIOS", "Scenario", "Result", "simulate", "make_scenario", "default_q_init",
           "rk4_step", "write_csv", "plot", "add_cli"]

SCENARIOS = ("step", "trajectory", "push", "wall")
H_MAX = 1e-3  # s, largest RK4 step
PHASE = 0.02  # h·ω, RK4 step times the fastest rate of the loop
# scenario defaults (base frame, SI); planar tasks use the first two position components
OFFSET = (0.05, -0.04, 0.03)  # m, step / trajectory displacement of X0
ANGLE = 0.2  # rad, step / trajectory rotation of X0 (about AXIS; about z for planar_pose)
AXIS = (1.0, 2.0, -1.0)  # rotation axis for pose (normalised)
MOVE_START, MOVE_TIME = 0.1, 1.0  # s, minimum-jerk trajectory
PUSH = {"planar": (10.0, -6.0), "planar_pose": (10.0, -6.0, 0.5),
        "position": (10.0, -6.0, 8.0), "pose": (10.0, -6.0, 8.0, 0.3, -0.2, 0.25)}
PUSH_START, PUSH_WIDTH = 0.2, 0.3  # s
WALL = {"gap": 0.03, "depth": 0.03, "k": 5000.0, "b": 20.0, "start": 0.1, "time": 0.5}

_LIN = {"planar": 2, "planar_pose": 2, "position": 3, "pose": 3}  # linear task rows
_AXES = {"planar": ("x", "y"), "planar_pose": ("x", "y", "phi"), "position": ("x", "y", "z"),
         "pose": ("x", "y", "z", "rx", "ry", "rz")}
_COORDS = {"planar": ("x", "y"), "planar_pose": ("x", "y", "phi"), "position": ("x", "y", "z"),
           "pose": ("x", "y", "z", "qw", "qx", "qy", "qz")}
_FORCES = {"planar": ("fx", "fy"), "planar_pose": ("fx", "fy", "tz"),
           "position": ("fx", "fy", "fz"), "pose": ("fx", "fy", "fz", "tx", "ty", "tz")}


# ---------------------------------------------------------------- rotations (numpy)

def _skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _expm(w):
    """Rotation matrix exp([w]×) of the rotation vector ``w`` (Rodrigues)."""
    a = np.linalg.norm(w)
    k = _skew(w)
    if a < 1e-8:
        return np.eye(3) + k + 0.5 * k @ k
    return np.eye(3) + np.sin(a) / a * k + (1.0 - np.cos(a)) / (a * a) * k @ k


def _dexpinv(theta, w):
    """Inverse left Jacobian of SO(3): Θ̇ such that d/dt exp(Θ) = [w]×·exp(Θ)."""
    a = np.linalg.norm(theta)
    c = np.cross(theta, w)
    if a < 1e-4:
        beta = 1.0 / 12.0 + a * a / 720.0
    else:
        beta = (1.0 - 0.5 * a / np.tan(0.5 * a)) / (a * a)
    return w - 0.5 * c + beta * np.cross(theta, c)


def _shepperd(r):
    """Unit quaternion (w, x, y, z), w >= 0, of rotation matrix ``r`` (Shepperd)."""
    tr = np.trace(r)
    i = int(np.argmax([tr, r[0, 0], r[1, 1], r[2, 2]]))
    if i == 0:
        s = 2.0 * np.sqrt(1.0 + tr)
        u = [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
    elif i == 1:
        s = 2.0 * np.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        u = [(r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s]
    elif i == 2:
        s = 2.0 * np.sqrt(1.0 - r[0, 0] + r[1, 1] - r[2, 2])
        u = [(r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 - r[0, 0] - r[1, 1] + r[2, 2])
        u = [(r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s]
    u = np.array(u) / np.linalg.norm(u)
    return -u if u[0] < 0 else u


def _rotvec(r):
    """Rotation vector (angle·axis, angle in [0, π]) of rotation matrix ``r``."""
    u = _shepperd(r)
    s = np.linalg.norm(u[1:])
    return np.zeros(3) if s == 0.0 else u[1:] * (2.0 * np.arctan2(s, u[0]) / s)


def _rot_z(phi):
    c, s = np.cos(phi), np.sin(phi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _wrap(a):
    return np.arctan2(np.sin(a), np.cos(a))


# ---------------------------------------------------------------- task geometry

def _lift(task):
    """6×m matrix P with twist (v, ω) = P·V and task wrench F = Pᵀ·(f, τ)."""
    rows = {"planar": [0, 1], "planar_pose": [0, 1, 5], "position": [0, 1, 2],
            "pose": [0, 1, 2, 3, 4, 5]}[task]
    P = np.zeros((6, len(rows)))
    P[rows, range(len(rows))] = 1.0
    return P


def _coords(task, p, r):
    """Task coordinates X as the C takes them: (m,), or 7 (position, quaternion) for pose."""
    if task == "planar":
        return p[:2].copy()
    if task == "planar_pose":
        return np.array([p[0], p[1], np.arctan2(r[1, 0], r[0, 0])])
    if task == "position":
        return p.copy()
    return np.concatenate([p, _shepperd(r)])


def _difference(task, p_a, r_a, p_b, r_b):
    """A ⊖ B per task axis (task error, docs/conventions.md): linear p_a − p_b (m); planar angle
    wrapped (rad); pose rotation vector of R_a·R_bᵀ (rad, base frame)."""
    lin = p_a[:_LIN[task]] - p_b[:_LIN[task]]
    if task == "planar_pose":
        return np.append(lin, _wrap(np.arctan2(r_a[1, 0], r_a[0, 0])
                                    - np.arctan2(r_b[1, 0], r_b[0, 0])))
    if task == "pose":
        return np.concatenate([lin, _rotvec(r_a @ r_b.T)])
    return lin


class _Fast:
    """Evaluate a ``casadi.Function`` through preallocated buffers (a few µs per call).

    Inputs are copied into fixed arrays; outputs are returned as new flat arrays
    (column-major, as CasADi stores matrices). Sparse outputs are densified first: a
    buffer holds only the structural nonzeros, which would otherwise land out of place.
    """

    def __init__(self, fn):
        if not all(fn.sparsity_out(i).is_dense() for i in range(fn.n_out())):
            args = [cs.MX.sym(fn.name_in(i), fn.sparsity_in(i)) for i in range(fn.n_in())]
            fn = cs.Function(fn.name(), args, [cs.densify(o) for o in fn(*args)])
        self._buf, self._eval = fn.buffer()
        self._args = [np.zeros(fn.numel_in(i)) for i in range(fn.n_in())]
        self._res = [np.zeros(fn.numel_out(i)) for i in range(fn.n_out())]
        for i, a in enumerate(self._args):
            self._buf.set_arg(i, memoryview(a))
        for i, r in enumerate(self._res):
            self._buf.set_res(i, memoryview(r))

    def __call__(self, *args):
        for a, v in zip(self._args, args):
            a[:] = v
        self._eval()
        return [r.copy() for r in self._res]


# ---------------------------------------------------------------- scenarios

class _Move:
    """X0(t), V0(t): from the initial end-point (p, R), a minimum-jerk move of the position by
    ``offset`` and of the orientation by ``angle`` about ``axis`` (base frame) during
    [start, start + duration]; ``duration = 0`` is a step at ``start``."""

    def __init__(self, task, p, r, offset, angle, axis, start, duration):
        self.task, self.p, self.r = task, np.asarray(p, float), np.asarray(r, float)
        lin = _LIN[task]
        self.offset = np.zeros(3)
        self.offset[:lin] = np.asarray(offset, float)[:lin]
        axis = np.array([0.0, 0.0, 1.0]) if task == "planar_pose" else np.asarray(axis, float)
        angle = angle if task in ("planar_pose", "pose") else 0.0
        self.turn = angle * axis / np.linalg.norm(axis)
        self.start, self.duration = float(start), float(duration)
        self._P = _lift(task)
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
        return self.p + s * self.offset, (_expm(s * self.turn) @ self.r if self._turns
                                          else self.r)

    def x0(self, t):
        p, r = self.pose(t)
        if self.task == "planar_pose":  # the angle unwrapped, as the target integrates it
            s, _ = self._s(t)
            phi = np.arctan2(self.r[1, 0], self.r[0, 0]) + s * self.turn[2]
            return np.array([p[0], p[1], phi])
        return _coords(self.task, p, r)

    def v0(self, t):
        _, sd = self._s(t)
        return self._P.T @ np.concatenate([sd * self.offset, sd * self.turn])


@dataclass(frozen=True)
class Scenario:
    """A closed-loop test case, everything in the base frame and SI units.

    ``x0(t)`` and ``v0(t)`` give X0 (as passed to the C: 7 numbers for pose) and V0 (m,);
    ``force`` is a ``casadi.Function`` ``(t, p (3,), twist (6,)) -> F_int (m,)``: the wrench
    of the environment on the tool point given the tool position and twist (v, ω).
    """

    name: str
    q_init: np.ndarray  # (n,), rad or m: the arm starts there, at rest
    x0: object
    v0: object
    force: cs.Function
    description: str
    rate_hint: float = 0.0  # rad/s, fastest rate the inputs introduce (bounds the RK4 step)
    wall: dict = None  # {"point", "normal", "k", "b", "x0_depth"} for the wall scenario
    move: object = None  # the _Move behind x0/v0


def _force_function(m, expr_fn):
    t, p, tw = cs.SX.sym("t"), cs.SX.sym("p", 3), cs.SX.sym("twist", 6)
    f = expr_fn(t, p, tw) if expr_fn else cs.SX.zeros(m, 1)
    return cs.Function("f_int", [t, p, tw], [cs.densify(cs.vec(f))], ["t", "p", "twist"],
                       ["f_int"])


def make_scenario(name, model, q_init, offset=OFFSET, angle=ANGLE, axis=AXIS,
                  move_start=MOVE_START, move_time=MOVE_TIME, push=None, push_start=PUSH_START,
                  push_width=PUSH_WIDTH, push_shape="smooth", wall_normal=None,
                  wall_gap=WALL["gap"], wall_depth=WALL["depth"], k_wall=WALL["k"],
                  b_wall=WALL["b"]):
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
    """
    task, m = model.task, model.m
    q_init = np.array(q_init, dtype=float)
    frame = reference.tool_frame(model, q_init)
    p, r = frame[:3, 3], frame[:3, :3]
    P = cs.DM(_lift(task))
    if name in ("step", "trajectory"):
        move = _Move(task, p, r, offset, angle, axis, 0.0 if name == "step" else move_start,
                     0.0 if name == "step" else move_time)
        what = "a step of X0" if name == "step" else f"a {move_time:g} s minimum-jerk move of X0"
        desc = f"{what} by {np.round(move.offset[:_LIN[task]], 4).tolist()} m"
        if task in ("planar_pose", "pose"):
            desc += f" and {angle:g} rad"
        return Scenario(name, q_init, move.x0, move.v0, _force_function(m, None), desc,
                        move=move)
    if name == "push":
        move = _Move(task, p, r, np.zeros(3), 0.0, axis, 0.0, 0.0)
        peak = np.asarray(PUSH[task] if push is None else push, dtype=float)
        if peak.shape != (m,):
            raise ImpgenError(f"push: the wrench must have {m} components for task {task!r}")
        t0, w = float(push_start), float(push_width)
        if push_shape not in ("smooth", "rect"):
            raise ImpgenError(f"push_shape must be 'smooth' or 'rect', not {push_shape!r}")

        def pulse(t, p_, tw):
            inside = cs.logic_and(t >= t0, t < t0 + w)
            shape = cs.sin(np.pi * (t - t0) / w) ** 2 if push_shape == "smooth" else 1.0
            return cs.if_else(inside, shape, 0.0) * cs.DM(peak)

        desc = f"a {push_shape} {w:g} s pulse of F_int = {peak.tolist()} from t = {t0:g} s"
        return Scenario(name, q_init, move.x0, move.v0, _force_function(m, pulse), desc,
                        rate_hint=2 * np.pi / w, move=move)
    if name == "wall":
        normal = np.zeros(3)
        default = (0.0, 1.0, 0.0) if task in ("planar", "planar_pose") else (0.0, 0.0, 1.0)
        given = np.asarray(default if wall_normal is None else wall_normal, dtype=float)
        normal[:len(given)] = given
        normal /= np.linalg.norm(normal)
        point = p - wall_gap * normal
        move = _Move(task, p, r, -(wall_gap + wall_depth) * normal, 0.0, axis,
                     WALL["start"], WALL["time"])
        n_dm, pt = cs.DM(normal), cs.DM(point)

        def spring(t, p_, tw):
            d = cs.dot(n_dm, pt - p_)
            push_ = cs.fmax(0.0, k_wall * d - b_wall * cs.dot(n_dm, tw[0:3]))
            return cs.mtimes(P.T, cs.vertcat(n_dm * cs.if_else(d > 0, push_, 0.0),
                                             cs.DM.zeros(3, 1)))

        desc = (f"a wall {wall_gap:g} m away (normal {np.round(normal, 4).tolist()}, "
                f"k = {k_wall:g} N/m, b = {b_wall:g} N*s/m); X0 moves {wall_depth:g} m beyond it")
        wall = {"point": point, "normal": normal, "k": float(k_wall), "b": float(b_wall),
                "x0_depth": float(wall_depth)}
        return Scenario(name, q_init, move.x0, move.v0, _force_function(m, spring), desc,
                        wall=wall, move=move)
    raise ImpgenError(f"unknown scenario {name!r}; expected one of {', '.join(SCENARIOS)}")


def _reach(model):
    """A length scale of the arm (m): the sum of joint and tool offsets, at least 0.1 m."""
    total = sum(np.linalg.norm(b.origin[:3, 3]) for b in model.bodies)
    return max(total + np.linalg.norm(model.tool[:3, 3]), 0.1)


def _conditioning(model, q):
    """σ_min/σ_max of J(q), its linear rows divided by the arm's reach."""
    jac = reference.jacobian(model, q).copy()
    jac[:_LIN[model.task]] /= _reach(model)
    sv = np.linalg.svd(jac, compute_uv=False)
    return sv[-1] / sv[0]


def default_q_init(spec, model, samples=256):
    """A documented, deterministic, well-conditioned starting configuration (n,).

    The middle of each joint's limits (0 where a joint has none); if J is poorly
    conditioned there (score below half the best found), the best-conditioned of
    ``samples`` configurations drawn (seed 0) within the middle half of the limits
    (±π/2 for unlimited revolute joints, ±0.1 m for unlimited prismatic ones). The score
    is σ_min/σ_max of J with its linear rows divided by the arm's reach.
    """
    lo, hi = [], []
    for joint, body in zip(spec.joints, model.bodies):
        span = np.pi if body.kind is JointKind.REVOLUTE else 0.2
        lim = joint.limits
        a = lim.lower if lim.lower is not None else -span
        b = lim.upper if lim.upper is not None else span
        lo.append(a)
        hi.append(b)
    lo, hi = np.array(lo, float), np.array(hi, float)
    mid, quarter = 0.5 * (lo + hi), 0.25 * (hi - lo)
    rng = np.random.default_rng(0)
    cands = mid + quarter * rng.uniform(-1.0, 1.0, (samples, model.n))
    scores = [_conditioning(model, q) for q in cands]
    best = int(np.argmax(scores))
    return mid if _conditioning(model, mid) >= 0.5 * scores[best] else cands[best]


# ---------------------------------------------------------------- set-up

@dataclass
class _Setup:
    spec: object
    model: object
    law: str
    function: object  # runtime.Function
    gains: dict  # run-time M/B/K values passed to the C
    target: tuple  # (M, B, K) of the target model, or None
    scenario: Scenario
    rate: float
    h: float
    substeps: int  # RK4 steps per control period (1 in continuous mode)
    rows: int  # recorded samples, including t = 0 and the end
    quantities: dict


def _gain_matrix(value, m):
    value = np.asarray(value, dtype=float)
    if value.ndim == 0:
        return value * np.eye(m)
    if value.shape == (m,):
        return np.diag(value)
    if value.shape == (m, m):
        return value
    raise ImpgenError(f"a gain must be a number, {m} diagonal values or an {m}x{m} matrix")


def _impedance(spec, m, gains):
    """(run-time gains for the C, (M, B, K) of the target or None)."""
    gains = dict(gains or {})
    for key in gains:
        if key not in spec.impedance.runtime:
            raise ImpgenError(f"gain {key} is compiled into the controller; only run-time "
                              f"gains ({', '.join(spec.impedance.runtime) or 'none'}) can be set")
    runtime = {}
    for key in spec.impedance.runtime:
        if key not in gains:
            raise ImpgenError(f"the spec declares {key} a run-time input: give its value "
                              f"(simulate(..., gains={{'{key}': ...}}) or --gain {key}=...)")
        runtime[key] = _gain_matrix(gains[key], m)
    mats = {k: runtime.get(k, getattr(spec.impedance, k)) for k in ("M", "B", "K")}
    target = None
    if mats["M"] is not None:
        target = tuple(np.asarray(mats[k], dtype=float) for k in ("M", "B", "K"))
    return runtime, target


def _companion_rate(M, B, K):
    """Largest |eigenvalue| of M·s² + B·s + K (rad/s)."""
    m = M.shape[0]
    A = np.block([[np.zeros((m, m)), np.eye(m)],
                  [-np.linalg.solve(M, K), -np.linalg.solve(M, B)]])
    return float(np.max(np.abs(np.linalg.eigvals(A))))


def rk4_step(model, law, target, scenario, quantities, rate=0.0):
    """RK4 step (s): ``min(H_MAX, PHASE/ω)``, ω the fastest rate of the loop, then shrunk
    to divide the control period (or 1 s if continuous). ω covers the target's modes (M, B,
    K plus any wall stiffness/damping along its normal), the arm's own apparent mass under
    K and B (for laws that do not impose M), viscous and Coulomb joint friction slopes over
    the smallest eigenvalue of I(q_init), and the inputs' pulses."""
    q = scenario.q_init
    m = model.m
    Iq = np.array(quantities["I"](q))
    rates = [scenario.rate_hint, 1e-9]
    slopes = [b.viscous + b.coulomb / b.eps for b in model.bodies]
    rates.append(max(slopes) / np.linalg.eigvalsh(Iq)[0])
    if target is not None:
        M, B, K = target
        Kw, Bw = np.zeros((m, m)), np.zeros((m, m))
        if scenario.wall is not None:
            nn = _lift(model.task).T @ np.concatenate([scenario.wall["normal"], np.zeros(3)])
            Kw, Bw = scenario.wall["k"] * np.outer(nn, nn), scenario.wall["b"] * np.outer(nn, nn)
        rates.append(_companion_rate(M, B + Bw, K + Kw))
        if law != "impedance":
            J = np.array(quantities["J"](q))
            lam = np.linalg.inv(J @ np.linalg.solve(Iq, J.T))
            rates.append(_companion_rate(lam, B + Bw, K + Kw))
    h = min(H_MAX, PHASE / max(rates))
    period = 1.0 / rate if rate > 0 else 1.0
    return period / np.ceil(period / h * (1 - 1e-12))


# ---------------------------------------------------------------- plant runs

class _Law:
    """The generated C law with this run's fixed inputs (run-time gains) filled in."""

    def __init__(self, function, gains):
        self.fn = function
        self.names = [a["name"] for a in function.inputs]
        self.fixed = {k: v for k, v in gains.items() if k in self.names}

    def __call__(self, q, qd, x0, v0, f):
        values = {"q": q, "qd": qd, "x0": x0, "v0": v0, "f_int": f}
        args = {k: values[k] for k in self.names if k in values}
        return self.fn.call(**args, **self.fixed)


def _arm_force_function(S):
    """casadi (t, q, qd) -> F_int (m,): the environment wrench at the arm's tool point."""
    n = S.model.n
    t, q, qd = cs.SX.sym("t"), cs.SX.sym("q", n), cs.SX.sym("qd", n)
    p = S.quantities["fk"](q)[0]
    tw = cs.mtimes(cs.DM(_lift(S.model.task)), cs.mtimes(S.quantities["J"](q), qd))
    return cs.Function("f_arm", [t, q, qd], [S.scenario.force(t, p, tw)])


def _plant_step(S, env):
    """casadi (t, q, qd, tau) -> (q, qd) after one RK4 step ``S.h`` of eq. (14) with tau held
    and the environment force evaluated at every stage."""
    n, h = S.model.n, S.h
    t, q, qd, tau = cs.SX.sym("t"), cs.SX.sym("q", n), cs.SX.sym("qd", n), cs.SX.sym("tau", n)
    fd = S.quantities["qdd"]

    def acc(tt, qq, vv):
        return fd(qq, vv, tau, env(tt, qq, vv))

    a1 = acc(t, q, qd)
    q2, v2 = q + 0.5 * h * qd, qd + 0.5 * h * a1
    a2 = acc(t + 0.5 * h, q2, v2)
    q3, v3 = q + 0.5 * h * v2, qd + 0.5 * h * a2
    a3 = acc(t + 0.5 * h, q3, v3)
    q4, v4 = q + h * v3, qd + h * a3
    a4 = acc(t + h, q4, v4)
    return cs.Function("plant_step", [t, q, qd, tau],
                       [q + h / 6 * (qd + 2 * v2 + 2 * v3 + v4),
                        qd + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)], {"cse": True})


class _Recorder:
    """Rows of (t, q, qd, tau, status, f_int) and a count of every status seen; raises
    :class:`ImpgenError` when the state stops being finite (a diverged run)."""

    def __init__(self, S):
        n, m, N = S.model.n, S.model.m, S.rows
        self.t, self.q, self.qd = np.zeros(N), np.zeros((N, n)), np.zeros((N, n))
        self.tau, self.f, self.status = np.zeros((N, n)), np.zeros((N, m)), np.zeros(N, int)
        self.counts = {}

    def seen(self, status):
        self.counts[status] = self.counts.get(status, 0) + 1

    def row(self, k, t, q, qd, tau, status, f):
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
            bad = {s: c for s, c in sorted(self.counts.items()) if s != 0}
            raise ImpgenError(f"the simulation diverged at t = {t:.4g} s (non-finite joint "
                              f"state; controller statuses other than 0 so far: {bad or 'none'}"
                              "); try another q_init or a smaller scenario")
        self.t[k], self.q[k], self.qd[k], self.tau[k], self.status[k], self.f[k] = (
            t, q, qd, tau, status, f)


def _run_impgen(S, progress):
    """The impgen plant (eq. 14, RK4) under the C law; returns a :class:`_Recorder`."""
    n = S.model.n
    law, sc = _Law(S.function, S.gains), S.scenario
    env_sym = _arm_force_function(S)
    env, fd = _Fast(env_sym), _Fast(S.quantities["qdd"])
    rec = _Recorder(S)
    q, qd = sc.q_init.copy(), np.zeros(n)
    last = S.rows - 1
    if S.rate > 0:
        period = 1.0 / S.rate
        step = _Fast(_plant_step(S, env_sym))
        for k in range(S.rows):
            t = k * period
            f = env(t, q, qd)[0]
            tau, status = law(q, qd, sc.x0(t), sc.v0(t), f)
            rec.seen(status)
            rec.row(k, t, q, qd, tau, status, f)
            if k < last:
                for i in range(S.substeps):  # the torque is held for the whole period
                    q, qd = step(t + i * S.h, q, qd, tau)
            if progress and k % 20 == 0:
                progress(k / last)
        return rec

    h = S.h

    def stage(t, q, qd):
        f = env(t, q, qd)[0]
        tau, status = law(q, qd, sc.x0(t), sc.v0(t), f)
        rec.seen(status)
        return fd(q, qd, tau, f)[0], tau, status, f

    for k in range(S.rows):
        t = k * h
        a1, tau, status, f = stage(t, q, qd)
        rec.row(k, t, q, qd, tau, status, f)
        if k == last:
            break
        q2, v2 = q + 0.5 * h * qd, qd + 0.5 * h * a1
        a2 = stage(t + 0.5 * h, q2, v2)[0]
        q3, v3 = q + 0.5 * h * v2, qd + 0.5 * h * a2
        a3 = stage(t + 0.5 * h, q3, v3)[0]
        q4, v4 = q + h * v3, qd + h * a3
        a4 = stage(t + h, q4, v4)[0]
        q = q + h / 6 * (qd + 2 * v2 + 2 * v3 + v4)
        qd = qd + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
        if progress and k % 50 == 0:
            progress(k / last)
    return rec


# ---------------------------------------------------------------- the target model

def _run_target(S, t_rows):
    """Eq. (11) alone, from the arm's initial end-point at rest, RK4 with the arm's step
    (Munthe-Kaas RK4 on SO(3) for pose); returns per row (p (3,), R (3×3), V (m,), F (m,))."""
    M, B, K = S.target
    task, m, sc, h = S.model.task, S.model.m, S.scenario, S.h
    Minv, P = np.linalg.inv(M), _lift(task)
    lin = _LIN[task]
    force = _Fast(sc.force)
    frame = reference.tool_frame(S.model, sc.q_init)
    p, r, V = frame[:3, 3].copy(), frame[:3, :3].copy(), np.zeros(m)
    phi, p_start = np.arctan2(r[1, 0], r[0, 0]), p.copy()

    def wrench(t, p_, r_, V_):
        return force(t, p_, P @ V_)[0]

    def accel(t, p_, r_, V_, f):
        p0, r0 = sc.move.pose(t)
        e = _difference(task, p0, r0, p_, r_)
        if task == "planar_pose":  # X0's angle unwrapped vs the target's: wrapped difference
            e[2] = _wrap(sc.x0(t)[2] - np.arctan2(r_[1, 0], r_[0, 0]))
        return Minv @ (K @ e + B @ (sc.v0(t) - V_) + f)

    rows = len(t_rows)
    out_p, out_r = np.zeros((rows, 3)), np.zeros((rows, 3, 3))
    out_v, out_f = np.zeros((rows, m)), np.zeros((rows, m))
    per_row = S.substeps
    for k in range(rows):
        t = t_rows[k]
        out_p[k], out_r[k], out_v[k] = p, r, V
        out_f[k] = wrench(t, p, r, V)
        if k == rows - 1:
            break
        for i in range(per_row):
            ti = t + i * h
            if task == "pose":
                p, r, V = _rkmk4(ti, h, p, r, V, wrench, accel)
            else:
                x = np.append(p[:lin], phi) if task == "planar_pose" else p[:lin]

                def deriv(tt, x_, V_):
                    pp = p_start.copy()  # planar tasks: the tool's z stays put
                    pp[:lin] = x_[:lin]
                    rr = _rot_z(x_[2]) if task == "planar_pose" else np.eye(3)
                    return V_, accel(tt, pp, rr, V_, wrench(tt, pp, rr, V_))

                k1x, k1v = deriv(ti, x, V)
                k2x, k2v = deriv(ti + h / 2, x + h / 2 * k1x, V + h / 2 * k1v)
                k3x, k3v = deriv(ti + h / 2, x + h / 2 * k2x, V + h / 2 * k2v)
                k4x, k4v = deriv(ti + h, x + h * k3x, V + h * k3v)
                x = x + h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
                V = V + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
                p = p_start.copy()
                p[:lin] = x[:lin]
                if task == "planar_pose":
                    phi = x[2]
                    r = _rot_z(phi)
    return out_p, out_r, out_v, out_f


def _rkmk4(t, h, p, r, V, wrench, accel):
    """One Runge–Kutta–Munthe-Kaas (RK4) step of the pose target: p, R ∈ SO(3), V = (v, ω),
    with Ṙ = [ω]×·R (ω in the base frame), R(t + s) = exp(Θ(s))·R, Θ̇ = dexp⁻¹_Θ(ω)."""
    def deriv(tt, theta, p_, V_):
        r_ = _expm(theta) @ r
        a = accel(tt, p_, r_, V_, wrench(tt, p_, r_, V_))
        return V_[:3], _dexpinv(theta, V_[3:]), a

    zero = np.zeros(3)
    dp1, th1, a1 = deriv(t, zero, p, V)
    dp2, th2, a2 = deriv(t + h / 2, h / 2 * th1, p + h / 2 * dp1, V + h / 2 * a1)
    dp3, th3, a3 = deriv(t + h / 2, h / 2 * th2, p + h / 2 * dp2, V + h / 2 * a2)
    dp4, th4, a4 = deriv(t + h, h * th3, p + h * dp3, V + h * a3)
    theta = h / 6 * (th1 + 2 * th2 + 2 * th3 + th4)
    return (p + h / 6 * (dp1 + 2 * dp2 + 2 * dp3 + dp4), _expm(theta) @ r,
            V + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4))


# ---------------------------------------------------------------- result

@dataclass
class Result:
    """One closed-loop run; arrays have one row per recorded sample (every control period,
    or every RK4 step in continuous mode), base frame, SI units.

    ``deviation`` is target ⊖ arm per task axis (:attr:`axes`): position in m, orientation
    in rad (planar angle difference, or the rotation vector of R_target·R_armᵀ).
    ``stats[axis] = (max |dev|, rms dev)``; ``relative[block] = max_t ‖dev_block‖ /
    excursion[block]`` for the blocks "position" and "orientation", the excursion being
    ``max_t ‖X_target(t) ⊖ X_target(0)‖`` of that block. For sampled control,
    ``predicted`` is the first-order hold-delay prediction of ``deviation``
    (:func:`_hold_prediction`).
    """

    spec: str
    law: str
    scenario: str
    description: str
    plant: str
    task: str
    rate: float  # Hz, 0 = continuous
    step: float  # s, RK4 step
    duration: float
    q_init: np.ndarray
    joints: tuple
    axes: tuple
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    status: np.ndarray
    status_counts: dict
    f_int: np.ndarray
    x: np.ndarray  # arm task coordinates (7 for pose)
    x0: np.ndarray  # commanded X0
    p: np.ndarray  # arm tool position (N, 3)
    R: np.ndarray  # arm tool orientation (N, 3, 3)
    x_target: np.ndarray = None
    p_target: np.ndarray = None
    R_target: np.ndarray = None
    f_target: np.ndarray = None
    deviation: np.ndarray = None
    stats: dict = field(default_factory=dict)
    excursion: dict = field(default_factory=dict)
    relative: dict = field(default_factory=dict)
    predicted: np.ndarray = None
    predicted_stats: dict = None
    contact: dict = None
    wall: dict = None
    model: object = field(default=None, repr=False)

    def summary(self):
        """A printable report: set-up, the deviation table, statuses, contact forces."""
        ctl = (f"{self.rate:g} Hz, zero-order hold" if self.rate > 0
               else "continuous (every RK4 stage)")
        lines = [f"{self.spec}: law {self.law}, scenario {self.scenario} ({self.description})",
                 f"plant {self.plant}, RK4 step {self.step * 1e3:.4g} ms, controller {ctl}, "
                 f"{self.duration:g} s",
                 "q_init = [" + ", ".join(f"{v:.4f}" for v in self.q_init) + "]"]
        if self.deviation is None:
            lines.append("no target model: the spec gives no desired inertia M")
        else:
            head = f"{'axis':<6}{'unit':<6}{'max |dev|':>12}{'rms':>12}"
            if self.predicted_stats:
                head += f"{'predicted':>12}"
            lines += ["end-point deviation, target model minus arm:", head]
            for axis in self.axes:
                unit = "rad" if axis in ("phi", "rx", "ry", "rz") else "m"
                mx, rms = self.stats[axis]
                row = f"{axis:<6}{unit:<6}{mx:>12.3e}{rms:>12.3e}"
                if self.predicted_stats:
                    row += f"{self.predicted_stats[axis][0]:>12.3e}"
                lines.append(row)
            for block, rel in self.relative.items():
                unit = "m" if block == "position" else "rad"
                lines.append(f"relative {block} deviation {rel:.3e} "
                             f"(excursion {self.excursion[block]:.4g} {unit})")
            if self.predicted_stats:
                lines.append("predicted: first-order effect of the hold (delay of half a "
                             "period), see docs/simulate.md")
        bad = {k: v for k, v in self.status_counts.items() if k != 0}
        calls = sum(self.status_counts.values())
        lines.append(f"controller calls {calls}, " + (
            "all status 0" if not bad else
            "non-zero statuses " + ", ".join(f"{k}: {v}" for k, v in sorted(bad.items()))))
        if self.contact:
            c = self.contact
            lines.append(f"contact force along the wall normal: arm peak {c['peak']:.4g} N, "
                         f"final {c['final']:.4g} N; target peak {c['target_peak']:.4g} N, "
                         f"final {c['target_final']:.4g} N; static {c['static']:.4g} N")
        return "\n".join(lines)


def _finish(S, rec, p, R, plant):
    """Arm end-point, target run, deviation statistics and predictions → :class:`Result`."""
    task, model = S.model.task, S.model
    rows = len(rec.t)
    x = np.array([_coords(task, p[k], R[k]) for k in range(rows)])
    x0 = np.array([S.scenario.x0(t) for t in rec.t])
    res = Result(model.name, S.law, S.scenario.name, S.scenario.description, plant, task,
                 S.rate, S.h, float(rec.t[-1]), S.scenario.q_init, tuple(
                     b.name for b in model.bodies), _AXES[task], rec.t, rec.q, rec.qd,
                 rec.tau, rec.status, dict(rec.counts), rec.f, x, x0, p, R,
                 wall=S.scenario.wall, model=model)
    if S.target is None:
        return res
    pt, rt, vt, ft = _run_target(S, rec.t)
    res.p_target, res.R_target, res.f_target = pt, rt, ft
    res.x_target = np.array([_coords(task, pt[k], rt[k]) for k in range(rows)])
    if task == "planar_pose":
        res.x_target[:, 2] = np.arctan2(rt[:, 1, 0], rt[:, 0, 0])
    res.deviation = np.array([_difference(task, pt[k], rt[k], p[k], R[k]) for k in range(rows)])
    res.stats, res.excursion, res.relative = _statistics(task, res.deviation, pt, rt)
    if S.rate > 0 and S.law == "impedance":
        res.predicted = _hold_prediction(S, res, vt)
        res.predicted_stats = {a: (float(np.max(np.abs(res.predicted[:, i]))),
                                   float(np.sqrt(np.mean(res.predicted[:, i] ** 2))))
                               for i, a in enumerate(res.axes)}
    if S.scenario.wall is not None:
        res.contact = _contact(S, res)
    return res


def _statistics(task, dev, pt, rt):
    lin = _LIN[task]
    stats = {a: (float(np.max(np.abs(dev[:, i]))), float(np.sqrt(np.mean(dev[:, i] ** 2))))
             for i, a in enumerate(_AXES[task])}
    blocks = {"position": slice(0, lin)}
    excursion = {"position": float(np.max(np.linalg.norm(pt[:, :lin] - pt[0, :lin], axis=1)))}
    if task in ("planar_pose", "pose"):
        blocks["orientation"] = slice(lin, None)
        excursion["orientation"] = float(max(
            np.linalg.norm(_difference(task, pt[k], rt[k], pt[0], rt[0])[lin:])
            for k in range(len(pt))))
    relative = {}
    for block, sl in blocks.items():
        worst = float(np.max(np.linalg.norm(dev[:, sl], axis=1)))
        if excursion[block] > 0:
            relative[block] = worst / excursion[block]
    return stats, excursion, relative


def _hold_prediction(S, res, vt):
    """First-order prediction of the deviation due to the zero-order hold (m,) per row.

    Between samples the C's torque is held: tau_k − tau(t) ≈ −(t − t_k)·τ̇, which adds
    δa = J·I⁻¹·(tau_k − tau(t)) to the end-point acceleration the continuous law would
    impose exactly; its mean over a period is −(T/2)·J·I⁻¹·τ̇ (a delay of half a period).
    The deviation e = X_arm − X_target then obeys the target's error dynamics,
    M·ë + (B + B_env)·ė + (K + K_env)·e = M·δa, with K_env, B_env the environment's
    stiffness and damping (−∂F_int/∂p, −∂F_int/∂V) along the target trajectory; integrated
    here by RK4 over the rows (zero-mean ripple of the hold neglected: O(T²)).
    Returns −e (target ⊖ arm, like :attr:`Result.deviation`).
    """
    M, B, K = S.target
    task, m, T = S.model.task, S.model.m, 1.0 / S.rate
    P, lin = _lift(task), _LIN[task]
    J, I = _Fast(S.quantities["J"]), _Fast(S.quantities["I"])
    n = S.model.n
    taud = np.gradient(res.tau, res.t, axis=0)
    drive = np.array([
        M @ (J(q)[0].reshape(m, n, order="F")
             @ np.linalg.solve(I(q)[0].reshape(n, n, order="F"), -0.5 * T * td))
        for q, td in zip(res.q, taud)])
    t, p, tw = cs.SX.sym("t"), cs.SX.sym("p", 3), cs.SX.sym("tw", 6)
    f = S.scenario.force(t, p, tw)
    jac = _Fast(cs.Function("dF", [t, p, tw], [cs.jacobian(f, p), cs.jacobian(f, tw)]))
    Kt, Bt = [], []
    for k in range(len(res.t)):
        dp, dtw = jac(res.t[k], res.p_target[k], P @ vt[k])
        Ke = np.zeros((m, m))
        Ke[:, :lin] = -dp.reshape(m, 3, order="F")[:, :lin]
        Be = -dtw.reshape(m, 6, order="F") @ P
        Kt.append(K + Ke)
        Bt.append(B + Be)
    Minv = np.linalg.inv(M)

    def deriv(k, e, ed, d):
        return ed, Minv @ (d - Bt[k] @ ed - Kt[k] @ e)

    e, ed = np.zeros(m), np.zeros(m)
    out = np.zeros((len(res.t), m))
    for k in range(len(res.t) - 1):
        out[k] = e
        dm = 0.5 * (drive[k] + drive[k + 1])
        k1 = deriv(k, e, ed, drive[k])
        k2 = deriv(k, e + T / 2 * k1[0], ed + T / 2 * k1[1], dm)
        k3 = deriv(k, e + T / 2 * k2[0], ed + T / 2 * k2[1], dm)
        k4 = deriv(k + 1, e + T * k3[0], ed + T * k3[1], drive[k + 1])
        e = e + T / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        ed = ed + T / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    out[-1] = e
    return -out


def _contact(S, res):
    """Normal contact force (N) of the arm and of the target, and the static estimate:
    the equilibrium of the linear part of K against the wall spring with X0 beyond it."""
    wall, task = S.scenario.wall, S.model.task
    P, lin = _lift(task), _LIN[task]
    n = wall["normal"]

    def normal_force(f):
        return (f @ P.T)[:, :3] @ n

    K = S.target[2][:lin, :lin]
    nl = n[:lin]
    x0 = S.scenario.move.pose(res.t[-1])[0][:lin]
    x_eq = np.linalg.solve(K + wall["k"] * np.outer(nl, nl),
                           K @ x0 + wall["k"] * nl * (nl @ wall["point"][:lin]))
    static = wall["k"] * nl @ (wall["point"][:lin] - x_eq)
    fa, ft = normal_force(res.f_int), normal_force(res.f_target)
    return {"peak": float(fa.max()), "final": float(fa[-1]), "target_peak": float(ft.max()),
            "target_final": float(ft[-1]), "static": float(static)}


# ---------------------------------------------------------------- the API

def simulate(spec_path, law=None, scenario="step", duration=2.0, rate=1000.0, q_init=None,
             step=None, gains=None, plant="impgen", out_dir=None, progress=None,
             **scenario_options):
    """Run ``scenario`` on the arm of ``spec_path`` under its generated ``law``.

    Parameters
    ----------
    spec_path : the spec (YAML); compiled into a cache folder (or ``out_dir``) by
        :func:`impgen.load`.
    law : a law of the spec; default ``impedance`` if the spec has it, else its last law.
    scenario : a name in :data:`SCENARIOS` (options in ``scenario_options``, see
        :func:`make_scenario`) or a :class:`Scenario`.
    duration : s. rate : controller rate in Hz (zero-order hold), 0 for continuous.
    q_init : (n,) starting configuration (default :func:`default_q_init`).
    step : RK4 step in s (default :func:`rk4_step`; rounded to divide the period).
    gains : values of the spec's run-time M, B, K (a number, m diagonal values or m×m).
    plant : ``"impgen"`` (eq. 14 with CasADi) or ``"mujoco"`` (:mod:`impgen.mjcf`).
    progress : optional callable(fraction in [0, 1]).

    Returns a :class:`Result`.
    """
    from . import pipeline
    from .law import quantities as build_quantities
    from .runtime import load

    spec, model = pipeline.check(spec_path)
    if law is None:
        law = "impedance" if "impedance" in spec.laws else spec.laws[-1]
    if law not in spec.laws:
        raise ImpgenError(f"law {law!r} is not generated for {spec.name} "
                          f"(laws: {', '.join(spec.laws)})")
    if rate < 0 or duration <= 0:
        raise ImpgenError("rate must be >= 0 and duration > 0")
    if plant == "mujoco" and rate == 0:
        raise ImpgenError("the MuJoCo plant needs rate > 0: the controller runs between "
                          "MuJoCo steps")
    runtime_gains, target = _impedance(spec, model.m, gains)
    ctl = load(spec_path, out_dir)
    qs = build_quantities(model)
    if isinstance(scenario, Scenario):
        sc = scenario
    else:
        q0 = default_q_init(spec, model) if q_init is None else np.asarray(q_init, float)
        if q0.shape != (model.n,):
            raise ImpgenError(f"q_init must have {model.n} values")
        sc = make_scenario(scenario, model, q0, **scenario_options)
    h = step if step is not None else rk4_step(model, law, target, sc, qs, rate)
    if rate > 0:
        period = 1.0 / rate
        substeps = max(1, int(np.ceil(period / h * (1 - 1e-12))))
        h = period / substeps
        rows = int(round(duration * rate)) + 1
    else:
        substeps = 1
        rows = int(round(duration / h)) + 1
    S = _Setup(spec, model, law, ctl.functions[law], runtime_gains, target, sc, float(rate),
               float(h), substeps, rows, qs)
    if plant == "impgen":
        rec = _run_impgen(S, progress)
        fk = _Fast(qs["fk"])
        poses = [fk(q) for q in rec.q]
        p = np.array([a for a, _ in poses])
        R = np.array([b.reshape(3, 3, order="F") for _, b in poses])
    elif plant == "mujoco":
        from . import mjcf

        rec, p, R = mjcf.run_closed_loop(S, _Law(S.function, S.gains), _Recorder(S), progress)
    else:
        raise ImpgenError(f"plant must be 'impgen' or 'mujoco', not {plant!r}")
    if progress:
        progress(1.0)
    return _finish(S, rec, p, R, plant)


# ---------------------------------------------------------------- output

def write_csv(result, path):
    """Write t, q, qd, tau, X, X_target and F_int, one row per sample, with a header."""
    joints, task = result.joints, result.task
    coords = _COORDS[task]
    header = (["t"] + [f"q_{j}" for j in joints] + [f"qd_{j}" for j in joints]
              + [f"tau_{j}" for j in joints] + [f"x_{c}" for c in coords]
              + [f"x_target_{c}" for c in coords] + [f"f_int_{c}" for c in _FORCES[task]])
    target = result.x_target if result.x_target is not None else np.full_like(result.x, np.nan)
    data = np.column_stack([result.t, result.q, result.qd, result.tau, result.x, target,
                            result.f_int])
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for row in data:
            w.writerow([repr(float(v)) for v in row])
    return path


def _relative_orientation(R):
    return np.array([_rotvec(R[k] @ R[0].T) for k in range(len(R))])


def plot(result, path):
    """PNG of the run: end-point achieved vs target (and X0), deviation, joint torques,
    interface force, joint positions, and the arm drawn at a few instants (planar tasks) or
    the end-point path in 3-D."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    r, task, t = result, result.task, result.t
    lin = _LIN[task]
    fig = plt.figure(figsize=(15, 9))
    fig.suptitle(f"{r.spec}: law {r.law}, scenario {r.scenario}, "
                 + (f"{r.rate:g} Hz hold" if r.rate > 0 else "continuous control")
                 + f", plant {r.plant}")
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]

    ax = fig.add_subplot(2, 3, 1)
    start = r.p[0]
    for i in range(lin):
        c = colors[i % len(colors)]
        ax.plot(t, r.p[:, i] - start[i], color=c, label=f"{'xyz'[i]} arm")
        if r.p_target is not None:
            ax.plot(t, r.p_target[:, i] - start[i], "--", color=c, label=f"{'xyz'[i]} target")
        ax.plot(t, r.x0[:, i] - start[i], ":", color=c, lw=1)
    ax.set(title="end-point displacement (dashed: target, dotted: X0)", xlabel="t [s]",
           ylabel="m, from the start")
    ax.legend(fontsize=7)
    if task in ("planar_pose", "pose"):
        ax2 = ax.twinx()
        ang = (np.unwrap(r.x[:, 2])[:, None] if task == "planar_pose"
               else _relative_orientation(r.R))
        names = ["phi"] if task == "planar_pose" else ["rx", "ry", "rz"]
        for i, nm in enumerate(names):
            c = colors[(lin + i) % len(colors)]
            ax2.plot(t, ang[:, i], color=c, alpha=0.6, label=f"{nm} arm")
            if r.R_target is not None:
                tang = (np.unwrap(r.x_target[:, 2])[:, None] if task == "planar_pose"
                        else _relative_orientation(r.R_target))
                ax2.plot(t, tang[:, i], "--", color=c, alpha=0.6)
        ax2.set_ylabel("rad (orientation change)")
        ax2.legend(fontsize=7, loc="lower right")

    ax = fig.add_subplot(2, 3, 2)
    if r.deviation is not None:
        for i, a in enumerate(r.axes):
            ax.plot(t, r.deviation[:, i], label=a)
            if r.predicted is not None:
                ax.plot(t, r.predicted[:, i], ":", color=colors[i % len(colors)])
        ax.legend(fontsize=7)
        ax.set(title="deviation, target minus arm" + (" (dotted: predicted)" if
                                                      r.predicted is not None else ""),
               xlabel="t [s]", ylabel="m, rad")
    else:
        ax.set(title="no target model (no M in the spec)")

    ax = fig.add_subplot(2, 3, 3)
    for j, name in enumerate(r.joints):
        ax.plot(t, r.tau[:, j], label=name)
    ax.set(title="joint torques T_act", xlabel="t [s]", ylabel="N*m or N")
    ax.legend(fontsize=7)

    ax = fig.add_subplot(2, 3, 4)
    for i, name in enumerate(_FORCES[task]):
        ax.plot(t, r.f_int[:, i], label=f"{name} arm")
        if r.f_target is not None:
            ax.plot(t, r.f_target[:, i], "--", color=colors[i % len(colors)])
    ax.set(title="interface force F_int (dashed: target)", xlabel="t [s]",
           ylabel="N or N*m")
    ax.legend(fontsize=7)

    ax = fig.add_subplot(2, 3, 5)
    for j, name in enumerate(r.joints):
        ax.plot(t, r.q[:, j], label=name)
    ax.set(title="joint positions q", xlabel="t [s]", ylabel="rad or m")
    ax.legend(fontsize=7)

    if task in ("planar", "planar_pose"):
        ax = fig.add_subplot(2, 3, 6)
        snaps = _snapshots(r.p)
        for k in snaps:
            pts = _arm_points(r.model, r.q[k])
            ax.plot(pts[:, 0], pts[:, 1], "o-", alpha=0.3 + 0.7 * k / (len(t) - 1),
                    color="k", lw=2, ms=4)
        ax.plot(r.p[:, 0], r.p[:, 1], color=colors[0], label="end-point")
        if r.p_target is not None:
            ax.plot(r.p_target[:, 0], r.p_target[:, 1], "--", color=colors[1], label="target")
        if r.wall is not None:
            _draw_wall(ax, r.wall)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set(title="arm at t = " + ", ".join(f"{t[k]:.2g}" for k in snaps) + " s",
            xlabel="x [m]", ylabel="y [m]")
        ax.legend(fontsize=7)
    else:
        ax = fig.add_subplot(2, 3, 6, projection="3d")
        ax.plot(r.p[:, 0], r.p[:, 1], r.p[:, 2], label="end-point")
        if r.p_target is not None:
            ax.plot(r.p_target[:, 0], r.p_target[:, 1], r.p_target[:, 2], "--",
                    label="target")
        ax.set(title="end-point path", xlabel="x", ylabel="y", zlabel="z")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _snapshots(p, count=5):
    """Row indices at equal shares of the end-point's path length (first and last row)."""
    path = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    if path[-1] == 0.0:
        return np.linspace(0, len(p) - 1, count).astype(int)
    return np.searchsorted(path, np.linspace(0.0, path[-1], count)).clip(0, len(p) - 1)


def _arm_points(model, q):
    """Base, joint origins and tool point (k×3) at configuration q, base frame."""
    frames = reference.link_frames(model, q)
    pts, parent = [np.zeros(3)], np.eye(4)
    for body, frame in zip(model.bodies, frames):
        pts.append((parent @ body.origin)[:3, 3])
        parent = frame
    pts.append(frames[-1][:3, 3])
    pts.append((frames[-1] @ model.tool)[:3, 3])
    return np.array(pts)


def _draw_wall(ax, wall):
    n, pt = wall["normal"], wall["point"]
    tangent = np.array([-n[1], n[0], 0.0])
    ends = np.array([pt - 0.2 * tangent, pt + 0.2 * tangent])
    ax.plot(ends[:, 0], ends[:, 1], color="brown", lw=3, label="wall")


# ---------------------------------------------------------------- CLI

class _Progress:
    """A percentage line on stderr, shown only once a run has taken more than a second."""

    def __init__(self, stream=sys.stderr):
        self.stream, self.start, self.shown = stream, time.monotonic(), -1

    def __call__(self, fraction):
        pct = int(100 * fraction)
        if time.monotonic() - self.start < 1.0 or pct == self.shown:
            return
        if self.stream.isatty():
            self.stream.write(f"\rsimulate: {pct:3d}%")
            if pct >= 100:
                self.stream.write("\n")
        elif pct % 10 == 0:
            self.stream.write(f"simulate: {pct}%\n")
        self.stream.flush()
        self.shown = pct


def _floats(text):
    return [float(v) for v in text.split(",")]


def _gain_arg(text):
    key, _, value = text.partition("=")
    if key not in ("M", "B", "K") or not value:
        raise ValueError(text)
    vals = _floats(value)
    return key, vals[0] if len(vals) == 1 else vals


def add_cli(subparsers):
    """Register ``impgen simulate``."""
    p = subparsers.add_parser(
        "simulate", help="closed-loop simulation of the arm under its generated controller",
        description="Simulate the arm (eq. 14, RK4) under the generated C law and compare "
                    "its end-point with the target model (eq. 11). See docs/simulate.md.")
    p.add_argument("spec")
    p.add_argument("--law", help="law to run (default: impedance if generated)")
    p.add_argument("--scenario", default="step", choices=SCENARIOS)
    p.add_argument("--duration", type=float, default=2.0, help="s (default 2)")
    p.add_argument("--rate", type=float, default=1000.0,
                   help="controller rate in Hz, zero-order hold; 0 = every RK4 stage")
    p.add_argument("--step", type=float, help="RK4 step in s (default: automatic)")
    p.add_argument("--q-init", type=_floats, help="starting joint positions, comma-separated")
    p.add_argument("--gain", type=_gain_arg, action="append", default=[],
                   help="run-time gain, e.g. K=400 or B=20,20 (diagonal)")
    p.add_argument("--plant", default="impgen", choices=("impgen", "mujoco"))
    p.add_argument("--plot", type=OutputFile, help="write a PNG figure")
    p.add_argument("--csv", type=OutputFile, help="write the samples as CSV")
    p.set_defaults(func=_cli)


def _cli(args):
    result = simulate(args.spec, law=args.law, scenario=args.scenario, duration=args.duration,
                      rate=args.rate, q_init=args.q_init, step=args.step,
                      gains=dict(args.gain), plant=args.plant, progress=_Progress())
    print(result.summary())
    if args.csv:
        print(f"wrote {write_csv(result, args.csv)}")
    if args.plot:
        print(f"wrote {plot(result, args.plot)}")
    return 0
