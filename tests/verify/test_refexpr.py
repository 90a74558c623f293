"""impgen.verify.refexpr (the reference's own expression interpreter) and the reference's nonlinear
impedance laws.

Tolerances: the interpreter and a hand-written closed form evaluate the same formula in a
few float64 operations, in a different order at most, so values, gradients and Hessians
agree to a few ulp: 1e-14 relative (floored at 1). A nonlinear form that equals a linear
law (a quadratic potential, a command-1 matrix, a linear force) gives F_K, F_B equal to
K·e, B·de to rounding of a short sum, and the laws then differ only by that rounding passed
through J, I and the solves: 1e-12 relative (cases.close, floored at 1 SI unit). The
closed-loop identity solves with I(q) and J: 1e-9 (cases.RTOL).
"""

from types import SimpleNamespace

import numpy as np
import pytest

from support import holdref
from support.cases import ROOT, close
from support.arms import random_x0, states
from impgen.arm import model as model_mod
from impgen.verify import reference as ref, refexpr
from impgen.spec import read as spec_mod
from impgen.spec.description import Command, Expression, Nonlinear

A, B_, C = 0.7, -0.4, 1.3  # the point e (and de) of the closed-form table
K_CMD = 2.5  # the command k
TIGHT = 1e-14


def _z(*entries):
    """3×3 symmetric matrix from {(i, j): value}."""
    h = np.zeros((3, 3))
    for (i, j), v in entries:
        h[i, j] = h[j, i] = v
    return h


def _g(*entries):
    g = np.zeros(3)
    for i, v in entries:
        g[i] = v
    return g


a, b, c, k = A, B_, C, K_CMD
r2 = a * a + b * b
s_ab, c_ab = np.sin(a * b), np.cos(a * b)
# text: (value, gradient, Hessian) with respect to e = (a, b, c), written out by hand
CLOSED = {
    "3.5": (3.5, _g(), _z()),
    "e[1]": (b, _g((1, 1.0)), _z()),
    "k": (k, _g(), _z()),
    "e[0] + e[1]": (a + b, _g((0, 1), (1, 1)), _z()),
    "e[0] - 2*e[2]": (a - 2 * c, _g((0, 1), (2, -2)), _z()),
    "e[0]*e[1]": (a * b, _g((0, b), (1, a)), _z(((0, 1), 1.0))),
    "e[0]/e[1]": (a / b, _g((0, 1 / b), (1, -a / b**2)),
                  _z(((0, 1), -1 / b**2), ((1, 1), 2 * a / b**3))),
    "-e[2]": (-c, _g((2, -1)), _z()),
    "+e[2]": (c, _g((2, 1)), _z()),
    "e[0]**3": (a**3, _g((0, 3 * a**2)), _z(((0, 0), 6 * a))),
    "e[2]**-2": (c**-2, _g((2, -2 * c**-3)), _z(((2, 2), 6 * c**-4))),
    "e[2]**0.5": (c**0.5, _g((2, 0.5 * c**-0.5)), _z(((2, 2), -0.25 * c**-1.5))),
    "e[2]**(1/3)": (c**(1 / 3), _g((2, c**(-2 / 3) / 3)), _z(((2, 2), -2 / 9 * c**(-5 / 3)))),
    "e[0]**0": (1.0, _g(), _z()),
    "e[0]**1": (a, _g((0, 1)), _z()),
    "sqrt(e[2])": (np.sqrt(c), _g((2, 0.5 / np.sqrt(c))), _z(((2, 2), -0.25 * c**-1.5))),
    "exp(e[0])": (np.exp(a), _g((0, np.exp(a))), _z(((0, 0), np.exp(a)))),
    "log(e[2])": (np.log(c), _g((2, 1 / c)), _z(((2, 2), -1 / c**2))),
    "sin(e[0])": (np.sin(a), _g((0, np.cos(a))), _z(((0, 0), -np.sin(a)))),
    "cos(e[0])": (np.cos(a), _g((0, -np.sin(a))), _z(((0, 0), -np.cos(a)))),
    "tan(e[0])": (np.tan(a), _g((0, 1 / np.cos(a)**2)),
                  _z(((0, 0), 2 * np.sin(a) / np.cos(a)**3))),
    "tanh(e[1])": (np.tanh(b), _g((1, 1 / np.cosh(b)**2)),
                   _z(((1, 1), -2 * np.tanh(b) / np.cosh(b)**2))),
    "atan(e[2])": (np.arctan(c), _g((2, 1 / (1 + c * c))),
                   _z(((2, 2), -2 * c / (1 + c * c)**2))),
    "atan2(e[1], e[0])": (np.arctan2(b, a), _g((0, -b / r2), (1, a / r2)),
                          _z(((0, 0), 2 * a * b / r2**2), ((0, 1), (b * b - a * a) / r2**2),
                             ((1, 1), -2 * a * b / r2**2))),
    "abs(e[1])": (-b, _g((1, -1)), _z()),
    "abs(e[0])": (a, _g((0, 1)), _z()),
    "min(e[0], e[1], e[2])": (b, _g((1, 1)), _z()),
    "max(e[0], e[1], e[2])": (c, _g((2, 1)), _z()),
    "min(e[0]**2, e[2])": (a * a, _g((0, 2 * a)), _z(((0, 0), 2.0))),
    "k*e[0]**2*e[1]": (k * a * a * b, _g((0, 2 * k * a * b), (1, k * a * a)),
                       _z(((0, 0), 2 * k * b), ((0, 1), 2 * k * a))),
    "sin(e[0]*e[1])": (s_ab, _g((0, c_ab * b), (1, c_ab * a)),
                       _z(((0, 0), -s_ab * b * b), ((0, 1), c_ab - s_ab * a * b),
                          ((1, 1), -s_ab * a * a))),
    "exp(-e[2]**2/k)": (np.exp(-c * c / k), _g((2, -2 * c / k * np.exp(-c * c / k))),
                        _z(((2, 2), (4 * c * c / k**2 - 2 / k) * np.exp(-c * c / k)))),
}


