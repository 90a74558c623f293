"""Torque limits (the spec's ``torque_limits``, docs/spec.md): every law of the generated C
clips each tau_i to [-limit_i, limit_i] and returns SATURATED when the law was otherwise OK
and a component was clipped; the hold and SINGULAR's fallback are clipped too and keep
their status (docs/conventions.md, "Status codes").

Checked on planar2 and the UR5 with limits below the torques of some random states and
above those of others: the C against impgen.verify.reference (which clips by its own rule) and
against the CasADi law, statuses exactly, tau to cases.RTOL (1e-9 relative, floored at one
N·m: the rounding of two different algorithms, as in tests/law/test_law.py); a clipped
component is exactly ±limit (the C writes the limit's literal). SATURATED is predicted
from the reference's unclipped torque. Also: NaN inputs, an overflowing torque, the
float build, ``effort`` read from the UR5's URDF (parsed here with xml.etree), the CLI,
``impgen simulate`` and bad specs.
"""

import json
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from support import holdref
from support.arms import states
from support.cases import ROOT, close
from support.compiled import Arm
from support.specs import variant
from impgen import SpecError, load
from impgen.verify import reference as ref
from impgen.spec import read as spec_mod
from impgen.__main__ import main
from impgen.spec.sources import resolve

pytestmark = pytest.mark.cc
SATURATED, OK, SINGULAR = 8, 0, 4  # the documented codes (docs/conventions.md)
NONFINITE_INPUT, NONFINITE_OUTPUT, BAD_QUATERNION = 1, 5, 2
# Limits (N·m) below the median |tau_i| of some laws at the random states and above that
# of others, so that every law meets both clipped and unclipped states.
LIMITS = {"planar2": [15.0, 8.0], "ur5": [60.0, 80.0, 40.0, 15.0, 12.0, 8.0]}


class LimitedArm(Arm):
    """A shipped spec with its LIMITS (:func:`_limited`)."""

    @property
    def limits(self):
        return np.array(self.spec.torque_limits)


def _limited(name, folder, precision=None):
    """The shipped spec ``name`` as <name>tl with ``torque_limits: LIMITS[name]``, compiled
    into ``folder`` in ``precision`` (the spec's if None) and loaded."""
    path = variant(folder, name, f"{name}tl", append=f"torque_limits: {LIMITS[name]}\n")
    return LimitedArm.compiled(path, folder / f"gen-{precision or 'double'}", precision,
                               name=name)


@pytest.fixture(scope="module", params=["planar2", pytest.param("ur5", marks=pytest.mark.slow)])
def arm(request, tmp_path_factory):
    return _limited(request.param, tmp_path_factory.mktemp(request.param))


def _check_clip(arm, tau, unclipped):
    """Clipped components exactly ±limit, the others as unclipped (to cases.RTOL)."""
    over = np.abs(unclipped) > arm.limits
    assert np.array_equal(tau[over], np.sign(unclipped[over]) * arm.limits[over])
    assert np.all(np.abs(tau) <= arm.limits)
    assert close(tau[~over], unclipped[~over])


def test_c_equals_reference_and_saturates_exactly_when_over(arm):
    rng = np.random.default_rng(23)
    seen = {law: {True: 0, False: 0} for law in arm.spec.laws}
    for q, qd in states(rng, arm.model.n, count=12):
        inputs = arm.inputs(rng, q, qd)
        for law in arm.spec.laws:
            tau_c, status_c = arm.call(law, inputs)
            tau_r, status_r = arm.reference(law, inputs)
            tau_u, status_u = arm.reference(law, inputs, torque_limits=None)
            tau_s, status_s = arm.casadi(law, inputs)
            margin = np.min(np.abs(np.abs(tau_u) - arm.limits) / arm.limits)
            assert margin > 1e-6, "a torque within rounding of its limit: pick another seed"
            assert status_c == status_r == status_s, (law, status_c, status_r, status_s)
            assert close(tau_c, tau_r), (law, close(tau_c, tau_r))
            assert close(tau_s, tau_c), (law, close(tau_s, tau_c))
            over = bool(np.any(np.abs(tau_u) > arm.limits))
            if status_u == OK:
                assert status_c == (SATURATED if over else OK), (law, status_c)
                seen[law][over] += 1
            else:  # SINGULAR (a near-singular random state): clipped, status kept
                assert status_c == status_u
            if status_c in (OK, SATURATED, SINGULAR):
                _check_clip(arm, tau_c, tau_u)
    for law, counts in seen.items():  # the limits reach both kinds of state for every law
        assert counts[True] and counts[False], (law, counts)


