"""What ``help()`` and ``inspect.signature`` show for a loaded function, and ``repr`` for a
controller, all read from the manifest (``<name>.json``): each argument's shape, unit,
frame and meaning, the statuses the function returns."""

import inspect
import textwrap

from ..contracts import REGISTRY

__all__ = ["docstring", "signature", "controller_repr"]

_WIDTH = 88


def _shape(arg):
    """``(6,)`` or ``(6, 6)``: the argument's shape as numpy writes it."""
    dims = [int(d) for d in arg["shape"]]
    return f"({dims[0]},)" if len(dims) == 1 else f"({', '.join(map(str, dims))})"


def _kind(arg, dtype):
    return f"{_shape(arg)} {dtype}, {arg['unit']}"


def _entries(args, dtype):
    lines = []
    for arg in args:
        lines.append(f"{arg['name']} : {_kind(arg, dtype)}")
        lines += textwrap.wrap(arg["doc"], _WIDTH, initial_indent="    ",
                               subsequent_indent="    ")
    return lines


def docstring(entry, arm, precision):
    """The numpydoc docstring of manifest function ``entry`` of arm ``arm`` built in
    ``precision`` (a :class:`~impgen.contracts.Precision`)."""
    dtype = precision.dtype
    known = REGISTRY.get(entry["law"])
    title = f"{entry['name']}: {entry['equation']}"
    if known is not None:
        title += f", {known.title}"
    outs = ", ".join(a["name"] for a in entry["outputs"])
    lines = [title + ".", "",
             *textwrap.wrap(f"The generated C function {entry['name']} of arm {arm!r} "
                            f"({precision} precision), through ctypes.", _WIDTH),
             "", "Parameters", "----------", *_entries(entry["inputs"], dtype),
             "", "Returns", "-------", *_entries(entry["outputs"], dtype),
             "", "Raises", "------", "impgen.StatusError",
             *textwrap.wrap(f"on a non-zero status, with the outputs the C returned in its "
                            f"``outputs``. ``.call(...)`` returns ({outs}, status) instead and "
                            "never raises on a status; " + (
                                "the state is read and written in place (the manifest's "
                                "state.fields)." if entry["law"] == "step" else
                                "the state it returns is the stateful step's."
                                if entry["law"] == "step_init" else
                                "``.batch(...)`` evaluates N states in one call (each input "
                                "(N, ...))."), _WIDTH,
                            initial_indent="    ", subsequent_indent="    "),
             "", "Statuses", "--------"]
    for code, status in sorted(entry["status_codes"].items(), key=lambda kv: int(kv[0])):
        lines += textwrap.wrap(f"{code} {status['name']}: {status['meaning']}", _WIDTH,
                               subsequent_indent="    ")
    return "\n".join(lines)


def signature(entry, precision):
    """``(q: '(6,) float64, rad', ...) -> 'tau (6,) float64, N*m'`` of manifest function
    ``entry``: its inputs in the C argument order, each annotated with shape and unit."""
    dtype = precision.dtype
    params = [inspect.Parameter(a["name"], inspect.Parameter.POSITIONAL_OR_KEYWORD,
                                annotation=_kind(a, dtype)) for a in entry["inputs"]]
    outs = [f"{a['name']} {_kind(a, dtype)}" for a in entry["outputs"]]
    ret = outs[0] if len(outs) == 1 else f"({'; '.join(outs)})"
    return inspect.Signature(params, return_annotation=ret)


def controller_repr(manifest, precision, folder):
    """``<impgen.Controller 'ur5': 6 joints, task pose, double precision; functions ...>``."""
    laws = ", ".join(f["law"] for f in manifest["functions"])
    return (f"<impgen.Controller {manifest['name']!r}: {manifest['n']} joints, task "
            f"{manifest['task']}, {precision} precision; functions {laws}; from {folder}>")
