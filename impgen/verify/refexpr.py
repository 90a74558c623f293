"""Independent interpreter of the impedance expression language (docs/spec.md), for
:mod:`impgen.verify.reference`: numpy float64, with its own exact derivatives.

It shares nothing with :mod:`impgen.spec.expr` (the CasADi translation it checks): the text is
parsed with :func:`ast.parse` (parse only; nothing is evaluated as Python) and the tree is
walked here, over second-order forward-mode jets: a value, its gradient and its Hessian with
respect to one vector variable (``e`` or ``de``), pushed through each operation by the chain
rule. So a potential's gradient F_K = dP/de and Hessian, and a force's Jacobian, are exact to
rounding (central differences would give about 1e-7).

Grammar: numbers; ``e[i]``, ``de[i]`` (i a non-negative integer literal); command names (any
other key of ``env``); ``+ - * /``, unary ``-`` and ``+``; ``x ** p`` with ``p`` a constant
(numbers and arithmetic only), computed as numpy computes ``x ** p``, derivative
p·x**(p − 1); the functions ``sqrt exp log sin cos tan tanh atan abs`` (one argument),
``atan2(y, x)``, ``min`` and ``max`` (two or more arguments, folded left to right).
Anything else raises :class:`ExpressionError` naming the offending construct.

Non-smooth points: ``abs`` has derivative sign(x), so 0 at x = 0 (the mean of the two
branches' slopes); ``min(a, b)`` takes ``a``'s value and derivatives when a <= b, ``max(a, b)``
when a >= b: at a tie, the first argument's branch. Outside a function's domain the value
is NaN or inf as numpy gives it (no warning), and so are the derivatives.

API (``env`` maps "e" and/or "de" to 1-D arrays, each command name to a float):

- ``value(text, env)`` -> float
- ``gradient(text, env, wrt)`` -> (value, gradient (len(env[wrt]),))
- ``hessian(text, env, wrt)`` -> (value, gradient, Hessian (k×k))
- ``names(text)`` -> frozenset of the bare names (commands) the expression reads
- ``variables(text)`` -> frozenset of the indexed variables ("e", "de") it reads
"""

import ast
import functools

import numpy as np

__all__ = ["ExpressionError", "value", "gradient", "hessian", "names", "variables",
           "FUNCTIONS", "VARIABLES"]

VARIABLES = ("e", "de")
MAX_LENGTH = 10_000  # characters; longer texts are refused before parsing
MAX_DEPTH = 200  # nested nodes; deeper trees are refused (Python's own limit is ~1000)


class ExpressionError(ValueError):
    """An expression outside the grammar, or one evaluated with a missing or bad name."""


class Jet:
    """f, ∇f (k,) and ∇²f (k×k) at a point, with respect to one k-vector variable."""

    __slots__ = ("v", "g", "h")

    def __init__(self, v, g, h):
        self.v, self.g, self.h = np.float64(v), g, h

    @classmethod
    def constant(cls, v, k):
        return cls(v, np.zeros(k), np.zeros((k, k)))


def _unary(a, f, d1, d2):
    """f(a) from f's value, first and second derivative at a.v (chain rule to order 2)."""
    return Jet(f, d1 * a.g, d1 * a.h + d2 * np.outer(a.g, a.g))


def _binary(a, b, f, fa, fb, faa, fab, fbb):
    """f(a, b) from its value, partials (fa, fb) and second partials at (a.v, b.v)."""
    ab = np.outer(a.g, b.g)
    return Jet(f, fa * a.g + fb * b.g,
               fa * a.h + fb * b.h + faa * np.outer(a.g, a.g) + fab * (ab + ab.T)
               + fbb * np.outer(b.g, b.g))


def _add(a, b):
    return Jet(a.v + b.v, a.g + b.g, a.h + b.h)


def _sub(a, b):
    return Jet(a.v - b.v, a.g - b.g, a.h - b.h)


def _mul(a, b):
    return _binary(a, b, a.v * b.v, b.v, a.v, 0.0, 1.0, 0.0)


def _div(a, b):
    # a/b: ∂a = 1/b, ∂b = −a/b², ∂a∂a = 0, ∂a∂b = −1/b², ∂b∂b = 2a/b³
    return _binary(a, b, a.v / b.v, 1.0 / b.v, -a.v / b.v ** 2, 0.0, -1.0 / b.v ** 2,
                   2.0 * a.v / b.v ** 3)


def _pow(a, p):
    d1 = p * a.v ** (p - 1.0) if p != 0.0 else 0.0
    d2 = p * (p - 1.0) * a.v ** (p - 2.0) if p * (p - 1.0) != 0.0 else 0.0
    return _unary(a, a.v ** p, d1, d2)


def _sqrt(a):
    s = np.sqrt(a.v)
    return _unary(a, s, 0.5 / s, -0.25 / (s * a.v))


def _exp(a):
    x = np.exp(a.v)
    return _unary(a, x, x, x)


def _log(a):
    return _unary(a, np.log(a.v), 1.0 / a.v, -1.0 / a.v ** 2)


