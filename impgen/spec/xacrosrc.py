"""xacro in: a ``.xacro`` robot description expanded to the URDF element tree that
:mod:`impgen.spec.urdf` reads, every element keeping the file and line it was written at.

The expansion is the ``xacro`` package's own (PyPI ``xacro``, the run-time extra
``impgen[xacro]``): macros, properties, ``${...}`` expressions, ``xacro:if``, includes. What
impgen changes around it (docs/urdf.md, "xacro"):

* ``$(arg NAME)`` takes the arguments given (``--xacro-arg``, the spec's ``xacro_args``),
  else the file's ``<xacro:arg default>``; an argument neither gives is refused;
* ``$(find PKG)`` and ``package://PKG/...`` in an include take the folders given
  (``--package``, ``packages:``): there is no ROS package index; a package not given is
  refused;
* ``$(env ...)`` and ``$(optenv ...)`` are refused, so that the same files and arguments
  always expand to the same URDF;
* every file is read as a URDF is (regular, at most 16 MiB, no DTD entities, nesting
  bounded), and each element carries its (file, line) through macro expansion as minidom
  user data, so errors in the expanded URDF name the xacro line that wrote the element;
* a xacro error is a SpecError at the element xacro was processing (found in the frames of
  the traceback), and xacro's warnings are SpecWarnings there.

xacro evaluates the ``${...}`` Python expressions of the files themselves (with no
builtins and no ``__`` names, as the file's author meant): a xacro file is code, like a
build script. Nothing impgen is given is run as code: :mod:`impgen.spec.xacroopts` checks
the arguments and package folders before they reach xacro. The xacro module keeps global
state, so one expansion runs at a time (a lock), and what it changes in other modules is
undone after each (PyYAML's SafeLoader tags; importing xacro also replaces minidom's
``Element.writexml``, which impgen does not use).
"""

import contextlib
import sys
import threading
import warnings
from xml.dom import minidom

import yaml

from ..errors import SpecError, SpecWarning
from .sources import read_input, read_source
from .xmlsrc import MAX_DEPTH, Element, parse

__all__ = ["NOT_INSTALLED", "installed", "is_xacro", "read_robot", "expand"]

_KEY = "impgen.source"  # minidom user data of each element: (file, line)
_LOCK = threading.Lock()
NOT_INSTALLED = ("reading a .xacro file needs the xacro package: install 'impgen[xacro]' "
                 "(pip install 'impgen[xacro]')")


def is_xacro(path):
    """True if ``path`` names a xacro file (``.xacro``, such as ``arm.urdf.xacro``)."""
    return str(path).endswith(".xacro")


def installed():
    """True if the xacro package can be imported."""
    try:
        import xacro  # noqa: F401
    except ImportError:
        return False
    return True


def read_robot(path, xacro_args=None, packages=None, data=None):
    """(root :class:`~impgen.spec.xmlsrc.Element`, the bytes a spec's hash covers) of the
    URDF or, for a ``.xacro`` path, the expanded xacro at ``path``; ``data``: its bytes if
    already read. For xacro see :func:`expand`."""
    xacro = is_xacro(path)
    data = read_input(path, "xacro file" if xacro else "URDF") if data is None else data
    if not xacro:
        return parse(data, str(path)), data
    return expand(path, xacro_args or {}, packages or {}, data)


def expand(path, xacro_args, packages, data=None):
    """The xacro file at ``path`` expanded: (root Element, the bytes of every file read,
    in the order read).

    ``xacro_args`` {name: value str}, ``packages`` {name: absolute folder}, both checked by
    :mod:`impgen.spec.xacroopts`. Every failure is a SpecError at the xacro file and line
    where it can be known, the package missing included.
    """
    try:
        import xacro
        import xacro.substitution_args  # noqa: F401  (patched below)
    except ImportError:
        raise SpecError(NOT_INSTALLED, str(path)) from None
    run = _Expansion(xacro, str(path), data, xacro_args, packages)
    with _LOCK, run.patched():
        xacro.init_stacks(run.top)
        del xacro.all_includes[:]
        try:
            doc = xacro.parse(None, run.top)
            xacro.process_doc(doc, mappings=_Args(xacro_args), verbosity=0)
        except (SpecError, MemoryError):
            raise
        except Exception as exc:  # noqa: BLE001: every xacro failure, as one SpecError
            raise run.error(exc) from None
        others = [f for f in dict.fromkeys(xacro.all_includes) if f not in run.read]
    hashed = b"".join(run.read.values())
    for file in others:  # YAML files of xacro.load_yaml
        with contextlib.suppress(OSError, ValueError):
            hashed += read_source(file)
    return _tree(doc.documentElement, f"{run.top} (expanded by xacro)"), hashed


