"""The pump in the closed loop (docs/simulate.md, "The pump and the energy budget"):
`impgen simulate`'s pump scenarios on lightly damped targets with a commanded stiffness
(tests/support/pumps.py), the stateful step in the loop, and the energy budget.

- The target model with its own step, integrated with the state (RK4 at its accuracy step,
  the port's energy with it): with the tank, H + T never exceeds H(0) + T(0) + port by more
  than EXCESS = 1e-9 of the energies (measured: at most 0, the refill's Jensen gap being
  negative), free and against a wall; without it the same pump grows H severalfold.
- The closed loop (impgen's plant and MuJoCo): the pump's largest excess is within that
  of the same run with the command constant at its high value from the start (the
  discretization's own; measured: planar2 free −2e-16 J against 2.1e-4 J, against the
  wall 7.95e-3 J against 1.45e-2 J, the UR5 0 against 0), and a free pump's is at most
  EXCESS of its start: the refill, capped at what H lost over the tick, never banks the
  energy the zero-order hold injects (docs/conventions.md). The hold's predicted
  injection (budget.hold_excess) bounds every run's excess, within HOLD = 10 % of its
  largest.
- T within [min, max] on every tick of every run, the arm's and the target's.
- Commands from a trajectory's columns: interpolated, range-checked at the file's line.

tests/law/test_step_tank.py runs the randomized switching runs on the target model; `make
bench-tank` their 10^4 and the closed-loop table of the measured excesses."""

from functools import lru_cache

import numpy as np
import pytest

from support import pumps
from impgen.__main__ import main
from impgen.contracts import Status
from impgen.errors import ImpgenError
from impgen.sim import simulate
from support.cases import ROOT

pytestmark = pytest.mark.cc
EXCESS = 1e-9
HOLD = 0.10
FOLDER = None


@pytest.fixture(scope="module", autouse=True)
def folder(tmp_path_factory):
    global FOLDER
    FOLDER = tmp_path_factory.mktemp("pump")
    yield FOLDER
    _run.cache_clear()


def run(name, tank=True, scenario="pump", plant="impgen", pump=None, default=None, **options):
    """simulate() of variant ``name`` of tests/support/pumps.py (``pump``: (low, high) or None;
    ``default``: the command's default, None: 1), cached per module."""
    return _run(name, tank, scenario, plant, pump, default, tuple(sorted(options.items())))


def constant(name, high, **options):
    """The run with the command constant at ``high`` from the start (its default: no change
    for the tank to pay or limit)."""
    return run(name, pump=(high, high), default=high, **options)


@lru_cache(maxsize=None)
def _run(name, tank, scenario, plant, pump, default, options):
    path = pumps.write(FOLDER, name, tank, default)
    low, high = pump or (None, None)
    return simulate(path, scenario=scenario, plant=plant, pump_low=low, pump_high=high,
                    out_dir=FOLDER / f"{path.stem}_out", **dict(options))


def check_tank(r, name):
    """T within [min, max] on every tick, the arm's and the target's."""
    _, low, high = pumps.TANKS[name]
    for T in (r.arm.tank, r.target.tank):
        assert np.all((T >= low) & (T <= high)), (T.min(), T.max())


P2 = dict(duration=1.0)
U5 = dict(duration=0.5, offset=(0.01, -0.01, 0.01), angle=0.05)


@pytest.mark.slow
@pytest.mark.parametrize("scenario", ["pump", "pump_wall"])
def test_the_tank_keeps_the_target_passive(scenario):
    r = run("planar2", scenario=scenario, **P2)
    assert r.setup.law == "step"
    assert r.target_budget.relative <= EXCESS, r.target_budget.relative
    assert r.arm.status_counts.get(Status.TANK_LIMITED, 0) > 100  # the tank did limit
    assert set(r.arm.status_counts) <= {Status.OK, Status.TANK_LIMITED}
    check_tank(r, "planar2")
    assert np.ptp(r.arm.c[:, 0]) > 1.0  # the pump did switch k
    if scenario == "pump_wall":
        assert r.contact["peak"] > 10.0  # it did hit the wall


