"""Session set-up: a compiled-controller cache in a temporary folder, a check that the
suite leaves the working tree as it found it, and the skip of a test whose marker names a
tool that is missing (markers declared in pyproject.toml). Shared helpers are in
support/."""

import functools
import importlib
import os
import shutil
import tempfile
from pathlib import Path

import pytest

from support.tree import tree_state


def _have_cc():
    """The C compiler impgen.runtime builds with: $CC, else cc."""
    return shutil.which(os.environ.get("CC", "cc")) is not None


def _importable(*names):
    def check():
        try:
            for name in names:
                importlib.import_module(name)
        except ImportError:
            return False
        return True
    return check


# marker: (is the tool there, the skip reason without it)
NEEDS = {
    "cc": (_have_cc, "no C compiler (cc, or $CC)"),
    "cxx": (lambda: all(shutil.which(c) for c in ("c++", "g++")), "no C++ compiler (c++, g++)"),
    "zig": (_importable("ziglang"), "no zig (the test extra: pip install ziglang)"),
    "pinocchio": (_importable("pinocchio"), "no Pinocchio (the test extra: pip install pin)"),
    "mujoco": (_importable("mujoco"), "no MuJoCo (the test extra: pip install mujoco)"),
}


@functools.cache
def _missing(marker):
    present, reason = NEEDS[marker]
    return None if present() else reason


def pytest_configure(config):
    if _missing("cc"):
        config.issue_config_time_warning(pytest.PytestWarning("no C compiler: C tests skip"), 1)


# Arms whose parametrized tests are the campaign's (make test-campaign), left out of make
# test: puma560 (a second 6-joint pose arm beside the UR5), the 8-joint random arms (the
# 7-joint ones stay) and TIAGo's arm (TALOS's stays).
CAMPAIGN_ARMS = {"puma560", "rand8_pose", "rand8_position_ns", "tiago_arm"}


@pytest.hookimpl(tryfirst=True)  # before -m selects on the markers
def pytest_collection_modifyitems(items):
    """Mark campaign every test parametrized with one of CAMPAIGN_ARMS."""
    for item in items:
        spec = getattr(item, "callspec", None)
        if spec is not None and CAMPAIGN_ARMS & set(spec.id.split("-")):
            item.add_marker(pytest.mark.campaign)


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item):
    """Skip a test marked cc, cxx, zig, pinocchio or mujoco where that tool is missing (before
    its fixtures, which may compile)."""
    for marker in NEEDS:
        if item.get_closest_marker(marker) is not None and _missing(marker):
            pytest.skip(_missing(marker))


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
    # one cache for every xdist worker of the run (their base folders share a parent), so
    # that a spec compiled by one worker is loaded by the others: impgen.load's folders
    # and libraries are content-addressed and written by atomic renames
    shared = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        shared = shared.parent
    cache = shared / "xdg-cache"
    cache.mkdir(exist_ok=True)
    zig_cache = os.environ.get("ZIG_GLOBAL_CACHE_DIR") or str(
        Path(tempfile.gettempdir()) / "impgen-zig-cache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ZIG_GLOBAL_CACHE_DIR", zig_cache)
        mp.setenv("XDG_CACHE_HOME", str(cache))
        mp.setenv("MPLCONFIGDIR", str(tmp_path_factory.mktemp("matplotlib")))
        yield cache
