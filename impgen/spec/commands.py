"""The values of a spec's command set {c} (eqs. 9-11): the C input ``c`` from names and
numbers, checked against the declared ranges, for the tools that call the laws
(``impgen simulate``, ``impgen analyze``)."""

import math

import numpy as np

from ..errors import ImpgenError

__all__ = ["command_vector", "parse_command", "outside"]


def _range(command):
    low = "-inf" if command.low is None else f"{command.low:g}"
    high = "inf" if command.high is None else f"{command.high:g}"
    return f"[{low}, {high}]"


def outside(command, value):
    """The message for a ``value`` of ``command`` that is not finite or outside its declared
    range, else None."""
    if not math.isfinite(value) or (command.low is not None and value < command.low) or (
            command.high is not None and value > command.high):
        return f"command {command.name} = {value:g} is outside its range {_range(command)}"
    return None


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
        if outside(c, v):
            raise ImpgenError(outside(c, v))
        out.append(v)
    return np.array(out, dtype=float)


def parse_command(text):
    """``NAME=VALUE`` of a command line as (name, float); ValueError if malformed."""
    name, _, value = text.partition("=")
    if not name.strip() or not value.strip():
        raise ValueError(text)
    return name.strip(), float(value)
