"""The stateful step ``<name>_step`` (docs/conventions.md, "The stateful step"): the
impedance law (eq. 15) with what needs memory, in this order: the command filter, the
energy tank, the law, the torque limits and the torque-rate limit, on a caller-owned state
(:mod:`.state`). This module builds its arithmetic as one CasADi Function, the ``core``:
the filtered and tank-limited parameters, the law at them (sharing its kinematics with the
tank's energy), the status, the state's check and the state it would leave; the C around
it (impgen/codegen/step.py) checks the inputs, chooses the torque, limits its rate and
writes the state.

The tank (Ferraguti et al., IEEE T-RO 31(5), 2015, here exact in discrete time): the
target's storage H(e, ṽ; p) = ½·ṽᵀ·M·ṽ + P(e; c) (ṽ = V − V0, P the spring's potential,
½·eᵀ·K·e for a matrix K) plus the tank T. A change of the parameters p (commands, run-time
M and K) at the measured e and ṽ adds ΔH = H(e, ṽ; p) − H(e, ṽ; p_old), computed as a
difference (½·ṽᵀ·(M − M_old)·ṽ, ...), so that it is exactly 0 when nothing changes. T pays
it; where T − ΔH would fall below ``min`` the change is scaled back to the fraction the tank
pays for: in closed form where P is affine in the commands, else by a bisection of
:data:`BISECTIONS` steps. The damper refills T by R = ΔᵀSΔ/dt, a lower bound of what it
dissipated over the last tick (Δ = ∫ṽ dt over that tick), capped at what H lost over it
(the state's ``energy`` less H now at the old parameters: the zero-order hold's energy is
not banked), up to ``max``; docs/conventions.md gives the argument.
"""

from dataclasses import dataclass
from fractions import Fraction

import casadi as cs
import numpy as np

from .. import exact
from ..arm.kinematics import Arm
from ..arm.linalg import ldl, ldl_half
from ..contracts import Status, Task
from . import impedance as impedance_law, observer
from .assemble import hold_damping
from .forces import Forces
from .function import Arg, Kernel, pattern
from .gains import GAIN_TOL, gains_ok
from .setting import Setting, arguments
from .state import layout, refill_rows

__all__ = ["BISECTIONS", "Step", "build_step"]

BISECTIONS = 16  # the tank's search where P is not affine in c: the fraction to 2^-16


@dataclass(frozen=True)
class Step:
    """The stateful step of a spec: the state's ``fields`` (:class:`~.state.Field`) and
    ``size``; the documented ``inputs`` after the state (dt, then the wrapped law's) and
    ``tau``; the ``core`` Function (module docstring) with its LU ``kernel``; the
    ``statuses`` the step returns; step_init's ``init_inputs``, ``init_statuses`` and
    ``init_check`` (a Function of the run-time M, B, K giving 1 where they pass, or None);
    the spec's ``stages``, the wrapped impedance ``law``, whether the tank's fraction
    is in closed form (``affine``), and the outputs after ``tau`` (``observed``: the
    momentum observer's tau_ext and f_ext, copied from the state it leaves)."""

    fields: tuple
    size: int
    inputs: tuple
    tau: Arg
    core: cs.Function
    kernel: object
    statuses: tuple
    init_inputs: tuple
    init_statuses: tuple
    init_check: object
    stages: object
    law: object
    affine: bool
    observed: tuple = ()

    def field(self, name):
        return next(f for f in self.fields if f.name == name)

    def evaluate(self, state, dt, **values):
        """(tau, status, ok, next state) of the ``core`` at ``state`` (size,) and ``dt``
        (s), the law's inputs and the requested parameters in ``values`` (by name), the
        kernel's solve by numpy: the arithmetic of ``<name>_step`` before the C's input
        checks, choice of torque and rate limit (impgen.checks evaluates it at the nominal
        states; the numeric reference is impgen.verify.refstep)."""
        given = dict(values, state=state, dt=dt)
        names = [k for k in self.core.name_in() if k not in Kernel.INPUTS]
        args = [np.ravel(np.asarray(given[k], dtype=float)) for k in names]
        out = self.kernel.call(self.core, args) if self.kernel else self.core(*args)
        tau, status, ok, nxt = (np.array(o, dtype=float).ravel() for o in out[:4])
        return tau, int(status[0]), bool(ok[0]), nxt

    def has(self, name):
        return any(f.name == name for f in self.fields)


