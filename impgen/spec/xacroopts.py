"""What impgen lets reach a xacro expansion (:mod:`impgen.spec.xacrosrc`): the arguments
``$(arg NAME)`` and the package folders of ``$(find NAME)`` and ``package://NAME/``, from the
command line (``--xacro-arg NAME=VALUE``, ``--package NAME=FOLDER``) or from a spec
(``xacro_args:``, ``packages:``, read with the spec's ``urdf`` file by :func:`spec_robot`;
docs/urdf.md, "xacro").

xacro splices an argument's text, and the folder that ``$(find)`` gives, into the file's
text, also inside ``${...}``, which it evaluates as Python. Nothing impgen is given may act
as code there: an argument's value and a package's folder (as an absolute path) may hold
only the characters of :data:`SAFE`, with no quotes, brackets, parentheses or ``*``, so a
file that splices one into an expression gets a name, a number or a syntax error, never a
call, a string it did not write, or a ``**`` that runs for ever.
"""

import argparse
import os
import re
from pathlib import Path

from ..errors import SpecError
from . import xacrosrc
from .yamlsrc import Map

__all__ = ["SAFE", "arg_value", "package_folder", "from_spec", "spec_robot", "add_options",
           "cli_options"]

SAFE = re.compile(r"[\w .,:+/=~@-]*\Z")  # an argument's value or a package folder
_ARG = re.compile(r"[A-Za-z_][A-Za-z0-9_-]*\Z")
_PACKAGE = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]*\Z")
_SAFE_TEXT = "letters, digits, spaces and _ . , : + - / = ~ @"


def arg_value(name, value):
    """The text of xacro argument ``name`` = ``value`` (a string, a number or a boolean, as
    YAML gives it: true is "true", a float its repr); ValueError with the reason."""
    if not _ARG.match(name):
        raise ValueError(f"argument name {name!r}: expected letters, digits, _ and -, not "
                         "starting with a digit or -")
    if not isinstance(value, (str, int, float)):
        raise ValueError(f"argument {name!r}: expected a string, a number or a boolean, "
                         f"got {type(value).__name__} {value!r}")
    text = (("true" if value else "false") if isinstance(value, bool) else
            repr(value) if isinstance(value, float) else str(value))
    if not SAFE.match(text):
        raise ValueError(_unsafe(f"the value {text!r} of argument {name!r}", text))
    return text


def package_folder(name, folder, relative_to="."):
    """The folder of package ``name`` (``folder``, relative to ``relative_to``) as an
    absolute POSIX path, what ``$(find name)`` gives; ValueError with the reason."""
    if not _PACKAGE.match(name):
        raise ValueError(f"package name {name!r}: expected letters, digits, _ . and -")
    path = Path(os.path.abspath(Path(relative_to) / folder))
    if not path.is_dir():
        raise ValueError(f"package {name!r}: {str(path)!r} is not a folder")
    text = path.as_posix()
    if not SAFE.match(text):
        raise ValueError(_unsafe(f"the folder of package {name!r}, {text!r},", text))
    return text


def _unsafe(what, text):
    bad = next(c for c in text if not SAFE.match(c))
    return (f"{what} contains {bad!r}: only {_SAFE_TEXT} are allowed (a xacro file may "
            "splice it into a Python expression; nothing impgen is given is run as code)")


def from_spec(top, value, folder):
    """({argument: value}, {package: folder}) of a spec's ``xacro_args`` and ``packages``
    (``top``: the spec's At, ``value``: its mapping; a folder relative to ``folder``, the
    spec's), each refused at its key and line."""
    args, packages = {}, {}
    for key, out in (("xacro_args", args), ("packages", packages)):
        at = top.child(value, key)
        entries = at.value() if key in value else Map()
        if not isinstance(entries, Map):
            raise at.error(f"expected a mapping {{NAME: {'VALUE' if out is args else 'FOLDER'}}}")
        for name in entries:
            item = at.child(entries, name)
            text = item.value() if out is args else item.string()
            try:
                out[str(name)] = (arg_value(str(name), text) if out is args
                                  else package_folder(str(name), text, folder))
            except ValueError as exc:
                raise item.error(str(exc)) from None
    return args, packages


def spec_robot(top, value, path, data, folder):
    """(root element, the bytes the hash covers) of a spec's ``urdf`` file at ``path``
    (``data``: its bytes): the URDF, or a ``.xacro`` file expanded with ``xacro_args`` and
    ``packages`` (:func:`from_spec`); ``top``: the spec's At, ``value``: its mapping."""
    keys = [key for key in ("xacro_args", "packages") if key in value]
    if not xacrosrc.is_xacro(path):
        if keys:
            raise top.child(value, keys[0]).error(f"{keys[0]!r} needs a .xacro file as 'urdf'")
        return xacrosrc.read_robot(path, data=data)
    if not xacrosrc.installed():
        raise top.child(value, "urdf").error(xacrosrc.NOT_INSTALLED)
    return xacrosrc.expand(path, *from_spec(top, value, folder), data)


def _pair(kind, check):
    """An argparse type for ``NAME=VALUE`` options, VALUE checked by ``check``."""
    def parse_pair(text):
        name, eq, value = text.partition("=")
        try:
            if not (name and eq):
                raise ValueError(f"expected NAME={kind}")
            return name, check(name, value)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(f"{text!r}: {exc}") from None
    return parse_pair


def add_options(parser):
    """``--xacro-arg NAME=VALUE`` and ``--package NAME=FOLDER`` (both repeatable)."""
    parser.add_argument("--xacro-arg", type=_pair("VALUE", arg_value), action="append",
                        default=[], metavar="NAME=VALUE", dest="xacro_args",
                        help="a .xacro file's argument $(arg NAME) (repeatable)")
    parser.add_argument("--package", type=_pair("FOLDER", package_folder), action="append",
                        default=[], metavar="NAME=FOLDER", dest="packages",
                        help="the folder of package NAME, for $(find NAME) and "
                             "package://NAME/ in a .xacro file (repeatable)")


def cli_options(args, path):
    """({argument: value}, {package: folder}) of the parsed options for the file ``path``;
    a SpecError for a name given twice or for options given with a plain URDF."""
    out = []
    for option, pairs in (("--xacro-arg", args.xacro_args), ("--package", args.packages)):
        if pairs and not xacrosrc.is_xacro(path):
            raise SpecError(f"{option} applies to .xacro files only", str(path))
        found = {}
        for name, value in pairs:
            if name in found:
                raise SpecError(f"{option} {name} is given twice", str(path))
            found[name] = value
        out.append(found)
    return tuple(out)
