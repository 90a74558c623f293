"""The stiffness and damping forces F_K(e) and F_B(de) of the desired behaviour (eqs. 9–11)
as ``casadi.SX``, e = X0 ⊖ X and de = V0 − V in the task's coordinates (base frame), and
the commands c they read.

A matrix K or B (compile-time or run-time) gives K·e and B·de, as the linear laws always
did. A :class:`~impgen.spec.description.Nonlinear` one is read by :mod:`impgen.spec.expr`: a
potential P(e, c) gives F_K = ∂P/∂e (= −∂P/∂X: the spring pulls toward X0), a dissipation
D(de, c) gives F_B = ∂D/∂de, a force form gives F(e, c) or F(de, c) as written, and a
matrix of expressions of c gives K(c)·e or B(c)·de.
"""

import casadi as cs

from ..spec import sampling
from ..spec.description import Nonlinear
from ..errors import SpecError
from .gains import gain

__all__ = ["ERROR", "Forces", "parse_all", "check"]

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
            from ..spec import expr  # only a nonlinear spec needs the expression language

            vectors, scalars = _scope(spec, key)
            scope = expr.Scope(vectors, scalars)
            out[key] = [expr.parse(e.text, _At(spec.file, e), scope) for e in nonlinear.exprs]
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


def _at(spec, values):
    return ", ".join(f"{c.name} = {v:g}" for c, v in zip(spec.commands, values)) or "no commands"


def check(spec):
    """Refuse a nonlinear K or B that is not a spring or a damper where it matters
    (docs/spec.md, "Nonlinear impedance"): at e = 0 (de = 0) the potential's Hessian is
    positive definite at the default commands and semidefinite across their ranges (the
    dissipation's semidefinite), a force is zero with a Jacobian whose symmetric part is
    definite (K) or semidefinite (B), a matrix of commands is symmetric and definite (K) or
    semidefinite (B). A force whose Jacobian is not symmetric near 0 is no potential's
    gradient: a SpecWarning (it can pump energy into a contact). SpecError otherwise, at
    the expression's line."""
    import warnings

    import numpy as np

    from ..errors import SpecWarning

    m = spec.m
    c = cs.SX.sym("c", len(spec.commands))
    forces = Forces(spec, {"c": c})  # parses the expressions: SpecError at a bad one
    for key in forces.parsed:
        nonlinear = getattr(spec.impedance, key)
        first = nonlinear.exprs[0]
        where = _At(spec.file, first)
        err = cs.SX.sym(ERROR[key], m)
        f = forces.force(key, err)
        jac = cs.jacobian(f, err)
        fn = cs.Function("f", [err, c], [f, jac])
        strict = key == "K"
        what = {"potential": "the potential's Hessian", "dissipation": "the dissipation's "
                "Hessian", "force": "the force's Jacobian", "matrix": key}[nonlinear.kind]
        rng, warned = np.random.default_rng(1), False
        for i, values in enumerate(sampling.command_samples(spec)):
            f0, j0 = (np.array(v, dtype=float) for v in fn(np.zeros(m), values))
            f0 = f0.ravel()
            if not (np.all(np.isfinite(f0)) and np.all(np.isfinite(j0))):
                raise where.error(f"{key} is not finite at {ERROR[key]} = 0 ({_at(spec, values)})")
            scale = max(np.abs(j0).max(), 1e-300)
            if nonlinear.kind == "force" and np.abs(f0).max() > 1e-9 * scale:
                raise where.error(f"the {key} force at {ERROR[key]} = 0 must be 0, got "
                                  f"{', '.join(f'{v:.6g}' for v in f0)} ({_at(spec, values)})")
            sym_part = 0.5 * (j0 + j0.T)
            eig = np.linalg.eigvalsh(sym_part)
            definite = strict and i == 0
            if (definite and eig.min() <= 1e-12 * scale) or eig.min() < -1e-12 * scale:
                need = "positive definite" if definite else "positive semidefinite"
                raise where.error(f"{what} at {ERROR[key]} = 0 must be {need} "
                                  f"({_at(spec, values)}: eigenvalues "
                                  f"{', '.join(f'{v:.6g}' for v in eig)})")
            if nonlinear.kind == "force" and not warned:
                for e in rng.uniform(-0.1, 0.1, (4, m)):
                    j = np.array(fn(e, values)[1], dtype=float)
                    if np.abs(j - j.T).max() > 1e-6 * max(np.abs(j).max(), 1e-300):
                        warnings.warn_explicit(
                            f"the {key} force is not the gradient of a potential (its Jacobian "
                            f"is not symmetric at {ERROR[key]} = "
                            f"({', '.join(f'{v:.3g}' for v in e)})): a non-conservative "
                            "stiffness can pump energy into a contact; a potential avoids it",
                            SpecWarning, spec.file, first.line or 0)
                        warned = True
                        break
