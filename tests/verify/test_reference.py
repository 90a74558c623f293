"""Tests of impgen.verify.reference: a third, symbolic path (sympy, Euler–Lagrange) on small arms,
physics identities on random arms of 1–8 joints, finite-difference checks of the analytic
derivatives, and the laws' status codes.

Tolerances: reference and sympy evaluate the same functions by different algorithms in
float64, so they agree to rounding amplified by a few hundred operations (1e-10 relative to
max(1, norm)); identities that solve with I(q) or J(q) lose up to cond(I)·cond(J)·eps
(1e-8 relative); central differences with h = 1e-6 carry O(h²) truncation plus
eps/h ≈ 1e-10 rounding error, so they are checked only to 1e-6.
"""

from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
import pytest
import sympy as sp

from support import holdref
from support.cases import close
from impgen.verify import reference as ref
from impgen.arm.model import Body, Model
from impgen.contracts import Task

from support.arms import random_model, random_state

TASKS = ("planar", "planar_pose", "position", "pose")
ARMS = [(n, task) for task in TASKS for n in range(1, 9)]
EXACT, SOLVED, FD = 1e-10, 1e-8, 1e-6


SLOW = pytest.mark.slow  # sympy on three joints, identities on arms past three: seconds each


def tiered_arms(arms):
    """(n, task) pairs as params, the arms of more than 3 joints marked slow."""
    return [pytest.param(n, task, marks=SLOW if n > 3 else ()) for n, task in arms]


def arm(n, task, seed=0, **kw):
    rng = np.random.default_rng([1234, n, TASKS.index(task), seed])
    return random_model(rng, n, task, **kw), rng


def spd(rng, size, scale=1.0):
    a = rng.normal(size=(size, size))
    return scale * (a @ a.T + size * np.eye(size))


def random_params(rng, model, gravity_compensation=True, null_space=None):
    m = model.m
    return dict(K=spd(rng, m, 50.0), B=spd(rng, m, 5.0), M=spd(rng, m, 2.0),
                gravity_compensation=gravity_compensation, null_space=null_space,
                singular_threshold=1e-6)


def random_target(rng, model, q, spread=0.2):
    """x0 near the current task coordinates (unit quaternion for pose)."""
    x = ref.task_x(model, q)
    x0 = x + spread * rng.normal(size=x.size)
    if model.task == "pose":
        x0[3:] /= np.linalg.norm(x0[3:])
    return x0


# ---------------------------------------------------------------- third path: sympy

