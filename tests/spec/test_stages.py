"""The spec's ``stages:`` (docs/spec.md, "Stages"): every bad value a SpecError at its line
and key, the refusals at check time (a force-form K or B beside an energy tank, stages
without the impedance law), what ``impgen check`` says, and the stateful step's manifest
and header (the state's layout given the same way in both)."""

import json
import re

import pytest

from support.cases import ROOT
from impgen import SpecError
from impgen.__main__ import main
from impgen.pipeline import compile_spec
from impgen.spec.read import loads
from support.steps import PLANAR2, stages_text

GOOD = PLANAR2 + stages_text()

# (id, stages text appended to planar2, message regex, text that marks the expected line)
BAD = [
    ("not-mapping", "stages: 3\n", r"expected a mapping, got int 3", "stages:"),
    ("unknown-key", "stages:\n  comand_filter: 0.1\n", r"unknown key 'comand_filter' \(did you "
     r"mean 'command_filter'", "comand_filter"),
    ("tank-not-mapping", "stages:\n  energy_tank: 2.0\n", r"expected a mapping", "energy_tank"),
    ("tank-missing", "stages:\n  energy_tank: {initial: 1.0, min: 0.1}\n",
     r"missing required key 'max'", "energy_tank"),
    ("tank-unknown", "stages:\n  energy_tank: {initial: 1.0, min: 0.1, max: 2.0, cap: 3}\n",
     r"unknown key 'cap'", "energy_tank"),
    ("tank-negative", "stages:\n  energy_tank:\n    initial: 1.0\n    min: -0.1\n    max: 2.0\n",
     r"must be >= 0, got -0.1", "min: -0.1"),
    ("tank-nan", "stages:\n  energy_tank:\n    initial: .nan\n    min: 0.1\n    max: 2.0\n",
     r"finite", "initial: .nan"),
    ("tank-huge", "stages:\n  energy_tank:\n    initial: 1.0\n    min: 0.1\n    max: 1.0e+12\n",
     r"magnitude must be at most 1e\+09", "max: 1.0e+12"),
    ("tank-order", "stages:\n  energy_tank:\n    initial: 1.0\n    min: 2.0\n    max: 2.0\n",
     r"max \(2 J\) must be greater than min \(2 J\)", "max: 2.0"),
    ("tank-initial", "stages:\n  energy_tank:\n    initial: 3.0\n    min: 0.1\n    max: 2.0\n",
     r"initial \(3 J\) must lie in \[min, max\] = \[0.1, 2\] J", "initial: 3.0"),
    ("rate-zero", "stages:\n  torque_rate_limit: 0\n", r"must be > 0, got 0",
     "torque_rate_limit"),
    ("rate-string", "stages:\n  torque_rate_limit: fast\n", r"expected a number, got str",
     "torque_rate_limit"),
    ("rate-list", "stages:\n  torque_rate_limit: [100.0, 200.0, 300.0]\n",
     r"a list of 2 numbers \(one per joint: shoulder, elbow\), got a list of 3",
     "torque_rate_limit"),
    ("rate-element", "stages:\n  torque_rate_limit:\n    - 100.0\n    - -5.0\n",
     r"must be > 0, got -5", "- -5.0"),
    ("filter-zero", "stages:\n  command_filter: 0.0\n", r"must be > 0, got 0", "command_filter"),
    ("filter-long", "stages:\n  command_filter: 1.0e+4\n", r"at most 1000", "command_filter"),
    ("max-dt-negative", "stages:\n  max_dt: -0.001\n", r"must be > 0", "max_dt"),
    ("max-dt-bool", "stages:\n  max_dt: true\n", r"expected a number, got bool", "max_dt"),
]


def _line_of(text, marker):
    return text.count("\n", 0, text.index(marker)) + 1


@pytest.mark.parametrize("case", BAD, ids=[c[0] for c in BAD])
def test_bad_stages_message_and_line(case):
    _, extra, message, marker = case
    text = PLANAR2 + extra
    with pytest.raises(SpecError) as info:
        loads(text, "arm.yaml")
    err = info.value
    assert re.search(message, err.message), err.message
    assert err.line == _line_of(text, marker), (err.line, str(err))
    assert err.key.startswith("stages"), err.key
    assert str(err).startswith(f"arm.yaml:{err.line}:")


