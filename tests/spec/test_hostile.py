"""Hostile specs and URDFs (issue 11, section 2): each class of bad input gets one
``file:line`` error, through ``pipeline.check`` and through ``impgen check`` (exit 2, one
line on stderr, no traceback); nothing hangs or grows memory faster than the input."""

import os
import re
import time
import warnings
from pathlib import Path

import pytest

from impgen import SpecError
from impgen.__main__ import main
from impgen.errors import SpecWarning
from impgen.pipeline import check
from impgen.spec.sources import MAX_FILE_BYTES, resolve
from impgen.spec.read import loads
from impgen.spec.urdf import load_chain

from support.cases import ROOT  # noqa: E402
from support.specs import ROBOT_URDF, edited  # noqa: E402
PLANAR2 = (ROOT / "specs" / "planar2.yaml").read_text()
ARM3 = (ROOT / "specs" / "arm3_planar.yaml").read_text()
URDF_GOOD = ROBOT_URDF
URDF_SPEC = ("name: bot\nurdf: robot.urdf\nbase: base\ntip: tip\ngravity: [0, 0, -9.81]\n"
             "task: position\nimpedance: {B: 10.0, K: 100.0}\n")


def _line(text, marker):
    return text[:text.index(marker)].count("\n") + 1


def _big_chain(n):
    joint = ("  - {type: revolute, axis: [0, 1, 0], origin: {xyz: [0.1, 0, 0]}, "
             "link: {mass: 1.0, com: [0.05, 0, 0], inertia: {ixx: 0.01, iyy: 0.01, izz: 0.01}}}\n")
    return ("name: snake\ngravity: [0, 0, -9.81]\njoints:\n" + joint * n
            + "task: position\nimpedance: {B: 10.0, K: 100.0}\n")


# (id, spec text (str, or bytes written as is), text marking the expected line, message regex)
def _cases():
    deep = PLANAR2 + "nested: " + "[" * 20000 + "\n"
    return [
        # YAML the reader or the composer refuses
        ("nul-byte", edited(PLANAR2, [("task: planar", "task: plan\x00ar")]), "task: plan",
         r"U\+0000 is not allowed"),
        ("control-char", edited(PLANAR2, [("name: planar2", "name: planar2\x07")]), "name: planar2",
         r"U\+0007 is not allowed"),
        ("deep-nesting", deep, "nested:", r"nested too deeply"),
        ("huge-integer", edited(PLANAR2, [("mass: 2.0", "mass: 1" + "0" * 400)]), "mass: 1000",
         r"integer too large for a double"),
        ("not-utf8", edited(PLANAR2, [("task: planar", "task: planar  # caf@")]).encode().replace(b"@", b"\xe9"),
         "task: planar", r"not UTF-8 text: byte 0xe9"),
        # values that would overflow later: refused at the field
        ("B-huge", edited(PLANAR2, [("B: 20.0", "B: 1.0e+308")]), "B: 1.0e", r"at most 1e\+09"),
        ("K-huge", edited(PLANAR2, [("K: 400.0", "K: 1.0e+308")]), "K: 1.0e", r"at most 1e\+09"),
        ("K-full-huge", edited(PLANAR2, [("K: 400.0", "K: [[1.0e+308, 1.0e+308], [1.0e+308, 1.0e+308]]")]),
         "K: [[", r"\[impedance.K\[0\]\[0\]\] magnitude must be at most"),
        ("null-space-K-huge", edited(ARM3, [("  K: 20.0", "  K: [[1.0e+308, 0, 0], [0, 1.0e+308, 0], [0, 0, -1.0e+308]]")]),
         "  K: [[", r"at most 1e\+09"),
        ("gravity-huge", edited(PLANAR2, [("gravity: [0.0, -9.81, 0.0]", "gravity: [0.0, -1.0e+308, 0.0]")]),
         "gravity:", r"\[gravity\[1\]\] magnitude must be at most 1000"),
        ("friction-huge", edited(PLANAR2, [("friction: {viscous: 0.1}\n    link:\n      mass: 2.0",
                                            "friction: {viscous: 1.0e+308}\n    link:\n      mass: 2.0")]),
         "viscous: 1.0e", r"at most 1e\+09"),
        ("tool-huge", edited(PLANAR2, [("tool: {xyz: [0.4, 0.0, 0.0]}", "tool: {xyz: [1.0e+308, 0.0, 0.0]}")]),
         "tool:", r"\[tool.xyz\[0\]\] magnitude must be at most 1000"),
        ("tool-subnormal", edited(PLANAR2, [("tool: {xyz: [0.4, 0.0, 0.0]}", "tool: {xyz: [0.4, 4.9e-324, 0.0]}")]),
         "tool:", r"subnormal.*write 0"),
        ("q-rest-huge", edited(ARM3, [("q_rest: [0.0, 1.2, 0.8]", "q_rest: [0.0, 1.0e+308, 0.8]")]),
         "q_rest:", r"\[null_space.q_rest\[1\]\] magnitude"),
        ("mass-huge", edited(PLANAR2, [("mass: 2.0", "mass: 1.0e+308")]), "mass: 1.0e", r"at most 1e\+06"),
        ("yaml11-float", edited(PLANAR2, [("mass: 2.0", "mass: 4e2")]), "mass: 4e2",
         r"got string '4e2': YAML 1.1 reads it as text.*write 4\.0e\+2"),
        # within every field's range, but the impedance law overflows at a nominal state
        ("nominal-overflow", edited(edited(PLANAR2, [("M: 1.5", "M: 1.0e-305")]), [("K: 400.0", "K: 1.0e+9")]),
         "impedance:", r"law 'impedance' would be NaN or infinite .*nominal state q = \[0\.5, 0\.5\]"),
        # names
        ("name-newline-escape", edited(PLANAR2, [("name: planar2", 'name: "planar2\\n"')]), "name:",
         r"not a valid C identifier"),
        ("name-newline-block", edited(PLANAR2, [("name: planar2", "name: |\n  planar2")]), "name:",
         r"not a valid C identifier"),
        ("name-leading-underscore", edited(PLANAR2, [("name: planar2", "name: _planar2")]), "name:",
         r"not a valid C identifier.*CasADi"),
        ("name-double-underscore", edited(PLANAR2, [("name: planar2", "name: pl__anar2")]), "name:",
         r"not a valid C identifier"),
        ("name-trailing-underscore", edited(PLANAR2, [("name: planar2", "name: planar2_")]), "name:",
         r"not a valid C identifier"),
        ("joint-name-newline", edited(PLANAR2, [("name: elbow", 'name: "elbow\\n"')]), 'name: "elbow',
         r"not a valid C identifier"),
        # minor
        ("description-not-string", edited(PLANAR2, [("name: planar2", "name: planar2\ndescription: [a]")]),
         "description:", r"expected a string, got a list"),
        ("too-many-joints", _big_chain(33), "joints:", r"33 joints: impgen supports at most 32"),
    ]


