"""The stiffness and damping forces F_K(e) and F_B(de) of the desired behaviour (eqs. 9–11)
as ``casadi.SX``, e = X0 ⊖ X and de = V0 − V in the task's coordinates (base frame), and
the commands c they read.

A matrix K or B (compile-time or run-time) gives K·e and B·de, as the linear laws always
did. A :class:`~impgen.spec.description.Nonlinear` one, parsed when the spec was read: a
potential P(e, c) gives F_K = ∂P/∂e (= −∂P/∂X: the spring pulls toward X0), a dissipation
D(de, c) gives F_B = ∂D/∂de, a force form gives F(e, c) or F(de, c) as written, and a
matrix of expressions of c gives K(c)·e or B(c)·de.
"""

import casadi as cs

from ..spec.description import ERROR, Nonlinear
from .gains import gain

__all__ = ["Forces"]


class Forces:
    """F_K and F_B of ``spec`` on the input symbols ``sym`` (with "c", the commands, when
    the spec declares any), from the expressions the spec was read with (``parsed``)."""

    def __init__(self, spec, sym):
        self.spec, self.sym = spec, sym
        self.parsed = {key: getattr(spec.impedance, key).parsed for key in ("K", "B")
                       if isinstance(getattr(spec.impedance, key), Nonlinear)}
        used = {key: set().union(*(p.names for p in parsed))
                for key, parsed in self.parsed.items()}
        names = {c.name for c in spec.commands}
        self.commands = {key: bool(used.get(key, set()) & names) for key in ("K", "B")}

    def reads_commands(self, key):
        """True when force ``key`` ("K" or "B") depends on the commands c."""
        return self.commands[key]

    def matrix(self, key, c):
        """The m×m matrix K or B (``key``) at the commands ``c`` (k×1 SX): K(c) for a matrix
        of commands, the spec's numbers (DM) otherwise; None for a run-time one or a
        potential, dissipation or force form."""
        gain = getattr(self.spec.impedance, key)
        if key in self.spec.impedance.runtime:
            return None
        if not isinstance(gain, Nonlinear):
            return cs.DM(gain)
        if gain.kind != "matrix":
            return None
        from ..spec import expr

        m = self.spec.m
        values = {cmd.name: c[i] for i, cmd in enumerate(self.spec.commands)}
        A = cs.SX(m, m)
        for k, p in enumerate(self.parsed[key]):
            A[k // m, k % m] = expr.to_sx(p, values)
        return A

    def potential(self, error, c, K=None):
        """P(e; c) (SX scalar, J), the spring's stored energy, whose gradient is F_K: the
        spec's potential, or ½·eᵀ·K·e for a matrix K (``K`` the m×m SX of a run-time K;
        the spec's K, or K(c) for a matrix of commands, otherwise), at the m×1 SX
        ``error`` and the commands ``c`` (k×1 SX). A force form has none: ValueError."""
        gain = self.spec.impedance.K
        if isinstance(gain, Nonlinear) and gain.kind == "potential":
            from ..spec import expr

            values = {cmd.name: c[i] for i, cmd in enumerate(self.spec.commands)}
            return expr.to_sx(self.parsed["K"][0], dict(values, e=error))
        K = K if K is not None else self.matrix("K", c)
        if K is None:
            raise ValueError("a force-form K has no potential")
        return 0.5 * cs.dot(error, cs.mtimes(K, error))

    def force(self, key, error):
        """F_K(e) (``key`` "K") or F_B(de) ("B") for the m×1 SX ``error``, base frame."""
        if key not in self.parsed:
            return cs.mtimes(gain(self.spec, key, self.sym), error)
        from ..spec import expr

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
