"""The README's command blocks, which .ci/readme.py runs after ``make demo`` in a fresh venv
with the run-time dependencies alone: here, without running them, that they are found,
that every impgen command parses, that every file they read is in the clone, and that the
commands that need an extra say which."""

import importlib.util
import shlex

import pytest

from impgen.__main__ import get_argument_parser

from support.cases import ROOT  # noqa: E402

_SPEC = importlib.util.spec_from_file_location("ci_readme", ROOT / ".ci" / "readme.py")
ci_readme = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(ci_readme)

COMMANDS = ci_readme.commands((ROOT / "README.md").read_text(encoding="utf-8"))
IMPGEN = [(c, extra) for c, extra in COMMANDS if c.startswith("impgen ")]


def test_the_blocks_are_found():
    assert len(IMPGEN) >= 10 and {c for c, _ in COMMANDS} >= {"make bench", "make firmware"}
    assert all(c.startswith(("impgen ", "make ")) for c, _ in COMMANDS)
    # the one that needs an extra says so, and the CI script expects its exit 2
    needs = {c: extra for c, extra in IMPGEN if extra}
    assert needs == {"impgen simulate specs/planar2.yaml --scenario wall --plot wall.png": "plot"}
    assert all("--plot" not in c for c, extra in IMPGEN if extra is None)


@pytest.mark.parametrize("command", [c for c, _ in IMPGEN])
def test_each_command_parses_and_its_inputs_are_shipped(command):
    argv = shlex.split(command)[1:]
    args = get_argument_parser().parse_args(argv)
    for name in ("spec", "urdf", "trajectory"):
        value = getattr(args, name, None)
        if value is not None:
            assert (ROOT / value).is_file(), value  # in the clone, not in a test extra