def test_good_stages_read():
    st = loads(GOOD, "a.yaml").stages
    assert (st.energy_tank.initial, st.energy_tank.low, st.energy_tank.high) == (0.5, 0.1, 1.0)
    assert st.torque_rate_limit == (1000.0, 1000.0) and st.command_filter == 0.05
    assert st.max_dt == 0.01
    listed = loads(PLANAR2 + "stages:\n  torque_rate_limit: [100.0, 50.0]\n", "a.yaml").stages
    assert listed.torque_rate_limit == (100.0, 50.0) and listed.energy_tank is None
    assert loads(PLANAR2 + "stages: {}\n", "a.yaml").stages.command_filter is None
    assert loads(PLANAR2, "a.yaml").stages is None


FORCE_K = 'K: {force: ["400*e[0]", "400*e[1]"]}'
FORCE_B = 'B: {force: ["20*de[0]", "20*de[1]"]}'


@pytest.mark.parametrize("old, new, key", [("K: 400.0   # N/m", FORCE_K, "K"),
                                           ("B: 20.0    # N·s/m", FORCE_B, "B")])
def test_force_form_with_a_tank_is_refused(old, new, key):
    """A force-form K has no potential to meter, a force-form B no dissipation to bound:
    refused at the energy_tank line with the reason; without a tank the step is fine."""
    text = PLANAR2.replace(old, new) + stages_text()
    with pytest.raises(SpecError) as info:
        loads(text, "arm.yaml")
    msg = info.value.message
    assert f"energy_tank cannot meter a force-form {key}" in msg, msg
    assert ("no potential" if key == "K" else "cannot be bounded from below") in msg, msg
    assert info.value.line == _line_of(text, "energy_tank") and info.value.key == \
        "stages.energy_tank"
    assert loads(PLANAR2.replace(old, new) + stages_text(tank=None), "a.yaml").stages


def test_stages_need_the_impedance_law():
    text = PLANAR2.replace("gravity_compensation: true",
                           "gravity_compensation: true\nlaws: [stiffness]") + stages_text()
    with pytest.raises(SpecError, match="stages wrap the impedance law") as info:
        loads(text, "arm.yaml")
    assert info.value.line == _line_of(text, "stages:")


def test_check_says_what_the_step_has(tmp_path, capsys):
    path = tmp_path / "arm.yaml"
    path.write_text(GOOD)
    assert main(["check", str(path)]) == 0
    out = capsys.readouterr().out
    assert ("; stateful step planar2_step: command filter 0.05 s, energy tank 0.5 J in "
            "[0.1, 1] J, refilled by the damper, torque rate limit 1000 N*m/s, max_dt "
            "0.01 s\n") in out, out
    path.write_text(PLANAR2)
    assert main(["check", str(path)]) == 0
    assert "stateful" not in capsys.readouterr().out


@pytest.mark.slow  # compiles the step
def test_check_builds_and_evaluates_the_step(tmp_path, capsys, monkeypatch):
    """impgen check builds the step and runs one tick of its arithmetic from step_init's
    state at the nominal states (impgen.checks): the tick agrees with the C's first step
    from step_init (its status and torque), and a step whose arithmetic gives a NaN
    is refused at the stages line, as a law's is at its key."""
    from impgen import checks, pipeline
    from impgen.law.step import Step
    from impgen.runtime.controller import load

    path = tmp_path / "arm.yaml"
    path.write_text(GOOD)
    spec, model, laws, step = pipeline.validate(path)
    assert step is not None and step.field("tank_energy").size == 1
    q = [0.3, 1.2]
    values = {"q": q, "qd": [0.1, -0.2], "x0": [0.5, -0.3], "v0": [0.0, 0.0],
              "f_int": [1.0, 0.5], "c": []}
    state = checks._initial_state(spec, model, step)
    tau, status, ok, nxt = step.evaluate(state, 1e-3, **values)
    assert ok and status in (0, 9) and nxt[step.field("ready").offset] == 1.0
    stepper = load(path, tmp_path / "gen").stepper(q)
    # the last torque at the tick's, so that the C's rate limit (after the arithmetic) lets
    # the same torque through
    stepper.state[step.field("tau").offset:][:2] = tau
    want_tau, want_status = stepper.step(1e-3, **{k: v for k, v in values.items() if k != "c"})
    assert want_status == status
    assert max(abs(a - b) for a, b in zip(tau, want_tau)) <= 1e-12 * max(1.0, max(abs(tau)))

    def poisoned(self, state, dt, **values):
        return float("nan") * state[:2], 0, True, state

    monkeypatch.setattr(Step, "evaluate", poisoned)
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"arm.yaml:{_line_of(GOOD, 'stages:')}:" in err and "planar2_step would be NaN" in err


