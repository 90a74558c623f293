"""Arm spec: YAML in, a validated and frozen :class:`Spec` out.

Every value is checked for type, range and physical validity; every error is a
:class:`~impgen.errors.SpecError` naming the file, the line and the key. Units are SI
throughout (m, rad, kg, kg·m², N, N·m, s). The schema is documented in ``docs/spec.md``.

Instead of ``joints``, a spec may name a URDF (``docs/urdf.md``): ``urdf`` (a path relative
to the spec file's folder, or absolute, or ``pkg://DIST/PATH`` for file PATH of the
installed Python distribution DIST, found with importlib.metadata in its
``cmeel.prefix/share/DIST/`` data folder, else relative to where DIST is installed),
``base`` and ``tip`` (link names), ``tool`` then being an extra offset from the tip
link's frame, and optionally ``lock`` ({URDF joint: position}, movable joints off the chain
whose subtrees are merged as rigid bodies at those positions). :mod:`impgen.spec.urdf` turns
that chain into the same joints; ``Spec.sha256`` then hashes the spec's bytes (``lock``
included) followed by the URDF's, so a changed URDF makes generated code stale. A
``.xacro`` ``urdf`` is expanded (:mod:`impgen.spec.xacrosrc`) with ``xacro_args`` and
``packages``, and every file the expansion read is hashed. ``joints`` and ``urdf`` are
mutually exclusive.

This module validates each section; reading a typed value at its file, line and key (and
refusing it there) is :class:`impgen.spec.yamlsrc.At`'s.
"""

import hashlib
import math
from pathlib import Path

import numpy as np

from .. import exact
from . import urdf, xacroopts
from . import behaviour, stages as stages_mod
from ..contracts import JointKind, Precision, Task
from .description import (DH, GAIN_MAX, GRAVITY_MAX, INERTIA_KEYS, LAWS, LENGTH_MAX, MASS_MAX,
                          MAX_JOINTS, OTHERS, Friction, Inertial, Joint, Limits, Placement,
                          Spec, check_inertia, inertia_matrix, is_identifier)
from ..errors import SpecError
from ..exact import rpy_matrix
from .sources import decode, read_input, read_source, resolve
from .yamlsrc import At, Map, Seq, load_yaml

__all__ = [
    "Spec", "Joint", "Placement", "DH", "Inertial", "Friction", "Limits", "LAWS", "load",
    "loads",
]


def _identifier(at):
    value = at.string()
    if not is_identifier(value):
        raise at.error(f"{value!r} is not a valid C identifier here: letters and digits "
                       "with single _ between them (CasADi refuses leading, trailing and "
                       "double _), not starting with a digit, not a C, C++ or Python keyword")
    if len(value) > 40:
        raise at.error(f"{value!r} is longer than 40 characters")
    return value


def _frame(at):
    """``{xyz, rpy}`` (both optional) as a Placement with axis z."""
    value = at.mapping({"xyz", "rpy"})
    xyz = at.child(value, "xyz").vector(3, LENGTH_MAX) if "xyz" in value else (0.0,) * 3
    rpy = at.child(value, "rpy").vector(3, LENGTH_MAX) if "rpy" in value else (0.0,) * 3
    return Placement(xyz, rpy, (0.0, 0.0, 1.0))


def _unit(at):
    axis = at.vector(3, LENGTH_MAX)
    if math.hypot(*axis) < 1e-9:
        raise at.error("axis must be a non-zero vector")
    return tuple(exact.unit(axis))


def _inertia_tensor(at):
    value = at.value()
    if isinstance(value, Map):
        value = at.mapping(set(INERTIA_KEYS), required=("ixx", "iyy", "izz"))
        return inertia_matrix(**{k: at.child(value, k).number(limit=MASS_MAX)
                                 for k in INERTIA_KEYS if k in value})
    return at.matrix(3, 3, MASS_MAX)


def _inertial(at):
    value = at.mapping({"mass", "com", "inertia", "rpy"}, required=("mass",))
    mass = at.child(value, "mass").number(lo=0.0, limit=MASS_MAX)
    com = at.child(value, "com").vector(3, LENGTH_MAX) if "com" in value else (0.0,) * 3
    if "inertia" in value:
        tensor = _inertia_tensor(at.child(value, "inertia"))
        check_inertia(tensor, at.child(value, "inertia"))
    else:
        tensor = np.zeros((3, 3))
    if "rpy" in value:  # inertia given in a frame rotated by rpy from the link frame
        tensor = exact.congruence(rpy_matrix(at.child(value, "rpy").vector(3, LENGTH_MAX)),
                                  tensor)
    return Inertial(mass, com, tuple(map(tuple, 0.5 * (tensor + tensor.T))))