def symbolic(model):
    """Numeric evaluators of I(q), C·qd and S(q) by Euler–Lagrange on the energies, of the
    tool frame, J and G = J̇·qd (6 rows (v, ω)) of ``model``, all derived with sympy.

    Quantities are polynomials in s_i = sin q_i, c_i = cos q_i (revolute), d_i = q_i
    (prismatic) and v_i = qd_i with exact rational coefficients (the model's floats
    converted exactly), kept reduced modulo s_i² + c_i² − 1 so they stay small; ∂/∂q_i is
    c_i·∂/∂s_i − s_i·∂/∂c_i (revolute) or ∂/∂d_i, and d/dt = Σ_i v_i·∂/∂q_i. The results
    are evaluated term by term with numpy: printing them for ``sympy.lambdify`` took longer
    than deriving them.
    """
    n, rev = model.n, [b.kind == "revolute" for b in model.bodies]
    names = ([f"{'s' if r else 'd'}{i}" for i, r in enumerate(rev)]
             + [f"c{i}" for i, r in enumerate(rev) if r] + [f"v{i}" for i in range(n)])
    ring, *gens = sp.ring(names, sp.QQ)
    x = dict(zip(names, gens))
    v = [x[f"v{i}"] for i in range(n)]
    ideal = [x[f"s{i}"] ** 2 + x[f"c{i}"] ** 2 - 1 for i in range(n) if rev[i]]

    def each(f, a):
        return np.frompyfunc(f, 1, 1)(np.asarray(a, dtype=object))

    def reduce(a):
        return each(lambda p: p.rem(ideal), a) if ideal else a

    def number(c):  # exact: a float is a rational
        return ring(sp.QQ.from_sympy(sp.Rational(float(c))))

    def const(a):
        return each(number, a)

    def dq(p, i):
        if rev[i]:
            s, c = x[f"s{i}"], x[f"c{i}"]
            return c * p.diff(s) - s * p.diff(c)
        return p.diff(x[f"d{i}"])

    def dt(a):  # time derivative of an expression in q alone
        return reduce(sum(each(lambda p: dq(p, i), a) * v[i] for i in range(n)))

    def omega(rot):  # angular velocity (base frame): [ω]× = Ṙ·Rᵀ
        w = reduce(dt(rot) @ rot.T)
        return np.array([w[2, 1], w[0, 2], w[1, 0]], dtype=object)

    t, kinetic, potential = const(np.eye(4)), ring(0), ring(0)
    for i, body in enumerate(model.bodies):
        motion = const(np.eye(4))
        if rev[i]:  # Rodrigues: I + sin q·K + (1 − cos q)·K²
            k = np.cross(body.axis, -np.eye(3))
            motion[:3, :3] += const(k) * x[f"s{i}"] + const(k @ k) * (1 - x[f"c{i}"])
        else:
            motion[:3, 3] = const(body.axis) * x[f"d{i}"]
        t = reduce(t @ const(body.origin) @ motion)
        rot = t[:3, :3]
        pc = reduce(rot @ const(body.com) + t[:3, 3])
        vc, w = dt(pc), omega(rot)
        mass = number(body.mass)
        kinetic += (mass * (vc @ vc) + w @ reduce(rot @ const(body.inertia) @ rot.T) @ w) / 2
        potential -= mass * (const(model.gravity) @ pc)
    kinetic = reduce(kinetic)
    momentum = [kinetic.diff(vi) for vi in v]
    mass_matrix = [[p.diff(vj) for vj in v] for p in momentum]
    cqd = [sum(dq(momentum[i], k) * v[k] for k in range(n)) - dq(kinetic, i) for i in range(n)]
    grav = [dq(potential, i) for i in range(n)]
    tool = reduce(t @ const(model.tool))
    twist = np.concatenate([dt(tool[:3, 3]), omega(tool[:3, :3])])
    jac = [[p.diff(vj) for vj in v] for p in twist]
    gdot = list(dt(twist))  # twist is linear in qd, so J̇·qd = Σ_k ∂twist/∂q_k·qd_k

    def make(polys):
        polys = np.asarray(polys, dtype=object)
        terms = [_term_arrays(p, len(names)) for p in polys.ravel()]

        def f(q, qd=np.zeros(n)):
            values = _ring_values(names, q, qd)
            out = [coef @ np.prod(values ** exps, axis=1) for exps, coef in terms]
            return np.array(out).reshape(polys.shape)
        return f

    return dict(mass=make(mass_matrix), bias=make(cqd), gravity=make(grav), tool=make(tool),
                jacobian=make(jac), jdot=make(gdot))


def _term_arrays(poly, nvars):
    """(exponents (terms × nvars), float coefficients) of a ring polynomial."""
    terms = poly.terms() or [((0,) * nvars, 0)]
    return (np.array([e for e, _ in terms], dtype=float),
            np.array([float(c) for _, c in terms]))


def _ring_values(names, q, qd):
    """Values of the ring generators s_i, c_i, d_i, v_i at (q, qd)."""
    get = {"s": lambda i: np.sin(q[i]), "c": lambda i: np.cos(q[i]), "d": lambda i: q[i],
           "v": lambda i: qd[i]}
    return np.array([get[name[0]](int(name[1:])) for name in names])


ROWS = {"planar": [0, 1], "planar_pose": [0, 1, 5], "position": [0, 1, 2], "pose": range(6)}


