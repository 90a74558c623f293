"""Generated files: committed output current, byte-identical, strict C99, no state."""

import json
import re
import shutil
import subprocess
import sys

import casadi as cs
import numpy as np
import pytest

from impgen.pipeline import validate
from impgen import codegen
from impgen.spec import read as spec_mod
from impgen.codegen import text as ctext
from impgen.runtime.compiler import CFLAGS

from support.cases import tiered

from support.cases import ROOT  # noqa: E402
SPECS = sorted((ROOT / "specs").glob("*.yaml"))


def _render(path):
    """The files impgen compile writes for ``path``, as {name: text}."""
    return codegen.render(*validate(path))


@pytest.mark.parametrize("path", tiered(SPECS))
def test_committed_generated_is_current(path):
    files = _render(path)
    folder = ROOT / "generated" / spec_mod.load(path).name
    for name, text in files.items():
        committed = folder / name
        assert committed.exists(), f"{committed} missing: run `make generated`"
        assert committed.read_text(encoding="utf-8") == text, (
            f"{committed} is stale: run `make generated` and commit the result")


@pytest.mark.slow  # two interpreters compile planar2
def test_byte_identical_across_processes(tmp_path):
    """Two fresh interpreters (different hash seeds) write the same bytes."""
    spec = ROOT / "specs" / "planar2.yaml"
    outs = []
    for seed in ("1", "2"):
        out = tmp_path / seed
        env = {"PYTHONHASHSEED": seed, "PATH": "/usr/bin:/bin"}
        subprocess.run([sys.executable, "-m", "impgen", "compile", str(spec), "-o", str(out)],
                       check=True, env=env, cwd=ROOT, capture_output=True)
        outs.append({p.name: p.read_bytes() for p in sorted(out.iterdir()) if p.is_file()})
    assert outs[0] == outs[1] and len(outs[0]) == 6


