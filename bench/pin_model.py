"""The Pinocchio C++ peer of `make bench`: model header, gains header, cached build, runs.

Pinocchio's URDF parser is a compiled library; to keep the C++ benchmark header-only (no
-lpinocchio, nothing built without -march=native on the timed path), the model is read here
with Python pinocchio and written out as C++ source that rebuilds the same model:

    write_model_header(urdf, base, tip, out_path)   # -> a header with impgen_pin_model()
    build_pinocchio_bench(arm, urdf, base, tip, gains, runtime_gains, out_dir)  # -> exe

The model written is the base→tip chain only, in the base frame (the universe of the
rebuilt model *is* the base frame; gravity is given in it):

- joints off the chain (the Panda's fingers) are locked at their neutral value with
  ``pinocchio.buildReducedModel``; by default their links' inertias are zeroed first
  (``offchain_inertia="drop"``), because impgen leaves links below off-chain movable joints
  out of its model (impgen/urdf.py; tests/test_pinocchio.py does the same), so the peer
  computes the same tau as impgen. ``offchain_inertia="keep"`` lumps them into the chain
  instead, as ``buildReducedModel`` alone would;
- each chain joint becomes ``addJoint(parent, JointModelRX()/.../RevoluteUnaligned(axis)/
  PX()/.../PrismaticUnaligned(axis), SE3(R, p), name)`` + ``appendBodyToJoint(j, Inertia)``
  (the inertia of everything rigidly attached to that joint, as the reduced model holds
  it); continuous joints (RUB*) become their bounded twins, so q is one angle per joint;
- the tip frame is added as an OP_FRAME named "tip" (no other frames: nothing to update);
- the URDF's joint friction (``<dynamics damping friction>``: viscous and Coulomb, which
  Pinocchio's ``nonLinearEffects`` leaves out) is written as constants, and the law adds
  V(qd) = viscous·qd + coulomb·tanh(qd/eps) (eps = 0.01, impgen's default) so that tau is
  impgen's eq. (15) exactly; the Panda's URDF has damping 0.003 N·m·s/rad per joint.
  ``friction=False`` leaves it out (h = C + S only).

Every number is printed with 17 significant digits (round-trips a double exactly).
``frame_placement_check`` rebuilds the same model in Python from the same description and
compares it with the reduced URDF model: tip pose, J, J̇·qd, I(q), C + S.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
CPP_SOURCE = HERE / "pinocchio_bench.cpp"
DEFAULT_GRAVITY = (0.0, 0.0, -9.81)
COULOMB_EPS = 0.01  # impgen's default smoothing of Coulomb friction (impgen/spec.py)

# Compile flags (see the module docstring of bench/pinocchio_bench.cpp). Pinocchio's own
# CMake target (pinocchio::pinocchio_headers) exports exactly these four definitions; we do
# NOT define PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION, which would route the algorithms to
# the wheel's precompiled (generic-x86-64) library.
CXX_FLAGS = ["-O3", "-march=native", "-DNDEBUG", "-std=c++17"]
PIN_DEFINES = ["-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
               "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", "-DBOOST_FUSION_INVOKE_MAX_ARITY=12"]

_KINDS = {  # pinocchio shortname -> (C++ joint model, revolute?, fixed axis or None)
    "JointModelRX": ("RX", True, (1, 0, 0)), "JointModelRY": ("RY", True, (0, 1, 0)),
    "JointModelRZ": ("RZ", True, (0, 0, 1)),
    "JointModelRUBX": ("RX", True, (1, 0, 0)), "JointModelRUBY": ("RY", True, (0, 1, 0)),
    "JointModelRUBZ": ("RZ", True, (0, 0, 1)),
    "JointModelRevoluteUnaligned": ("RevoluteUnaligned", True, None),
    "JointModelRevoluteUnboundedUnaligned": ("RevoluteUnaligned", True, None),
    "JointModelPX": ("PX", False, (1, 0, 0)), "JointModelPY": ("PY", False, (0, 1, 0)),
    "JointModelPZ": ("PZ", False, (0, 0, 1)),
    "JointModelPrismaticUnaligned": ("PrismaticUnaligned", False, None),
}


def _pin():
    import pinocchio
    return pinocchio


def _g(x):
    """One double, 17 significant digits."""
    x = float(x)
    if not np.isfinite(x):
        raise ValueError(f"non-finite number in the model: {x}")
    return "%.17g" % x


@dataclass
class JointRecord:
    name: str
    kind: str              # RX RY RZ RevoluteUnaligned PX PY PZ PrismaticUnaligned
    axis: np.ndarray       # unit axis in the joint frame
    parent: int            # parent joint index in the rebuilt model (0 = base)
    R: np.ndarray          # placement in the parent joint's frame (the base frame for j = 1)
    p: np.ndarray
    mass: float            # inertia supported by this joint, in the joint frame
    lever: np.ndarray
    I_com: np.ndarray      # rotational inertia about the centre of mass
    viscous: float = 0.0
    coulomb: float = 0.0


@dataclass
class ChainDescription:
    urdf: str
    urdf_sha256: str
    base: str
    tip: str
    gravity: np.ndarray    # base frame
    joints: list
    tip_parent: int
    tip_R: np.ndarray
    tip_p: np.ndarray
    offchain: list = field(default_factory=list)  # names of the locked joints
    offchain_inertia: str = "drop"
    friction: bool = True

    @property
    def n(self):
        return len(self.joints)


def reduced_urdf_model(urdf_path, base, tip, gravity=DEFAULT_GRAVITY, offchain_inertia="drop"):
    """Python pinocchio's model of the base→tip chain, straight from the URDF.

    Returns (model, tip frame id, oMb): the reduced model in the URDF root's frame, with
    gravity set to ``gravity`` rotated from the base frame into the root frame, and the
    base frame's (constant) placement oMb in the root frame.
    """
    pin = _pin()
    if offchain_inertia not in ("drop", "keep"):
        raise ValueError(f"offchain_inertia must be 'drop' or 'keep', not {offchain_inertia!r}")
    full = pin.buildModelFromUrdf(str(urdf_path))
    for name in (base, tip):
        if not full.existFrame(name):
            raise ValueError(f"{urdf_path}: no link or frame named {name!r}")
    tip_joint = full.frames[full.getFrameId(tip)].parentJoint
    base_joint = full.frames[full.getFrameId(base)].parentJoint
    if base_joint != 0:
        raise ValueError(f"{urdf_path}: base {base!r} moves (it hangs below joint "
                         f"{full.names[base_joint]!r}); the base must be fixed to the root")
    chain = set(full.supports[tip_joint]) - {0}
    off = [i for i in range(1, full.njoints) if i not in chain]
    if offchain_inertia == "drop":
        for i in off:
            full.inertias[i] = pin.Inertia.Zero()
    model = pin.buildReducedModel(full, off, pin.neutral(full)) if off else full
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    oMb = data.oMf[model.getFrameId(base)].copy()
    model.gravity = pin.Motion(oMb.rotation @ np.asarray(gravity, float), np.zeros(3))
    return model, model.getFrameId(tip), oMb, [full.names[i] for i in off]


def describe_chain(urdf_path, base, tip, gravity=DEFAULT_GRAVITY, offchain_inertia="drop",
                   friction=True):
    """The rebuilt model's description (base frame), from the reduced URDF model."""
    urdf_path = Path(urdf_path)
    model, tip_id, oMb, off = reduced_urdf_model(urdf_path, base, tip, gravity,
                                                 offchain_inertia)
    bMo = oMb.inverse()
    joints = []
    for i in range(1, model.njoints):
        jm = model.joints[i]
        short = jm.shortname()
        if short not in _KINDS:
            raise ValueError(f"{urdf_path}: joint {model.names[i]!r} is a {short}; supported: "
                             "revolute (aligned, unaligned, continuous) and prismatic")
        kind, _, axis = _KINDS[short]
        axis = np.array(axis, float) if axis is not None else np.array(jm.extract().axis, float)
        placement = model.jointPlacements[i]
        if model.parents[i] == 0:
            placement = bMo * placement
        Y = model.inertias[i]
        iv = model.joints[i].idx_v
        joints.append(JointRecord(
            name=model.names[i], kind=kind, axis=axis, parent=int(model.parents[i]),
            R=np.array(placement.rotation), p=np.array(placement.translation),
            mass=float(Y.mass), lever=np.array(Y.lever), I_com=np.array(Y.inertia),
            viscous=float(model.damping[iv]) if friction else 0.0,
            coulomb=float(model.friction[iv]) if friction else 0.0))
    frame = model.frames[tip_id]
    return ChainDescription(
        urdf=str(urdf_path), urdf_sha256=hashlib.sha256(urdf_path.read_bytes()).hexdigest(),
        base=base, tip=tip, gravity=np.asarray(gravity, float), joints=joints,
        tip_parent=int(frame.parentJoint), tip_R=np.array(frame.placement.rotation),
        tip_p=np.array(frame.placement.translation), offchain=off,
        offchain_inertia=offchain_inertia, friction=friction)


