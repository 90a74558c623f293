"""What the header and the manifest say about the stateful step (impgen.law.step): the
state's layout as named offsets, the stages' constants, and step_init's and step's
arguments and statuses."""

from ..contracts import Status
from .step import init_prototype, state_macro, step_prototype
from .text import comment, layout, shape_text, status_macro, work_bytes

__all__ = ["stages_text", "stages_json", "step_header", "step_manifest", "state_json"]


def stages_text(spec, model):
    """The header's sentence on the compiled-in stages."""
    st = spec.stages
    parts = []
    if st.energy_tank is not None:
        t = st.energy_tank
        parts.append(f"energy tank initial {t.initial!r} J, min {t.low!r} J, max {t.high!r} J")
    if st.torque_rate_limit is not None:
        parts.append("torque rate limit " + ", ".join(
            f"{b.name} {r!r} {b.kind.units[3]}/s" for b, r in zip(model.bodies,
                                                                 st.torque_rate_limit)))
    if st.command_filter is not None:
        parts.append(f"command filter time constant {st.command_filter!r} s")
    if st.max_dt is not None:
        parts.append(f"max_dt {st.max_dt!r} s")
    if st.observer is not None:
        parts.append("momentum observer gain K_O " + ", ".join(
            f"{b.name} {k!r} 1/s" for b, k in zip(model.bodies, st.observer.gain))
            + (", its f_ext fed to the law as F_int (no f_int input)" if st.observer.feed
               else ", reported only (the law uses the f_int input)"))
    return (f"Stages of {spec.name}_step (the spec's stages): "
            + ("; ".join(parts) if parts else "none (the state and the dt check only)") + ".")


def stages_json(spec):
    st = spec.stages
    tank = st.energy_tank
    return {"energy_tank": ({"initial": tank.initial, "min": tank.low, "max": tank.high}
                            if tank is not None else None),
            "torque_rate_limit": (list(st.torque_rate_limit)
                                  if st.torque_rate_limit is not None else None),
            "command_filter": st.command_filter, "max_dt": st.max_dt,
            "observer": ({"gain": list(st.observer.gain), "feed": st.observer.feed}
                         if st.observer is not None else None)}


def state_json(step):
    """The manifest's top-level ``state``: its size and fields."""
    return {"size": step.size,
            "fields": [{"name": f.name, "offset": f.offset, "shape": list(f.shape),
                        "unit": f.unit, "doc": f.doc} for f in step.fields]}


_NOTES = (
    "The stateful step around {P}_impedance, for a control loop: call {P}_step_init once "
    "with the arm's q, then {P}_step every tick with the time since the last call. In "
    "order: the command filter moves the applied commands (and run-time M, B, K) toward "
    "the requested ones by the factor 1 - exp(-dt/tau), a convex combination; the energy "
    "tank pays for the energy H = 1/2 v~'.M.v~ + P(e; c) that the change adds at the "
    "measured state and scales the change back where it cannot (TANK_LIMITED); the damper "
    "refills it by a lower bound of what it dissipated, at most what H lost over the tick; "
    "then the law, the torque limits, "
    "and the torque-rate limit |tau - state tau| <= rate.dt, holds included.",
    "On a status that returns the hold (every status but OK, SINGULAR, SATURATED, "
    "TANK_LIMITED, RATE_LIMITED) the step keeps its state (the applied parameters, the "
    "tank) but for tau, and returns the safe hold moved from the last torque at the "
    "torque rate: the torque ramps to the hold over the following ticks, and back to the "
    "law once the inputs are good again. BAD_STATE: the state is not one the step wrote; "
    "only its tau changes; {P}_step_init recovers it.",
)


_OBSERVER = (
    "The momentum observer (stages.observer): r = K_O.(p - p(0) - integral of (tau + "
    "C'.qd - S - V + r) dt) with p = I(q).qd tends to the external joint torque tau_ext "
    "with time constant 1/K_O; per tick the mean of tau_ext is measured from the change "
    "of p, the torque the last step returned (held over the tick) and the trapezoid of "
    "C'.qd - S - V, and r follows the first-order filter's exact discretization, so a "
    "constant tau_ext is recovered exactly at rest. f_ext solves J'.f_ext = tau_ext in "
    "least squares (0 where J is singular). After a step that returns the hold the "
    "estimate is kept and the next step starts the integral afresh.")


