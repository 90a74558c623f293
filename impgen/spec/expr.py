"""The impedance expression language (docs/expressions.md): one scalar expression of a
spec's ``potential``, ``dissipation``, ``force`` or matrix form (the paper's K[·], B[·] and
command set {c}, eqs. 9-11), read safely and translated to CasADi SX.

Safe by construction: the text is only *parsed* by Python's :mod:`ast` (never evaluated or
compiled) and every node is checked against a whitelist: numbers, ``e[i]``/``de[i]`` with a
literal index, the command names, + - * / ** (numeric exponent) and the functions of
:data:`FUNCTIONS`. Anything else is a :class:`~impgen.errors.SpecError` naming the
offending token. Powers are built from multiplications, sqrt, exp and log, so the generated
C never calls ``pow`` (the single-precision build has no math library).
"""

import ast
import functools
import math
import warnings
from dataclasses import dataclass

import casadi as cs

__all__ = ["Scope", "Parsed", "parse", "to_sx", "FUNCTIONS", "RESERVED", "MAX_LENGTH",
           "MAX_DEPTH", "MAX_NODES", "LITERAL_MAX", "LITERAL_MIN", "CONSTANT_MAX",
           "CONSTANT_MIN", "EXPONENT_MAX"]

MAX_LENGTH = 2000  # characters of one expression
MAX_DEPTH = 50  # nesting levels (the terms of a sum, the factors of a product: one level)
MAX_NODES = 1000  # operands and operations
LITERAL_MAX, LITERAL_MIN = 1e12, 1e-12  # magnitude of a nonzero number as written
# a constant computed from numbers alone (2*3, sqrt(2)) must be 0 or within these (normal
# in single precision, so the float build can spell it)
CONSTANT_MAX, CONSTANT_MIN = 1e30, 1e-30
EXPONENT_MAX = 100  # |p| of x**p

# name: (fewest arguments, most arguments or None for any number, SX function)
FUNCTIONS = {
    **{name: (1, 1, getattr(cs, name))
       for name in ("sqrt", "exp", "log", "sin", "cos", "tan", "tanh", "atan")},
    "atan2": (2, 2, cs.atan2),  # atan2(y, x)
    "abs": (1, 1, cs.fabs),
    "min": (2, None, lambda *a: functools.reduce(cs.fmin, a)),
    "max": (2, None, lambda *a: functools.reduce(cs.fmax, a)),
}
VECTORS = ("e", "de")  # the task error X0 - X and the velocity error V0 - V
RESERVED = frozenset(FUNCTIONS) | frozenset(VECTORS)  # not usable as command names

_ARITH = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b,
          ast.Mult: lambda a, b: a * b, ast.Div: lambda a, b: a / b}
_SPELLING = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**",
             ast.FloorDiv: "//", ast.Mod: "%", ast.MatMult: "@", ast.LShift: "<<",
             ast.RShift: ">>", ast.BitOr: "|", ast.BitXor: "^", ast.BitAnd: "&",
             ast.UAdd: "+", ast.USub: "-", ast.Not: "not", ast.Invert: "~"}
_WHAT = {  # how a refusal names a node kind that is never allowed
    ast.Attribute: "attribute access", ast.Compare: "a comparison",
    ast.BoolOp: "a boolean operator", ast.IfExp: "a conditional expression",
    ast.ListComp: "a comprehension", ast.SetComp: "a comprehension",
    ast.DictComp: "a comprehension", ast.GeneratorExp: "a comprehension",
    ast.Lambda: "a lambda", ast.JoinedStr: "an f-string", ast.FormattedValue: "an f-string",
    ast.NamedExpr: "an assignment (:=)", ast.Tuple: "a tuple", ast.List: "a list",
    ast.Dict: "a dict", ast.Set: "a set", ast.Starred: "unpacking (*)",
    ast.Slice: "a slice", ast.Await: "await", ast.Yield: "yield", ast.YieldFrom: "yield",
}
_FUNCTION_LIST = ", ".join(FUNCTIONS)


