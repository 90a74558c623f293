"""The command line: one ``error:`` line and exit 2 for bad input, one "internal error" line
and exit 3 for a bug, the traceback only under ``--debug``; output options checked before
the long work starts; any file name printable."""

import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path
from xml.parsers import expat

import casadi as cs
import numpy as np
import pytest
import yaml

import impgen.__main__ as cli
from impgen import BuildError, ImpgenError, SpecError
from impgen.cli import simulate as simulate_cli
from impgen.__main__ import EXIT_INPUT, EXIT_INTERNAL, main

from support.cases import ROOT  # noqa: E402
PLANAR2 = str(ROOT / "specs" / "planar2.yaml")


def _recursion():
    def deeper(k):
        return deeper(k + 1)
    deeper(0)


def _casadi_shape_error():
    x = cs.SX.sym("x", 2)
    cs.Function("f", [x], [x])(cs.DM([1.0, 2.0, 3.0]))


def _raise(exc):
    raise exc


# (id, what the handler does): each a failure user input can cause -> exit 2, one line
INPUT_ERRORS = [
    ("spec-error", lambda: _raise(SpecError("bad mass", "arm.yaml", 13, "joints[0].mass"))),
    ("impgen-error", lambda: _raise(ImpgenError("--q: expected 2 numbers"))),
    ("build-error", lambda: _raise(BuildError("C compiler 'nocc' not found"))),
    ("file-not-found", lambda: open("/nonexistent/impgen/arm.yaml")),
    ("is-a-directory", lambda: open("/")),
    ("permission", lambda: _raise(PermissionError(13, "Permission denied", "/root/x"))),
    ("os-error-no-name", lambda: _raise(OSError(28, "No space left on device"))),
    ("memory", lambda: _raise(MemoryError())),
    ("recursion", _recursion),
    ("unicode-decode", lambda: b"name: \xff\xfe".decode("utf-8")),
    ("overflow", lambda: float(10 ** 400)),
    ("yaml-scanner", lambda: yaml.safe_load("a: [1, 2\nb: @")),
    ("yaml-reader", lambda: yaml.safe_load("a: \x00")),
    ("xml-parse", lambda: ET.fromstring("<robot><link></robot>")),
    ("expat", lambda: expat.ParserCreate().Parse("<robot", True)),
    ("linalg", lambda: np.linalg.cholesky(-np.eye(2))),
    ("casadi", _casadi_shape_error),
    ("no-matplotlib", lambda: _raise(ModuleNotFoundError("No module named 'matplotlib'",
                                                         name="matplotlib"))),
]

# (id, what the handler does): impgen's own bugs -> exit 3, one "please report" line
INTERNAL_ERRORS = [
    ("value", lambda: _raise(ValueError("shapes (3,) and (2,) not aligned"))),
    ("key", lambda: {}["missing"]),
    ("type", lambda: len(3)),
    ("zero-division", lambda: 1 / 0),
    ("assertion", lambda: _raise(AssertionError("invariant broken"))),
    ("runtime-not-casadi", lambda: _raise(RuntimeError("impgen's own runtime error"))),
    ("index", lambda: [][0]),
]


def _run(monkeypatch, capsys, action, before=(), after=()):
    """``impgen [before] check planar2.yaml [after]`` with the handler doing ``action``."""
    monkeypatch.setattr(cli, "_check", lambda args: action())
    status = main([*before, "check", PLANAR2, *after])
    return status, capsys.readouterr()


@pytest.mark.parametrize("action", [c[1] for c in INPUT_ERRORS], ids=[c[0] for c in INPUT_ERRORS])
def test_input_error_is_one_line_exit_2(monkeypatch, capsys, action):
    status, out = _run(monkeypatch, capsys, action)
    assert status == EXIT_INPUT == 2
    assert out.err.startswith("error: ") and out.err.count("\n") == 1, out.err
    assert "Traceback" not in out.err and out.out == ""


@pytest.mark.parametrize("action", [c[1] for c in INTERNAL_ERRORS],
                         ids=[c[0] for c in INTERNAL_ERRORS])
def test_internal_error_is_one_line_exit_3(monkeypatch, capsys, action):
    status, out = _run(monkeypatch, capsys, action)
    assert status == EXIT_INTERNAL == 3
    assert out.err.startswith("impgen: internal error, please report: ")
    assert out.err.rstrip().endswith("(run with --debug for the traceback)")
    assert out.err.count("\n") == 1 and "Traceback" not in out.err, out.err


