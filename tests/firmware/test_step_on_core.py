"""The single-precision stateful step on the emulated Cortex-M4F: over a trace of good and
bad inputs (tests/support/steps.py), the core's tau, status and whole state equal the host float
build's bit for bit on every tick (why exactly: tests/firmware/test_embedded_budget.py), and the
float build's tau is within the single build's bound of the double build's
(docs/precision.md: |tau_f − tau_d|∞ ≤ 1e-4·(|tau_d|∞ + 1e-3), here on every tick) with the
same status, both given the same float32 inputs. On ur5_nonlinear: its instructions per
tick (median over the trace's ticks that run the law) within 10 % of the budget recorded
in tests/embedded_budget.json and at most 1.3 times those of the stateless UR5 impedance
law there; its stack within 2 KiB."""

import json

import numpy as np
import pytest

from support.cases import ROOT
from impgen import load
from impgen.firmware.oncore import OnCore
from impgen.pipeline import compile_spec
from support.steps import Stepped, trace, variant_path

pytestmark = pytest.mark.cc
BUDGET = json.loads((ROOT / "tests" / "embedded_budget.json").read_text())
BOUND = 1e-4  # docs/precision.md: the single build's max error, relative to |y|inf + 1e-3
SLACK, RATIO, STACK = 0.10, 1.3, 2048
TICKS = 60


def _run(arm, single, double, oncore, rng):
    """The trace through the core, the host float and the host double build; returns the
    instruction counts and stack of the core's ticks that ran the law."""
    entry = next(e for e in oncore.manifest["functions"] if e["law"] == "step")
    names = [a["name"] for a in entry["inputs"][1:]]
    first = next(trace(arm, np.random.default_rng(1), 1))[1]
    q0 = first["q"].astype(np.float32)
    host, status = single.step_init.call(q0)
    assert status == 0
    core, dbl = host.copy(), double.step_init(q0.astype(np.float64))
    counts, stack = [], 0
    for k, (dt, values, kind) in enumerate(trace(arm, rng, TICKS, bad=0.1)):
        ins = {"dt": np.array([dt], np.float32),
               **{key: np.ravel(v).astype(np.float32) for key, v in values.items()}}
        tau_h, st_h = single.step.call(host, *[ins[n] for n in names])
        tau_c = np.zeros_like(tau_h)
        call = oncore.emulator.call(entry["name"], core, *[ins[n] for n in names], tau_c,
                                    result="int", measure=True)
        assert call.value == st_h, (k, kind, call.value, st_h)
        assert np.array_equal(tau_c, tau_h) and np.array_equal(core, host), (k, kind)
        tau_d, st_d = double.step.call(dbl, *[ins[n].astype(np.float64) for n in names])
        assert st_d == st_h, (k, kind, st_d, st_h)
        err = np.abs(tau_h - tau_d).max() / (np.abs(tau_d).max() + 1e-3)
        assert err <= BOUND, (k, kind, err)
        if st_h in (0, 8, 9, 10):
            counts.append(call.instructions)
        stack = max(stack, call.stack)
    return counts, stack


@pytest.mark.slow
def test_planar_step_on_the_m4f(tmp_path):
    arm = Stepped(variant_path(tmp_path, "p2c"), tmp_path / "double")
    compile_spec(variant_path(tmp_path, "p2c"), tmp_path / "single", precision="single")
    oncore = OnCore(tmp_path / "single", "m4f", tmp_path / "fw")
    counts, stack = _run(arm, load(tmp_path / "single"), arm.ctl, oncore,
                         np.random.default_rng(4))
    assert len(counts) > TICKS // 2 and stack <= STACK


@pytest.mark.slow
def test_ur5_nonlinear_step_on_the_m4f(tmp_path):
    arm = Stepped(ROOT / "generated" / "ur5_nonlinear")
    compile_spec(ROOT / "specs" / "ur5_nonlinear.yaml", tmp_path / "single", precision="single")
    oncore = OnCore(tmp_path / "single", "m4f", tmp_path / "fw")
    counts, stack = _run(arm, load(tmp_path / "single"), arm.ctl, oncore,
                         np.random.default_rng(8))
    median = float(np.median(counts))
    budget = BUDGET["step_m4f"]["ur5_nonlinear"]
    assert abs(median - budget) <= SLACK * budget, (
        f"ur5_nonlinear step: {median:.0f} instructions per tick on the M4F, budget {budget} "
        "(±10 %); if intended, record it in tests/embedded_budget.json")
    assert median <= RATIO * BUDGET["m4f"]["ur5"]["impedance"], median
    assert stack <= STACK, stack
