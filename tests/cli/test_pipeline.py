"""The compile path does each thing once: a command reads its spec once (then passes the
Spec on), parses each impedance expression once (when the spec is read), and checks the
output folder once. Counted by wrapping the one function that does each."""

import pytest

import impgen
from impgen import paths, pipeline
from impgen.__main__ import main
from impgen.spec import Spec, expr
from impgen.spec import read as spec_read

from support.cases import ROOT

PLANAR2 = ROOT / "specs" / "planar2.yaml"
NONLINEAR = ROOT / "specs" / "planar2_nonlinear.yaml"  # K: a force of 2 expressions
EXPRESSIONS = 2


def _count(monkeypatch, module, name):
    """The list of the calls of ``module.name`` from now on (the call itself unchanged)."""
    calls, real = [], getattr(module, name)

    def counting(*args, **kwargs):
        calls.append(args)
        return real(*args, **kwargs)

    monkeypatch.setattr(module, name, counting)
    return calls


@pytest.fixture
def counts(monkeypatch):
    """(spec reads, expression parses, output folder checks) of what runs next."""
    return (_count(monkeypatch, spec_read, "loads"), _count(monkeypatch, expr, "parse"),
            _count(monkeypatch, paths, "check_output_dir"))


def test_compile_reads_parses_and_checks_the_output_once(tmp_path, counts, capsys):
    assert main(["compile", str(NONLINEAR), "-o", str(tmp_path / "gen")]) == 0
    reads, parses, out_checks = counts
    assert (len(reads), len(parses), len(out_checks)) == (1, EXPRESSIONS, 1)
    assert out_checks[0][0] == str(tmp_path / "gen")


def test_compile_to_the_default_folder_checks_it_once(tmp_path, counts, capsys):
    spec = tmp_path / "specs" / "arm.yaml"
    spec.parent.mkdir()
    spec.write_text(PLANAR2.read_text())
    assert main(["compile", str(spec)]) == 0
    reads, parses, out_checks = counts
    assert (len(reads), len(parses), len(out_checks)) == (1, 0, 1)
    assert out_checks[0][0] == tmp_path / "generated" / "planar2"


def test_check_reads_once(counts, capsys):
    assert main(["check", str(NONLINEAR)]) == 0
    reads, parses, out_checks = counts
    assert (len(reads), len(parses), len(out_checks)) == (1, EXPRESSIONS, 0)


def test_a_spec_read_is_not_read_again(tmp_path, monkeypatch):
    """compile_spec, check and validate take a Spec as it is; a path is read once."""
    spec = spec_read.load(NONLINEAR)
    reads, parses = _count(monkeypatch, spec_read, "loads"), _count(monkeypatch, expr, "parse")
    pipeline.check(spec)
    written = impgen.compile_spec(spec, tmp_path / "gen", precision="single")
    assert (len(reads), len(parses)) == (0, 0)
    assert sorted(p.name for p in written)[0] == "planar2_nonlinear.c"
    assert isinstance(pipeline.read(NONLINEAR), Spec) and len(reads) == 1


@pytest.mark.cc
@pytest.mark.slow  # compiles
def test_load_of_a_spec_reads_it_once(tmp_path, counts):
    ctl = impgen.load(str(NONLINEAR), out_dir=tmp_path / "gen")  # compiled: a fresh folder
    reads, parses, out_checks = counts
    assert (len(reads), len(parses), len(out_checks)) == (1, EXPRESSIONS, 1)
    assert ctl.name == "planar2_nonlinear"
    impgen.load(str(NONLINEAR), out_dir=tmp_path / "gen")  # the same compile: only read
    assert (len(reads), len(out_checks)) == (2, 1)
    impgen.load(tmp_path / "gen")  # a generated folder: no spec at all
    assert len(reads) == 2


@pytest.mark.cc
@pytest.mark.slow  # compiles
def test_simulate_reads_once(counts, capsys):
    assert main(["simulate", str(NONLINEAR), "--duration", "0.01"]) == 0
    reads, parses, _ = counts
    assert (len(reads), len(parses)) == (1, EXPRESSIONS)


@pytest.mark.cc
@pytest.mark.slow  # compiles
def test_precision_reads_once(counts, capsys):
    """Two builds (double and single) of the one Spec read."""
    assert main(["precision", str(PLANAR2), "--states", "10"]) == 0
    reads, _, _ = counts
    assert len(reads) == 1