def test_cli_one_line_error(tmp_path, capsys):
    path = tmp_path / "arm.yaml"
    path.write_text(PLANAR2 + "stages:\n  max_dt: 0\n")
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {path}:{_line_of(path.read_text(), 'max_dt')}:")
    assert "Traceback" not in err and err.count("\n") == 1


def test_manifest_and_header_give_the_same_state(tmp_path):
    """The manifest's state (size, fields with offsets, shapes and units), the step and
    step_init entries (pointer arguments, dt of shape [1]), and the header's named
    offsets and prototypes, which a firmware build uses."""
    path = tmp_path / "planar2.yaml"
    path.write_text(GOOD)
    compile_spec(path, tmp_path / "out")
    manifest = json.loads((tmp_path / "out" / "planar2.json").read_text())
    header = (tmp_path / "out" / "planar2.h").read_text()
    state = manifest["state"]
    names = [f["name"] for f in state["fields"]]
    assert {"tank_energy", "tau", "ready", "energy", "energy_change", "refill"} <= set(names)
    assert "c" not in names  # planar2 has no commands
    offset = 0
    for f in state["fields"]:
        assert f["offset"] == offset and {"name", "shape", "unit", "doc"} <= set(f)
        assert f"#define PLANAR2_STATE_{f['name'].upper()} {offset}  /* " in header
        offset += f["shape"][0]
    assert state["size"] == offset and f"#define PLANAR2_STATE_SIZE {offset}\n" in header
    entries = {f["law"]: f for f in manifest["functions"]}
    step, init = entries["step"], entries["step_init"]
    assert [a["name"] for a in step["inputs"]] == ["state", "dt", "q", "qd", "x0", "v0",
                                                   "f_int"]
    assert step["inputs"][0] == {"name": "state", "c_type": "double *", "shape": [offset],
                                 "layout": "vector", "unit": "see state.fields",
                                 "doc": "the step's state (state.fields)", "inout": True}
    assert step["inputs"][1]["shape"] == [1] and step["inputs"][1]["unit"] == "s"
    assert [a["name"] for a in step["outputs"]] == ["tau"]
    assert [a["name"] for a in init["inputs"]] == ["q"] and init["outputs"][0]["name"] == "state"
    assert step["wraps"] == "planar2_impedance" == init["wraps"]
    assert set(step["status_codes"]) == {"0", "1", "4", "5", "9", "10", "11", "12"}
    assert manifest["stages"] == {"energy_tank": {"initial": 0.5, "min": 0.1, "max": 1.0},
                                  "torque_rate_limit": [1000.0, 1000.0],
                                  "command_filter": 0.05, "max_dt": 0.01, "observer": None}
    assert ("int planar2_step(double *state, const double *dt, const double *q, const double "
            "*qd, const double *x0, const double *v0, const double *f_int, double *tau);"
            in header)
    assert "int planar2_step_init(const double *q, double *state);" in header
    for code in ("TANK_LIMITED 9", "RATE_LIMITED 10", "BAD_DT 11", "BAD_STATE 12"):
        assert f"#define PLANAR2_{code}  /* " in header
    committed = (ROOT / "generated" / "planar2" / "planar2.h").read_text()
    assert "STATE" not in committed and "TANK_LIMITED" not in committed
