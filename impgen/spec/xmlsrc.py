"""Safe XML loading that remembers the line of each element (for URDF files).

Parser: the standard library's expat (``xml.parsers.expat``), driven directly. Every
refusal must name the file, the element and its line; expat reports the current line in
each start-element callback, so a 30-line tree builder records it on every element.
The URDF libraries on PyPI (urdf-parser-py, yourdfpy, urchin, urdfpy) all build on
ElementTree or lxml object models and drop source lines, and they would add dependencies
(lxml, trimesh, networkx) to load a handful of attributes; ElementTree's C parser does not
expose expat's line either. Nothing in the file is evaluated, and the parser refuses any
DTD entity declaration and never reads external entities, so entity expansion (billion
laughs, external files) cannot happen.
"""

import math
import re
import sys
from xml.parsers import expat

from ..errors import SpecError

__all__ = ["Element", "parse", "MAX_DEPTH"]

_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?\Z")
MAX_DEPTH = 32  # elements nested deeper are refused: a URDF needs 4 (robot/link/inertial/mass)


class Element:
    """An XML element: ``tag``, ``attrib`` (dict), 1-based ``line``, ``children``,
    ``parent`` (None for the root), and ``path``, an XPath naming it
    (``/robot/joint[@name="elbow"]/origin``), made on demand so that memory stays linear
    in the number of elements."""

    __slots__ = ("tag", "attrib", "line", "parent", "children", "file")

    def __init__(self, tag, attrib, line, parent, file):
        self.tag, self.attrib, self.line, self.parent, self.file = tag, attrib, line, parent, file
        self.children = []

    @property
    def path(self):
        steps, el = [], self
        while el is not None:
            name = el.attrib.get("name")
            steps.append(f'{el.tag}[@name="{name}"]' if name and el.tag in ("link", "joint")
                         else el.tag)
            el = el.parent
        return "/" + "/".join(reversed(steps))

    def error(self, message, attr=None):
        """A SpecError at this element (and attribute ``attr``)."""
        key = self.path + (f"/@{attr}" if attr else "")
        return SpecError(message, self.file, self.line, key)

    def child(self, tag, required=False):
        """The one child ``<tag>`` (None if absent and not ``required``); refuses two."""
        found = [c for c in self.children if c.tag == tag]
        if len(found) > 1:
            raise found[1].error(f"<{self.tag}> has more than one <{tag}>")
        if not found and required:
            raise self.error(f"<{self.tag}> needs a <{tag}> element")
        return found[0] if found else None

    def name(self, attr="name"):
        """The non-empty string attribute ``attr`` (refused if missing)."""
        value = self.attrib.get(attr)
        if not value:
            raise self.error(f"<{self.tag}> needs a non-empty {attr!r} attribute", attr)
        return value

    def numbers(self, attr, count, default=None, limit=None):
        """Attribute ``attr`` as ``count`` finite floats, none subnormal and, with
        ``limit``, none larger in magnitude; ``default`` if absent (or refused)."""
        text = self.attrib.get(attr)
        if text is None:
            if default is None:
                raise self.error(f"<{self.tag}> needs the attribute {attr!r}", attr)
            return tuple(default)
        parts = text.split()
        if len(parts) != count:
            raise self.error(f"{attr}=\"{text}\": expected {count} number"
                             f"{'s' if count > 1 else ''}, got {len(parts)}", attr)
        for part in parts:
            if not _NUMBER.match(part):
                raise self.error(f"{attr}=\"{text}\": malformed number {part!r}", attr)
        values = tuple(float(p) for p in parts)
        if not all(math.isfinite(v) for v in values):
            raise self.error(f"{attr}=\"{text}\": number out of range", attr)
        if limit is not None and any(abs(v) > limit for v in values):
            raise self.error(f"{attr}=\"{text}\": magnitude must be at most {limit:g} "
                             "(docs/spec.md, Ranges)", attr)
        if any(v != 0.0 and abs(v) < sys.float_info.min for v in values):
            raise self.error(f"{attr}=\"{text}\": subnormal number (nonzero, below "
                             f"{sys.float_info.min:.3g} in magnitude): write 0", attr)
        return values

    def number(self, attr, default=None, lo=None, limit=None):
        value = self.numbers(attr, 1, None if default is None else (default,), limit)[0]
        if lo is not None and value < lo:
            raise self.error(f"{attr}=\"{self.attrib[attr]}\": must be >= {lo:g}", attr)
        return value


def parse(data, file):
    """The root :class:`Element` of the XML ``data`` (bytes) read from ``file``."""
    parser = expat.ParserCreate()
    parser.SetParamEntityParsing(expat.XML_PARAM_ENTITY_PARSING_NEVER)
    stack, roots = [], []

    def start(tag, attrib):
        line = parser.CurrentLineNumber
        if len(stack) >= MAX_DEPTH:
            raise SpecError(f"<{tag}> is nested {len(stack) + 1} elements deep; a URDF needs "
                            f"a few levels and at most {MAX_DEPTH} are read", file, line, None)
        parent = stack[-1] if stack else None
        el = Element(tag, attrib, line, parent, file)
        (parent.children if parent else roots).append(el)
        stack.append(el)

    def refuse_entity(name, *_):
        raise SpecError(f"entity declarations are not allowed in a URDF (entity {name!r})",
                        file, parser.CurrentLineNumber, "DOCTYPE")

    def refuse_external(*_):
        raise SpecError("external entities are not allowed in a URDF", file,
                        parser.CurrentLineNumber, "DOCTYPE")

    parser.StartElementHandler = start
    parser.EndElementHandler = lambda tag: stack.pop()
    parser.EntityDeclHandler = refuse_entity
    parser.ExternalEntityRefHandler = refuse_external
    try:
        parser.Parse(data, True)
    except expat.ExpatError as exc:
        raise SpecError(f"malformed XML: {expat.ErrorString(exc.code)}", file,
                        exc.lineno, None) from None
    return roots[0]

