"""The numeric checks a spec gets once read, each refusal a SpecError at the spec line it
comes from: :func:`check_model` before the laws are built (a planar task's plane, a
regular I(q), a nonlinear K or B a spring and a damper at rest), :func:`check_laws` after
(no generated function NONFINITE_OUTPUT at the nominal states,
:func:`impgen.spec.sampling.nominal_q`)."""

import warnings

import casadi as cs
import numpy as np

from .arm import dynamics
from .arm.kinematics import Arm
from .contracts import Status, Task
from .errors import SpecError, SpecWarning
from .law import task_x
from .law.forces import Forces
from .spec import sampling
from .spec.description import ERROR

__all__ = ["check_model", "check_laws"]


def check_model(spec, model):
    """Refuse a planar task on an arm that leaves the plane, a singular I(q), and a
    nonlinear K or B that is no spring or damper at rest. Raises SpecError."""
    _check_planar(spec, model)
    with np.errstate(all="ignore"):  # non-finite values are reported, not warned about
        _check_inertia_regular(spec, model)
    _check_forces(spec)


def check_laws(spec, model, laws, step=None):
    """Refuse ``laws`` (:class:`~impgen.law.Law`) any of which returns NONFINITE_OUTPUT at
    the nominal states, and a stateful ``step`` (:class:`~impgen.law.step.Step`, or None)
    whose torque or next state would not be finite there. Raises SpecError."""
    with np.errstate(all="ignore"):
        _check_nominal(spec, model, laws, step)


def _check_inertia_regular(spec, model, samples=8):
    """Refuse an arm whose joint-space inertia I(q) is singular (a joint moves no mass)."""
    q = cs.SX.sym("q", model.n)
    inertia = cs.Function("I", [q], [dynamics.crba(Arm(model, q))])
    rng = np.random.default_rng(0)
    for _ in range(samples):
        q = rng.uniform(-np.pi, np.pi, model.n)
        Iq = np.array(inertia(q))
        if not np.all(np.isfinite(Iq)):
            raise _nonfinite(spec, _arm_key(spec), "the joint-space inertia I(q)", q, None)
        try:
            eig, vec = np.linalg.eigh(Iq)
        except np.linalg.LinAlgError as exc:
            raise _nonfinite(spec, _arm_key(spec), f"the eigenvalues of I(q) ({exc})", q,
                             None) from None
        if not eig[0] > 1e-10 * max(eig[-1], 1e-300):
            joint = int(np.argmax(np.abs(vec[:, 0])))
            line = spec.lines["joints[]"][joint]
            raise SpecError(
                f"the joint-space inertia I(q) is singular (smallest eigenvalue {eig[0]:.3g}, "
                f"largest {eig[-1]:.3g}): joint {spec.joints[joint].name!r} moves no mass or "
                "inertia along its axis; give the links it carries mass or inertia",
                spec.file, line, f"joints[{joint}]")


def _check_planar(spec, model, samples=8):
    """Refuse a planar task on an arm whose tool can leave the base x–y plane."""
    if not spec.task.planar:
        return
    q = cs.SX.sym("q", model.n)
    jac = cs.Function("J", [q], [Arm(model, q).geometric_jacobian()])
    rng = np.random.default_rng(1)
    for _ in range(samples):
        J = np.array(jac(rng.uniform(-np.pi, np.pi, model.n)))
        off_plane = np.abs(J[[2, 3, 4], :]).max(axis=0)  # vz, wx, wy per joint
        scale = max(np.abs(J).max(), 1.0)
        if off_plane.max() > 1e-9 * scale:
            joint = int(np.argmax(off_plane))
            raise SpecError(
                f"task {spec.task!r} needs a planar arm (revolute axes along base z, "
                f"prismatic axes in the x–y plane), but joint {spec.joints[joint].name!r} "
                "moves the tool out of that plane", spec.file, spec.lines["task"], "task")


def _arm_key(spec):
    """The top-level key that gives the arm: ``urdf`` or ``joints``."""
    return "urdf" if "urdf" in spec.lines else "joints"