@pytest.mark.parametrize("n, task, kinds", [
    (1, "planar", "R"), (2, "planar_pose", "RP"), pytest.param(3, "planar", "RRR", marks=SLOW),
    (1, "position", "P"), pytest.param(3, "position", "RPR", marks=SLOW),
    pytest.param(2, "pose", "RR", marks=SLOW),
    pytest.param(3, "pose", "PRR", marks=SLOW),
])
def test_against_sympy_euler_lagrange(n, task, kinds):
    model, rng = arm(n, task, kinds=kinds)
    f = symbolic(model)
    rows = list(ROWS[task])
    for _ in range(4):
        q, qd, _ = random_state(rng, n)
        assert close(ref.mass_matrix(model, q), f["mass"](q), EXACT)
        assert close(ref.bias(model, q, qd), np.ravel(f["bias"](q, qd)), EXACT)
        assert close(ref.gravity_torque(model, q), np.ravel(f["gravity"](q)), EXACT)
        assert close(ref.tool_frame(model, q), f["tool"](q), EXACT)
        assert close(ref.jacobian(model, q), np.asarray(f["jacobian"](q), dtype=float)[rows],
                     EXACT)
        assert close(ref.jdot_qd(model, q, qd), np.ravel(f["jdot"](q, qd))[rows], EXACT)


# ---------------------------------------------------------------- identities

@pytest.mark.parametrize("n, task", tiered_arms(ARMS))
def test_inertia_spd_and_skew(n, task):
    model, rng = arm(n, task, massless_some=(n % 2 == 0))
    for _ in range(3):
        q, qd, _ = random_state(rng, n)
        inertia = ref.mass_matrix(model, q)
        assert close(inertia, inertia.T, EXACT)
        assert np.linalg.eigvalsh(inertia)[0] > 0
        idot = np.einsum("kij,k->ij", ref.mass_matrix_dq(model, q), qd)
        skew = idot - 2 * ref.coriolis_matrix(model, q, qd)
        assert close(skew + skew.T, np.zeros((n, n)), EXACT * max(1.0, np.linalg.norm(idot)))


@pytest.mark.parametrize("n, task", tiered_arms(ARMS))
def test_forward_dynamics_satisfies_eq14(n, task):
    model, rng = arm(n, task)
    q, qd, _ = random_state(rng, n)
    tau, f_int = rng.normal(size=n), rng.normal(size=model.m)
    qdd = ref.forward_dynamics(model, q, qd, tau, f_int)
    lhs = (ref.mass_matrix(model, q) @ qdd + ref.bias(model, q, qd) + ref.friction(model, qd)
           + ref.gravity_torque(model, q))
    assert close(lhs, tau + ref.jacobian(model, q).T @ f_int, SOLVED)


def _commanded(model, params, q, qd, x0, v0, f_int):
    """a* of eq. (15)."""
    force = (params["K"] @ ref.task_error(model, x0, q)
             + params["B"] @ (v0 - ref.jacobian(model, q) @ qd) + f_int)
    return np.linalg.solve(params["M"], force)


def _check_closed_loop(model, params, rng):
    q, qd, _ = random_state(rng, model.n)
    x0, v0, f_int = random_target(rng, model, q), rng.normal(size=model.m), rng.normal(
        size=model.m)
    tau, status = ref.impedance(model, params, q, qd, x0, v0, f_int)
    assert status == ref.STATUS_OK
    qdd = ref.forward_dynamics(model, q, qd, tau, f_int)
    accel = ref.jacobian(model, q) @ qdd + ref.jdot_qd(model, q, qd)
    assert close(accel, _commanded(model, params, q, qd, x0, v0, f_int), SOLVED)
    return q, qd, x0, v0, f_int, tau


@pytest.mark.parametrize("task", TASKS)
def test_impedance_square_follows_target(task):
    model, rng = arm(Task(task).m, task)
    params = random_params(rng, model)
    for _ in range(3):
        _check_closed_loop(model, params, rng)


