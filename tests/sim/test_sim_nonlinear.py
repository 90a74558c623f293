"""Closed loop of nonlinear impedance specs (impgen.sim with the commands {c}): the target
model's forces, the arm following it, the force-limited spring saturating on the wall, and
the target's energy never growing for a potential stiffness and a dissipation damping.

Tolerances:
- the target's F_K, F_B against the formulas written out by hand in numpy: 1e-12 relative
  (the same few operations in another order: rounding only);
- continuous control (rate 0): eq. (15) cancels the arm's dynamics at every RK4 stage
  whatever F_K and F_B are, so arm and target differ by RK4 truncation in joint vs task
  coordinates only, as for the linear specs (tests/sim/test_simulate.py); measured 2e-11 on
  ur5_nonlinear and 1.5e-11 on planar2_nonlinear, asserted 1e-6;
- 1 kHz: the deviation is the zero-order hold's half-period delay, which the prediction
  integrates through the target's error dynamics linearised along its trajectory
  (∂F_K/∂e, ∂F_B/∂de); asserted within 10 % of the prediction per block as for the linear
  specs (measured within 1 %);
- MuJoCo against impgen's plant under the same law and commands: 1e-9 of the excursion,
  as tests/sim/test_mujoco.py (measured ~1e-14).
"""


import numpy as np
import pytest

from impgen import ImpgenError
from impgen.arm import model as model_mod
from impgen.spec import read as spec_mod
from impgen.__main__ import main
from impgen.sim import make_scenario, simulate
from impgen.spec.commands import command_vector
from impgen.sim.parameters import impedance
from impgen.sim.target import run_target

from support.cases import ROOT
from support.specs import variant

pytestmark = pytest.mark.cc
PLANAR = ROOT / "specs" / "planar2_nonlinear.yaml"
UR5 = ROOT / "specs" / "ur5_nonlinear.yaml"
RTOL = 1e-12


def worst(a, sl=slice(None)):
    return float(np.max(np.linalg.norm(a[:, sl], axis=1)))


def blocks(result):
    lin = result.setup.task.linear
    return [slice(0, lin)] + ([slice(lin, None)] if result.setup.task.angular else [])


def test_target_forces_are_the_specs():
    """F_K + F_B of the target at given commands: f_max·tanh(400·k·e/f_max) + 20·de for
    planar2_nonlinear, k·∇P(e) + diag(80, 80, 80, 4, 4, 4)·de for ur5_nonlinear; their
    Jacobians at 0 are 400·k·1 and k·diag(200, 200, 2000, 40, 40, 40)."""
    rng = np.random.default_rng(0)
    spec = spec_mod.load(PLANAR)
    _, tgt = impedance(spec, commands={"k_scale": 2.5, "f_max": 12.0})
    for e, de in rng.uniform(-0.1, 0.1, (20, 2, 2)):
        want = 12.0 * np.tanh(400 * 2.5 * e / 12.0) + 20.0 * de
        assert np.allclose(tgt.force(e, de), want, rtol=RTOL, atol=RTOL * 12)
    assert np.allclose(tgt.stiffness(np.zeros(2)), 1000 * np.eye(2), rtol=RTOL, atol=0)
    assert np.allclose(tgt.damping(np.ones(2)), 20 * np.eye(2), rtol=RTOL, atol=0)
    spec = spec_mod.load(UR5)
    inputs, tgt = impedance(spec, commands={"k_scale": 0.5})
    assert inputs["c"].tolist() == [0.5]
    lin = np.array([200, 200, 2000, 40, 40, 40.0])
    for e, de in rng.uniform(-0.2, 0.2, (20, 2, 6)):
        grad = lin * e
        grad[:2] += 80000 * e[:2] ** 3
        want = 0.5 * grad + np.array([80, 80, 80, 4, 4, 4.0]) * de
        assert np.allclose(tgt.force(e, de), want, rtol=RTOL, atol=RTOL * 100)
    assert np.allclose(tgt.stiffness(np.zeros(6)), 0.5 * np.diag(lin), rtol=RTOL, atol=0)


