"""Independent implementation of the stateful step ``<name>_step`` (numpy, float64), for
the tests: the command filter, the energy tank, the torque-rate limit and the statuses as
docs/conventions.md ("The stateful step") states them, around :func:`reference.impedance`.

It imports nothing of impgen but :mod:`impgen.verify.reference`, its expression
interpreter :mod:`impgen.verify.refexpr` and the momentum observer of
:mod:`impgen.verify.refobserver`, and keeps its own status codes, its own state (a
dict of named numpy arrays, compared with the C's fields by name), and its own ways to
the quantities: the parameters' change of energy from the potential's values (the
commands' slopes by differences of the potential where it is affine in them), whether it
is affine from the expression's syntax tree, the pivots of the angular block's LDLᵀ from
ratios of leading principal minors.

``params`` is the reference's (M, B, K, runtime, commands, gravity_compensation,
singular_threshold, hold_damping, torque_limits; a run-time gain is overwritten per call);
``stages`` has ``energy_tank`` (``initial``, ``low``, ``high`` or None),
``torque_rate_limit`` (n numbers or None), ``command_filter`` and ``max_dt`` (s or None),
and may have ``observer`` (``gain``, n numbers in 1/s, and ``feed``; or None).
"""

import ast
import math

import numpy as np

from . import reference, refexpr, refobserver

__all__ = ["RefStep", "OK", "NONFINITE_INPUT", "SINGULAR", "NONFINITE_OUTPUT", "SATURATED",
           "TANK_LIMITED", "RATE_LIMITED", "BAD_DT", "BAD_STATE", "BISECTIONS"]

OK, NONFINITE_INPUT, SINGULAR, NONFINITE_OUTPUT, SATURATED = 0, 1, 4, 5, 8
TANK_LIMITED, RATE_LIMITED, BAD_DT, BAD_STATE = 9, 10, 11, 12
BISECTIONS = 16
GAIN_TOLERANCE = 1e-5


def _get(obj, key, default=None):
    return obj.get(key, default) if isinstance(obj, dict) else getattr(obj, key, default)


def _degree(node, names):
    """Polynomial degree of an expression node in the command ``names`` (inf: not one)."""
    if isinstance(node, ast.Expression):
        return _degree(node.body, names)
    if isinstance(node, ast.Name):
        return 1 if node.id in names else 0
    if isinstance(node, (ast.Constant, ast.Subscript)):
        return 0
    if isinstance(node, ast.UnaryOp):
        return _degree(node.operand, names)
    if isinstance(node, ast.BinOp):
        a, b = _degree(node.left, names), _degree(node.right, names)
        if isinstance(node.op, (ast.Add, ast.Sub)):
            return max(a, b)
        if isinstance(node.op, ast.Mult):
            return a + b
        if isinstance(node.op, ast.Div):
            return a if b == 0 else math.inf
        p = refexpr.value(ast.unparse(node.right), {})  # x ** p, p a constant
        return 0 if a == 0 else (a * p if float(p).is_integer() and p >= 0 else math.inf)
    return 0 if all(_degree(arg, names) == 0 for arg in node.args) else math.inf


def _pivots(a):
    """The pivots of the LDLᵀ of symmetric ``a``: ratios of its leading principal minors."""
    minors = [1.0] + [np.linalg.det(a[:k, :k]) for k in range(1, len(a) + 1)]
    return [minors[k + 1] / minors[k] if minors[k] != 0 else -math.inf
            for k in range(len(a))]


