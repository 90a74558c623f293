"""URDF in: the base–tip chain of a robot description as the spec's own joints.

A spec may say ``urdf: robot.urdf``, ``base: LINK``, ``tip: LINK`` instead of listing
``joints`` (see ``docs/urdf.md``); :func:`chain` turns the URDF into the
:class:`~impgen.spec.Joint` / :class:`~impgen.spec.Placement` / :class:`~impgen.spec.Inertial`
/ :class:`~impgen.spec.Friction` / :class:`~impgen.spec.Limits` values a YAML spec gives, so
``model.build`` works unchanged, and ``impgen import`` (:mod:`impgen.importer`) writes them
out as an editable YAML spec.

The XML is read by :mod:`impgen.xmlsrc` (expat, every element with its line, no entities).

Conventions (URDF): a child link's frame is its joint's frame; ``<origin>`` places the joint
frame in the parent link frame, roll-pitch-yaw about fixed x, y, z; ``<axis>`` (default
x) is in the joint frame; ``<inertial><origin>`` places the centre of mass and the axes of
``<inertia>``. Numbers are kept exactly as written (an angle written 1.570796325 stays
that); only transforms that must be composed (fixed joints folded into the next joint or
the tool) are multiplied out and converted back to xyz/rpy.

What is done with the parts of a real URDF:

* fixed joints: a link rigidly attached (through fixed joints only) to a moving link has
  its inertial merged exactly into that link's (masses added, centres of mass combined,
  inertias rotated into the moving link's axes and moved to the combined centre by the
  parallel-axis theorem); fixed transforms on the base–tip path are folded into the next
  joint's origin, or into the tool frame after the last joint;
* continuous joints are revolute joints without position limits; prismatic joints and
  arbitrary (normalised) axes are kept; ``<dynamics damping friction>`` become viscous and
  Coulomb friction (Coulomb smoothing ``eps`` 0.01, as in a YAML spec);
* locked joints (``lock``, :func:`chain`): a movable joint off the chain fixed at a given
  position; its subtree is merged like a fixed joint's, its child placed at the joint's
  origin times the joint's motion at that position, as Pinocchio's ``buildReducedModel``
  does; a mimic joint follows a locked leader (position = multiplier·leader + offset);
* links off the base–tip chain are ignored: those above or rigidly on the base (they do
  not move), and those below a movable joint that is not on the chain and not locked (e.g.
  gripper fingers), mass and all; :attr:`Chain.ignored` lists the latter;
* meshes, visuals, collisions, transmissions and gazebo tags are ignored;
* refused, as :class:`~impgen.errors.SpecError` with the URDF file, element and line:
  floating, planar or mimic joints on the chain, a tip not below the base, unknown links,
  closed chains (a link that is the child of two joints), malformed or non-finite numbers,
  and masses or inertias no rigid body has.
"""

import difflib
import keyword
import math
import re
import warnings
from dataclasses import dataclass

import numpy as np

from . import exact
from .contracts import JointKind
from .description import (C_KEYWORDS, GAIN_MAX, INERTIA_KEYS, LENGTH_MAX, MASS_MAX, Friction,
                          Inertial, Joint, Limits, Placement, check_inertia, inertia_matrix)
from .errors import SpecError, SpecWarning
from .exact import rpy_matrix
from .sources import read_input
from .xmlsrc import parse

__all__ = ["Chain", "chain", "load_chain", "merge_inertials", "rpy_of", "identifier",
           "robot_tree"]

_MOVABLE = {"revolute": JointKind.REVOLUTE, "continuous": JointKind.REVOLUTE,
            "prismatic": JointKind.PRISMATIC}
_KNOWN = set(_MOVABLE) | {"fixed", "floating", "planar"}


