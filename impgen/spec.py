"""Arm spec: YAML in, a validated and frozen :class:`Spec` out.

Every value is checked for type, range and physical validity; every error is a
:class:`~impgen.errors.SpecError` naming the file, the line and the key. Units are SI
throughout (m, rad, kg, kg·m², N, N·m, s). The schema is documented in ``docs/spec.md``.

Instead of ``joints``, a spec may name a URDF (``docs/urdf.md``): ``urdf`` (a path relative
to the spec file's folder, or absolute, or ``pkg://DIST/PATH`` for file PATH of the
installed Python distribution DIST, found with importlib.metadata in its
``cmeel.prefix/share/DIST/`` data folder, else relative to where DIST is installed),
``base`` and ``tip`` (link names), and ``tool`` then being an extra offset from the tip
link's frame. :mod:`impgen.urdf` turns that chain into the same joints; ``Spec.sha256``
then hashes the spec's bytes followed by the URDF's, so a changed URDF makes generated
code stale. ``joints`` and ``urdf`` are mutually exclusive.
"""

import hashlib
import math
import re
import sys
from pathlib import Path

import numpy as np

from . import exact, urdf
from .contracts import JointKind, Task
from .description import (DH, GAIN_MAX, GRAVITY_MAX, LAWS, LENGTH_MAX, MASS_MAX, MAX_JOINTS,
                          Friction, Impedance, Inertial, Joint, Limits, NullSpace, Placement,
                          Spec, check_inertia, is_identifier)
from .errors import SpecError
from .exact import rpy_matrix
from .sources import decode, read_source, resolve
from .xmlsrc import parse
from .yamlsrc import Map, Seq, load_yaml

__all__ = [
    "Spec", "Joint", "Placement", "DH", "Inertial", "Friction", "Limits", "Impedance",
    "NullSpace", "LAWS", "load", "loads",
]

class _At:
    """Where a value sits: file, the container that holds it, its key and dotted path."""

    def __init__(self, file, container, key, path):
        self.file, self.container, self.key, self.path = file, container, key, path

    @property
    def line(self):
        c = self.container
        return c.line_of(self.key) if isinstance(c, (Map, Seq)) else None

    def error(self, message):
        return SpecError(message, self.file, self.line, self.path)

    def child(self, container, key):
        path = f"{self.path}[{key}]" if isinstance(key, int) else (
            f"{self.path}.{key}" if self.path else str(key))
        return _At(self.file, container, key, path)

    def value(self):
        return self.container[self.key]


def _map(at, allowed, required=()):
    """The mapping at ``at``, after refusing unknown and missing keys."""
    value = at.value()
    if not isinstance(value, Map):
        raise at.error(f"expected a mapping, got {_kind(value)}")
    for key in value:
        if key not in allowed:
            hint = _closest(str(key), allowed)
            raise at.child(value, key).error(
                f"unknown key {key!r}" + (f" (did you mean {hint!r}?)" if hint else "")
                + f"; allowed: {', '.join(sorted(allowed))}")
    for key in required:
        if key not in value:
            raise at.error(f"missing required key {key!r}")
    return value


def _closest(word, options):
    import difflib

    match = difflib.get_close_matches(word, list(options), n=1, cutoff=0.6)
    return match[0] if match else None


def _kind(value):
    if isinstance(value, Map):
        return "a mapping"
    if isinstance(value, Seq):
        return "a list"
    if value is None:
        return "nothing"
    return f"{type(value).__name__} {value!r}"


_YAML11_FLOAT = re.compile(r"\s*[+-]?(?:\d+\.?\d*|\.\d+)[eE][+-]?\d+\s*\Z")


def _yaml11(text):
    """``text`` (a float YAML 1.1 reads as a string, e.g. 4e2) as YAML 1.1 reads it: 4.0e+2."""
    mantissa, _, exponent = text.strip().lower().partition("e")
    if "." not in mantissa:
        mantissa += ".0"
    if exponent[0] not in "+-":
        exponent = "+" + exponent
    return f"{mantissa}e{exponent}"