def _sin(a):
    return _unary(a, np.sin(a.v), np.cos(a.v), -np.sin(a.v))


def _cos(a):
    return _unary(a, np.cos(a.v), -np.sin(a.v), -np.cos(a.v))


def _tan(a):
    t = np.tan(a.v)
    sec2 = 1.0 + t * t
    return _unary(a, t, sec2, 2.0 * t * sec2)


def _tanh(a):
    t = np.tanh(a.v)
    d = 1.0 - t * t
    return _unary(a, t, d, -2.0 * t * d)


def _atan(a):
    d = 1.0 / (1.0 + a.v * a.v)
    return _unary(a, np.arctan(a.v), d, -2.0 * a.v * d * d)


def _abs(a):
    return _unary(a, np.abs(a.v), np.sign(a.v), 0.0)


def _atan2(y, x):
    r2 = x.v * x.v + y.v * y.v
    r4 = r2 * r2
    return _binary(y, x, np.arctan2(y.v, x.v), x.v / r2, -y.v / r2,
                   -2.0 * x.v * y.v / r4, (y.v * y.v - x.v * x.v) / r4, 2.0 * x.v * y.v / r4)


def _min(*args):
    return functools.reduce(lambda a, b: a if a.v <= b.v else b, args)


def _max(*args):
    return functools.reduce(lambda a, b: a if a.v >= b.v else b, args)


# name: (implementation, number of arguments; None: two or more)
FUNCTIONS = {
    "sqrt": (_sqrt, 1), "exp": (_exp, 1), "log": (_log, 1), "sin": (_sin, 1),
    "cos": (_cos, 1), "tan": (_tan, 1), "tanh": (_tanh, 1), "atan": (_atan, 1),
    "abs": (_abs, 1), "atan2": (_atan2, 2), "min": (_min, None), "max": (_max, None),
}
_BINARY = {ast.Add: _add, ast.Sub: _sub, ast.Mult: _mul, ast.Div: _div}


def _describe(node):
    """A short name of the offending construct for an error message."""
    try:
        return f"{type(node).__name__} '{ast.unparse(node)}'"
    except Exception:  # pragma: no cover - unparse handles every parsed node
        return type(node).__name__


@functools.lru_cache(maxsize=1024)
def _parse(text):
    """The checked expression tree of ``text`` (cached: texts repeat over many states)."""
    if not isinstance(text, str):
        raise ExpressionError(f"an expression must be a string, not {type(text).__name__}")
    if len(text) > MAX_LENGTH:
        raise ExpressionError(f"expression longer than {MAX_LENGTH} characters")
    try:
        tree = ast.parse(text.strip(), mode="eval").body
    except (SyntaxError, ValueError, MemoryError, RecursionError) as exc:
        raise ExpressionError(f"not an expression: {exc}") from None
    _check(tree, 0)
    return tree


def _is_number(node):
    """A finite int or float literal (not bool, complex or string)."""
    if not (isinstance(node, ast.Constant) and type(node.value) in (int, float)):
        return False
    try:
        return bool(np.isfinite(float(node.value)))
    except OverflowError:
        return False


def _check(node, depth):
    """Refuse every node outside the grammar (before anything is evaluated)."""
    if depth > MAX_DEPTH:
        raise ExpressionError(f"expression nested deeper than {MAX_DEPTH}")
    if _is_number(node):
        return
    if isinstance(node, ast.Name):
        if node.id in VARIABLES or node.id in FUNCTIONS:
            raise ExpressionError(f"'{node.id}' used as a plain name")
        return
    if isinstance(node, ast.Subscript):
        if not (isinstance(node.value, ast.Name) and node.value.id in VARIABLES
                and isinstance(node.slice, ast.Constant) and type(node.slice.value) is int
                and node.slice.value >= 0):
            raise ExpressionError(f"only e[i] and de[i] with an integer i >= 0 may be "
                                  f"indexed: {_describe(node)}")
        return
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        return _check(node.operand, depth + 1)
    if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
        _check(node.left, depth + 1)
        return _check(node.right, depth + 1)
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow):
        _check(node.left, depth + 1)
        if any(isinstance(sub, (ast.Name, ast.Subscript, ast.Call))
               for sub in ast.walk(node.right)):
            raise ExpressionError(f"an exponent must be a number: {_describe(node)}")
        return _check(node.right, depth + 1)
    if isinstance(node, ast.Call):
        name = node.func.id if isinstance(node.func, ast.Name) else None
        if name not in FUNCTIONS or node.keywords:
            raise ExpressionError(f"not an allowed function call: {_describe(node)}")
        arity, count = FUNCTIONS[name][1], len(node.args)
        if (count != arity) if arity else count < 2:
            raise ExpressionError(f"{name} takes {arity or 'two or more'} argument(s), "
                                  f"not {count}: {_describe(node)}")
        for arg in node.args:
            _check(arg, depth + 1)
        return
    raise ExpressionError(f"not allowed in an expression: {_describe(node)}")


