"""The expression language (impgen.spec.expr): translation to SX against hand-written numpy,
hostile expressions refused with a SpecError naming the token, and random expressions
from the grammar (valid ones translate correctly, any text is either accepted or refused
with a SpecError)."""

import math
import warnings

import casadi as cs
import numpy as np
import pytest

from impgen.errors import SpecError
from impgen.spec.expr import (CONSTANT_MAX, EXPONENT_MAX, FUNCTIONS, MAX_DEPTH, MAX_LENGTH,
                              MAX_NODES, RESERVED, Scope, parse, to_sx)

COMMANDS = ("k_scale", "f_max")


class Where:
    """A stand-in for yamlsrc.At: errors at spec.yaml:7."""

    @staticmethod
    def error(message):
        return SpecError(message, "spec.yaml", 7, "impedance.K.potential")


def _function(parsed, m):
    """cs.Function (e, de, k_scale, f_max) -> the expression, and its instruction ids."""
    e, de = cs.SX.sym("e", m), cs.SX.sym("de", m)
    k, f = cs.SX.sym("k_scale"), cs.SX.sym("f_max")
    out = to_sx(parsed, {"e": e, "de": de, "k_scale": k, "f_max": f})
    fn = cs.Function("f", [e, de, k, f], [out])
    return fn, {fn.instruction_id(i) for i in range(fn.n_instructions())}


# (text, the same formula in numpy of e, de, k = k_scale, f = f_max); e[0], e[1] > 0 and
# e[2] < 0 in the samples, so that sqrt, log and fractional powers of e[0], e[1] are real
CASES = [
    ("e[0] + e[1] - e[2]", lambda e, de, k, f: e[0] + e[1] - e[2]),
    ("2*e[0]*e[1]/e[2] - 3/e[1]", lambda e, de, k, f: 2 * e[0] * e[1] / e[2] - 3 / e[1]),
    ("-e[0] + +e[1] - -e[2]", lambda e, de, k, f: -e[0] + e[1] + e[2]),
    ("-2**2*e[0]", lambda e, de, k, f: -4 * e[0]),
    ("e[0]**4", lambda e, de, k, f: e[0] ** 4),
    ("e[2]**3 + e[2]**1", lambda e, de, k, f: e[2] ** 3 + e[2]),
    ("e[2]**7", lambda e, de, k, f: e[2] ** 7),
    ("e[1]**-2", lambda e, de, k, f: e[1] ** -2.0),
    ("e[2]**-3", lambda e, de, k, f: e[2] ** -3.0),
    ("e[2]**0 + e[0]**+2 + e[1]**2.0", lambda e, de, k, f: 1 + e[0] ** 2 + e[1] ** 2),
    ("e[0]**0.5", lambda e, de, k, f: e[0] ** 0.5),
    ("e[1]**2.5", lambda e, de, k, f: e[1] ** 2.5),
    ("e[1]**-0.5 + e[0]**-2.5", lambda e, de, k, f: e[1] ** -0.5 + e[0] ** -2.5),
    ("e[0]**1.3", lambda e, de, k, f: e[0] ** 1.3),
    ("e[1]**-1.7", lambda e, de, k, f: e[1] ** -1.7),
    ("(e[0] + e[1])**3", lambda e, de, k, f: (e[0] + e[1]) ** 3),
    ("e[0]**100", lambda e, de, k, f: e[0] ** 100),
    ("sqrt(e[0]) + exp(e[2]) + log(e[1])",
     lambda e, de, k, f: np.sqrt(e[0]) + np.exp(e[2]) + np.log(e[1])),
    ("sin(e[0]) * cos(e[2]) + tan(e[1])",
     lambda e, de, k, f: np.sin(e[0]) * np.cos(e[2]) + np.tan(e[1])),
    ("tanh(e[2]) + atan(e[0])", lambda e, de, k, f: np.tanh(e[2]) + np.arctan(e[0])),
    ("atan2(e[2], e[0]) + atan2(e[0], e[2])",
     lambda e, de, k, f: np.arctan2(e[2], e[0]) + np.arctan2(e[0], e[2])),
    ("abs(e[2]) + abs(e[0])", lambda e, de, k, f: abs(e[2]) + abs(e[0])),
    ("min(e[0], e[1]) + max(e[0], e[1], e[2], 1)",
     lambda e, de, k, f: min(e[0], e[1]) + max(e[0], e[1], e[2], 1)),
    ("min(e[2], -e[0], 0.5*e[1])", lambda e, de, k, f: min(e[2], -e[0], 0.5 * e[1])),
    ("0.5*k_scale*(400*e[0]**2 + 100*e[1]**2) + 2000*e[0]**4",  # the potential
     lambda e, de, k, f: 0.5 * k * (400 * e[0] ** 2 + 100 * e[1] ** 2) + 2000 * e[0] ** 4),
    ("f_max*tanh(400*e[0]/f_max)", lambda e, de, k, f: f * np.tanh(400 * e[0] / f)),
    ("10*de[0]**2 + 10*de[1]**2", lambda e, de, k, f: 10 * de[0] ** 2 + 10 * de[1] ** 2),
    ("20*de[1] + 5*de[1]**3", lambda e, de, k, f: 20 * de[1] + 5 * de[1] ** 3),
    ("400*k_scale", lambda e, de, k, f: 400 * k),
    ("400", lambda e, de, k, f: 400.0),
    ("1e-3*e[0] + 2.5E+2 + 0x10 + 1_000", lambda e, de, k, f: 1e-3 * e[0] + 250 + 16 + 1000),
    ("(e[0]\n   + e[1])  # a comment", lambda e, de, k, f: e[0] + e[1]),
    ("sqrt(k_scale)*f_max**1.5/(1 + e[0]**2)",
     lambda e, de, k, f: np.sqrt(k) * f ** 1.5 / (1 + e[0] ** 2)),
]