def test_matrix_of_commands(tmp_path):
    """K = diag(400·k_scale, 100) written as a matrix of expressions: the target's force is
    K(c)·e + B·de, its stiffness K(c); analyze reports K(c) as the local stiffness."""
    from impgen.analysis import local_stiffness

    path = variant(tmp_path, "planar2", "planar2_matrix",
                   [("  K: 400.0   # N/m", '  K: ["400*k_scale", 100]')],
                   append="commands:\n  k_scale: {default: 1.0, min: 0.5, max: 3.0}\n")
    spec = spec_mod.load(path)
    _, tgt = impedance(spec, commands={"k_scale": 2.0})
    assert not tgt.linear
    assert np.allclose(tgt.force(np.array([0.1, 0.2]), np.array([1.0, -1.0])),
                       [800 * 0.1 + 20, 100 * 0.2 - 20], rtol=RTOL, atol=0)
    assert np.array_equal(tgt.stiffness(np.array([0.3, -0.1])), np.diag([800.0, 100.0]))
    local = local_stiffness(spec, model_mod.build(spec), np.array([0.3, 1.2]),
                            commands={"k_scale": 3.0})
    assert local["form"] == "matrix" and np.array_equal(local["K"], np.diag([1200.0, 100.0]))


def test_commands_are_checked():
    spec = spec_mod.load(PLANAR)
    assert command_vector(spec).tolist() == [1.0, 20.0]
    assert command_vector(spec, {"f_max": 10}).tolist() == [1.0, 10.0]
    for bad, match in [({"k_scale": 4.5}, r"k_scale = 4.5 is outside its range \[0, 4\]"),
                       ({"f_max": float("nan")}, "f_max = nan is outside"),
                       ({"stiffness": 1.0}, "declares no command 'stiffness'"),
                       ({"f_max": "big"}, "must be a number")]:
        with pytest.raises(ImpgenError, match=match):
            command_vector(spec, bad)
    with pytest.raises(ImpgenError, match="declares no command"):
        impedance(spec_mod.load(ROOT / "specs" / "planar2.yaml"), commands={"k_scale": 1})


