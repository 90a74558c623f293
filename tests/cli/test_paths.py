"""Output paths: refused before the work starts, written all or nothing, never half-written."""

import os
from pathlib import Path

import pytest

from impgen import ImpgenError, codegen, pipeline
from impgen.paths import check_output_dir, check_output_file, replace_files

from support.cases import ROOT  # noqa: E402
PLANAR2 = ROOT / "specs" / "planar2.yaml"


def _listing(folder):
    return sorted(str(p.relative_to(folder)) for p in Path(folder).rglob("*"))


def _contents(folder):
    return {p.name: p.read_bytes() for p in sorted(Path(folder).iterdir()) if p.is_file()}


@pytest.fixture
def afile(tmp_path):
    path = tmp_path / "afile"
    path.write_text("the user's file\n")
    return path


# (id, path builder, message fragment): each refused as an output folder
BAD_DIRS = [
    ("existing-file", lambda t, f: f, "exists and is not a folder"),
    ("under-a-file", lambda t, f: f / "sub", "is a file, not a folder"),
    ("deep-under-a-file", lambda t, f: f / "a" / "b", "is a file, not a folder"),
    ("proc", lambda t, f: Path("/proc/impgen-x"), "cannot write in /proc"),
]

# (id, path builder, message fragment): each refused as an output file
BAD_FILES = [
    ("a-folder", lambda t, f: t, "is a folder, not a file"),
    ("missing-folder", lambda t, f: t / "nodir" / "x.png", "the folder"),
    ("under-a-file", lambda t, f: f / "x.csv", "is not a folder"),
    ("proc", lambda t, f: Path("/proc/impgen-x.png"), "cannot write in /proc"),
    ("proc-existing", lambda t, f: Path("/proc/version"), "cannot write"),
]


@pytest.mark.parametrize("make, fragment", [c[1:] for c in BAD_DIRS], ids=[c[0] for c in BAD_DIRS])
def test_bad_output_dir_refused_and_nothing_created(tmp_path, afile, make, fragment):
    before = _listing(tmp_path)
    with pytest.raises(ImpgenError, match=fragment):
        check_output_dir(make(tmp_path, afile))
    assert _listing(tmp_path) == before
    assert afile.read_text() == "the user's file\n"


@pytest.mark.parametrize("make, fragment", [c[1:] for c in BAD_FILES], ids=[c[0] for c in BAD_FILES])
def test_bad_output_file_refused_and_nothing_created(tmp_path, afile, make, fragment):
    before = _listing(tmp_path)
    with pytest.raises(ImpgenError, match=fragment):
        check_output_file(make(tmp_path, afile))
    assert _listing(tmp_path) == before


def test_good_outputs_accepted_and_nothing_created(tmp_path, afile):
    check_output_dir(tmp_path / "new" / "deeper")
    check_output_dir(tmp_path)
    check_output_file(tmp_path / "x.png")
    stat = afile.stat()
    check_output_file(afile)  # an existing file is overwritten: allowed, and not touched now
    assert afile.stat().st_mtime_ns == stat.st_mtime_ns
    assert _listing(tmp_path) == ["afile"]


def test_replace_files_is_all_or_nothing(tmp_path):
    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    a.write_text("old a\n")
    b.write_text("old b\n")
    with pytest.raises(OSError):  # the second target's folder is missing: nothing renamed
        replace_files({a: "new a\n", tmp_path / "missing" / "c.txt": "c\n"})
    assert a.read_text() == "old a\n" and _listing(tmp_path) == ["a.txt", "b.txt"]
    assert replace_files({a: "new a\n", b: "new b\n"}) == [a, b]
    assert (a.read_text(), b.read_text()) == ("new a\n", "new b\n")
    assert _listing(tmp_path) == ["a.txt", "b.txt"]


def test_write_fails_midway_leaves_earlier_output(tmp_path, monkeypatch):
    out = tmp_path / "gen"
    codegen.write({"x.c": "int x;\n", "x.h": "old\n"}, out)
    before = _contents(out)
    real_fdopen = os.fdopen

    def failing_fdopen(fd, *args, **kwargs):  # the disk fills up at the second file
        if failing_fdopen.calls:
            os.close(fd)
            raise OSError(28, "No space left on device")
        failing_fdopen.calls += 1
        return real_fdopen(fd, *args, **kwargs)

    failing_fdopen.calls = 0
    monkeypatch.setattr(os, "fdopen", failing_fdopen)
    with pytest.raises(OSError, match="No space"):
        codegen.write({"x.c": "int y;\n", "x.h": "new\n"}, out)
    assert _contents(out) == before and _listing(out) == ["x.c", "x.h"]


def test_write_creates_folders_only_on_success(tmp_path, monkeypatch):
    monkeypatch.setattr(os, "fdopen", lambda fd, *a, **k: (os.close(fd), 1 / 0))
    with pytest.raises(ZeroDivisionError):
        codegen.write({"x.c": "int x;\n"}, tmp_path / "a" / "b" / "gen")
    assert _listing(tmp_path) == []


def test_write_keeps_other_files_of_the_folder(tmp_path):
    out = tmp_path / "gen"
    (out / ".build").mkdir(parents=True)
    (out / ".build" / "lib.so").write_bytes(b"\x7fELF")
    (out / "notes.txt").write_text("mine\n")
    codegen.write({"x.c": "int x;\n"}, out)
    assert _listing(out) == [".build", ".build/lib.so", "notes.txt", "x.c"]
    assert (out / "notes.txt").read_text() == "mine\n"


@pytest.mark.slow  # compiles twice
def test_failed_compile_keeps_earlier_output_and_leaves_no_folder(tmp_path, monkeypatch):
    out = tmp_path / "gen"
    written = pipeline.compile_spec(PLANAR2, out)
    assert sorted(p.name for p in written) == [
        "planar2.c", "planar2.cmake", "planar2.h", "planar2.hpp", "planar2.json", "planar2.mk"]
    before = _contents(out)

    def late_failure(*args, **kwargs):
        raise RuntimeError("rendering failed late")

    monkeypatch.setattr(codegen, "render", late_failure)
    with pytest.raises(RuntimeError, match="late"):
        pipeline.compile_spec(PLANAR2, out)
    assert _contents(out) == before and _listing(out) == sorted(before)
    fresh = tmp_path / "fresh" / "gen"
    with pytest.raises(RuntimeError, match="late"):
        pipeline.compile_spec(PLANAR2, fresh)
    assert not (tmp_path / "fresh").exists()


def test_compile_refuses_bad_out_dir_before_the_model_is_built(tmp_path, afile, monkeypatch):
    def no_work(*args, **kwargs):
        raise AssertionError("the model was built before the output folder was checked")

    monkeypatch.setattr(pipeline.arm_model, "build", no_work)
    with pytest.raises(ImpgenError, match="exists and is not a folder"):
        pipeline.compile_spec(PLANAR2, afile)
