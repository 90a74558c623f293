"""impgen simulate with the momentum observer: the push scenario's text and CSV give the
step's f_ext and tau_ext against the truth (the push on the tool, Jᵀ·F), on planar2 with
impgen's plant, where the model is the plant: after 5/K_O of a constant (rectangular) push
the estimate is within 1 % of the truth, and over the whole run within a few ticks'
discretization of the truth through the observer's first-order response."""

import csv

import numpy as np
import pytest

from impgen.__main__ import main
from impgen.sim.run import simulate

from support.observers import GAIN, variant_text

pytestmark = pytest.mark.slow  # closed loops (about 10 s together)

WIDTH = 6.0 / GAIN  # s: the push lasts 6/K_O, so its end is 1/K_O past the 1 % point


@pytest.fixture(scope="module")
def spec(tmp_path_factory):
    name, text = variant_text("planar2")
    path = tmp_path_factory.mktemp("obs") / f"{name}.yaml"
    path.write_text(text)
    return path


@pytest.mark.cc
def test_push_reports_the_estimate_against_the_truth(spec, tmp_path):
    r = simulate(spec, scenario="push", duration=0.5, push_shape="rect", push_width=WIDTH,
                 out_dir=tmp_path / "gen")
    o = r.arm.observed
    assert o is not None and o.gain.tolist() == [GAIN, GAIN] and not o.feed
    # the truth: the scenario's push at every tick of the push, zero elsewhere
    pushing = np.linalg.norm(o.f_true, axis=1) > 0
    start = r.arm.t[pushing][0]
    assert abs(r.arm.t[pushing][-1] - start - WIDTH) < 2e-3
    settled = pushing & (r.arm.t >= start + 5.0 / GAIN)
    err = np.linalg.norm(o.f_ext[settled] - o.f_true[settled], axis=1)
    assert err.max() <= 0.01 * np.linalg.norm(o.f_true[settled], axis=1).min(), err.max()
    # tau_true = J'·F (J at the measured q, independent of the step's own solve)
    size = np.linalg.norm(o.f_true, axis=1).max()
    lagged = np.linalg.norm(o.f_ext - o.f_lag, axis=1).max()
    assert lagged <= 0.05 * size, lagged  # the jump's own tick, then the discretization's
    assert np.linalg.norm(o.tau_ext - o.tau_lag, axis=1).max() <= 0.05 * np.abs(
        o.tau_true).max()
    text = r.summary()
    assert "momentum observer (K_O 50 1/s, f_ext reported, not fed)" in text
    line = next(s for s in text.splitlines() if "the largest |F|" in s)
    assert float(line.split("(error ")[1].split(" %")[0]) <= 1.0, line


@pytest.mark.cc
def test_cli_prints_and_writes_the_estimate(spec, tmp_path, capsys):
    out = tmp_path / "run.csv"
    assert main(["simulate", str(spec), "--scenario", "push", "--duration", "0.4",
                 "--push-shape", "rect", "--push-width", str(WIDTH), "--csv", str(out)]) == 0
    text = capsys.readouterr().out
    assert "momentum observer" in text and "largest error over the run" in text
    line = next(s for s in text.splitlines() if "the largest |F|" in s)
    assert float(line.split("(error ")[1].split(" %")[0]) <= 1.0, line
    with open(out) as fh:
        header = next(csv.reader(fh))
    assert {"tau_ext_shoulder", "tau_ext_elbow", "f_ext_fx", "f_ext_fy"} <= set(header)


@pytest.mark.cc
def test_no_push_no_wrench(spec, tmp_path):
    r = simulate(spec, scenario="step", duration=0.2, out_dir=tmp_path / "gen")
    assert "no external wrench in this run" in r.summary()