@dataclass(frozen=True)
class Scope:
    """The names an expression may use: ``vectors`` {name: length m} among ``e`` (the task
    error) and ``de`` (the velocity error), used only as ``e[i]``, 0 <= i < m; ``scalars``
    the command names (none may be a function or vector name: see :data:`RESERVED`)."""

    vectors: dict
    scalars: tuple = ()

    def __post_init__(self):
        object.__setattr__(self, "vectors", dict(self.vectors))
        object.__setattr__(self, "scalars", tuple(self.scalars))
        if not set(self.vectors) <= set(VECTORS) or RESERVED & set(self.scalars):
            raise ValueError(f"a scope's vectors are among {VECTORS} and its scalars are "
                             f"not among {sorted(RESERVED)}: {self}")

    def allowed(self):
        """The names, as a refusal lists them: ``e[0]..e[2], k_scale, f_max``."""
        vectors = [f"{v}[0]" if m == 1 else f"{v}[0]..{v}[{m - 1}]"
                   for v, m in self.vectors.items()]
        return ", ".join(vectors + list(self.scalars)) or "numbers only"


@dataclass(frozen=True, eq=False)
class Parsed:
    """One checked expression: its ``text``, the checked ``tree`` (the body of
    ``ast.parse(text, mode="eval")``) and ``names``, the vectors and command names it uses
    (e.g. frozenset({"e", "k_scale"}))."""

    text: str
    tree: ast.expr
    names: frozenset


def parse(text, where, scope):
    """Parse and check the expression ``text`` against the whitelist for ``scope``.

    ``where.error(message)`` gives the :class:`~impgen.errors.SpecError` (file and line)
    raised for any refusal; the message names the offending token and what is allowed.
    A translation to SX with symbolic values is made here too, so that every constant
    computed from numbers alone is checked and :func:`to_sx` cannot fail on the result.
    """
    if not isinstance(text, str):
        raise where.error(f"expected an expression (a string), got {type(text).__name__} "
                          f"{text!r}")
    if not text.strip():
        raise where.error("empty expression: write a formula such as '400*e[0]'")
    if len(text) > MAX_LENGTH:
        raise where.error(f"expression of {len(text)} characters: at most {MAX_LENGTH}")
    for k, ch in enumerate(text):
        if not (" " <= ch <= "~" or ch in "\t\n\r"):
            raise where.error(f"character {ch!r} (U+{ord(ch):04X}) at {_position(text, k)} "
                              "is not allowed: expressions are printable ASCII")
    try:
        with warnings.catch_warnings():  # "1if": a SyntaxWarning, not a message on stderr
            warnings.simplefilter("error")
            tree = ast.parse(text, mode="eval").body
    except SyntaxError as exc:
        raise where.error(_syntax(text, exc)) from None
    except (Warning, ValueError, RecursionError, MemoryError) as exc:  # not seen so far
        raise where.error(f"invalid expression: {type(exc).__name__} {exc}") from None
    _measure(tree, text, where)
    symbols = {**{v: cs.SX.sym(v, m) for v, m in scope.vectors.items()},
               **{c: cs.SX.sym(c) for c in scope.scalars}}
    translator = _Translator(text, scope, symbols, where, check_constants=True)
    translator.sx(tree)
    return Parsed(text, tree, frozenset(translator.names))


def to_sx(parsed, values):
    """The SX scalar of ``parsed`` (from :func:`parse`): ``values`` maps each name in
    ``parsed.names`` to its SX value, ``"e"``/``"de"`` to an m×1 SX, a command name to an
    SX scalar. ``abs`` is fabs, ``min``/``max`` chains of fmin/fmax; a power x**p is
    multiplications (integer p), one sqrt more (half-integer p) or exp(p·log(x))."""
    scope = Scope({v: values[v].numel() for v in VECTORS if v in parsed.names},
                  [n for n in parsed.names if n not in VECTORS])
    translator = _Translator(parsed.text, scope, values, _Raise(), check_constants=False)
    return cs.SX(translator.sx(parsed.tree))


class _Raise:
    """The ``where`` of :func:`to_sx`: a tree from :func:`parse` never gets here."""

    @staticmethod
    def error(message):
        return ValueError(message)


