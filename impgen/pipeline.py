"""spec → model → laws → generated files: the steps behind ``impgen check`` and ``compile``."""

import dataclasses
from pathlib import Path

import casadi as cs
import numpy as np

from . import codegen, paths, progress
from .arm import dynamics, model as model_mod
from .spec import read as spec_mod, sampling
from .contracts import Precision, Status, Task
from .errors import SpecError
from .arm.kinematics import Arm
from .law import build_laws, forces, task_x

__all__ = ["check", "checked_model", "validate", "compile_spec", "default_out_dir"]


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


def _check_nominal(spec, model, laws):
    """Refuse a spec any of whose generated functions would return NONFINITE_OUTPUT at the
    nominal states: the laws as generated (:meth:`impgen.law.Law.evaluate`, the same graph
    as the C) at q from :func:`sampling.nominal_q`, qd = 0 and 0.1, x0 = X(q) and X(q) + 0.01,
    v0 = 0 and 0.01, f_int = 0 and 1, tau = 0, a run-time M, B or K the identity and the
    commands at their defaults.
    A law's torque points at ``impedance``, a plant function's output at the arm."""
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


def _tool_x(model):
    """X = L(q) as a CasADi Function (the graph of ``endpoint``'s x, which a spec's
    ``functions:`` may leave out)."""
    q = cs.SX.sym("q", model.n)
    return cs.Function("x", [q], [task_x(model, Arm(model, q))])


def checked_model(path):
    """The spec at ``path`` and its model, validated as far as the model goes (the planar
    task, a regular I(q)) without building the laws: for tools that use only the model,
    such as ``impgen analyze``. Raises SpecError."""
    spec = spec_mod.load(path)
    model = model_mod.build(spec)
    _check_planar(spec, model)
    with np.errstate(all="ignore"):  # non-finite values are reported, not warned about
        _check_inertia_regular(spec, model)
    forces.check(spec)  # a nonlinear K or B: a spring and a damper at rest
    return spec, model


def validate(path, precision=None):
    """Validate the spec at ``path`` fully and build its laws; returns (spec, model,
    laws). ``precision`` (a :class:`~impgen.contracts.Precision` or its name) overrides
    the spec's. Raises SpecError."""
    with progress.phase("read the spec, build the model"):
        spec, model = checked_model(path)
    if precision is not None:
        spec = dataclasses.replace(spec, precision=Precision(precision))
    laws = build_laws(spec, model)
    with progress.phase("check the nominal states"), np.errstate(all="ignore"):
        _check_nominal(spec, model, laws)
    return spec, model, laws


def check(path):
    """Validate the spec at ``path`` fully; returns (spec, model). Raises SpecError."""
    return validate(path)[:2]


def default_out_dir(spec):
    """``generated/<name>`` next to the spec's ``specs/`` folder, else beside the spec."""
    here = Path(spec.file).resolve().parent
    root = here.parent if here.name == "specs" else here
    return root / "generated" / spec.name


def compile_spec(path, out_dir=None, precision=None):
    """Generate the C, header, manifest and make fragment for the spec at ``path``.

    Returns the list of written files. ``out_dir`` defaults to :func:`default_out_dir`; it
    is checked before the long work starts, and written only once everything is rendered,
    all or nothing (:func:`codegen.write`): a failed compile leaves no folder behind and an
    earlier output unchanged. ``precision`` overrides the spec's ``precision:``.
    """
    if out_dir is not None:
        paths.check_output_dir(out_dir)
    with progress.phase(f"compile {path}" + (f" ({precision})" if precision else "")):
        spec, model, laws = validate(path, precision)
        if out_dir is None:
            out_dir = default_out_dir(spec)
            paths.check_output_dir(out_dir)
        with progress.phase("generate the C"):
            files = codegen.render(spec, model, laws)
        return codegen.write(files, out_dir)
