"""URDF in: the base–tip chain of a robot description as the spec's own joints.

A spec may say ``urdf: robot.urdf``, ``base: LINK``, ``tip: LINK`` instead of listing
``joints`` (see ``docs/urdf.md``); :func:`chain` turns the URDF into the
:class:`~impgen.spec.Joint` / :class:`~impgen.spec.Placement` / :class:`~impgen.spec.Inertial`
/ :class:`~impgen.spec.Friction` / :class:`~impgen.spec.Limits` values a YAML spec gives, so
``model.build`` works unchanged, and ``impgen import`` (:mod:`impgen.spec.importer`) writes them
out as an editable YAML spec.

The XML is read by :mod:`impgen.spec.xmlsrc` (expat, every element with its line, no entities);
one ``<joint>`` (axis, limits, motion, locks) by :mod:`impgen.spec.urdfjoint`.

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

import keyword
import math
import re
from dataclasses import dataclass

import numpy as np

from .. import exact
from . import urdfjoint
from .description import (C_KEYWORDS, CXX_KEYWORDS, GAIN_MAX, INERTIA_KEYS, LENGTH_MAX,
                          MASS_MAX, Friction, Inertial, Joint, Placement, check_inertia,
                          inertia_matrix)
from ..errors import SpecError
from ..exact import rpy_matrix
from .xacrosrc import read_robot

__all__ = ["Chain", "chain", "load_chain", "merge_inertials", "rpy_of", "identifier",
           "robot_tree"]

_KNOWN = set(urdfjoint.MOVABLE) | {"fixed", "floating", "planar"}


@dataclass(frozen=True)
class Chain:
    """The base–tip chain of a URDF in the spec's terms.

    ``joints`` (n :class:`~impgen.spec.Joint`, base to tip, names made C identifiers),
    ``tool`` (:class:`~impgen.spec.Placement`, tool frame in the last moving link frame),
    and for people: ``urdf_names`` (the joints' names in the file), ``lines`` (their
    lines), ``links`` (the moving link of each joint, and the links merged into it),
    ``ignored`` (notes on links below movable joints off the chain, not locked),
    ``locked`` ((URDF joint name, position in rad or m, the leader it follows as a mimic
    joint or None) of each locked joint merged, in file order), ``files`` (the file each
    joint was written in: ``file``, or for a xacro file, the file its macro is in).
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
    files: tuple = ()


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
    """``text`` as a name a spec accepts (:func:`~impgen.spec.description.is_identifier`: each run of other characters and
    underscores becomes one ``_``, none at the ends), at most 40 characters."""
    ident = re.sub(r"[^A-Za-z0-9]+", "_", text).strip("_") or fallback
    if ident[0].isdigit():
        ident = f"{fallback}_{ident}"
    if ident in C_KEYWORDS | CXX_KEYWORDS or keyword.iskeyword(ident):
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


def chain(root, base, tip, tool=None, name_error=None, lock=None, lock_error=None):
    """The :class:`Chain` from link ``base`` to link ``tip`` of the parsed URDF ``root``.

    ``tool`` (a Placement, axis unused) is an extra offset from the tip link frame.
    ``name_error(key, message)`` makes the exception for an unknown ``base`` or ``tip``
    link (``key`` is "base" or "tip"); by default it points at the ``<robot>`` element.
    ``lock`` ({URDF joint name: position, rad or m}) fixes movable joints off the chain,
    their subtrees merged as rigid bodies into the moving link they hang from
    (:func:`impgen.spec.urdfjoint.locks` says which joints may be locked); ``lock_error(name,
    message)`` makes the exception for a bad entry, by default at the ``<robot>`` element.
    """
    links, parent_joint, below = robot_tree(root)
    _check_ends(root, links, base, tip, name_error)
    path = _path(links, parent_joint, base, tip)
    on_path = {id(j) for j in path}
    if lock_error is None:
        def lock_error(name, message):
            return root.error(f"lock {name!r}: {message}")
    by_name = {j.attrib["name"]: j for j in parent_joint.values()}
    locks, follows = urdfjoint.locks(by_name, dict(lock or {}), on_path, lock_error)
    merged_locks = {}  # URDF joint name -> position, of the locked joints merged

    joints, names, lines, files, groups, ignored, origins = [], [], [], [], [], [], []
    used = set()
    for joint in path:
        origins.append(_origin(joint))
        if joint.attrib["type"] == "fixed":
            continue
        xyz, rpy = _placement(origins)
        origins = []
        jtype, limits = urdfjoint.MOVABLE[joint.attrib["type"]], urdfjoint.limits(joint)
        friction = _friction(joint)
        mass, com, tensor, merged, skipped = _rigid_body(
            urdfjoint.ends(joint)[1], links, below, on_path, locks, merged_locks)
        ignored.extend(skipped)
        name = _unique_name(joint, used)
        placement = Placement(xyz, rpy, urdfjoint.axis(joint))
        joints.append(Joint(name, jtype, placement, _inertial(mass, com, tensor), friction,
                            limits))
        names.append(joint.attrib["name"])
        lines.append(joint.line)
        files.append(joint.file)
        groups.append(tuple(merged))
    for name in lock or {}:
        if name not in merged_locks:
            raise lock_error(name, urdfjoint.unmerged(by_name[name], base, parent_joint, locks))
    if tool is not None and (any(tool.xyz) or any(tool.rpy)):
        origins.append((tuple(tool.xyz), tuple(tool.rpy)))
    xyz, rpy = _placement(origins)
    locked = tuple((name, merged_locks[name], follows.get(name)) for name in by_name
                   if name in merged_locks)
    return Chain(root.attrib.get("name", "robot"), root.file, base, tip, tuple(joints),
                 Placement(xyz, rpy, (0.0, 0.0, 1.0)), tuple(names), tuple(lines),
                 tuple(groups), tuple(ignored), locked, tuple(files))