def _samples(rng, count, m=3):
    for _ in range(count):
        e = np.concatenate([rng.uniform(0.3, 2.0, 2), rng.uniform(-2.0, -0.3, m - 2)])
        yield e, rng.uniform(-2, 2, m), rng.uniform(0.5, 4.0), rng.uniform(1.0, 20.0)


@pytest.mark.parametrize("text,formula", CASES, ids=[c[0] for c in CASES])
def test_translation_matches_numpy(text, formula):
    """The SX of each construct equals the formula by hand, to 1e-14 relative: the SX does
    the same operations as numpy except x**p (multiplications, sqrt, exp·log rather than
    pow), each a few ulp (2e-16) off, never more than 1e-14 on these magnitudes."""
    parsed = parse(text, Where, Scope({"e": 3, "de": 3}, COMMANDS))
    fn, ops = _function(parsed, 3)
    assert not ops & {cs.OP_POW, cs.OP_CONSTPOW}, text  # the float C has no pow
    for e, de, k, f in _samples(np.random.default_rng(14), 20):
        got = float(fn(e, de, k, f))
        np.testing.assert_allclose(got, formula(e, de, k, f), rtol=1e-14, atol=0)


def test_names_used():
    scope = Scope({"e": 2, "de": 2}, COMMANDS)
    assert parse("0.5*k_scale*e[0]**2", Where, scope).names == {"e", "k_scale"}
    assert parse("10*de[1]**2 + e[0]", Where, scope).names == {"e", "de"}
    assert parse("sqrt(2)*3", Where, scope).names == frozenset()
    assert parse("f_max*k_scale", Where, Scope({}, COMMANDS)).names == {"f_max", "k_scale"}


def test_powers_away_from_the_positive_axis():
    """exp(p·log(x)) is NaN for x < 0 and 0 at x = 0 for p > 0 (documented); integer and
    half-integer powers are exact there."""
    scope = Scope({"e": 2}, ())
    for text, x, want in [("e[0]**1.3", -1.0, math.nan), ("e[0]**1.3", 0.0, 0.0),
                          ("e[0]**3", -2.0, -8.0), ("e[0]**-2", -2.0, 0.25),
                          ("e[0]**2.5", 0.0, 0.0), ("e[0]**0", 0.0, 1.0)]:
        fn, _ = _function(parse(text, Where, scope), 2)
        np.testing.assert_equal(float(fn([x, 1.0], [0, 0], 1, 1)), want)


def test_scope_refuses_reserved_names():
    assert {"e", "de", "sqrt", "min"} <= RESERVED
    with pytest.raises(ValueError):
        Scope({"e": 2}, ("sqrt",))
    with pytest.raises(ValueError):
        Scope({"x": 2}, ())