def near(x, y, tol=TIGHT):
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    return np.linalg.norm(x - y) <= tol * max(1.0, np.linalg.norm(y))


@pytest.mark.parametrize("text", list(CLOSED))
def test_value_gradient_hessian_match_closed_forms(text):
    want_v, want_g, want_h = CLOSED[text]
    env = {"e": np.array([A, B_, C]), "k": K_CMD}
    v, g, h = refexpr.hessian(text, env, "e")
    assert near(v, want_v) and near(g, want_g) and near(h, want_h), (v, g, h)
    assert refexpr.value(text, env) == v
    v2, g2 = refexpr.gradient(text, env, "e")
    assert v2 == v and np.array_equal(g2, g)
    # the same text in de, differentiated with respect to de; e is then a constant
    de_text = text.replace("e[", "de[")
    env = {"e": np.array([9.0, 9.0, 9.0]), "de": np.array([A, B_, C]), "k": K_CMD}
    assert np.array_equal(refexpr.hessian(de_text, env, "de")[1], g)
    assert not np.any(refexpr.hessian(de_text, env, "e")[1])


def test_ties_take_the_documented_branch():
    env = {"e": np.array([0.0, 2.0, 2.0])}
    assert np.array_equal(refexpr.gradient("abs(e[0])", env, "e")[1], np.zeros(3))
    # min/max at a tie: the first argument's derivatives
    assert np.array_equal(refexpr.gradient("min(e[1], e[2])", env, "e")[1], [0, 1, 0])
    assert np.array_equal(refexpr.gradient("max(e[2], e[1])", env, "e")[1], [0, 0, 1])
    assert np.array_equal(refexpr.gradient("min(3*e[1], e[2] + 4)", env, "e")[1], [0, 3, 0])