def test_singular_fallback_is_clipped_and_stays_singular(tmp_path):
    arm = _limited("planar2", tmp_path)
    q, qd = np.array([0.3, 0.0]), np.array([1.5, -1.0])  # arm stretched: J singular
    inputs = dict(q=q, qd=qd, x0=ref.task_x(arm.model, q) + [0.1, -0.2], v0=[0.5, 0.5],
                  f_int=[3.0, -2.0])
    tau_u, status_u = arm.reference("impedance", inputs, torque_limits=None)
    assert status_u == SINGULAR and np.any(np.abs(tau_u) > arm.limits), tau_u
    tau_c, status_c = arm.call("impedance", inputs)
    assert status_c == SINGULAR
    _check_clip(arm, tau_c, tau_u)


def test_hold_is_clipped_and_keeps_its_status(arm):
    """NaN in x0 or v0: NONFINITE_INPUT with the hold, clipped (holdref clips it by the
    documented rule); NaN in q: zero; an overflowing torque: NONFINITE_OUTPUT, never
    SATURATED (the C checks tau before it clips, so an infinity is not made a limit)."""
    rng = np.random.default_rng(4)
    clipped_holds = 0
    for q, qd in states(rng, arm.model.n, count=4):
        qd = qd * 20  # a hold -D·qd beyond the limits
        base = arm.inputs(rng, q, qd)
        for law in arm.spec.laws:
            for key in ("x0", "v0"):
                if key not in [a["name"] for a in arm.c.functions[law].inputs]:
                    continue
                inputs = dict(base, **{key: np.full_like(base[key], np.nan)})
                tau, status = arm.call(law, inputs)
                hold = holdref.reference_hold(law, arm.spec, arm.model, q, qd)
                unclipped = holdref.expected(law, arm.spec.gravity_compensation,
                                             holdref.damping(arm.spec, arm.model),
                                             ref.gravity_torque(arm.model, q), qd)
                assert status == NONFINITE_INPUT and np.all(np.isfinite(tau))
                assert close(tau, hold) and np.all(np.abs(tau) <= arm.limits)
                assert arm.reference(law, inputs)[1] == status
                assert close(tau, arm.reference(law, inputs)[0])
                _check_clip(arm, tau, unclipped)
                clipped_holds += bool(np.any(np.abs(unclipped) > arm.limits))
            tau, status = arm.call(law, dict(base, q=np.full(arm.model.n, np.nan)))
            assert status == NONFINITE_INPUT and np.array_equal(tau, np.zeros(arm.model.n))
            huge = dict(base, x0=np.array(base["x0"]) + 1e308)
            if arm.spec.task == "pose":
                huge["x0"][3:] = base["x0"][3:]
            if "x0" in [a["name"] for a in arm.c.functions[law].inputs]:
                tau, status = arm.call(law, huge)
                tau_r, status_r = arm.reference(law, huge)
                assert status == status_r == NONFINITE_OUTPUT, (law, status, status_r)
                assert close(tau, tau_r) and np.all(np.abs(tau) <= arm.limits)
    assert clipped_holds  # some hold was beyond the limits


@pytest.mark.slow  # compiles the UR5
def test_bad_quaternion_hold_is_clipped(tmp_path):
    arm = _limited("ur5", tmp_path)
    q, qd = np.full(6, 0.4), np.full(6, 3.0)
    x0 = np.array(ref.task_x(arm.model, q))
    x0[3:] *= 2.0
    inputs = dict(q=q, qd=qd, x0=x0, v0=np.zeros(6), f_int=np.zeros(6))
    for law in ("stiffness", "stiffness_damping", "impedance"):
        tau, status = arm.call(law, inputs)
        tau_r, status_r = arm.reference(law, inputs)
        assert status == status_r == BAD_QUATERNION
        assert close(tau, tau_r) and close(tau, holdref.reference_hold(law, arm.spec,
                                                                         arm.model, q, qd))
        assert np.all(np.abs(tau) <= arm.limits)