def step_header(spec, step, works):
    """The header's lines for the step: the state's layout, step_init and step."""
    P, T = spec.name, spec.precision.c_type
    size = state_macro(P, "size")
    out = ["", *comment(
        f"The state of {P}_step: {T} state[{size}], owned by the caller (the step keeps "
        "nothing else between calls), set up by " + P + "_step_init and then read and "
        "written by every " + P + "_step. Its fields are at the offsets below, in numbers "
        "from the start (the manifest's state.fields gives the same). Named offsets, not a "
        f"struct: the state is then an array of {T} like every other argument, with no "
        "padding on any compiler, and bindings that read only the manifest (Python, an "
        "emulator) address the same numbers.", "/* ", " * ") + [" */"],
        f"#define {size} {step.size}"]
    for f in step.fields:
        out += comment(f"#define {state_macro(P, f.name)} {f.offset}  /* {shape_text(f)} "
                       f"{f.unit}: {f.doc} */", "", "   ")
    out += ["", *comment(f"{P}_step_init: the state from the joint positions q.", "/* ",
                         " * ")]
    parts = ["tau = the hold at rest there (S(q) where the law compensates gravity, "
             "clipped to the torque limits; zero for a NaN q)"]
    parts += ["c = the commands' defaults"] if step.has("c") else []
    parts += [f"{', '.join(a.name for a in step.init_inputs[1:])} as given"] if len(
        step.init_inputs) > 1 else []
    parts += ["the tank at its initial energy"] if step.has("tank_energy") else []
    out += comment(", ".join(parts) + ". On a status other than OK the state is finite but "
                   "not ready, and every step returns BAD_STATE until a step_init succeeds.",
                   " * ", " * ")
    out.append(" *")
    for a in step.init_inputs:
        out += comment(f"{a.name} {shape_text(a)} {layout(a)}, {a.unit}: {a.doc}.",
                       " *   ", " *     ")
    out += comment(f"state [{size}] vector: written in full.", " *   ", " *     ")
    out += _returns(P, spec, step.init_statuses, works["step_init"])
    out += [" */", init_prototype(P, step, T) + ";", ""]
    out += comment(f"{P}_step: one tick of the impedance law with its stages.", "/* ", " * ")
    for note in _NOTES + (_OBSERVER,) * bool(step.observed):
        out += comment(note.format(P=P), " * ", " * ")
    out.append(" *")
    out += comment(f"state [{size}] vector, read and written: as set up by {P}_step_init "
                   "and left by the last step.", " *   ", " *     ")
    for a in (*step.inputs, step.tau, *step.observed):
        out += comment(f"{a.name} {shape_text(a)} {layout(a)}, {a.unit}: {a.doc}.",
                       " *   ", " *     ")
    out += _returns(P, spec, step.statuses, works["step"])
    return out + [" */", step_prototype(P, step, T) + ";"]


def _returns(P, spec, codes, work):
    return (comment("Returns " + ", ".join(status_macro(P, c) for c in codes) + ".")
            + comment(f"Stack: at most {work_bytes(spec.precision, work)} bytes of "
                      "intermediates (work_bytes)."))


def _arg(a, c_type, **extra):
    return {"name": a.name, "c_type": c_type, "shape": list(a.shape), "layout": layout(a),
            "unit": a.unit, "doc": a.doc, **extra}


def step_manifest(spec, step, works):
    """The manifest's entries of step_init and step (in its ``functions``)."""
    T = spec.precision.c_type
    P = spec.name
    state = {"name": "state", "c_type": f"{T} *", "shape": [step.size], "layout": "vector",
             "unit": "see state.fields", "doc": "the step's state (state.fields)"}

    def codes(statuses):
        return {str(c): {"name": Status(c).name, "meaning": Status(c).text} for c in statuses}

    return [
        {"name": f"{P}_step_init", "law": "step_init", "equation": "stages",
         "wraps": f"{P}_impedance",
         "inputs": [_arg(a, f"const {T} *") for a in step.init_inputs],
         "outputs": [state], "status_codes": codes(step.init_statuses),
         "work_bytes": work_bytes(spec.precision, works["step_init"])},
        {"name": f"{P}_step", "law": "step", "equation": "stages", "wraps": f"{P}_impedance",
         "inputs": [dict(state, inout=True)] + [_arg(a, f"const {T} *") for a in step.inputs],
         "outputs": [_arg(a, f"{T} *") for a in (step.tau, *step.observed)],
         "status_codes": codes(step.statuses),
         "work_bytes": work_bytes(spec.precision, works["step"]),
         "n_instructions": step.core.n_instructions()},
    ]
