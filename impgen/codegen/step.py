"""The C of the stateful step (impgen.law.step): ``<name>_step_init`` and ``<name>_step``,
their work sizes, and the torque-rate limit they share. The step's arithmetic is its core
Function, emitted as straight-line code like a law's; around it the C checks the state
and the inputs, chooses the torque (the law's, clipped, or the safe hold), limits its rate
and writes the state."""

from ..contracts import Status
from .emit import c_function_body
from .real import REAL
from .text import status_macro, template

__all__ = ["step_c", "state_macro", "step_prototype", "init_prototype"]


def state_macro(P, name):
    """The header's name for a state field's offset (or the state's size, "size")."""
    return f"{P.upper()}_STATE_{name.upper()}"


def step_prototype(P, step, T):
    params = ([f"{T} *state"] + [f"const {T} *{a.name}" for a in step.inputs] + [f"{T} *tau"]
              + [f"{T} *{a.name}" for a in step.observed])
    return f"int {P}_step({', '.join(params)})"


def init_prototype(P, step, T):
    params = [f"const {T} *{a.name}" for a in step.init_inputs] + [f"{T} *state"]
    return f"int {P}_step_init({', '.join(params)})"


def _finite(P, args, indent="      "):
    return (" ||\n" + indent).join(f"!{P}_finite({a.name}, {a.size})" for a in args)


def _hold_work(spec, law):
    """Numbers of the impedance law's hold function's frame (its locals and hold array)."""
    _, work = c_function_body(law.hold_function, law.hold_function.name_in(), ["hold"],
                              prefix=spec.name, precision=spec.precision)
    return work + law.outputs[0].size


def step_c(spec, step, notes=None):
    """(lines of the rate limit, step_init and step; {"step_init": work, "step": work},
    numbers of stack as the laws count theirs). ``notes``: the comments of the core's and
    the init check's constants (:class:`impgen.codegen.provenance.StepNotes`) or None."""
    P, real = spec.name, REAL[spec.precision]
    n, law = step.tau.size, step.law
    hold = _hold_work(spec, law) + (n + 3 if law.torque_limits is not None else 0)
    rate = step.stages.torque_rate_limit
    lines = []
    if rate is not None:
        lines += ["", *template("rate_limit.c", P=P, REAL=real.type, N=str(n),
                                RATES=", ".join(real.literal(v) for v in rate),
                                OK=status_macro(P, Status.OK),
                                RATE_LIMITED=status_macro(P, Status.RATE_LIMITED))]
    init, init_work = _init(spec, step, real, notes.init_check if notes else {})
    body, work = _step(spec, step, real, notes.core if notes else {})
    works = {"step_init": init_work + hold,
             "step": work + hold + (n + 4 if rate is not None else 0)}
    return lines + ["", *init, "", *body], works