@pytest.mark.slow  # compiles planar2 in float and in double
def test_single_precision(tmp_path):
    """The float build clips to the float nearest each limit and saturates where the double
    build does (states whose torque is within 1e-3 of a limit are left out: the float
    rounding may decide those either way)."""
    single = _limited("planar2", tmp_path, precision="single")
    double = load(single.path, out_dir=tmp_path / "double")
    limits32 = single.limits.astype(np.float32)
    rng = np.random.default_rng(8)
    compared = saturated = 0
    for q, qd in states(rng, 2, count=40):
        inputs = {k: np.asarray(v, dtype=np.float32).astype(float)
                  for k, v in single.inputs(rng, q, qd).items()}
        for law in single.spec.laws:
            tau_f, status_f = single.call(law, inputs)
            fn = double.functions[law]
            tau_u = single.reference(law, inputs, torque_limits=None)[0]
            if np.min(np.abs(np.abs(tau_u) - single.limits)) < 1e-3 * np.max(single.limits):
                continue
            tau_d, status_d = fn.call(**{a["name"]: inputs[a["name"]] for a in fn.inputs})
            assert tau_f.dtype == np.float32 and status_f == status_d, (law, status_f, status_d)
            over = np.abs(tau_u) > single.limits
            assert np.array_equal(tau_f[over], np.sign(tau_u[over]).astype(np.float32)
                                  * limits32[over])
            # docs/precision.md: within 1e-4 of |tau|inf + 1e-3 (planar2 impedance 1.5e-4)
            err = np.max(np.abs(tau_f - tau_d)) / (np.max(np.abs(tau_d)) + 1e-3)
            assert err < 2e-4, (law, err)
            compared += 1
            saturated += status_f == SATURATED
    assert compared > 100 and 0 < saturated < compared


def _urdf_efforts(spec):
    """Effort limits of the spec's joints, read from its URDF with xml.etree."""
    where = re.search(r"^urdf: (\S+)", (ROOT / "specs" / "ur5.yaml").read_text(), re.M)[1]
    tree = ET.parse(resolve(where, ROOT / "specs"))
    efforts = {j.get("name"): float(j.find("limit").get("effort"))
               for j in tree.getroot().iter("joint") if j.find("limit") is not None}
    return [efforts[j.name] for j in spec.joints]


@pytest.mark.slow  # compiles the UR5
def test_effort_from_the_urdf_and_the_cli(tmp_path, capsys):
    path = variant(tmp_path, "ur5", "ur5eff", append="torque_limits: effort\n")
    spec = spec_mod.load(path)
    expected = _urdf_efforts(spec)
    assert len(expected) == 6 and spec.torque_limits == tuple(expected)
    assert expected == [150.0, 150.0, 150.0, 28.0, 28.0, 28.0]  # ur5_robot.urdf, N·m
    out = tmp_path / "out"
    assert main(["compile", str(path), "-o", str(out)]) == 0
    manifest = json.loads((out / "ur5eff.json").read_text())
    assert manifest["torque_limits"] == [
        {"joint": j.name, "limit": e, "unit": "N*m"} for j, e in zip(spec.joints, expected)]
    for fn in manifest["functions"]:
        assert ("8" in fn["status_codes"]) == (fn["law"] in spec.laws), fn["law"]
    header = (out / "ur5eff.h").read_text()
    assert "#define UR5EFF_SATURATED 8" in header
    assert "shoulder_pan_joint 150.0 N*m" in header
    assert "UR5EFF_SATURATED" in header.split("int ur5eff_impedance(")[0].rsplit("/*", 1)[1]
    # without torque_limits: no SATURATED anywhere in a generated folder
    for folder in ("planar2", "ur5"):
        text = "".join(p.read_text() for p in (ROOT / "generated" / folder).iterdir()
                       if p.is_file())
        assert "SATURATED" not in text and "saturate" not in text and "torque_limits" not in text
    # the compiled C saturates through impgen.load too
    c = load(out)
    q, qd = np.full(6, 0.4), np.full(6, 30.0)  # a damping torque beyond every limit
    tau, status = c.damping.call(q=q, qd=qd, v0=np.zeros(6))
    assert status == SATURATED and np.array_equal(np.abs(tau), expected)


