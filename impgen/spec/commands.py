"""The values of a spec's command set {c} (eqs. 9-11): the C input ``c`` from names and
numbers, checked against the declared ranges, for the tools that call the laws
(``impgen simulate``, ``impgen analyze``)."""

import math

import numpy as np

from ..errors import ImpgenError

__all__ = ["command_vector", "parse_command"]


def _range(command):
    low = "-inf" if command.low is None else f"{command.low:g}"
    high = "inf" if command.high is None else f"{command.high:g}"
    return f"[{low}, {high}]"


def command_vector(spec, commands=None):
    """The C input c (k,): each declared command's value from ``commands`` (name -> number),
    else its default; an undeclared name, a non-finite value or one outside the declared
    range is an :class:`ImpgenError` of one line."""
    commands = dict(commands or {})
    declared = {c.name: c for c in spec.commands}
    for name in commands:
        if name not in declared:
            raise ImpgenError(f"{spec.name} declares no command {name!r} (commands: "
                              f"{', '.join(declared) or 'none'})")
    out = []
    for c in spec.commands:
        try:
            v = float(commands.get(c.name, c.default))
        except (TypeError, ValueError):
            raise ImpgenError(f"command {c.name} must be a number, not "
                              f"{commands[c.name]!r}") from None
        if not math.isfinite(v) or (c.low is not None and v < c.low) or (
                c.high is not None and v > c.high):
            raise ImpgenError(f"command {c.name} = {v:g} is outside its range {_range(c)}")
        out.append(v)
    return np.array(out, dtype=float)


def parse_command(text):
    """``NAME=VALUE`` of a command line as (name, float); ValueError if malformed."""
    name, _, value = text.partition("=")
    if not name.strip() or not value.strip():
        raise ValueError(text)
    return name.strip(), float(value)