def test_powers_are_numpy_powers_and_domains_give_nan_or_inf():
    env = {"e": np.array([-2.0, 0.0, 1.7])}
    for p in (2, 3, -1, 0.5, 2.5, 1 / 3):
        text = f"e[2]**({p!r})"
        assert refexpr.value(text, env) == np.float64(1.7) ** np.float64(p)
    assert np.isnan(refexpr.value("e[0]**0.5", env))
    assert np.isnan(refexpr.value("log(e[0])", env))
    assert np.isnan(refexpr.value("sqrt(e[0])", env))
    assert refexpr.value("1/e[1]", env) == np.inf
    _, g = refexpr.gradient("e[1]**2", env, "e")  # 2·0**1 = 0, no 0·inf
    assert np.array_equal(g, [0, 0, 0])
    assert np.array_equal(refexpr.hessian("e[1]**1", env, "e")[2], np.zeros((3, 3)))


@pytest.mark.parametrize("text", [
    "__import__('os').system('true')", "e.real", "e[0:2]", "e[-1]", "e[k]", "x[0]", "e",
    "sin", "e[0] if k else 1", "lambda: 1", "'text'", "f'{k}'", "[e[0]]", "e[0] < 1",
    "e[0] and 1", "e[0]**k", "e[0]**e[1]", "2**sin(1)", "pow(e[0], 2)", "sin(e[0], 1)",
    "atan2(e[0])", "min(e[0])", "sin(x=e[0])", "sum(e)", "True", "1j", "1e999", "(k := 1)",
    "e[0]; e[1]", "", "((" * 300 + "1" + "))" * 300, "1+" * 6000 + "1",
])
def test_constructs_outside_the_grammar_are_refused(text):
    with pytest.raises(refexpr.ExpressionError):
        refexpr.value(text, {"e": np.zeros(3), "k": 1.0})


def test_missing_names_and_indices_are_refused_at_evaluation():
    for text, env in (("k", {}), ("e[3]", {"e": np.zeros(3)}), ("de[0]", {"e": np.zeros(3)})):
        with pytest.raises(refexpr.ExpressionError):
            refexpr.value(text, env)
    with pytest.raises(refexpr.ExpressionError):
        refexpr.gradient("e[0]", {"e": np.zeros(1)}, "k")


def test_names_and_variables():
    text = "f_max*tanh(k_scale*400*e[0]/f_max) + de[1]*atan2(e[1], 2)"
    assert refexpr.names(text) == {"f_max", "k_scale"}
    assert refexpr.variables(text) == {"e", "de"}
    assert refexpr.names("e[0]**2") == frozenset()


# ---------------------------------------------------------------- the reference's laws

ARMS = ("planar2", "ur5", "panda")  # the quick tier: planar2
LAWS = ("stiffness", "damping", "stiffness_damping", "impedance")
ARGS = ("q", "qd", "x0", "v0", "f_int")
AGREE = 1e-12


def _exprs(texts):
    return tuple(Expression(t, i + 1) for i, t in enumerate(texts))


def _quadratic(matrix, var):
    """0.5·Σ_ij A_ij·var_i·var_j as text, the floats written exactly (repr)."""
    m = len(matrix)
    return "0.5*(" + " + ".join(f"{float(matrix[i, j])!r}*{var}[{i}]*{var}[{j}]"
                                 for i in range(m) for j in range(m) if matrix[i, j]) + ")"


def _linear(matrix, var):
    m = len(matrix)
    return [" + ".join(f"{float(matrix[i, j])!r}*{var}[{j}]" for j in range(m)) for i in range(m)]


@pytest.fixture(scope="module", params=[ARMS[0]] + [pytest.param(a, marks=pytest.mark.slow)
                                                      for a in ARMS[1:]])
def arm(request):
    spec = spec_mod.load(ROOT / "specs" / f"{request.param}.yaml")
    return SimpleNamespace(name=request.param, spec=spec, model=model_mod.build(spec))