def _number(at, lo=None, hi=None, lo_open=False, limit=None):
    """The finite number at ``at``, within [lo, hi] and, with ``limit``, |value| <= limit.

    Subnormal numbers (nonzero, below 2.2e-308 in magnitude) are refused: nothing in an arm
    is that small, and they only make later arithmetic lose all precision or overflow.
    """
    value = at.value()
    if isinstance(value, str) and _YAML11_FLOAT.match(value):
        raise at.error(f"expected a number, got string {value!r}: YAML 1.1 reads it as text "
                       f"(a float needs a '.' and a signed exponent); write {_yaml11(value)}")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise at.error(f"expected a number, got {_kind(value)}")
    try:
        value = float(value)
    except OverflowError:
        raise at.error(f"integer too large for a double ({len(str(abs(value)))} digits)") from None
    if not np.isfinite(value):
        raise at.error(f"expected a finite number, got {value}")
    if limit is not None and abs(value) > limit:
        raise at.error(f"magnitude must be at most {limit:g}, got {value:g}")
    if value != 0.0 and abs(value) < sys.float_info.min:
        raise at.error(f"{value:g} is subnormal (nonzero, below {sys.float_info.min:.3g} "
                       "in magnitude): write 0")
    if lo is not None and (value < lo or (lo_open and value == lo)):
        raise at.error(f"must be {'>' if lo_open else '>='} {lo:g}, got {value:g}")
    if hi is not None and value > hi:
        raise at.error(f"must be <= {hi:g}, got {value:g}")
    return value


def _vector(at, size, limit=None):
    value = at.value()
    if not isinstance(value, Seq) or len(value) != size:
        raise at.error(f"expected a list of {size} numbers, got {_kind(value)}")
    return tuple(_number(at.child(value, i), limit=limit) for i in range(size))


def _matrix(at, rows, cols, limit=None):
    value = at.value()
    if not isinstance(value, Seq) or len(value) != rows:
        raise at.error(f"expected a {rows}×{cols} matrix (a list of {rows} rows)")
    return np.array([_vector(at.child(value, i), cols, limit) for i in range(rows)])


def _string(at, choices=None):
    value = at.value()
    if not isinstance(value, str):
        raise at.error(f"expected a string, got {_kind(value)}")
    if choices is not None and value not in choices:
        raise at.error(f"must be one of {', '.join(choices)}; got {value!r}")
    return value


def _identifier(at):
    value = _string(at)
    if not is_identifier(value):
        raise at.error(f"{value!r} is not a valid C identifier here: letters and digits "
                       "with single _ between them (CasADi refuses leading, trailing and "
                       "double _), not starting with a digit, not a keyword")
    if len(value) > 40:
        raise at.error(f"{value!r} is longer than 40 characters")
    return value


def _bool(at):
    value = at.value()
    if not isinstance(value, bool):
        raise at.error(f"expected true or false, got {_kind(value)}")
    return value


def _frame(at):
    """``{xyz, rpy}`` (both optional) as a Placement with axis z."""
    value = _map(at, {"xyz", "rpy"})
    xyz = _vector(at.child(value, "xyz"), 3, LENGTH_MAX) if "xyz" in value else (0.0,) * 3
    rpy = _vector(at.child(value, "rpy"), 3, LENGTH_MAX) if "rpy" in value else (0.0,) * 3
    return Placement(xyz, rpy, (0.0, 0.0, 1.0))


def _unit(at):
    axis = _vector(at, 3, LENGTH_MAX)
    if math.hypot(*axis) < 1e-9:
        raise at.error("axis must be a non-zero vector")
    return tuple(exact.unit(axis))


def _inertia_tensor(at):
    value = at.value()
    if isinstance(value, Map):
        keys = ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")
        value = _map(at, set(keys), required=("ixx", "iyy", "izz"))
        get = {k: (_number(at.child(value, k), limit=MASS_MAX) if k in value else 0.0)
               for k in keys}
        return np.array([[get["ixx"], get["ixy"], get["ixz"]],
                         [get["ixy"], get["iyy"], get["iyz"]],
                         [get["ixz"], get["iyz"], get["izz"]]])
    return _matrix(at, 3, 3, MASS_MAX)


def _inertial(at):
    value = _map(at, {"mass", "com", "inertia", "rpy"}, required=("mass",))
    mass = _number(at.child(value, "mass"), lo=0.0, limit=MASS_MAX)
    com = _vector(at.child(value, "com"), 3, LENGTH_MAX) if "com" in value else (0.0,) * 3
    if "inertia" in value:
        tensor = _inertia_tensor(at.child(value, "inertia"))
        check_inertia(tensor, at.child(value, "inertia"))
    else:
        tensor = np.zeros((3, 3))
    if "rpy" in value:  # inertia given in a frame rotated by rpy from the link frame
        tensor = exact.congruence(rpy_matrix(_vector(at.child(value, "rpy"), 3, LENGTH_MAX)),
                                  tensor)
    return Inertial(mass, com, tuple(map(tuple, 0.5 * (tensor + tensor.T))))