@pytest.mark.slow  # compiles and simulates
def test_simulate_counts_saturated(tmp_path):
    """A saturating run goes on: SATURATED is a valid torque; the summary counts it."""
    from impgen.sim import simulate

    path = variant(tmp_path, "planar2", "planar2sim", append="torque_limits: [3.0, 1.5]\n")
    result = simulate(path, duration=0.3, out_dir=tmp_path / "gen")
    counts = result.arm.status_counts
    assert counts.get(SATURATED, 0) > 0, counts
    assert set(counts) <= {OK, SATURATED}, counts
    assert np.all(np.abs(result.arm.tau) <= [3.0, 1.5])
    assert re.search(r"non-zero statuses 8 \(SATURATED\): \d+", result.summary())


@pytest.mark.parametrize("value, message", [
    ("effort", "joint 'shoulder' has no effort limit"),
    ("[1.0]", "expected a list of 2 numbers (one per joint: shoulder, elbow), got a "
              "list of 1"),
    ("[1.0, 2.0, 3.0]", "got a list of 3"),
    ("[1.0, -2.0]", "torque limit of joint 'elbow': must be > 0, got -2"),
    ("[0, 2.0]", "torque limit of joint 'shoulder': must be > 0, got 0"),
    ("[1.0, .inf]", "torque limit of joint 'elbow': expected a finite number"),
    ("[1.0, .nan]", "torque limit of joint 'elbow': expected a finite number"),
    ("[1.0, 2.0e+10]", "torque limit of joint 'elbow': magnitude must be at most 1e+09"),
    ("[1.0, abc]", "torque limit of joint 'elbow': expected a number"),
    ("5.0", "expected 'effort' (each joint's effort limit), 'none' or a list of 2"),
    ("Effort", "got str 'Effort'"),
    ("{effort: 1}", "got a mapping"),
    ("", "got nothing"),
])
def test_bad_torque_limits(value, message):
    text = (ROOT / "specs" / "planar2.yaml").read_text()
    line = text.count("\n") + 1
    with pytest.raises(SpecError) as err:
        spec_mod.loads(text + f"torque_limits: {value}\n", "arm.yaml")
    assert str(err.value).startswith(f"arm.yaml:{line}: [torque_limits"), str(err.value)
    assert message in str(err.value), str(err.value)


def test_effort_errors_name_the_joint():
    text = (ROOT / "specs" / "planar2.yaml").read_text()
    text = text.replace("    friction: {viscous: 0.1}\n", "    friction: {viscous: 0.1}\n"
                        "    limits: {effort: 20.0}\n", 1)
    spec = spec_mod.loads(text + "torque_limits: none\n", "arm.yaml")
    assert spec.torque_limits is None
    with pytest.raises(SpecError, match=r"arm\.yaml:\d+: \[torque_limits\] joint 'elbow' has "
                                        r"no effort limit"):
        spec_mod.loads(text + "torque_limits: effort\n", "arm.yaml")
    both = text.replace("    friction: {viscous: 0.1}\n    link:\n      mass: 1.2",
                        "    friction: {viscous: 0.1}\n    limits: {effort: 0}\n    link:\n"
                        "      mass: 1.2", 1)
    assert both != text
    with pytest.raises(SpecError, match="joint 'elbow' has effort limit 0, not in"):
        spec_mod.loads(both + "torque_limits: effort\n", "arm.yaml")
    both = both.replace("limits: {effort: 0}", "limits: {effort: 5.5}")
    assert spec_mod.loads(both + "torque_limits: effort\n", "arm.yaml").torque_limits == (
        20.0, 5.5)