@dataclass(frozen=True)
class Chain:
    """The base–tip chain of a URDF in the spec's terms.

    ``joints`` (n :class:`~impgen.spec.Joint`, base to tip, names made C identifiers),
    ``tool`` (:class:`~impgen.spec.Placement`, tool frame in the last moving link frame),
    and for people: ``urdf_names`` (the joints' names in the file), ``lines`` (their
    lines), ``links`` (the moving link of each joint, and the links merged into it),
    ``ignored`` (notes on links below movable joints off the chain, not locked),
    ``locked`` ((URDF joint name, position in rad or m, the leader it follows as a mimic
    joint or None) of each locked joint merged, in file order).
    """

    robot: str
    file: str
    base: str
    tip: str
    joints: tuple
    tool: Placement
    urdf_names: tuple
    lines: tuple
    links: tuple
    ignored: tuple
    locked: tuple = ()


def rpy_of(rot):
    """URDF roll-pitch-yaw (rad) of rotation matrix ``rot``: the inverse of ``rpy_matrix``.

    At pitch ±π/2 only roll ∓ yaw is defined; yaw is then 0.
    """
    rot = np.asarray(rot, dtype=float)
    pitch = exact.atan2(-rot[2, 0], math.hypot(rot[0, 0], rot[1, 0]))
    if math.hypot(rot[0, 0], rot[1, 0]) > 1e-12:
        return (exact.atan2(rot[2, 1], rot[2, 2]), pitch, exact.atan2(rot[1, 0], rot[0, 0]))
    return (exact.atan2(-rot[1, 2], rot[1, 1]), pitch, 0.0)


def _origin(el):
    """(xyz, rpy) of the ``<origin>`` child of ``el`` (zeros if absent)."""
    origin = el.child("origin")
    if origin is None:
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    return (origin.numbers("xyz", 3, (0.0,) * 3, LENGTH_MAX),
            origin.numbers("rpy", 3, (0.0,) * 3, LENGTH_MAX))


def _placement(origins):
    """xyz/rpy of the product of ``origins`` [(xyz, rpy), ...]: as written if only one."""
    if not origins:
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    if len(origins) == 1:
        return origins[0]
    t = exact.matmul(*(exact.pose(xyz, rpy) for xyz, rpy in origins))
    return tuple(float(v) for v in t[:3, 3]), tuple(float(v) for v in rpy_of(t[:3, :3]))


def _link_inertial(link):
    """(mass kg, com (3,) and inertia about it (3×3), link frame) of a ``<link>``."""
    inertial = link.child("inertial")
    if inertial is None:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    xyz, rpy = _origin(inertial)
    mass = inertial.child("mass", required=True).number("value", lo=0.0, limit=MASS_MAX)
    tensor = np.zeros((3, 3))
    el = inertial.child("inertia")
    if el is not None:
        tensor = inertia_matrix(**{k: el.number(k, 0.0, limit=MASS_MAX) for k in INERTIA_KEYS})
        check_inertia(tensor, el)
    if any(rpy):
        tensor = exact.congruence(rpy_matrix(rpy), tensor)
    return mass, np.array(xyz, dtype=float), tensor


def merge_inertials(parts):
    """One rigid body from ``parts`` [(mass, com (3,), inertia about com (3×3))], all in one
    frame: total mass, combined centre of mass, inertia about it (parallel-axis theorem)."""
    mass = sum(m for m, _, _ in parts)
    massive = [p for p in parts if p[0] > 0]
    if len(massive) == 1:
        com = massive[0][1]  # exactly as written
    elif massive:
        com = sum(m * c for m, c, _ in massive) / mass
    else:
        com = np.zeros(3)
    tensor = np.zeros((3, 3))
    for m, c, inertia in parts:
        tensor = tensor + inertia
        d = c - com
        if m > 0 and np.any(d):
            tensor = tensor + m * (exact.dot(d, d) * np.eye(3) - np.outer(d, d))
    return mass, com, tensor


def identifier(text, fallback):
    """``text`` as a name a spec accepts (:func:`~impgen.description.is_identifier`: each run of other characters and
    underscores becomes one ``_``, none at the ends), at most 40 characters."""
    ident = re.sub(r"[^A-Za-z0-9]+", "_", text).strip("_") or fallback
    if ident[0].isdigit():
        ident = f"{fallback}_{ident}"
    if ident in C_KEYWORDS or keyword.iskeyword(ident):
        ident = f"{ident}_{fallback}"
    return ident[:40].rstrip("_")