def _init(spec, step, real, notes):
    """``<P>_step_init``: the state from q (and the run-time M, B, K); ``notes`` the
    comments of the init check's constants."""
    P, T, zero = spec.name, real.type, real.zero
    n, S = step.tau.size, step.size
    gains = step.init_inputs[1:]
    lines = [init_prototype(P, step, T) + " {", f"  const {T} rest[{n}] = {{{zero}}};",
             "  int i, status;"]
    work = n
    if step.init_check is not None:
        body, w = c_function_body(step.init_check, [a.name for a in gains], ["ok"],
                                  prefix=P, precision=spec.precision, notes=notes)
        lines += [f"  {T} ok[1];", "  {", *["  " + line for line in body], "  }"]
        work += w + 1
    ok, nonfinite = status_macro(P, Status.OK), status_macro(P, Status.NONFINITE_INPUT)
    lines += [f"  for (i = 0; i < {S}; ++i) state[i] = {zero};",
              f"  status = !{P}_finite(q, {n}) ? {nonfinite} : {ok};"]
    if gains:
        lines += [f"  if (status == {ok} && ({_finite(P, gains, '      ')}))",
                  f"    status = {nonfinite};",
                  f"  if (status == {ok} && ok[0] == {zero}) "
                  f"status = {status_macro(P, Status.BAD_IMPEDANCE)};"]
    tau = state_macro(P, "tau")
    lines += ["  /* the hold at rest there (S(q), clipped to the torque limits); zero for a "
              "NaN q */",
              f"  if ({P}_finite(q, {n})) (void){P}_impedance_hold(q, rest, state + {tau}, {ok});"]
    if step.has("c"):
        c = state_macro(P, "c")
        lines += [f"  state[{c} + {i}] = {real.literal(cmd.default)};  /* {cmd.name} */"
                  for i, cmd in enumerate(spec.commands)]
    for a in gains:
        lines += [f"  if (status == {ok}) for (i = 0; i < {a.size}; ++i) "
                  f"state[{state_macro(P, a.name)} + i] = {a.name}[i];"]
    if step.has("tank_energy"):
        lines.append(f"  state[{state_macro(P, 'tank_energy')}] = "
                     f"{real.literal(step.stages.energy_tank.initial)};")
    lines += [f"  state[{state_macro(P, 'ready')}] = status == {ok} ? {real.one} : {zero};",
              "  return status;", "}"]
    return lines, work


def _dt_used(P, stages, real):
    """The C expression of the dt the rate limit uses: dt capped at max_dt, 0 where dt is
    not finite and positive."""
    good = f"{P}_finite(dt, 1) && dt[0] > {real.zero}"
    if stages.max_dt is None:
        return f"{good} ? dt[0] : {real.zero}"
    cap = real.literal(stages.max_dt)
    return f"{good} ? (dt[0] < {cap} ? dt[0] : {cap}) : {real.zero}"


def _region(step, first, last):
    """(offset, count) of the state's fields from ``first`` to just before ``last`` (the
    end where None), or None where there are none."""
    names = [f.name for f in step.fields]
    start = next((f.offset for f in step.fields if f.name == first), None)
    if start is None:  # no such field: the region starts with the next one there is
        later = [f for f in step.fields if names.index(f.name) > names.index("tau")]
        start = later[0].offset if later else step.size
    end = step.size if last is None or not step.has(last) else step.field(last).offset
    return (start, end - start) if end > start else None


def _step(spec, step, real, notes):
    """``<P>_step``: the core's body (``notes`` the comments of its constants), then the
    checks and the choice of torque."""
    P, T = spec.name, real.type
    S = step.size
    core = step.core
    in_names, out_names = list(core.name_in()), list(core.name_out())
    out_names[out_names.index("law")] = "tau"  # the law's torque straight into tau
    locals_ = ["  int st;", f"  {T} ok[1], next[{S}];"]
    kernel, extra = None, 0
    if step.kernel is not None:
        k = step.kernel.n
        at = out_names.index("lu_J")
        locals_.append(f"  {T} lu_J[{k * k}], lu_b[{k}], lu_x[{k}], lu_regular[1];")
        kernel = ([in_names.index("lu_x"), in_names.index("lu_regular")], [at, at + 1],
                  [f"lu_regular[0] = ({T}){P}_lu_solve{k}(lu_J, lu_b, lu_x);"])
        extra = step.kernel.work
    body, work = c_function_body(core, in_names, out_names, kernel=kernel, prefix=P,
                                 precision=spec.precision, status=out_names.index("st"),
                                 notes=notes)
    lines = [step_prototype(P, step, T) + " {", *locals_, "  int status, held = 1, i;", "  {",
             *["  " + line for line in body], "  }", *_choice(spec, step, real),
             *_written(spec, step, real), "  return status;", "}"]
    return lines, work + extra + 1 + S