def _eval(node, env, wrt, k):
    """The Jet of ``node`` at ``env``, differentiated with respect to env[wrt] (k entries)."""
    if isinstance(node, ast.Constant):
        return Jet.constant(float(node.value), k)
    if isinstance(node, ast.Name):
        if node.id in VARIABLES or node.id in FUNCTIONS or node.id not in env:
            raise ExpressionError(f"unknown name '{node.id}'")
        return Jet.constant(float(env[node.id]), k)
    if isinstance(node, ast.Subscript):
        name, i = node.value.id, node.slice.value
        if name not in env:
            raise ExpressionError(f"'{name}' is not a variable of this expression")
        vec = np.asarray(env[name], dtype=float)
        if i >= vec.size:
            raise ExpressionError(f"index {i} out of range: '{name}' has {vec.size} entries")
        if name != wrt:
            return Jet.constant(vec[i], k)
        return Jet(vec[i], np.eye(k)[i], np.zeros((k, k)))
    if isinstance(node, ast.UnaryOp):
        a = _eval(node.operand, env, wrt, k)
        return Jet(-a.v, -a.g, -a.h) if isinstance(node.op, ast.USub) else a
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow):
        return _pow(_eval(node.left, env, wrt, k), _eval(node.right, {}, None, 0).v)
    if isinstance(node, ast.BinOp):
        return _BINARY[type(node.op)](_eval(node.left, env, wrt, k),
                                      _eval(node.right, env, wrt, k))
    return FUNCTIONS[node.func.id][0](*(_eval(arg, env, wrt, k) for arg in node.args))


def hessian(text, env, wrt):
    """(value, gradient (k,), Hessian (k×k)) of ``text`` at ``env`` with respect to the
    vector ``env[wrt]`` (``wrt`` "e" or "de"; k its length)."""
    if wrt not in VARIABLES:
        raise ExpressionError(f"can differentiate only with respect to e or de, not {wrt!r}")
    k = np.asarray(env[wrt]).size if wrt in env else 0
    with np.errstate(all="ignore"):
        jet = _eval(_parse(text), env, wrt, k)
    return float(jet.v), jet.g, jet.h


def gradient(text, env, wrt):
    """(value, gradient (k,)) of ``text`` at ``env`` with respect to ``env[wrt]``."""
    v, g, _ = hessian(text, env, wrt)
    return v, g


# the values alone, as the jets compute them (the same numpy operations, bit for bit)
_SCALAR = {"sqrt": np.sqrt, "exp": np.exp, "log": np.log, "sin": np.sin, "cos": np.cos,
           "tan": np.tan, "tanh": np.tanh, "atan": np.arctan, "abs": np.abs,
           "atan2": np.arctan2,
           "min": lambda *a: functools.reduce(lambda x, y: x if x <= y else y, a),
           "max": lambda *a: functools.reduce(lambda x, y: x if x >= y else y, a)}
_SCALAR_BINARY = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b,
                  ast.Mult: lambda a, b: a * b, ast.Div: lambda a, b: a / b}


def _value(node, env):
    """The np.float64 value of ``node`` at ``env`` (no derivatives: the fast path)."""
    if isinstance(node, ast.Constant):
        return np.float64(node.value)
    if isinstance(node, ast.Name):
        if node.id in VARIABLES or node.id in FUNCTIONS or node.id not in env:
            raise ExpressionError(f"unknown name '{node.id}'")
        return np.float64(env[node.id])
    if isinstance(node, ast.Subscript):
        name, i = node.value.id, node.slice.value
        if name not in env:
            raise ExpressionError(f"'{name}' is not a variable of this expression")
        vec = np.asarray(env[name], dtype=float)
        if i >= vec.size:
            raise ExpressionError(f"index {i} out of range: '{name}' has {vec.size} entries")
        return vec[i]
    if isinstance(node, ast.UnaryOp):
        a = _value(node.operand, env)
        return -a if isinstance(node.op, ast.USub) else a
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow):
        return _value(node.left, env) ** _value(node.right, {})
    if isinstance(node, ast.BinOp):
        return _SCALAR_BINARY[type(node.op)](_value(node.left, env), _value(node.right, env))
    return _SCALAR[node.func.id](*(_value(arg, env) for arg in node.args))


def value(text, env):
    """The float value of ``text`` at ``env``."""
    with np.errstate(all="ignore"):
        return float(_value(_parse(text), env))


def _leaves(text):
    """The Name nodes of ``text`` that are not function names."""
    nodes = list(ast.walk(_parse(text)))
    functions = {id(n.func) for n in nodes if isinstance(n, ast.Call)}
    return [n for n in nodes if isinstance(n, ast.Name) and id(n) not in functions]


def names(text):
    """The bare names (commands) ``text`` reads."""
    return frozenset(n.id for n in _leaves(text) if n.id not in VARIABLES)


def variables(text):
    """The indexed variables ("e", "de") ``text`` reads."""
    return frozenset(n.id for n in _leaves(text) if n.id in VARIABLES)
