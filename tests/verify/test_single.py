"""The single-precision build (``impgen compile --precision single``): float C with no
double and no math library, loaded with float32 arrays, and its error against the double
build of the same spec on random regular states (docs/precision.md).

Error measure, per function and output: |y_f − y_d|∞ / (|y_d|∞ + 1e-3) per state, y_f
from the float C and y_d from the double C, both given the same inputs (float32 values, so
that the measure is the float computation's error and not the rounding of the inputs).
The states: those of ``impgen precision`` (:func:`impgen.verify.precision.inputs`): q
uniform within the joint ranges (docs/spec.md) with the smallest singular value of J at
least 0.05, qd ±1, x0 the tool pose moved by up to 5 % of the arm's reach along each axis
(5 cm for a 1 m arm) and 0.3 rad, v0 ±0.2, f_int ±10, tau ±10, and for run-time gains
random symmetric positive definite M, B, K around the spec's. The bounds held: MEDIAN and
MAX (tests/support/cases.py).
"""

import re
import subprocess
import sys

import numpy as np
import pytest

from support.cases import MAX, MEDIAN, ROOT, tiered
from support.specs import variant
from impgen import load
from impgen.arm import model as model_mod
from impgen.verify import precision
from impgen.spec import read as spec_mod
from impgen.pipeline import compile_spec

ARMS = [ROOT / "specs" / f"{name}.yaml"
        for name in ("planar2", "arm3_planar", "puma560", "ur5", "panda")]
STATES = 10_000
SIGMA_MIN = 0.05
# Where the max bound is missed (docs/precision.md, "Where the bound is missed"): the two
# planar demo arms' laws with a stiffness, at the rare states where the torque is small
# against K·|X|·ε (the rounding of the tool position to float alone gives up to 6e-5
# there). Held at 1.5 times the error measured with this sampling, so it cannot grow
# unnoticed; every other (arm, function) meets MAX.
MISSED = {("planar2", "impedance"): 1.47e-4 * 1.5, ("arm3_planar", "stiffness"): 3.44e-4 * 1.5,
          ("arm3_planar", "stiffness_damping"): 1.21e-4 * 1.5}
STRICT = ["-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "-Werror",
          "-Wdouble-promotion", "-Wfloat-conversion", "-fno-math-errno"]


def errors(double, single, values):
    """{(function, output): per-state errors} and {function: status mismatches}
    (:func:`impgen.verify.precision.compare`); the single build returns float32."""
    for fs in single.functions.values():
        *outs, _ = fs.batch(*[values[a["name"]][:1] for a in fs.inputs])
        assert all(ys.dtype == np.float32 for ys in outs), fs.name
    return precision.compare(double, single, values)


@pytest.fixture(scope="module", params=tiered(ARMS, quick=("planar2",)))
def builds(request, tmp_path_factory):
    """(spec, model, double Controller, single Controller) of one shipped arm."""
    path = request.param
    folder = tmp_path_factory.mktemp(path.stem)
    compile_spec(path, folder / "single", precision="single")
    spec = spec_mod.load(path)
    # the double build: the committed one (test_codegen holds it current)
    double = load(ROOT / "generated" / path.stem)
    return spec, model_mod.build(spec), double, load(folder / "single")


@pytest.mark.slow  # 10^4 states in both builds
@pytest.mark.cc
def test_error_against_double(builds):
    spec, model, double, single = builds
    values = precision.inputs(spec, model, double, np.random.default_rng(13), STATES, SIGMA_MIN)
    err, mismatched = errors(double, single, values)
    report = {k: (float(np.median(e)), float(e.max())) for k, e in err.items()}
    assert not any(mismatched.values()), mismatched
    for key, (median, worst) in report.items():
        bound = MISSED.get((spec.name, key[0]), MAX)
        assert median <= MEDIAN and worst <= bound, (key, median, worst, report)