class _Translator:
    """Checks each node of a tree against the whitelist and builds its SX value."""

    def __init__(self, text, scope, values, where, check_constants):
        self.text, self.scope, self.values, self.where = text, scope, values, where
        self.check_constants, self.names = check_constants, set()

    def fail(self, node, message):
        line = getattr(node, "lineno", 1)
        at = f" (line {line} of the expression)" if line > 1 else ""
        return self.where.error(message.format(token=repr(_token(self.text, node)) + at))

    def sx(self, node):
        if isinstance(node, ast.BinOp) and type(node.op) in _ARITH:
            spine = []  # a left-nested chain a + b - c * d ... iterates instead of recursing
            while isinstance(node, ast.BinOp) and type(node.op) in _ARITH:
                spine.append(node)
                node = node.left
            value = self.sx(node)
            for op in reversed(spine):
                value = self.constant(op, _ARITH[type(op.op)](value, self.sx(op.right)))
            return value
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow):
            return self.constant(node, _power(self.sx(node.left), self.exponent(node.right)))
        if isinstance(node, ast.BinOp):
            raise self.fail(node, f"{{token}}: operator {_SPELLING[type(node.op)]!r} is not "
                            "allowed: operators are + - * / **")
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.USub):
                return self.constant(node, -self.sx(node.operand))
            if isinstance(node.op, ast.UAdd):
                return self.sx(node.operand)
            raise self.fail(node, f"{{token}}: operator {_SPELLING[type(node.op)]!r} is not "
                            "allowed: operators are + - * / **")
        if isinstance(node, ast.Constant):
            return cs.SX(self.number(node))
        if isinstance(node, ast.Name):
            return self.name(node)
        if isinstance(node, ast.Subscript):
            return self.entry(node)
        if isinstance(node, ast.Call):
            return self.call(node)
        what = _WHAT.get(type(node), f"a {type(node).__name__} node")
        raise self.fail(node, f"{{token}}: {what} is not allowed; an expression has numbers, "
                        f"{self.scope.allowed()}, + - * / ** and the functions "
                        f"{_FUNCTION_LIST}")

    def number(self, node):
        """The value of the numeric literal ``node`` (int or float, finite, in range)."""
        value = node.value
        if isinstance(value, bool) or value is None or value is Ellipsis:
            raise self.fail(node, "{token} is not allowed: only numbers are constants")
        if isinstance(value, (str, bytes)):
            raise self.fail(node, "{token}: strings are not allowed in an expression")
        if not isinstance(value, (int, float)):  # complex
            raise self.fail(node, "{token}: only real numbers are allowed (no complex)")
        try:
            value = float(value)
        except OverflowError:
            value = math.inf
        mantissa = _token(self.text, node).lower().partition("e")[0]
        if value == 0 and isinstance(node.value, float) and set(mantissa) & set("123456789"):
            value = math.nan  # 1e-999: Python reads it as 0
        if not abs(value) <= LITERAL_MAX or 0 < abs(value) < LITERAL_MIN:
            raise self.fail(node, f"{{token}}: a number must be 0 or between {LITERAL_MIN:g} "
                            f"and {LITERAL_MAX:g} in magnitude")
        return value

    def constant(self, node, value):
        """``value`` (SX), after checking it when it is a constant computed from numbers."""
        if self.check_constants and value.is_constant():
            v = float(value)
            if not (v == 0 or CONSTANT_MIN <= abs(v) <= CONSTANT_MAX):
                raise self.fail(node, f"{{token}} is the constant {v:g}: a constant must be "
                                f"finite and 0 or between {CONSTANT_MIN:g} and "
                                f"{CONSTANT_MAX:g} in magnitude")
        return value

    def exponent(self, node):
        """The numeric exponent p of x**p: a literal, or + or - of one, |p| <= EXPONENT_MAX."""
        literal = node.operand if isinstance(node, ast.UnaryOp) and isinstance(
            node.op, (ast.USub, ast.UAdd)) else node
        if not isinstance(literal, ast.Constant):
            raise self.fail(node, "the exponent of ** must be a number (such as 2, -1 or "
                            "0.5), got {token}; for a**x write exp(x*log(a))")
        p = self.number(literal)
        p = -p if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub) else p
        if abs(p) > EXPONENT_MAX:
            raise self.fail(node, f"exponent {{token}}: at most {EXPONENT_MAX} in magnitude")
        return p

    def name(self, node):
        if node.id in self.scope.scalars:
            self.names.add(node.id)
            return self.values[node.id]
        if node.id in self.scope.vectors:
            raise self.fail(node, f"{{token}} is a vector: use its entries "
                            f"{self.scope.allowed()}")
        if node.id in FUNCTIONS:
            raise self.fail(node, f"{{token}} is a function: call it, {node.id}(...)")
        raise self.fail(node, f"name {{token}} is not defined here: use "
                        f"{self.scope.allowed()} and numbers")

    def entry(self, node):
        """``e[i]`` or ``de[i]``: a vector in scope, ``i`` an integer literal in range."""
        vector = node.value.id if isinstance(node.value, ast.Name) else None
        if vector not in self.scope.vectors:
            only = " and ".join(f"{v}[i]" for v in self.scope.vectors)
            raise self.fail(node, "{token}: " + (f"only {only} may be subscripted" if only
                                                  else "no subscript is allowed here")
                            + f" (names: {self.scope.allowed()})")
        m, index = self.scope.vectors[vector], node.slice
        if not (isinstance(index, ast.Constant) and type(index.value) is int
                and 0 <= index.value < m):
            raise self.fail(node, f"{{token}}: the index of {vector} must be an integer "
                            f"written out, 0 to {m - 1}")
        self.names.add(vector)
        return self.values[vector][index.value]

    def call(self, node):
        name = node.func.id if isinstance(node.func, ast.Name) else None
        if name not in FUNCTIONS:
            raise self.fail(node.func, "call of {token} is not allowed: functions are "
                            f"{_FUNCTION_LIST}")
        if node.keywords:
            raise self.fail(node, "{token}: keyword arguments are not allowed")
        for arg in node.args:
            if isinstance(arg, ast.Starred):
                raise self.fail(arg, "{token}: unpacking (*) is not allowed in a call")
        low, high, function = FUNCTIONS[name]
        if not low <= len(node.args) <= (high or len(node.args)):
            wanted = (f"{low}" if low == high else f"{low} or more")
            raise self.fail(node, f"{{token}}: {name} takes {wanted} argument"
                            f"{'s' if wanted != '1' else ''}, got {len(node.args)}")
        return self.constant(node, function(*(self.sx(arg) for arg in node.args)))