def check_arm(r, held, free):
    """The arm's budget: each run's excess within the hold's predicted injection, the pump's
    largest excess within that of ``held`` (constant commands; EXCESS·start of slack for
    rounding), a free pump's at most EXCESS·start."""
    b = r.budget
    for x in (b, held.budget):
        scale = np.max(np.abs(x.hold))
        assert scale > 1e-3 * x.start  # the hold's injection is there to be seen
        assert np.all(x.excess <= x.hold + HOLD * scale), np.max(x.excess - x.hold)
    assert np.all(held.arm.c == held.arm.c[0])  # constant: nothing for the tank to meter
    assert np.max(b.excess) <= np.max(held.budget.excess) + EXCESS * b.start, (
        np.max(b.excess), np.max(held.budget.excess))
    if free:
        assert np.max(b.excess) <= EXCESS * b.start, np.max(b.excess)


@pytest.mark.slow
@pytest.mark.parametrize("scenario,plant", [
    ("pump", "impgen"), ("pump_wall", "impgen"),
    pytest.param("pump", "mujoco", marks=pytest.mark.mujoco)])
def test_the_closed_loop_excess_is_within_the_constant_commands(scenario, plant):
    """planar2: the pump against the same run with k constant at its high value, 4 (its
    default: step_init applies it). Measured: free, at most −2e-16 J against 2.1e-4 J;
    against the wall 7.95e-3 J, set at the first contact (t = 0.08 s, the wall's damper
    force jumping within a tick) and not grown by the pump after it, against 1.45e-2 J.
    Also within the run that requests 4 from the default 1 throughout (the tank ramping k
    up as it can; the same start): 7.953e-3 J against 7.954e-3 J against the wall."""
    r = run("planar2", scenario=scenario, plant=plant, **P2)
    check_arm(r, constant("planar2", 4.0, scenario=scenario, plant=plant, **P2),
              free=scenario == "pump")
    requested = run("planar2", scenario=scenario, plant=plant, pump=(4.0, 4.0), **P2).budget
    assert requested.start == r.budget.start
    assert np.max(r.budget.excess) <= np.max(requested.excess) + EXCESS * r.budget.start
    check_tank(r, "planar2")
    assert np.ptp(r.arm.c[:, 0]) > 1.0
    if scenario == "pump_wall":
        b, t = r.budget, r.arm.t
        contact = np.max(b.excess[t <= 0.2])
        assert np.max(b.excess[t > 0.2]) <= contact, (np.max(b.excess[t > 0.2]), contact)


@pytest.mark.slow
@pytest.mark.mujoco
def test_mujoco_runs_the_same_step():
    mj, ours = run("planar2", scenario="pump", plant="mujoco", **P2), run("planar2",
                                                                           scenario="pump", **P2)
    assert np.max(np.abs(mj.arm.p - ours.arm.p)) < 1e-9 * mj.deviation.excursion["position"]
    assert np.max(np.abs(mj.budget.excess - ours.budget.excess)) < 1e-9 * mj.budget.start
    assert np.array_equal(mj.arm.status, ours.arm.status)


@pytest.mark.slow
def test_without_the_tank_the_pump_grows_the_energy():
    """planar2 from a 1.3 cm step, k between 0.8 and 1.25: the target's H + T − H(0)
    reaches more than three times H(0) within 1 s (measured 4.8 times), the arm's too."""
    r = run("planar2", tank=False, scenario="pump", pump=(0.8, 1.25), offset=(0.01, -0.008),
            duration=1.0)
    assert r.target.tank is None or np.all(np.isnan(r.target.tank))
    assert r.target_budget.relative > 3.0, r.target_budget.relative
    assert r.budget.relative > 3.0, r.budget.relative


@pytest.mark.slow
def test_ur5_the_tank_keeps_the_target_passive():
    """ur5_nonlinear, lightly damped, its stages; measured: target excess 0, the arm's 0,
    as with k_scale held at 2 (20 ticks RATE_LIMITED: a torque step the rate limit cuts).
    Before the refill was capped at H's loss, the arm's was 1.54e-2 J (7.1e-3 relative)
    against 1.59e-3 J held: the tank banked the hold's energy and paid it to the pump."""
    r = run("ur5", scenario="pump", **U5)
    assert r.target_budget.relative <= EXCESS, r.target_budget.relative
    check_tank(r, "ur5")
    check_arm(r, constant("ur5", 2.0, **U5), free=True)
    assert np.ptp(r.arm.c[:, 0]) > 1.0


@pytest.mark.slow
@pytest.mark.campaign
@pytest.mark.mujoco
def test_ur5_mujoco_and_without_the_tank():
    mj = run("ur5", scenario="pump", plant="mujoco", **U5)
    check_arm(mj, constant("ur5", 2.0, plant="mujoco", **U5), free=True)
    check_tank(mj, "ur5")
    # without the tank: H grows by 0.89 of H(0) in 1 s (the 50 ms filter lags the switching
    # of the z swing, 0.11 s per half period), against a target excess of 0 with it
    grown = run("ur5", tank=False, scenario="pump", **dict(U5, duration=1.0))
    assert grown.target_budget.relative > 0.5, grown.target_budget.relative