def test_messages_name_the_file_and_the_problem(monkeypatch, capsys):
    _, out = _run(monkeypatch, capsys, lambda: open("/nonexistent/impgen/arm.yaml"))
    assert out.err == "error: /nonexistent/impgen/arm.yaml: No such file or directory\n"
    _, out = _run(monkeypatch, capsys, lambda: _raise(MemoryError()))
    assert out.err == f"error: {PLANAR2}: out of memory\n"
    _, out = _run(monkeypatch, capsys, lambda: yaml.safe_load("a: \x00"))
    assert out.err.startswith(f"error: {PLANAR2}: YAML: unacceptable character")
    _, out = _run(monkeypatch, capsys, lambda: 1 / 0)
    assert "ZeroDivisionError: division by zero" in out.err
    _, out = _run(monkeypatch, capsys, lambda: _raise(ModuleNotFoundError(name="matplotlib.pyplot")))
    assert out.err == "error: plotting needs matplotlib: pip install 'impgen[plot]'\n"
    _, out = _run(monkeypatch, capsys, lambda: _raise(ModuleNotFoundError(name="scipy")))
    assert out.err.startswith("impgen: internal error")  # a module impgen itself needs


@pytest.mark.parametrize("where", ["before", "after"])
@pytest.mark.parametrize("action, code", [(lambda: 1 / 0, 3), (lambda: open("/nonexistent/x"), 2)],
                         ids=["internal", "input"])
def test_debug_shows_the_traceback(monkeypatch, capsys, where, action, code):
    flag = {where: ["--debug"]}
    status, out = _run(monkeypatch, capsys, action, **flag)
    assert status == code
    assert out.err.startswith("Traceback (most recent call last):")
    assert "in <lambda>" in out.err
    assert out.err.splitlines()[-1].startswith(("error: ", "impgen: internal error"))


def test_real_commands_keep_their_output(capsys):
    assert main(["check", PLANAR2]) == 0
    assert capsys.readouterr().out.startswith(f"{PLANAR2}: ok: arm 'planar2'")


# ---------------------------------------------------------------- output options

def _no_long_work(monkeypatch):
    """Make every long step fail loudly: an output check must come before all of them."""
    def forbidden(*args, **kwargs):
        raise AssertionError("long work started before the output path was checked")

    from impgen import pipeline
    monkeypatch.setattr(pipeline.arm_model, "build", forbidden)  # compile, check, analyze
    monkeypatch.setattr(simulate_cli, "simulate", forbidden)
    monkeypatch.setattr("impgen.cli.analyze.analyze", forbidden)
    monkeypatch.setattr("impgen.spec.importer.load_chain", forbidden)


def _outputs(tmp):
    """(id, argv) for every output-writing option of the CLI, each given a bad path."""
    afile = tmp / "afile"
    afile.write_text("mine\n")
    cases = []
    for bad_id, bad_dir, bad_file in [
            ("existing-file", afile, tmp),
            ("under-a-file", afile / "sub", afile / "x.out"),
            ("missing-folder", None, tmp / "nodir" / "x.out"),
            ("proc", Path("/proc/impgen-x"), Path("/proc/impgen-x.out"))]:
        if bad_dir is not None:
            cases.append((f"compile-o-{bad_id}", ["compile", PLANAR2, "-o", str(bad_dir)]))
        cases += [
            (f"simulate-csv-{bad_id}", ["simulate", PLANAR2, "--csv", str(bad_file)]),
            (f"simulate-plot-{bad_id}", ["simulate", PLANAR2, "--plot", str(bad_file)]),
            (f"analyze-plot-{bad_id}", ["analyze", PLANAR2, "--q", "0,1", "--plot", str(bad_file)]),
            (f"import-o-{bad_id}", ["import", "robot.urdf", "--base", "a", "--tip", "b", "-o",
                                    str(bad_file)]),
        ]
    return cases


def test_every_output_option_is_declared():
    """Every option naming an output file is typed OutputFile, so main checks it; the
    output folder of compile -o is checked once, by compile_spec (before its work)."""
    from impgen.paths import OutputFile

    parser = cli.get_argument_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    typed = {(name, a.dest) for name, p in sub.choices.items() for a in p._actions
             if a.type is OutputFile}
    assert typed == {("simulate", "plot"), ("simulate", "csv"), ("analyze", "plot"),
                     ("import", "out")}
    out = next(a for a in sub.choices["compile"]._actions if a.dest == "out")
    assert out.type is None


def test_bad_output_paths_refused_before_the_work(tmp_path, monkeypatch, capsys):
    _no_long_work(monkeypatch)
    cases = _outputs(tmp_path)
    assert len(cases) == 19
    for case, argv in cases:
        assert main(argv) == 2, case
        err = capsys.readouterr().err
        assert err.startswith("error: ") and err.count("\n") == 1, (case, err)
    assert (tmp_path / "afile").read_text() == "mine\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


