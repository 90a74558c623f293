"""Closed-loop simulation (impgen.sim): the arm (eq. 14) under its generated C law
follows the target model (eq. 11).

Measures and tolerances:
- relative deviation of a block (position, orientation) = max_t ‖dev_block(t)‖ /
  max_t ‖X_target,block(t) ⊖ X_target,block(0)‖, dev = target ⊖ arm (DESIGN.md task error).
- Continuous control (rate 0): eq. (15) cancels the arm's dynamics at every RK4 stage, so
  arm and target differ only by RK4 truncation (joint vs task coordinates) and rounding;
  measured ~1e-10, asserted 1e-6.
- 1 kHz zero-order hold: the held torque lags the continuous law by half a period on
  average; `Result.predicted` integrates that first-order effect through the target's error
  dynamics. Asserted: max_t ‖dev − predicted‖ <= 10% of max_t ‖predicted‖ per block for the
  smooth scenarios (measured <= 3.2%), 50% for the wall (measured <= 28%: the onset of the
  wall's damper force is a jump, whose hold lag depends on its phase within a period).
"""

import csv

import numpy as np
import pytest

from impgen import ImpgenError, pipeline
from impgen.verify import reference
from impgen.__main__ import main
from impgen.sim import default_q_init, simulate

from support.cases import ROOT  # noqa: E402
from support.specs import variant  # noqa: E402
SPECS = [s for s in ("planar2", "puma560", "ur5", "panda")
         if (ROOT / "specs" / f"{s}.yaml").exists()]
DURATION = {"panda": 1.0}  # 7 joints: a shorter run keeps the file under ~90 s
CONTINUOUS_RTOL = 1e-6
pytestmark = pytest.mark.cc


def spec_path(name):
    return ROOT / "specs" / f"{name}.yaml"


def blocks(result):
    lin = result.setup.task.linear
    out = {"position": slice(0, lin)}
    if result.deviation.values.shape[1] > lin:
        out["orientation"] = slice(lin, None)
    return out


def worst(a, sl):
    return float(np.max(np.linalg.norm(a[:, sl], axis=1)))


def check_hold_prediction(result, share):
    """dev matches the first-order hold prediction to ``share`` of its size, per block."""
    for block, sl in blocks(result).items():
        pred = worst(result.deviation.predicted, sl)
        miss = worst(result.deviation.values - result.deviation.predicted, sl)
        assert pred > 0
        assert miss <= share * pred, (block, miss, pred)
        assert worst(result.deviation.values, sl) <= (1 + share) * pred


@pytest.fixture(scope="module")
def runs():
    """Cache of simulate() results shared by the tests of this module."""
    cache = {}

    def get(name, scenario="step", rate=0.0, **kw):
        key = (name, scenario, rate, tuple(sorted(kw.items())))
        if key not in cache:
            cache[key] = simulate(spec_path(name), scenario=scenario, rate=rate,
                                  duration=DURATION.get(name, 2.0), **kw)
        return cache[key]
    return get


@pytest.mark.slow
@pytest.mark.parametrize("name", SPECS)
def test_continuous_control_follows_target(runs, name):
    r = runs(name, "step")
    assert r.setup.law == "impedance" and r.arm.status_counts.keys() == {0}
    assert set(r.deviation.relative) == set(blocks(r))
    for block, rel in r.deviation.relative.items():
        assert rel < CONTINUOUS_RTOL, (block, rel)
    assert r.deviation.excursion["position"] > 0.03  # the step really moved the end-point


@pytest.mark.slow
@pytest.mark.parametrize("name,scenario", [("planar2", "trajectory"), ("planar2", "push"),
                                           ("planar2", "wall"), ("puma560", "trajectory"),
                                           ("puma560", "push")])
def test_continuous_scenarios(runs, name, scenario):
    r = runs(name, scenario)
    for block, rel in r.deviation.relative.items():
        assert rel < CONTINUOUS_RTOL, (block, rel)