@pytest.mark.slow  # closed-loop runs
def test_commands_from_a_trajectory(tmp_path):
    """A k column: linear between samples, the controller's request at each tick, the
    filter's output applied; an out-of-range value names its line; --command of the same
    command is refused."""
    path = pumps.write(tmp_path, "planar2")
    csv = tmp_path / "k.csv"
    csv.write_text("t, x, y, k\n0, 0.3639, -0.5272, 1\n0.02, 0.3639, -0.5272, 3\n")
    r = simulate(path, trajectory=csv, duration=0.04, out_dir=tmp_path / "out")
    t = r.arm.t
    assert np.allclose(r.arm.c_request[:, 0], np.interp(t, [0.0, 0.02], [1.0, 3.0]),
                       rtol=0, atol=1e-12)
    assert np.all(r.arm.c[1:, 0] < r.arm.c_request[1:, 0])  # filtered (5 ms), behind
    assert r.budget is not None and r.target_budget.relative <= EXCESS
    bad = tmp_path / "bad.csv"
    bad.write_text("t, x, y, k\n0, 0.3639, -0.5272, 1\n# next\n1, 0.3639, -0.5272, 9\n")
    with pytest.raises(ImpgenError, match=f"{bad}:4: command k = 9 is outside its range "
                                          r"\[0.25, 4\]"):
        simulate(path, trajectory=bad, out_dir=tmp_path / "out")
    with pytest.raises(ImpgenError, match="command k is given twice"):
        simulate(path, trajectory=csv, commands={"k": 2.0}, out_dir=tmp_path / "out")
    unknown = tmp_path / "unknown.csv"
    unknown.write_text("t, x, y, kk\n0, 0.3639, -0.5272, 1\n")
    with pytest.raises(ImpgenError, match=r"unknown column 'kk'.*and the commands k$"):
        simulate(path, trajectory=unknown, out_dir=tmp_path / "out")


@pytest.mark.slow
def test_refusals(tmp_path):
    path = pumps.write(tmp_path, "planar2")
    out = tmp_path / "out"
    with pytest.raises(ImpgenError, match=r"the stateful step \(the spec's stages\) runs at "
                                          "the control ticks, dt = 1/rate: give a rate > 0"):
        simulate(path, rate=0.0, duration=0.01, out_dir=out)
    with pytest.raises(ImpgenError, match="commands that vary runs at the control ticks"):
        simulate(path, law="impedance", scenario="pump", rate=0.0, duration=0.01, out_dir=out)
    with pytest.raises(ImpgenError, match="the spec declares none"):
        simulate(ROOT / "specs" / "planar2.yaml", scenario="pump", duration=0.01)
    with pytest.raises(ImpgenError, match="pump: command k = 5 is outside its range"):
        simulate(path, scenario="pump", pump_high=5.0, duration=0.01, out_dir=out)
    with pytest.raises(ImpgenError, match="low value 2 is above the high one 1"):
        simulate(path, scenario="pump", pump_low=2.0, pump_high=1.0, duration=0.01,
                 out_dir=out)
    with pytest.raises(ImpgenError, match="command k is given twice"):
        simulate(path, scenario="pump", commands={"k": 2.0}, duration=0.01, out_dir=out)


@pytest.mark.slow  # compiles and simulates
def test_cli_prints_and_writes_the_budget(tmp_path, capsys):
    path = pumps.write(tmp_path, "planar2")
    csv = tmp_path / "run.csv"
    assert main(["simulate", str(path), "--scenario", "pump", "--duration", "0.1",
                 "--pump-low", "0.5", "--csv", str(csv), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "k pumped: 4 while the spring gives energy back, 0.5 while it stores it" in out
    assert "command k applied: " in out and "(requested: 0.5, 4)" in out
    assert "largest excess, target model: " in out and "energy budget, J:" in out
    header = csv.read_text().splitlines()[0].split(",")
    for name in ("c_k", "c_request_k", "H", "T", "port", "motion", "excess", "H_target",
                 "T_target", "excess_target", "hold"):
        assert name in header, name
    assert main(["simulate", str(path), "--scenario", "pump", "--wall-gap", "0.1"]) == 2
    assert "--wall-gap applies to the wall and pump_wall scenarios only" in (
        capsys.readouterr().err)
