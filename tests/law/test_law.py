"""The laws: generated C == CasADi Function == numpy reference, the closed-loop identity
of eq. (15), the static equilibrium of eq. (4), and the run-time status codes."""

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from support.arms import states
from support.cases import arm_cases, close, random_case_spec
from support.compiled import ARGS, Arm
from impgen.verify import reference as ref
from impgen.law import build_laws

pytestmark = pytest.mark.cc


@pytest.fixture(params=arm_cases(), scope="module")
def arm(request, tmp_path_factory):
    kind, what = request.param
    folder = tmp_path_factory.mktemp("law")
    path = what if kind == "ex" else random_case_spec(what, folder)
    return Arm.compiled(path, folder / "gen")


def test_c_equals_casadi_equals_reference(arm):
    rng = np.random.default_rng(11)
    for q, qd in states(rng, arm.model.n, count=6):
        inputs = arm.inputs(rng, q, qd)
        for law in arm.spec.laws:
            tau_c, status_c = arm.call(law, inputs)
            tau_s, status_s = arm.casadi(law, inputs)
            tau_r, status_r = arm.reference(law, inputs)
            assert status_c == status_s == status_r, (law, status_c, status_s, status_r)
            # C and CasADi evaluate the same instruction list, up to the C's own sin/cos
            # (within 2 ulp of libm's) and, for impedance, its pivoted solve against
            # LAPACK's: equal to rounding amplified by the arm's lever arms
            assert close(tau_c, tau_s, rtol=1e-12 if law != "impedance" else 1e-11), law
            assert close(tau_c, tau_r), (law, tau_c, tau_r)


def test_closed_loop_identity(arm):
    """tau from the C impedance law in eq. (14) gives J·qdd + G = a* (eq. 15's promise)."""
    if "impedance" not in arm.spec.laws:
        pytest.skip("arm admits no impedance law")
    md = arm.model
    rng = np.random.default_rng(12)
    checked = 0
    for q, qd in states(rng, md.n, count=8):
        inputs = arm.inputs(rng, q, qd)
        params = arm.params(inputs)
        tau, status = arm.call("impedance", inputs)
        if status == 4:
            continue  # near-singular: the documented fallback, checked elsewhere
        assert status == 0
        qdd = ref.forward_dynamics(md, q, qd, tau, inputs["f_int"])
        J = ref.jacobian(md, q)
        lhs = J @ qdd + ref.jdot_qd(md, q, qd)
        c = inputs.get("c")  # F_K(e) + F_B(de): K·e + B·de for a linear spec
        force = (ref.stiffness_force(params, ref.task_error(md, inputs["x0"], q), c)
                 + ref.damping_force(params, inputs["v0"] - J @ qd, c) + inputs["f_int"])
        assert close(lhs, np.linalg.solve(params.M, force)), (lhs,)
        if md.m < md.n and arm.spec.null_space is not None:
            # the posture torque alone (tau with and without it) moves no end-point
            no_null = SimpleNamespace(**{**vars(params), "null_space": None})
            tau0, _ = ref.impedance(md, no_null, *(inputs[k] for k in ARGS))
            dqdd = np.linalg.solve(ref.mass_matrix(md, q), tau - tau0)
            assert np.linalg.norm(J @ dqdd) <= 1e-9 * max(np.linalg.norm(dqdd), 1.0)
            assert np.linalg.norm(dqdd) > 1e-6  # the posture term is really there
        checked += 1
    assert checked >= 4


def test_stiffness_static_equilibrium(arm):
    """Eq. (4) at X = X0, at rest: the torque balances gravity exactly, so qdd = 0."""
    md = arm.model
    rng = np.random.default_rng(13)
    for q, _ in states(rng, md.n, count=4):
        x0 = ref.task_x(md, q)
        inputs = arm.inputs(rng, q, np.zeros(md.n))
        inputs["x0"] = x0
        tau, status = arm.call("stiffness", inputs)
        assert status == 0
        expected = ref.gravity_torque(md, q) if arm.spec.gravity_compensation else 0
        assert close(tau, expected + np.zeros(md.n))
        if not np.any(md.gravity) or arm.spec.gravity_compensation:
            qdd = ref.forward_dynamics(md, q, np.zeros(md.n), tau, np.zeros(md.m))
            assert np.linalg.norm(qdd) <= 1e-9 * max(1.0, np.linalg.norm(tau))


