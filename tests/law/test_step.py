"""The stateful step ``<name>_step`` (docs/conventions.md, "The stateful step") against its
independent implementation impgen.verify.refstep, over traces of random good and bad
inputs: the same status on every tick, tau and every state field within RTOL; and along
every trace the invariants the step promises: |tau_k − tau_{k−1}| ≤ rate·dt (dt capped at
max_dt, 0 for a bad dt) on every tick, holds included; T within [min, max]; a state that
stays finite.

RTOL = 1e-12 relative (floored at one SI unit, as cases.close): the two sides compute the
same stages on the same numbers in a different order (the C's straight-line code and LU
solve against numpy), and the law's torque differs by the rounding of two algorithms
(tests/law/test_law.py holds it to 1e-9; on these arms, away from singularities, it stays near
1e-14). Nothing along a trace amplifies a difference: the filter contracts, the tank adds.

The traces: the reference's impedance law on short traces of every variant (its dynamics
are slow in numpy), and on 10^4 ticks of planar2 the C's stateless impedance law in its
place (tests/law/test_law.py checks that law against the reference), so that the stages alone
are compared over a long run.
"""


import numpy as np
import pytest

from support.steps import VARIANTS, Stepped, trace, variant_path

pytestmark = pytest.mark.cc
RTOL = 1e-12
LAW = (0, 4, 8, 9, 10)  # the law's torque: OK, SINGULAR, SATURATED, TANK_LIMITED, RATE_LIMITED
QUICK = ("p2c",)  # the quick tier's variant; the others, and the long traces, are slow


class _Arms(dict):
    """The variants, each compiled when first asked for."""

    def __init__(self, folder):
        super().__init__()
        self.folder = folder

    def __missing__(self, name):
        arm = self[name] = Stepped(variant_path(self.folder, name), self.folder / name)
        return arm


@pytest.fixture(scope="module")
def arms(tmp_path_factory):
    return _Arms(tmp_path_factory.mktemp("stepped"))


def _close(a, b):
    """Within RTOL, and NaN where the other is NaN (a corrupted state kept as it was)."""
    a, b = np.ravel(a).astype(float), np.ravel(b).astype(float)
    nan = np.isnan(b)
    if nan.any():
        if not np.array_equal(np.isnan(a), nan):
            return False
        a, b = a[~nan], b[~nan]
    return bool(np.abs(a - b).max(initial=0.0) <= RTOL * max(np.abs(b).max(initial=0.0), 1.0))