CASES = _cases()


@pytest.mark.parametrize("case", [  # 20000 nested brackets take the YAML reader seconds
    pytest.param(c, id=c[0], marks=pytest.mark.slow if c[0] == "deep-nesting" else ())
    for c in CASES])
def test_hostile_spec_check_and_cli(case, tmp_path, capsys):
    _, text, marker, message = case
    path = tmp_path / "arm.yaml"
    (path.write_bytes if isinstance(text, bytes) else path.write_text)(text)
    shown = text.decode("utf-8", "replace") if isinstance(text, bytes) else text
    with pytest.raises(SpecError) as info:
        check(path)
    err = info.value
    assert re.search(message, str(err)), str(err)
    assert err.file == str(path) and err.line == _line(shown, marker), str(err)
    assert main(["check", str(path)]) == 2
    out = capsys.readouterr().err
    assert out == f"error: {err}\n" and out.count("\n") == 1 and "Traceback" not in out


def test_urdf_location_printed_once(tmp_path):
    path = tmp_path / "arm.yaml"
    path.write_text(URDF_SPEC.replace("urdf: robot.urdf", "urdf: 5"))
    with pytest.raises(SpecError) as info:
        check(path)
    assert str(info.value) == f"{path}:2: [urdf] expected a string, got int 5"


def _fifo(folder):
    fifo = folder / "fifo"
    os.mkfifo(fifo)
    return fifo


def _big(folder):
    big = folder / "big"
    with open(big, "wb") as f:
        f.truncate(MAX_FILE_BYTES + 1)
    return big


# (id, makes the file from a folder, message regex)
FILES = [
    ("dev-zero", lambda folder: Path("/dev/zero"), r"a device, not a regular file"),
    ("fifo", _fifo, r"a FIFO, not a regular file"),
    ("directory", lambda folder: folder, r"a directory, not a regular file"),
    ("too-big", _big, r"more than the limit of 16 MiB"),
]


@pytest.mark.parametrize("case", FILES, ids=[c[0] for c in FILES])
def test_urdf_and_spec_only_regular_files(case, tmp_path, capsys):
    """Neither the spec nor its URDF may be a device, FIFO, directory or > 16 MiB; never
    blocking (a FIFO without a writer would block a plain open)."""
    _, make, message = case
    target = make(tmp_path)
    spec = tmp_path / "arm.yaml"
    spec.write_text(URDF_SPEC.replace("urdf: robot.urdf", f"urdf: {target}"))
    start = time.monotonic()
    with pytest.raises(SpecError) as info:
        check(spec)
    assert re.search(r"cannot read URDF .*" + message, info.value.message), str(info.value)
    assert info.value.line == 2 and info.value.key == "urdf"
    with pytest.raises(SpecError) as info:
        check(target)
    assert re.search(r"cannot read spec: .*" + message, info.value.message), str(info.value)
    assert main(["check", str(target)]) == 2
    out = capsys.readouterr().err
    assert out.count("\n") == 1 and "Traceback" not in out
    assert time.monotonic() - start < 10


