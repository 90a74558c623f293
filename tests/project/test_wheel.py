"""The wheel works outside the repository: ``pip wheel`` of the project's files gives a
wheel with every template and data file in it; installed alone into a fresh venv and run
from a folder outside the clone, ``impgen compile`` (double and ``--precision single``),
``impgen.load`` from Python and ``impgen simulate`` work.

The run-time dependencies (casadi, numpy, mpmath, PyYAML) are not downloaded again: a
``.pth`` file makes the test's own site-packages visible to the fresh venv, after the
venv's own. That still proves the point: impgen itself is installed from the wheel alone
(``--no-deps --no-index``), the venv's site-packages comes first on ``sys.path``, an
editable install's hook in the test's site-packages is not run (a ``.pth`` file's paths
are added, not processed as site folders), and each run checks that ``impgen.__file__``
is inside the fresh venv and that the working folder is outside the clone.
"""

import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import numpy as np
import pytest

from impgen import load

from support.cases import ROOT  # noqa: E402

pytestmark = [pytest.mark.slow,
              pytest.mark.cc]

PROBE = """
import sys
import numpy as np
import impgen
assert impgen.__file__.startswith(sys.argv[1]), impgen.__file__
ctl = impgen.load("planar2.yaml")
single = impgen.load("outf")
q, qd, x0 = np.array([0.3, 0.8]), np.array([0.1, -0.2]), np.array([0.9, 0.6])
tau = ctl.impedance(q, qd, x0, np.zeros(2), np.zeros(2))
print(impgen.__file__, single.precision, *map(repr, tau.tolist()))
"""


def _run(cmd, cwd, **kw):
    proc = subprocess.run([str(c) for c in cmd], cwd=cwd, capture_output=True, text=True, **kw)
    assert proc.returncode == 0, f"{' '.join(map(str, cmd))}: {proc.stdout}\n{proc.stderr}"
    return proc.stdout


def _build_flags():
    """Without build isolation where this Python has the build backend pyproject.toml asks
    for (the test extra brings it), so that the build needs no package index; else pip's
    isolated build, which fetches setuptools."""
    try:
        import setuptools
        recent = int(setuptools.__version__.split(".")[0]) >= 77
    except ImportError:
        recent = False
    return ["--no-build-isolation"] if recent else []


def test_wheel_outside_the_clone(tmp_path):
    src = tmp_path / "src"  # the project's files; a build in the clone would leave build/
    src.mkdir()
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy2(ROOT / name, src / name)
    shutil.copytree(ROOT / "impgen", src / "impgen",
                    ignore=shutil.ignore_patterns("__pycache__"))
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", *_build_flags(), "-w",
          tmp_path / "dist", src], tmp_path)
    (wheel,) = (tmp_path / "dist").glob("impgen-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    # every file of the package is in the wheel (the templates' README.md is for people)
    files = [p for p in (ROOT / "impgen").rglob("*")
             if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".md"]
    assert len(files) > 100
    missing = [str(p.relative_to(ROOT)) for p in files
               if p.relative_to(ROOT).as_posix() not in names]
    assert missing == []
    meta = next(n for n in names if n.endswith(".dist-info/METADATA"))
    metadata = zipfile.ZipFile(wheel).read(meta).decode()
    for field in ("Requires-Python: >=3.10", "Classifier: Topic :: Software Development :: "
                  "Code Generators", "Keywords: ", "Description-Content-Type: text/markdown"):
        assert field in metadata, field

    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", venv], tmp_path)
    python = venv / "bin" / "python"
    _run([sys.executable, "-m", "pip", "--python", python, "install", "--no-deps",
          "--no-index", wheel], tmp_path)
    site = _run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                tmp_path).strip()
    deps = sysconfig.get_paths()["purelib"]  # casadi, numpy, mpmath, PyYAML
    (Path(site) / "impgen_test_dependencies.pth").write_text(deps + "\n")

    user = tmp_path / "user"  # a folder of the user's, outside the clone
    user.mkdir()
    assert ROOT not in user.parents
    shutil.copy2(ROOT / "specs" / "planar2.yaml", user / "planar2.yaml")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    impgen = venv / "bin" / "impgen"
    out = _run([impgen, "compile", "planar2.yaml", "-o", "out"], user, env=env)
    assert sorted(p.name for p in (user / "out").iterdir()) == [
        "planar2.c", "planar2.cmake", "planar2.h", "planar2.hpp", "planar2.json",
        "planar2.mk"], out
    _run([impgen, "compile", "planar2.yaml", "--precision", "single", "-o", "outf"], user, env=env)
    assert '"precision": "single"' in (user / "outf" / "planar2.json").read_text()
    # the output of the wheel's generator is the committed output, byte for byte
    for name in ("planar2.c", "planar2.h", "planar2.mk", "planar2.cmake", "planar2.hpp"):
        assert (user / "out" / name).read_text() == (ROOT / "generated" / "planar2" /
                                                     name).read_text()
    where, precision, *tau = _run([python, "-c", PROBE, venv], user, env=env).split()
    assert where.startswith(str(venv)) and precision == "single"
    ours = load(ROOT / "generated" / "planar2").impedance(
        np.array([0.3, 0.8]), np.array([0.1, -0.2]), np.array([0.9, 0.6]), np.zeros(2),
        np.zeros(2))
    assert np.array_equal(np.array([float(t) for t in tau]), ours)
    out = _run([impgen, "simulate", "planar2.yaml", "--duration", "0.2"], user, env=env)
    assert out.startswith("planar2: law impedance")