def robot_tree(root):
    """({name: <link>}, {child link: its <joint>}, {parent link: [(<joint>, child link)]
    in file order}) of the ``<robot>`` element ``root``; refuses duplicates, unknown joint
    types or links, and a link that is the child of two joints."""
    if root.tag != "robot":
        raise root.error(f"the root element must be <robot>, not <{root.tag}>")
    links, joints, parent_joint, below = {}, {}, {}, {}
    for el in root.children:
        if el.tag == "link":
            name = el.name()
            if name in links:
                raise el.error(f"link {name!r} is defined twice (first on line "
                               f"{links[name].line})")
            links[name] = el
    for el in root.children:
        if el.tag != "joint":
            continue
        name, jtype = el.name(), el.name("type")
        if name in joints:
            raise el.error(f"joint {name!r} is defined twice (first on line "
                           f"{joints[name].line})")
        if jtype not in _KNOWN:
            raise el.error(f"unknown joint type {jtype!r}; URDF joint types are "
                           f"{', '.join(sorted(_KNOWN))}", "type")
        joints[name] = el
        ends = {}
        for end in ("parent", "child"):
            ref = el.child(end, required=True)
            ends[end] = ref.name("link")
            if ends[end] not in links:
                raise ref.error(f"joint {name!r} names an unknown {end} link "
                                f"{ends[end]!r}", "link")
        child = ends["child"]
        if child in parent_joint:
            first = parent_joint[child]
            raise el.child("child").error(
                f"link {child!r} is the child of two joints, {first.attrib['name']!r} "
                f"(line {first.line}) and {name!r}: closed chains are not supported", "link")
        parent_joint[child] = el
        below.setdefault(ends["parent"], []).append((el, child))
    return links, parent_joint, below


def _ends(joint):
    return joint.child("parent").attrib["link"], joint.child("child").attrib["link"]


