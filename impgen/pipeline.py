"""spec → model → laws → generated files: the steps behind ``impgen check`` and ``compile``."""

from pathlib import Path

import casadi as cs
import numpy as np

from . import codegen, dynamics, model as model_mod, paths, spec as spec_mod
from .errors import SpecError
from .law import build_laws

__all__ = ["check", "compile_spec", "default_out_dir"]


def _check_inertia_regular(spec, model, samples=8):
    """Refuse an arm whose joint-space inertia I(q) is singular (a joint moves no mass)."""
    q = cs.SX.sym("q", model.n)
    inertia = cs.Function("I", [q], [dynamics.crba(dynamics.Arm(model, q))])
    rng = np.random.default_rng(0)
    for _ in range(samples):
        Iq = np.array(inertia(rng.uniform(-np.pi, np.pi, model.n)))
        eig, vec = np.linalg.eigh(Iq)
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
    if spec.task not in ("planar", "planar_pose"):
        return
    q = cs.SX.sym("q", model.n)
    jac = cs.Function("J", [q], [dynamics.Arm(model, q).geometric_jacobian()])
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


def check(path):
    """Validate the spec at ``path`` fully; returns (spec, model). Raises SpecError."""
    spec = spec_mod.load(path)
    model = model_mod.build(spec)
    _check_planar(spec, model)
    _check_inertia_regular(spec, model)
    return spec, model


def default_out_dir(spec):
    """``generated/<name>`` next to the spec's ``specs/`` folder, else beside the spec."""
    here = Path(spec.file).resolve().parent
    root = here.parent if here.name == "specs" else here
    return root / "generated" / spec.name


def compile_spec(path, out_dir=None):
    """Generate the C, header, manifest and make fragment for the spec at ``path``.

    Returns the list of written files. ``out_dir`` defaults to :func:`default_out_dir`; it
    is checked before the long work starts, and written only once everything is rendered,
    all or nothing (:func:`codegen.write`): a failed compile leaves no folder behind and an
    earlier output unchanged.
    """
    if out_dir is not None:
        paths.check_output_dir(out_dir)
    spec, model = check(path)
    if out_dir is None:
        out_dir = default_out_dir(spec)
        paths.check_output_dir(out_dir)
    laws = build_laws(spec, model)
    files = codegen.render(spec, model, laws)
    return codegen.write(files, out_dir)
