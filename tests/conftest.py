"""Shared fixtures: paths, the example specs, and a compiled-controller cache."""

import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SPECS = sorted((ROOT / "specs").glob("*.yaml"))
SPEC_IDS = [p.stem for p in SPECS]


def pytest_configure(config):
    if shutil.which("cc") is None and shutil.which("gcc") is None:
        config.issue_config_time_warning(pytest.PytestWarning("no C compiler: C tests skip"), 1)


@pytest.fixture(scope="session")
def root():
    return ROOT


@pytest.fixture(scope="session")
def build_dir(tmp_path_factory):
    """A session-wide scratch folder for generated code and libraries."""
    return tmp_path_factory.mktemp("impgen")


def needs_cc():
    return pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