@pytest.mark.parametrize("n, task", tiered_arms([(n, t) for n, t in ARMS if n > Task(t).m]))
def test_impedance_redundant_follows_target_and_null_space_is_silent(n, task):
    model, rng = arm(n, task)
    null = SimpleNamespace(K=spd(rng, n, 3.0), B=spd(rng, n, 0.5),
                           q_rest=rng.uniform(-1, 1, size=n))
    with_null = random_params(rng, model, null_space=null)
    without = dict(with_null, null_space=None)
    for _ in range(2):
        q, qd, x0, v0, f_int, tau = _check_closed_loop(model, with_null, rng)
        plain, status = ref.impedance(model, without, q, qd, x0, v0, f_int)
        assert status == ref.STATUS_OK
        tau0_part = tau - plain
        assert np.linalg.norm(tau0_part) > 1e-6  # the posture torque does act in the joints
        accel = ref.jacobian(model, q) @ np.linalg.solve(ref.mass_matrix(model, q), tau0_part)
        assert close(accel, np.zeros(model.m), SOLVED)


@pytest.mark.parametrize("n, task", tiered_arms(ARMS))
def test_stiffness_is_zero_at_target_without_gravity(n, task):
    model, rng = arm(n, task, gravity=False)
    params = random_params(rng, model)
    q, qd, _ = random_state(rng, n)
    tau, status = ref.stiffness(model, params, q, qd, ref.task_x(model, q), None, None)
    assert status == ref.STATUS_OK
    assert close(tau, np.zeros(n), EXACT)


@pytest.mark.parametrize("n, task", [(1, "pose"), (3, "planar"), (5, "position"),
                                     (8, "pose"), (7, "planar_pose")])
def test_analytic_derivatives_match_central_differences(n, task):
    model, rng = arm(n, task)
    q, qd, _ = random_state(rng, n)
    h = 1e-6
    steps = np.eye(n) * h
    fd = np.array([(ref.mass_matrix(model, q + s) - ref.mass_matrix(model, q - s)) / (2 * h)
                   for s in steps])
    assert close(ref.mass_matrix_dq(model, q), fd, FD)
    jdot = (ref.jacobian(model, q + h * qd) - ref.jacobian(model, q - h * qd)) / (2 * h)
    assert close(ref.jdot_qd(model, q, qd), jdot @ qd, FD)
    # J is the derivative of the task coordinates (rows with a coordinate: all but pose ω)
    rows = 3 if task == "pose" else model.m
    dx = np.array([(ref.task_x(model, q + s) - ref.task_x(model, q - s))[:rows] / (2 * h)
                   for s in steps]).T
    assert close(ref.jacobian(model, q)[:rows], dx, FD)


# ---------------------------------------------------------------- task error

def _rodrigues(rotvec):
    angle = np.linalg.norm(rotvec)
    if angle == 0:
        return np.eye(3)
    k = np.cross(np.eye(3), rotvec / angle)  # skew matrix of the unit axis
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * (k @ k)


def test_pose_error_is_rotation_vector_of_R0_Rt():
    model, rng = arm(6, "pose")
    for spread in (0.0, 0.1, 1.0, 10.0):
        q, _, _ = random_state(rng, 6)
        x0 = random_target(rng, model, q, spread)
        if rng.uniform() < 0.5:
            x0[3:] = -x0[3:]  # q and −q are the same orientation
        e = ref.task_error(model, x0, q)
        tool = ref.tool_frame(model, q)
        assert close(e[:3], x0[:3] - tool[:3, 3], EXACT)
        assert np.linalg.norm(e[3:]) <= np.pi
        r0 = ref.rot_from_quat(x0[3:])
        assert close(_rodrigues(e[3:]) @ tool[:3, :3], r0, 1e-9)
    x = ref.task_x(model, q)
    assert x[3] >= 0 and abs(np.linalg.norm(x[3:]) - 1) < 1e-14
    assert close(ref.rot_from_quat(x[3:]), ref.tool_frame(model, q)[:3, :3], EXACT)