def chain(root, base, tip, tool=None, name_error=None, lock=None, lock_error=None):
    """The :class:`Chain` from link ``base`` to link ``tip`` of the parsed URDF ``root``.

    ``tool`` (a Placement, axis unused) is an extra offset from the tip link frame.
    ``name_error(key, message)`` makes the exception for an unknown ``base`` or ``tip``
    link (``key`` is "base" or "tip"); by default it points at the ``<robot>`` element.
    ``lock`` ({URDF joint name: position, rad or m}) fixes movable joints off the chain,
    their subtrees merged as rigid bodies into the moving link they hang from
    (:func:`_locks` says which joints may be locked); ``lock_error(name, message)`` makes
    the exception for a bad entry, by default at the ``<robot>`` element.
    """
    links, parent_joint, below = robot_tree(root)
    robot = root.attrib.get("name", "robot")
    for key, link in (("base", base), ("tip", tip)):
        if link not in links:
            known = ", ".join(sorted(links))
            message = f"no link {link!r} in {root.file} (its links: {known})"
            raise name_error(key, message) if name_error else root.error(
                f"no link {link!r} ({key}); its links: {known}")
    path, link, seen = [], tip, set()
    while link != base:
        joint = parent_joint.get(link)
        if joint is None or link in seen:
            raise links[tip].error(
                f"tip link {tip!r} is not below base link {base!r} "
                f"(going up from {tip!r}: {' <- '.join([tip] + [_ends(j)[0] for j in path])})")
        seen.add(link)
        path.append(joint)
        link = _ends(joint)[0]
    path.reverse()
    for joint in path:
        jtype = joint.attrib["type"]
        if jtype in ("floating", "planar"):
            raise joint.error(f"{jtype} joint {joint.attrib['name']!r} on the chain from "
                              f"{base!r} to {tip!r}: only revolute, continuous, prismatic "
                              "and fixed joints are supported", "type")
        mimic = joint.child("mimic")
        if mimic is not None:
            raise mimic.error(f"mimic joint {joint.attrib['name']!r} on the chain from "
                              f"{base!r} to {tip!r}: impgen needs independent joints")
    movable = [j for j in path if j.attrib["type"] != "fixed"]
    if not movable:
        raise links[tip].error(f"no movable joint between base {base!r} and tip {tip!r}")
    on_path = {id(j) for j in path}
    if lock_error is None:
        def lock_error(name, message):
            return root.error(f"lock {name!r}: {message}")
    by_name = {j.attrib["name"]: j for j in parent_joint.values()}
    locks, follows = _locks(by_name, dict(lock or {}), on_path, lock_error)
    merged_locks = {}  # URDF joint name -> position, of the locked joints merged

    joints, names, lines, groups, ignored, origins = [], [], [], [], [], []
    used = set()
    for joint in path:
        origins.append(_origin(joint))
        if joint.attrib["type"] == "fixed":
            continue
        xyz, rpy = _placement(origins)
        origins = []
        jtype = _MOVABLE[joint.attrib["type"]]
        limits = _limits(joint, joint.attrib["type"])
        dyn = joint.child("dynamics")
        friction = Friction() if dyn is None else Friction(
            viscous=dyn.number("damping", 0.0, lo=0.0, limit=GAIN_MAX),
            coulomb=dyn.number("friction", 0.0, lo=0.0, limit=GAIN_MAX))
        mass, com, tensor, merged, skipped = _rigid_body(_ends(joint)[1], links, below, on_path,
                                                         locks, merged_locks)
        ignored.extend(skipped)
        tensor = 0.5 * (tensor + tensor.T)
        inertial = Inertial(float(mass), tuple(float(c) for c in com),
                            tuple(tuple(float(v) for v in row) for row in tensor))
        name = identifier(joint.attrib["name"], "joint")
        while name in used:
            name = identifier(f"{name}_{len(used)}", "joint")
        used.add(name)
        placement = Placement(xyz, rpy, _axis(joint))
        joints.append(Joint(name, jtype, placement, inertial, friction, limits))
        names.append(joint.attrib["name"])
        lines.append(joint.line)
        groups.append(tuple(merged))
    for name in lock or {}:
        if name not in merged_locks:
            raise lock_error(name, _unmoved(by_name[name], base, parent_joint, on_path, locks))
    if tool is not None and (any(tool.xyz) or any(tool.rpy)):
        origins.append((tuple(tool.xyz), tuple(tool.rpy)))
    xyz, rpy = _placement(origins)
    locked = tuple((name, merged_locks[name], follows.get(name)) for name in by_name
                   if name in merged_locks)
    return Chain(robot, root.file, base, tip, tuple(joints),
                 Placement(xyz, rpy, (0.0, 0.0, 1.0)), tuple(names), tuple(lines),
                 tuple(groups), tuple(ignored), locked)


def _axis(joint):
    """The unit axis of movable ``joint`` (in its frame; URDF default x)."""
    el = joint.child("axis")
    axis = el.numbers("xyz", 3, (1.0, 0.0, 0.0), LENGTH_MAX) if el is not None else (1.0, 0.0,
                                                                                      0.0)
    if math.hypot(*axis) < 1e-9:
        raise el.error("the joint axis must be a non-zero vector", "xyz")
    return tuple(exact.unit(axis))


def _motion(joint, position):
    """4×4 transform of movable ``joint``'s child frame at ``position`` (rad about the axis
    or m along it) in the child frame at position 0."""
    t, axis = np.eye(4), _axis(joint)
    if joint.attrib["type"] == "prismatic":
        t[:3, 3] = [position * a for a in axis]
    else:
        t[:3, :3] = exact.axis_angle(axis, position)
    return t


def _unit_of(joint):
    return "m" if joint.attrib["type"] == "prismatic" else "rad"