def test_simulate_csv_into_missing_folder_fails_at_once(tmp_path, capsys):
    """Unpatched: refused before the compile and the run (which take seconds)."""
    import time

    start = time.monotonic()
    assert main(["simulate", PLANAR2, "--duration", "5", "--csv",
                 str(tmp_path / "nodir" / "run.csv")]) == 2
    assert time.monotonic() - start < 2.0
    assert "nodir does not exist" in capsys.readouterr().err


# ---------------------------------------------------------------- file names

def _impgen(*argv, cwd=ROOT):
    env = dict(os.environ, PYTHONIOENCODING="utf-8")  # strict: a surrogate would raise
    return subprocess.run([sys.executable, "-m", "impgen", *argv], cwd=cwd, env=env,
                          capture_output=True)


@pytest.mark.slow  # four interpreters
def test_non_utf8_file_names(tmp_path):
    spec = tmp_path / os.fsdecode(b"arm\xff.yaml")
    spec.write_bytes(Path(PLANAR2).read_bytes())
    raw = os.fsencode(spec)
    proc = _impgen("check", raw)
    assert proc.returncode == 0 and b"Traceback" not in proc.stderr, proc.stderr
    assert proc.stdout.startswith(os.fsencode(tmp_path) + b"/arm\\udcff.yaml: ok: arm")
    out = os.fsencode(tmp_path) + b"/gen\xfe"
    proc = _impgen("compile", raw, "-o", out)
    assert proc.returncode == 0 and b"Traceback" not in proc.stderr, proc.stderr
    assert sorted(os.listdir(out)) == [b"planar2.c", b"planar2.cmake", b"planar2.h",
                                       b"planar2.hpp", b"planar2.json", b"planar2.mk"]
    proc = _impgen("check", os.fsencode(tmp_path) + b"/missing\xfe.yaml")
    assert proc.returncode == 2 and proc.stderr.count(b"\n") == 1, proc.stderr
    assert proc.stderr.startswith(b"error: ") and b"missing\\udcfe.yaml" in proc.stderr
    proc = _impgen("simulate", raw, "--scenario", b"dance\xfe")  # argparse's own message
    assert proc.returncode == 2 and b"Traceback" not in proc.stderr, proc.stderr
    assert b"invalid choice: 'dance\\udcfe'" in proc.stderr


def test_cli_prints_any_text_in_an_ascii_terminal(tmp_path):
    env = dict(os.environ, PYTHONIOENCODING="ascii")
    proc = subprocess.run([sys.executable, "-m", "impgen", "check", str(tmp_path / "nope–1.yaml")],
                          cwd=ROOT, env=env, capture_output=True)
    assert proc.returncode == 2 and b"Traceback" not in proc.stderr, proc.stderr
    assert b"nope\\u20131.yaml" in proc.stderr


def test_spec_warning_is_one_line_with_file_and_line(monkeypatch, capsys):
    import warnings

    from impgen.errors import SpecWarning

    def warn():
        warnings.warn_explicit("joint 'j1': lower = upper = 0 read as no position limits",
                               SpecWarning, "robot.urdf", 99)
    status, out = _run(monkeypatch, capsys, warn)
    assert status == 0
    assert out.err == ("warning: robot.urdf:99: joint 'j1': lower = upper = 0 read as no "
                       "position limits\n")


@pytest.mark.slow  # compiles and simulates
@pytest.mark.cc
def test_a_list_may_start_negative(capsys):
    """``--q-init -0.3,1.2`` and ``--q -0.5,1`` without '=' (issue 15, item 6): argparse
    alone takes such a token for an option."""
    from impgen.__main__ import _glue_negative_values, main

    assert _glue_negative_values(["simulate", "a.yaml", "--q-init", "-0.3,1.2", "--rate",
                                  "-1", "--x", "-.5"]) == [
        "simulate", "a.yaml", "--q-init=-0.3,1.2", "--rate=-1", "--x=-.5"]
    assert _glue_negative_values(["--q=-1,2", "-h"]) == ["--q=-1,2", "-h"]
    spec = str(ROOT / "specs" / "planar2.yaml")
    assert main(["analyze", spec, "--q", "-0.5,1"]) == 0
    assert "q = (-0.5, 1)" in capsys.readouterr().out
    assert main(["simulate", spec, "--duration", "0.02", "--q-init", "-0.3,1.2"]) == 0