def _quad(x, A):
    return cs.dot(x, cs.mtimes(A, x))


def _mat(v, m):
    """The m×m SX of a row-major vector of m² numbers."""
    return cs.reshape(v, m, m).T


def _clamp(spec, c):
    """Commands c (k×1 SX) into their declared ranges: a convex combination of values in
    range is in range but for rounding, which this removes."""
    out = []
    for i, cmd in enumerate(spec.commands):
        v = c[i]
        v = v if cmd.low is None else cs.fmax(v, cmd.low)
        out.append(v if cmd.high is None else cs.fmin(v, cmd.high))
    return cs.vertcat(*out)


def _between(spec, old, new, s):
    """The parameters ``old + s·(new − old)`` ({name: SX}), commands clamped."""
    out = {k: old[k] + s * (new[k] - old[k]) for k in old}
    if "c" in out:
        out["c"] = _clamp(spec, out["c"])
    return out


def _commands_ok(spec, c):
    ok = cs.SX(1)
    for i, cmd in enumerate(spec.commands):
        for cond in ([c[i] >= cmd.low] if cmd.low is not None else []) + (
                [c[i] <= cmd.high] if cmd.high is not None else []):
            ok = cs.logic_and(ok, cond)
    return ok


class _Energy:
    """The target's storage H(e, ṽ; p) and its change from ``old`` (the state's
    parameters), at the measured task error ``e`` and velocity error ``vt`` (m×1 SX)."""

    def __init__(self, spec, forces, params, e, vt, old):
        self.spec, self.forces, self.e, self.vt, self.old = spec, forces, e, vt, old
        self.m = spec.m
        k = len(spec.commands)
        self.defaults = cs.DM([c.default for c in spec.commands]) if k else cs.DM(0, 1)
        self.metered_c = "c" in params and "K" not in spec.impedance.runtime and \
            forces.reads_commands("K")
        self.affine, self.gradient = True, None
        if self.metered_c:
            e_s, c_s = cs.SX.sym("e", self.m), cs.SX.sym("c", k)
            P = forces.potential(e_s, c_s)
            jac = cs.jacobian(P, c_s)
            self.affine = not cs.depends_on(jac, c_s)
            self.P = cs.Function("P", [e_s, c_s], [P])
            if self.affine:  # ∂P/∂c, a function of e alone
                self.gradient = cs.Function("dP", [e_s, c_s], [jac])(e, self.defaults).T

    def change(self, p):
        """ΔH = H(e, ṽ; p) − H(e, ṽ; old) as a difference: exactly 0 where p equals old."""
        total = cs.SX(0)
        if "M" in p:
            total += 0.5 * _quad(self.vt, _mat(p["M"] - self.old["M"], self.m))
        if "K" in p:
            total += 0.5 * _quad(self.e, _mat(p["K"] - self.old["K"], self.m))
        if self.metered_c and self.affine:
            total += cs.dot(self.gradient, p["c"] - self.old["c"])
        elif self.metered_c:
            total += self.P(self.e, p["c"]) - self.P(self.e, self.old["c"])
        return total

    def stored(self, p):
        """H(e, ṽ; p), J."""
        spec, m = self.spec, self.m
        M = _mat(p["M"], m) if "M" in p else cs.DM(spec.impedance.M)
        K = _mat(p["K"], m) if "K" in p else None
        return 0.5 * _quad(self.vt, M) + self.forces.potential(
            self.e, p.get("c", self.defaults), K)


def _pivots(a):
    """The pivots of the LDLᵀ of the symmetric float matrix ``a``, exactly (Fractions:
    Gaussian elimination without exchanges), as floats; where one is 0 the rest are 0."""
    rows = [[Fraction(float(v)) for v in row] for row in a]
    out = []
    for j in range(len(rows)):
        p = rows[j][j]
        out.append(float(p))
        if p == 0:
            return out + [0.0] * (len(rows) - j - 1)
        for i in range(j + 1, len(rows)):
            f = rows[i][j] / p
            rows[i] = [x - f * y for x, y in zip(rows[i], rows[j])]
    return out