def _close_fields(a, b, which):
    """:func:`_close` field by field: each field's scale its own largest |value|."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    nan = np.isnan(b)
    if not np.array_equal(np.isnan(a), nan):
        return False
    scale = np.ones(which.max() + 1)
    np.maximum.at(scale, which[~nan], np.abs(b[~nan]))
    return bool(np.all(np.abs(a - b)[~nan] <= RTOL * scale[which[~nan]]))


def _rate_ok(arm, prev, tau, dt):
    rate = arm.spec.stages.torque_rate_limit
    if rate is None or not np.all(np.isfinite(prev)):  # a corrupted tau: nothing to limit
        return True
    max_dt = arm.spec.stages.max_dt
    d = dt if np.isfinite(dt) and dt > 0 else 0.0
    d = min(d, max_dt) if max_dt is not None else d
    return np.all(np.abs(tau - prev) <= np.asarray(rate) * d * (1 + 1e-12) + 1e-12)


def run(arm, ref, rng, steps, bad=0.03):
    """The C and ``ref`` over one trace; returns {status: count}. Asserts agreement and
    the invariants on every tick; now and then corrupts both states and recovers them."""
    ctl = arm.ctl
    q0 = next(trace(arm, np.random.default_rng(rng.integers(1 << 30)), 1))[1]["q"]
    gains = {k: g for k, g in arm.gains(rng).items()}
    state = ctl.step_init(q0, **{k: g.ravel() for k, g in gains.items()})
    rstate, rst = ref.init(q0, **gains)
    assert rst == 0
    tank = arm.spec.stages.energy_tank
    at = ctl.step.fields["tau"]["offset"]
    tau_at = slice(at, at + arm.model.n)
    counts = {}
    for k, (dt, values, kind) in enumerate(trace(arm, rng, steps, bad)):
        if rng.random() < 0.004:  # a corrupted state, then (later) step_init
            _corrupt(arm, state, rstate, rng)
        prev = state.copy()
        tau, status = ctl.step.call(state, dt, **{key: np.ravel(v) for key, v in values.items()})
        rtau, rstatus, rstate = ref.step(rstate, dt, **values)
        counts[status] = counts.get(status, 0) + 1
        assert status == rstatus, (k, kind, status, rstatus)
        assert _close(tau, rtau), (k, kind, status, tau, rtau)
        want, which = arm.layout(rstate)
        if not _close_fields(state, want, which):
            raise AssertionError((k, kind, status, dict(zip(arm.fields(state), zip(
                arm.fields(state).values(), arm.fields(want).values())))))
        assert status == 12 or np.all(np.isfinite(state)), (k, kind)  # a bad input: finite
        fields = arm.fields(state)
        assert _rate_ok(arm, prev[tau_at], tau, dt), (k, kind, status)
        if tank is not None and status != 12:
            assert tank.low <= fields["tank_energy"][0] <= tank.high, (k, fields)
        if status == 12 and rng.random() < 0.2:  # BAD_STATE: step_init recovers it
            q = values["q"] if np.all(np.isfinite(values["q"])) else q0
            state[:] = ctl.step_init(q, **{g: np.ravel(v) for g, v in gains.items()})
            rstate, _ = ref.init(q, **gains)
    return counts


def _corrupt(arm, state, rstate, rng):
    """The same corruption of the C's and the reference's state."""
    fields = arm.fields(state)
    name = list(fields)[rng.integers(len(fields))]
    value = {"tank_energy": -1.0, "ready": 0.0, "x_valid": 0.5}.get(name, np.nan)
    fields[name].flat[0] = value
    rstate[name] = np.array(rstate[name], dtype=float)
    rstate[name].flat[0] = value


@pytest.mark.parametrize("name", [pytest.param(n, marks=() if n in QUICK else pytest.mark.slow)
                                  for n in VARIANTS if n != "u5b"])  # u5b: too slow here
def test_trace_against_the_reference(arms, name):
    """A short trace through the reference's own impedance law: the law, the stages and
    the statuses at once."""
    arm = arms[name]
    counts = run(arm, arm.ref, np.random.default_rng(sum(map(ord, name))), 200, bad=0.06)
    assert counts.get(0, 0) + counts.get(10, 0) > 100, counts  # mostly the law's torque
    assert len(counts) >= 4, counts  # and the bad inputs' statuses


@pytest.mark.slow
def test_ten_thousand_ticks(arms):
    """10^4 ticks of p2c, the C's stateless law in the reference's place: the tank limits,
    the filter, the rate limit and every bad input, against refstep."""
    arm = arms["p2c"]
    counts = run(arm, arm.compiled_law(), np.random.default_rng(21), 10_000)
    for code in (0, 1, 7, 9, 10, 11, 12):  # OK .. BAD_STATE: each seen
        assert counts.get(code, 0) > 0, (code, counts)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["p2q", "a3rt", "a3d",
                                  pytest.param("u5b", marks=pytest.mark.campaign)])
def test_long_trace_stages(arms, name):
    """1000 ticks (u5b 300) of the other variants with the C's stateless law in the reference's
    place (p2q: the bisection; a3rt: run-time gains, torque limits; a3d: no refill; u5b: a
    pose arm's refill through the Schur complement of a run-time B)."""
    arm, ticks = arms[name], 300 if name == "u5b" else 1000  # u5b: its compile is the cost
    counts = run(arm, arm.compiled_law(), np.random.default_rng(5), ticks)
    assert sum(counts.get(code, 0) for code in LAW) > 0.7 * ticks, counts


@pytest.mark.slow
def test_ur5_nonlinear_from_generated():
    """The committed ur5_nonlinear (a pose arm with a command and a tank): a short trace
    against the reference, and its manifest's state as the header lays it out."""
    from support.cases import ROOT

    arm = Stepped(ROOT / "generated" / "ur5_nonlinear")
    counts = run(arm, arm.compiled_law(), np.random.default_rng(3), 400, bad=0.05)
    assert counts.get(0, 0) + counts.get(10, 0) > 200, counts
    header = (ROOT / "generated" / "ur5_nonlinear" / "ur5_nonlinear.h").read_text()
    state = arm.ctl.manifest["state"]
    assert f"#define UR5_NONLINEAR_STATE_SIZE {state['size']}\n" in header
    for f in state["fields"]:
        assert f"#define UR5_NONLINEAR_STATE_{f['name'].upper()} {f['offset']}  /* " in header
