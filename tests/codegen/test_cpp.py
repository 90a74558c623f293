"""<name>.hpp, the C++17 layer: strict C++17 with no warning, and a run in which every
function's std::array overload, pointer overload and batch form give the C function's
outputs bit for bit and its statuses, on regular and bad inputs (NaN, a command out of
range, a quaternion far from unit), for a planar arm, a pose arm, an arm with commands and a
float build. The harness is written from the manifest, as the header is, but checks it
against the C header's own prototypes and the manifest's status names."""

import json
import math
import subprocess

import numpy as np
import pytest

from support.cases import ROOT
from impgen import load
from impgen.contracts import REGISTRY
from impgen.pipeline import compile_spec
from impgen.spec import read as spec_mod
from impgen.spec import sampling

pytestmark = [pytest.mark.cc, pytest.mark.cxx]
# The flags the issue names, then the ones a ros2_control package adds (ros2_controllers:
# conversion and shadowing as errors), and no exceptions or RTTI as in firmware.
CXXFLAGS = ["-std=c++17", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-Wconversion",
            "-Wsign-conversion", "-Wshadow", "-Wold-style-cast", "-Wdouble-promotion",
            "-fno-exceptions", "-fno-rtti", "-O1"]
CFLAGS = ["-std=c99", "-O2", "-fno-math-errno"]
RANDOM = 4  # regular states (the same for every function), then the bad ones
# What the run may not need: allocation and exceptions.
BANNED = ("_Znwm", "_Znam", "__cxa_throw", "__cxa_allocate_exception", "malloc", "calloc")


def _value(x):
    """A double as an exact C++ literal."""
    if math.isnan(x):
        return "NAN"
    if math.isinf(x):
        return "INFINITY" if x > 0 else "-INFINITY"
    return float(x).hex()


def _drawn(spec_path, folder, rng):
    """RANDOM states of every input impgen.spec.sampling draws (regular ones: q in the joint
    ranges, x0 near the tool pose, gains definite, commands in range), rounded to the
    build's numbers."""
    spec = spec_mod.load(spec_path)
    ctl = load(folder)
    single = ctl.precision == "single"
    rounding = (lambda a: np.asarray(a, np.float32).astype(np.float64)) if single else None
    return sampling.random_inputs(spec, rng, RANDOM,
                                  lambda q, qd: ctl.endpoint.batch(q, qd)[0], rounding=rounding)


def _inputs(abi, fn, drawn, rng):
    """{input name: (states, size) array}: the drawn states (uniform in ±1 for an input the
    sampler does not know, the step's state and dt), then one with a NaN in the first
    input, one with a command out of range (where c is an input) and one with a quaternion
    of norm 2 (pose x0)."""
    values = {a["name"]: np.asarray(drawn[a["name"]], dtype=float).reshape(RANDOM, -1)
              if a["name"] in drawn else rng.uniform(-1.0, 1.0, (RANDOM, int(np.prod(a["shape"]))))
              for a in fn["inputs"]}
    bad = {k: np.vstack([v, v[:1]]) for k, v in values.items()}
    bad[fn["inputs"][0]["name"]][-1, 0] = np.nan
    if "c" in bad:
        bad = {k: np.vstack([v, v[:1]]) for k, v in bad.items()}
        bad["c"][-1, 0] = abi["commands"][0]["max"] + 1.0
    if "x0" in bad and abi["task"] == "pose":
        bad = {k: np.vstack([v, v[:1]]) for k, v in bad.items()}
        bad["x0"][-1, 3:] *= 2.0
    if abi["precision"] == "single":
        bad = {k: v.astype(np.float32).astype(np.float64) for k, v in bad.items()}
    return bad