def python_model(desc):
    """The model the header rebuilds, built the same way with the Python API."""
    pin = _pin()
    model = pin.Model()
    for j in desc.joints:
        if j.kind in ("RevoluteUnaligned", "PrismaticUnaligned"):
            jm = getattr(pin, "JointModel" + j.kind)(j.axis)
        else:
            jm = getattr(pin, "JointModel" + j.kind)()
        idx = model.addJoint(j.parent, jm, pin.SE3(j.R, j.p), j.name)
        model.appendBodyToJoint(idx, pin.Inertia(j.mass, j.lever, j.I_com), pin.SE3.Identity())
    model.addFrame(pin.Frame("tip", desc.tip_parent, pin.SE3(desc.tip_R, desc.tip_p),
                             pin.FrameType.OP_FRAME))
    model.gravity = pin.Motion(desc.gravity, np.zeros(3))
    return model


def _mat3(R):
    return "(Eigen::Matrix3d() << " + ", ".join(_g(x) for x in np.asarray(R).ravel()) + \
        ").finished()"


def _vec3(v):
    return "Eigen::Vector3d(" + ", ".join(_g(x) for x in v) + ")"


def header_text(desc):
    """C++ header: ``inline pinocchio::Model impgen_pin_model()`` and the chain's constants."""
    n = desc.n
    lines = [
        "// Generated by bench/pin_model.py: do not edit.",
        f"// URDF {desc.urdf}",
        f"//   sha256 {desc.urdf_sha256}",
        f"// chain {desc.base} -> {desc.tip}, {n} joints: {', '.join(j.name for j in desc.joints)}",
        f"// locked off the chain (neutral value, inertia {desc.offchain_inertia}): "
        f"{', '.join(desc.offchain) or 'none'}",
        "// The universe of this model is the base frame; gravity is expressed in it.",
        "#pragma once",
        "#if __has_include(\"pinocchio/multibody/model.hpp\")",
        "#include \"pinocchio/multibody/model.hpp\"  // Pinocchio 2/3",
        "#else",
        "#include \"pinocchio/multibody.hpp\"  // Pinocchio 4",
        "#endif",
        "#include \"pinocchio/multibody/joint.hpp\"",
        "",
        f"#define IMPGEN_PIN_NV {n}",
        "#define IMPGEN_PIN_TIP_FRAME \"tip\"",
        f"#define IMPGEN_PIN_HAS_VISCOUS {int(any(j.viscous for j in desc.joints))}",
        f"#define IMPGEN_PIN_HAS_COULOMB {int(any(j.coulomb for j in desc.joints))}",
        f"static const double IMPGEN_PIN_VISCOUS[{n}] = "
        "{" + ", ".join(_g(j.viscous) for j in desc.joints) + "};  // N·m·s/rad (N·s/m)",
        f"static const double IMPGEN_PIN_COULOMB[{n}] = "
        "{" + ", ".join(_g(j.coulomb) for j in desc.joints) + "};  // N·m (N)",
        f"static const double IMPGEN_PIN_COULOMB_EPS = {_g(COULOMB_EPS)};  // rad/s (m/s)",
        "",
        "inline pinocchio::Model impgen_pin_model() {",
        "  using namespace pinocchio;",
        "  Model model;",
        "  JointIndex j;",
    ]
    for k, j in enumerate(desc.joints, start=1):
        if j.kind in ("RevoluteUnaligned", "PrismaticUnaligned"):
            jm = f"JointModel{j.kind}({_vec3(j.axis)})"
        else:
            jm = f"JointModel{j.kind}()"
        lines += [
            f"  j = model.addJoint({j.parent}, {jm},",
            f"                     SE3({_mat3(j.R)},",
            f"                         {_vec3(j.p)}),",
            f"                     \"{j.name}\");",
            f"  model.appendBodyToJoint(j, Inertia({_g(j.mass)}, {_vec3(j.lever)},",
            f"                                     {_mat3(j.I_com)}),",
            "                          SE3::Identity());",
        ]
    lines += [
        f"  model.addFrame(Frame(IMPGEN_PIN_TIP_FRAME, {desc.tip_parent},",
        f"                       SE3({_mat3(desc.tip_R)},",
        f"                           {_vec3(desc.tip_p)}),",
        "                       OP_FRAME));",
        f"  model.gravity = Motion({_vec3(desc.gravity)}, Eigen::Vector3d::Zero());",
        "  return model;",
        "}",
        "",
    ]
    return "\n".join(lines)


