"""What the stateful step does, tick by tick, on planar2 with a command k scaling a
potential (docs/conventions.md, "The stateful step"): the filter is the exact
discretization, ΔH is exactly zero when nothing changes, the tank pays what it can and
scales the rest back in closed form, the torque ramps into and out of the hold at the
torque rate, every bad input and every corruption of the state gets its status and leaves
a state the next good call continues from; and the Python API (ctl.step, Stepper)."""

import math

import numpy as np
import pytest

from support.cases import ROOT
from impgen import ImpgenError, StatusError, load
from support.steps import Stepped, stages_text, variant_path

pytestmark = pytest.mark.cc
OK, NONFINITE_INPUT, BAD_COMMAND, TANK_LIMITED, RATE_LIMITED, BAD_DT, BAD_STATE = (
    0, 1, 7, 9, 10, 11, 12)
RATE, DT, TAU = 1000.0, 1e-3, 0.05  # p2c's stages (tests/support/steps.py)


@pytest.fixture(scope="module")
def p2c(tmp_path_factory):
    folder = tmp_path_factory.mktemp("behaviour")
    return Stepped(variant_path(folder, "p2c"), folder / "p2c")


@pytest.fixture(scope="module")
def nofilter(tmp_path_factory):
    """p2c without the filter, with a small tank: a request applies at once where paid."""
    folder = tmp_path_factory.mktemp("nofilter")
    path = variant_path(folder, "p2c")
    text = path.read_text().split("stages:")[0] + stages_text(tank=(0.05, 0.01, 0.1),
                                                               tau=None, rate=None)
    path.write_text(text.replace("name: p2c", "name: p2n"))
    return Stepped(path, folder / "p2n")


Q = np.array([0.4, 1.1])


def _at_rest(arm, e=(0.01, -0.02)):
    """(state, inputs) of the arm at rest at Q with the task error ``e``."""
    x = arm.ctl.endpoint(Q, np.zeros(2))[0]
    state = arm.ctl.step_init(Q)
    return state, dict(q=Q, qd=np.zeros(2), x0=x + np.array(e), v0=np.zeros(2),
                       f_int=np.zeros(2))


def test_filter_is_the_exact_first_order_discretization(p2c):
    """A constant request k = 3 from k = 1: after ticks of any lengths the applied k is
    3 − 2·exp(−t/τ) (the product of the factors exp(−dt/τ)), to rounding."""
    state, values = _at_rest(p2c, e=(0.002, 0.001))
    f = p2c.fields(state)
    rng, t = np.random.default_rng(1), 0.0
    for _ in range(200):
        dt = rng.uniform(0.2e-3, 5e-3)
        t += dt
        _, status = p2c.ctl.step.call(state, dt, c=[3.0], **values)
        assert status in (OK, RATE_LIMITED)
        assert abs(f["c"][0] - (3.0 - 2.0 * math.exp(-t / TAU))) <= 1e-13, (t, f["c"])
    assert 2.9 < f["c"][0] < 3.0


def test_nothing_changes_nothing_is_paid(p2c):
    """At rest with the command held: ΔH and the refill exactly 0, the tank bit for bit
    where it started, status OK once the torque has ramped from the hold."""
    state, values = _at_rest(p2c)
    f = p2c.fields(state)
    start = f["tank_energy"][0]
    for _ in range(50):
        _, status = p2c.ctl.step.call(state, DT, c=[1.0], **values)
        assert f["energy_change"][0] == 0.0 and f["refill"][0] == 0.0
        assert f["tank_energy"][0] == start
    assert status == OK
    e = values["x0"] - p2c.ctl.endpoint(Q, np.zeros(2))[0]
    assert math.isclose(f["energy"][0], 200.0 * e @ e, rel_tol=1e-12)  # H = P at rest