def _params(arm, **changes):
    imp = arm.spec.impedance
    base = dict(M=imp.M, B=imp.B, K=imp.K, gravity_compensation=arm.spec.gravity_compensation,
                null_space=arm.spec.null_space, singular_threshold=arm.spec.singular_threshold,
                hold_damping=holdref.damping(arm.spec, arm.model))
    return SimpleNamespace(**{**base, **changes})


def _spd(rng, m, scale):
    a = rng.normal(size=(m, m))
    return scale * (a @ a.T / m + np.eye(m))


def _inputs(arm, rng, q, qd):
    md = arm.model
    return dict(q=q, qd=qd, x0=random_x0(rng, md.task, ref.task_x(md, q)),
                v0=rng.normal(size=md.m), f_int=rng.normal(size=md.m))


def _forms(K, B):
    """Nonlinear (K, B, commands, c) pairs that must act exactly as the matrices K, B."""
    scale = (Command("k_scale", 1.0, 0.0, 4.0),)
    return {
        "potential": (Nonlinear("potential", _exprs([_quadratic(K, "e")])),
                      Nonlinear("dissipation", _exprs([_quadratic(B, "de")])), (), None),
        "force": (Nonlinear("force", _exprs(_linear(K, "e"))),
                  Nonlinear("force", _exprs(_linear(B, "de"))), (), None),
        "matrix": (Nonlinear("matrix", _exprs([f"k_scale*{float(x)!r}" for x in K.ravel()])),
                   Nonlinear("matrix", _exprs([f"{float(x)!r}/k_scale" for x in B.ravel()])),
                   scale, np.ones(1)),
        "matrix default": (Nonlinear("matrix",
                                     _exprs([f"k_scale*{float(x)!r}" for x in K.ravel()])),
                           B, scale, None),
    }


@pytest.mark.parametrize("form", ["potential", "force", "matrix", "matrix default"])
def test_nonlinear_forms_equal_to_linear_give_the_linear_laws(arm, form):
    """Quadratic P and D, linear forces and command-1 matrices: every law as with K, B."""
    md = arm.model
    rng = np.random.default_rng([21, ARMS.index(arm.name)])
    K, B = _spd(rng, md.m, 300.0), _spd(rng, md.m, 20.0)
    linear = _params(arm, K=K, B=B)
    nk, nb, commands, c = _forms(K, B)[form]
    nonlinear = _params(arm, K=nk, B=nb, commands=commands)
    for q, qd in states(rng, md.n, count=4):
        inputs = _inputs(arm, rng, q, qd)
        e = ref.task_error(md, inputs["x0"], q)
        assert close(ref.stiffness_force(nonlinear, e, c), K @ e, AGREE)
        assert close(ref.damping_force(nonlinear, inputs["v0"], c), B @ inputs["v0"], AGREE)
        assert close(ref.local_stiffness(nonlinear, e, c), K, AGREE)
        assert close(ref.local_damping(nonlinear, inputs["v0"], c), B, AGREE)
        for law in LAWS:
            want, want_status = getattr(ref, law)(md, linear, *(inputs[k] for k in ARGS))
            got, status = getattr(ref, law)(md, nonlinear, *(inputs[k] for k in ARGS), c=c)
            assert status == want_status == ref.STATUS_OK, (law, status, want_status)
            assert close(got, want, AGREE), (law, form)


def test_linear_specs_ignore_c(arm):
    """No commands: c absent, None or empty gives bit for bit the same torque."""
    md = arm.model
    rng = np.random.default_rng(22)
    params = _params(arm)
    q, qd = states(rng, md.n, count=1)[0]
    inputs = _inputs(arm, rng, q, qd)
    for law in LAWS:
        tau, status = getattr(ref, law)(md, params, *(inputs[k] for k in ARGS))
        for c in (None, np.zeros(0)):
            again = getattr(ref, law)(md, params, *(inputs[k] for k in ARGS), c=c)
            assert np.array_equal(again[0], tau) and again[1] == status