def _write_atomic(path, text):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".")
    with os.fdopen(fd, "w") as fh:
        fh.write(text)
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)
    return path


def write_model_header(urdf_path, base, tip, out_path, gravity=DEFAULT_GRAVITY,
                       offchain_inertia="drop", friction=True):
    """Write the C++ model header for the base→tip chain of ``urdf_path``; returns its path.

    ``gravity`` is in the base frame. See the module docstring for ``offchain_inertia`` and
    ``friction``.
    """
    desc = describe_chain(urdf_path, base, tip, gravity, offchain_inertia, friction)
    return _write_atomic(out_path, header_text(desc))


def frame_placement_check(urdf_path, base, tip, gravity=DEFAULT_GRAVITY,
                          offchain_inertia="drop", count=20, seed=0, rtol=1e-12):
    """The rebuilt model (built in Python like the header) against the reduced URDF model.

    At ``count`` random states compares, all in the base frame: the tip's position and
    rotation, its LOCAL_WORLD_ALIGNED Jacobian, J̇·qd (classical acceleration at qdd = 0),
    I(q) and C + S. Returns the largest relative error per quantity; raises AssertionError
    above ``rtol``.
    """
    pin = _pin()
    desc = describe_chain(urdf_path, base, tip, gravity, offchain_inertia)
    ref, ref_tip, oMb, _ = reduced_urdf_model(urdf_path, base, tip, gravity, offchain_inertia)
    new = python_model(desc)
    if ref.nq != new.nq:  # continuous joints: (cos, sin) in the URDF model
        raise NotImplementedError("frame_placement_check: continuous joints")
    Rb, pb = oMb.rotation, oMb.translation
    rng = np.random.default_rng(seed)
    errs = {}
    LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def quantities(model, tip_id, q, v, to_base):
        d = model.createData()
        pin.forwardKinematics(model, d, q, v, np.zeros(model.nv))
        pin.updateFramePlacements(model, d)
        T = d.oMf[tip_id]
        acc = pin.getFrameClassicalAcceleration(model, d, tip_id, LWA).vector
        pin.computeJointJacobians(model, d, q)
        J = pin.getFrameJacobian(model, d, tip_id, LWA)
        M = pin.crba(model, d, q)
        M = np.triu(M) + np.triu(M, 1).T
        h = pin.nonLinearEffects(model, d, q, v)
        p, R = T.translation, T.rotation
        if to_base:
            p, R = Rb.T @ (p - pb), Rb.T @ R
            J = np.vstack([Rb.T @ J[:3], Rb.T @ J[3:]])
            acc = np.concatenate([Rb.T @ acc[:3], Rb.T @ acc[3:]])
        return dict(p=p, R=R, J=J, G=acc, I=M, h=h.copy())

    for _ in range(count):
        q = rng.uniform(-np.pi, np.pi, new.nq)
        v = rng.uniform(-2, 2, new.nv)
        a = quantities(ref, ref_tip, q, v, True)
        b = quantities(new, new.getFrameId("tip"), q, v, False)
        for k in a:
            e = np.linalg.norm(a[k] - b[k]) / max(np.linalg.norm(a[k]), 1.0)
            errs[k] = max(errs.get(k, 0.0), e)
    bad = {k: e for k, e in errs.items() if e > rtol}
    assert not bad, f"rebuilt model differs from the URDF model: {bad}"
    return errs


