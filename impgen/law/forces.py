"""The stiffness and damping forces F_K(e) and F_B(de) of the desired behaviour (eqs. 9–11)
as ``casadi.SX``, e = X0 ⊖ X and de = V0 − V in the task's coordinates (base frame), and
the commands c they read.

A matrix K or B (compile-time or run-time) gives K·e and B·de, as the linear laws always
did. A :class:`~impgen.description.Nonlinear` one is read by :mod:`impgen.expr`: a
potential P(e, c) gives F_K = ∂P/∂e (= −∂P/∂X: the spring pulls toward X0), a dissipation
D(de, c) gives F_B = ∂D/∂de, a force form gives F(e, c) or F(de, c) as written, and a
matrix of expressions of c gives K(c)·e or B(c)·de.
"""

import casadi as cs

from ..description import Nonlinear
from ..errors import SpecError
from .gains import gain

__all__ = ["ERROR", "Forces", "parse_all"]

ERROR = {"K": "e", "B": "de"}  # the variable of each force: task error, velocity error


class _At:
    """Where an expression is: ``error(message)`` is a SpecError at its spec line."""

    def __init__(self, file, expression):
        self.file, self.expression = file, expression

    def error(self, message):
        return SpecError(message, self.file, self.expression.line, self.expression.key)


def _scope(spec, key):
    """The names an expression of K or B may use: its error vector (m entries) and the
    commands; a matrix form, the commands only."""
    nonlinear = getattr(spec.impedance, key)
    vectors = {} if nonlinear.kind == "matrix" else {ERROR[key]: spec.m}
    return vectors, tuple(c.name for c in spec.commands)


def parse_all(spec):
    """{"K"/"B": [parsed expression, ...]} of the spec's nonlinear K and B (SpecError at
    the line of the first bad one)."""
    out = {}
    for key in ("K", "B"):
        nonlinear = getattr(spec.impedance, key)
        if isinstance(nonlinear, Nonlinear):
            from .. import expr  # only a nonlinear spec needs the expression language

            vectors, scalars = _scope(spec, key)
            out[key] = [expr.parse(e.text, _At(spec.file, e), vectors, scalars)
                        for e in nonlinear.exprs]
    return out


class Forces:
    """F_K and F_B of ``spec`` on the input symbols ``sym`` (with "c", the commands, when
    the spec declares any)."""

    def __init__(self, spec, sym):
        self.spec, self.sym = spec, sym
        self.parsed = parse_all(spec)
        used = {key: set().union(*(p.names for p in parsed))
                for key, parsed in self.parsed.items()}
        names = {c.name for c in spec.commands}
        self.commands = {key: bool(used.get(key, set()) & names) for key in ("K", "B")}

    def reads_commands(self, key):
        """True when force ``key`` ("K" or "B") depends on the commands c."""
        return self.commands[key]

    def force(self, key, error):
        """F_K(e) (``key`` "K") or F_B(de) ("B") for the m×1 SX ``error``, base frame."""
        if key not in self.parsed:
            return cs.mtimes(gain(self.spec, key, self.sym), error)
        from .. import expr

        m = self.spec.m
        kind = getattr(self.spec.impedance, key).kind
        values = {c.name: self.sym["c"][i] for i, c in enumerate(self.spec.commands)}
        parsed = self.parsed[key]
        if kind == "matrix":
            K = cs.SX(m, m)
            for k, p in enumerate(parsed):
                K[k // m, k % m] = expr.to_sx(p, values)
            return cs.mtimes(K, error)
        var = cs.SX.sym(ERROR[key], m)
        values[ERROR[key]] = var
        if kind == "force":
            f = cs.vertcat(*[expr.to_sx(p, values) for p in parsed])
        else:  # potential or dissipation: the gradient of the one expression
            f = cs.gradient(expr.to_sx(parsed[0], values), var)
        return cs.substitute(f, var, error)
