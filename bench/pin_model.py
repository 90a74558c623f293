"""The Pinocchio C++ peer of `make bench`: the model file, the one cached build, the runs.

Pinocchio's URDF parser is a compiled library; to keep the C++ benchmark header-only (no
-lpinocchio, nothing built without -march=native on the timed path), the model is read here
with Python pinocchio and written out as a small text file that the C++ program rebuilds the
same model from at start-up. One binary serves every arm and both gain modes, so it is
compiled once and kept while its source, compiler and flags stay the same:

    exe = build_pinocchio_bench(out_dir)                            # cached by a hash
    model = write_model_file(urdf, base, tip, gains, runtime, path) # per arm and gain mode
    run_check(exe, model, states_file, n); run_timing(exe, model, states_file)

The model written is the base→tip chain only, in the base frame (the universe of the
rebuilt model *is* the base frame; gravity is given in it):

- joints off the chain (the Panda's fingers) are locked at their neutral value with
  ``pinocchio.buildReducedModel``; by default their links' inertias are zeroed first
  (``offchain_inertia="drop"``), because impgen leaves links below off-chain movable joints
  out of its model (impgen/spec/urdf.py; tests/arm/test_pinocchio.py does the same), so the peer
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

Every number is written with 17 significant digits (round-trips a double exactly).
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
COULOMB_EPS = 0.01  # impgen's default smoothing of Coulomb friction (impgen/spec/read.py)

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
    """The model the C++ program rebuilds from the model file, built the same way with
    the Python API."""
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


def _write_atomic(path, text):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".")
    with os.fdopen(fd, "w") as fh:
        fh.write(text)
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)
    return path


def frame_placement_check(urdf_path, base, tip, gravity=DEFAULT_GRAVITY,
                          offchain_inertia="drop", count=20, seed=0, rtol=1e-12):
    """The rebuilt model (built in Python as the C++ program builds it) against the reduced URDF model.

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


def model_file_text(desc, gains, runtime_gains):
    """The MODEL_FILE of bench/pinocchio_bench.cpp: the chain ``desc`` and the gains.

    ``gains``: "M", "B", "K" (6 diagonal entries or 6×6; not written with
    ``runtime_gains``, when each state record carries them) and, for n > 6, "K_n", "B_n"
    (scalar, n diagonal, or n×n) and "q_rest" (n), the null-space posture impedance.
    Keywords in a fixed order, then numbers; matrices row-major.
    """
    n = desc.n

    def nums(values):
        return " ".join(_g(x) for x in np.asarray(values, float).ravel())

    lines = ["impgen-pin-model 1", f"n {n}"]
    for j in desc.joints:
        lines.append(f"joint {j.name} {j.kind} {nums(j.axis)} {j.parent} {nums(j.R)} "
                     f"{nums(j.p)} {_g(j.mass)} {nums(j.lever)} {nums(j.I_com)} "
                     f"{_g(j.viscous)} {_g(j.coulomb)}")
    lines += [f"tip {desc.tip_parent} {nums(desc.tip_R)} {nums(desc.tip_p)}",
              f"gravity {nums(desc.gravity)}", f"coulomb_eps {_g(COULOMB_EPS)}"]
    if runtime_gains:
        lines.append("gains runtime")
    else:
        lines.append("gains constant " + " ".join(nums(_as_matrix(gains[k], 6, k))
                                                  for k in ("M", "B", "K")))
    if n > 6:
        for k in ("K_n", "B_n", "q_rest"):
            if k not in gains:
                raise ValueError(f"a redundant arm (n = {n}) needs gains[{k!r}]")
        q_rest = np.asarray(gains["q_rest"], float)
        if q_rest.shape != (n,):
            raise ValueError(f"q_rest: expected {n} numbers, got shape {q_rest.shape}")
        lines.append(f"null_space {nums(_as_matrix(gains['K_n'], n, 'K_n'))} "
                     f"{nums(_as_matrix(gains['B_n'], n, 'B_n'))} {nums(q_rest)}")
    return "\n".join(lines) + "\n"


def write_model_file(urdf, base, tip, gains, runtime_gains, path, gravity=DEFAULT_GRAVITY,
                     offchain_inertia="drop", friction=True):
    """Write the MODEL_FILE for the base→tip chain of ``urdf`` (``gravity`` in the base
    frame; see the module docstring for ``offchain_inertia`` and ``friction``, and
    ``model_file_text`` for ``gains``); returns its path."""
    desc = describe_chain(urdf, base, tip, gravity, offchain_inertia, friction)
    return _write_atomic(path, model_file_text(desc, gains, runtime_gains))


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


def build_pinocchio_bench(out_dir, cxx=None, verbose=False):
    """Build (or reuse) the one Pinocchio C++ benchmark binary; returns its path.

    The binary is ``out_dir/pinocchio_bench_<key>``, ``key`` a hash of the C++ source, the
    flags, the compiler's identity and the pinocchio version and headers: an existing binary
    of the same key is reused (a few minutes saved on 2 cores). A real build's compile time
    and command line go to the side-car ``<exe>.json`` (see ``compile_seconds``), the
    compiler's output to ``<exe>.log``.
    """
    pin = _pin()
    cxx = cxx or os.environ.get("CXX", "c++")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    flags = CXX_FLAGS + PIN_DEFINES
    includes = pin_include_dirs()
    key = hashlib.sha256("\0".join([
        CPP_SOURCE.read_text(), " ".join(flags), _compiler_id(cxx), pin.__version__,
        " ".join(includes)]).encode()).hexdigest()[:16]
    stem = f"pinocchio_bench_{key}"
    exe = out_dir / stem
    if exe.exists():
        return exe
    tmp_exe = out_dir / f".{stem}.{os.getpid()}.tmp"
    cmd = [cxx, *flags, *[f"-I{d}" for d in includes], "-o", str(tmp_exe), str(CPP_SOURCE)]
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
        {"compile_s": round(secs, 2), "cmd": cmd}, indent=1) + "\n")
    os.replace(tmp_exe, exe)
    return exe


def compile_seconds(exe):
    """Seconds the compile of ``exe`` took (from its side-car JSON), or None."""
    side = Path(str(exe) + ".json")
    return json.loads(side.read_text())["compile_s"] if side.exists() else None


def run_timing(exe, model_file, states_file, batches=41, reps=20):
    """Run the timing mode; returns the JSON dict (as bench/harness.py's harnesses print)."""
    out = subprocess.run([str(exe), str(model_file), str(states_file), str(batches), str(reps)],
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def run_check(exe, model_file, states_file, n, out_file=None):
    """Run --check; returns tau of every state, shape (states, n)."""
    with tempfile.TemporaryDirectory() as tmp:
        out_file = Path(out_file) if out_file else Path(tmp) / "tau.bin"
        subprocess.run([str(exe), str(model_file), str(states_file), "1", "1", "--check",
                        str(out_file)], check=True)
        return np.fromfile(out_file, dtype="<f8").reshape(-1, n)


if __name__ == "__main__":  # python bench/pin_model.py URDF BASE TIP: check the rebuilt model
    if len(sys.argv) != 4:
        sys.exit("usage: pin_model.py URDF BASE TIP")
    print(frame_placement_check(*sys.argv[1:4]))