def _harness(abi, drawn, rng):
    """A C++ program that, for every function, fills its inputs with _inputs' states and
    prints one line per state: law, the C status, its name through the .hpp, and whether
    the std::array and pointer overloads agree with the C bit for bit; then whether the
    batch form agrees with those states. Returns (its text, {law: states})."""
    states = {}
    out = ["#include <cmath>", "#include <cstdio>", "#include <cstring>", "",
           f'#include "{abi["name"]}.hpp"', "", f"namespace arm = impgen::{abi['name']};", "",
           "template <std::size_t N, typename T>",
           "static bool same(const std::array<T, N> &a, const std::array<T, N> &b)",
           "{", "    return std::memcmp(a.data(), b.data(), sizeof(T) * N) == 0;", "}", ""]
    for fn in abi["functions"]:  # the sizes, as the manifest gives them
        for a in fn["inputs"] + fn["outputs"]:
            shape = a["shape"]
            out.append(f"static_assert(arm::{a['name']}_size == {int(np.prod(shape))});")
            if len(shape) == 2:
                out.append(f"static_assert(arm::{a['name']}_rows == {shape[0]} && "
                           f"arm::{a['name']}_cols == {shape[1]});")
    out += ["", "int main()", "{", "    int failures = 0;"]
    for i, c in enumerate(abi.get("commands", ())):
        out.append(f'    std::printf("command {c["name"]} %d %a %a %a\\n", '
                   f"static_cast<int>(arm::command::{c['name']}), "
                   + ", ".join(f"static_cast<double>(arm::c_{k}[{i}])"
                               for k in ("default", "min", "max")) + ");")
    codes = {int(code): info["name"] for fn in abi["functions"]
             for code, info in fn["status_codes"].items()}
    out += [f'    std::printf("status {code} %s\\n", arm::name(static_cast<arm::Status>({code})));'
            for code in sorted(codes)]
    for fn in abi["functions"]:
        data = _inputs(abi, fn, drawn, rng)
        states[fn["law"]] = len(next(iter(data.values())))
        out += _block(fn, data, abi.get("state"))
    out += ["    return failures;", "}", ""]
    return "\n".join(out), states