def _joint(at, index):
    keys = {"name", "type", "origin", "axis", "dh", "limits", "friction", "link"}
    value = _map(at, keys, required=("type",))
    name = _identifier(at.child(value, "name")) if "name" in value else f"joint{index + 1}"
    jtype = JointKind(_string(at.child(value, "type"), tuple(k.value for k in JointKind)))
    if "dh" in value:
        for clash in ("origin", "axis"):
            if clash in value:
                raise at.child(value, clash).error(
                    "give either 'dh' or 'origin'/'axis', not both")
        dat = at.child(value, "dh")
        dh = _map(dat, {"convention", "a", "alpha", "d", "theta"}, required=("convention",))
        conv = _string(dat.child(dh, "convention"), ("classic", "modified"))
        nums = {k: (_number(dat.child(dh, k), limit=LENGTH_MAX) if k in dh else 0.0)
                for k in ("a", "alpha", "d", "theta")}
        placement = DH(conv, **nums)
    else:
        origin = _frame(at.child(value, "origin")) if "origin" in value else _frame_default()
        axis = _unit(at.child(value, "axis")) if "axis" in value else (0.0, 0.0, 1.0)
        placement = Placement(origin.xyz, origin.rpy, axis)
    limits = Limits()
    if "limits" in value:
        lat = at.child(value, "limits")
        lim = _map(lat, {"lower", "upper", "velocity", "effort"})
        got = {k: _number(lat.child(lim, k), lo=0.0 if k in ("velocity", "effort") else None)
               for k in lim}
        limits = Limits(**got)
        if limits.lower is not None and limits.upper is not None and limits.lower >= limits.upper:
            raise lat.child(lim, "upper").error("upper limit must be greater than lower")
    friction = Friction()
    if "friction" in value:
        fat = at.child(value, "friction")
        fr = _map(fat, {"viscous", "coulomb", "eps"})
        friction = Friction(
            viscous=(_number(fat.child(fr, "viscous"), lo=0.0, limit=GAIN_MAX)
                     if "viscous" in fr else 0.0),
            coulomb=(_number(fat.child(fr, "coulomb"), lo=0.0, limit=GAIN_MAX)
                     if "coulomb" in fr else 0.0),
            eps=(_number(fat.child(fr, "eps"), lo=0.0, lo_open=True, limit=LENGTH_MAX)
                 if "eps" in fr else 0.01),
        )
    inertial = _inertial(at.child(value, "link")) if "link" in value else Inertial(
        0.0, (0.0, 0.0, 0.0), ((0.0,) * 3,) * 3)
    return Joint(name, jtype, placement, inertial, friction, limits)


def _frame_default():
    return Placement((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0))


def _spd_matrix(at, m, task, semidefinite=False):
    """Scalar, diagonal list, full matrix or rigid-body ``{m, I}`` (eq. 8) as an m×m array."""
    value = at.value()
    if isinstance(value, Map):
        body = _map(at, {"m", "I"}, required=("m", "I"))
        if task not in (Task.POSE, Task.PLANAR_POSE):
            raise at.error("the rigid-body form {m, I} needs task 'pose' or 'planar_pose'")
        mass = _number(at.child(body, "m"), limit=GAIN_MAX)
        inertia = _number(at.child(body, "I"), limit=GAIN_MAX)
        mat = np.diag([mass] * task.linear + [inertia] * task.angular)
    elif isinstance(value, Seq) and value and all(isinstance(v, Seq) for v in value):
        mat = _matrix(at, m, m, GAIN_MAX)
    elif isinstance(value, Seq):
        mat = np.diag(_vector(at, m, GAIN_MAX))
    else:
        mat = _number(at, limit=GAIN_MAX) * np.eye(m)
    # the checks work on mat / scale (entries in [-1, 1]) so that no intermediate overflows
    scale = np.abs(mat).max()
    unit = mat / scale if scale > 0 else mat
    if np.abs(unit - unit.T).max() > 1e-12:
        raise at.error("must be symmetric")
    unit = 0.5 * unit + 0.5 * unit.T
    try:
        eig = np.linalg.eigvalsh(unit) * scale
    except np.linalg.LinAlgError as exc:
        raise at.error(f"its eigenvalues cannot be computed ({exc})") from None
    if semidefinite and eig.min() < -1e-12 * scale:
        raise at.error(f"must be positive semidefinite (eigenvalues {_fmt(eig)})")
    if not semidefinite and (scale == 0 or eig.min() <= 1e-12 * scale):
        raise at.error(f"must be positive definite (eigenvalues {_fmt(eig)})")
    return 0.5 * mat + 0.5 * mat.T


