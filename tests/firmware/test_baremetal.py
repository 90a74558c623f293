"""The bare-metal UR5 loop (examples/firmware/ur5_m4f.c, run by examples/firmware/run.py,
`make firmware`): ur5_nonlinear's stateful step, k_scale switched to 2 from 20 ms to 0.6 s,
single precision on the emulated Cortex-M4F against the same source in double on the host,
1 s at 1 kHz from a pose 54 mm and 0.1 rad away from X0.

The bound on the float trajectory's deviation is run.py's POSITION_BOUND and
ORIENTATION_BOUND (2e-5 m, 1e-4 rad; measured 4.3e-6 m and 7.2e-6 rad; derived in run.py
and docs/firmware.md), the tank's TANK_BOUND (5e-4 J, measured 5.8e-5 J). A wrong law,
plant or pose handling is off by millimetres.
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


def test_no_fault(loop):
    """Every tick returned the law's torque: OK, or RATE_LIMITED while the torque ramps up
    from step_init's hold at 1 N*m per tick (measured 33 ticks); the plant never failed."""
    _, _, core, host = loop
    assert core.law.value in (run.OK, run.RATE_LIMITED)
    for r in (core, host):
        assert len(r.law_status) == TICKS and len(r.trace) == TICKS // run.TRACE_EVERY + 1
        assert run.faults(r) == 0 and not np.any(r.plant_status)
        assert 0 < np.count_nonzero(r.law_status == run.RATE_LIMITED) < 100
    assert np.array_equal(core.law_status, host.law_status)


def test_command_switch_and_tank(loop):
    """k_scale follows the request through the 50 ms filter (2 by 0.2 s, 1 again by 0.9 s);
    the tank stays within [min, max] = [0.1, 5] J, float within TANK_BOUND of double."""
    _, _, core, host = loop
    every = 100 // run.TRACE_EVERY  # trace entries per 100 ms
    assert core.tank[0] == 2.0 and core.k[0] == 1.0  # step_init: the initial tank, the default
    assert core.k[2 * every] > 1.95 and abs(core.k[-1] - 1.0) < 1e-3
    for r in (core, host):
        assert np.all((r.tank >= 0.1) & (r.tank <= 5.0)), (r.tank.min(), r.tank.max())
    assert np.max(np.abs(core.tank - host.tank)) <= run.TANK_BOUND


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
        # after 1 s under the spec's K (k_scale 2, then 1 from 0.6 s) and B: measured 0.11 %
        # and 2.0 % of the offset left
        assert position[-1] < 0.005 * position[0] and orientation[-1] < 0.04 * orientation[0]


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
    run.compile_spec(run.SPEC, single, precision="single")  # ur5_nonlinear
    cmd = ["cc", "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-Wdouble-promotion",
           "-Wfloat-conversion", "-fsyntax-only", f"-I{single}", str(run.SOURCE)]
    assert subprocess.run(cmd, capture_output=True).returncode == 0
    assert subprocess.run([*cmd, "-DLOOP_DOUBLE"], capture_output=True).returncode != 0


def test_observer_build_estimates_the_push(tmp_path):
    """The loop built against ur5_nonlinear with a momentum observer (run.observer_spec,
    K_O = 50 /s, not fed): the push it applies from 0.65 s to 0.9 s is estimated as f_ext
    within run.PUSH_BOUND (1 %) at its end on the core and on the host (measured 0.136 %
    on both: the arm still moves under the push, so J'·F changes and the first-order
    estimate lags it; the float build's rounding is far below), within 5e-4 N of zero
    before it (measured 1.2e-4 on the core, 9.5e-5 on the host: the model is the plant),
    decaying as exp(-K_O·t) after it; no fault, and the core's float estimates within
    1e-3 N of the host's double ones."""
    firmware, lib = run.build(tmp_path, observer=True)
    emulator = Emulator(firmware)
    core = run.on_core(emulator, TICKS)
    host = run.on_host(lib, TICKS, run.lengths(emulator))
    assert run.faults(core) == 0 and run.faults(host) == 0
    F = np.array([10.0, -8.0, 12.0, 0.0, 0.0, 0.0])
    for r in (core, host):
        f, push, err, quiet, settled = run.observer_errors(r)
        assert np.array_equal(push, F) and err <= run.PUSH_BOUND, (f, err)
        assert quiet <= 5e-4, quiet
        decay = np.exp(-0.1 * run.GAIN) * np.linalg.norm(F)
        assert 0.5 * decay <= settled <= 1.5 * decay, (settled, decay)
    assert np.max(np.abs(core.f_ext - host.f_ext)) <= 1e-3