DEEP_PARENS = "(" * 200 + "e[0]" + ")" * 200
# (text, a piece of the message: the offending token or the rule), scope e of m = 2 and
# the commands k_scale, f_max, as for a potential
HOSTILE = [
    ("__import__('os').system('x')", "__import__('os').system"),
    ("__import__('os')", "call of '__import__'"),
    ("e.__class__", "'e.__class__': attribute access"),
    ("().__class__.__bases__", "__class__"),
    ("e[0].real", "'e[0].real'"),
    ("k_scale[0]", "'k_scale[0]'"),
    ("e[-1]", "'e[-1]'"),
    ("e[2]", "'e[2]'"),
    ("e[0.5]", "'e[0.5]'"),
    ("e[k_scale]", "'e[k_scale]'"),
    ("e[True]", "'e[True]'"),
    ("e[0:1]", "'e[0:1]'"),
    ("e[0][0]", "'e[0][0]'"),
    ("sqrt(e[0])[0]", "'sqrt(e[0])[0]'"),
    ("e", "'e' is a vector"),
    ("de[0]", "'de[0]'"),
    ("x", "name 'x' is not defined here: use e[0]..e[1], k_scale, f_max"),
    ("__builtins__", "'__builtins__'"),
    ("sqrt", "'sqrt' is a function"),
    ("eval('1')", "call of 'eval' is not allowed: functions are sqrt, exp"),
    ("exec('1')", "'exec'"),
    ("open('f')", "'open'"),
    ("getattr(e, 'x')", "'getattr'"),
    ("globals()", "'globals'"),
    ("e[0](1)", "call of 'e[0]'"),
    ("lambda: 1", "'lambda: 1': a lambda"),
    ("[x for x in e]", "comprehension"),
    ("(x for x in e)", "comprehension"),
    ("{x: 1 for x in e}", "comprehension"),
    ("f'{e}'", "f-string"),
    ("'text'", "'text'"),
    ("b'x'", "b'x'"),
    ("1j", "'1j'"),
    ("True", "'True'"),
    ("None", "'None'"),
    ("...", "'...'"),
    ("e[0] if 1 else 2", "conditional"),
    ("e[0] < 1", "'e[0] < 1': a comparison"),
    ("1 and 2", "'1 and 2': a boolean"),
    ("not 1", "'not'"),
    ("~1", "'~'"),
    ("e[0] % 2", "'%'"),
    ("e[0] // 2", "'//'"),
    ("e[0] @ e[1]", "'@'"),
    ("e[0] ^ 2", "'^'"),
    ("1 << 2", "'<<'"),
    ("(x := 1)", "'x := 1'"),
    ("max(*e)", "'*e'"),
    ("sqrt(x=1)", "'sqrt(x=1)': keyword"),
    ("sqrt(**{})", "keyword"),
    ("sqrt(1, 2)", "'sqrt(1, 2)': sqrt takes 1 argument, got 2"),
    ("atan2(1)", "'atan2(1)': atan2 takes 2"),
    ("min(1)", "'min(1)': min takes 2 or more"),
    ("(1, 2)", "'(1, 2)': a tuple"),
    ("[1, 2]", "a list"),
    ("{1: 2}", "'{1: 2}': a dict"),
    ("{1}", "a set"),
    ("+".join(["e[0]"] * 600), f"at most {MAX_LENGTH}"),
    ("e[0]" + "+e[0]" * 399, f"more than {MAX_NODES}"),
    (DEEP_PARENS, "too many nested parentheses"),
    ("sqrt(" * 60 + "e[0]" + ")" * 60, f"nested more than {MAX_DEPTH}"),
    ("-" * 200 + "e[0]", f"nested more than {MAX_DEPTH}"),
    ("e[0]*(" * 60 + "1" + ")" * 60, f"nested more than {MAX_DEPTH}"),
    ("1e999", "'1e999'"),
    ("1e-999", "'1e-999'"),
    ("1" + "0" * 400, "'1000000"),
    ("1e13*e[0]", "'1e13'"),
    ("1e-13*e[0]", "'1e-13'"),
    ("1/0", "'1/0' is the constant inf"),
    ("log(0)", "'log(0)' is the constant -inf"),
    ("sqrt(-1)", "'sqrt(-1)' is the constant nan"),
    ("1e12**3", "'1e12**3' is the constant 1e+36"),
    ("1e-12*1e-12*1e-12*e[0]", "is the constant 1e-36"),
    ("2**e[0]", "got 'e[0]'"),
    ("e[0]**k_scale", "got 'k_scale'"),
    ("e[0]**(1/3)", "got '1/3'"),
    ("e[0]**-e[1]", "got '-e[1]'"),
    ("e[0]**2**2", "got '2**2'"),
    (f"e[0]**{EXPONENT_MAX + 1}", f"'{EXPONENT_MAX + 1}'"),
    ("sinh(e[0])", "call of 'sinh'"),
    ("e[0] +* 2", "syntax error at column 7 (at '* 2')"),
    ("e[0] = 1", "syntax error"),
    ("import os", "syntax error"),
    ("e[0]; e[1]", "syntax error"),
    ("await e[0]", "await"),
    ("(yield)", "yield"),
    ("", "empty expression"),
    ("  \n ", "empty expression"),
    ("(e[0] +\n  os.system)", "'os.system' (line 2 of the expression)"),
    ("e[0]\n+ e[1]", "line 2, column 1"),
    ("e[0]\x00", "U+0000"),
    ("\uff45[0]", "U+FF45"),  # fullwidth e: Python would read it as e (NFKC)
    ("e[0]\u200b", "U+200B"),
]