def _schur(spec, B):
    """S with ∫ṽᵀBṽ ≥ ∫ṽ_Lᵀ·S·ṽ_L: B itself where the refill measures every row, for pose
    the Schur complement of B's angular block on the linear rows (min over ṽ_A of ṽᵀBṽ):
    B_LL where B_LA is exactly zero, else zero (no refill) where a pivot of that block's
    LDLᵀ is not above GAIN_TOL·max_i B_ii."""
    if spec.task is not Task.POSE:
        return B
    if isinstance(B, cs.DM):
        b = B.full()
        if not b[:3, 3:].any():
            return cs.DM(b[:3, :3])
        if min(_pivots(b[3:, 3:])) <= GAIN_TOL * b.diagonal().max():
            return cs.DM.zeros(3, 3)
        return cs.DM(b[:3, :3] - exact.matmul(b[:3, 3:], exact.inv(b[3:, 3:]), b[3:, :3]))
    Z, d = ldl_half(ldl(B[3:, 3:]), B[3:, :3])  # B_LA·B_AA⁻¹·B_AL = Zᵀ·D⁻¹·Z
    scale = B[0, 0]
    for i in range(1, 6):
        scale = cs.fmax(scale, B[i, i])
    definite = cs.SX(1)
    for di in d:
        definite = cs.logic_and(definite, di > GAIN_TOL * scale)
    S = B[:3, :3] - cs.mtimes(Z.T, cs.mtimes(cs.diag(cs.vertcat(*[1 / di for di in d])), Z))
    coupled = cs.SX(0)
    for i in range(3):
        for j in range(3, 6):
            coupled = cs.logic_or(coupled, B[i, j] != 0)
    return cs.if_else(coupled, cs.if_else(definite, S, cs.SX.zeros(3, 3)), B[:3, :3])


def _refill(spec, s, forces, old, read, dt, energy):
    """(R, the measured rows of X): the damper's lower bound ΔᵀSΔ/dt over the last tick,
    capped at what the storage lost over it, the state's ``energy`` less H at this tick's
    measurement with the state's parameters (0 where the state has no last measurement),
    J; Δ = X − x_last − v0_last·dt in the rows the refill measures."""
    rows = refill_rows(spec)
    if rows is None:
        return cs.SX(0), None
    p, R = s.arm.p_tool, s.arm.R_tool
    lin = spec.task.linear
    x = cs.vertcat(p[0:lin], R[0, 0], R[1, 0]) if spec.task is Task.PLANAR_POSE else p[0:lin]
    last, v0 = read("x_last"), read("v0_last")
    delta = x[0:lin] - last[0:lin] - v0[0:lin] * dt
    if spec.task is Task.PLANAR_POSE:  # the angle turned, in (−π, π]: < π per tick
        turn = cs.atan2(x[3] * last[2] - x[2] * last[3], x[2] * last[2] + x[3] * last[3])
        delta = cs.vertcat(delta, turn - v0[2] * dt)
    if "B" in old:
        B = _mat(old["B"], spec.m)
    else:
        B = forces.matrix("B", old.get("c", cs.DM([c.default for c in spec.commands])))
    bound = cs.fmax(0, _quad(delta, _schur(spec, B)) / dt)
    bound = cs.fmin(bound, cs.fmax(0, read("energy")[0] - energy.stored(old)))
    return cs.if_else(read("x_valid") == 1, bound, 0), x


def _tank(spec, energy, filt, old, T, R):
    """(applied parameters, need, T after, ΔH applied): the tank pays for the change
    old → filt, scaled back where it cannot."""
    tank = spec.stages.energy_tank
    T1 = cs.fmin(T + R, tank.high)
    floor = cs.fmin(T1, tank.low)  # never below min, nor below where it was
    dH = energy.change(filt)
    need = cs.logic_and(dH > 0, T1 - dH < floor)
    if energy.affine:
        frac = cs.fmax(0, (T1 - floor) / dH)
    else:  # the largest fraction found with the lower end always payable
        lo, hi = cs.SX(0), cs.SX(1)
        for _ in range(BISECTIONS):
            mid = 0.5 * (lo + hi)
            ok = T1 - energy.change(_between(spec, old, filt, mid)) >= floor
            lo, hi = cs.if_else(ok, mid, lo), cs.if_else(ok, hi, mid)
        frac = lo
    part = _between(spec, old, filt, frac)
    applied = {k: cs.if_else(need, part[k], filt[k]) for k in filt}
    dHa = energy.change(applied)
    return applied, need, cs.fmin(tank.high, cs.fmax(T1 - dHa, floor)), dHa