@pytest.mark.cc
@pytest.mark.parametrize("path", tiered(SPECS, quick=("planar2",)))
def test_strict_c99_no_state_bounded_stack(path, tmp_path):
    name = spec_mod.load(path).name
    folder = ROOT / "generated" / name
    obj = tmp_path / f"{name}.o"
    proc = subprocess.run(["cc", *CFLAGS, "-fstack-usage", "-c", str(folder / f"{name}.c"),
                           "-o", str(obj)], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    # C++ compilers accept the header too (extern "C")
    if shutil.which("c++"):
        src = tmp_path / "use.cpp"
        src.write_text(f'#include "{name}.h"\nint main() {{ return {name.upper()}_N; }}\n')
        subprocess.run(["c++", "-Wall", "-Wextra", "-pedantic", "-Werror", f"-I{folder}", "-c",
                        str(src), "-o", str(tmp_path / "use.o")], check=True)
    # no mutable global or static data: code (T/t), read-only constants (r) or libm (U)
    nm = subprocess.run(["nm", str(obj)], capture_output=True, text=True, check=True).stdout
    kinds = {line.split()[-2] for line in nm.splitlines() if line.strip()}
    assert kinds <= {"T", "t", "U", "r", "R"}, nm
    source = (folder / f"{name}.c").read_text()
    for banned in ("malloc", "calloc", "free(", "static double", "alloca"):
        assert banned not in source
    # stack: gcc's own measurement of each function, against the manifest's work array
    manifest = json.loads((folder / f"{name}.json").read_text())
    usage = {}
    for line in (tmp_path / f"{name}.su").read_text().splitlines():
        where, size, kind = line.split("\t")
        usage[where.rsplit(":", 1)[-1]] = (int(size), kind)
    for fn in manifest["functions"]:
        size, kind = usage[fn["name"]]
        assert kind == "static"  # no variable-length arrays
        # the work array dominates; gcc adds spill slots of its own (seen: up to 1.25×)
        assert size <= 1.5 * fn["work_bytes"] + 256, (fn["name"], size, fn["work_bytes"])


@pytest.mark.parametrize("path", tiered(SPECS))
def test_manifest_and_header_document_every_argument(path):
    spec = spec_mod.load(path)
    folder = ROOT / "generated" / spec.name  # current: test_committed_generated_is_current
    files = {p.name: p.read_text(encoding="utf-8") for p in folder.iterdir() if p.is_file()}
    manifest = json.loads(files[f"{spec.name}.json"])
    for key in ("name", "spec_sha256", "generator", "functions"):
        assert key in manifest
    assert manifest["spec_sha256"] == spec.sha256 and manifest["generator"].startswith("impgen ")
    header = files[f"{spec.name}.h"]
    laws = [f["law"] for f in manifest["functions"]]
    steps = ["step_init", "step"] if spec.stages is not None else []  # the stateful step
    assert laws == list(spec.laws) + list(spec.functions) + steps
    for fn in manifest["functions"]:
        for arg in fn["inputs"] + fn["outputs"]:
            assert set(arg) >= {"name", "shape", "layout", "unit"}
            assert f"   {arg['name']} [" in header  # documented in the comment block
        params = ", ".join(f"{a['c_type']}{a['name']}" for a in fn["inputs"] + fn["outputs"])
        assert f"int {fn['name']}({params});" in header
        # step_init's only output is the state, whose hold is zero where it overflows
        assert {"0", "1"} | ({"5"} if fn["law"] != "step_init" else set()) <= set(
            fn["status_codes"])
        for code, info in fn["status_codes"].items():
            assert f"#define {spec.name.upper()}_{info['name']} {code} " in header


@pytest.mark.cc
def test_makefile_fragment_builds_a_program(tmp_path):
    folder = ROOT / "generated" / "planar2"
    (tmp_path / "main.c").write_text(
        '#include "planar2.h"\nint main(void) { double q[2] = {0.1, 0.2}, x0[2] = {0.5, 0.3},'
        ' tau[2]; return planar2_stiffness(q, x0, tau); }\n')
    (tmp_path / "Makefile").write_text(
        f"include {folder}/planar2.mk\n"
        "app: main.c $(PLANAR2_SRCS)\n\t$(CC) $(PLANAR2_CFLAGS) -o $@ $^ $(PLANAR2_LDLIBS)\n")
    subprocess.run(["make", "-s", "app"], cwd=tmp_path, check=True, capture_output=True)
    assert subprocess.run([str(tmp_path / "app")]).returncode == 0


def test_sincos_constants_are_derived():
    """The inline sin/cos coefficients are the doubles nearest (-1)^j/(2j+1)!, (-1)^j/(2j)!,
    and the three parts of π/2 sum to it (the first two exactly representable with 33
    significant bits, so k·P1 and k·P2 are exact for |k| < 2^20)."""
    import math
    from fractions import Fraction

    import mpmath

    assert [float(s) for s in ctext.SIN] == [
        float(Fraction((-1) ** j, math.factorial(2 * j + 1))) for j in range(1, 9)]
    assert [float(c) for c in ctext.COS] == [
        float(Fraction((-1) ** j, math.factorial(2 * j))) for j in range(2, 9)]
    p1, p2, p3 = (mpmath.mpf(x) for x in ctext.HALF_PI)
    with mpmath.workprec(200):
        assert abs(p1 + p2 + p3 - mpmath.pi / 2) < mpmath.mpf(2) ** -120
    for part in ctext.HALF_PI[:2]:
        mantissa, _ = math.frexp(float(part))
        assert (mantissa * 2 ** 33).is_integer()


@pytest.mark.cc
def test_sincos_accuracy(tmp_path):
    """Within 2 ulp-ish (3e-16 absolute) of the C library over the range joints use."""
    src = tmp_path / "sc.c"
    src.write_text("#include <math.h>\n#include <stdio.h>\n" + "\n".join(ctext.sincos_c("t"))
                   + r"""
int main(void) {
  double worst = 0., x, s, c;
  long i;
  for (i = -2000000; i <= 2000000; ++i) {
    x = (i % 2 ? 1e-5 : 4.5e-5) * (double)i;  /* |x| up to 90 rad, and near 0 */
    t_sincos(x, &s, &c);
    worst = fmax(worst, fmax(fabs(s - sin(x)), fabs(c - cos(x))));
  }
  for (i = 0; i < 100000; ++i) {  /* the far end of the inline range */
    x = 1e5 - 0.37 * (double)i;
    t_sincos(x, &s, &c);
    worst = fmax(worst, fmax(fabs(s - sin(x)), fabs(c - cos(x))));
  }
  printf("%.3e\n", worst);
  return 0;
}
""")
    exe = tmp_path / "sc"
    subprocess.run(["cc", *CFLAGS, "-o", str(exe), str(src), "-lm"], check=True)
    worst = float(subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout)
    assert worst <= 3.4e-16, worst


@pytest.mark.parametrize("path", tiered(SPECS))
def test_status_is_an_int_throughout(path):
    """Every function computes its status in int locals into ``int st`` and returns it: no
    number holds a status and no cast turns one into it (the committed files)."""
    name = spec_mod.load(path).name
    source = (ROOT / "generated" / name / f"{name}.c").read_text()
    manifest = json.loads((ROOT / "generated" / name / f"{name}.json").read_text())
    # every function but step_init, which computes no law (it sets the state and returns
    # the input check's status)
    kernels = [f for f in manifest["functions"] if not f["name"].endswith("_step_init")]
    assert source.count("\n  int st;\n") == len(kernels)
    assert re.search(r"\bst\[|\(int\) *st\b", source) is None
    assert re.search(r"\(int\) *w\d", source) is None
    assert re.search(r"\bint st;(?:(?!\n}).)*\n  return st;\n}", source, re.S)


def _status_function():
    """A CasADi Function whose status shares a comparison with its number output, reads an
    int in a comparison and a number in a test, as the laws' statuses do."""
    x = cs.SX.sym("x", 3)
    flag = x[0] > x[1]
    y = cs.if_else(flag, x[0], 3 * x[1]) + x[2]  # the comparison as a number's condition
    inner = cs.if_else(x[1] < 0, 2, cs.if_else(cs.logic_and(flag, x[2] != 0), 3, 0))
    status = cs.if_else(inner != 0, inner, cs.if_else(x[2] > 5, 7, 0))
    return cs.Function("f", [x], [y, status])


def test_status_ints_leave_the_number_statements_as_they_were():
    """With the status computed in int, every statement on numbers is the one it is when
    the status is an ordinary output: the ints only replace the status's own statements."""
    fn = _status_function()
    ints, _ = codegen.c_function_body(fn, ["x"], ["y", "st"], status=1)
    numbers, _ = codegen.c_function_body(fn, ["x"], ["y", "st"])
    def number_statements(lines):
        return [line for line in lines if re.match(r"\s+(w\d+ = |y\[)", line)]
    kept = number_statements(ints)
    assert kept and set(kept) <= set(number_statements(numbers))
    assert [line for line in ints if re.match(r"\s+st = ", line)]
    assert not [line for line in ints if re.search(r"\bst\[", line)]
    x = cs.SX.sym("x")
    for status in (0.5 * x, x + cs.if_else(x > 0, 2, 0), cs.if_else(x > 0, 0.5, 0)):
        with pytest.raises(NotImplementedError):  # no integer expression
            codegen.c_function_body(cs.Function("g", [x], [x, status]), ["x"], ["y", "st"],
                                    status=1)


@pytest.mark.cc
def test_status_ints_compute_the_status(tmp_path):
    """The int status of :func:`_status_function` equals CasADi's on states that reach
    each branch (floats, so that both builds compare the same numbers), double and float."""
    fn = _status_function()
    rng = np.random.default_rng(3)
    states = np.vstack([rng.uniform(-10, 10, (200, 3)), [[1, 0, 0], [1, 0, 6], [0, 1, 0]]])
    states = states.astype(np.float32).astype(float)
    expect = [int(fn(s)[1]) for s in states]
    assert set(expect) == {0, 2, 3, 7}
    for precision, real, suffix in (("double", "double", ""), ("single", "float", "f")):
        body, _ = codegen.c_function_body(fn, ["x"], ["y", "st"], status=1,
                                          precision=precision)
        rows = ",\n".join("{" + ", ".join(f"{float(v)!r}{suffix}" for v in s) + "}"
                           for s in states)
        src = tmp_path / f"st_{real}.c"
        src.write_text("\n".join([
            "#include <stdio.h>", f"static int f(const {real} *x, {real} *y) {{", "  int st;",
            "  {", *body, "  }", "  return st;", "}",
            f"static const {real} states[][3] = {{{rows}}};", "int main(void) {",
            f"  {real} y[1];", "  unsigned k;",
            '  for (k = 0; k < sizeof states / sizeof states[0]; ++k) '
            'printf("%d\\n", f(states[k], y));', "  return 0;", "}", ""]))
        exe = tmp_path / f"st_{real}"
        subprocess.run(["cc", *CFLAGS, "-Wconversion", "-Wdouble-promotion", "-o", str(exe),
                        str(src)], check=True)
        out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
        assert [int(v) for v in out.split()] == expect, precision