def _joint(at, index):
    keys = {"name", "type", "origin", "axis", "dh", "limits", "friction", "link"}
    value = at.mapping(keys, required=("type",))
    name = _identifier(at.child(value, "name")) if "name" in value else f"joint{index + 1}"
    jtype = JointKind(at.child(value, "type").string(tuple(k.value for k in JointKind)))
    if "dh" in value:
        for clash in ("origin", "axis"):
            if clash in value:
                raise at.child(value, clash).error(
                    "give either 'dh' or 'origin'/'axis', not both")
        dat = at.child(value, "dh")
        dh = dat.mapping({"convention", "a", "alpha", "d", "theta"}, required=("convention",))
        conv = dat.child(dh, "convention").string(("classic", "modified"))
        nums = {k: (dat.child(dh, k).number(limit=LENGTH_MAX) if k in dh else 0.0)
                for k in ("a", "alpha", "d", "theta")}
        placement = DH(conv, **nums)
    else:
        origin = _frame(at.child(value, "origin")) if "origin" in value else _frame_default()
        axis = _unit(at.child(value, "axis")) if "axis" in value else (0.0, 0.0, 1.0)
        placement = Placement(origin.xyz, origin.rpy, axis)
    limits = Limits()
    if "limits" in value:
        lat = at.child(value, "limits")
        lim = lat.mapping({"lower", "upper", "velocity", "effort"})
        got = {k: lat.child(lim, k).number(lo=0.0 if k in ("velocity", "effort") else None)
               for k in lim}
        limits = Limits(**got)
        if limits.lower is not None and limits.upper is not None and limits.lower >= limits.upper:
            raise lat.child(lim, "upper").error("upper limit must be greater than lower")
    friction = Friction()
    if "friction" in value:
        fat = at.child(value, "friction")
        fr = fat.mapping({"viscous", "coulomb", "eps"})
        friction = Friction(
            viscous=(fat.child(fr, "viscous").number(lo=0.0, limit=GAIN_MAX)
                     if "viscous" in fr else 0.0),
            coulomb=(fat.child(fr, "coulomb").number(lo=0.0, limit=GAIN_MAX)
                     if "coulomb" in fr else 0.0),
            eps=(fat.child(fr, "eps").number(lo=0.0, lo_open=True, limit=LENGTH_MAX)
                 if "eps" in fr else 0.01),
        )
    inertial = _inertial(at.child(value, "link")) if "link" in value else Inertial(
        0.0, (0.0, 0.0, 0.0), ((0.0,) * 3,) * 3)
    return Joint(name, jtype, placement, inertial, friction, limits)


def _frame_default():
    return Placement((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0))


_TOP = {"name", "description", "gravity", "joints", "tool", "task", "impedance", "laws",
        "gravity_compensation", "null_space", "singular_threshold", "snap_angles", "urdf", "base",
        "tip", "hold_damping", "precision", "commands", "torque_limits", "lock",
        "functions", "xacro_args", "packages", "stages", "joint_limit_potential"}


