"""``impgen links``: a URDF's (or an expanded xacro file's) links and joints as a tree, from
the root link down, so that ``--base`` and ``--tip`` for ``impgen import`` can be picked by
name (docs/urdf.md).

Each joint line gives its type, the axis of a movable joint (in the joint frame, as
written; ``1 0 0`` when absent, the URDF default), the limits written (lower/upper in rad
or m, effort in N·m or N, velocity in rad/s or m/s), and its child link with the link's own
mass in kg (``no inertial`` if it has none; fixed links are not merged here). ``[n]`` after
a link counts the movable joints from the root to it: ``impgen import --base ROOT --tip
LINK`` accepts a link with n >= 1, unless the path crosses a joint it refuses (floating,
planar or mimic), which the mark then names. Children are listed in file order.
"""

import sys

from ..errors import SpecError
from .sources import resolve
from .urdf import robot_tree
from .xacroopts import add_options, cli_options
from .xacrosrc import read_robot

__all__ = ["link_tree", "load_tree", "add_cli"]

_MOVABLE = ("revolute", "continuous", "prismatic")
_LIMIT_KEYS = ("lower", "upper", "effort", "velocity")


def _num(x):
    """A float as the shortest text that reads back as it, without a trailing ``.0``."""
    text = repr(float(x))
    return text[:-2] if text.endswith(".0") else text


def _name(text):
    """A URDF name for one output line: as is if printable, else escaped."""
    return text if text.isprintable() else ascii(text)


def _mass(link):
    inertial = link.child("inertial")
    if inertial is None:
        return "no inertial"
    return f"{_num(inertial.child('mass', required=True).number('value', lo=0.0))} kg"


def _joint(joint):
    """``NAME (type, axis x y z, mimic of J, lower .., upper .., effort .., velocity ..)``."""
    jtype = joint.attrib["type"]
    parts = [jtype]
    if jtype in _MOVABLE:
        axis = joint.child("axis")
        xyz = axis.numbers("xyz", 3, (1.0, 0.0, 0.0)) if axis is not None else (1.0, 0.0, 0.0)
        parts.append("axis " + " ".join(map(_num, xyz)))
    mimic = joint.child("mimic")
    if mimic is not None:
        parts.append(f"mimic of {_name(mimic.name('joint'))}")
    limit = joint.child("limit")
    if limit is not None:
        parts += [f"{k} {_num(limit.number(k))}" for k in _LIMIT_KEYS if k in limit.attrib]
    return f"{_name(joint.attrib['name'])} ({', '.join(parts)})"


def _refused(joint):
    """Why ``impgen import`` refuses a chain through ``joint``, or None."""
    if joint.attrib["type"] in ("floating", "planar"):
        return f"{joint.attrib['type']} joint {_name(joint.attrib['name'])}"
    if joint.child("mimic") is not None:
        return f"mimic joint {_name(joint.attrib['name'])}"
    return None


def _root(root, links, parent_joint):
    """The one link that is no joint's child; a SpecError for none, two, or a cycle."""
    if not links:
        raise root.error("the robot has no <link>")
    roots = [name for name in links if name not in parent_joint]
    if len(roots) > 1:
        a, b = links[roots[0]], links[roots[1]]
        raise b.error(f"two root links, {roots[0]!r} (line {a.line}) and "
                      f"{roots[1]!r}: a URDF is one tree (join them with a joint)")
    if not roots:  # every link has a parent: going up from any link repeats one
        _cycle(links, parent_joint, next(iter(links)))
    return roots[0]


def link_tree(root):
    """The text of ``impgen links`` for the parsed URDF ``root`` (xmlsrc.Element)."""
    links, parent_joint, below = robot_tree(root)
    top = _root(root, links, parent_joint)
    robot = root.attrib.get("name", "robot")
    out = [f"robot {_name(robot)}: {len(links)} links, {len(parent_joint)} joints, root "
           f"{_name(top)}; [n] = movable joints from the root"]
    # (depth, joint or None, link, movable count, refusal); a stack: children in file order
    todo, reached = [(0, None, top, 0, None)], set()
    while todo:
        depth, joint, link, count, refused = todo.pop()
        reached.add(link)
        mark = f"[{count}" + (f"; not importable from the root: {refused}]" if refused
                              else "]")
        head = _joint(joint) + " -> " if joint is not None else ""
        out.append(f"{'  ' * depth}{head}{_name(link)}  {_mass(links[link])}  {mark}")
        for child_joint, child in reversed(below.get(link, [])):
            todo.append((depth + 1, child_joint, child,
                         count + (child_joint.attrib["type"] != "fixed"),
                         refused or _refused(child_joint)))
    if len(reached) < len(links):
        _cycle(links, parent_joint, next(n for n in links if n not in reached))
    return "\n".join(out) + "\n"


def _cycle(links, parent_joint, link):
    """Raise the SpecError for the cycle above ``link`` (a link no root reaches)."""
    seen = {}  # link -> its place on the way up (a dict: linear time on a long chain)
    while link not in seen:
        seen[link] = len(seen)
        link = parent_joint[link].child("parent").attrib["link"]
    cycle = list(seen)[seen[link]:]
    raise parent_joint[link].error("the joints form a cycle (" + " <- ".join(
        _name(n) for n in cycle + [link]) + "): a URDF is a tree")


def load_tree(urdf, xacro_args=None, packages=None):
    """:func:`link_tree` of the URDF file ``urdf`` (a path, or ``pkg://DIST/PATH``), or of
    the ``.xacro`` file there expanded with ``xacro_args`` and ``packages``."""
    try:
        path = resolve(str(urdf), ".")
    except ValueError as exc:
        raise SpecError(str(exc), str(urdf)) from None
    return link_tree(read_robot(path, xacro_args, packages)[0])


def _links(args):
    sys.stdout.write(load_tree(args.urdf, *cli_options(args, args.urdf)))


def add_cli(subparsers):
    """Register ``impgen links ROBOT.urdf [--xacro-arg NAME=VALUE ...] [--package
    NAME=FOLDER ...]``."""
    p = subparsers.add_parser(
        "links", help="list a URDF's links and joints as a tree (to pick --base/--tip)",
        description="Print the links and joints of a URDF from its root link down: each "
                    "joint's type, axis and limits, each link's mass, and [n], the movable "
                    "joints from the root (impgen import takes a --tip with n >= 1).")
    p.add_argument("urdf", help="the URDF file (a path, or pkg://DISTRIBUTION/PATH), or a "
                                "xacro file (.xacro, needs impgen[xacro])")
    add_options(p)
    p.set_defaults(func=_links)