# the issue's example: P(e) with a command-scaled quadratic part and a quartic x-term
POTENTIAL = "0.5*k_scale*(400*e[0]**2 + 100*e[1]**2) + 2000*e[0]**4"
SCALE = (Command("k_scale", 1.0, 0.0, 4.0),)


def test_potential_force_local_stiffness_and_energy_closed_form():
    params = SimpleNamespace(K=Nonlinear("potential", _exprs([POTENTIAL])),
                             M=np.diag([1.5, 2.0]), commands=SCALE)
    e, v = np.array([0.03, -0.2]), np.array([0.4, -1.1])
    for c in (None, [1.0], [2.5]):
        s = 1.0 if c is None else c[0]
        force = [s * 400 * e[0] + 8000 * e[0] ** 3, s * 100 * e[1]]
        assert near(ref.stiffness_force(params, e, c), force)
        assert near(ref.local_stiffness(params, e, c),
                    np.diag([s * 400 + 24000 * e[0] ** 2, s * 100]))
        energy = (0.5 * s * (400 * e[0] ** 2 + 100 * e[1] ** 2) + 2000 * e[0] ** 4
                  + 0.5 * (1.5 * v[0] ** 2 + 2.0 * v[1] ** 2))
        assert near(ref.target_energy(params, e, v, c), energy)
    matrix = SimpleNamespace(K=np.array([[300.0, 20.0], [20.0, 100.0]]), M=np.eye(2))
    assert near(ref.target_energy(matrix, e, v), 0.5 * e @ matrix.K @ e + 0.5 * v @ v)
    force = SimpleNamespace(K=Nonlinear("force", _exprs(["e[0]", "e[1]"])), M=np.eye(2))
    with pytest.raises(ValueError):
        ref.target_energy(force, e, v)


F_MAX = (Command("f_max", 20.0, 1.0, None),)
SPRING = Nonlinear("force", _exprs([f"f_max*tanh(400*e[{i}]/f_max)" for i in range(2)]))


def test_force_limited_spring_saturates_at_f_max():
    params = SimpleNamespace(K=SPRING, commands=F_MAX)
    small = np.array([1e-4, -2e-4])
    assert near(ref.stiffness_force(params, small), 20.0 * np.tanh(400 * small / 20.0))
    assert close(ref.stiffness_force(params, small), 400 * small, 1e-5)  # 400·e·(1 − (20e)²/3)
    assert near(ref.local_stiffness(params, np.zeros(2)), 400 * np.eye(2))
    far = np.array([1e4, -1e4])  # 400·e/f_max >= 400: tanh is 1 to the last bit
    for c, f_max in ((None, 20.0), ([5.0], 5.0), ([1e4], 1e4)):
        assert np.array_equal(ref.stiffness_force(params, far, c), [f_max, -f_max]), c
        assert np.array_equal(ref.local_stiffness(params, far, c), np.zeros((2, 2)))
        knee = np.full(2, f_max / 400)  # where the linear spring would reach f_max
        assert near(ref.stiffness_force(params, knee, c), f_max * np.tanh(1.0) * np.ones(2))


def test_force_limited_spring_in_the_stiffness_law():
    """planar2 without gravity compensation, target 5 m away: tau = Jᵀ·(±f_max)."""
    spec = spec_mod.load(ROOT / "specs" / "planar2.yaml")
    md = model_mod.build(spec)
    params = SimpleNamespace(K=SPRING, commands=F_MAX, gravity_compensation=False)
    q = np.array([0.4, 0.9])
    x0 = ref.task_x(md, q) + np.array([5.0, -5.0])
    for c, f_max in ((None, 20.0), ([7.0], 7.0)):
        tau, status = ref.stiffness(md, params, q, None, x0, None, None, c=c)
        assert status == ref.STATUS_OK
        assert close(tau, ref.jacobian(md, q).T @ [f_max, -f_max], AGREE)