@pytest.mark.slow
@pytest.mark.campaign
@pytest.mark.cc
def test_error_with_runtime_gains(tmp_path):
    """UR5 with M, B and K at run time: random SPD gains, the same bound."""
    path = variant(tmp_path, "ur5", "ur5_rt", runtime=("M", "B", "K"))
    compile_spec(path, tmp_path / "double")
    compile_spec(path, tmp_path / "single", precision="single")
    spec = spec_mod.load(path)
    double, single = load(tmp_path / "double"), load(tmp_path / "single")
    around = spec_mod.load(ROOT / "specs" / "ur5.yaml").impedance  # gains near the spec's
    gains = {key: np.diag(getattr(around, key)) for key in spec.impedance.runtime}
    values = precision.inputs(spec, model_mod.build(spec), double, np.random.default_rng(14),
                              2000, SIGMA_MIN, gains)  # the 10^4 of the bound: the 5 arms above
    err, mismatched = errors(double, single, values)
    assert not any(mismatched.values()), mismatched
    for key, e in err.items():
        assert np.median(e) <= MEDIAN and e.max() <= MAX, (key, np.median(e), e.max())


@pytest.mark.cc
def test_float_only_and_no_math_library(builds, tmp_path):
    """No double in the C or the header; compiles with -Wdouble-promotion
    -Wfloat-conversion -Werror; an executable calling every function links without -lm."""
    spec, model, _, single = builds
    folder = single.folder
    for suffix in (".c", ".h"):  # C code, comments taken out (they may say "no double")
        code = re.sub(r"/\*.*?\*/", "", (folder / f"{spec.name}{suffix}").read_text(),
                      flags=re.S)
        assert not re.search(r"\bdouble\b", code), suffix
    calls = []
    for fn in single.functions.values():
        args = [f"a{i}" for i in range(len(fn.inputs) + len(fn.outputs))]
        decl = [f"  static float a{i}[{int(np.prod(a['shape']))}];"
                for i, a in enumerate(fn.inputs + fn.outputs)]
        calls += ["  {", *decl, f"    s += {fn.name}({', '.join(args)});", "  }"]
    main = tmp_path / "main.c"
    main.write_text("\n".join([f'#include "{spec.name}.h"', "int main(void) {", "  int s = 0;",
                               *calls, "  return s < 0;", "}", ""]))
    exe = tmp_path / "main"
    subprocess.run(["cc", *STRICT, f"-I{folder}", "-o", str(exe), str(main),
                    str(folder / f"{spec.name}.c")], check=True)  # no -lm
    subprocess.run([str(exe)], check=True)


@pytest.mark.cc
@pytest.mark.zig
def test_clang_strict_both_precisions(builds, tmp_path):
    """clang (zig's) is stricter than gcc: a float used as a condition is a
    -Wfloat-conversion warning, an unused static inline function a -Wunused-function one.
    Both builds compile clean with them as errors."""
    spec, _, double, single = builds
    for build in (double, single):
        src = build.folder / f"{spec.name}.c"
        subprocess.run([sys.executable, "-m", "ziglang", "cc", "-target", "x86_64-linux-musl",
                        *STRICT, "-Wunused-function", "-c", str(src), "-o",
                        str(tmp_path / f"{build.precision}.o")], check=True)


@pytest.mark.cc
def test_manifest_and_runtime_say_single(builds):
    spec, model, double, single = builds
    assert single.manifest["precision"] == "single"
    assert double.manifest["precision"] == "double"
    for fn in single.manifest["functions"]:
        assert {a["c_type"] for a in fn["inputs"]} == {"const float *"}
        assert {a["c_type"] for a in fn["outputs"]} == {"float *"}
    for fd, fs in zip(double.manifest["functions"], single.manifest["functions"]):
        assert fs["work_bytes"] * 2 == fd["work_bytes"]  # the same work, 4 bytes a number
    q = np.full(model.n, 0.3)
    x, v, status = single.endpoint.call(q, np.zeros(model.n))
    assert x.dtype == np.float32 and status == 0
    xd, _, _ = double.endpoint.call(q, np.zeros(model.n))
    assert np.allclose(x, xd, rtol=1e-6, atol=1e-6)


@pytest.mark.slow  # three impgen compile commands
def test_spec_key_and_cli_flag(tmp_path):
    """``precision: single`` in the spec gives the float build; ``--precision`` wins."""
    from impgen.__main__ import main

    spec = variant(tmp_path, "planar2", append="precision: single\n")
    assert main(["compile", str(spec), "-o", str(tmp_path / "a")]) == 0
    assert "float *q" in (tmp_path / "a" / "planar2.h").read_text()
    assert main(["compile", str(spec), "-o", str(tmp_path / "b"), "--precision", "double"]) == 0
    assert "double *q" in (tmp_path / "b" / "planar2.h").read_text()
    bad = variant(tmp_path, "planar2", "bad", append="precision: half\n")
    assert main(["compile", str(bad), "-o", str(tmp_path / "c")]) == 2