def test_urdf_deep_nesting_refused_fast(tmp_path):
    """100k nested elements: refused at the first element past the depth bound, quickly
    (the element paths are made on demand, not copied into every element)."""
    depth = 100_000
    data = ('<?xml version="1.0"?>\n<robot name="r">\n' + "<a>\n" * depth + "</a>\n" * depth
            + "</robot>\n")
    (tmp_path / "robot.urdf").write_text(data)
    start = time.monotonic()
    with pytest.raises(SpecError) as info:
        load_chain(tmp_path / "robot.urdf", "base", "tip")
    # <robot> is on line 2 at depth 1: the 32nd <a> (line 34) is the 33rd level
    assert "nested 33 elements deep" in info.value.message and info.value.line == 34
    assert time.monotonic() - start < 5


# (id, old URDF text, new text, message regex, marker of the line)
BAD_URDF = [
    ("mass-huge", '<mass value="0.5"/>', '<mass value="1e308"/>', r"magnitude must be at most 1e\+06",
     'value="1e308"'),
    ("origin-huge", '<origin xyz="0.3 0 0"', '<origin xyz="3e200 0 0"', r"at most 1000",
     'xyz="3e200'),
    ("subnormal", '<mass value="0.5"/>', '<mass value="1e-320"/>', r"subnormal", 'value="1e-320"'),
]


@pytest.mark.parametrize("case", BAD_URDF, ids=[c[0] for c in BAD_URDF])
def test_urdf_numbers_in_range(case, tmp_path):
    _, old, new, message, marker = case
    text = edited(URDF_GOOD, [(old, new)])
    (tmp_path / "robot.urdf").write_text(text)
    spec = tmp_path / "arm.yaml"
    spec.write_text(URDF_SPEC)
    with pytest.raises(SpecError) as info:
        check(spec)
    assert re.search(message, info.value.message), str(info.value)
    assert info.value.file == str(tmp_path / "robot.urdf")
    assert info.value.line == _line(text, marker)


def test_pkg_path_cannot_leave_its_distribution():
    with pytest.raises(ValueError, match="leaves the folder of distribution"):
        resolve("pkg://example-robot-data/../../../../../../etc/passwd", ".")
    with pytest.raises(SpecError, match="leaves the folder"):
        loads(URDF_SPEC.replace("robot.urdf", "pkg://example-robot-data/robots/../../../../x"),
              "arm.yaml")


def test_urdf_names_never_break_out_of_comments(tmp_path, capsys):
    """URDF link and robot names reach the imported YAML only escaped or as identifiers."""
    text = URDF_GOOD.replace('name="test-bot"', 'name="bot&#10;task: pose */"').replace(
        '"l1"', '"l1&#10;name: evil"')
    (tmp_path / "robot.urdf").write_text(text)
    out = tmp_path / "x.yaml"
    assert main(["import", str(tmp_path / "robot.urdf"), "--base", "base", "--tip", "tip",
                 "-o", str(out)]) == 0
    written = out.read_text()
    assert "\nname: evil" not in written and "\ntask: pose */" not in written
    spec = loads(written, str(out))
    assert spec.name == "bot_task_pose" and spec.task == "pose"


LIMITS_EQUAL = '<limit lower="0" upper="0" effort="10" velocity="2"/>\n    <dynamics'


def test_equal_limits_are_no_limits_with_a_warning(tmp_path):
    text = edited(URDF_GOOD, [('<limit lower="-1" upper="1" effort="10" velocity="2"/>\n    <dynamics',
                 LIMITS_EQUAL)])
    path = tmp_path / "robot.urdf"
    path.write_text(text)
    with pytest.warns(SpecWarning, match=r"joint 'j2': lower = upper = 0 read as no position "
                                         r"limits") as record:
        _, ch = load_chain(path, "base", "tip")
    assert record[0].filename == str(path) and record[0].lineno == _line(text, LIMITS_EQUAL)
    assert ch.joints[1].limits.lower is None and ch.joints[1].limits.upper is None
    assert ch.joints[1].limits.effort == 10.0 and ch.joints[0].limits.lower == -1.0


PENDULUM = ("robots/double_pendulum_description/urdf/double_pendulum.urdf",
            "robots/double_pendulum_description/urdf/double_pendulum_simple.urdf")


@pytest.mark.parametrize("urdf", PENDULUM, ids=["double_pendulum", "double_pendulum_simple"])
def test_example_robot_data_double_pendulum(urdf, tmp_path):
    """example-robot-data's SolidWorks-exported pendulums write lower = upper = 0."""
    pkg = f"pkg://example-robot-data/{urdf}"
    try:
        resolve(pkg, ".")
    except ValueError:
        pytest.skip("example-robot-data is not installed")
    spec = tmp_path / "pendulum.yaml"
    spec.write_text(f"name: pendulum\nurdf: {pkg}\nbase: base_link\ntip: link2\n"
                    "gravity: [0, 0, -9.81]\ntask: position\nimpedance: {B: 1.0, K: 10.0}\n")
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        loaded, model = check(spec)
    texts = [str(w.message) for w in record if w.category is SpecWarning]
    assert texts == [f"joint '{j}': lower = upper = 0 read as no position limits"
                     for j in ("joint1", "joint2")]
    assert model.n == 2 and all(j.limits.lower is None for j in loaded.joints)
