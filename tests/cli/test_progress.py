"""Progress lines (impgen.progress): phases with their times and an ETA on a terminal;
nothing when the stream is not a terminal, nothing with --quiet, nothing outside
``shown`` (a library call)."""

import io
import sys

import pytest

from impgen import progress
from impgen.__main__ import main

from support.cases import ROOT  # noqa: E402

PLANAR2 = str(ROOT / "specs" / "planar2.yaml")


class Terminal(io.StringIO):
    """A stream that says it is a terminal."""

    def isatty(self):
        return True


class Clock:
    """A clock that moves only when told to (s)."""

    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


def _lines(text):
    """What a terminal shows: each line as its last rewrite after a carriage return."""
    return [line.split("\r")[-1].replace("\x1b[K", "") for line in text.split("\n")]


def test_phases_with_times_nesting_and_eta():
    out, clock = Terminal(), Clock()
    with progress.shown(out, clock=clock) as on:
        assert on
        with progress.phase("outer"):
            clock.now += 0.25
            with progress.phase("work", 8, "items") as step:
                for done in range(1, 9):
                    clock.now += 0.2
                    step.update(done)
                    if done == 4:  # 0.8 s in, half done: 0.8 s to go
                        assert _lines(out.getvalue())[-1] == (
                            "  work: 50% (4/8 items), 0.80 s, ETA 0.80 s")
            progress.note("a note")
        with progress.phase("fraction", 1.0) as step:
            clock.now += 1.0
            step.update(0.25)
            assert _lines(out.getvalue())[-1] == "fraction: 25%, 1.00 s, ETA 3.00 s"
            clock.now += 20.0
    assert _lines(out.getvalue()) == ["outer ...", "  work: 1.60 s", "  a note",
                                      "outer: 1.85 s", "fraction: 21.0 s", ""]


def test_redraws_are_throttled_and_no_eta_too_early():
    out, clock = Terminal(), Clock()
    with progress.shown(out, clock=clock), progress.phase("p", 100, "x") as step:
        for done in range(50):
            clock.now += 0.001  # 1 ms apart, 50 ms in all: within REDRAW (0.1 s), none shown
            step.update(done)
        clock.now += 0.15
        step.update(50)
        assert _lines(out.getvalue())[-1] == "p: 50% (50/100 x), 0.20 s"  # < 0.5 s: no ETA
    assert out.getvalue().count("\r") == 3  # start, the one redraw, the end


def test_an_exception_ends_the_line():
    out, clock = Terminal(), Clock()
    with pytest.raises(KeyboardInterrupt), progress.shown(out, clock=clock):
        with progress.phase("long"):
            clock.now += 61.0
            raise KeyboardInterrupt
    assert _lines(out.getvalue()) == ["long: stopped after 1 min 01 s", ""]


@pytest.mark.parametrize("stream, quiet", [(io.StringIO(), False), (Terminal(), True)])
def test_nothing_off_a_terminal_or_quiet(stream, quiet):
    with progress.shown(stream, quiet=quiet) as on:
        assert not on
        with progress.phase("p", 2, "x") as step:
            step.update(1)
        progress.note("n")
    assert stream.getvalue() == ""


def test_nothing_outside_shown(capsys):
    with progress.phase("p", 2, "x") as step:
        step.update(1)
    assert capsys.readouterr() == ("", "")


def _compile(monkeypatch, tmp_path, stream, *flags):
    monkeypatch.setattr(sys, "stderr", stream)
    status = main(["compile", PLANAR2, "-o", str(tmp_path / "out"), *flags])
    monkeypatch.undo()
    return status, stream.getvalue()


def test_compile_shows_its_phases_on_a_terminal(monkeypatch, tmp_path):
    status, err = _compile(monkeypatch, tmp_path, Terminal())
    assert status == 0
    shown = [line for line in _lines(err) if line]
    # the compile's line, closed when its first phase starts; its phases, each ended
    # with its time, a phase with phases inside opened with "..." and closed with its time
    # (generating the C names the constants' sources, from a second build of the laws:
    # codegen.provenance); the compile's time
    assert shown[0] == f"compile {PLANAR2} ..."
    expected = [("  read the spec, build the model", ": "), ("  build the laws", ": "),
                ("  check the nominal states", ": "), ("  generate the C", " ..."),
                ("    trace the constants to the spec", " ..."), ("      build the laws", ": "),
                ("    trace the constants to the spec", ": "), ("  generate the C", ": ")]
    assert len(shown) == len(expected) + 2, shown
    for (name, end), line in zip(expected, shown[1:]):
        assert line.startswith(name + end), line
        assert line.endswith(" s" if end == ": " else " ..."), line
    assert shown[-1].startswith(f"compile {PLANAR2}: ") and shown[-1].endswith(" s")


@pytest.mark.parametrize("where", ["before", pytest.param("after", marks=pytest.mark.slow)])
def test_quiet_and_pipes_show_no_progress(monkeypatch, tmp_path, where):
    status, err = _compile(monkeypatch, tmp_path, io.StringIO())
    assert status == 0 and err == ""
    monkeypatch.setattr(sys, "stderr", Terminal())
    argv = ["compile", PLANAR2, "-o", str(tmp_path / "q")]
    argv = ["--quiet", *argv] if where == "before" else [*argv, "--quiet"]
    assert main(argv) == 0 and sys.stderr.getvalue() == ""


@pytest.mark.cc
@pytest.mark.slow  # compiles and simulates
def test_simulate_shows_the_closed_loop_and_its_eta(monkeypatch, capsys):
    monkeypatch.setattr(progress, "_ETA_AFTER", 0.0)  # an ETA at the first redraw
    monkeypatch.setattr(progress, "REDRAW", 0.0)
    terminal = Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    assert main(["simulate", PLANAR2, "--duration", "0.5"]) == 0
    monkeypatch.undo()
    err = terminal.getvalue()
    assert "simulate: impgen plant" in err and "estimated" in err  # the note
    assert "closed loop, 500 periods: " in err and ", ETA " in err
    assert "target model: " in err
    assert "planar2: law impedance" in capsys.readouterr().out


def test_echo_gives_a_result_its_own_line(capsys):
    out, clock = Terminal(), Clock()
    with progress.shown(out, clock=clock), progress.phase("p"):
        progress.echo("a row")
        clock.now += 1.0
    assert capsys.readouterr().out == "a row\n"
    assert _lines(out.getvalue()) == ["p ...", "p: 1.00 s", ""]