@pytest.mark.parametrize("text,piece", HOSTILE, ids=[repr(h[0][:30]) for h in HOSTILE])
def test_hostile_expressions_are_refused_naming_the_token(text, piece):
    """Each is a SpecError at the spec's file and line naming the token; pytest.raises lets
    any other exception (RecursionError, TypeError, ...) through as a failure."""
    with pytest.raises(SpecError) as info:
        parse(text, Where, Scope({"e": 2}, COMMANDS))
    err = info.value
    assert (err.file, err.line, err.key) == ("spec.yaml", 7, "impedance.K.potential")
    assert piece in err.message, err.message


def test_non_strings_and_scopes_without_vectors():
    for value in (None, 5, 2.5, b"e[0]", ["e[0]"]):
        with pytest.raises(SpecError, match="expected an expression"):
            parse(value, Where, Scope({"e": 2}, ()))
    with pytest.raises(SpecError, match="'e\\[0\\]': no subscript is allowed here"):
        parse("400*e[0]", Where, Scope({}, COMMANDS))  # a matrix entry: commands only
    with pytest.raises(SpecError, match="name 'e' is not defined here: use numbers only"):
        parse("e", Where, Scope({}, ()))


# -- random expressions from the grammar ------------------------------------------------

def _random_expression(rng, depth):
    """(text, numpy formula of (e, de, k, f)) of a random expression of the grammar.
    Arguments of sqrt, log and fractional powers are made positive (1 + |x|), those of exp
    and divisors bounded away from trouble, so the value is finite."""
    if depth == 0 or rng.random() < 0.2:
        kind = rng.integers(5)
        if kind == 0:
            v = float(rng.choice([0, 1, 2.5, 400, 1e-3, 0.125]))
            return repr(v) if rng.random() < 0.5 else f"{v:g}", lambda *a: v
        if kind in (1, 2):
            vec, i = ("e", "de")[kind - 1], int(rng.integers(3))
            return f"{vec}[{i}]", lambda e, de, k, f: (e, de)[kind - 1][i]
        name = COMMANDS[kind - 3]
        return name, lambda e, de, k, f: (k, f)[kind - 3]
    a_text, a = _random_expression(rng, depth - 1)
    b_text, b = _random_expression(rng, depth - 1)
    pos_text, pos = f"(1 + abs({a_text}))", lambda *v: 1 + abs(a(*v))
    choice = rng.integers(14)
    if choice < 3:
        op = "+-*"[choice]
        fn = {"+": lambda x, y: x + y, "-": lambda x, y: x - y, "*": lambda x, y: x * y}[op]
        return f"({a_text}) {op} ({b_text})", lambda *v: fn(a(*v), b(*v))
    if choice == 3:
        return f"({b_text}) / {pos_text}", lambda *v: b(*v) / pos(*v)
    if choice == 4:
        p = float(rng.choice([2, 3, -1, -2, 0.5, 1.5, -0.5, 1.3, -0.7]))
        return f"{pos_text}**{p:g}", lambda *v: pos(*v) ** p
    if choice == 5:
        n = int(rng.integers(0, 5))
        return f"({a_text})**{n}", lambda *v: a(*v) ** n
    if choice == 6:
        name = str(rng.choice(["sqrt", "log"]))
        return f"{name}({pos_text})", lambda *v: getattr(np, name)(pos(*v))
    if choice == 7:
        return f"exp(tanh({a_text}))", lambda *v: np.exp(np.tanh(a(*v)))
    if choice in (8, 9):
        name = str(rng.choice(["sin", "cos", "tanh", "atan", "abs"]))
        np_fn = {"atan": np.arctan, "abs": np.abs}.get(name) or getattr(np, name)
        return f"{name}({a_text})", lambda *v: np_fn(a(*v))
    if choice == 10:
        return f"atan2({a_text}, {b_text})", lambda *v: np.arctan2(a(*v), b(*v))
    if choice == 11:
        name = str(rng.choice(["min", "max"]))
        return f"{name}({a_text}, {b_text}, 0.5)", lambda *v: MIN_MAX[name](a(*v), b(*v), 0.5)
    if choice == 12:
        return f"-({a_text})", lambda *v: -a(*v)
    return f"tan(atan({a_text})/2)", lambda *v: np.tan(np.arctan(a(*v)) / 2)


