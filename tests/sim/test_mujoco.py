"""MuJoCo as an independent plant (impgen.sim.mjcf): the MJCF writer, and the closed loop.

The MJCF is built from the Model's data only, and MuJoCo's dynamics share no code with
impgen's symbolic path or its reference, so agreement here rules out an error common to
both. Tolerances:
- MJCF vs reference (mass matrix, bias C + S, tool pose, site velocity): 1e-9 relative, the
  norm floored at one SI unit, as in tests/support/cases.py (measured ~1e-15).
- closed loop, MuJoCo vs impgen's own plant at the same RK4 step and controller rate:
  1e-9 of the excursion (same RK4 scheme, same held torque; measured ~1e-14).
- closed loop, MuJoCo vs the target model at 1 kHz: the deviation is the hold delay's, so
  max_t ‖dev − predicted‖ <= 10% of max_t ‖predicted‖ per block (measured <= 1%), as in
  tests/sim/test_simulate.py.
"""

import dataclasses

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")
pytestmark = pytest.mark.mujoco

from impgen.arm import model as model_mod  # noqa: E402
from impgen import pipeline
from impgen.verify import reference
from impgen.spec import read as spec_mod
from impgen.sim import mjcf, simulate  # noqa: E402
from impgen.sim.taskspace import lift  # noqa: E402

from support.cases import ROOT, close  # noqa: E402
SPECS = sorted(p.stem for p in (ROOT / "specs").glob("*.yaml"))
LOOP = [s for s in ("planar2", "puma560", "ur5") if (ROOT / "specs" / f"{s}.yaml").exists()]


def states(model, count=4, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield rng.uniform(-np.pi, np.pi, model.n), rng.normal(size=model.n)


@pytest.fixture(scope="module", params=SPECS)
def arm(request):
    model = model_mod.build(spec_mod.load(ROOT / "specs" / f"{request.param}.yaml"))
    return model, mjcf.load_model(model, 1e-3)


def test_mass_matrix_and_bias(arm):
    model, mj = arm
    real = mjcf.realisable(model)
    for q, qd in states(model):
        assert close(mjcf.mass_matrix(mj, q), reference.mass_matrix(real, q))
        assert close(mjcf.bias(mj, q, qd),
                     reference.bias(real, q, qd) + reference.gravity_torque(real, q))


def test_tool_pose_velocity_and_damping(arm):
    model, mj = arm
    site = mj.site("tool").id
    viscous = np.array([b.viscous for b in model.bodies])
    for q, qd in states(model, seed=1):
        d = mujoco.MjData(mj)
        d.qpos[:], d.qvel[:] = q, qd
        mujoco.mj_forward(mj, d)
        frame = reference.tool_frame(model, q)
        assert close(d.site_xpos[site], frame[:3, 3])
        assert close(d.site_xmat[site].reshape(3, 3), frame[:3, :3])
        vel = np.zeros(6)
        mujoco.mj_objectVelocity(mj, d, mujoco.mjtObj.mjOBJ_SITE, site, vel, 0)
        twist = np.concatenate([vel[3:], vel[:3]])
        assert close(lift(model.task).T @ twist, reference.jacobian(model, q) @ qd)
        assert close(d.qfrc_passive, -viscous * qd)


def test_massless_links_are_floored():
    """puma560's link 1 has no mass: MuJoCo needs one; the floor changes I(q) by ~1e-9."""
    spec, model = pipeline.check(ROOT / "specs" / "puma560.yaml")
    assert model.bodies[0].mass == 0.0
    real = mjcf.realisable(model)
    assert real.bodies[0].mass > 0 and real.bodies[1:] == model.bodies[1:]
    # the same massless link moved off the axis, so that the floor has an effect at all
    off = dataclasses.replace(model.bodies[0], com=np.array([0.3, 0.1, 0.0]),
                              inertia=np.zeros((3, 3)))
    model = dataclasses.replace(model, bodies=(off,) + model.bodies[1:])
    real = mjcf.realisable(model)
    mj = mjcf.load_model(model)
    for q, _ in states(model, 3, seed=2):
        ours, theirs = reference.mass_matrix(model, q), reference.mass_matrix(real, q)
        assert 0 < np.abs(ours - theirs).max() <= 1e-8 * np.abs(ours).max()
        assert close(mjcf.mass_matrix(mj, q), theirs)


def test_mjcf_text(arm):
    model, _ = arm
    text = mjcf.to_mjcf(model, 2e-4)
    assert 'integrator="RK4"' in text and 'timestep="0.0002"' in text
    assert 'contact="disable"' in text and "<geom" not in text
    assert text.count("<joint ") == model.n and text.count('limited="false"') == model.n


def relative_gap(a, b, excursion):
    return float(np.max(np.linalg.norm(a - b, axis=1))) / excursion


@pytest.mark.slow
@pytest.mark.cc
@pytest.mark.parametrize("name,scenario,duration", [(n, "step", 2.0 if n == "planar2" else 1.0)
                                                    for n in LOOP]
                         + [("planar2", "wall", 1.0), ("puma560", "push", 1.0)])
def test_closed_loop_mujoco(name, scenario, duration):
    path = ROOT / "specs" / f"{name}.yaml"
    kw = dict(scenario=scenario, duration=duration, rate=1000.0)
    mj = simulate(path, plant="mujoco", **kw)
    ours = simulate(path, plant="impgen", **kw)
    assert mj.setup.plant == "mujoco" and mj.setup.step == ours.setup.step
    assert mj.arm.status_counts.keys() == {0}
    # MuJoCo and impgen's plant: the same closed loop
    assert relative_gap(mj.arm.p, ours.arm.p, mj.deviation.excursion["position"]) < 1e-9
    assert max(np.abs(a - b).max() for a, b in zip(mj.arm.R, ours.arm.R)) < 1e-9
    # MuJoCo against the target model: the hold delay and nothing else
    lin, dev = mj.setup.task.linear, mj.deviation
    for sl in ([slice(0, lin)] + ([slice(lin, None)] if mj.setup.task.angular else [])):
        pred = np.max(np.linalg.norm(dev.predicted[:, sl], axis=1))
        miss = np.max(np.linalg.norm((dev.values - dev.predicted)[:, sl], axis=1))
        assert pred > 0 and miss <= 0.10 * pred


@pytest.mark.slow
@pytest.mark.cc
def test_closed_loop_coulomb_friction(tmp_path):
    """Coulomb friction (tanh, through qfrc_applied in MuJoCo) in both plants."""
    text = (ROOT / "specs" / "planar2.yaml").read_text()
    text = text.replace("friction: {viscous: 0.1}",
                        "friction: {viscous: 0.1, coulomb: 0.4, eps: 0.2}")
    assert text.count("coulomb") == 2
    path = tmp_path / "planar2_coulomb.yaml"
    path.write_text(text.replace("name: planar2", "name: planar2_coulomb"))
    kw = dict(scenario="push", duration=1.0, rate=1000.0, out_dir=tmp_path / "gen")
    mj = simulate(path, plant="mujoco", **kw)
    ours = simulate(path, plant="impgen", **kw)
    assert relative_gap(mj.arm.p, ours.arm.p, mj.deviation.excursion["position"]) < 1e-9
    # the friction is there: with it cancelled only at the samples, the torque differs
    plain = simulate(ROOT / "specs" / "planar2.yaml", scenario="push", duration=1.0, rate=1000.0)
    assert np.abs(mj.arm.tau - plain.arm.tau).max() > 0.1
