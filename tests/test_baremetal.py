"""The bare-metal UR5 loop (examples/firmware/ur5_m4f.c, run by examples/firmware/run.py,
`make firmware`): single precision on the emulated Cortex-M4F against the same source in
double on the host, 1 s at 1 kHz from a pose 54 mm and 0.1 rad away from X0.

The bound on the float trajectory's deviation is run.py's POSITION_BOUND and
ORIENTATION_BOUND (2e-5 m, 1e-4 rad; measured 2.9e-6 m and 1.9e-5 rad; derived in run.py
and docs/firmware.md). A wrong law, plant or pose handling is off by millimetres.
"""

import importlib.util
import subprocess

import numpy as np
import pytest

# impgen.firmware's emulator and ELF reader (the test extra; the zig marker skips the rest)
pytest.importorskip("unicorn")
pytest.importorskip("elftools")

from support.cases import ROOT  # noqa: E402
from impgen.errors import EmulatorError  # noqa: E402
from impgen.firmware import Emulator  # noqa: E402
from impgen.firmware.elf import read_image  # noqa: E402
from impgen.firmware.toolchain import LIBM  # noqa: E402

# about 10 s: builds (zig for the core, cc for the host), 2 x 1000 emulated ticks
pytestmark = [pytest.mark.zig, pytest.mark.cc, pytest.mark.slow]

_spec = importlib.util.spec_from_file_location("baremetal_run",
                                               ROOT / "examples" / "firmware" / "run.py")
run = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(run)
TICKS = 1000


@pytest.fixture(scope="module")
def loop(tmp_path_factory):
    """(Firmware, Emulator, the core's Run, the host's Run), 1000 ticks each."""
    firmware, lib = run.build(tmp_path_factory.mktemp("baremetal"))
    emulator = Emulator(firmware)
    core = run.on_core(emulator, TICKS)
    host = run.on_host(lib, TICKS, run.lengths(emulator))
    return firmware, emulator, core, host


def test_every_status_ok(loop):
    _, _, core, host = loop
    assert core.law.value == 0
    for r in (core, host):
        assert len(r.law_status) == TICKS and len(r.trace) == TICKS // run.TRACE_EVERY + 1
        assert not np.any(r.law_status) and not np.any(r.plant_status)


def test_float_on_core_matches_double_on_host(loop):
    _, _, core, host = loop
    position, orientation = run.pose_distance(core.trace, host.trace)
    assert position.max() <= run.POSITION_BOUND, position.max()
    assert orientation.max() <= run.ORIENTATION_BOUND, orientation.max()
    # the desired pose itself, computed by each build from the start pose
    position, orientation = run.pose_distance(core.x0, host.x0)
    assert position < 1e-6 and orientation < 1e-6  # float rounding of a 0.6 m pose


def test_arm_moves_to_x0(loop):
    _, _, core, host = loop
    for r in (core, host):
        position, orientation = run.pose_distance(r.trace, r.x0)
        # the start is OFFSET (30, -20, 40) mm and 0.1 rad away, as ur5_m4f.c sets X0
        assert abs(position[0] - np.sqrt(0.03**2 + 0.02**2 + 0.04**2)) < 1e-6
        assert abs(orientation[0] - 0.1) < 1e-5
        # after 1 s under K, B of the spec (damping ratios 0.63 and 0.45): measured 0.04 %
        # and 0.6 % of the offset left
        assert position[-1] < 0.005 * position[0] and orientation[-1] < 0.02 * orientation[0]


def test_run_is_the_ticks(loop):
    """run() (the firmware's own 1000 calls of tick) leaves the trace of the measured ticks."""
    _, emulator, core, _ = loop
    assert emulator.call("run", result="int").value == 0
    assert np.array_equal(run.read_loop(emulator)["loop_trace"].reshape(-1, 7), core.trace)
    assert core.instructions.min() > core.law.instructions  # each tick runs the law and more


def test_no_libm_no_soft_float(loop):
    firmware, emulator, _, _ = loop
    assert firmware.core.name == "m4f"
    assert firmware.libm == frozenset()
    assert not [h for h in firmware.helpers if h.startswith("__aeabi_")], firmware.helpers
    image = read_image(firmware.elf)
    assert not (set(image.functions) & LIBM)
    with pytest.raises(EmulatorError, match="no variable 'loop_missing'"):
        emulator.read("loop_missing", np.float32)


def test_real_follows_the_header(tmp_path):
    """The float source compiles against the single header with the strict float warnings;
    with -DLOOP_DOUBLE against it (a precision mismatch) it does not compile."""
    single = tmp_path / "ur5f"
    run.compile_spec(run.SPEC, single, precision="single")
    cmd = ["cc", "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-Wdouble-promotion",
           "-Wfloat-conversion", "-fsyntax-only", f"-I{single}", str(run.SOURCE)]
    assert subprocess.run(cmd, capture_output=True).returncode == 0
    assert subprocess.run([*cmd, "-DLOOP_DOUBLE"], capture_output=True).returncode != 0
