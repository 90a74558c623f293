"""Session set-up: a compiled-controller cache in a temporary folder, and a check that the
suite leaves the working tree as it found it. Shared paths and helpers are in cases.py."""

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def pytest_configure(config):
    if shutil.which("cc") is None and shutil.which("gcc") is None:
        config.issue_config_time_warning(pytest.PytestWarning("no C compiler: C tests skip"), 1)


def tree_state(root=ROOT):
    """Every changed, untracked or ignored file of the git work tree at ``root`` (a
    ``.build/`` is ignored, so ignored files count) with its size and modification time,
    without the interpreter's and pytest's own caches; None outside git."""
    try:
        out = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--ignored",
                              "--untracked-files=all"], capture_output=True, text=True)
    except OSError:
        return None
    if out.returncode != 0:
        return None
    skip = ("__pycache__", ".pytest_cache", ".egg-info", ".venv")
    state = []
    for line in out.stdout.splitlines():
        if not any(part in line for part in skip):
            path = Path(root) / line[3:]
            stat = path.stat() if path.is_file() else None
            state.append(line + (f" ({stat.st_size} bytes, mtime {stat.st_mtime_ns})"
                                 if stat else ""))
    return sorted(state)


_TREE_AT_START = []


def pytest_sessionstart(session):
    _TREE_AT_START.append(tree_state())


def pytest_sessionfinish(session, exitstatus):
    """Fail the run if the tests changed the working tree (generated/, a .build/, ...)."""
    before = _TREE_AT_START[0] if _TREE_AT_START else None
    after = tree_state()
    if before is None or after is None or before == after:
        return
    changed = sorted(set(before) ^ set(after))
    reporter = session.config.pluginmanager.get_plugin("terminalreporter")
    if reporter is not None:
        reporter.write("\nthe test run changed the working tree: " + "; ".join(changed) + "\n",
                       red=True)
    session.exitstatus = pytest.ExitCode.TESTS_FAILED


@pytest.fixture(scope="session", autouse=True)
def temporary_cache(tmp_path_factory):
    """Point XDG_CACHE_HOME (impgen's cache, :func:`impgen.runtime.compiler.cache_dir`) and MPLCONFIGDIR
    (matplotlib's font cache, imported only when a plot is drawn) at temporary folders for
    the whole session, subprocesses included: the home directory stays untouched. zig's
    cache (its compiler-rt for each Cortex-M core, several seconds to build; content
    addressed, so safe to share between runs) is impgen-zig-cache in the system's
    temporary folder (neither the home directory nor the checkout), unless
    ZIG_GLOBAL_CACHE_DIR says otherwise."""
    cache = tmp_path_factory.mktemp("xdg-cache")
    zig_cache = os.environ.get("ZIG_GLOBAL_CACHE_DIR") or str(
        Path(tempfile.gettempdir()) / "impgen-zig-cache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ZIG_GLOBAL_CACHE_DIR", zig_cache)
        mp.setenv("XDG_CACHE_HOME", str(cache))
        mp.setenv("MPLCONFIGDIR", str(tmp_path_factory.mktemp("matplotlib")))
        yield cache


def needs_cc():
    return pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
