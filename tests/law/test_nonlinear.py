"""Nonlinear impedance K[·], B[·] and the commands {c} (eqs. 9–11): the spec forms, the
check-time checks, the generated C's inputs and statuses, and hostile expressions through
the command line. The C against the independent reference is in tests/law/test_law.py (the
example specs planar2_nonlinear and ur5_nonlinear) and tests/test_nonlinear_reference.py."""

import re
import subprocess
import sys
import warnings

import numpy as np
import pytest

from support.cases import ROOT
from support.specs import variant
from impgen import SpecError, load
from impgen.arm import model as model_mod
from impgen.verify import reference as ref
from impgen.spec import read as spec_mod
from impgen.errors import SpecWarning
from impgen.pipeline import check, compile_spec

IMPEDANCE = "impedance:\n  M: 1.5     # kg\n  B: 20.0    # N·s/m\n  K: 400.0   # N/m\n"  # planar2's


def cli(*args):
    return subprocess.run([sys.executable, "-m", "impgen", *map(str, args)],
                          capture_output=True, text=True)


BAD = [  # (impedance K value, part of the message), each a one-line error at its line
    ('{potential: "__import__(\'os\').system(\'true\')"}', "__import__"),
    ('{potential: "e.__class__"}', "attribute"),
    ('{potential: "k_scale[0]*e[0]**2"}', "k_scale"),
    ('{potential: "e[2]**2"}', "e[2]"),
    ('{potential: "x*e[0]**2"}', "'x'"),
    ('{potential: "eval(\'1\')"}', "eval"),
    ('{potential: "[a for a in e]"}', "comprehension"),
    ('{potential: "lambda: 1"}', "lambda"),
    ('{force: ["e[0]", "e[1]", "e[0]"]}', "2 expressions"),
    ('{force: ["1 + 400*e[0]", "400*e[1]"]}', "must be 0"),
    ('{potential: "-e[0]**2 - e[1]**2"}', "positive definite"),
    ('{potential: "0.5*(400*e[0]**2 - 100*e[1]**2)"}', "positive definite"),
    ('["400*k_scale", "-400*k_scale"]', "positive definite"),
    ('{dissipation: "e[0]"}', "allowed: force, potential"),
]


@pytest.mark.parametrize("K, message", BAD, ids=[m for _, m in BAD])
def test_bad_stiffness_is_one_line_at_its_line(tmp_path, K, message, capsys):
    """Through the command line in-process (main: exit 2, one line on stderr); the first
    case also in a subprocess, as a user runs it."""
    from impgen.__main__ import main

    path = variant(tmp_path, "planar2", "nl",
                   [(IMPEDANCE, f"impedance:\n  M: 1.5\n  B: 20.0\n  K: {K}\n")],
                   append="commands:\n  k_scale: {default: 1.0, min: 0.0, max: 4.0}\n")
    if K == BAD[0][0]:
        out = cli("check", path)
        code, err = out.returncode, out.stderr
    else:
        code, err = main(["check", str(path)]), capsys.readouterr().err
    assert code == 2, err
    line = err.strip()
    assert "\n" not in line and "Traceback" not in line, err
    assert re.match(rf"error: {re.escape(str(path))}:\d+: ", line), line
    assert message in line, line


def test_bad_commands(tmp_path):
    for commands, message in (("  e: {default: 1.0}\n", "cannot name a command"),
                              ("  sqrt: {default: 1.0}\n", "cannot name a command"),
                              ("  new: {default: 1.0}\n", "cannot name a command"),  # C++
                              ("  k: {default: 5.0, max: 4.0}\n", "outside"),
                              ("  k: {min: 0.0}\n", "default"),
                              ("  k: 1.0\n", "mapping")):
        path = variant(tmp_path, "planar2", "nl", append="commands:\n" + commands)
        with pytest.raises(SpecError, match=message):
            check(path)


def test_non_conservative_force_is_a_warning(tmp_path):
    path = variant(tmp_path, "planar2", "nl",
                   [(IMPEDANCE, 'impedance:\n  M: 1.5\n  B: 20.0\n  K:\n'
                                '    force: ["400*e[0] + 100*e[1]", "400*e[1]"]\n')])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check(path)
    assert any(issubclass(w.category, SpecWarning) and "gradient of a potential"
               in str(w.message) for w in caught)
    from impgen.__main__ import main

    assert main(["check", str(path)]) == 0