def test_planar_pose_angle_error_is_wrapped():
    model, rng = arm(3, "planar_pose")
    q, _, _ = random_state(rng, 3)
    x = ref.task_x(model, q)
    for delta in (0.3, -0.3, 3.0, -3.0):
        e = ref.task_error(model, x + np.array([0.1, -0.2, delta + 4 * np.pi]), q)
        assert close(e, [0.1, -0.2, delta], 1e-12)
        assert -np.pi < e[2] <= np.pi


# ---------------------------------------------------------------- status codes

def _all_laws():
    return (ref.stiffness, ref.damping, ref.stiffness_damping, ref.impedance)


def _hold(law, model, params, q, qd):
    """The safe hold as DESIGN.md states it (tests/support/holdref.py)."""
    return holdref.expected(law.__name__, params["gravity_compensation"],
                            params["hold_damping"], ref.gravity_torque(model, q), qd)


def test_nonfinite_input_gives_the_hold_or_zero():
    """A non-finite q or qd: zero torque; another non-finite input: the safe hold."""
    model, rng = arm(3, "position")
    params = dict(random_params(rng, model), hold_damping=rng.uniform(0.5, 2.0, 3))
    q, qd, _ = random_state(rng, 3)
    good = [q, qd, random_target(rng, model, q), np.zeros(3), np.zeros(3)]
    for law in _all_laws():
        assert law(model, params, *good)[1] == ref.STATUS_OK
        for i in (0, 1, 3):
            bad = [a.copy() for a in good]
            bad[i][0] = np.nan if i != 3 else np.inf
            if law is ref.stiffness and i in (1, 3):
                continue  # stiffness reads neither qd nor v0
            tau, status = law(model, params, *bad)
            want = np.zeros(3) if i in (0, 1) else _hold(law, model, params, q, qd)
            assert status == ref.STATUS_NONFINITE_INPUT and np.array_equal(tau, want)
            assert (i in (0, 1)) != bool(np.all(want != 0))


def test_pose_quaternion_and_flip_statuses():
    model, rng = arm(6, "pose")
    params = dict(random_params(rng, model), hold_damping=rng.uniform(0.5, 2.0, 6))
    q, qd, _ = random_state(rng, 6)
    x0 = random_target(rng, model, q)
    args = (q, qd, x0, np.zeros(6), np.zeros(6))
    scaled = x0.copy()
    scaled[3:] *= 1.0005  # within tolerance: normalised, same torque
    for law in (ref.stiffness, ref.stiffness_damping, ref.impedance):
        tau, status = law(model, params, *args)
        assert status == ref.STATUS_OK
        assert close(law(model, params, q, qd, scaled, args[3], args[4])[0], tau, 1e-9)
        for quat in (x0[3:] * 1.01, np.zeros(4)):
            bad = np.concatenate([x0[:3], quat])
            tau, status = law(model, params, q, qd, bad, args[3], args[4])
            assert status == ref.STATUS_BAD_QUATERNION
            assert np.array_equal(tau, _hold(law, model, params, q, qd))
    # damping does not read x0: a bad quaternion there is no concern of it
    assert ref.damping(model, params, q, qd, np.zeros(7), args[3], args[4])[1] == ref.STATUS_OK
    # desired orientation 180° − 1e-4 rad away about a random axis: flagged
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    half = (np.pi - 1e-4) / 2
    rot = ref.rot_from_quat(np.concatenate([[np.cos(half)], np.sin(half) * axis]))
    quat = ref.quat_from_rot(rot @ ref.tool_frame(model, q)[:3, :3])
    flipped = np.concatenate([x0[:3], quat])
    for law in (ref.stiffness, ref.stiffness_damping, ref.impedance):
        tau, status = law(model, params, q, qd, flipped, args[3], args[4])
        assert status == ref.STATUS_ORIENTATION_FLIP
        assert np.array_equal(tau, _hold(law, model, params, q, qd))


