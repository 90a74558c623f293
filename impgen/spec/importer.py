"""``impgen import``: a URDF's (or an expanded xacro file's, ``--xacro-arg``, ``--package``)
base–tip chain written out as an editable YAML spec, with the joints, merged link
inertials, friction, limits and tool frame inlined and a placeholder impedance
(docs/urdf.md). ``--lock NAME=VALUE`` locks a movable joint off the chain at a
position, its subtree merged into the link inertials (``lock:`` of a ``urdf:`` spec)."""

import argparse
import json
import math
import re
import sys
from pathlib import Path

from ..contracts import Task
from .description import LENGTH_MAX
from ..errors import SpecError
from .read import loads
from .urdf import identifier, load_chain
from .xacroopts import add_options, cli_options

__all__ = ["spec_yaml", "add_cli"]


def _num(x):
    """A float as YAML that reads back as the same float (PyYAML needs '1.0e-06')."""
    text = repr(float(x))
    mantissa, e, exponent = text.partition("e")
    if e and "." not in mantissa:
        text = f"{mantissa}.0e{exponent}"
    return text


def _vec(values):
    return "[" + ", ".join(_num(v) for v in values) + "]"


def _placeholder_impedance(task):
    """(M, B, K) diagonals for a new spec: 2 kg, 40 N·s/m, 400 N/m along the linear rows,
    0.05 kg·m², 1 N·m·s/rad, 10 N·m/rad about the angular ones."""
    lin, ang = task.linear, task.angular
    return [2.0] * lin + [0.05] * ang, [40.0] * lin + [1.0] * ang, [400.0] * lin + [10.0] * ang


def _safe(text):
    """``text`` for a one-line YAML comment or string: as is if printable, else escaped."""
    return text if text.isprintable() else ascii(text)


def _key(name):
    """A URDF name as a YAML mapping key: as is if plain, else a JSON (ASCII) string."""
    return name if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_.-]*", name) else json.dumps(name)


def spec_yaml(ch, urdf_label, gravity=(0.0, 0.0, -9.81), task=Task.POSE, xacro_args=None):
    """An editable YAML spec with the chain ``ch`` inlined and placeholder impedance
    (``xacro_args``: the arguments a xacro file was expanded with, named in a comment).

    Names from the URDF reach it only as C identifiers or escaped (:func:`_safe`, repr),
    so that no name can end a comment line and add YAML of its own."""
    task, name = Task(task), identifier(ch.robot, "robot")
    out = [
        *_heading(ch, urdf_label, xacro_args),
        f"name: {name}",
        "description: " + json.dumps(f"{_safe(ch.robot)} from {_safe(Path(urdf_label).name)}, "
                                     f"{_safe(ch.base)} to {_safe(ch.tip)}", ensure_ascii=False),
        f"gravity: {_vec(gravity)}  # m/s^2, base frame",
        "joints:",
    ]
    files = ch.files or (ch.file,) * len(ch.joints)
    for joint, urdf_name, line, group, file in zip(ch.joints, ch.urdf_names, ch.lines, ch.links,
                                                   files):
        where = f"line {line}" if file == ch.file else f"{_safe(Path(file).name)} line {line}"
        out += _joint_yaml(joint, urdf_name, where, group)
    out += [
        f"tool: {{xyz: {_vec(ch.tool.xyz)}, rpy: {_vec(ch.tool.rpy)}}}  # {ch.tip} in the last "
        "moving link's frame",
        f"task: {task}",
        *_impedance_yaml(task),
    ]
    if len(ch.joints) > task.m:
        out.append(f"# The arm is redundant ({len(ch.joints)} joints, {task.m} task "
                   "coordinates): consider a null_space posture impedance {K, B, q_rest}.")
    return "\n".join(out) + "\n"


def _heading(ch, urdf_label, xacro_args):
    """The spec's opening comment: where it comes from (with the xacro arguments), what was
    locked, what was left out."""
    out = [
        f"# Imported by `impgen import` from {_safe(urdf_label)} (robot {ch.robot!r}), "
        f"chain {_safe(ch.base)} -> {_safe(ch.tip)}.",
        "# Joints, link inertials (with the links fixed to them merged in), friction, limits",
        "# and the tool frame are copied from the URDF; this file no longer reads it, so edit",
        "# here. Frames: each joint's origin is in the previous moving link's frame (the base",
        f"# link {ch.base!r} for the first); link inertials are in the joint's own frame.",
    ]
    if xacro_args:
        out.append("# Expanded by xacro with --xacro-arg " + " ".join(
            f"{_safe(name)}={_safe(value)}" for name, value in xacro_args.items()) + ".")
    if ch.locked:
        out += [
            "# Locked (impgen import --lock), their links merged as rigid bodies into the",
            "# link inertials below; a spec reading the URDF (urdf:) says the same with",
            "# lock: {" + ", ".join(f"{_key(name)}: {_num(value)}" for name, value, _ in ch.locked)
            + "}",
        ]
        out += [f"# ({_safe(name)} follows {_safe(leader)}: a mimic joint.)"
                for name, _, leader in ch.locked if leader is not None]
    for note in ch.ignored:
        out.append(f"# Not modelled: {_safe(note)}.")
    if ch.ignored:
        out.append("# To carry such a subtree's mass, lock its joint at a position: impgen import "
                   "--lock JOINT=VALUE (rad or m; docs/urdf.md).")
    return out