class RefStep:
    """The step of an arm ``model`` with the reference's ``params`` and ``stages``, around
    ``law`` (a function with :func:`reference.impedance`'s arguments and results, which it
    is by default; a test may pass a compiled stateless law, itself checked against the
    reference, to run long traces fast)."""

    def __init__(self, model, params, stages, law=None):
        self.model, self.params, self.stages = model, params, stages
        self.law = law or reference.impedance
        self.commands = tuple(_get(params, "commands", ()) or ())
        self.runtime = tuple(_get(params, "runtime", ()) or ())
        K, B = _get(params, "K"), _get(params, "B")
        texts = [getattr(x, "text", x) for x in K.exprs] if hasattr(K, "exprs") else []
        used = set().union(*(refexpr.names(t) for t in texts)) if texts else set()
        self.k_commands = bool(used) and "K" not in self.runtime
        names = {c.name for c in self.commands}
        self.affine = all(_degree(ast.parse(t, mode="eval"), names) <= 1 for t in texts)
        reads = set(used)
        if hasattr(B, "exprs"):
            reads |= set().union(*(refexpr.names(getattr(x, "text", x)) for x in B.exprs))
        self.reads_c = bool(reads)
        self.gains = [k for k in ("M", "B", "K") if k in self.runtime]
        self.refills = stages.energy_tank is not None and not (
            hasattr(B, "kind") and B.kind != "matrix")
        self.defaults = np.array([c.default for c in self.commands], dtype=float)
        obs = getattr(stages, "observer", None)
        self.observer = None if obs is None else refobserver.RefObserver(
            model, obs.gain, _get(params, "gravity_compensation", True),
            float(_get(params, "singular_threshold", 1e-4)))
        self.feed = obs is not None and obs.feed

    # ------------------------------------------------------------ pieces
    def _params(self, gains):
        """The reference's params with the run-time gains ``gains`` (m×m)."""
        p = self.params
        base = dict(p) if isinstance(p, dict) else dict(vars(p))
        base.update({k: gains[k] for k in self.gains})
        return base

    def _gain_ok(self, key, a):
        s = np.max(np.diag(a))
        if not np.all(np.abs(a - a.T) <= GAIN_TOLERANCE * s):
            return False
        shift = 0.0 if key == "M" else GAIN_TOLERANCE * s + 1e-300
        return bool(np.linalg.eigvalsh(a + shift * np.eye(len(a)), UPLO="L").min() > 0)

    def _c_ok(self, c):
        return all((cmd.low is None or v >= cmd.low) and (cmd.high is None or v <= cmd.high)
                   for cmd, v in zip(self.commands, c))

    def _clip(self, c):
        lo = [-np.inf if cmd.low is None else cmd.low for cmd in self.commands]
        hi = [np.inf if cmd.high is None else cmd.high for cmd in self.commands]
        return np.minimum(np.maximum(c, lo), hi)

    def _hold(self, q, qd):
        """S(q) − D·qd (S where gravity is compensated), 0 where not finite, clipped."""
        n = self.model.n
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
            return np.zeros(n)
        with np.errstate(all="ignore"):
            hold = (reference.gravity_torque(self.model, q)
                    if _get(self.params, "gravity_compensation", True) else np.zeros(n))
            hold = hold - np.asarray(_get(self.params, "hold_damping", np.zeros(n))) * qd
        if not np.all(np.isfinite(hold)):
            return np.zeros(n)
        limits = _get(self.params, "torque_limits")
        return hold if limits is None else np.clip(hold, -np.asarray(limits), limits)

    def _potential(self, e, c):
        K = _get(self.params, "K")
        return reference.target_energy(dict(K=K, M=np.eye(self.model.m),
                                            commands=self.commands), e, np.zeros(len(e)), c)

    def _slopes(self, e):
        """∂P/∂c of a P affine in c: differences of P between unit commands and zero."""
        zero = np.zeros(len(self.commands))
        base = self._potential(e, zero)
        return np.array([self._potential(e, np.eye(len(zero))[i]) - base
                         for i in range(len(zero))])

    def _change(self, e, vt, old, new, slopes):
        """ΔH from ``old`` to ``new`` parameters ({"c", "M", "B", "K"}) at e and ṽ;
        ``slopes``: ∂P/∂c where P is affine in c, else P(e; old c)."""
        total = 0.0
        if "M" in self.gains:
            total += 0.5 * vt @ (new["M"] - old["M"]) @ vt
        if "K" in self.gains:
            total += 0.5 * e @ (new["K"] - old["K"]) @ e
        if self.k_commands and self.affine:
            total += slopes @ (new["c"] - old["c"])
        elif self.k_commands:
            total += self._potential(e, new["c"]) - slopes
        return total

    def _between(self, old, new, s):
        out = {k: old[k] + s * (new[k] - old[k]) for k in old}
        out["c"] = self._clip(out["c"])
        return out

    def _x(self, q):
        t = reference.tool_frame(self.model, q)
        lin = {"planar": 2, "planar_pose": 2, "position": 3, "pose": 3}[self.model.task]
        x = t[:lin, 3].copy()
        if self.model.task == "planar_pose":
            x = np.concatenate([x, [t[0, 0], t[1, 0]]])
        return x

    def _schur(self, B):
        if self.model.task != "pose":
            return B
        angular = B[3:, 3:]
        if not B[:3, 3:].any():
            return B[:3, :3]
        if min(_pivots(angular)) <= GAIN_TOLERANCE * np.max(np.diag(B)):
            return np.zeros((3, 3))
        return B[:3, :3] - B[:3, 3:] @ np.linalg.solve(angular, B[3:, :3])

    def _refill(self, state, x, dt, old, e, vt):
        """min(ΔᵀSΔ/dt, what H lost since the last step at the ``old`` parameters), J."""
        if not self.refills or state["x_valid"][0] != 1:
            return 0.0
        last, v0 = state["x_last"], state["v0_last"]
        lin = 2 if self.model.task == "planar_pose" else len(v0)
        delta = x[:lin] - last[:lin] - v0[:lin] * dt
        if self.model.task == "planar_pose":
            turn = math.atan2(x[3] * last[2] - x[2] * last[3], x[2] * last[2] + x[3] * last[3])
            delta = np.concatenate([delta, [turn - v0[2] * dt]])
        B = state["B"] if "B" in self.gains else reference.local_damping(
            dict(B=_get(self.params, "B"), commands=self.commands),
            np.zeros(self.model.m), state["c"] if self.reads_c else None)
        bound = max(0.0, delta @ self._schur(np.asarray(B)) @ delta / dt)
        stored = reference.target_energy(self._params(old), e, vt, old["c"])
        return min(bound, max(0.0, state["energy"][0] - stored))

    # ------------------------------------------------------------ the functions
    def init(self, q, **gains):
        """step_init: (state dict, status) from q and the run-time gains (m×m or m²)."""
        m, n = self.model.m, self.model.n
        q = np.asarray(q, dtype=float)
        gains = {k: np.asarray(gains[k], dtype=float).reshape(m, m) for k in self.gains}
        status = OK
        if not np.all(np.isfinite(q)) or not all(np.all(np.isfinite(g)) for g in gains.values()):
            status = NONFINITE_INPUT
        elif not all(self._gain_ok(k, g) for k, g in gains.items()):
            status = 6  # BAD_IMPEDANCE
        state = {"ready": np.array([1.0 if status == OK else 0.0]),
                 "tau": self._hold(q, np.zeros(n)), "c": self.defaults.copy()}
        state.update({k: (g if status == OK else np.zeros((m, m))) for k, g in gains.items()})
        tank = self.stages.energy_tank
        if tank is not None:
            state.update(tank_energy=np.array([tank.initial]), energy=np.zeros(1),
                         energy_change=np.zeros(1), refill=np.zeros(1))
        if self.observer is not None:
            state.update(self.observer.start())
        if self.refills:
            rows = 4 if self.model.task == "planar_pose" else len(self._x(np.zeros(n)))
            state.update(x_valid=np.zeros(1), x_last=np.zeros(rows),
                         v0_last=np.zeros(3 if self.model.task == "planar_pose" else rows))
        return state, status

    def _state_ok(self, state):
        if not all(np.all(np.isfinite(v)) for v in state.values()):
            return False
        tank = self.stages.energy_tank
        if state["ready"][0] != 1 or not self._c_ok(state["c"]):
            return False
        if tank is not None and not 0 <= state["tank_energy"][0] <= tank.high:
            return False
        if self.refills and state["x_valid"][0] not in (0.0, 1.0):
            return False
        if self.observer is not None and state["observer_valid"][0] not in (0.0, 1.0):
            return False
        return all(self._gain_ok(k, state[k]) for k in self.gains)

    def step(self, state, dt, q, qd, x0, v0, f_int=None, c=None, **gains):
        """One tick: (tau, status, the new state); ``state`` is not changed. ``f_int`` is
        not read where the observer feeds its estimate (None there)."""
        m = self.model.m
        f_int = np.zeros(m) if f_int is None else f_int
        q, qd, x0, v0, f_int = (np.asarray(a, dtype=float) for a in (q, qd, x0, v0, f_int))
        c = self.defaults if c is None else np.asarray(c, dtype=float)
        req = {"c": c, **{k: np.asarray(gains[k], dtype=float).reshape(m, m)
                          for k in self.gains}}
        new = {k: np.array(v, dtype=float) for k, v in state.items()}
        status = self._checks(state, dt, q, qd, x0, v0, f_int, req)
        applied = None
        if status is None:
            tau, status, applied = self._law(state, dt, q, qd, x0, v0, f_int, req)
        if applied is None:
            tau = self._hold(q, qd)
        else:
            new.update(applied)
        held = status not in (OK, SINGULAR, SATURATED, TANK_LIMITED)
        tau, status = self._rate(state, tau, dt, status)
        if held and status != BAD_STATE and self.refills:
            new["x_valid"] = np.zeros(1)
        if held and status != BAD_STATE and self.observer is not None:
            new["observer_valid"] = np.zeros(1)  # the next step starts the integral afresh
        new["tau"] = tau
        return tau, status, new

    def _checks(self, state, dt, q, qd, x0, v0, f_int, req):
        """The status of the checks before the law, ranked as the C ranks them, or None
        if all pass."""
        if not self._state_ok(state):
            return BAD_STATE
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
            return NONFINITE_INPUT
        if not all(np.all(np.isfinite(v)) for v in (dt, x0, v0, f_int, *req.values())):
            return NONFINITE_INPUT
        max_dt = self.stages.max_dt
        if not dt > 0 or (max_dt is not None and dt > max_dt):
            return BAD_DT
        if self.model.task == "pose":  # the desired orientation, as the law checks it
            if abs(np.linalg.norm(x0[3:7]) - 1.0) > 1e-3:
                return 2  # BAD_QUATERNION
            if np.linalg.norm(reference.task_error(self.model, x0, q)[3:]) > math.pi - 1e-3:
                return 3  # ORIENTATION_FLIP
        if self.reads_c and not self._c_ok(req["c"]):
            return 7  # BAD_COMMAND
        if not all(self._gain_ok(k, req[k]) for k in self.gains):
            return 6  # BAD_IMPEDANCE
        return None

    def _law(self, state, dt, q, qd, x0, v0, f_int, req):
        """(tau, status, the applied parameters and tank or None for the hold)."""
        old = {"c": state["c"], **{k: state[k] for k in self.gains}}
        filt = dict(req)
        if self.stages.command_filter is not None:
            filt = self._between(old, req, 1.0 - math.exp(-dt / self.stages.command_filter))
        e = reference.task_error(self.model, x0, q)
        vt = reference.jacobian(self.model, q) @ qd - v0
        x = self._x(q)
        refill = self._refill(state, x, dt, old, e, vt)
        slopes = None
        if self.k_commands:
            slopes = self._slopes(e) if self.affine else self._potential(e, old["c"])
        applied, need, out = filt, False, {}
        tank = self.stages.energy_tank
        if tank is not None:
            T1 = min(state["tank_energy"][0] + refill, tank.high)
            floor = min(T1, tank.low)
            dH = self._change(e, vt, old, filt, slopes)
            need = dH > 0 and T1 - dH < floor
            if need and self.affine:
                applied = self._between(old, filt, max(0.0, (T1 - floor) / dH))
            elif need:
                lo, hi = 0.0, 1.0
                for _ in range(BISECTIONS):
                    mid = 0.5 * (lo + hi)
                    if T1 - self._change(e, vt, old, self._between(old, filt, mid),
                                         slopes) >= floor:
                        lo = mid
                    else:
                        hi = mid
                applied = self._between(old, filt, lo)
            dHa = self._change(e, vt, old, applied, slopes)
            params = self._params(applied)
            out.update(tank_energy=np.array([min(tank.high, max(T1 - dHa, floor))]),
                       energy=np.array([reference.target_energy(params, e, vt, applied["c"])]),
                       energy_change=np.array([dHa]), refill=np.array([refill]))
        if self.observer is not None:
            with np.errstate(all="ignore"):
                out.update(self.observer.update(state, dt, q, qd))
            f_int = out["observer_f"] if self.feed else f_int
        tau, status = self.law(self.model, self._params(applied), q, qd, x0, v0, f_int,
                               c=applied["c"] if self.reads_c else None)
        out.update(applied)
        if self.refills:
            out.update(x_valid=np.ones(1), x_last=x, v0_last=v0[:len(state["v0_last"])])
        if status == NONFINITE_OUTPUT or not all(np.all(np.isfinite(v)) for v in out.values()):
            return None, NONFINITE_OUTPUT, None
        if need and status in (OK, SATURATED):
            status = TANK_LIMITED
        return tau, status, out

    def _rate(self, state, tau, dt, status):
        """tau moved to within rate·d of the state's tau: (tau, status)."""
        rate = self.stages.torque_rate_limit
        prev = state["tau"]
        if rate is None or not np.all(np.isfinite(prev)):
            return tau, status
        max_dt = self.stages.max_dt
        d = float(dt) if np.isfinite(dt) and dt > 0 else 0.0
        d = d if max_dt is None else min(d, max_dt)
        step = np.asarray(rate) * d
        limited = np.clip(tau, prev - step, prev + step)
        if np.any(limited != tau) and status == OK:
            status = RATE_LIMITED
        return limited, status