def _block(fn, data, state):
    """The harness's lines for function ``fn`` on the states ``data``. An argument the
    function writes (an output, or an input whose c_type is not const: the step's state)
    gets a copy per call; the std::array overload takes the step's state as ``State``."""
    law, args = fn["law"], fn["inputs"] + fn["outputs"]
    batch = law in REGISTRY  # the functions with a batch form
    written = [a["name"] for a in fn["outputs"]] + [
        a["name"] for a in fn["inputs"] if not a["c_type"].startswith("const ")]
    given = [a["name"] for a in fn["inputs"]]  # from data, the state too
    count = len(data[given[0]])
    out = ["    {", f"        constexpr std::size_t count = {count};"]
    for a in given:
        rows = ", ".join("{" + ", ".join(map(_value, row)) + "}" for row in data[a])
        out.append(f"        static const double in_{a}[count][arm::{a}_size] = {{{rows}}};")
        if batch:
            out.append(f"        std::array<arm::real, count * arm::{a}_size> all_{a}{{}};")
    if batch:
        out += [f"        std::array<arm::real, count * arm::{a}_size> all_{a}{{}}, each_{a}{{}};"
                for a in written]
        out.append("        std::array<int, count> batch_status{}, each_status{};")
    out.append("        for (std::size_t s = 0; s < count; s++) {")
    for a in given:
        out += [f"            std::array<arm::real, arm::{a}_size> {a}{{}};",
                f"            for (std::size_t i = 0; i < arm::{a}_size; i++) {{",
                f"                {a}[i] = static_cast<arm::real>(in_{a}[s][i]);",
                *([f"                all_{a}[s * arm::{a}_size + i] = {a}[i];"] if batch else []),
                "            }"]
    for a in written:  # outputs start from a sentinel, so that one left unwritten differs
        kind = "arm::State" if state and a == "state" else f"std::array<arm::real, arm::{a}_size>"
        values = ".values" if state and a == "state" else ""
        out += [f"            std::array<arm::real, arm::{a}_size> {a}_c, {a}_p;",
                f"            {kind} {a}_a;"]
        out += ([f"            {a}_c = {a}_p = {a}_a{values} = {a};"] if a in given else
                [f"            {a}_c.fill(12345); {a}_p.fill(12345); {a}_a{values}.fill(12345);"])
    call = {k: [a["name"] + (suffix if a["name"] in written else plain) for a in args]
            for k, suffix, plain in (("c", "_c.data()", ".data()"), ("a", "_a", ""),
                                     ("p", "_p.data()", ".data()"))}
    agree = " && ".join(f"same({a}_c, {a}_a{'.values' if state and a == 'state' else ''}) "
                        f"&& same({a}_c, {a}_p)" for a in written)
    out += [f"            const int st_c = {fn['name']}({', '.join(call['c'])});",
            f"            const arm::Status st_a = arm::{law}({', '.join(call['a'])});",
            f"            const arm::Status st_p = arm::{law}({', '.join(call['p'])});",
            "            const bool ok = static_cast<int>(st_a) == st_c && st_p == st_a",
            f"                && {agree};"]
    if batch:
        out.append("            each_status[s] = st_c;")
        out += [f"            std::memcpy(each_{a}.data() + s * arm::{a}_size, {a}_c.data(), "
                f"sizeof(arm::real) * arm::{a}_size);" for a in written]
    out += [f'            std::printf("{law} %d %s %d\\n", st_c, arm::name(st_a), ok ? 1 : 0);',
            "            failures += ok ? 0 : 1;", "        }"]
    if batch:
        out += [f"        const int not_ok = arm::{law}_batch(static_cast<int>(count), "
                + ", ".join([f"all_{a['name']}.data()" for a in args] + ["batch_status.data()"])
                + ");",
                "        int counted = 0;",
                "        for (int st : each_status) {", "            counted += st != 0;",
                "        }",
                "        const bool batch_ok = not_ok == counted && same(batch_status, "
                "each_status)",
                "            && " + " && ".join(f"same(all_{a}, each_{a})" for a in written) + ";",
                f'        std::printf("{law}_batch %d\\n", batch_ok ? 1 : 0);',
                "        failures += batch_ok ? 0 : 1;"]
    return out + ["    }"]


def _build_and_run(spec_path, folder, tmp_path, seed):
    abi = json.loads(next(folder.glob("*.json")).read_text())
    name = abi["name"]
    src = tmp_path / "harness.cpp"
    rng = np.random.default_rng(seed)
    text, states = _harness(abi, _drawn(spec_path, folder, rng), rng)
    src.write_text(text)
    c_obj, cpp_obj, exe = tmp_path / f"{name}.o", tmp_path / "harness.o", tmp_path / "harness"
    subprocess.run(["cc", *CFLAGS, f"-I{folder}", "-c", str(folder / f"{name}.c"),
                    "-o", str(c_obj)], check=True)
    proc = subprocess.run(["g++", *CXXFLAGS, f"-I{folder}", "-c", str(src), "-o", str(cpp_obj)],
                          capture_output=True, text=True)
    assert proc.returncode == 0 and not proc.stderr, proc.stderr[-4000:]
    undefined = subprocess.run(["nm", "-u", str(cpp_obj)], capture_output=True, text=True,
                               check=True).stdout.split()
    assert not set(BANNED) & set(undefined), undefined
    subprocess.run(["g++", str(cpp_obj), str(c_obj), "-lm", "-o", str(exe)], check=True)
    run = subprocess.run([str(exe)], capture_output=True, text=True)
    assert run.returncode == 0, run.stdout
    return abi, run.stdout.splitlines(), states