def _fmt(values):
    return ", ".join(f"{v:.6g}" for v in values)


def _impedance(at, m, task, need_m):
    value = _map(at, {"M", "B", "K", "runtime"}, required=("B", "K"))
    runtime = ()
    if "runtime" in value:
        rat = at.child(value, "runtime")
        seq = rat.value()
        if not isinstance(seq, Seq):
            raise rat.error("expected a list of names among M, B, K")
        runtime = tuple(_string(rat.child(seq, i), ("M", "B", "K")) for i in range(len(seq)))
        if len(set(runtime)) != len(runtime):
            raise rat.error("names in 'runtime' must not repeat")
        runtime = tuple(k for k in ("M", "B", "K") if k in runtime)
    mats = {}
    for key in ("M", "B", "K"):
        if key in value:
            mats[key] = _spd_matrix(at.child(value, key), m, task, semidefinite=(key == "B"))
        elif key == "M" and (need_m and "M" not in runtime):
            raise at.error("missing key 'M' (the desired inertia, needed by law 'impedance')")
        else:
            mats[key] = None
    for key in runtime:
        mats[key] = None  # a run-time value replaces any compile-time one
    return Impedance(mats["M"], mats["B"], mats["K"], runtime)


def _null_space(at, n):
    value = _map(at, {"K", "B", "q_rest"}, required=("K", "B", "q_rest"))
    K = _spd_matrix(at.child(value, "K"), n, "joint", semidefinite=True)
    B = _spd_matrix(at.child(value, "B"), n, "joint", semidefinite=True)
    q_rest = _vector(at.child(value, "q_rest"), n, LENGTH_MAX)
    return NullSpace(K, B, q_rest)


_TOP = {"name", "description", "gravity", "joints", "tool", "task", "impedance", "laws",
        "gravity_compensation", "null_space", "singular_threshold", "snap_angles", "urdf", "base",
        "tip", "hold_damping"}


