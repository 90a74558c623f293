"""spec → model → laws → generated files: the steps behind ``impgen check`` and ``compile``."""

from pathlib import Path

import casadi as cs
import numpy as np

from . import codegen, dynamics, model as model_mod, paths, reference, spec as spec_mod
from .errors import SpecError
from .law import build_laws

__all__ = ["check", "compile_spec", "default_out_dir"]


def _check_inertia_regular(spec, model, samples=8):
    """Refuse an arm whose joint-space inertia I(q) is singular (a joint moves no mass)."""
    q = cs.SX.sym("q", model.n)
    inertia = cs.Function("I", [q], [dynamics.crba(dynamics.Arm(model, q))])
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


def _arm_key(spec):
    """The top-level key that gives the arm: ``urdf`` or ``joints``."""
    return "urdf" if "urdf" in spec.lines else "joints"


def _nonfinite(spec, key, what, q, qd):
    state = f"q = [{', '.join(f'{v:.4g}' for v in q)}]"
    if qd is not None:
        state += f", qd = [{', '.join(f'{v:.4g}' for v in qd)}]"
    return SpecError(f"{what} would be NaN or infinite (status NONFINITE_OUTPUT) at the "
                     f"nominal state {state}: a value here is too large or too small for the "
                     "others (docs/spec.md, Ranges)", spec.file, spec.lines.get(key), key)


def nominal_states(spec):
    """Joint positions the arm is checked at: ``null_space.q_rest``, zero moved into the
    joint limits, the middle of the limits (0 for a joint without both), and 0.5 (rad or
    m) moved into the limits, a configuration away from the straight-arm singularity that
    zero often is (where the impedance law would not use M⁻¹)."""
    lower = np.array([j.limits.lower if j.limits.lower is not None else -np.inf
                      for j in spec.joints])
    upper = np.array([j.limits.upper if j.limits.upper is not None else np.inf
                      for j in spec.joints])
    both = np.isfinite(lower) & np.isfinite(upper)
    middle = np.zeros(spec.n)
    middle[both] = 0.5 * lower[both] + 0.5 * upper[both]
    states = [np.clip(np.zeros(spec.n), lower, upper), middle,
              np.clip(np.full(spec.n, 0.5), lower, upper)]
    if spec.null_space is not None:
        states.insert(0, np.array(spec.null_space.q_rest))
    unique = []
    for q in states:
        if not any(np.array_equal(q, u) for u in unique):
            unique.append(q)
    return unique


def _law_torques(spec, gains, q, J, S, inertia, e, v0, f_int):
    """Each of ``spec.laws``' torques (n,) at (q, qd = 0), where C = 0 and G = J̇·qd = 0,
    from J(q), S(q), I(q), the task error e, v0 and f_int (the formulas of DESIGN.md)."""
    n, m = J.shape[1], J.shape[0]
    comp = S if spec.gravity_compensation else 0.0
    stiff, damp = J.T @ (gains["K"] @ e), J.T @ (gains["B"] @ v0)
    out = {"stiffness": stiff + comp, "damping": damp, "stiffness_damping": stiff + damp + comp}
    if "impedance" in spec.laws:
        if m == n:
            norms = np.prod(np.linalg.norm(J, axis=0))
            measure = abs(np.linalg.det(J)) / norms if norms > 0 else 0.0
        else:
            diag = np.abs(np.diag(np.linalg.qr(J.T, mode="r")))
            measure = diag.min() / diag.max() if diag.max() > 0 else 0.0
        if not measure >= spec.singular_threshold:
            out["impedance"] = stiff + damp + S
        else:
            a_star = np.linalg.solve(gains["M"], gains["K"] @ e + gains["B"] @ v0 + f_int)
            if m == n:
                tau = inertia @ np.linalg.solve(J, a_star)
            else:
                ns, tau0 = spec.null_space, np.zeros(n)
                if ns is not None:
                    tau0 = ns.K @ (np.asarray(ns.q_rest) - q)
                Y = np.linalg.solve(inertia, np.column_stack([J.T, tau0]))
                tau = J.T @ np.linalg.solve(J @ Y[:, :-1], a_star - J @ Y[:, -1]) + tau0
            out["impedance"] = tau + S - J.T @ f_int
    return {law: out[law] for law in spec.laws}


def _check_nominal(spec, model):
    """Refuse a spec any of whose generated functions would return NONFINITE_OUTPUT at the
    nominal states, each at the key most likely responsible.

    States: q from :func:`nominal_states`; qd = 0 (friction also at qd = 0.1); x0 = X(q),
    and X(q) + 0.01; v0 = 0 and 0.01; f_int = 0 and 1; a run-time M, B or K is the
    identity. Evaluated in numpy from :mod:`impgen.reference`'s quantities (milliseconds;
    building the CasADi laws would take seconds and is left to compile)."""
    n, m = model.n, model.m
    imp = spec.impedance
    gains = {k: np.eye(m) if getattr(imp, k) is None else getattr(imp, k) for k in "MBK"}
    arm, tool = _arm_key(spec), ("tool" if "tool" in spec.lines else _arm_key(spec))
    V = reference.friction(model, np.full(n, 0.1))
    if not np.all(np.isfinite(V)):
        raise _nonfinite(spec, arm, "the friction torque V(qd)", np.zeros(n), np.full(n, 0.1))
    for q in nominal_states(spec):
        try:
            x, J = reference.task_x(model, q), reference.jacobian(model, q)
            if not (np.all(np.isfinite(x)) and np.all(np.isfinite(J))):
                raise _nonfinite(spec, tool, "the tool pose X(q) or the Jacobian J(q) "
                                 "(function endpoint)", q, None)
            S = reference.gravity_torque(model, q)
            if not np.all(np.isfinite(S)):
                raise _nonfinite(spec, "gravity", "the gravity torque S(q)", q, None)
            inertia = reference.mass_matrix(model, q)
            if not np.all(np.isfinite(J @ np.linalg.solve(inertia, J.T))):
                raise _nonfinite(spec, arm, "the mobility J·I⁻¹·Jᵀ (function mobility)", q,
                                 None)
            qdd = np.linalg.solve(inertia, J.T @ np.ones(m) - S)  # eq. (14), qd = tau = 0
            if not np.all(np.isfinite(qdd)):
                raise _nonfinite(spec, arm, "the plant's acceleration (function "
                                 "forward_dynamics)", q, None)
            for step in (0.0, 1.0):
                x0 = x + 0.01 * step
                if spec.task == "pose":
                    x0[3:] /= np.linalg.norm(x0[3:])
                e = reference.task_error(model, x0, q)
                torques = _law_torques(spec, gains, q, J, S, inertia, e,
                                       np.full(m, 0.01 * step), np.full(m, step))
                for law, tau in torques.items():
                    if not np.all(np.isfinite(tau)):
                        raise _nonfinite(spec, "impedance", f"the torque of law {law!r}",
                                         q, None)
        except np.linalg.LinAlgError as exc:
            raise _nonfinite(spec, arm, f"a linear solve ({exc})", q, None) from None


def check(path):
    """Validate the spec at ``path`` fully; returns (spec, model). Raises SpecError."""
    spec = spec_mod.load(path)
    model = model_mod.build(spec)
    _check_planar(spec, model)
    with np.errstate(all="ignore"):  # non-finite values are reported, not warned about
        _check_inertia_regular(spec, model)
        _check_nominal(spec, model)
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
