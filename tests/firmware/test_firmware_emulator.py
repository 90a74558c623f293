"""impgen.firmware: cross-compiled C on an emulated Cortex-M4F and M7.

The fixtures in tests/firmware/ are compiled with zig (the ziglang wheel) and run on
unicorn; both come from pip, so these tests run everywhere the test extra is installed.
The dot products are built with -ffp-contract=off (a multiply, then an add: no fused
multiply-add), so the core's results must equal the host's bit for bit.
"""

import dataclasses
import math
import time
from pathlib import Path

import numpy as np
import pytest

# impgen.firmware's emulator and ELF reader (the test extra; the zig marker skips the rest)
pytest.importorskip("unicorn")
pytest.importorskip("elftools")

from support.cases import ROOT  # noqa: E402
from impgen.errors import BuildError, EmulatorError  # noqa: E402
from impgen.firmware import CORES, Emulator, cross_compile, emulator  # noqa: E402
from impgen.firmware.thumb import instruction_count, is_fpu, it_block  # noqa: E402
from impgen.runtime.controller import Controller  # noqa: E402

FIXTURES = ROOT / "tests" / "firmware" / "fixtures"
EXACT = ["-ffp-contract=off"]
pytestmark = pytest.mark.zig  # the fixtures are cross-compiled (test_thumb_decoding is not)


def _aeabi(firmware, prefix):
    return {h for h in firmware.helpers if h.startswith(prefix)}


@pytest.fixture(scope="module")
def build(tmp_path_factory):
    """build(source, core, **options) -> Emulator, each build made once per module."""
    cache = {}

    def make(source, core, **options):
        key = (source, core, tuple(sorted(options.items())))
        if key not in cache:
            out = tmp_path_factory.mktemp(f"{Path(source).stem}-{core}")
            options.setdefault("flags", EXACT)
            cache[key] = Emulator(cross_compile([FIXTURES / source], core, out, **options))
        return cache[key]
    return make


def _sequential_dot(a, b, dtype):
    s = dtype(0)
    for x, y in zip(a.astype(dtype), b.astype(dtype)):
        s = dtype(s + dtype(x * y))
    return s


@pytest.mark.parametrize("core", ["m4f", "m7"])
def test_float_dot_product_runs_on_the_fpu(build, core):
    emu = build("single.c", core)
    assert not _aeabi(emu.firmware, "__aeabi_f") and not _aeabi(emu.firmware, "__aeabi_d")
    rng = np.random.default_rng(1)
    a, b = rng.standard_normal((2, 37)).astype(np.float32)
    call = emu.call("dot_f32", a, b, len(a), result="float32", trace=True)
    assert call.value == _sequential_dot(a, b, np.float32)
    assert call.fpu >= len(a)  # a VMLA (multiply, round, add, round) per element at least


def test_double_on_the_m4f_is_software_and_exact(build):
    emu = build("double.c", "m4f")
    assert {"__aeabi_dmul", "__aeabi_dadd"} <= _aeabi(emu.firmware, "__aeabi_d")
    rng = np.random.default_rng(2)
    a, b = rng.standard_normal((2, 50))
    # compiler-rt's soft double is IEEE: the same bits as the host's double
    assert emu.call("dot_f64", a, b, len(a), result="float64").value == \
        _sequential_dot(a, b, np.float64)


def test_double_on_the_m7_is_hardware_and_exact(build):
    emu = build("double.c", "m7")
    assert not _aeabi(emu.firmware, "__aeabi_d")
    rng = np.random.default_rng(2)
    a, b = rng.standard_normal((2, 50))
    call = emu.call("dot_f64", a, b, len(a), result="float64", trace=True)
    assert call.value == _sequential_dot(a, b, np.float64)
    assert call.fpu >= len(a)
    # 50 elements cost the M4F far more: every add and multiply is a compiler-rt call
    soft = build("double.c", "m4f").call("dot_f64", a, b, len(a), measure=True)
    assert soft.instructions > 10 * call.instructions


def test_the_m4_model_has_no_double_precision_fpu(build, tmp_path):
    m7 = build("double.c", "m7").firmware
    on_m4 = Emulator(dataclasses.replace(m7, core=CORES["m4f"]))
    with pytest.raises(EmulatorError, match="dot_f64: Invalid instruction"):
        on_m4.call("dot_f64", np.ones(4), np.ones(4), 4)