def _urdf_chain(top, value, tool, file):
    """Joints and tool frame from the URDF the spec names (``urdf``, ``base``, ``tip``,
    ``lock``).

    ``urdf`` is a path relative to the spec file's folder (or absolute), or
    ``pkg://DIST/PATH``, a file of an installed Python distribution (see
    :func:`impgen.spec.sources.resolve`), or a ``.xacro`` file
    (:func:`impgen.spec.xacroopts.spec_robot`). Returns (joints, tool Placement, the bytes
    hashed, the locked joints).
    """
    if "joints" in value:
        raise top.child(value, "joints").error("give either 'joints' or 'urdf', not both")
    for key in ("base", "tip"):
        if key not in value:
            raise top.error(f"missing required key {key!r} (the URDF link "
                            + ("the arm is mounted on)" if key == "base"
                               else "whose frame, with 'tool', is the tool frame)"))
    uat = top.child(value, "urdf")
    where = uat.string()  # outside the try: its SpecError is a ValueError too
    try:
        path = resolve(where, Path(file).parent)
    except ValueError as exc:
        raise uat.error(str(exc)) from None
    try:
        data = read_source(path)
    except (OSError, ValueError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else exc
        raise uat.error(f"cannot read URDF {str(path)!r}: {reason}") from None
    base = top.child(value, "base").string()
    tip = top.child(value, "tip").string()
    lock, lock_error = _lock(top.child(value, "lock")) if "lock" in value else ({}, None)
    root, extra = xacroopts.spec_robot(top, value, path, data, Path(file).parent)
    chain = urdf.chain(root, base, tip, tool,
                       name_error=lambda key, message: top.child(value, key).error(message),
                       lock=lock, lock_error=lock_error)
    return chain.joints, chain.tool, extra, chain.locked


def _torque_limits(at, joints):
    """``torque_limits``: ``effort`` (each joint's effort limit), a list of one number per
    joint, or ``none``; returns n numbers (N·m for a revolute joint, N for a prismatic
    one), each finite, > 0 and at most GAIN_MAX, or None (docs/spec.md)."""
    value = at.value()
    names = [j.name for j in joints]
    if isinstance(value, Seq):
        if len(value) != len(joints):
            raise at.error(f"expected a list of {len(joints)} numbers (one per joint: "
                           f"{', '.join(names)}), got a list of {len(value)}")
        limits = []
        for i, joint in enumerate(joints):
            try:
                limits.append(at.child(value, i).number(lo=0.0, lo_open=True, limit=GAIN_MAX))
            except SpecError as exc:
                raise SpecError(f"torque limit of joint {joint.name!r}: {exc.message}",
                                exc.file, exc.line, exc.key) from None
        return tuple(limits)
    if value == "none":
        return None
    if value != "effort":
        raise at.error("expected 'effort' (each joint's effort limit), 'none' or a list of "
                       f"{len(joints)} numbers (N·m or N per joint), got {at.kind()}")
    limits = []
    for joint in joints:
        effort = joint.limits.effort
        if effort is None or not (0.0 < effort <= GAIN_MAX):
            got = ("has no effort limit" if effort is None else
                   f"has effort limit {effort:g}, not in (0, {GAIN_MAX:g}]")
            raise at.error(f"joint {joint.name!r} {got}: 'effort' takes every joint's "
                           "(<limit effort=...> in a URDF, limits: {effort: ...} under "
                           "joints); or list the limits")
        limits.append(float(effort))
    return tuple(limits)


def _lock(at):
    """``lock``: {URDF joint name: position (rad or m)}, and the error maker for an entry
    (:func:`impgen.spec.urdf.chain` checks the names and positions against the URDF)."""
    value = at.value()
    if not isinstance(value, Map):
        raise at.error("expected a mapping {URDF joint: position in rad or m}")
    lock = {}
    for key in value:
        if not isinstance(key, str):
            raise at.child(value, key).error(f"expected a joint name, got {key!r}")
        lock[key] = at.child(value, key).number(limit=LENGTH_MAX)
    return lock, lambda name, message: at.child(value, name).error(message)


def _functions(at):
    """``functions:``, the functions to generate beside the laws (a list, possibly empty,
    of :data:`~impgen.contracts.OTHERS`), in registry order."""
    seq = at.value()
    if not isinstance(seq, Seq):
        raise at.error(f"expected a list among {', '.join(OTHERS)} ([] for the laws alone)")
    names = []
    for i in range(len(seq)):
        item = at.child(seq, i)
        if item.value() in LAWS:
            raise item.error(f"{item.value()!r} is a law: list it under 'laws'")
        name = item.string(OTHERS)
        if name in names:
            raise item.error(f"{name!r} is listed twice")
        names.append(name)
    return tuple(name for name in OTHERS if name in names)


def _joints(top, value):
    """The ``joints`` list of a spec without ``urdf``: (joints, the line of each)."""
    for key in ("base", "tip", "lock", "xacro_args", "packages"):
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
    return joints, [seq.line_of(i) for i in range(len(seq))]


def _arm(top, value, file):
    """The arm from ``urdf`` or ``joints``: (joints, tool Placement, the URDF's bytes or
    b"", the locked joints, the line of each joint); at most MAX_JOINTS joints."""
    if "urdf" in value:
        tool = _frame(top.child(value, "tool")) if "tool" in value else None
        joints, tool, extra, locked = _urdf_chain(top, value, tool, file)
        lines = [value.line_of("urdf")] * len(joints)
    else:
        joints, lines = _joints(top, value)
        tool = _frame(top.child(value, "tool")) if "tool" in value else _frame_default()
        extra, locked = b"", ()
    if len(joints) > MAX_JOINTS:
        key = "urdf" if "urdf" in value else "joints"
        raise top.child(value, key).error(
            f"{len(joints)} joints: impgen supports at most {MAX_JOINTS} (compile time and "
            "memory grow fast with the joint count; docs/spec.md)")
    return joints, tool, extra, locked, lines


def _laws(top, value, task, n):
    """``laws`` in registry order; without the key every law the arm can have (law
    ``impedance`` needs at least as many joints ``n`` as task coordinates)."""
    m = task.m
    if "laws" not in value:
        return LAWS if m <= n else tuple(law for law in LAWS if law != "impedance")
    lat = top.child(value, "laws")
    lseq = lat.value()
    if not isinstance(lseq, Seq) or not lseq:
        raise lat.error(f"expected a non-empty list among {', '.join(LAWS)}")
    laws = tuple(lat.child(lseq, i).string(LAWS) for i in range(len(lseq)))
    if len(set(laws)) != len(laws):
        raise lat.error("laws must not repeat")
    if "impedance" in laws and m > n:
        raise lat.child(lseq, laws.index("impedance")).error(
            f"law 'impedance' needs at least as many joints as task coordinates "
            f"({n} joints, task {task!r} has {m})")
    return tuple(law for law in LAWS if law in laws)


def _null_space(at, m, n):
    if m >= n:
        raise at.error(f"'null_space' needs a redundant arm (more joints than the "
                       f"{m} task coordinates); this arm has {n}")
    return behaviour.null_space(at, n)


def _hold_damping(at, n):
    """``hold_damping``, the safe hold's joint damping D: one number for every joint or a
    list of ``n`` (N·m·s/rad or N·s/m); without the key impgen.law computes it."""
    seq = at.value()
    if isinstance(seq, Seq):
        if len(seq) != n:
            raise at.error(f"expected a number or a list of {n} numbers (one per "
                           f"joint), got a list of {len(seq)}")
        return tuple(at.child(seq, i).number(lo=0.0) for i in range(n))
    return (at.number(lo=0.0),) * n


def _options(top, value, m, joints, joint_lines):
    """The optional keys of the spec given, as :class:`Spec` keywords (a key not given
    keeps the Spec's default, docs/spec.md); ``joint_lines`` the line of each joint under
    ``joints``, None for a URDF's."""
    n = len(joints)
    readers = {
        "gravity_compensation": lambda at: at.boolean(),
        "null_space": lambda at: _null_space(at, m, n),
        "singular_threshold": lambda at: at.number(lo=0.0, hi=1.0, lo_open=True),
        "snap_angles": lambda at: at.number(lo=0.0, hi=1e-3),
        "hold_damping": lambda at: _hold_damping(at, n),
        # impgen compile --precision overrides it
        "precision": lambda at: Precision(at.string(tuple(p.value for p in Precision))),
        "torque_limits": lambda at: _torque_limits(at, joints),
        "functions": _functions,
        "joint_limit_potential": lambda at: behaviour.joint_limit_potential(
            at, joints, m, joint_lines),
    }
    return {key: read(top.child(value, key)) for key, read in readers.items() if key in value}


def loads(text, file="<spec>"):
    """Validate spec ``text`` (YAML, str or UTF-8 bytes) read from ``file``; returns a
    :class:`Spec`."""
    doc = load_yaml(decode(text, file) if isinstance(text, bytes) else text, file)
    top = At.root(doc, file, "spec")
    value = top.mapping(_TOP, required=("name", "gravity", "task", "impedance"))
    name = _identifier(top.child(value, "name"))
    if "description" in value:
        top.child(value, "description").string()
    gravity = top.child(value, "gravity").vector(3, GRAVITY_MAX)
    joints, tool, extra, locked, joint_lines = _arm(top, value, file)
    task = Task(top.child(value, "task").string(tuple(t.value for t in Task)))
    laws = _laws(top, value, task, len(joints))
    commands = behaviour.commands(top.child(value, "commands")) if "commands" in value else ()
    impedance = behaviour.impedance(top.child(value, "impedance"), task.m, task,
                                    "impedance" in laws and "laws" in value, commands)
    if "laws" not in value and impedance.M is None and "M" not in impedance.runtime:
        laws = tuple(law for law in laws if law != "impedance")  # by default only with an M
    stages = (stages_mod.stages(top.child(value, "stages"), joints, impedance, laws)
              if "stages" in value else None)
    lines = {key: value.line_of(key) for key in value}
    lines["joints[]"] = joint_lines
    # with 'urdf', the hash covers the spec's bytes followed by the URDF's bytes
    sha = hashlib.sha256((text.encode() if isinstance(text, str) else text) + extra).hexdigest()
    return Spec(name, str(file), sha, gravity, joints, tool, task, impedance, laws,
                lines=lines, commands=commands, locked=locked, stages=stages,
                **_options(top, value, task.m, joints,
                           None if "urdf" in value else joint_lines))


def load(path):
    """Read and validate the spec file at ``path`` (UTF-8, a regular file of <= 16 MiB)."""
    path = Path(path)
    return loads(decode(read_input(path, "spec"), str(path)), str(path))
