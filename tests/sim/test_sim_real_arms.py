"""Real arms from example-robot-data, imported by ``impgen import``, simulate in seconds.

Talos' left arm and Tiago's torso and arm carry URDF Coulomb friction with ε = 0.01 rad/s
(slope 100 N·m·s/rad on wrist inertias of ~1e-3 kg·m²) and, for Tiago, 1000 N·s/m of torso
damping: relaxations of 3e4 and 3e5 rad/s under a held torque, which held explicit RK4 to
sub-µs steps. The ros2 W-method (impgen.sim.integrate) integrates them at a step set by the
impedance. Tolerances: halving the step moves the end-point by < 1e-4 of the excursion
(measured 5e-7 to 2e-5, the wall's contact onset being the largest), far below the hold's
deviation, ~3e-3 of it, which the test asks to be reported and finite.
"""

import warnings

import numpy as np
import pytest

from impgen.sim import simulate
from impgen.spec.importer import spec_yaml
from impgen.spec.sources import resolve
from impgen.spec.urdf import load_chain

ROBOTS = {  # name: (URDF under example-robot-data's robots/, base link, tip link)
    "talos_arm": ("talos_data/robots/talos_left_arm.urdf", "arm_left_1_link",
                  "gripper_left_base_link"),
    "tiago_arm": ("tiago_description/robots/tiago.urdf", "base_footprint", "arm_tool_link"),
}
# "In seconds" as a count, not a clock (a loaded or slow host must not fail the test): the
# W-method's step stays at or above MIN_STEP (measured 1.25e-4 s for the step scenario and
# 3.8e-5 s for the wall's contact, docs/simulate.md), where explicit RK4 needed sub-µs steps.
MIN_STEP = 1e-5  # s

pytestmark = [pytest.mark.slow, pytest.mark.cc]


@pytest.fixture(scope="module")
def specs(tmp_path_factory):
    """The YAML specs ``impgen import`` writes for ROBOTS (skips without the package)."""
    out = {}
    folder = tmp_path_factory.mktemp("real_arms")
    for name, (urdf, base, tip) in ROBOTS.items():
        try:
            path = resolve(f"pkg://example-robot-data/robots/{urdf}", ".")
        except ValueError:
            pytest.skip("example-robot-data is not installed")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the links off the chain, reported in the YAML
            _, chain = load_chain(path, base, tip)
        spec = folder / f"{name}.yaml"
        spec.write_text(spec_yaml(chain, path.name))
        out[name] = spec
    return out


@pytest.mark.parametrize("name", sorted(ROBOTS))
@pytest.mark.parametrize("scenario", ["step", pytest.param("wall", marks=pytest.mark.campaign)])
def test_real_arm_finishes(specs, name, scenario, tmp_path):
    lines = []
    r = simulate(specs[name], scenario=scenario, out_dir=tmp_path / "gen", log=lines.append)
    assert r.setup.step >= MIN_STEP, r.setup.step
    assert r.setup.stepping.method == "ros2" and r.setup.stepping.friction > 1e4
    assert lines and "step" in lines[0] and "estimated" in lines[0]
    assert r.arm.status_counts.keys() == {0}
    assert len(r.arm.t) == 2001
    for block, rel in r.deviation.relative.items():
        assert np.isfinite(rel) and rel > 0, (block, rel)
    assert r.deviation.relative["position"] < 1e-2  # the 1 kHz hold's, as for the ur5
    assert "max |dev|" in r.summary()


@pytest.mark.campaign
def test_real_arm_step_converged(specs, tmp_path):
    """Halving ros2's step changes the end-point by far less than the deviation."""
    coarse = simulate(specs["talos_arm"], duration=1.0, out_dir=tmp_path / "gen")
    fine = simulate(specs["talos_arm"], duration=1.0, step=coarse.setup.step / 2,
                    out_dir=tmp_path / "gen")
    excursion = coarse.deviation.excursion["position"]
    change = np.abs(coarse.arm.p - fine.arm.p).max() / excursion
    assert change < 1e-4 * coarse.deviation.relative["position"] / 3e-3, change