def test_mobility_and_forward_dynamics_in_c(arm):
    """The plant functions in C against the reference: W = J·I⁻¹·Jᵀ, 1/W_ii, eq. (14), X and
    V, and the building blocks I, C + V + S, S, J and G (prismatic joints and Coulomb
    friction among the random arms; tests/law/test_blocks.py has the rest)."""
    md = arm.model
    rng = np.random.default_rng(14)
    for q, qd in states(rng, md.n, count=4):
        W, eff, status = arm.c.functions["mobility"].call(q)
        J, I = ref.jacobian(md, q), ref.mass_matrix(md, q)
        W_ref = J @ np.linalg.solve(I, J.T)
        assert status == 0 and close(W, W_ref) and close(eff, 1 / np.diag(W_ref))
        tau, f = rng.normal(size=md.n), rng.normal(size=md.m)
        qdd, status = arm.c.functions["forward_dynamics"].call(q, qd, tau, f)
        assert status == 0 and close(qdd, ref.forward_dynamics(md, q, qd, tau, f))
        x, v, status = arm.c.functions["endpoint"].call(q, qd)
        assert status == 0 and close(x, ref.task_x(md, q))
        assert close(v, ref.jacobian(md, q) @ qd)
        S = ref.gravity_torque(md, q)
        for name, args, want in [
                ("mass_matrix", (q,), I), ("gravity", (q,), S), ("jacobian", (q,), J),
                ("bias", (q, qd), ref.bias(md, q, qd) + ref.friction(md, qd) + S),
                ("jacobian_dot_qd", (q, qd), ref.jdot_qd(md, q, qd))]:
            out, status = arm.c.functions[name].call(*args)
            assert status == 0 and close(out, want), name


@pytest.mark.slow
@pytest.mark.parametrize("n, task, posture, cheapest",
                         [pytest.param(12, "position", True, 1, marks=pytest.mark.campaign),
                          pytest.param(7, "pose", True, 2, marks=pytest.mark.campaign),
                          pytest.param(8, "pose", False, None, marks=pytest.mark.campaign)])
def test_redundant_law_every_form(tmp_path, monkeypatch, n, task, posture, cheapest):
    """The redundant impedance law three ways: J·Λ with W = J·Y·Jᵀ from the factored CRBA
    or from the articulated-body recursion, and the null-space method. Each, built alone,
    equals the reference; the law built is the cheapest, and its C equals the reference.
    A 12-joint position chain (where the articulated-body form wins) and a 7-joint pose
    arm (one null-space direction), both with a posture impedance, and an 8-joint pose
    arm without one."""
    from support.arms import random_spec, write_spec
    from impgen.law import impedance as law_mod

    null = {"K": 10.0, "B": 2.0, "q_rest": [0.1] * n} if posture else None
    spec = random_spec(np.random.default_rng(0), n, task, name=f"long{n}", runtime=("K",),
                       null_space=null)
    path = write_spec(tmp_path / f"long{n}.yaml", spec)
    arm = Arm.compiled(path, tmp_path / "gen")
    laws = []
    for pick in range(3):
        monkeypatch.setattr(law_mod, "cheapest", lambda c, p=pick: c[p])
        alone = replace(arm.spec, laws=("impedance",), functions=())
        laws.append(build_laws(alone, arm.model)[0])
    monkeypatch.undo()
    counts = [law.function.n_instructions() for law in laws]
    assert arm.laws["impedance"].function.n_instructions() == min(counts)
    assert cheapest is None or counts.index(min(counts)) == cheapest, counts
    rng = np.random.default_rng(15)
    for q, qd in states(rng, arm.model.n, count=4):
        inputs = arm.inputs(rng, q, qd)
        tau_r, status_r = arm.reference("impedance", inputs)
        assert status_r == 0
        for law in laws:
            tau, status = law.evaluate(**inputs)
            assert status == 0 and close(tau, tau_r)
        tau_c, status_c = arm.call("impedance", inputs)
        assert status_c == 0 and close(tau_c, tau_r)