class _Refusal(Exception):
    """What impgen refuses during an expansion (its message is the error's)."""


class _Unreadable(_Refusal, OSError):
    """A file that cannot be read (an OSError, so that xacro skips an optional include)."""


class _Args(dict):
    """xacro's argument table: a missing argument is refused with the way to give it."""

    def __missing__(self, name):
        raise _Refusal(f"argument {name!r} is not given and the file declares no default: "
                       f"--xacro-arg {name}=VALUE (in a spec: xacro_args: {{{name}: VALUE}})")


class _Keep:
    """minidom user-data handler: a cloned element (a macro body) keeps its source."""

    def handle(self, operation, key, data, src, dst):
        if dst is not None:
            dst.setUserData(key, data, self)


_KEEP = _Keep()


class _Expansion:
    """One expansion: the files read ({name: bytes}), the arguments and packages, and the
    replacements of xacro's functions that read files, find packages and warn."""

    def __init__(self, xacro, top, data, xacro_args, packages):
        self.xacro, self.top, self.data = xacro, top, data
        self.args, self.packages, self.read, self.properties = xacro_args, packages, {}, {}
        self.original = {}  # xacro's own functions, while they are replaced

    @contextlib.contextmanager
    def patched(self):
        """xacro with the replacements below (and its global state restored after)."""
        x, subst = self.xacro, self.xacro.substitution_args
        new = [(x, "parse", self.parse), (x, "abs_filename_spec", self.abs_filename),
               (x, "grab_property", self.grab_property), (x, "warning", self.warning),
               (x, "print_location", lambda: None), (subst, "_eval_find", self.find),
               (subst, "_eval_env", _no_env), (subst, "_eval_optenv", _no_env)]
        self.original = {name: getattr(obj, name) for obj, name, _ in new}
        table, verbosity = dict(subst._eval_dict), x.verbosity
        # xacro.load_yaml adds tags to PyYAML's global SafeLoader whose constructors
        # evaluate the scalar as an expression: take them out again after the expansion
        constructors = yaml.SafeLoader.__dict__.get("yaml_constructors")
        constructors = None if constructors is None else dict(constructors)
        try:
            for obj, name, function in new:
                setattr(obj, name, function)
            subst._eval_dict.update(find=self.find, env=_no_env, optenv=_no_env)
            yield
        finally:
            for obj, name, _ in new:
                setattr(obj, name, self.original[name])
            subst._eval_dict.clear()
            subst._eval_dict.update(table)
            x.verbosity = verbosity
            x.substitution_args_context["arg"] = {}
            if constructors is not None:
                yaml.SafeLoader.yaml_constructors = constructors
            elif "yaml_constructors" in yaml.SafeLoader.__dict__:
                del yaml.SafeLoader.yaml_constructors

    def parse(self, inp, filename=None):
        """xacro.parse: a file read as a URDF is, its elements given their lines."""
        if inp is not None:
            return self.original["parse"](inp, filename)
        data = self.data if filename == self.top and self.data is not None else None
        if data is None:
            try:
                data = read_source(filename)
            except (OSError, ValueError) as exc:
                self.xacro.filestack.pop()  # as xacro.parse does (optional includes go on)
                reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else exc
                raise self.xacro.XacroException(
                    exc=_Unreadable(f"cannot read {filename}: {reason}")) from None
        root = parse(data, filename)  # malformed XML, entities, depth: SpecError at the line
        doc = minidom.parseString(data)
        todo = [(doc.documentElement, root)]
        while todo:
            node, el = todo.pop()
            node.setUserData(_KEY, (filename, el.line), _KEEP)
            todo.extend(zip(_elements(node), el.children))
        self.read[filename] = data
        return doc

    def grab_property(self, elt, table):
        """xacro.grab_property, remembering where each property is defined."""
        if elt.getUserData(_KEY):
            self.properties[elt.getAttribute("name")] = elt.getUserData(_KEY)
        return self.original["grab_property"](elt, table)

    def find(self, name):
        """``$(find name)``: the folder given for package ``name``."""
        if name not in self.packages:
            raise _Refusal(f"package {name!r} is not given: --package {name}=FOLDER (in a "
                           f"spec: packages: {{{name}: FOLDER}})")
        return self.packages[name]

    def abs_filename(self, spec):
        """xacro.abs_filename_spec, with ``package://name/path`` in the package's folder."""
        if spec.startswith("package://"):
            name, _, rest = spec[len("package://"):].partition("/")
            return f"{self.find(name)}/{rest}"
        return self.original["abs_filename_spec"](spec)

    def warning(self, *args, **_):
        """xacro.warning: a SpecWarning at the element being processed."""
        frames, frame = [], sys._getframe(1)
        while frame is not None:
            frames.append(frame)
            frame = frame.f_back
        file, line = _where(reversed(frames), self.properties) or (self.top, None)
        warnings.warn_explicit("xacro: " + " ".join(" ".join(map(str, args)).split()),
                               SpecWarning, file, line or 0)

    def error(self, exc):
        """The SpecError for ``exc``, raised by xacro or by a replacement above."""
        chain = [exc]  # exc and the exceptions it wraps, outermost first
        while True:
            last = chain[-1]
            inner = getattr(last, "exc", None) or last.__cause__ or last.__context__
            if not isinstance(inner, BaseException) or any(inner is e for e in chain):
                break
            chain.append(inner)
        cause = next((e for e in chain if isinstance(e, (_Refusal, SpecError))), None)
        if isinstance(cause, SpecError):
            return cause
        frames = []  # down to the deepest raise: each wrapped exception was caught deeper
        for e in chain:
            tb = e.__traceback__
            while tb is not None:
                frames.append(tb.tb_frame)
                tb = tb.tb_next
        file, line = _where(frames, self.properties) or (self.top, None)
        if cause is not None:
            message = str(cause)
        elif any(isinstance(e, RecursionError) for e in chain):
            message = "macros nested too deeply (does a macro call itself without end?)"
        else:
            message = " ".join((str(exc) or type(exc).__name__).split())
        return SpecError(f"xacro: {message}", file, line)