def _state_ok(spec, read, params, m, precision):
    """SX 1 where the state is one the step writes (its finiteness is checked in C)."""
    ok = read("ready")[0] == 1
    if spec.stages.energy_tank is not None:
        T = read("tank_energy")[0]
        ok = cs.logic_and(ok, cs.logic_and(T >= 0, T <= spec.stages.energy_tank.high))
    if "c" in params:
        ok = cs.logic_and(ok, _commands_ok(spec, read("c")))
    gains = [k for k in params if k != "c"]
    if gains:
        ok = cs.logic_and(ok, gains_ok({k: _mat(read(k), m) for k in gains}, gains, precision))
    for flag in ("x_valid",) * (refill_rows(spec) is not None) + (
            "observer_valid",) * (spec.stages.observer is not None):
        v = read(flag)[0]
        ok = cs.logic_and(ok, cs.logic_or(v == 0, v == 1))
    return ok


def _setting(spec, model, law):
    sym, gain_in, docs = arguments(spec, model)
    return Setting(spec, model, Arm(model, sym["q"], law.frame), sym, gain_in, docs,
                   hold_damping(spec, model), Forces(spec, sym))


def build_step(spec, model, laws):
    """The :class:`Step` of ``spec`` around its impedance law (one of ``laws``), or None
    for a spec without ``stages``."""
    if spec.stages is None:
        return None
    law = next(law for law in laws if law.name == "impedance")
    s = _setting(spec, model, law)
    sym, m, stages = s.sym, model.m, spec.stages
    tau, status, solve = impedance_law.torque(s)
    names = [a.name for a in law.inputs]
    params = [k for k in names if k in ("c", "M", "B", "K")]
    fields, size = layout(spec, model, params, s.docs["tau"].unit)
    at = {f.name: f for f in fields}
    state, dt = cs.SX.sym("state", size), cs.SX.sym("dt")

    def read(name):
        return state[at[name].offset:at[name].offset + at[name].size]

    runtime = {k: sym["c"] if k == "c" else s.gain_in[k] for k in params}
    req = {k: cs.SX.sym(k, runtime[k].numel()) for k in params}
    old = {k: read(k) for k in params}
    filt = (_between(spec, old, req, 1 - cs.exp(-dt / stages.command_filter))
            if stages.command_filter is not None else dict(req))
    energy = _Energy(spec, s.forces, params, s.e, s.V - sym["v0"], old)
    refill, x = _refill(spec, s, s.forces, old, read, dt, energy)
    need, applied = cs.SX(0), filt
    if stages.energy_tank is not None:
        applied, need, T_new, dHa = _tank(spec, energy, filt, old, read("tank_energy"), refill)
    observed, f_ext = observer.observe(s, read, dt) if stages.observer else ({}, None)
    feed = stages.observer is not None and stages.observer.feed  # f_ext as F_int
    # the law at the applied parameters: its kinematics stay shared with the tank's e and ṽ
    late = [solve.J, solve.b] if solve is not None else []
    tau, status, *late = cs.substitute(
        [tau, status, *late], [runtime[k] for k in params] + [sym["f_int"]] * feed,
        [applied[k] for k in params] + [f_ext] * feed)
    status = cs.if_else(status == Status.OK, cs.if_else(need, Status.TANK_LIMITED, Status.OK),
                        status)
    gains = [k for k in params if k != "c"]
    if gains:  # the requested M, B, K as the law checks its own
        status = cs.if_else(gains_ok({k: _mat(req[k], m) for k in gains}, gains,
                                     spec.precision), status, Status.BAD_IMPEDANCE)
    if "c" in params:
        status = cs.if_else(_commands_ok(spec, req["c"]), status, Status.BAD_COMMAND)
    status = cs.if_else(s.x_status != 0, s.x_status, status)
    pieces = {"ready": cs.SX(1), "tau": cs.SX.zeros(model.n), **applied}
    if stages.energy_tank is not None:
        pieces.update(tank_energy=T_new, energy=energy.stored(applied), energy_change=dHa,
                      refill=refill)
    if x is not None:
        pieces.update(x_valid=cs.SX(1), x_last=x, v0_last=sym["v0"][0:at["v0_last"].size])
    pieces.update(observed)
    nxt = cs.vertcat(*[pieces[f.name] for f in fields])
    measured = [k for k in names if k not in params and not (feed and k == "f_int")]
    ins = [state, dt] + [sym[k] for k in measured] + [req[k] for k in params]
    in_names = ["state", "dt"] + measured + params
    outs = [tau, status, _state_ok(spec, read, params, m, spec.precision), nxt]
    out_names = ["law", "st", "ok", "next"]
    kernel = None
    if solve is not None:
        ins, in_names = ins + [solve.x, solve.regular], in_names + list(Kernel.INPUTS)
        outs, out_names = outs + late, out_names + list(Kernel.OUTPUTS)
        kernel = Kernel(solve.J.shape[0], solve.threshold, pattern(late[0]))
        if kernel != law.kernel:  # the C calls the law's <name>_lu_solve<n>
            raise RuntimeError("the step's Jacobian has another structure than its law's")
    core = cs.Function(f"{spec.name}_step", ins, [cs.densify(o) for o in outs], in_names,
                       out_names, {"cse": True})
    return _step(spec, model, s, law, fields, size, core, kernel, energy.affine, params)


