"""Safe YAML loading that remembers where each key and item came from, and typed reading of
the values with errors at their place.

Mappings load as :class:`Map` (a dict with ``line`` and ``lines[key]``), sequences as
:class:`Seq` (a list with ``line`` and ``lines[i]``). Lines are 1-based. Only the safe
YAML subset is accepted (``yaml.SafeLoader``); duplicate keys are errors. An :class:`At`
names one value (file, line, dotted key) and reads it as a mapping, number, vector, matrix,
string or boolean, or refuses it with a :class:`~impgen.errors.SpecError` there.
"""

import difflib
import re
import sys

import numpy as np
import yaml

from ..errors import SpecError

__all__ = ["Map", "Seq", "load_yaml", "At"]


class Map(dict):
    """A YAML mapping: a dict whose keys remember their source line."""

    line = None
    lines = None

    def line_of(self, key):
        return (self.lines or {}).get(key, self.line)


class Seq(list):
    """A YAML sequence: a list whose items remember their source line."""

    line = None
    lines = None

    def line_of(self, index):
        lines = self.lines or []
        return lines[index] if 0 <= index < len(lines) else self.line


class _Loader(yaml.SafeLoader):
    """SafeLoader that builds Map/Seq with line numbers and refuses duplicate keys."""

    def __init__(self, stream, filename):
        super().__init__(stream)
        self.filename = filename


def _construct_map(loader, node):
    out = Map()
    out.line, out.lines = node.start_mark.line + 1, {}
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=True)
        line = key_node.start_mark.line + 1
        try:
            hash(key)
        except TypeError:
            raise SpecError("mapping keys must be scalars", loader.filename, line) from None
        if key in out:
            raise SpecError(f"duplicate key {key!r}", loader.filename, line, str(key))
        out[key] = loader.construct_object(value_node, deep=True)
        out.lines[key] = line
    return out


def _construct_seq(loader, node):
    out = Seq(loader.construct_object(child, deep=True) for child in node.value)
    out.line = node.start_mark.line + 1
    out.lines = [child.start_mark.line + 1 for child in node.value]
    return out


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_map)
_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_SEQUENCE_TAG, _construct_seq)


def load_yaml(text, filename):
    """Parse YAML ``text`` (from ``filename``, for messages) into Map/Seq/scalars.

    Every failure is a SpecError with a line: characters YAML refuses (control characters,
    NUL), nesting too deep for the recursive composer, malformed YAML.
    """
    loader = None
    try:
        loader = _Loader(text, filename)  # the reader checks every character here
        return loader.get_single_data()
    except yaml.reader.ReaderError as exc:  # not a MarkedYAMLError: it has an offset only
        line = None
        if isinstance(text, str) and 0 <= exc.position <= len(text):
            line = text.count("\n", 0, exc.position) + 1
        what = (f"character U+{exc.character:04X}" if isinstance(exc.character, int)
                else f"byte {exc.character!r}")
        raise SpecError(f"invalid YAML: {what} is not allowed in YAML text (nor any control "
                        "character other than tab and newline, NUL, U+FFFE, U+FFFF)",
                        filename, line) from None
    except RecursionError:  # the composer recurses once per nesting level
        raise SpecError("invalid YAML: nested too deeply (a spec needs a few levels)",
                        filename, loader.line + 1 if loader else None) from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark is not None else None
        raise SpecError(f"invalid YAML: {exc.problem or exc.context}", filename, line) from None
    except yaml.YAMLError as exc:
        raise SpecError(f"invalid YAML: {exc}", filename) from None
    finally:
        if loader is not None:
            loader.dispose()