MIN_MAX = {"min": min, "max": max}


def test_random_expressions_parse_and_translate():
    """Random expressions of the grammar parse, translate, use no pow, and agree with
    numpy to 1e-9 relative (plus 1e-9 absolute near zero): the two evaluate the same
    operations in the same order except powers (a few ulp apart), which cancellation in
    the nested sums may magnify; a wrong translation is off by far more."""
    rng = np.random.default_rng(140)
    scope = Scope({"e": 3, "de": 3}, COMMANDS)
    samples = list(_samples(np.random.default_rng(141), 5))
    for _ in range(300):
        text, formula = _random_expression(rng, int(rng.integers(1, 5)))
        parsed = parse(text, Where, scope)
        fn, ops = _function(parsed, 3)
        assert not ops & {cs.OP_POW, cs.OP_CONSTPOW}, text
        for e, de, k, f in samples:
            want = formula(e, de, k, f)
            if abs(want) < CONSTANT_MAX:
                np.testing.assert_allclose(float(fn(e, de, k, f)), want, rtol=1e-9,
                                           atol=1e-9, err_msg=text)


TOKENS = ["e", "de", "[", "]", "(", ")", "0", "1", "2", "-1", ".", ",", "+", "-", "*",
          "/", "**", " ", "k_scale", "sqrt", "max", "atan2", "'", "x", "__class__", ":",
          "=", "<", "lambda", "for", "in", "if", "else", "1e999", "j", "\n", "#", "{", "}",
          "not", "and", "@", "%", "*e", "f'", "\\", "\t", "~", "..."]


@pytest.mark.slow  # thousands of random texts
def test_random_text_is_accepted_or_refused_cleanly():
    """Any string of the grammar's tokens and hostile ones, alone or spliced into valid
    expressions, either parses, and then translates, or is a SpecError: no other exception
    escapes parse, and no warning (Python's SyntaxWarning for "1if") reaches stderr."""
    rng = np.random.default_rng(1414)
    scope = Scope({"e": 3, "de": 3}, COMMANDS)
    accepted = 0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for k in range(3000):
            soup = "".join(rng.choice(TOKENS, size=int(rng.integers(1, 8))))
            if k % 2:
                text = soup
            else:  # a valid expression, spliced
                text, _ = _random_expression(rng, 2)
                at = int(rng.integers(len(text) + 1))
                text = text[:at] + soup[:int(rng.integers(2))] + text[at + int(
                    rng.integers(3)):]
            try:
                parsed = parse(text, Where, scope)
            except SpecError:
                continue
            accepted += 1
            _function(parsed, 3)
    assert accepted > 300  # the fuzz reaches valid expressions too


def test_function_table_is_the_documented_one():
    assert set(FUNCTIONS) == {"sqrt", "exp", "log", "sin", "cos", "tan", "tanh", "atan",
                              "atan2", "abs", "min", "max"}


def test_the_documented_examples_parse():
    """Every quoted expression and the block scalar of docs/expressions.md's YAML examples
    parses (a matrix form's entries with the commands only in scope)."""
    import re
    from pathlib import Path

    import yaml

    text = (Path(__file__).resolve().parents[2] / "docs" / "expressions.md").read_text()
    blocks = re.findall(r"```yaml\n(.*?)```", text, re.S)
    found = 0
    for line in "\n".join(blocks).splitlines():
        vectors = {} if line.strip().startswith("K: [") else {"e": 2, "de": 2}
        for expression in re.findall(r'"([^"]*)"', line):
            parse(expression, Where, Scope(vectors, COMMANDS))
            found += 1
    block = next(b for b in blocks if "potential: |" in b)
    parse(yaml.safe_load(block)["potential"], Where, Scope({"e": 2}, COMMANDS))
    assert found == 7


def test_to_sx_refuses_values_that_do_not_fit():
    """A caller's mistake (an e shorter than the scope parse checked against) is a
    ValueError, not a wrong expression."""
    parsed = parse("e[2] + k_scale", Where, Scope({"e": 3}, COMMANDS))
    with pytest.raises(ValueError, match="'e\\[2\\]'"):
        to_sx(parsed, {"e": cs.SX.sym("e", 2), "k_scale": cs.SX.sym("k")})
    with pytest.raises(KeyError):
        to_sx(parsed, {"e": cs.SX.sym("e", 3)})