def test_nonlinear_impedance_follows_the_nonlinear_target(arm):
    """Eq. (14) under the reference's eq. (15) torque: J·qdd + G = M⁻¹(F_K + F_B + F_int)
    with F_K = ∂P/∂e and F_B = ∂D/∂de (square planar2 and UR5, redundant Panda)."""
    md = arm.model
    rng = np.random.default_rng([23, ARMS.index(arm.name)])
    m = md.m
    quartic = " + ".join(f"{100.0 * (i + 1)}*e[{i}]**4" for i in range(m))
    potential = f"0.5*k_scale*({_quadratic(_spd(rng, m, 300.0), 'e')}) + {quartic}"
    dissipation = " + ".join(f"{5.0 + i}*de[{i}]**2 + de[{i}]**4" for i in range(m))
    params = _params(arm, K=Nonlinear("potential", _exprs([potential])),
                     B=Nonlinear("dissipation", _exprs([dissipation])), commands=SCALE)
    checked = 0
    for q, qd in states(rng, md.n, count=6):
        inputs = _inputs(arm, rng, q, qd)
        c = [rng.uniform(0.0, 4.0)]
        tau, status = ref.impedance(md, params, *(inputs[k] for k in ARGS), c=c)
        if status == ref.STATUS_SINGULAR:
            continue
        assert status == ref.STATUS_OK
        J = ref.jacobian(md, q)
        e, de = ref.task_error(md, inputs["x0"], q), inputs["v0"] - J @ qd
        force = (ref.stiffness_force(params, e, c) + ref.damping_force(params, de, c)
                 + inputs["f_int"])
        de_closed = np.array([2 * (5.0 + i) * de[i] + 4 * de[i] ** 3 for i in range(m)])
        assert near(ref.damping_force(params, de, c), de_closed, 1e-13)
        qdd = ref.forward_dynamics(md, q, qd, tau, inputs["f_int"])
        lhs = J @ qdd + ref.jdot_qd(md, q, qd)
        assert close(lhs, np.linalg.solve(params.M, force)), (lhs,)
        checked += 1
    assert checked >= 4


# ---------------------------------------------------------------- statuses

def _flipped(md, q, x0):
    """x0 with its orientation 180° − 1e-4 rad from the tool's (ORIENTATION_FLIP)."""
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    half = (np.pi - 1e-4) / 2
    rot = ref.rot_from_quat(np.concatenate([[np.cos(half)], np.sin(half) * axis]))
    return np.concatenate([x0[:3], ref.quat_from_rot(rot @ ref.tool_frame(md, q)[:3, :3])])


def _status_params(arm, rng):
    """K a command matrix (k_scale in [0, 4]), run-time M and B checked as the C checks."""
    m = arm.model.m
    K = _spd(rng, m, 300.0)
    return _params(arm, K=Nonlinear("matrix", _exprs([f"k_scale*{float(x)!r}" for x in K.ravel()])),
                   B=_spd(rng, m, 20.0), M=_spd(rng, m, 2.0), commands=SCALE,
                   runtime=("M", "B"))