class At:
    """Where a value sits: file, the container that holds it, its key and dotted path."""

    def __init__(self, file, container, key, path):
        self.file, self.container, self.key, self.path = file, container, key, path

    @classmethod
    def root(cls, doc, file, name):
        """The whole document ``doc`` (line 1), under the key ``name`` with an empty path."""
        holder = Map({name: doc})
        holder.line, holder.lines = 1, {name: 1}
        return cls(file, holder, name, "")

    @property
    def line(self):
        c = self.container
        return c.line_of(self.key) if isinstance(c, (Map, Seq)) else None

    def error(self, message):
        return SpecError(message, self.file, self.line, self.path)

    def child(self, container, key):
        path = f"{self.path}[{key}]" if isinstance(key, int) else (
            f"{self.path}.{key}" if self.path else str(key))
        return At(self.file, container, key, path)

    def value(self):
        return self.container[self.key]

    def kind(self):
        """What the value here is, for messages: "a list", "a mapping", "float 1.5", ..."""
        return _kind(self.value())

    def mapping(self, allowed, required=()):
        """The mapping here, after refusing unknown and missing keys."""
        value = self.value()
        if not isinstance(value, Map):
            raise self.error(f"expected a mapping, got {_kind(value)}")
        for key in value:
            if key not in allowed:
                hint = _closest(str(key), allowed)
                raise self.child(value, key).error(
                    f"unknown key {key!r}" + (f" (did you mean {hint!r}?)" if hint else "")
                    + f"; allowed: {', '.join(sorted(allowed))}")
        for key in required:
            if key not in value:
                raise self.error(f"missing required key {key!r}")
        return value

    def number(self, lo=None, hi=None, lo_open=False, limit=None):
        """The finite number here, within [lo, hi] and, with ``limit``, |value| <= limit.

        Subnormal numbers (nonzero, below 2.2e-308 in magnitude) are refused: nothing in an
        arm is that small, and they only make later arithmetic lose all precision or overflow.
        """
        value = self.value()
        if isinstance(value, str) and _YAML11_FLOAT.match(value):
            raise self.error(f"expected a number, got string {value!r}: YAML 1.1 reads it as "
                             f"text (a float needs a '.' and a signed exponent); write "
                             f"{_yaml11(value)}")
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.error(f"expected a number, got {_kind(value)}")
        try:
            value = float(value)
        except OverflowError:
            raise self.error(f"integer too large for a double ({len(str(abs(value)))} "
                             "digits)") from None
        if not np.isfinite(value):
            raise self.error(f"expected a finite number, got {value}")
        if limit is not None and abs(value) > limit:
            raise self.error(f"magnitude must be at most {limit:g}, got {value:g}")
        if value != 0.0 and abs(value) < sys.float_info.min:
            raise self.error(f"{value:g} is subnormal (nonzero, below {sys.float_info.min:.3g} "
                             "in magnitude): write 0")
        if lo is not None and (value < lo or (lo_open and value == lo)):
            raise self.error(f"must be {'>' if lo_open else '>='} {lo:g}, got {value:g}")
        if hi is not None and value > hi:
            raise self.error(f"must be <= {hi:g}, got {value:g}")
        return value

    def vector(self, size, limit=None):
        """The list of ``size`` numbers here (each as :meth:`number` with ``limit``)."""
        value = self.value()
        if not isinstance(value, Seq) or len(value) != size:
            raise self.error(f"expected a list of {size} numbers, got {_kind(value)}")
        return tuple(self.child(value, i).number(limit=limit) for i in range(size))

    def matrix(self, rows, cols, limit=None):
        """The rows×cols matrix (a list of rows) here, as an array."""
        value = self.value()
        if not isinstance(value, Seq) or len(value) != rows:
            raise self.error(f"expected a {rows}×{cols} matrix (a list of {rows} rows)")
        return np.array([self.child(value, i).vector(cols, limit) for i in range(rows)])

    def string(self, choices=None):
        """The string here, one of ``choices`` if given."""
        value = self.value()
        if not isinstance(value, str):
            raise self.error(f"expected a string, got {_kind(value)}")
        if choices is not None and value not in choices:
            raise self.error(f"must be one of {', '.join(choices)}; got {value!r}")
        return value

    def boolean(self):
        value = self.value()
        if not isinstance(value, bool):
            raise self.error(f"expected true or false, got {_kind(value)}")
        return value


def _closest(word, options):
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
