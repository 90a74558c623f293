"""The single-precision build cross-compiled for a Cortex-M4F and an M7 and run on the
emulated core (impgen.firmware): every function against the host's double build of the
same spec on random regular states, with the bound of tests/verify/test_single.py, and the same
statuses. The float code links with no math library (cross_compile refuses one) and
uses the FPU (no software floating-point helper).

The UR5 runs on both cores; the M4F's float arithmetic is IEEE binary32 like the host's,
so the errors are those test_single measures on the host, here on the target's own
instructions (its fused multiply-adds, its compiler)."""

import numpy as np
import pytest

# impgen.firmware's emulator and ELF reader (the test extra; the zig marker skips the rest)
pytest.importorskip("unicorn")
pytest.importorskip("elftools")

from support.cases import MAX, MEDIAN, ROOT  # noqa: E402
from impgen import load  # noqa: E402
from impgen.arm import model as model_mod  # noqa: E402
from impgen.spec import read as spec_mod  # noqa: E402
from impgen.firmware.oncore import OnCore  # noqa: E402
from impgen.pipeline import compile_spec  # noqa: E402
from impgen.verify import precision  # noqa: E402

COUNT = 40  # states per function and core: the emulator runs each call separately
# the host's double build needs cc; the quick tier runs planar2 on the M4F (test_embedded_budget)
pytestmark = [pytest.mark.zig, pytest.mark.cc, pytest.mark.slow]


@pytest.fixture(scope="module")
def ur5(tmp_path_factory):
    path = ROOT / "specs" / "ur5.yaml"
    folder = tmp_path_factory.mktemp("ur5")
    compile_spec(path, folder / "single", precision="single")
    spec = spec_mod.load(path)
    return spec, model_mod.build(spec), folder


@pytest.mark.parametrize("core", ["m4f", "m7"])
def test_every_function_on_the_core_against_host_double(ur5, core, tmp_path):
    spec, model, folder = ur5
    target = OnCore(folder / "single", core, tmp_path)
    fw = target.firmware
    assert not fw.libm, fw.libm
    assert not {h for h in fw.helpers if h.startswith("__aeabi_f")}, fw.helpers
    double = load(ROOT / "generated" / "ur5")
    values = precision.inputs(spec, model, double, np.random.default_rng(21), COUNT)
    for law, fn in double.functions.items():
        args = [values[a["name"]] for a in fn.inputs]
        *expected, st_d = fn.batch(*args)
        got = [[] for _ in expected]
        for k in range(COUNT):
            outs, status, _ = target.call(law, {key: v[k] for key, v in values.items()})
            assert status == st_d[k], (law, k, status, st_d[k])
            for j, y in enumerate(outs):
                got[j].append(y.ravel())
        for j, (y, yd) in enumerate(zip(got, expected)):
            e = precision.error(np.array(y), yd)  # per state, as test_single measures
            assert np.median(e) <= MEDIAN and max(e) <= MAX, (law, j, np.median(e), max(e))