def _nonfinite(spec, key, what, q, qd):
    state = f"q = [{', '.join(f'{v:.4g}' for v in q)}]"
    if qd is not None:
        state += f", qd = [{', '.join(f'{v:.4g}' for v in qd)}]"
    return SpecError(f"{what} would be NaN or infinite (status "
                     f"{Status.NONFINITE_OUTPUT.name}) at the nominal state {state}: a value "
                     "here is too large or too small for the others (docs/spec.md, Ranges)",
                     spec.file, spec.lines.get(key), key)


def _check_nominal(spec, model, laws, stateful):
    """Refuse a spec any of whose generated functions would return NONFINITE_OUTPUT at the
    nominal states: the laws as generated (:meth:`impgen.law.Law.evaluate`, the same graph
    as the C) at q from :func:`sampling.nominal_q`, qd = 0 and 0.1, x0 = X(q) and X(q) + 0.01,
    v0 = 0 and 0.01, f_int = 0 and 1, tau = 0, a run-time M, B or K the identity and the
    commands at their defaults; and the stateful step (:meth:`~impgen.law.step.Step.evaluate`)
    one tick from :func:`_initial_state` with the same inputs as requests.
    A law's torque points at ``impedance``, a plant function's output at the arm, the
    step's at ``stages``."""
    n, m = model.n, model.m
    eye = np.eye(m).ravel()
    tool_x = _tool_x(model)
    for q in sampling.nominal_q(spec):
        for step in (0.0, 1.0):
            qd = np.full(n, 0.1 * step)
            x = np.array(tool_x(q), dtype=float).ravel()
            if not np.all(np.isfinite(x)):
                raise _nonfinite(spec, "tool" if "tool" in spec.lines else _arm_key(spec),
                                 "the tool pose X(q)", q, qd)
            x0 = x + 0.01 * step
            if spec.task is Task.POSE:
                x0[3:] /= np.linalg.norm(x0[3:])
            values = {"q": q, "qd": qd, "x0": x0, "v0": np.full(m, 0.01 * step),
                      "f_int": np.full(m, step), "tau": np.zeros(n), "M": eye, "B": eye,
                      "K": eye, "c": np.array([c.default for c in spec.commands])}
            for law in laws:
                try:
                    outs = law.evaluate(**values)[:-1]
                    finite = all(np.all(np.isfinite(o)) for o in outs)
                except np.linalg.LinAlgError:  # the kernel's solve of a non-finite J
                    finite = False
                if not finite and law.hold is not None:
                    raise _nonfinite(spec, "impedance", f"law {law.name!r}", q, qd)
                if not finite:
                    raise _nonfinite(spec, _arm_key(spec), f"{spec.name}_{law.name}", q, qd)
            if stateful is not None:
                _check_step(spec, model, stateful, values, q, qd)


def _initial_state(spec, model, step):
    """The state step_init leaves, as far as the arithmetic goes: ready 1, the commands at
    their defaults, a run-time M, B, K the identity, the tank at ``initial``, the rest 0
    (the last torque, which only the rate limit reads after the arithmetic, included)."""
    state = np.zeros(step.size)
    eye = np.eye(model.m).ravel()
    start = {"ready": [1.0], "c": [c.default for c in spec.commands], "M": eye, "B": eye,
             "K": eye}
    if spec.stages.energy_tank is not None:
        start["tank_energy"] = [spec.stages.energy_tank.initial]
    for f in step.fields:
        if f.name in start:
            state[f.offset:f.offset + f.size] = start[f.name]
    return state


def _check_step(spec, model, step, values, q, qd):
    """One tick of ``step`` (dt = max_dt, else 1 ms) from :func:`_initial_state` at the
    nominal ``values``: its torque and next state finite, the state it starts from valid."""
    dt = spec.stages.max_dt or 1e-3
    try:
        tau, _, ok, nxt = step.evaluate(_initial_state(spec, model, step), dt, **values)
        finite = np.all(np.isfinite(tau)) and np.all(np.isfinite(nxt))
    except np.linalg.LinAlgError:
        finite, ok = False, True
    if not ok:
        raise RuntimeError(f"{spec.name}_step finds step_init's state invalid")
    if not finite:
        raise _nonfinite(spec, "stages", f"{spec.name}_step", q, qd)


def _tool_x(model):
    """X = L(q) as a CasADi Function (the graph of ``endpoint``'s x, which a spec's
    ``functions:`` may leave out)."""
    q = cs.SX.sym("q", model.n)
    return cs.Function("x", [q], [task_x(model, Arm(model, q))])


