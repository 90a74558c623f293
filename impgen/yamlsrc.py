"""Safe YAML loading that remembers where each key and item came from.

Mappings load as :class:`Map` (a dict with ``line`` and ``lines[key]``), sequences as
:class:`Seq` (a list with ``line`` and ``lines[i]``). Lines are 1-based. Only the safe
YAML subset is accepted (``yaml.SafeLoader``); duplicate keys are errors.
"""

import yaml

from .errors import SpecError

__all__ = ["Map", "Seq", "load_yaml"]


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