def test_a_core_spelled_without_its_fpu_is_refused(tmp_path):
    # zig's plain -mcpu=cortex_m4 has no FPU: it would silently give soft-float calls
    plain = dataclasses.replace(CORES["m4f"], mcpu="cortex_m4")
    with pytest.raises(BuildError, match="gives soft-float code"):
        cross_compile([FIXTURES / "single.c"], plain, tmp_path)


def test_a_float_build_that_calls_libm_is_refused(tmp_path):
    with pytest.raises(BuildError, match=r"libm_calls\.c calls libm \(atan2, sin, sinf, "
                                         r"sqrt\).*links no math library"):
        cross_compile([FIXTURES / "libm_calls.c"], "m4f", tmp_path)


@pytest.mark.parametrize("core, libm", [("m4f", {"atan2", "sin", "sinf", "sqrt"}),
                                        ("m7", {"atan2", "sin", "sinf"})])
def test_allow_libm_links_and_reports_the_math_functions(build, core, libm):
    emu = build("libm_calls.c", core, allow_libm=True)
    assert emu.firmware.libm == libm  # the M7 takes sqrt in one instruction
    for y, x in [(0.3, 1.2), (-2.0, -0.5), (1e-3, 7.0)]:
        got = emu.call("polar_angle", y, x, result="float64").value
        want = math.atan2(y, x) + math.hypot(x, y) + math.sin(x)
        # musl-derived atan2 and sin are within 1 ulp each; the sums round 2 more times
        assert abs(got - want) <= 4 * np.spacing(abs(want))
    got = emu.call("sine_f32", np.float32(0.5), result="float32").value
    assert abs(got - math.sin(np.float32(0.5))) <= np.spacing(np.float32(got))


@pytest.mark.parametrize("core", ["m4f", "m7"])
def test_loop_count_is_linear_and_the_block_count_is_exact(build, core):
    emu = build("single.c", core)
    counts = []
    for n in range(0, 12):
        fast = emu.call("hash_loop", n, result="int", measure=True)
        slow = emu.call("hash_loop", n, result="int", trace=True)
        assert fast.instructions == slow.instructions and fast.value == slow.value
        counts.append(fast.instructions)
    steps = np.diff(counts[1:])
    assert len(set(steps)) == 1 and steps[0] > 0, counts
    h = 2166136261
    for i in range(11):
        h = ((h ^ i) * 16777619) & 0xFFFFFFFF
    assert emu.call("hash_loop", 11, result="int").value == h - (1 << 32) * (h >> 31)


def test_block_count_includes_it_instructions_that_fail(build):
    """compiler-rt's soft double is full of IT blocks: the block count (each instruction
    the core issued) equals the per-instruction count plus the skipped ones."""
    emu = build("double.c", "m4f")
    a, b = np.random.default_rng(3).standard_normal((2, 20))
    fast = emu.call("dot_f64", a, b, len(a), measure=True)
    slow = emu.call("dot_f64", a, b, len(a), trace=True)
    assert slow.skipped > 0 and fast.instructions == slow.instructions


def test_stack_high_water_of_a_local_array(build):
    emu = build("single.c", "m4f")
    x = np.arange(1, 9, dtype=np.float32)
    call = emu.call("local_array", x, len(x), result="float32", measure=True)
    assert call.value == 32 * x.sum()
    assert 1024 <= call.stack <= 1024 + 64  # the array, then a few saved registers
    assert emu.call("hash_loop", 3, measure=True).stack <= 16


def test_text_bytes_from_the_symbol_table(build):
    emu = build("single.c", "m4f")
    sizes = {f: emu.text_bytes(f) for f in emu.firmware.functions}
    assert set(sizes) == {"dot_f32", "hash_loop", "local_array", "weighted_sum6",
                          "read_int", "recurse"}
    assert all(0 < s < 1024 for s in sizes.values()) and sizes["read_int"] <= 8


def test_arguments_per_aapcs_vfp(build):
    emu = build("double.c", "m7")
    a = [0.5, 1.25, -2.0, 3.5, 0.125, -1.5, 2.25, 4.0]
    f0, f1, k = np.float32(0.75), np.float32(-3.5), 6
    got = emu.call("args_vfp", a[0], f0, *a[1:7], k, a[7], f1, result="float64").value
    want = (a[0] + 2 * 0.75 + sum((i + 3) * x for i, x in enumerate(a[1:7])) + 9 * k
            + 10 * a[7] + 11 * -3.5)
    assert got == pytest.approx(want, rel=1e-15)
    single = build("single.c", "m4f")
    got = single.call("weighted_sum6", 1, 2, 3, -4, 5, 6, result="int").value
    assert got == 1 + 4 + 9 - 16 + 25 + 36


