"""Symbolic quantities (impgen.arm.dynamics through impgen.law.quantities) against the
independent numpy reference, and physics identities of the symbolic path."""

import casadi as cs
import numpy as np
import pytest

from support.arms import states
from support.cases import arm_cases, close, random_case_spec, vec
from impgen.arm import model as model_mod
from impgen.verify import reference as ref
from impgen.spec import read as spec_mod
from impgen.law import quantities


def _load(path):
    return model_mod.build(spec_mod.load(path))


@pytest.fixture(params=arm_cases(), scope="module")
def arm(request, tmp_path_factory):
    kind, what = request.param
    path = what if kind == "ex" else random_case_spec(what, tmp_path_factory.mktemp("dyn"))
    md = _load(path)
    return md, quantities(md)


def test_quantities_match_reference(arm):
    md, fns = arm
    rng = np.random.default_rng(7)
    for q, qd in states(rng, md.n):
        T = ref.tool_frame(md, q)
        p, R = fns["fk"](q)
        assert close(p, T[:3, 3]) and close(R, T[:3, :3])
        assert close(fns["J"](q), ref.jacobian(md, q))
        assert close(fns["G"](q, qd), ref.jdot_qd(md, q, qd))
        assert close(fns["I"](q), ref.mass_matrix(md, q))
        assert close(vec(fns["C"](q, qd)), ref.bias(md, q, qd))
        assert close(vec(fns["S"](q)), ref.gravity_torque(md, q))
        assert close(vec(fns["V"](qd)), ref.friction(md, qd))
        x_sym, x_ref = vec(fns["x"](q)), ref.task_x(md, q)
        assert close(x_sym, x_ref)
        tau, f = rng.normal(size=md.n), rng.normal(size=md.m)
        assert close(vec(fns["qdd"](q, qd, tau, f)), ref.forward_dynamics(md, q, qd, tau, f))


def test_inertia_spd_and_power_identity(arm):
    """I(q) SPD; qdᵀ·İ·qd = 2·qdᵀ·C(q, qd) (the contraction of İ − 2C skew-symmetric),
    with İ from CasADi's own directional derivative of the CRBA expression."""
    md, fns = arm
    q, qd = cs.SX.sym("q", md.n), cs.SX.sym("qd", md.n)
    I_dot = cs.Function("Id", [q, qd], [cs.jtimes(fns["I"](q), q, qd)])
    rng = np.random.default_rng(8)
    for qv, qdv in states(rng, md.n):
        Iq = np.array(fns["I"](qv), dtype=float)
        assert np.allclose(Iq, Iq.T, rtol=0, atol=1e-12 * np.abs(Iq).max())
        assert np.linalg.eigvalsh(Iq).min() > 0
        lhs = float(qdv @ np.array(I_dot(qv, qdv), dtype=float) @ qdv)
        rhs = float(2 * qdv @ vec(fns["C"](qv, qdv)))
        assert abs(lhs - rhs) <= 1e-9 * max(abs(rhs), 1.0)


def test_energy_conserved_unforced(arm):
    """Frictionless, gravity-free, unforced: d/dt (½ qdᵀ I qd) = 0 along the motion."""
    md, fns = arm
    q, qd = cs.SX.sym("q", md.n), cs.SX.sym("qd", md.n)
    # remove friction and gravity from the accelerations: add them back as torques
    qdd = fns["qdd"](q, qd, fns["V"](qd) + fns["S"](q), cs.SX.zeros(md.m))
    energy = 0.5 * cs.mtimes([qd.T, fns["I"](q), qd])
    power = cs.jtimes(energy, cs.vertcat(q, qd), cs.vertcat(qd, qdd))
    fn = cs.Function("P", [q, qd], [power, energy])
    rng = np.random.default_rng(9)
    for qv, qdv in states(rng, md.n):
        p, e = (float(v) for v in fn(qv, qdv))
        assert abs(p) <= 1e-9 * max(e, 1.0)


def test_both_crba_forms_match_reference(arm):
    """The laws keep the cheaper of crba's two off-diagonal forms; each must be right."""
    from impgen.arm import dynamics
    from impgen.arm.kinematics import Arm

    md, _ = arm
    q = cs.SX.sym("q", md.n)
    a = Arm(md, q)
    forms = [cs.Function("I", [q], [form])
             for form in dynamics.crba_forms(a, a.geometric_jacobian())]
    rng = np.random.default_rng(11)
    for qv, _ in states(rng, md.n):
        expect = ref.mass_matrix(md, qv)
        for form in forms:
            assert close(form(qv), expect)


def test_both_mobility_forms_match_reference(arm):
    """W = J·Y·Jᵀ and J·Y·tau0 by the factored CRBA and by the articulated-body recursion,
    in the base frame and in a link frame, against the reference I(q) and J."""
    from impgen.arm import dynamics
    from impgen.arm.kinematics import Arm

    md, _ = arm
    q = cs.SX.sym("q", md.n)
    tau0 = cs.sin(q) * cs.DM(np.linspace(0.5, 2.0, md.n))  # any q-dependent torque
    k = md.n // 2
    base, link = Arm(md, q), Arm(md, q, frame=k)
    fns = []
    for a, in_frame in ((base, False), (link, True)):
        J = a.J_frame if in_frame else a.J
        for W, w0 in dynamics.mobility_forms(a, dynamics.crba(a), tau0, in_frame):
            fns.append(cs.Function("W", [q], [J, W, w0, tau0]))
    rng = np.random.default_rng(12)
    for qv, _ in states(rng, md.n):
        I = ref.mass_matrix(md, qv)
        for i, fn in enumerate(fns):
            J, W, w0, t0 = (np.array(v, dtype=float) for v in fn(qv))
            if i < 2:  # base frame: J itself from the reference
                assert close(J, ref.jacobian(md, qv))
            assert close(W, J @ np.linalg.solve(I, J.T)), i
            assert close(w0, J @ np.linalg.solve(I, t0.ravel())), i