def _power(x, p):
    """x**p for a number p without pow: square-and-multiply for an integer p (1/x**|p| if
    p < 0), times sqrt(x) for a half-integer p, else exp(p·log(x)) (NaN for x < 0)."""
    n = int(abs(p))
    if p == int(p) or 2 * p == int(2 * p):
        result, base = None, x
        while n:
            if n & 1:
                result = base if result is None else result * base
            n >>= 1
            if n:
                base = base * base
        if 2 * p != 2 * int(p):  # half-integer
            result = cs.sqrt(x) if result is None else result * cs.sqrt(x)
        result = cs.SX(1) if result is None else result
        return 1 / result if p < 0 else result
    return cs.exp(p * cs.log(x))


def _measure(tree, text, where):
    """Refuse trees with more than MAX_NODES operands and operations, or nested deeper
    than MAX_DEPTH (the left operand of + - * / that is itself one of them is the same
    level), walking with a stack so that no tree can exhaust Python's recursion."""
    stack, count = [(tree, 1)], 0
    while stack:
        node, depth = stack.pop()
        if isinstance(node, ast.expr):
            count += 1
            if count > MAX_NODES:
                raise where.error(f"expression has more than {MAX_NODES} operands and "
                                  "operations: split it or simplify it")
            if depth > MAX_DEPTH:
                raise where.error(f"{_token(text, node)!r} is nested more than {MAX_DEPTH} "
                                  "levels deep (the terms of a sum and the factors of a "
                                  "product count as one level)")
        chain = isinstance(node, ast.BinOp) and type(node.op) in _ARITH
        for child in ast.iter_child_nodes(node):
            same = chain and child is node.left and isinstance(child, ast.BinOp) \
                and type(child.op) in _ARITH
            stack.append((child, depth if same else depth + 1))


def _token(text, node, width=60):
    """The source text of ``node``, shortened to ``width`` characters."""
    segment = ast.get_source_segment(text, node) or type(node).__name__
    segment = " ".join(segment.split())
    return segment if len(segment) <= width else segment[:width - 3] + "..."


def _position(text, k):
    """'column c' (or 'line l, column c' in a text of several lines) of character k."""
    line = text.count("\n", 0, k) + 1
    column = k - (text.rfind("\n", 0, k) + 1) + 1
    return f"line {line}, column {column}" if "\n" in text else f"column {column}"


def _syntax(text, exc):
    """The message of a syntax error: where, the text there, and Python's reason."""
    lines = text.split("\n")
    line = min(max(exc.lineno or 1, 1), len(lines))
    column = max(exc.offset or 1, 1)
    near = lines[line - 1][column - 1:column + 19].strip()
    at = f"line {line}, column {column}" if len(lines) > 1 else f"column {column}"
    hint = ("; an expression on several lines must be in parentheses"
            if "\n" in text.strip() else "")
    return f"syntax error at {at}" + (f" (at {near!r})" if near else " (at the end)") \
        + f": {exc.msg}{hint}"