def _urdf_chain(top, value, tool, file):
    """Joints and tool frame from the URDF the spec names (``urdf``, ``base``, ``tip``).

    ``urdf`` is a path relative to the spec file's folder (or absolute), or
    ``pkg://DIST/PATH``, a file of an installed Python distribution (see
    :func:`impgen.sources.resolve`). Returns (joints, tool Placement, the URDF's bytes).
    """
    if "joints" in value:
        raise top.child(value, "joints").error("give either 'joints' or 'urdf', not both")
    for key in ("base", "tip"):
        if key not in value:
            raise top.error(f"missing required key {key!r} (the URDF link "
                            + ("the arm is mounted on)" if key == "base"
                               else "whose frame, with 'tool', is the tool frame)"))
    uat = top.child(value, "urdf")
    where = _string(uat)  # outside the try: its SpecError is a ValueError too
    try:
        path = resolve(where, Path(file).parent)
    except ValueError as exc:
        raise uat.error(str(exc)) from None
    try:
        data = read_source(path)
    except (OSError, ValueError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else exc
        raise uat.error(f"cannot read URDF {str(path)!r}: {reason}") from None
    base = _string(top.child(value, "base"))
    tip = _string(top.child(value, "tip"))
    chain = urdf.chain(parse(data, str(path)), base, tip, tool,
                       name_error=lambda key, message: top.child(value, key).error(message))
    return chain.joints, chain.tool, data


def loads(text, file="<spec>"):
    """Validate spec ``text`` (YAML, str or UTF-8 bytes) read from ``file``; returns a
    :class:`Spec`."""
    doc = load_yaml(decode(text, file) if isinstance(text, bytes) else text, file)
    root = Map({"spec": doc})
    root.line, root.lines = 1, {"spec": 1}
    top = _At(file, root, "spec", "")
    value = _map(top, _TOP, required=("name", "gravity", "task", "impedance"))
    name = _identifier(top.child(value, "name"))
    if "description" in value:
        _string(top.child(value, "description"))
    gravity = _vector(top.child(value, "gravity"), 3, GRAVITY_MAX)
    extra = b""
    if "urdf" in value:
        tool = _frame(top.child(value, "tool")) if "tool" in value else None
        joints, tool, extra = _urdf_chain(top, value, tool, file)
        joint_lines = [value.line_of("urdf")] * len(joints)
    else:
        for key in ("base", "tip"):
            if key in value:
                raise top.child(value, key).error(f"{key!r} needs 'urdf' (the URDF file)")
        if "joints" not in value:
            raise top.error("missing required key 'joints' (or 'urdf', 'base' and 'tip')")
        jat = top.child(value, "joints")
        seq = jat.value()
        if not isinstance(seq, Seq) or not seq:
            raise jat.error("expected a non-empty list of joints")
        joints = tuple(_joint(jat.child(seq, i), i) for i in range(len(seq)))
        names = [j.name for j in joints]
        for i, jname in enumerate(names):
            if names.index(jname) != i:
                raise jat.child(seq, i).error(f"joint name {jname!r} is used twice")
        joint_lines = [seq.line_of(i) for i in range(len(seq))]
        tool = _frame(top.child(value, "tool")) if "tool" in value else _frame_default()
    if len(joints) > MAX_JOINTS:
        key = "urdf" if "urdf" in value else "joints"
        raise top.child(value, key).error(
            f"{len(joints)} joints: impgen supports at most {MAX_JOINTS} (compile time and "
            "memory grow fast with the joint count; docs/spec.md)")
    task = Task(_string(top.child(value, "task"), tuple(t.value for t in Task)))
    m, n = task.m, len(joints)
    if "laws" in value:
        lat = top.child(value, "laws")
        lseq = lat.value()
        if not isinstance(lseq, Seq) or not lseq:
            raise lat.error(f"expected a non-empty list among {', '.join(LAWS)}")
        laws = tuple(_string(lat.child(lseq, i), LAWS) for i in range(len(lseq)))
        if len(set(laws)) != len(laws):
            raise lat.error("laws must not repeat")
        if "impedance" in laws and m > n:
            raise lat.child(lseq, laws.index("impedance")).error(
                f"law 'impedance' needs at least as many joints as task coordinates "
                f"({n} joints, task {task!r} has {m})")
        laws = tuple(law for law in LAWS if law in laws)
    else:
        laws = LAWS if m <= n else tuple(law for law in LAWS if law != "impedance")
    iat = top.child(value, "impedance")
    impedance = _impedance(iat, m, task, need_m="impedance" in laws and "laws" in value)
    if "laws" not in value and impedance.M is None and "M" not in impedance.runtime:
        laws = tuple(law for law in laws if law != "impedance")
    gcomp = _bool(top.child(value, "gravity_compensation")) if (
        "gravity_compensation" in value) else True
    null_space = None
    if "null_space" in value:
        nat = top.child(value, "null_space")
        if m >= n:
            raise nat.error(f"'null_space' needs a redundant arm (more joints than the "
                            f"{m} task coordinates); this arm has {n}")
        null_space = _null_space(nat, n)
    threshold = 1e-4  # see docs/spec.md: flags cond(J) beyond about 1e3-1e4 on 6-joint arms
    if "singular_threshold" in value:
        threshold = _number(top.child(value, "singular_threshold"), lo=0.0, hi=1.0,
                            lo_open=True)
    snap = 0.0
    if "snap_angles" in value:
        snap = _number(top.child(value, "snap_angles"), lo=0.0, hi=1e-3)
    hold = None  # the safe hold's joint damping D; default computed by impgen.law
    if "hold_damping" in value:
        hat = top.child(value, "hold_damping")
        seq = hat.value()
        if isinstance(seq, Seq):
            if len(seq) != n:
                raise hat.error(f"expected a number or a list of {n} numbers (one per "
                                f"joint), got a list of {len(seq)}")
            hold = tuple(_number(hat.child(seq, i), lo=0.0) for i in range(n))
        else:
            hold = (_number(hat, lo=0.0),) * n
    lines = {key: value.line_of(key) for key in value}
    lines["joints[]"] = joint_lines
    # with 'urdf', the hash covers the spec's bytes followed by the URDF's bytes
    sha = hashlib.sha256((text.encode() if isinstance(text, str) else text) + extra).hexdigest()
    return Spec(name, str(file), sha, gravity, joints, tool, task, impedance, laws, gcomp,
                null_space, threshold, snap, lines, hold_damping=hold)


def load(path):
    """Read and validate the spec file at ``path`` (UTF-8, a regular file of <= 16 MiB)."""
    path = Path(path)
    try:
        data = read_source(path)
    except OSError as exc:
        raise SpecError(f"cannot read spec: {exc.strerror or exc}", str(path)) from None
    except ValueError as exc:
        raise SpecError(f"cannot read spec: {exc}", str(path)) from None
    return loads(decode(data, str(path)), str(path))