def _check_position(joint, position, fail):
    """Refuse ``position`` outside ``joint``'s limits: ``fail(message)`` is the exception."""
    lim = _limits(joint, joint.attrib["type"])
    if ((lim.lower is not None and position < lim.lower)
            or (lim.upper is not None and position > lim.upper)):
        lo = "-inf" if lim.lower is None else f"{lim.lower:g}"
        hi = "inf" if lim.upper is None else f"{lim.upper:g}"
        raise fail(f"{position:g} {_unit_of(joint)} is outside the limits [{lo}, {hi}] of "
                   f"joint {joint.attrib['name']!r} (URDF line {joint.line})")


def _locks(joints, lock, on_path, fail):
    """({URDF joint name: position} of the joints to lock, {mimic joint: its leader}).

    ``lock`` {name: position (rad or m)} as the spec gives it; ``joints`` {name: <joint>};
    ``fail(name, message)`` makes the exception for a bad entry. Each entry must name a
    revolute, continuous or prismatic joint off the chain, at a position within its limits.
    A mimic joint whose leader is locked follows it: locked at multiplier·leader + offset
    (the URDF's ``<mimic>``, defaults 1 and 0); listed itself it must say that position
    (to 1e-12), and listed without its leader locked it is refused.
    """
    positions = {}
    for name, position in lock.items():
        joint = joints.get(name)
        if joint is None:
            close = difflib.get_close_matches(name, list(joints), n=3, cutoff=0.6)
            off = [n for n, j in joints.items()
                   if j.attrib["type"] in _MOVABLE and id(j) not in on_path]
            raise fail(name, f"no joint {name!r} in the URDF"
                       + (f" (did you mean {' or '.join(map(repr, close))}?)" if close else "")
                       + (f"; its movable joints off the chain: {', '.join(off)}" if off
                          else "; it has no movable joint off the chain"))
        jtype = joint.attrib["type"]
        if jtype == "fixed":
            raise fail(name, f"joint {name!r} is fixed: its child is merged without a lock")
        if id(joint) in on_path:
            raise fail(name, f"joint {name!r} is on the chain from base to tip: its position "
                             "is the arm's q, it cannot be locked")
        if jtype not in _MOVABLE:
            raise fail(name, f"{jtype} joint {name!r} cannot be locked (only revolute, "
                             "continuous and prismatic joints, one position each)")
        _check_position(joint, position, lambda message: fail(name, message))
        positions[name] = position
    mimics = {name: j.child("mimic") for name, j in joints.items()
              if j.child("mimic") is not None and j.attrib["type"] in _MOVABLE
              and id(j) not in on_path}
    follows, more = {}, True
    while more:  # a mimic joint may follow a mimic joint
        more = False
        for name, mimic in mimics.items():
            leader = mimic.name("joint")
            if name in follows or leader not in positions:
                continue
            k, offset = mimic.number("multiplier", 1.0), mimic.number("offset", 0.0)
            target = k * positions[leader] + offset
            rule = f"{k:g}·{leader} + {offset:g} = {target:g} {_unit_of(joints[name])}"
            if name in lock:
                if not math.isclose(lock[name], target, rel_tol=1e-12, abs_tol=1e-12):
                    raise fail(name, f"mimic joint {name!r} follows {leader!r} (URDF line "
                                     f"{mimic.line}): its position is {rule}, not "
                                     f"{lock[name]:g}; leave it out of the lock to have it "
                                     "follow")
            else:
                _check_position(joints[name], target, lambda message: fail(
                    leader, f"mimic joint {name!r} follows it to {rule}: {message}"))
                positions[name] = target
            follows[name], more = leader, True
    for name in lock:
        if name in mimics and name not in follows:
            leader = mimics[name].name("joint")
            why = ("on the chain: it moves with q" if leader in joints
                   and id(joints[leader]) in on_path else "not locked: lock it too")
            raise fail(name, f"mimic joint {name!r} follows joint {leader!r} (URDF line "
                             f"{mimics[name].line}), which is {why}")
    return positions, follows