# ---------------------------------------------------------------------------------------
# gains, records, build, run


def _as_matrix(value, n, what):
    a = np.asarray(value, float)
    if a.ndim == 0:
        return np.eye(n) * float(a)
    if a.shape == (n,):
        return np.diag(a)
    if a.shape == (n, n):
        return a
    raise ValueError(f"{what}: expected a scalar, {n} diagonal entries or {n}x{n}, "
                     f"got shape {a.shape}")


def _arr(name, values, comment=""):
    vals = ", ".join(_g(x) for x in np.asarray(values, float).ravel())
    return f"static const double {name}[{np.size(values)}] = {{{vals}}};{comment}"


def gains_header_text(n, gains, runtime_gains):
    """The constant-parameter header the benchmark includes through CONST_GAINS_HEADER.

    Constant gains (``runtime_gains`` false): M, B, K, each 6 diagonal entries or 6x6.
    If all three are diagonal, ``IMPGEN_GAINS_DIAG`` is 1 and M_DIAG, B_DIAG, K_DIAG are
    written; otherwise the full row-major matrices M_MAT, B_MAT, K_MAT (the law then
    precomputes M⁻¹, M⁻¹K and M⁻¹B once). With run-time gains M, B, K come with each state
    and are not needed here. For n > 6 (redundant): K_n, B_n (scalar, n diagonal, or n×n,
    written n×n row-major as KN, BN) and q_rest (n) are required.
    """
    lines = ["// Generated by bench/pin_model.py: do not edit.", "#pragma once",
             f"#define IMPGEN_GAINS_NV {n}"]
    if not runtime_gains:
        mats = {k: _as_matrix(gains[k], 6, k) for k in ("M", "B", "K")}
        diag = all(np.count_nonzero(m - np.diag(np.diag(m))) == 0 for m in mats.values())
        lines.append(f"#define IMPGEN_GAINS_DIAG {int(diag)}")
        for k, m in mats.items():
            if diag:
                lines.append(_arr(f"{k}_DIAG", np.diag(m)))
            else:
                lines.append(_arr(f"{k}_MAT", m, "  // row-major"))
    if n > 6:
        for k in ("K_n", "B_n", "q_rest"):
            if k not in gains:
                raise ValueError(f"a redundant arm (n = {n}) needs gains[{k!r}]")
        lines.append(_arr("KN", _as_matrix(gains["K_n"], n, "K_n"), "  // row-major"))
        lines.append(_arr("BN", _as_matrix(gains["B_n"], n, "B_n"), "  // row-major"))
        q_rest = np.asarray(gains["q_rest"], float)
        if q_rest.shape != (n,):
            raise ValueError(f"q_rest: expected {n} numbers, got shape {q_rest.shape}")
        lines.append(_arr("Q_REST", q_rest))
    return "\n".join(lines) + "\n"