def test_cli_command_errors(capsys):
    assert main(["simulate", str(PLANAR), "--duration", "0.1", "--command", "f_max=500"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == "error: command f_max = 500 is outside its range [1, 200]"


@pytest.mark.slow
@pytest.mark.parametrize("path,duration", [(PLANAR, 2.0), (UR5, 1.0)])
def test_closed_loop_follows_the_nonlinear_target(path, duration):
    """Continuous control: arm = target to RK4 accuracy; 1 kHz: the hold's deviation. The
    stateless law (ur5_nonlinear has stages, whose step simulate runs by default: its rate
    limit is not the hold's deviation, tests/sim/test_sim_pump.py runs it)."""
    r = simulate(path, scenario="step", rate=0.0, duration=duration,
                 commands={"k_scale": 2.0}, law="impedance")
    assert r.arm.status_counts.keys() == {0}
    for block, rel in r.deviation.relative.items():
        assert rel < 1e-6, (block, rel)
    assert r.deviation.excursion["position"] > 0.03
    r = simulate(path, scenario="step", rate=1000.0, duration=duration, law="impedance")
    assert r.arm.status_counts.keys() == {0}
    for sl in blocks(r):
        pred = worst(r.deviation.predicted, sl)
        miss = worst(r.deviation.values - r.deviation.predicted, sl)
        assert pred > 0 and miss <= 0.10 * pred, (sl, miss, pred)
    for block, rel in r.deviation.relative.items():
        assert 1e-5 < rel < 1e-2, (block, rel)


@pytest.mark.slow
def test_commands_change_the_motion():
    """k_scale really reaches the law and the target: a stiffer spring moves differently,
    and the arm still follows its target."""
    soft = simulate(PLANAR, scenario="step", rate=1000.0, duration=0.5)
    stiff = simulate(PLANAR, scenario="step", rate=1000.0, duration=0.5,
                     commands={"k_scale": 4.0})
    assert worst(soft.target.p - stiff.target.p) > 1e-3
    assert worst(stiff.deviation.values) < 1e-2 * stiff.deviation.excursion["position"]


@pytest.mark.slow
def test_force_limited_spring_saturates_on_the_wall():
    """X0 0.3 m beyond the wall stretches the spring to ~0.3 m, six times its linear range
    f_max/(400·k_scale) = 0.05 m: the contact force is f_max·tanh(~6), within 2e-5 of
    f_max (tanh(5.9) = 1 − 1.5e-5). The static estimate solves f_max·tanh(400·(depth −
    d)/f_max) = k_wall·d (checked here by the scalar equation, 1e-9), and the arm settles
    on it to 1e-4 by the end (the contact's decay time is ~0.08 s: wall 5000 N/m on 1.5 kg,
    damping 20 + 20 N·s/m)."""
    depth, k_wall = 0.3, 5000.0
    for commands, f_max in (({}, 20.0), ({"f_max": 10.0}, 10.0)):
        r = simulate(PLANAR, scenario="wall", wall_depth=depth, rate=1000.0, duration=1.5,
                     commands=commands)
        c = r.contact
        assert r.arm.status_counts.keys() == {0}
        d = c["static"] / k_wall
        assert abs(f_max * np.tanh(400 * (depth - d) / f_max) - k_wall * d) < 1e-9 * f_max
        assert f_max * (1 - 2e-5) < c["static"] < f_max
        assert c["final"] == pytest.approx(c["static"], rel=1e-4)
        assert c["target_final"] == pytest.approx(c["static"], rel=1e-4)
        assert r.arm.f_int[0].tolist() == [0.0, 0.0]


@pytest.mark.slow
@pytest.mark.mujoco
def test_mujoco_plant_runs_the_nonlinear_law():
    kw = dict(scenario="step", duration=1.0, rate=1000.0, commands={"f_max": 10.0})
    mj = simulate(PLANAR, plant="mujoco", **kw)
    ours = simulate(PLANAR, plant="impgen", **kw)
    assert mj.arm.status_counts.keys() == {0}
    ex = mj.deviation.excursion["position"]
    assert worst(mj.arm.p - ours.arm.p) < 1e-9 * ex
    pred = worst(mj.deviation.predicted)
    assert worst(mj.deviation.values - mj.deviation.predicted) <= 0.10 * pred


ENERGY_SPEC = """
  K:
    potential: "0.5*k_scale*(400*e[0]**2 + 100*e[1]**2) + 2000*e[0]**4"
  B:
    dissipation: "10*de[0]**2 + 10*de[1]**2 + 200*de[0]**4"
gravity_compensation: true
"""


def potential(e, k):
    return 0.5 * k * (400 * e[..., 0] ** 2 + 100 * e[..., 1] ** 2) + 2000 * e[..., 0] ** 4


def dissipated_power(de):
    """de·∂D/∂de for D = 10·de0² + 10·de1² + 200·de0⁴."""
    return 20 * de[..., 0] ** 2 + 20 * de[..., 1] ** 2 + 800 * de[..., 0] ** 4


@pytest.mark.slow  # closed loops of the target model
def test_target_energy_never_increases(tmp_path):
    """With F_K = ∂P/∂e, F_B = ∂D/∂de, X0 fixed and no F_int, dE/dt = −de·∂D/∂de ≤ 0 for
    E = P(e) + ½VᵀMV (de = −V). The target's E never rises by more than RK4's error per
    row (local error ~(h·ω)⁵/120 ≈ 1e-11 of E at h·ω ≈ 0.02, asserted 1e-9 of E(0)), and
    the energy lost matches the dissipation integrated by the trapezoid rule (its O(h²)
    error ~1e-6 of the loss, asserted 1e-4)."""
    text = (ROOT / "specs" / "planar2.yaml").read_text()
    head = text[:text.index("impedance:")]
    body = ("commands:\n  k_scale: {default: 1.0, min: 0.5, max: 2.0}\n"
            "impedance:\n  M: 1.5\n" + ENERGY_SPEC)
    path = tmp_path / "planar2_energy.yaml"
    path.write_text(head.replace("name: planar2", "name: planar2_energy") + body)
    spec = spec_mod.load(path)
    model = model_mod.build(spec)
    for k in (1.0, 2.0):
        _, tgt = impedance(spec, commands={"k_scale": k})
        sc = make_scenario("step", model, np.array([0.3, 1.2]), offset=(0.08, -0.06, 0.0))
        t = np.arange(0.0, 2.0 + 1e-9, 1e-3)
        p, r, V, f = run_target(model, tgt, sc, t, 1e-3, 1)[:4]
        assert not np.any(f)
        e = sc.x0(t[-1])[None, :2] - p[:, :2]
        E = potential(e, k) + 0.5 * 1.5 * np.sum(V * V, axis=1)
        assert np.all(np.diff(E) <= 1e-9 * E[0]), np.diff(E).max()
        assert E[-1] < 0.1 * E[0]  # it did dissipate
        loss = np.trapezoid(dissipated_power(-V), t)
        assert E[0] - E[-1] == pytest.approx(loss, rel=1e-4)
