"""The example C programs build warning-free against the committed generated code, and
the firmware-style loop follows the target impedance."""

import re
import subprocess

import pytest

from impgen.runtime.compiler import compile_program

from support.cases import ROOT  # noqa: E402
pytestmark = [pytest.mark.cc, pytest.mark.slow]  # builds and runs the demo programs (make demo does too)


def _build(name, tmp_path):
    return compile_program([ROOT / "examples" / f"{name}.c", ROOT / "generated/planar2/planar2.c"],
                           tmp_path / name, include_dirs=[ROOT / "generated/planar2"])


def test_firmware_loop_tracks_target(tmp_path):
    out = subprocess.run([str(_build("firmware_loop_planar2", tmp_path))], capture_output=True,
                         text=True, check=True).stdout
    err_max = float(re.search(r"max ([0-9.]+) mm", out).group(1))
    # 1 kHz zero-order hold: the torque lags by half a period on average; with the
    # target's natural frequency sqrt(K/M) = 16 rad/s and a 50 mm step the lag costs well
    # under a millimetre (measured 0.34 mm); a wrong law is off by centimetres.
    assert err_max < 1.0, out
    assert re.search(r"p50 \d+ ns, p99 \d+ ns, max \d+ ns", out)
    _check_deadlines(out, 1500)


def test_demo_builds_and_runs(tmp_path):
    out = subprocess.run([str(_build("demo_planar2", tmp_path))], capture_output=True,
                         text=True, check=True).stdout
    assert "time per planar2_impedance call: median" in out
    _check_deadlines(out, 500)


def _check_deadlines(out, ticks):
    """The missed-deadline count comes with the law's own time and the scheduler's delays,
    and is blamed on the scheduler only when the law stayed under a tenth of the period."""
    missed = int(re.search(rf"every 1000 us\): (\d+) of {ticks} missed", out).group(1))
    law_max = float(re.search(r"law's own time per call: median \d+ ns, max (\d+) ns", out).group(1))
    assert re.search(r"woke the loop after its due time by: median \d+ us, max \d+ us", out)
    blamed = "not the law's cost" in out
    assert blamed == (missed > 0 and law_max <= 1e5), out