def _choice(spec, step, real):
    """The checks, ranked, and the torque they give: the law's (clipped) or the hold."""
    P, n, S = spec.name, step.tau.size, step.size
    mac = lambda st: status_macro(P, st)  # noqa: E731
    state_args = [a for a in step.inputs if a.name in ("q", "qd")]
    rest = [a for a in step.inputs if a.name not in ("q", "qd")]
    own = " && ".join(f"status != {mac(s)}" for s in (Status.OK, Status.SINGULAR,
                                                      Status.TANK_LIMITED)
                      if s in step.statuses)
    dt_bad = f"!(dt[0] > {real.zero})" + (
        f" || dt[0] > {real.literal(step.stages.max_dt)}" if step.stages.max_dt is not None
        else "")
    computed = _region(step, "c", "x_valid")  # what the core computed beside the torque
    out_ok = f"!{P}_finite(tau, {n})" + (
        f" || !{P}_finite(next + {computed[0]}, {computed[1]})" if computed else "")
    lines = ["  /* the state and the inputs are checked after the computation, which is plain",
             "   * IEEE arithmetic (a NaN or infinite value yields NaNs, never undefined",
             "   * behaviour), in the order of the statuses' ranks */",
             "  status = st;",
             f"  if (!{P}_finite(state, {S}) || ok[0] == {real.zero}) "
             f"status = {mac(Status.BAD_STATE)};",
             f"  else if ({_finite(P, state_args, '           ')}) status = "
             f"{mac(Status.NONFINITE_INPUT)};",
             f"  else if ({_finite(P, rest, '           ')})",
             f"    status = {mac(Status.NONFINITE_INPUT)};",
             f"  else if ({dt_bad}) status = {mac(Status.BAD_DT)};",
             f"  else if ({own}) {{ /* the law's own hold statuses */ }}",
             f"  else if ({out_ok}) status = {mac(Status.NONFINITE_OUTPUT)};",
             "  else held = 0;",
             "  if (held) { /* the safe hold, or zero where q or qd is not finite */",
             f"    if ({P}_finite(q, {n}) && {P}_finite(qd, {n})) "
             f"status = {P}_impedance_hold(q, qd, tau, status);",
             f"    else {P}_zero(tau, {n});"]
    if step.law.torque_limits is not None:
        return lines + ["  } else {", f"    status = {P}_saturate(tau, status);", "  }"]
    return lines + ["  }"]


def _written(spec, step, real):
    """The torque-rate limit and what the step writes to the state."""
    P, n, S = spec.name, step.tau.size, step.size
    tau, bad = state_macro(P, "tau"), status_macro(P, Status.BAD_STATE)
    lines = []
    if step.stages.torque_rate_limit is not None:
        lines += [f"  if (status != {bad} || {P}_finite(state + {tau}, {n}))",
                  f"    status = {P}_rate_limit(tau, state + {tau}, "
                  f"{_dt_used(P, step.stages, real)}, status);"]
    after = _region(step, "c", None)  # the fields after tau (ready is 1 in a good state)
    if after:
        lines.append(f"  if (!held) for (i = {after[0]}; i < {S}; ++i) state[i] = next[i];")
    if step.has("x_valid"):
        lines += [f"  else if (status != {bad}) "
                  f"state[{state_macro(P, 'x_valid')}] = {real.zero};  /* no refill next */"]
    return lines + [f"  for (i = 0; i < {n}; ++i) state[{tau} + i] = tau[i];",
                    *_observed(P, step, real)]


def _observed(P, step, real):
    """The momentum observer's lines at the end of the step: after a hold its next step
    starts the integral afresh; tau_ext and f_ext are the state's estimate (the one just
    computed, or the last one where the step held), 0 for BAD_STATE."""
    if not step.observed:
        return []
    bad = status_macro(P, Status.BAD_STATE)
    lines = [f"  if (held && status != {bad}) state[{state_macro(P, 'observer_valid')}] = "
             f"{real.zero};"]
    for out, field in zip(step.observed, ("observer_r", "observer_f")):
        lines.append(f"  for (i = 0; i < {out.size}; ++i) {out.name}[i] = status != {bad} ? "
                     f"state[{state_macro(P, field)} + i] : {real.zero};")
    return lines