def _two_link_planar():
    """Hand-built planar 2R arm with links of 0.5 m along x: singular at q = (0, 0)."""
    def body(name, x):
        origin = np.eye(4)
        origin[0, 3] = x
        return Body(name, "revolute", origin, np.array([0.0, 0, 1]), 1.0, np.array([0.25, 0, 0]),
                    np.diag([0.01, 0.02, 0.02]), 0.0, 0.0, 0.01)
    tool = np.eye(4)
    tool[0, 3] = 0.5
    return Model("two_link", (body("j1", 0.0), body("j2", 0.5)), tool,
                 np.array([0.0, -9.81, 0.0]), "planar")


def test_singular_jacobian_falls_back_to_stiffness_damping_with_inverse_dynamics():
    model = _two_link_planar()
    rng = np.random.default_rng(1234)
    params = dict(random_params(rng, model), gravity_compensation=False,
                  singular_threshold=1e-3)
    qd, x0, v0, f_int = rng.normal(size=2), np.array([0.7, 0.3]), rng.normal(size=2), \
        rng.normal(size=2)
    for q, expect in ((np.zeros(2), ref.STATUS_SINGULAR), (np.array([0.0, 1e-5]),
                      ref.STATUS_SINGULAR), (np.array([0.3, 1.2]), ref.STATUS_OK)):
        tau, status = ref.impedance(model, params, q, qd, x0, v0, f_int)
        assert status == expect
        if expect == ref.STATUS_SINGULAR:
            # gravity_compensation false: neither the stiffness-damping torque nor the
            # fallback of the impedance law adds S(q)
            sd, _ = ref.stiffness_damping(model, params, q, qd, x0, v0, f_int)
            rest = ref.bias(model, q, qd) + ref.friction(model, qd)
            assert close(tau, sd + rest, EXACT)
            with_s, _ = ref.impedance(model, dict(params, gravity_compensation=True), q, qd,
                                      x0, v0, f_int)
            assert close(with_s, tau + ref.gravity_torque(model, q), EXACT)


def test_nonfinite_output_gives_the_hold_or_zero():
    """Overflow: the hold, or zero where the hold overflows too (qd = 1e308)."""
    model, rng = arm(3, "planar_pose")
    q, qd, _ = random_state(rng, 3)
    params = dict(random_params(rng, model), K=1e308 * np.eye(3),
                  hold_damping=rng.uniform(2.0, 3.0, 3))
    x0 = ref.task_x(model, q) + 10.0
    tau, status = ref.stiffness(model, params, q, qd, x0, None, None)
    want = _hold(ref.stiffness, model, params, q, qd)
    assert status == ref.STATUS_NONFINITE_OUTPUT and np.array_equal(tau, want) and want.any()
    tau, status = ref.stiffness_damping(model, params, q, qd, x0, np.zeros(3), None)
    want = _hold(ref.stiffness_damping, model, params, q, qd)
    assert status == ref.STATUS_NONFINITE_OUTPUT and np.array_equal(tau, want) and want.any()
    tau, status = ref.stiffness_damping(model, params, q, np.full(3, 1e308), x0, np.zeros(3),
                                        None)
    assert status == ref.STATUS_NONFINITE_OUTPUT and not tau.any()


def test_status_meanings_cover_every_code():
    codes = [getattr(ref, name) for name in ref.__all__ if name.startswith("STATUS_")
             and name != "STATUS_MEANINGS"]
    assert sorted(codes) == list(range(9)) == sorted(ref.STATUS_MEANINGS)


@dataclass
class _Params:
    K: np.ndarray
    B: np.ndarray
    M: np.ndarray
    gravity_compensation: bool = True
    null_space: object = None
    singular_threshold: float = 1e-3


def test_params_as_object_or_dict_agree():
    model, rng = arm(4, "planar_pose")
    params = random_params(rng, model)
    q, qd, _ = random_state(rng, 4)
    args = (q, qd, random_target(rng, model, q), rng.normal(size=3), rng.normal(size=3))
    obj = _Params(params["K"], params["B"], params["M"])
    for law in _all_laws():
        assert close(law(model, obj, *args)[0], law(model, params, *args)[0], 0)