def _no_env(name="", *_, **__):
    raise _Refusal(f"$(env {name}) and $(optenv {name}) are refused: the URDF would depend "
                   "on the environment; pass the value as an argument ($(arg ...), "
                   "--xacro-arg, xacro_args:)")


def _elements(node):
    return [c for c in node.childNodes if c.nodeType == c.ELEMENT_NODE]


def _where(frames, properties):
    """(file, line) of the innermost element that xacro's code in ``frames`` (outermost
    first) was processing: its local ``node`` or ``elt`` (a text node: its element), or of
    the ``<xacro:property>`` whose value it was evaluating (``properties``: {name: (file,
    line)})."""
    found = None
    for frame in frames:
        if not frame.f_globals.get("__name__", "").startswith("xacro"):
            continue
        if frame.f_code.co_name == "_resolve_" and frame.f_locals.get("key") in properties:
            found = properties[frame.f_locals["key"]]
            continue
        for local in ("node", "elt"):
            node = frame.f_locals.get(local)
            if isinstance(node, minidom.Text):
                node = node.parentNode
            if isinstance(node, minidom.Element) and node.getUserData(_KEY):
                found = node.getUserData(_KEY)
                break
    return found


def _tree(top, fallback):
    """The expanded minidom element ``top`` as an Element tree with the source lines
    (``fallback``, no line, for an element that has none)."""
    roots, todo = [], [(top, None, 1)]
    while todo:
        node, parent, depth = todo.pop()
        file, line = node.getUserData(_KEY) or (fallback, None)
        if depth > MAX_DEPTH:
            raise SpecError(f"<{node.tagName}> is nested {depth} elements deep after "
                            f"expansion; at most {MAX_DEPTH} are read", file, line)
        el = Element(node.tagName, dict(node.attributes.items()), line, parent, file)
        (parent.children if parent else roots).append(el)
        todo.extend((child, el, depth + 1) for child in reversed(_elements(node)))
    return roots[0]