def test_bad_command_and_its_rank(arm):
    """BAD_COMMAND below NONFINITE_INPUT and the x0 statuses, above BAD_IMPEDANCE and
    SINGULAR; every status but OK and SINGULAR returns the hold."""
    md = arm.model
    rng = np.random.default_rng([24, ARMS.index(arm.name)])
    params = _status_params(arm, rng)
    q, qd = states(rng, md.n, count=1)[0]
    base = dict(_inputs(arm, rng, q, qd), c=np.array([1.7]))
    skew = params.B.copy()
    skew[0, 1] += 0.1 * np.abs(skew).max()
    D = holdref.damping(arm.spec, md)
    cases = [("in range", {}, ref.STATUS_OK), ("at max", {"c": [4.0]}, ref.STATUS_OK),
             ("at min", {"c": [0.0]}, ref.STATUS_OK),
             ("above max", {"c": [4.0 + 1e-12]}, ref.STATUS_BAD_COMMAND),
             ("below min", {"c": [-1e-300]}, ref.STATUS_BAD_COMMAND),
             ("c NaN", {"c": [np.nan]}, ref.STATUS_NONFINITE_INPUT),
             ("c inf", {"c": [np.inf]}, ref.STATUS_NONFINITE_INPUT),
             ("bad c, NaN v0", {"c": [5.0], "v0": np.full(md.m, np.nan)},
              ref.STATUS_NONFINITE_INPUT),
             ("bad c, NaN q", {"c": [5.0], "q": np.full(md.n, np.nan)},
              ref.STATUS_NONFINITE_INPUT),
             ("bad c, B not symmetric", {"c": [5.0], "B": skew}, ref.STATUS_BAD_COMMAND),
             ("B not symmetric", {"B": skew}, ref.STATUS_BAD_IMPEDANCE),
             ("B indefinite", {"B": np.diag([1.0] * (md.m - 1) + [-1e-3])},
              ref.STATUS_BAD_IMPEDANCE),
             ("B zero", {"B": np.zeros((md.m, md.m))}, ref.STATUS_OK)]
    if md.task == "pose":
        bad_quat = base["x0"].copy()
        bad_quat[3:] *= 1.01
        cases += [("bad c, bad quaternion", {"c": [5.0], "x0": bad_quat},
                   ref.STATUS_BAD_QUATERNION),
                  ("bad c, flip", {"c": [5.0], "x0": _flipped(md, q, base["x0"])},
                   ref.STATUS_ORIENTATION_FLIP)]
    for law in ("stiffness_damping", "impedance"):
        law_cases = cases + ([("M zero", {"M": np.zeros((md.m, md.m))},
                               ref.STATUS_BAD_IMPEDANCE),
                              ("bad c, M zero", {"c": [5.0], "M": np.zeros((md.m, md.m))},
                               ref.STATUS_BAD_COMMAND)] if law == "impedance" else [])
        for label, change, want in law_cases:
            values = dict(base, **change)
            p = SimpleNamespace(**{**vars(params), **{k: values[k] for k in "MB"
                                                      if k in change}})
            tau, status = getattr(ref, law)(md, p, *(values[k] for k in ARGS), c=values["c"])
            assert status == want, (arm.name, law, label, status)
            if want == ref.STATUS_OK:
                continue
            if np.all(np.isfinite(values["q"])):
                hold = holdref.expected(law, params.gravity_compensation, D,
                                        ref.gravity_torque(md, q), qd)
            else:
                hold = np.zeros(md.n)
            assert np.array_equal(tau, hold), (law, label)
    # damping reads neither K nor c: a bad command is not its concern, a bad B is
    assert ref.damping(md, params, *(base[k] for k in ARGS), c=[5.0])[1] == ref.STATUS_OK
    p = SimpleNamespace(**{**vars(params), "B": skew})
    assert ref.damping(md, p, *(base[k] for k in ARGS), c=[1.0])[1] == ref.STATUS_BAD_IMPEDANCE
    with pytest.raises(ValueError):
        ref.stiffness(md, params, *(base[k] for k in ARGS), c=[1.0, 2.0])