def _check(abi, lines, states):
    """Every state agreed; the statuses are the manifest's (with their names); across all
    functions OK and each bad-input status the inputs provoke were seen."""
    seen = set()
    codes = {fn["law"]: fn["status_codes"] for fn in abi["functions"]}
    counts = {}
    for line in lines:
        words = line.split()
        if words[0] == "command":
            _, name, index, *values = words
            command = abi["commands"][int(index)]
            assert command["name"] == name
            rounding = np.float32 if abi["precision"] == "single" else np.float64
            assert [float.fromhex(v) for v in values] == [
                float(rounding(command[k])) for k in ("default", "min", "max")], line
            counts["command"] = counts.get("command", 0) + 1
            continue
        if words[0] == "status":  # every status the manifest lists, by its name
            assert {c: fn["status_codes"][c]["name"] for fn in abi["functions"]
                    for c in fn["status_codes"]}[words[1]] == words[2], line
            counts["status"] = counts.get("status", 0) + 1
            continue
        counts[words[0]] = counts.get(words[0], 0) + 1
        if words[0].endswith("_batch"):
            assert words[1] == "1", line
            continue
        law, code, status_name, ok = words
        assert ok == "1", line
        assert codes[law][code]["name"] == status_name, line
        seen.add(status_name)
    assert counts.pop("command", 0) == len(abi.get("commands", ()))
    assert counts.pop("status") == len({c for fn in abi["functions"] for c in fn["status_codes"]})
    assert counts == {**{fn["law"]: states[fn["law"]] for fn in abi["functions"]},
                      **{fn["law"] + "_batch": 1 for fn in abi["functions"]
                         if fn["law"] in REGISTRY}}, counts
    want = {"OK", "NONFINITE_INPUT"}
    if "commands" in abi:
        want.add("BAD_COMMAND")
    if abi["task"] == "pose":
        want.add("BAD_QUATERNION")
    assert want <= seen, seen


@pytest.mark.parametrize("name", ["planar2", pytest.param("puma560", marks=pytest.mark.slow),
                                  pytest.param("planar2_nonlinear", marks=pytest.mark.slow)])
def test_cpp_layer_matches_c(name, tmp_path):
    abi, lines, states = _build_and_run(ROOT / "specs" / f"{name}.yaml", ROOT / "generated" / name,
                                        tmp_path, seed=7)
    _check(abi, lines, states)


@pytest.mark.slow
def test_cpp_layer_matches_c_float_build(tmp_path):
    folder = tmp_path / "puma560f"
    compile_spec(ROOT / "specs" / "puma560.yaml", folder, precision="single")
    abi, lines, states = _build_and_run(ROOT / "specs" / "puma560.yaml", folder, tmp_path,
                                        seed=8)
    assert abi["precision"] == "single"
    _check(abi, lines, states)


STAGES = ("stages:\n  energy_tank: {initial: 2.0, min: 0.1, max: 5.0}\n"
          "  torque_rate_limit: 1000.0\n  max_dt: 0.01\n")