def _step(spec, model, s, law, fields, size, core, kernel, affine, params):
    """The :class:`Step` with its documented arguments and statuses."""
    stages, docs = spec.stages, s.docs
    requested = {"c": "the requested commands {c}: the step moves the applied ones (state "
                      "c) toward them; outside its range, BAD_COMMAND",
                 "M": "the requested M, row-major, checked as the law's; the step moves the "
                      "applied one (state M) toward it",
                 "B": "the requested B, row-major, checked as the law's; the step moves the "
                      "applied one (state B) toward it",
                 "K": "the requested K, row-major, checked as the law's; the step moves the "
                      "applied one (state K) toward it"}
    feed = stages.observer is not None and stages.observer.feed  # no f_int: f_ext instead
    law_args = [Arg(a.name, a.shape, a.unit, requested[a.name]) if a.name in requested else a
                for a in law.inputs if not (feed and a.name == "f_int")]
    dt = Arg("dt", (1,), "s", "time since the last step" + (
        f", in (0, {stages.max_dt!r}] (max_dt)" if stages.max_dt is not None else ", > 0")
        + ", else BAD_DT")
    codes = set(law.statuses) | {Status.BAD_DT, Status.BAD_STATE}
    if stages.energy_tank is not None:
        codes.add(Status.TANK_LIMITED)
    if stages.torque_rate_limit is not None:
        codes.add(Status.RATE_LIMITED)
    gains = [k for k in params if k != "c"]
    init_check = None
    init_codes = {Status.OK, Status.NONFINITE_INPUT}
    if gains:
        syms = {k: cs.SX.sym(k, model.m * model.m) for k in gains}
        ok = gains_ok({k: _mat(v, model.m) for k, v in syms.items()}, gains, spec.precision)
        init_check = cs.Function(f"{spec.name}_step_init", list(syms.values()), [ok], gains,
                                 ["ok"], {"cse": True})
        init_codes.add(Status.BAD_IMPEDANCE)
    init_inputs = [docs["q"]] + [Arg(k, (model.m, model.m), docs[k].unit,
                                     f"the run-time {k} the step starts from, row-major, "
                                     "checked as the law's") for k in gains]
    return Step(fields, size, (dt, *law_args), docs["tau"], core, kernel,
                tuple(int(c) for c in sorted(codes)), tuple(init_inputs),
                tuple(int(c) for c in sorted(init_codes)), init_check, stages, law, affine,
                observer.outputs(spec, model, docs) if stages.observer is not None else ())