def test_refill_is_capped_at_what_h_lost(p2c):
    """Two ticks at rest, the second with the tool moved by δ (B = 20 N·s/m, so the damper's
    bound is R1 = 20·|δ|²/dt) and the command held: moved away from X0, H grew, and the
    refill is exactly 0 although R1 > 0; moved halfway to X0, R1 is above what H lost and
    the refill is that loss, the state's energy before less after; moved by 1e-3 of the
    error, R1 is below the loss and the refill is R1 (docs/conventions.md, the cap)."""
    x = p2c.ctl.endpoint(Q, np.zeros(2))[0]
    e = np.array([0.01, -0.02])
    for move, expected in ((-0.5, "zero"), (0.5, "loss"), (1e-3, "bound")):
        state, values = _at_rest(p2c, e=tuple(e))
        f = p2c.fields(state)
        p2c.ctl.step.call(state, DT, c=[1.0], **values)
        before = f["energy"][0]
        q = Q + np.linalg.solve(p2c.ctl.jacobian(Q), move * e)
        delta = p2c.ctl.endpoint(q, np.zeros(2))[0] - x
        _, status = p2c.ctl.step.call(state, DT, c=[1.0], **dict(values, q=q))
        assert status in (OK, RATE_LIMITED) and f["energy_change"][0] == 0.0
        bound, loss = 20.0 * (delta @ delta) / DT, before - f["energy"][0]
        assert bound > 0.0, move
        if expected == "zero":
            assert loss < 0.0 and f["refill"][0] == 0.0, (loss, f["refill"][0])
        elif expected == "loss":
            assert bound > loss > 0.0
            assert math.isclose(f["refill"][0], loss, rel_tol=1e-12), (f["refill"][0], loss)
        else:
            assert 0.0 < bound < loss
            assert math.isclose(f["refill"][0], bound, rel_tol=1e-9), (f["refill"][0], bound)


@pytest.mark.slow
def test_tank_pays_what_it_can(nofilter):
    """k: 1 → 4 at the measured e costs ΔH = 3·200·|e|², more than T − min: the change is
    scaled back to (T − min)/ΔH of the way (closed form, P affine in k), T ends at min,
    TANK_LIMITED; further raises are refused while T sits at min; lowering k releases
    energy into T (OK)."""
    arm = nofilter
    state, values = _at_rest(arm, e=(0.03, -0.04))
    f = arm.fields(state)
    e = values["x0"] - arm.ctl.endpoint(Q, np.zeros(2))[0]
    T0, low = f["tank_energy"][0], 0.01
    full = 3.0 * 200.0 * (e @ e)
    assert full > T0 - low
    _, status = arm.ctl.step.call(state, DT, c=[4.0], **values)
    assert status == TANK_LIMITED
    assert math.isclose(f["c"][0], 1.0 + 3.0 * (T0 - low) / full, rel_tol=1e-12)
    assert abs(f["tank_energy"][0] - low) <= 1e-15
    assert math.isclose(f["energy_change"][0], T0 - low, rel_tol=1e-12)
    k = f["c"][0]
    _, status = arm.ctl.step.call(state, DT, c=[4.0], **values)
    assert status == TANK_LIMITED and f["c"][0] == k and f["energy_change"][0] == 0.0
    _, status = arm.ctl.step.call(state, DT, c=[1.0], **values)
    assert status == OK and f["c"][0] == 1.0
    assert math.isclose(f["tank_energy"][0], low + (k - 1.0) * 200.0 * (e @ e), rel_tol=1e-12)


def _steady(arm, ticks=100):
    state, values = _at_rest(arm)
    for _ in range(ticks):
        tau, status = arm.ctl.step.call(state, DT, c=[1.0], **values)
    assert status == OK
    return state, values, tau