def _sequence(abi):
    """A C++ program: step_init, then ten steps at 1 kHz from a state the C owns as an array
    and one the .hpp owns as State, printing whether the two agree bit for bit after each
    call, the status, and whether State's accessors read the fields the C wrote (ready is 1
    after step_init; the state's tau is the torque the step returned)."""
    name, fields = abi["name"], abi["state"]["fields"]
    P = name.upper()
    real = "float" if abi["precision"] == "single" else "double"
    asserts = [f"static_assert(arm::State::{f['name']}_offset == {P}_STATE_{f['name'].upper()});"
               for f in fields]
    return "\n".join([
        "#include <cstdio>", "#include <cstring>", f'#include "{name}.hpp"',
        f"namespace arm = impgen::{name};", *asserts,
        "template <typename A> static bool same(const A &a, const A &b)",
        "{ return std::memcmp(a.data(), b.data(), sizeof a) == 0; }",
        "int main()", "{",
        "    arm::State state;",
        "    std::array<arm::real, arm::state_size> raw{};",
        "    std::array<arm::real, arm::q_size> q{}, qd{};",
        "    std::array<arm::real, arm::x0_size> x0{};",
        "    std::array<arm::real, arm::v0_size> v0{};",
        "    std::array<arm::real, arm::f_int_size> f_int{};",
        "    for (std::size_t i = 0; i < arm::n; i++) {",
        f"        q[i] = static_cast<arm::real>(0.3 + 0.2 * static_cast<{real}>(i));",
        "        qd[i] = static_cast<arm::real>(0.1);", "    }",
        f"    int st_c = {name}_step_init(q.data(), raw.data());",
        "    arm::Status st = arm::step_init(q, state);",
        '    std::printf("init %d %d %d %d\\n", st_c, static_cast<int>(st), '
        "same(state.values, raw) ? 1 : 0, state.ready() == 1 ? 1 : 0);",
        "    std::array<arm::real, arm::x_size> x{};",
        "    std::array<arm::real, arm::v_size> v{};",
        f"    {name}_endpoint(q.data(), qd.data(), x.data(), v.data());",
        "    for (std::size_t i = 0; i < arm::x0_size; i++) {",
        "        x0[i] = x[i] + static_cast<arm::real>(i < 2 ? 0.01 : 0.0);", "    }",
        "    const std::array<arm::real, arm::dt_size> dt{static_cast<arm::real>(0.001)};",
        "    for (int k = 0; k < 10; k++) {",
        "        std::array<arm::real, arm::tau_size> tau_c{}, tau{};",
        f"        st_c = {name}_step(raw.data(), dt.data(), q.data(), qd.data(), x0.data(), "
        "v0.data(), f_int.data(), tau_c.data());",
        "        st = arm::step(state, dt, q, qd, x0, v0, f_int, tau);",
        "        bool fields = true;",
        "        for (std::size_t i = 0; i < arm::tau_size; i++) {",
        "            fields = fields && state.tau()[i] == tau[i];", "        }",
        '        std::printf("step %d %d %d %d %d\\n", st_c, static_cast<int>(st), '
        "same(state.values, raw) ? 1 : 0, same(tau, tau_c) ? 1 : 0, fields ? 1 : 0);",
        "    }", "    return 0;", "}", ""])


@pytest.mark.slow
def test_cpp_state_value_type(tmp_path):
    """The stateful step through State: the generic run above, and a sequence of steps
    whose state and torques are the C's bit for bit."""
    from impgen import SpecError

    spec = tmp_path / "p2s.yaml"
    spec.write_text((ROOT / "specs" / "planar2.yaml").read_text().replace(
        "name: planar2\n", "name: p2s\n") + STAGES)
    try:
        compile_spec(spec, tmp_path / "p2s")
    except SpecError as exc:
        if "unknown key 'stages'" in str(exc):
            pytest.skip("no stateful step in this impgen (stages:)")
        raise
    abi, lines, states = _build_and_run(spec, tmp_path / "p2s", tmp_path, seed=9)
    assert "state" in abi
    _check(abi, lines, states)
    src = tmp_path / "sequence.cpp"
    src.write_text(_sequence(abi))
    exe = tmp_path / "sequence"
    subprocess.run(["g++", *CXXFLAGS, f"-I{tmp_path / 'p2s'}", str(src),
                    str(tmp_path / "p2s.o"), "-lm", "-o", str(exe)], check=True)
    lines = subprocess.run([str(exe)], capture_output=True, text=True,
                           check=True).stdout.splitlines()
    assert lines[0] == "init 0 0 1 1", lines[0]
    assert len(lines) == 11
    for line in lines[1:]:
        kind, st_c, st, *agree = line.split()
        assert kind == "step" and st_c == st and agree == ["1", "1", "1"], line
    # the steps ran the law: OK, or the torque ramping up at its rate limit from rest
    codes = next(fn["status_codes"] for fn in abi["functions"] if fn["law"] == "step")
    assert {codes[line.split()[1]]["name"] for line in lines[1:]} <= {"OK", "RATE_LIMITED"}
