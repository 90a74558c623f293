"""The single-precision build on the emulated Cortex-M4F keeps its measured cost: executed
instructions per call within 10 % of the budget recorded in tests/embedded_budget.json
(measured by bench/embedded.py; both ways, so that a gain is recorded too), the targets of
docs/benchmarks.md (UR5 impedance ≤ 3,000 instructions, Panda ≤ 6,000, stack ≤ 2 KiB),
and the same results as the host's float build.

Same results, bit for bit: every C operation is one IEEE single operation rounded to
nearest on both sides (x86-64 SSE on the host, FPv4-SP on the core), the float build's
math functions are float arithmetic written out in C, and neither side fuses a multiply
and an add (the M4F images have no vfma/vmla: arm-none-eabi-objdump; the host is not
asked for FMA). bench/embedded.py found 500 of 500 states bit-identical on every arm. A
difference in the last bit would show a change in either (contraction, a libm call, a
double intermediate), so equality is held exactly.
"""

import json
import sys

import numpy as np
import pytest

# impgen.firmware's emulator and ELF reader (the test extra; the zig marker skips the rest)
pytest.importorskip("unicorn")
pytest.importorskip("elftools")

from support.cases import ROOT  # noqa: E402
from impgen import load  # noqa: E402
from impgen.arm import model as model_mod  # noqa: E402
from impgen.spec import read as spec_mod  # noqa: E402
from impgen.firmware.oncore import OnCore  # noqa: E402
from impgen.pipeline import compile_spec  # noqa: E402
from impgen.verify import precision  # noqa: E402

BUDGET = json.loads((ROOT / "tests" / "embedded_budget.json").read_text())
SLACK = 0.10  # a 10 % change in instructions per call is a regression (or a gain to record)
TARGETS = {"ur5": 3000, "panda": 6000,  # impedance, instructions per call (docs/benchmarks.md)
           "ur5_jlp": 3000, "panda_jlp": 6000}  # and with the joint-limit potential
STACK = 2048  # bytes
COUNT = 20  # random regular states per function
pytestmark = [pytest.mark.zig, pytest.mark.cc]  # the core's build and the host's


@pytest.fixture(scope="module", params=[
    pytest.param(arm, id=arm, marks=pytest.mark.slow if arm != "planar2" else ())
    for arm in sorted(BUDGET["m4f"])])  # the quick tier: planar2 (Panda's compile: 15 s)
def on_m4f(request, tmp_path_factory):
    """(arm, OnCore of its single build on the M4F, host float Controller, states)."""
    arm = request.param
    folder = tmp_path_factory.mktemp(f"{arm}-single")
    sys.path.insert(0, str(ROOT / "bench"))
    from embedded import spec_path

    path = spec_path(arm, folder)
    compile_spec(path, folder / "single", precision="single")
    host = load(folder / "single")
    spec = spec_mod.load(path)
    values = precision.inputs(spec, model_mod.build(spec), host, np.random.default_rng(2026), COUNT)
    return arm, OnCore(folder / "single", "m4f", folder / "fw"), host, values


def _runs(oncore, law, values):
    """[(outputs, status, Call)] of ``law`` measured on every state."""
    names = [a["name"] for a in oncore.entries[law]["inputs"]]
    return [oncore.call(law, {k: values[k][i] for k in names}, measure=True)
            for i in range(COUNT)]


def test_instructions_within_budget_and_stack(on_m4f):
    arm, oncore, _, values = on_m4f
    for law, budget in BUDGET["m4f"][arm].items():
        runs = _runs(oncore, law, values)
        median = float(np.median([c.instructions for _, _, c in runs]))
        assert abs(median - budget) <= SLACK * budget, (
            f"{arm} {law}: {median:.0f} instructions per call on the M4F, budget {budget} "
            f"(±{SLACK:.0%}); if intended, record it in tests/embedded_budget.json")
        stack = max(c.stack for _, _, c in runs)
        assert stack <= STACK, f"{arm} {law}: {stack} B of stack"


def test_targets(on_m4f):
    """The issue's targets, held apart from the budget: the worst state counts."""
    arm, oncore, _, values = on_m4f
    if arm not in TARGETS:
        pytest.skip(f"no instruction target for {arm}")
    worst = max(c.instructions for _, _, c in _runs(oncore, "impedance", values))
    assert worst <= TARGETS[arm], (arm, worst)


def test_core_equals_host_float_build(on_m4f):
    """Every budgeted function's outputs and status on the core equal the host float
    build's bit for bit (module docstring: why exactly)."""
    arm, oncore, host, values = on_m4f
    for law in BUDGET["m4f"][arm]:
        fn = host.functions[law]
        for i in range(COUNT):
            args = [values[a["name"]][i] for a in fn.inputs]
            *want, want_status = fn.call(*args)
            outs, status, _ = oncore.call(law, {a["name"]: x for a, x in zip(fn.inputs, args)})
            assert status == want_status, (arm, law, i)
            for got, w in zip(outs, want):
                assert np.array_equal(got, np.ravel(w)), (arm, law, i, got, np.ravel(w))


@pytest.mark.slow
def test_fewer_instructions_than_the_casadi_float_peer(tmp_path):
    """UR5 impedance: at least 1.4× fewer instructions on the M4F than the straightforward
    CasADi route's float C with the same float math functions (bench/float_peer.py), on
    the same states; and the peer computes the same law (error ≤ 1e-4 against impgen's
    float build, the float bound of docs/precision.md)."""
    sys.path.insert(0, str(ROOT / "bench"))
    from embedded import PEERS, peer_build, peer_call
    from straightforward import straightforward_law

    path = ROOT / "specs" / "ur5.yaml"
    compile_spec(path, tmp_path / "single", precision="single")
    host = load(tmp_path / "single")
    spec = spec_mod.load(path)
    md = model_mod.build(spec)
    values = precision.inputs(spec, md, host, np.random.default_rng(2026), COUNT)
    oncore = OnCore(tmp_path / "single", "m4f", tmp_path / "fw")
    ours = np.median([c.instructions for _, _, c in _runs(oncore, "impedance", values)])
    fn = straightforward_law(spec, md)
    emu, _, _, _ = peer_build(fn, tmp_path / "peer", *PEERS["peer"])
    names = fn.name_in()
    runs = [peer_call(emu, md.n, names, values, i, "measure") for i in range(COUNT)]
    peer = np.median([c.instructions for _, c, _ in runs])
    assert peer / ours >= 1.4, (peer, ours)
    tau, _ = host.impedance.batch(*[values[k] for k in names])
    got = np.array([t for _, _, t in runs], float)
    err = np.abs(got - tau).max(axis=1) / (np.abs(tau).max(axis=1) + 1e-3)
    assert err.max() <= 1e-4, err.max()