@pytest.mark.slow
@pytest.mark.campaign
def test_rk4_step_converged(runs):
    """Halving the RK4 step moves the end-point by ~1e-9 of the excursion (the coarse run's
    own truncation error, by Richardson: 16/15 of the change), 100x under the 1e-6
    tolerance of the closed-loop tests."""
    coarse = runs("puma560", "step")
    fine = simulate(spec_path("puma560"), scenario="step", rate=0.0, duration=1.0,
                    step=coarse.setup.step / 2)
    k = len(fine.arm.t)
    assert np.allclose(coarse.arm.t[:(k + 1) // 2], fine.arm.t[::2])
    change = np.abs(coarse.arm.p[:(k + 1) // 2] - fine.arm.p[::2]).max()
    rot = max(np.linalg.norm(coarse.arm.R[i] - fine.arm.R[2 * i]) for i in range((k + 1) // 2))
    assert change < 1e-8 * coarse.deviation.excursion["position"]
    assert rot < 1e-8 * coarse.deviation.excursion["orientation"]


@pytest.mark.slow
@pytest.mark.parametrize("name", SPECS)
def test_1khz_deviation_is_the_hold_delay(runs, name):
    r = runs(name, "step", rate=1000.0)
    assert r.setup.rate == 1000.0 and len(r.arm.t) == int(DURATION.get(name, 2.0) * 1000) + 1
    check_hold_prediction(r, 0.10)
    # and it is small: well under 1% of the excursion for a 1 ms hold
    for block, rel in r.deviation.relative.items():
        assert 1e-5 < rel < 1e-2, (block, rel)


@pytest.mark.slow
@pytest.mark.parametrize("name,scenario,share", [("planar2", "trajectory", 0.10),
                                                 ("planar2", "push", 0.10),
                                                 ("puma560", "push", 0.10),
                                                 ("planar2", "wall", 0.50)])
def test_1khz_scenarios(runs, name, scenario, share):
    check_hold_prediction(runs(name, scenario, rate=1000.0), share)


@pytest.mark.slow
def test_wall_contact_force(runs):
    """Against a 5000 N/m wall, the 400 N/m impedance pushes with K·k/(K + k)·depth."""
    for rate in (0.0, 1000.0):
        r = runs("planar2", "wall", rate=rate)
        c = r.contact
        assert c["static"] == pytest.approx(400 * 5000 / 5400 * 0.03, rel=1e-9)
        assert c["final"] == pytest.approx(c["static"], rel=1e-3)
        assert c["peak"] == pytest.approx(c["target_peak"], rel=1e-2)
        assert r.arm.f_int[0].tolist() == [0.0, 0.0]  # free at the start


@pytest.mark.slow
def test_q_init_default(runs):
    for name in SPECS:
        spec, model = pipeline.check(spec_path(name))
        q = default_q_init(spec, model)
        assert np.all(np.isfinite(q))
        for joint, v in zip(spec.joints, q):
            if joint.limits.lower is not None:
                assert joint.limits.lower <= v <= joint.limits.upper
        sv = np.linalg.svd(reference.jacobian(model, q), compute_uv=False)
        assert sv[-1] > 0.05 * sv[0]
    assert np.array_equal(runs("planar2").setup.q_init, default_q_init(*pipeline.check(
        spec_path("planar2"))))


@pytest.mark.slow
def test_other_law_reports_deviation():
    """Eqs. (4)+(7) do not impose M: the arm's own inertia shows in the deviation."""
    r = simulate(spec_path("planar2"), law="stiffness_damping", scenario="step", rate=1000.0,
                 duration=0.5)
    assert r.setup.law == "stiffness_damping" and r.deviation.predicted is None
    assert r.deviation.relative["position"] > 0.05


@pytest.mark.slow
def test_runtime_gains(tmp_path):
    path = variant(tmp_path, "planar2", "planar2_rt", runtime=("K",))
    with pytest.raises(ImpgenError, match="run-time input"):
        simulate(path, duration=0.1, out_dir=tmp_path / "gen")
    with pytest.raises(ImpgenError, match="compiled into the controller"):
        simulate(path, duration=0.1, gains={"K": 400.0, "B": 20.0}, out_dir=tmp_path / "gen")
    r = simulate(path, duration=0.5, rate=0.0, gains={"K": 400.0}, out_dir=tmp_path / "gen")
    assert r.deviation.relative["position"] < CONTINUOUS_RTOL


def test_bad_arguments():
    with pytest.raises(ImpgenError, match="unknown scenario"):
        simulate(spec_path("planar2"), scenario="dance", duration=0.1)
    with pytest.raises(ImpgenError, match="law 'mobility'|not generated"):
        simulate(spec_path("planar2"), law="mobility", duration=0.1)


@pytest.mark.slow
def test_cli_plot_and_csv(tmp_path, capsys):
    png, table = tmp_path / "planar2_step.png", tmp_path / "planar2_step.csv"
    assert main(["simulate", str(spec_path("planar2")), "--duration", "0.3", "--rate", "1000",
                 "--plot", str(png), "--csv", str(table)]) == 0
    out = capsys.readouterr().out
    assert "max |dev|" in out and "relative position deviation" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with open(table) as fh:
        rows = list(csv.reader(fh))
    assert rows[0][:3] == ["t", "q_shoulder", "q_elbow"]
    assert rows[0][-2:] == ["f_int_fx", "f_int_fy"]
    assert "x_target_x" in rows[0] and "tau_elbow" in rows[0]
    assert len(rows) == 1 + 301 and all(len(r) == len(rows[0]) for r in rows)
    assert float(rows[-1][0]) == pytest.approx(0.3)


@pytest.mark.slow
def test_cli_pose_plot(tmp_path, capsys):
    png = tmp_path / "puma_wall.png"
    assert main(["simulate", str(spec_path("puma560")), "--scenario", "wall", "--duration",
                 "0.2", "--rate", "0", "--plot", str(png)]) == 0
    assert "contact force" in capsys.readouterr().out
    assert png.stat().st_size > 10000


def test_cli_error_exit(capsys):
    assert main(["simulate", str(spec_path("planar2")), "--duration", "0.1", "--gain",
                 "K=3"]) == 2
    assert "compiled into the controller" in capsys.readouterr().err


def test_gain_errors_say_what_is_wrong(tmp_path, capsys):
    """--gain messages (issue 15, item 7): an unreadable value, a wrong count in words,
    every missing run-time gain named at once, and a gain that is no impedance refused."""
    path = variant(tmp_path, "planar2", "rt2", runtime=("M", "K"))
    base = ["simulate", str(path), "--duration", "0.05"]
    with pytest.raises(SystemExit) as exc:  # argparse: one usage line, status 2
        main([*base, "--gain", "K=abc"])
    assert exc.value.code == 2 and "invalid gain 'K=abc'" in capsys.readouterr().err
    for extra, message in (
            ([], "declares M and K run-time inputs: give their values (--gain M=... --gain K=..."),
            (["--gain", "M=1.5"], "declares K a run-time input: give its value"),
            (["--gain", "M=1.5", "--gain", "K=1,2,3"],
             "expected a number, 2 diagonal values or the 4 values of a 2x2 matrix "
             "(row-major); got 3 values"),
            (["--gain", "M=1.5", "--gain", "K=-5"], "gain K: must be positive semidefinite"),
            (["--gain", "M=0", "--gain", "K=400"], "gain M: must be positive definite"),
            (["--gain", "M=1.5", "--gain", "K=400,1,2,400"], "gain K: must be symmetric"),
            (["--gain", "M=1.5", "--gain", "K=inf"], "gain K: must be finite")):
        assert main([*base, *extra]) == 2, extra
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and message in err, (extra, err)
    # the rows of impgen analyze's old spelling: read as the same matrix, one warning line
    assert main([*base, "--gain", "M=1.5", "--gain", "K=400,1;2,400"]) == 2
    warning, error = capsys.readouterr().err.strip().split("\n")
    assert warning == ("warning: --gain K: rows separated by ';' are deprecated; give the "
                       "values row-major, comma-separated: 400,1,2,400")
    assert "gain K: must be symmetric" in error
