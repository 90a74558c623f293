"""<name>.cmake: the consumer project examples/cmake/ configured and built with CMake from
PyPI (the test extra's ``cmake``) against the double and the float build of planar2, its C
and C++ programs run and compared bit for bit with the same C loaded by impgen.load; the
compile and link lines are the make fragment's (C99; -fno-math-errno and no libm for
float, libm for double). The float build is cross-compiled for a Cortex-M4F through the
toolchain files of examples/cmake/toolchains/: with zig's clang from pip here, with
arm-none-eabi-gcc where it is installed; its objects use the FPU in single precision and
call no math library and no software floating point."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from support.cases import ROOT
from impgen import load
from impgen.pipeline import compile_spec

cmake_pkg = pytest.importorskip("cmake")
CMAKE = str(Path(cmake_pkg.CMAKE_BIN_DIR) / "cmake")
EXAMPLE = ROOT / "examples" / "cmake"
TOOLCHAINS = EXAMPLE / "toolchains"
pytestmark = [pytest.mark.cc, pytest.mark.cxx,
              pytest.mark.slow]  # each configure detects the compilers: seconds


def _cmake(*args, cwd=None):
    proc = subprocess.run([CMAKE, *map(str, args)], capture_output=True, text=True, cwd=cwd)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return proc.stdout


def _configure_and_build(build, *options):
    _cmake("-S", EXAMPLE, "-B", build, "-DCMAKE_EXPORT_COMPILE_COMMANDS=ON", *options)
    _cmake("--build", build)


def _command(build, source_name):
    """The compile command CMake used for the source file named ``source_name``."""
    for entry in json.loads((build / "compile_commands.json").read_text()):
        if Path(entry["file"]).name == source_name:
            return entry["command"].split()
    raise AssertionError(f"{source_name} not compiled")


@pytest.fixture(scope="module")
def planar2_float(tmp_path_factory):
    folder = tmp_path_factory.mktemp("planar2f") / "planar2"
    compile_spec(ROOT / "specs" / "planar2.yaml", folder, precision="single")
    return folder


def _parse(text):
    """The lines of app_c / app_cpp as (inputs (6,), status, tau (2,))."""
    rows = []
    for line in text.splitlines():
        inputs, _, result = line.partition(" : ")
        status, *tau = result.split()
        rows.append((np.array([float.fromhex(v) for v in inputs.split()]), int(status),
                     np.array([float.fromhex(v) for v in tau])))
    return rows


@pytest.mark.parametrize("precision", ["double", "single"])
def test_example_project_builds_and_runs(precision, planar2_float, tmp_path):
    folder = ROOT / "generated" / "planar2" if precision == "double" else planar2_float
    build = tmp_path / "build"
    _configure_and_build(build, f"-DPLANAR2_DIR={folder}")
    library = _command(build, "planar2.c")
    assert "-std=c99" in library
    assert ("-fno-math-errno" in library) == (precision == "single")
    link = (build / "CMakeFiles" / "app_c.dir" / "link.txt").read_text().split()
    assert ("-lm" in link) == (precision == "double"), link
    out_c = subprocess.run([str(build / "app_c")], capture_output=True, text=True,
                           check=True).stdout
    out_cpp = subprocess.run([str(build / "app_cpp")], capture_output=True, text=True,
                             check=True).stdout
    assert out_c == out_cpp and out_c  # the C++ layer gives the C's bits and statuses
    ctl = load(folder)
    dtype = np.float32 if precision == "single" else np.float64
    statuses = set()
    for inputs, status, tau in _parse(out_c):
        q, qd, x0 = inputs.astype(dtype).reshape(3, 2)
        zero = np.zeros(2, dtype)
        expected, expected_status = ctl.impedance.call(q, qd, x0, zero, zero)
        assert status == int(expected_status)
        # the same C under CMake's flags and impgen.load's, IEEE arithmetic: the same bits
        assert np.array_equal(tau.astype(dtype), expected), (inputs, tau, expected)
        statuses.add(status)
    assert statuses == {0, 1, 4}  # OK, NONFINITE_INPUT (NaN qd), SINGULAR (straight elbow)


def test_include_from_a_c_project_twice(tmp_path):
    """The one line of the README from a C-only project (no C++ enabled), the file included
    from two directories: one target, and impgen_<name>_REAL in both."""
    gen = ROOT / "generated" / "planar2"
    (tmp_path / "sub").mkdir()
    (tmp_path / "main.c").write_text(
        '#include "planar2.h"\nint main(void) { REAL q[2] = {0.1, 0.2}, x0[2] = {0.5, 0.3}, '
        'tau[2]; return planar2_stiffness(q, x0, tau); }\n')
    use = (f'include("{gen.as_posix()}/planar2.cmake")\n'
           'add_executable(app_WHERE "${CMAKE_SOURCE_DIR}/main.c")\n'
           "target_link_libraries(app_WHERE PRIVATE impgen::planar2)\n"
           "target_compile_definitions(app_WHERE PRIVATE REAL=${impgen_planar2_REAL})\n")
    (tmp_path / "CMakeLists.txt").write_text(
        "cmake_minimum_required(VERSION 3.15)\nproject(twice LANGUAGES C)\n"
        + use.replace("WHERE", "top") + "add_subdirectory(sub)\n")
    (tmp_path / "sub" / "CMakeLists.txt").write_text(use.replace("WHERE", "sub"))
    build = tmp_path / "build"
    _cmake("-S", tmp_path, "-B", build)
    _cmake("--build", build)
    for app in (build / "app_top", build / "sub" / "app_sub"):
        assert subprocess.run([str(app)]).returncode == 0


def _check_m4f_objects(build):
    """The objects of the cross build: FPv4-SP code in single precision (the M4F's
    Tag_FP_arch), no math library, no software floating point."""
    from impgen.firmware.elf import read_object
    from impgen.firmware.toolchain import CORES, LIBM

    objects = {p.name: read_object(p) for p in build.rglob("*.c.o*")
               if p.suffix in (".o", ".obj")}
    assert {name.split(".")[0] for name in objects} == {"planar2", "control"}, objects
    for name, info in objects.items():
        assert info.fp_arch == CORES["m4f"].fp_arch and info.sp_only, (name, info)
        assert not info.undefined & LIBM, (name, info.undefined)
        assert not {s for s in info.undefined if s.startswith("__aeabi_")}, info.undefined
        # gcc may emit memset/memcpy for a loop that zeroes or copies an array
        assert info.undefined - {"memset", "memcpy", "planar2_impedance"} == set(), info.undefined


@pytest.mark.zig
def test_cross_compile_m4f_with_zig(planar2_float, tmp_path):
    build = tmp_path / "m4f"
    _configure_and_build(build, f"-DPLANAR2_DIR={planar2_float}", "-DCMAKE_BUILD_TYPE=Release",
                         f"-DCMAKE_TOOLCHAIN_FILE={TOOLCHAINS / 'zig-m4f.cmake'}",
                         f"-DIMPGEN_PYTHON={sys.executable}")
    assert "-fno-math-errno" in _command(build, "planar2.c")
    assert not (build / "app_c").exists()  # bare metal: the library and control.c only
    _check_m4f_objects(build)


@pytest.mark.skipif(shutil.which("arm-none-eabi-gcc") is None,
                    reason="arm-none-eabi-gcc is not installed")
def test_cross_compile_m4f_with_arm_none_eabi_gcc(planar2_float, tmp_path):
    build = tmp_path / "m4f-gcc"
    _configure_and_build(build, f"-DPLANAR2_DIR={planar2_float}", "-DCMAKE_BUILD_TYPE=Release",
                         f"-DCMAKE_TOOLCHAIN_FILE={TOOLCHAINS / 'arm-none-eabi-m4f.cmake'}")
    _check_m4f_objects(build)