def record_layout(n, runtime_gains):
    """[(name, size)] of one state record of the states file, in order."""
    lay = [("q", n), ("qd", n), ("x0", 7), ("v0", 6), ("f_int", 6)]
    if runtime_gains:
        lay += [("M", 36), ("B", 36), ("K", 36)]
    return lay


def write_states(path, records):
    """Write state records (an array of shape (states, record size)) as raw doubles."""
    arr = np.ascontiguousarray(np.asarray(records, dtype="<f8"))
    if arr.ndim != 2:
        raise ValueError("records: expected a 2-D array (states × record size)")
    Path(path).write_bytes(arr.tobytes())
    return Path(path)


def pin_include_dirs():
    """Include dirs of the installed pinocchio wheel (cmeel): prefix/include and eigen3."""
    pin = _pin()
    p = Path(pin.__file__).resolve()
    for parent in p.parents:
        if parent.name == "cmeel.prefix":
            inc = parent / "include"
            break
    else:
        raise RuntimeError(f"cannot find cmeel.prefix above {p}: not a cmeel wheel?")
    dirs = [inc, inc / "eigen3"]
    for d in dirs:
        if not d.is_dir():
            raise RuntimeError(f"missing include dir {d}")
    if not (inc / "pinocchio" / "config.hpp").exists():
        raise RuntimeError(f"no pinocchio headers in {inc}")
    return [str(d) for d in dirs]


def _compiler_id(cxx):
    try:
        return subprocess.run([cxx, "--version"], capture_output=True, text=True,
                              check=True).stdout.splitlines()[0]
    except (OSError, subprocess.CalledProcessError) as exc:
        raise RuntimeError(f"C++ compiler {cxx!r} not usable: {exc}") from exc