@pytest.mark.cc
def test_commands_input_order_statuses_and_hold(tmp_path):
    """c comes after f_int and before the run-time gains; out of range: BAD_COMMAND with the
    safe hold; NaN: NONFINITE_INPUT; a law whose K and B read no command has no c."""
    path = variant(tmp_path, "planar2", "nl",
                   [(IMPEDANCE, 'impedance:\n  M: 1.5\n  B: 20.0\n  K: ["400*k_scale", 400]\n'
                                '  runtime: [M]\n')],
                   append="commands:\n  k_scale: {default: 1.0, min: 0.0, max: 4.0}\n")
    ctl = load(path, out_dir=tmp_path / "gen")
    names = {law: [a["name"] for a in fn.inputs] for law, fn in ctl.functions.items()}
    assert names["impedance"] == ["q", "qd", "x0", "v0", "f_int", "c", "M"]
    assert names["stiffness"] == ["q", "x0", "c"]
    assert names["damping"] == ["q", "qd", "v0"]  # B reads no command
    assert 7 in ctl.functions["stiffness"].status_codes
    assert 7 not in ctl.functions["damping"].status_codes
    spec = spec_mod.load(path)
    md = model_mod.build(spec)
    q = np.array([0.3, 1.2])
    x0 = ref.task_x(md, q) + np.array([0.02, -0.01])
    for k in (0.0, 1.0, 3.5):
        tau, status = ctl.stiffness.call(q, x0, np.array([k]))
        K = np.diag([400.0 * k, 400.0])
        expect = ref.jacobian(md, q).T @ K @ (x0 - ref.task_x(md, q)) + ref.gravity_torque(md, q)
        assert status == 0 and np.allclose(tau, expect, rtol=1e-12, atol=1e-12)
    hold = ref.gravity_torque(md, q)
    for c, status in ((4.5, 7), (-0.1, 7), (np.nan, 1), (np.inf, 1)):
        tau, st = ctl.stiffness.call(q, x0, np.array([c]))
        assert st == status and np.allclose(tau, hold, rtol=1e-12, atol=1e-12), (c, st)
    header = (tmp_path / "gen" / "nl.h").read_text()
    assert "NL_BAD_COMMAND 7" in header and "k_scale in [0, 4] (default 1)" in header
    manifest = ctl.manifest
    assert manifest["commands"] == [{"name": "k_scale", "default": 1.0, "min": 0.0,
                                     "max": 4.0}]


@pytest.mark.cc
def test_linear_spec_has_no_commands_and_no_bad_command():
    ctl = load(ROOT / "generated" / "planar2")
    assert "commands" not in ctl.manifest
    assert all("c" not in [a["name"] for a in fn.inputs] for fn in ctl.functions.values())
    assert "BAD_COMMAND" not in (ROOT / "generated" / "planar2" / "planar2.h").read_text()


@pytest.mark.slow
@pytest.mark.cc
def test_single_precision_nonlinear_build(tmp_path):
    """The float build of the force-limited spring (tanh: the file's own tanhf) compiles
    strictly and agrees with the double build."""
    path = ROOT / "specs" / "planar2_nonlinear.yaml"
    compile_spec(path, tmp_path / "s", precision="single")
    single, double = load(tmp_path / "s"), load(ROOT / "generated" / "planar2_nonlinear")
    assert "planar2_nonlinear_tanhf" in (tmp_path / "s" / "planar2_nonlinear.c").read_text()
    subprocess.run(["cc", "-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "-Werror",
                    "-Wdouble-promotion", "-Wfloat-conversion", "-fno-math-errno", "-c",
                    str(tmp_path / "s" / "planar2_nonlinear.c"), "-o", str(tmp_path / "o.o")],
                   check=True)
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.uniform(-2, 2, 2).astype(np.float32).astype(float)
        x0 = (np.array([0.5, 0.3]) + rng.uniform(-0.2, 0.2, 2)).astype(np.float32).astype(float)
        c = np.array([rng.uniform(0, 4), rng.uniform(1, 200)], dtype=np.float32).astype(float)
        td, sd = double.stiffness.call(q, x0, c)
        ts, ss = single.stiffness.call(q, x0, c)
        assert sd == ss == 0
        assert np.abs(ts - td).max() <= 1e-5 * (np.abs(td).max() + 1e-3)


