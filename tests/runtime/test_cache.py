"""The cache: compiled controllers go to $XDG_CACHE_HOME/impgen (else ~/.cache/impgen),
never beside the generated sources; using impgen leaves the working tree untouched."""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from support.cases import ROOT
from support.tree import tree_state

# A representative use: load a committed generated folder (builds its library), load a spec
# (compiles it, builds), call both, check a spec from the command line.
SCRIPT = textwrap.dedent(f"""
    import numpy as np
    import impgen
    from impgen.__main__ import main
    root = {str(ROOT)!r}
    a = impgen.load(root + "/generated/planar2")
    b = impgen.load(root + "/specs/planar2.yaml")
    q, x0 = np.array([0.3, 0.9]), np.array([0.9, 0.5])
    assert np.array_equal(a.stiffness(q, x0), b.stiffness(q, x0))
    assert main(["check", root + "/specs/planar2.yaml"]) == 0
    print(a.library)
    print(b.library)
""")


def _files(folder):
    return sorted(str(p.relative_to(folder)) for p in Path(folder).rglob("*") if p.is_file())


def _run(tmp_path, **env_changes):
    home, work = tmp_path / "home", tmp_path / "cwd"
    home.mkdir()
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("XDG_CACHE_HOME", "MPLCONFIGDIR")}
    env.update(HOME=str(home), PYTHONPATH=str(ROOT), **env_changes)
    before = tree_state()
    proc = subprocess.run([sys.executable, "-c", SCRIPT], cwd=work, env=env,
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert tree_state() == before, "loading changed the working tree"
    assert _files(work) == []
    return home, [Path(line) for line in proc.stdout.splitlines()[-2:]]


@pytest.mark.slow  # an interpreter compiles and loads
@pytest.mark.cc
def test_default_cache_is_home_cache_and_nothing_else_is_written(tmp_path):
    home, libraries = _run(tmp_path)
    cache = home / ".cache" / "impgen"
    for lib in libraries:
        assert lib.parent == cache / "lib", lib
    written = _files(home)
    assert written and all(f.startswith(".cache/impgen/") for f in written), written
    assert any(f.startswith(".cache/impgen/planar2-") and f.endswith("/planar2.c")
               for f in written), written


@pytest.mark.slow  # an interpreter compiles and loads
@pytest.mark.cc
def test_xdg_cache_home_moves_the_cache(tmp_path):
    xdg = tmp_path / "xdg"
    home, libraries = _run(tmp_path, XDG_CACHE_HOME=str(xdg))
    assert all(lib.parent == xdg / "impgen" / "lib" for lib in libraries), libraries
    assert _files(home) == []


def test_the_suite_uses_a_temporary_cache(temporary_cache):
    from impgen.runtime.compiler import cache_dir

    assert os.environ["XDG_CACHE_HOME"] == str(temporary_cache)
    assert cache_dir() == temporary_cache / "impgen"