def _unmoved(joint, base, parent_joint, on_path, locks):
    """Why locked ``joint`` was not merged: what it hangs from does not move with the arm."""
    link = _ends(joint)[0]
    while link != base and link in parent_joint:
        up = parent_joint[link]
        if up.attrib["type"] in _MOVABLE and up.attrib["name"] not in locks:
            return (f"joint {joint.attrib['name']!r} hangs below movable joint "
                    f"{up.attrib['name']!r} off the chain, which is not locked: lock it too")
        link = _ends(up)[0]
    return (f"joint {joint.attrib['name']!r} does not move with the arm (it hangs from link "
            f"{_ends(joint)[0]!r}, fixed to the base {base!r} or not below it): nothing to lock")


def _limits(joint, urdf_type):
    el = joint.child("limit")
    if el is None:
        return Limits()
    got = {}
    if urdf_type != "continuous":  # a continuous joint has no position limits
        for key in ("lower", "upper"):
            if key in el.attrib:
                got[key] = el.number(key)
    for key in ("velocity", "effort"):
        if key in el.attrib:
            got[key] = el.number(key, lo=0.0)
    if "lower" in got and "upper" in got and got["lower"] == got["upper"]:
        # SolidWorks' exporter writes lower = upper = 0 for "no limits"; Pinocchio loads it
        warnings.warn_explicit(
            f"joint {joint.attrib['name']!r}: lower = upper = {got['lower']:g} read as no "
            "position limits", SpecWarning, el.file, el.line)
        del got["lower"], got["upper"]
    if "lower" in got and "upper" in got and got["lower"] > got["upper"]:
        raise el.error(f"upper limit {got['upper']:g} must be greater than lower limit "
                       f"{got['lower']:g}", "upper")
    return Limits(**got)


def _rigid_body(link, links, below, on_path, locks, merged_locks):
    """The inertial of ``link`` with every link fixed to it merged in, in its frame: through
    fixed joints, and through the joints of ``locks`` {URDF name: position} at their
    positions (each one merged is added to ``merged_locks``).

    Returns (mass, com, inertia, merged link names, notes on ignored subtrees).
    """
    parts, merged, skipped = [], [], []
    todo = [(link, np.eye(4), link)]
    while todo:
        name, t, label = todo.pop(0)
        mass, com, tensor = _link_inertial(links[name])
        rot = t[:3, :3]
        if np.array_equal(t, np.eye(4)):
            parts.append((mass, com, tensor))  # no rounding for the link itself
        else:
            parts.append((mass, exact.matmul(rot, com) + t[:3, 3], exact.congruence(rot, tensor)))
        merged.append(label)
        for joint, child in below.get(name, ()):
            jname = joint.attrib["name"]
            if joint.attrib["type"] == "fixed":
                todo.append((child, exact.matmul(t, exact.pose(*_origin(joint))), child))
            elif jname in locks and id(joint) not in on_path:
                position = locks[jname]
                todo.append((child, exact.matmul(t, exact.pose(*_origin(joint)),
                                                 _motion(joint, position)),
                             f"{child} ({jname} locked at {position:g} {_unit_of(joint)})"))
                merged_locks[jname] = position
            elif id(joint) not in on_path:
                sub = _subtree_mass(child, links, below)
                skipped.append(f"{child} and below ({sub:g} kg), below movable joint "
                               f"{joint.attrib['name']!r} off the chain")
    mass, com, tensor = merge_inertials(parts)
    return mass, com, tensor, merged, skipped


def _subtree_mass(link, links, below):
    total, todo = 0.0, [link]
    while todo:
        name = todo.pop()
        inertial = links[name].child("inertial")
        mass = inertial.child("mass") if inertial is not None else None
        if mass is not None:
            try:
                total += mass.number("value")
            except SpecError:
                pass  # an ignored link's malformed mass is not an error
        todo.extend(child for _, child in below.get(name, ()))
    return total


def load_chain(path, base, tip, tool=None, name_error=None, lock=None, lock_error=None):
    """Read the URDF at ``path`` and return (its bytes, :func:`chain` of base → tip)."""
    data = read_input(path, "URDF")
    return data, chain(parse(data, str(path)), base, tip, tool, name_error, lock, lock_error)