def test_output_arrays_are_written_back_in_place(build):
    emu = build("double.c", "m4f")
    y, x = np.arange(5.0), np.full(5, 2.0)
    emu.call("axpy_f64", y, 0.5, x, 5)
    assert y.tolist() == [1.0, 2.0, 3.0, 4.0, 5.0]


def test_faults_are_reported(build):
    emu = build("single.c", "m4f")
    with pytest.raises(EmulatorError, match="read_int: Invalid memory read.* in read_int"):
        emu.call("read_int", None)
    with pytest.raises(EmulatorError, match="stack overflow"):
        emu.call("recurse", 100)
    with pytest.raises(EmulatorError, match="no function 'nope'"):
        emu.call("nope")
    assert emu.call("recurse", 3, result="int").value == 6  # the emulator still works


@pytest.mark.parametrize("mode", [{}, {"measure": True}, {"trace": True}])
def test_a_call_that_does_not_return_is_stopped(build, monkeypatch, mode):
    emu = build("single.c", "m4f")
    monkeypatch.setattr(emulator, "_MAX_INSTRUCTIONS", 1000)
    with pytest.raises(EmulatorError, match="hash_loop did not return within 1000"):
        emu.call("hash_loop", 10_000, **mode)


def test_thousand_measured_calls_take_well_under_seconds(build):
    emu = build("single.c", "m4f")
    a = np.ones(600, np.float32)
    assert 2500 < emu.call("dot_f32", a, a, 600, measure=True).instructions < 4500
    t = time.perf_counter()
    for _ in range(1000):
        emu.call("dot_f32", a, a, 600, measure=True)
    assert time.perf_counter() - t < 10  # about 0.2 s here; a code hook would take ~10x


def test_thumb_decoding():
    # push {r7, lr}; mov r7, sp; vadd.f64 d0, d1, d2; smlabb r3, r3, r1, r2
    code = bytes.fromhex("80b5" "6f46" "31ee020b" "13fb0123")
    assert instruction_count(code) == 4
    assert is_fpu(code[4:8]) and not is_fpu(code[8:12]) and not is_fpu(code[:2])
    assert is_fpu(bytes.fromhex("2ded028b"))  # vpush {d8}
    # itte ne: 3 instructions (a 16-bit, a 32-bit and a 16-bit one)
    assert it_block(bytes.fromhex("16bf"), bytes.fromhex("0122" "04fa05f2" "0023")) == [0, 2, 6]
    assert it_block(bytes.fromhex("58bf"), bytes.fromhex("0025")) == [0]  # it pl
    assert it_block(bytes.fromhex("00bf"), b"") == []  # nop: not an IT


@pytest.mark.slow  # the quick tier runs generated C on the M4F in test_embedded_budget
@pytest.mark.cc
@pytest.mark.parametrize("core", ["m4f", "m7"])
def test_generated_double_c_on_the_core_matches_the_host(core, tmp_path):
    """The committed planar2 C (double, libm allowed) on the emulated core against the
    same C built for the host: every law on random states. The M4F's compiler-rt double
    is IEEE and its sin/cos were bit-identical to glibc's on these states; the M7 fuses
    multiply-adds (vfma.f64), a rounding per operation at most, hence 1e-13 relative
    (floored at 1 unit of the output) and nothing more."""
    folder = ROOT / "generated" / "planar2"
    host = Controller(folder)
    strict = ["-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror"]
    fw = cross_compile([folder / "planar2.c"], core, tmp_path, include_dirs=[folder],
                       flags=strict, allow_libm=True)
    assert fw.libm == {"sin", "cos"}
    emu = Emulator(fw)
    rng = np.random.default_rng(7)
    for fn in host.functions.values():
        sizes = [int(np.prod(a["shape"])) for a in fn.inputs]
        n_out = sum(int(np.prod(a["shape"])) for a in fn.outputs)
        for _ in range(10):
            packed = rng.uniform(-1.5, 1.5, sum(sizes))
            out = np.zeros(n_out)
            status = emu.call(f"{fn.name}_packed", packed, out, result="int").value
            *want, want_status = fn.call(*np.split(packed, np.cumsum(sizes)[:-1]))
            want = np.concatenate([np.ravel(w) for w in want])
            assert status == want_status
            assert np.max(np.abs(out - want)) <= 1e-13 * max(1.0, np.max(np.abs(want)))
