"""The example C programs build warning-free against the committed generated code, and
the firmware-style loop follows the target impedance."""

import re
import shutil
import subprocess

import pytest

from impgen.build import compile_program

from cases import ROOT  # noqa: E402
pytestmark = [pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler"),
              pytest.mark.slow]  # builds and runs the demo programs (make demo does too)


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


def test_demo_builds_and_runs(tmp_path):
    out = subprocess.run([str(_build("demo_planar2", tmp_path))], capture_output=True,
                         text=True, check=True).stdout
    assert "time per planar2_impedance call: median" in out