def test_hold_ramps_at_the_torque_rate(p2c):
    """A NaN q: NONFINITE_INPUT with a torque that moves toward zero (the hold where q is
    not finite) by exactly rate·dt per tick; good inputs again: back toward the law at
    the same rate (RATE_LIMITED), then OK."""
    state, values, law = _steady(p2c)
    bad = dict(values, q=np.array([np.nan, 1.1]))
    prev = law
    for k in range(5):
        tau, status = p2c.ctl.step.call(state, DT, c=[1.0], **bad)
        assert status == NONFINITE_INPUT
        want = np.sign(prev) * np.maximum(np.abs(prev) - RATE * DT, 0.0)
        assert np.allclose(tau, want, rtol=0, atol=1e-12), (k, tau, want)
        prev = tau
    statuses = []
    for _ in range(40):
        tau, status = p2c.ctl.step.call(state, DT, c=[1.0], **values)
        assert np.all(np.abs(tau - prev) <= RATE * DT * (1 + 1e-12))
        statuses.append(status)
        prev = tau
    assert statuses[0] == RATE_LIMITED and statuses[-1] == OK
    assert np.allclose(tau, law, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("dt, status, moves", [(0.0, BAD_DT, 0.0), (-1e-3, BAD_DT, 0.0),
                                               (float("nan"), NONFINITE_INPUT, 0.0),
                                               (float("inf"), NONFINITE_INPUT, 0.0),
                                               (0.5, BAD_DT, 0.01)])
def test_bad_dt(p2c, dt, status, moves):
    """A dt that is not finite and positive leaves the torque where it was; one above
    max_dt moves it toward the hold by at most rate·max_dt. The state keeps its
    parameters and tank; the next good tick is the law's again."""
    state, values, law = _steady(p2c)
    before = state.copy()
    tau, got = p2c.ctl.step.call(state, dt, c=[1.0], **values)
    assert got == status
    assert np.all(np.abs(tau - law) <= RATE * moves * (1 + 1e-12))
    if moves == 0.0:
        assert np.array_equal(tau, law)
    f, was = p2c.fields(state), p2c.fields(before)
    for name in ("c", "tank_energy", "energy", "x_last"):
        assert np.array_equal(f.get(name, 0), was.get(name, 0)), name
    assert f["x_valid"][0] == 0.0  # no refill from a tick the law did not run
    _, got = p2c.ctl.step.call(state, DT, c=[1.0], **values)
    assert got in (OK, RATE_LIMITED)


BAD_INPUTS = [("q", [np.nan, 1.1], NONFINITE_INPUT), ("qd", [0.0, np.inf], NONFINITE_INPUT),
              ("x0", [np.nan, 0.0], NONFINITE_INPUT), ("v0", [0.0, -np.inf], NONFINITE_INPUT),
              ("f_int", [np.nan, 0.0], NONFINITE_INPUT), ("c", [np.nan], NONFINITE_INPUT),
              ("c", [4.5], BAD_COMMAND), ("c", [0.0], BAD_COMMAND)]


@pytest.mark.parametrize("name, value, status", BAD_INPUTS,
                         ids=[f"{n}-{v}" for n, v, _ in BAD_INPUTS])
def test_bad_input_never_poisons_the_state(p2c, name, value, status):
    state, values, law = _steady(p2c)
    before = p2c.fields(state.copy())
    args = dict(values, c=[1.0])
    args[name] = np.array(value)
    tau, got = p2c.ctl.step.call(state, DT, **args)
    assert got == status and np.all(np.isfinite(state)) and np.all(np.isfinite(tau))
    assert np.all(np.abs(tau - law) <= RATE * DT * (1 + 1e-12))
    f = p2c.fields(state)
    assert f["c"][0] == before["c"][0] and f["tank_energy"][0] == before["tank_energy"][0]
    _, got = p2c.ctl.step.call(state, DT, c=[1.0], **values)
    assert got in (OK, RATE_LIMITED)


CORRUPTIONS = [("zero", None), ("ready", 0.0), ("tau", np.nan), ("c", 9.0), ("c", np.inf),
               ("tank_energy", -1.0), ("tank_energy", 1.5), ("tank_energy", np.nan),
               ("energy", np.nan), ("x_valid", 0.5), ("x_last", np.inf)]


@pytest.mark.parametrize("name, value", CORRUPTIONS, ids=[f"{n}-{v}" for n, v in CORRUPTIONS])
def test_corrupted_state(p2c, name, value):
    """BAD_STATE, the hold (ramped from the state's tau where that is finite), only tau
    written; step_init recovers it."""
    state, values, law = _steady(p2c)
    if name == "zero":  # memory never set up by step_init
        state[:] = 0.0
    else:
        p2c.fields(state)[name].flat[0] = value
    kept = state.copy()
    tau, status = p2c.ctl.step.call(state, DT, c=[1.0], **values)
    assert status == BAD_STATE and np.all(np.isfinite(tau))
    tau_at = p2c.ctl.step.fields["tau"]["offset"]
    others = np.r_[0:tau_at, tau_at + 2:len(state)]
    assert np.array_equal(state[others], kept[others], equal_nan=True)
    if np.all(np.isfinite(kept[tau_at:tau_at + 2])):
        assert np.all(np.abs(tau - kept[tau_at:tau_at + 2]) <= RATE * DT * (1 + 1e-12))
    state[:] = p2c.ctl.step_init(Q)
    _, status = p2c.ctl.step.call(state, DT, c=[1.0], **values)
    assert status in (OK, RATE_LIMITED)


def test_failed_step_init(p2c):
    state, status = p2c.ctl.step_init.call(np.array([np.nan, 0.0]))
    assert status == NONFINITE_INPUT and np.all(np.isfinite(state))
    assert p2c.fields(state)["ready"][0] == 0.0 and not p2c.fields(state)["tau"].any()
    _, values = _at_rest(p2c)
    assert p2c.ctl.step.call(state, DT, c=[1.0], **values)[1] == BAD_STATE
    with pytest.raises(StatusError) as info:
        p2c.ctl.step_init([np.nan, 0.0])
    assert info.value.status == NONFINITE_INPUT and info.value.outputs[0].shape == state.shape


def test_step_init_is_the_hold_at_rest(p2c):
    """tau = S(q) (the impedance hold with qd = 0), c = the defaults, T = initial."""
    f = p2c.fields(p2c.ctl.step_init(Q))
    hold, status = p2c.ctl.impedance.call(Q, np.zeros(2), np.full(2, np.nan), np.zeros(2),
                                          np.zeros(2), [1.0])
    assert status == NONFINITE_INPUT and np.array_equal(f["tau"], hold)
    assert f["c"][0] == 1.0 and f["tank_energy"][0] == 0.5 and f["ready"][0] == 1.0


def test_python_api(p2c):
    """ctl.step raises StatusError on a non-OK status (the state updated all the same);
    Stepper holds a state; shapes and the state's type are checked."""
    ctl = p2c.ctl
    stepper = ctl.stepper(Q)
    _, values = _at_rest(p2c)
    for _ in range(100):
        tau, status = stepper.step(DT, values["q"], values["qd"], values["x0"], values["v0"],
                                   values["f_int"], c=[2.0])
    assert status == stepper.status == OK
    assert 1.8 < stepper["c"][0] < 2.0 and "tank_energy" in stepper.fields
    assert stepper.reset(Q) == OK and stepper["c"][0] == 1.0
    state = ctl.step_init(Q)
    with pytest.raises(StatusError) as info:
        ctl.step(state, 0.0, c=[1.0], **values)
    assert info.value.status == BAD_DT and np.all(np.isfinite(info.value.outputs[0]))
    with pytest.raises(ValueError, match="state must be"):
        ctl.step.call(state[:-1].copy(), DT, c=[1.0], **values)
    with pytest.raises(ValueError, match="state must be"):
        ctl.step.call(state.astype(np.float32), DT, c=[1.0], **values)
    with pytest.raises(ValueError, match="x0 must have shape"):
        ctl.step.call(state, DT, c=[1.0], **dict(values, x0=np.zeros(3)))
    assert "state" in ctl.step.__doc__ and "in place" in ctl.step.__doc__
    with pytest.raises(ImpgenError, match="no stateful step"):
        load(ROOT / "generated" / "planar2").stepper(Q)
