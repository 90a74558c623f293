"""One URDF ``<joint>`` element at a time: its ends, axis, limits and motion, and which
joints off the base–tip chain a spec may lock (``lock``, docs/urdf.md).

Used by :mod:`impgen.spec.urdf`, which builds the chain; positions are in rad (revolute,
continuous) or m (prismatic), axes in the joint frame.
"""

import difflib
import math
import warnings

import numpy as np

from .. import exact
from ..contracts import JointKind
from .description import LENGTH_MAX, Limits
from ..errors import SpecWarning

__all__ = ["MOVABLE", "ends", "axis", "limits", "motion", "unit_of", "locks", "unmerged"]

MOVABLE = {"revolute": JointKind.REVOLUTE, "continuous": JointKind.REVOLUTE,
           "prismatic": JointKind.PRISMATIC}


def ends(joint):
    """(parent link, child link) names of ``joint``."""
    return joint.child("parent").attrib["link"], joint.child("child").attrib["link"]


def axis(joint):
    """The unit axis of movable ``joint`` (in its frame; URDF default x)."""
    el = joint.child("axis")
    xyz = (1.0, 0.0, 0.0) if el is None else el.numbers("xyz", 3, (1.0, 0.0, 0.0), LENGTH_MAX)
    if math.hypot(*xyz) < 1e-9:
        raise el.error("the joint axis must be a non-zero vector", "xyz")
    return tuple(exact.unit(xyz))


def motion(joint, position):
    """4×4 transform of movable ``joint``'s child frame at ``position`` (rad about the axis
    or m along it) in its frame at position 0 (so origin · motion places the child)."""
    t, unit = np.eye(4), axis(joint)
    if joint.attrib["type"] == "prismatic":
        t[:3, 3] = [position * a for a in unit]
    else:
        t[:3, :3] = exact.axis_angle(unit, position)
    return t


def unit_of(joint):
    """The unit of movable ``joint``'s position: "m" (prismatic) or "rad"."""
    return MOVABLE[joint.attrib["type"]].units[0]


def _check_position(joint, position, fail):
    """Refuse ``position`` outside ``joint``'s limits: ``fail(message)`` is the exception."""
    lim = limits(joint)
    if ((lim.lower is not None and position < lim.lower)
            or (lim.upper is not None and position > lim.upper)):
        lo = "-inf" if lim.lower is None else f"{lim.lower:g}"
        hi = "inf" if lim.upper is None else f"{lim.upper:g}"
        raise fail(f"{position:g} {unit_of(joint)} is outside the limits [{lo}, {hi}] of "
                   f"joint {joint.attrib['name']!r} (URDF line {joint.line})")


def locks(joints, lock, on_path, fail):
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
        _check_lock(joints, name, position, on_path, fail)
        positions[name] = position
    mimics = {name: j.child("mimic") for name, j in joints.items()
              if j.child("mimic") is not None and j.attrib["type"] in MOVABLE
              and id(j) not in on_path}
    follows = _follow(joints, lock, mimics, positions, fail)
    for name in lock:
        if name in mimics and name not in follows:
            leader = mimics[name].name("joint")
            why = ("on the chain: it moves with q" if leader in joints
                   and id(joints[leader]) in on_path else "not locked: lock it too")
            raise fail(name, f"mimic joint {name!r} follows joint {leader!r} (URDF line "
                             f"{mimics[name].line}), which is {why}")
    return positions, follows


def _check_lock(joints, name, position, on_path, fail):
    """Refuse a lock entry that is no revolute, continuous or prismatic joint off the chain
    at a position within its limits (see :func:`locks`)."""
    joint = joints.get(name)
    if joint is None:
        close = difflib.get_close_matches(name, list(joints), n=3, cutoff=0.6)
        off = [n for n, j in joints.items()
               if j.attrib["type"] in MOVABLE and id(j) not in on_path]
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
    if jtype not in MOVABLE:
        raise fail(name, f"{jtype} joint {name!r} cannot be locked (only revolute, "
                         "continuous and prismatic joints, one position each)")
    _check_position(joint, position, lambda message: fail(name, message))


def _follow(joints, lock, mimics, positions, fail):
    """{mimic joint: its leader} of the ``mimics`` whose leader is locked, each added to
    ``positions`` at multiplier·leader + offset (a mimic may follow a mimic); a mimic
    listed in ``lock`` itself must say that position."""
    follows, more = {}, True
    while more:
        more = False
        for name, mimic in mimics.items():
            leader = mimic.name("joint")
            if name in follows or leader not in positions:
                continue
            k, offset = mimic.number("multiplier", 1.0), mimic.number("offset", 0.0)
            target = k * positions[leader] + offset
            rule = f"{k:g}·{leader} + {offset:g} = {target:g} {unit_of(joints[name])}"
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
    return follows


def unmerged(joint, base, parent_joint, positions):
    """Why locked ``joint`` was not merged into the chain (``positions``, the locks): what it
    hangs from does not move with the arm. ``parent_joint`` {link: the joint above it}."""
    link = ends(joint)[0]
    while link != base and link in parent_joint:
        up = parent_joint[link]
        if up.attrib["type"] in MOVABLE and up.attrib["name"] not in positions:
            return (f"joint {joint.attrib['name']!r} hangs below movable joint "
                    f"{up.attrib['name']!r} off the chain, which is not locked: lock it too")
        link = ends(up)[0]
    return (f"joint {joint.attrib['name']!r} does not move with the arm (it hangs from link "
            f"{ends(joint)[0]!r}, fixed to the base {base!r} or not below it): nothing to lock")


def limits(joint):
    """The :class:`~impgen.spec.description.Limits` of ``joint``'s ``<limit>`` (none for a
    continuous joint's position; lower = upper read as no position limits, warned)."""
    el = joint.child("limit")
    if el is None:
        return Limits()
    got = {}
    if joint.attrib["type"] != "continuous":  # a continuous joint has no position limits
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