def _joint_yaml(joint, urdf_name, where, group):
    """One entry of ``joints:``, from URDF joint ``urdf_name`` (``where``: its line, and
    its file if another) carrying the links ``group``."""
    p, ine, fr, lim = joint.placement, joint.inertial, joint.friction, joint.limits
    out = [f"  - name: {joint.name}  # URDF joint {urdf_name!r}, {where}",
           f"    type: {joint.type}",
           f"    origin: {{xyz: {_vec(p.xyz)}, rpy: {_vec(p.rpy)}}}",
           f"    axis: {_vec(p.axis)}"]
    lims = {k: getattr(lim, k) for k in ("lower", "upper", "velocity", "effort")
            if getattr(lim, k) is not None}
    if lims:
        out.append("    limits: {" + ", ".join(f"{k}: {_num(v)}" for k, v in lims.items())
                   + "}")
    out.append(f"    friction: {{viscous: {_num(fr.viscous)}, coulomb: {_num(fr.coulomb)}, "
               f"eps: {_num(fr.eps)}}}")
    t = ine.inertia
    return out + [
        f"    link:  # {' + '.join(map(_safe, group))}",
        f"      mass: {_num(ine.mass)}",
        f"      com: {_vec(ine.com)}",
        f"      inertia: {{ixx: {_num(t[0][0])}, iyy: {_num(t[1][1])}, izz: {_num(t[2][2])}, "
        f"ixy: {_num(t[0][1])}, ixz: {_num(t[0][2])}, iyz: {_num(t[1][2])}}}",
    ]


def _impedance_yaml(task):
    """The placeholder ``impedance:`` (valid, not a design) and gravity compensation."""
    M, B, K = _placeholder_impedance(task)
    return [
        "# PLACEHOLDER impedance: valid values so that this file compiles as written, not a",
        "# design. Replace M (desired inertia), B (damping) and K (stiffness) with your own:",
        "# a scalar, a diagonal list, a full matrix, or {m, I}; add runtime: [K] to pass K in",
        "# at run time. See docs/spec.md.",
        "impedance:",
        f"  M: {_vec(M)}  # kg x3, kg*m^2 x3   PLACEHOLDER",
        f"  B: {_vec(B)}  # N*s/m x3, N*m*s/rad x3   PLACEHOLDER",
        f"  K: {_vec(K)}  # N/m x3, N*m/rad x3   PLACEHOLDER",
        "gravity_compensation: true",
    ]


def _import(args):
    from ..paths import replace_files

    path = Path(args.urdf)
    xacro_args, packages = cli_options(args, path)
    lock = {}
    for name, position in args.lock:
        if name in lock:
            raise SpecError(f"--lock {name} is given twice", str(path))
        lock[name] = position
    _, ch = load_chain(path, args.base, args.tip, lock=lock,
                       lock_error=lambda name, message: SpecError(f"--lock {name}: {message}",
                                                                  str(path)),
                       xacro_args=xacro_args, packages=packages)
    text = spec_yaml(ch, path.name, xacro_args=xacro_args)
    loads(text, args.out or "<impgen import>")  # the promise: valid as written
    if args.out:
        replace_files({args.out: text})
        print(args.out)
    else:
        sys.stdout.write(text)


def _lock_arg(text):
    """``NAME=VALUE`` of --lock: (URDF joint name, position in rad or m)."""
    name, eq, value = text.rpartition("=")
    try:
        position = float(value)
        if not (name and eq and math.isfinite(position) and abs(position) <= LENGTH_MAX):
            raise ValueError
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"invalid lock {text!r}: expected NAME=VALUE, NAME a movable URDF joint off the "
            f"chain and VALUE its position, a number in rad or m of magnitude at most "
            f"{LENGTH_MAX:g} (e.g. panda_finger_joint1=0.04)") from None
    return name, position


def add_cli(subparsers):
    """Register ``impgen import ROBOT.urdf --base LINK --tip LINK [--lock NAME=VALUE ...]
    [--xacro-arg NAME=VALUE ...] [--package NAME=FOLDER ...] [-o spec.yaml]``."""
    from ..paths import OutputFile

    p = subparsers.add_parser(
        "import", help="write an editable YAML spec from a URDF's base-tip chain",
        description="Write a YAML spec with the URDF's chain from --base to --tip inlined "
                    "(joints, merged link inertials, friction, tool frame), task pose, "
                    "gravity (0, 0, -9.81) and a placeholder impedance to fill in.")
    p.add_argument("urdf", help="the URDF file, or a .xacro file (needs impgen[xacro])")
    p.add_argument("--base", required=True, help="link the arm is mounted on (base frame)")
    p.add_argument("--tip", required=True, help="link whose frame is the tool frame")
    p.add_argument("--lock", type=_lock_arg, action="append", default=[],
                   metavar="NAME=VALUE",
                   help="lock movable joint NAME off the chain at VALUE (rad or m) and merge "
                        "the links below it, e.g. a gripper's fingers (repeatable)")
    add_options(p)
    p.add_argument("-o", "--out", type=OutputFile,
                   help="spec file to write (default: standard output)")
    p.set_defaults(func=_import)