@pytest.mark.slow  # compiles planar2 in both precisions
@pytest.mark.cc
def test_precision_command(capsys):
    """``impgen precision`` measures a spec's float build against its double build: one
    row per function output, figures in the range test_error_against_double holds."""
    from impgen.__main__ import main

    assert main(["precision", str(ROOT / "specs" / "planar2.yaml"), "--states", "500"]) == 0
    rows = [line.split() for line in capsys.readouterr().out.splitlines()[2:-1]]
    assert {(r[0], r[1]) for r in rows} >= {("impedance", "tau"), ("endpoint", "x"),
                                           ("mobility", "W"), ("forward_dynamics", "qdd")}
    for name, out, median, worst, differ in rows:
        assert 0 < float(median) <= MEDIAN and float(worst) <= 10 * MAX, (name, out)
        assert differ == "0"
    with pytest.raises(SystemExit) as exc:  # argparse's exit: one usage line, status 2
        main(["precision", str(ROOT / "specs" / "planar2.yaml"), "--states", "x"])
    assert exc.value.code == 2


@pytest.mark.slow  # compiles two variants in both precisions
@pytest.mark.cc
@pytest.mark.parametrize("name", ["p2c", "a3rt", "p2o"])
def test_precision_command_measures_the_step(name, tmp_path, capsys):
    """A spec with stages: ``impgen precision`` runs both builds' steps, each with its own
    state, and reports tau within MAX (planar2's: its impedance's measured miss, MISSED),
    tau_ext with the observer (p2o: p2c with observer gain 50) within 1e-5 of the torques
    (docs/precision.md), the tank's float drift in J and no status differing. Measured
    (1000 states): tau 7.7e-5 (p2c), 4.2e-6 (a3rt: run-time gains, planar_pose); tau_ext
    6.0e-7; tank 1.5e-6 J (p2c), 1.2e-4 J (a3rt, where H reaches 112 J: the refill's cap is
    a difference of two H, an ulp of H per tick)."""
    from impgen.__main__ import main
    from support.steps import variant_path

    path = variant_path(tmp_path, "p2c" if name == "p2o" else name)
    if name == "p2o":
        text = path.read_text().replace("name: p2c", "name: p2o")
        path = tmp_path / "p2o.yaml"
        path.write_text(text + "  observer: {gain: 50.0}\n")
    assert main(["--quiet", "precision", str(path), "--states", "300"]) == 0
    lines = capsys.readouterr().out.splitlines()
    rows = {(r[0], r[1]): r for r in (line.split() for line in lines[2:])
            if r and r[0] == "step"}
    assert ("step", "tau") in rows and ("step", "tank_energy") in rows, rows
    assert ("step", "tau_ext") in rows if name == "p2o" else ("step", "tau_ext") not in rows
    bound = {"a3rt": MAX}.get(name, MISSED[("planar2", "impedance")])
    assert 0 < float(rows["step", "tau"][3]) <= bound, rows["step", "tau"]
    if name == "p2o":
        assert float(rows["step", "tau_ext"][3]) <= 1e-5, rows["step", "tau_ext"]
    assert float(rows["step", "tank_energy"][4]) <= 1e-3, rows["step", "tank_energy"]
    assert all(r[-1] == "0" for r in rows.values()), rows
    assert lines[-1].startswith("step: per tick, 3 runs of 100 ticks from step_init")


@pytest.mark.cc
@pytest.mark.slow  # compiles planar2 in both precisions
def test_runtime_loads_a_spec_in_either_precision():
    double = load(ROOT / "specs" / "planar2.yaml")
    single = load(ROOT / "specs" / "planar2.yaml", precision="single")
    assert double.folder != single.folder
    assert double.precision.value == "double" and single.precision.value == "single"
    x, _, _ = single.endpoint.call(np.array([0.3, 1.2]), np.zeros(2))
    assert x.dtype == np.float32