@pytest.mark.cc
@pytest.mark.slow  # compiles a variant
def test_saturating_spring_in_the_law():
    """planar2_nonlinear's spring force never exceeds f_max: stiffness torque minus
    gravity, mapped back through J^-T, is f_max·tanh(...) per axis."""
    ctl = load(ROOT / "generated" / "planar2_nonlinear")
    spec = spec_mod.load(ROOT / "specs" / "planar2_nonlinear.yaml")
    md = model_mod.build(spec)
    q = np.array([0.4, 1.1])
    x = ref.task_x(md, q)
    for e, f_max in ((np.array([0.5, -0.3]), 20.0), (np.array([1e-4, 2e-4]), 20.0),
                     (np.array([0.5, -0.3]), 7.0)):
        tau, status = ctl.stiffness.call(q, x + e, np.array([1.0, f_max]))
        force = np.linalg.solve(ref.jacobian(md, q).T, tau - ref.gravity_torque(md, q))
        assert status == 0
        assert np.allclose(force, f_max * np.tanh(400 * e / f_max), rtol=1e-10, atol=1e-10)
        assert np.all(np.abs(force) <= f_max * (1 + 1e-12))


@pytest.mark.slow
@pytest.mark.cc
def test_redundant_panda_nonlinear_against_reference(tmp_path):
    """The Panda (7 joints, pose task, posture impedance) with a potential K, a dissipation
    B and a command: every law's C against the independent reference (impgen.verify.refexpr's own
    interpreter and derivatives), 1e-9 relative as every law test."""
    from types import SimpleNamespace

    from support.arms import random_x0, states
    from support.cases import close

    path = variant(tmp_path, "panda", "pandanl", [(
        "  B: [80.0, 80.0, 80.0, 4.0, 4.0, 4.0]        # N·s/m x3, N·m·s/rad x3\n"
        "  K: [800.0, 800.0, 800.0, 40.0, 40.0, 40.0]  # N/m x3, N·m/rad x3\n",
        '  B: {dissipation: "40*(de[0]**2 + de[1]**2 + de[2]**2) + 2*(de[3]**2 + de[4]**2'
        ' + de[5]**2) + 5*de[2]**4"}\n'
        '  K: {potential: "k*(400*(e[0]**2 + e[1]**2) + 2000*e[2]**2 + 3000*e[0]**4)'
        ' + 20*(e[3]**2 + e[4]**2 + e[5]**2)"}\n')],
        append="commands:\n  k: {default: 1.0, min: 0.5, max: 2.0}\n")
    spec = spec_mod.load(path)
    md = model_mod.build(spec)
    ctl = load(path, out_dir=tmp_path / "gen")
    imp = spec.impedance
    params = SimpleNamespace(M=imp.M, B=imp.B, K=imp.K, commands=spec.commands,
                             gravity_compensation=True, null_space=spec.null_space,
                             singular_threshold=spec.singular_threshold)
    rng = np.random.default_rng(8)
    for q, qd in states(rng, md.n, count=6):
        x0 = random_x0(rng, md.task, ref.task_x(md, q))
        v0, f, c = rng.normal(size=6), rng.normal(size=6), np.array([rng.uniform(0.5, 2.0)])
        values = {"q": q, "qd": qd, "x0": x0, "v0": v0, "f_int": f, "c": c}
        for law in spec.laws:
            fn = ctl.functions[law]
            tau, status = fn.call(**{a["name"]: values[a["name"]] for a in fn.inputs})
            tau_r, status_r = getattr(ref, law)(md, params, q, qd, x0, v0, f, c=c)
            assert status == status_r, (law, status, status_r)
            assert close(tau, tau_r), (law, tau, tau_r)