def _check_ends(root, links, base, tip, name_error):
    """Refuse a ``base`` or ``tip`` that is no link of the URDF (see :func:`chain`)."""
    for key, link in (("base", base), ("tip", tip)):
        if link not in links:
            known = ", ".join(sorted(links))
            message = f"no link {link!r} in {root.file} (its links: {known})"
            raise name_error(key, message) if name_error else root.error(
                f"no link {link!r} ({key}); its links: {known}")


def _path(links, parent_joint, base, tip):
    """The joints from link ``base`` down to link ``tip``, each revolute, continuous,
    prismatic or fixed and not a mimic, at least one of them movable."""
    path, link, seen = [], tip, set()
    while link != base:
        joint = parent_joint.get(link)
        if joint is None or link in seen:
            raise links[tip].error(
                f"tip link {tip!r} is not below base link {base!r} "
                f"(going up from {tip!r}: "
                f"{' <- '.join([tip] + [urdfjoint.ends(j)[0] for j in path])})")
        seen.add(link)
        path.append(joint)
        link = urdfjoint.ends(joint)[0]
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
    if not any(j.attrib["type"] != "fixed" for j in path):
        raise links[tip].error(f"no movable joint between base {base!r} and tip {tip!r}")
    return path


def _friction(joint):
    """V(qd) of a joint's ``<dynamics damping friction>`` (none: no friction)."""
    dyn = joint.child("dynamics")
    return Friction() if dyn is None else Friction(
        viscous=dyn.number("damping", 0.0, lo=0.0, limit=GAIN_MAX),
        coulomb=dyn.number("friction", 0.0, lo=0.0, limit=GAIN_MAX))


def _inertial(mass, com, tensor):
    """The Inertial of a merged rigid body (its inertia symmetrised), as plain floats."""
    tensor = 0.5 * (tensor + tensor.T)
    return Inertial(float(mass), tuple(float(c) for c in com),
                    tuple(tuple(float(v) for v in row) for row in tensor))


def _unique_name(joint, used):
    """A C identifier for the URDF ``joint``'s name, made unique among ``used`` (added)."""
    name = identifier(joint.attrib["name"], "joint")
    while name in used:
        name = identifier(f"{name}_{len(used)}", "joint")
    used.add(name)
    return name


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
                                                 urdfjoint.motion(joint, position)),
                             f"{child} ({jname} locked at {position:g} "
                             f"{urdfjoint.unit_of(joint)})"))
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


def load_chain(path, base, tip, tool=None, name_error=None, lock=None, lock_error=None,
               xacro_args=None, packages=None):
    """Read the URDF at ``path`` (or expand the ``.xacro`` file there with ``xacro_args``
    and ``packages``, :func:`impgen.spec.xacrosrc.expand`) and return (the bytes read,
    :func:`chain` of base → tip)."""
    root, data = read_robot(path, xacro_args, packages)
    return data, chain(root, base, tip, tool, name_error, lock, lock_error)