def _at(spec, values):
    return ", ".join(f"{c.name} = {v:g}" for c, v in zip(spec.commands, values)) or "no commands"


def _check_forces(spec):
    """Refuse a nonlinear K or B that is not a spring or a damper where it matters
    (docs/spec.md, "Nonlinear impedance"): at e = 0 (de = 0) the potential's Hessian is
    positive definite at the default commands and semidefinite across their ranges (the
    dissipation's semidefinite), a force is zero with a Jacobian whose symmetric part is
    definite (K) or semidefinite (B), a matrix of commands is symmetric and definite (K) or
    semidefinite (B). A force whose Jacobian is not symmetric near 0 is no potential's
    gradient: a SpecWarning (it can pump energy into a contact). SpecError otherwise, at
    the expression's line."""
    c = cs.SX.sym("c", len(spec.commands))
    forces = Forces(spec, {"c": c})
    for key in forces.parsed:
        _check_force(spec, key, forces, c)


def _check_force(spec, key, forces, c):
    """The checks of :func:`_check_forces` for force ``key`` ("K" or "B"), at each of the
    :func:`~impgen.spec.sampling.command_samples`."""
    m, nonlinear = spec.m, getattr(spec.impedance, key)
    first = nonlinear.exprs[0]
    err = cs.SX.sym(ERROR[key], m)
    f = forces.force(key, err)
    fn = cs.Function("f", [err, c], [f, cs.jacobian(f, err)])
    what = {"potential": "the potential's Hessian", "dissipation": "the dissipation's "
            "Hessian", "force": "the force's Jacobian", "matrix": key}[nonlinear.kind]
    rng, warned = np.random.default_rng(1), False
    for i, values in enumerate(sampling.command_samples(spec)):
        f0, j0 = (np.array(v, dtype=float) for v in fn(np.zeros(m), values))
        f0 = f0.ravel()
        if not (np.all(np.isfinite(f0)) and np.all(np.isfinite(j0))):
            raise _at_line(spec, first, f"{key} is not finite at {ERROR[key]} = 0 "
                                        f"({_at(spec, values)})")
        scale = max(np.abs(j0).max(), 1e-300)
        if nonlinear.kind == "force" and np.abs(f0).max() > 1e-9 * scale:
            raise _at_line(spec, first, f"the {key} force at {ERROR[key]} = 0 must be 0, got "
                           f"{', '.join(f'{v:.6g}' for v in f0)} ({_at(spec, values)})")
        eig = np.linalg.eigvalsh(0.5 * (j0 + j0.T))
        definite = key == "K" and i == 0
        if (definite and eig.min() <= 1e-12 * scale) or eig.min() < -1e-12 * scale:
            need = "positive definite" if definite else "positive semidefinite"
            raise _at_line(spec, first, f"{what} at {ERROR[key]} = 0 must be {need} "
                           f"({_at(spec, values)}: eigenvalues "
                           f"{', '.join(f'{v:.6g}' for v in eig)})")
        if nonlinear.kind == "force" and not warned:
            warned = _warn_non_conservative(spec, key, fn, values, rng, first.line)


def _at_line(spec, expression, message):
    """The SpecError of ``message`` at the spec line of ``expression``."""
    return SpecError(message, spec.file, expression.line, expression.key)


def _warn_non_conservative(spec, key, fn, values, rng, line):
    """Warn (a SpecWarning at ``line``) and return True if the Jacobian of force ``key``
    (``fn``'s second output) is not symmetric at 4 random errors of up to 0.1."""
    for e in rng.uniform(-0.1, 0.1, (4, spec.m)):
        j = np.array(fn(e, values)[1], dtype=float)
        if np.abs(j - j.T).max() > 1e-6 * max(np.abs(j).max(), 1e-300):
            warnings.warn_explicit(
                f"the {key} force is not the gradient of a potential (its Jacobian "
                f"is not symmetric at {ERROR[key]} = "
                f"({', '.join(f'{v:.3g}' for v in e)})): a non-conservative "
                "stiffness can pump energy into a contact; a potential avoids it",
                SpecWarning, spec.file, line or 0)
            return True
    return False