def test_bad_command_outranks_singular_and_the_fallback_is_nonlinear():
    """planar2 stretched straight (q = 0, J singular): BAD_COMMAND, then BAD_IMPEDANCE,
    then SINGULAR, whose fallback is eqs. (4)+(7) with F_K, F_B plus C + V + S."""
    spec = spec_mod.load(ROOT / "specs" / "planar2.yaml")
    arm = SimpleNamespace(name="planar2", spec=spec, model=model_mod.build(spec))
    md = arm.model
    rng = np.random.default_rng(25)
    params = _status_params(arm, rng)
    params.B = Nonlinear("dissipation", _exprs(["10*de[0]**2 + 3*de[1]**4 + de[0]*de[1]"]))
    params.runtime = ("M",)
    q, qd = np.zeros(2), rng.normal(size=2)
    inputs = _inputs(arm, rng, q, qd)
    args = [inputs[k] for k in ARGS]
    tau, status = ref.impedance(md, params, *args, c=[2.0])
    assert status == ref.STATUS_SINGULAR
    sd, _ = ref.stiffness_damping(md, params, *args, c=[2.0])
    rest = ref.gravity_torque(md, q) + ref.bias(md, q, qd) + ref.friction(md, qd)
    assert close(tau, sd - ref.gravity_torque(md, q) + rest, AGREE)
    J = ref.jacobian(md, q)
    e, de = ref.task_error(md, inputs["x0"], q), inputs["v0"] - J @ qd
    F_B = np.array([20 * de[0] + de[1], 12 * de[1] ** 3 + de[0]])
    assert close(sd - ref.gravity_torque(md, q), J.T @ (ref.stiffness_force(params, e, [2.0])
                                                         + F_B), AGREE)
    assert ref.impedance(md, params, *args, c=[4.5])[1] == ref.STATUS_BAD_COMMAND
    bad_m = SimpleNamespace(**{**vars(params), "M": np.diag([1.0, -1.0])})
    assert ref.impedance(md, bad_m, *args, c=[2.0])[1] == ref.STATUS_BAD_IMPEDANCE
    assert ref.impedance(md, bad_m, *args, c=[4.5])[1] == ref.STATUS_BAD_COMMAND


def test_open_command_range_and_defaults():
    spec = spec_mod.load(ROOT / "specs" / "planar2.yaml")
    md = model_mod.build(spec)
    params = SimpleNamespace(K=SPRING, commands=F_MAX, gravity_compensation=True)
    q = np.array([0.4, 0.9])
    x0 = ref.task_x(md, q) + 0.01
    assert ref.stiffness(md, params, q, None, x0, None, None, c=[1e300])[1] == ref.STATUS_OK
    assert ref.stiffness(md, params, q, None, x0, None, None, c=[0.5])[1] == \
        ref.STATUS_BAD_COMMAND
    default = ref.stiffness(md, params, q, None, x0, None, None)
    assert default[1] == ref.STATUS_OK
    assert np.array_equal(default[0], ref.stiffness(md, params, q, None, x0, None, None,
                                                    c=[20.0])[0])


def test_runtime_gain_check_boundaries():
    """BAD_IMPEDANCE in the reference, at the documented 1e-5·max(A_ii) margins (by
    eigenvalues here, by LDLᵀ in the C): asymmetry, indefiniteness of B, K, and M."""
    spec = spec_mod.load(ROOT / "specs" / "planar2.yaml")
    md = model_mod.build(spec)
    q, qd = np.array([0.4, 0.9]), np.array([0.3, -0.2])
    x0, v0, f_int = ref.task_x(md, q) + 0.01, np.zeros(2), np.zeros(2)

    def status(**gains):
        params = SimpleNamespace(**{"M": np.eye(2), "B": np.eye(2), "K": np.eye(2), **gains},
                                 runtime=("M", "B", "K"), gravity_compensation=True)
        return ref.impedance(md, params, q, qd, x0, v0, f_int)[1]

    s = 100.0
    for off, ok in ((0.9e-5 * s, True), (1.1e-5 * s, False)):
        a = np.array([[s, 0.0], [off, 50.0]])
        assert (status(K=a) == ref.STATUS_OK) == ok, off
    for low, ok in ((-0.9e-5 * s, True), (-1.1e-5 * s, False)):
        a = np.diag([s, low])
        assert (status(K=a) == ref.STATUS_OK) == ok
        assert (status(B=a.ravel()) == ref.STATUS_OK) == ok  # row-major, as the C takes it
    assert status(K=np.zeros((2, 2))) == ref.STATUS_OK  # firmware may fade K out
    assert status(M=np.zeros((2, 2))) == ref.STATUS_BAD_IMPEDANCE
    assert status(M=np.diag([1.0, 1e-3])) == ref.STATUS_OK
    assert status(M=np.diag([1.0, -1e-9])) == ref.STATUS_BAD_IMPEDANCE