def build_pinocchio_bench(arm_name, urdf, base, tip, gains, runtime_gains, out_dir,
                          gravity=DEFAULT_GRAVITY, offchain_inertia="drop", friction=True,
                          cxx=None, verbose=False):
    """Build (or reuse) the Pinocchio C++ benchmark for one arm; returns the executable.

    ``gains``: dict with "M", "B", "K" (6 diagonal entries or 6x6; ignored when
    ``runtime_gains``) and, for n > 6, "K_n", "B_n" (scalar, n diagonal, or n×n) and
    "q_rest" (n). ``runtime_gains``: compile with -DRUNTIME_GAINS, so each state record
    carries M, B, K (36 each, row-major) after f_int. ``out_dir`` gets the two generated
    headers and the binary, named by a hash of the C++ source, both headers, the flags,
    the compiler and the pinocchio version: an existing binary of the same hash is reused
    (~2 minutes saved). A real build's compile time and command line go to the side-car
    ``<exe>.json`` (see ``compile_seconds``).
    """
    pin = _pin()
    cxx = cxx or os.environ.get("CXX", "c++")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    desc = describe_chain(urdf, base, tip, gravity, offchain_inertia, friction)
    model_h = header_text(desc)
    gains_h = gains_header_text(desc.n, gains, runtime_gains)
    defines = ["-DRUNTIME_GAINS"] if runtime_gains else []
    flags = CXX_FLAGS + PIN_DEFINES + defines
    key = hashlib.sha256("\0".join([
        CPP_SOURCE.read_text(), model_h, gains_h, " ".join(flags), _compiler_id(cxx),
        pin.__version__, " ".join(pin_include_dirs())]).encode()).hexdigest()[:16]
    mode = "rt" if runtime_gains else "const"
    stem = f"pinocchio_bench_{arm_name}_{mode}_{key}"
    exe = out_dir / stem
    if exe.exists():
        return exe
    model_path = _write_atomic(out_dir / f"{stem}_model.hpp", model_h)
    gains_path = _write_atomic(out_dir / f"{stem}_gains.hpp", gains_h)
    tmp_exe = out_dir / f".{stem}.{os.getpid()}.tmp"
    cmd = [cxx, *flags, *[f"-I{d}" for d in pin_include_dirs()],
           f"-DIMPGEN_PIN_MODEL_HEADER=\"{model_path}\"",
           f"-DCONST_GAINS_HEADER=\"{gains_path}\"",
           "-o", str(tmp_exe), str(CPP_SOURCE)]
    if verbose:
        print(" ".join(cmd), file=sys.stderr)
    t0 = time.perf_counter()
    try:  # the compiler's output (GCC 12 warns -Wstringop-overread inside Eigen) goes to a log
        res = subprocess.run(cmd, capture_output=True, text=True)
    except BaseException:
        tmp_exe.unlink(missing_ok=True)
        raise
    secs = time.perf_counter() - t0
    (out_dir / f"{stem}.log").write_text(res.stdout + res.stderr)
    if res.returncode != 0:
        tmp_exe.unlink(missing_ok=True)
        raise RuntimeError(f"compiling the Pinocchio benchmark failed ({cxx}, exit "
                           f"{res.returncode}); log: {out_dir / (stem + '.log')}\n"
                           + (res.stderr[-3000:] if res.stderr else ""))
    _write_atomic(out_dir / f"{stem}.json", json.dumps(
        {"compile_s": round(secs, 2), "cmd": cmd, "n": desc.n}, indent=1) + "\n")
    os.replace(tmp_exe, exe)
    return exe


def compile_seconds(exe):
    """Seconds the compile of ``exe`` took (from its side-car JSON), or None."""
    side = Path(str(exe) + ".json")
    return json.loads(side.read_text())["compile_s"] if side.exists() else None


def run_timing(exe, states_file, batches=41, reps=20):
    """Run the timing mode; returns the JSON dict (as bench/harness.py's harnesses print)."""
    out = subprocess.run([str(exe), str(states_file), str(batches), str(reps)], check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out)


def run_check(exe, states_file, n, out_file=None):
    """Run --check; returns tau of every state, shape (states, n)."""
    with tempfile.TemporaryDirectory() as tmp:
        out_file = Path(out_file) if out_file else Path(tmp) / "tau.bin"
        subprocess.run([str(exe), str(states_file), "1", "1", "--check", str(out_file)],
                       check=True)
        return np.fromfile(out_file, dtype="<f8").reshape(-1, n)


if __name__ == "__main__":  # python bench/pin_model.py URDF BASE TIP OUT.hpp
    if len(sys.argv) != 5:
        sys.exit("usage: pin_model.py URDF BASE TIP OUT.hpp")
    print(write_model_header(*sys.argv[1:5]))
    print(frame_placement_check(*sys.argv[1:4]))
