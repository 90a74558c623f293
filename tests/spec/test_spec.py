"""Spec validation: every bad spec gets its own message, with the file and line."""

import re

import pytest

from impgen import SpecError
from impgen.__main__ import main
from impgen.pipeline import check
from impgen.spec.read import loads

from support.cases import ROOT  # noqa: E402
from support.specs import edited  # noqa: E402
GOOD = (ROOT / "specs" / "planar2.yaml").read_text()

# (id, old text, new text, message regex, text that marks the expected line)
BAD = [
    ("unknown-top-key", "gravity: [0.0", "gravty: [0.0", r"unknown key 'gravty' \(did you mean 'gravity'", "gravty:"),
    ("name-not-identifier", "name: planar2", "name: 2arm", r"not a valid C identifier", "name: 2arm"),
    ("name-injection", "name: planar2", 'name: "x; system(1)"', r"not a valid C identifier", "name: \"x"),
    ("name-keyword", "name: planar2", "name: double", r"not a valid C identifier", "name: double"),
    ("name-cxx-keyword", "name: planar2", "name: class", r"not a C, C\+\+ or Python keyword", "name: class"),
    ("negative-mass", "mass: 2.0", "mass: -2.0", r"must be >= 0", "mass: -2.0"),
    ("mass-string", "mass: 2.0", "mass: heavy", r"expected a number, got str 'heavy'", "mass: heavy"),
    ("inertia-not-psd", "izz: 0.041666666666666664}", "izz: -0.04}", r"positive semidefinite", "izz: -0.04}"),
    ("inertia-triangle", "inertia: {ixx: 0.0, iyy: 0.016, izz: 0.016}", "inertia: {ixx: 0.001, iyy: 0.002, izz: 0.05}", r"triangle inequality", "izz: 0.05"),
    ("inertia-asymmetric", "inertia: {ixx: 0.0, iyy: 0.016, izz: 0.016}", "inertia: [[0.01, 0.002, 0], [0, 0.016, 0], [0, 0, 0.016]]", r"must be symmetric", "[[0.01"),
    ("inertia-unknown-key", "inertia: {ixx: 0.0, iyy: 0.016, izz: 0.016}", "inertia: {ixx: 0.0, iyy: 0.016, izz: 0.016, ixq: 0}", r"unknown key 'ixq'", "ixq"),
    ("link-typo", "    link:\n      mass: 1.2", "    link:\n      mas: 1.2", r"unknown key 'mas'", "mas: 1.2"),
    ("K-not-pd", "K: 400.0", "K: -400.0", r"must be positive definite", "K: -400.0"),
    ("B-negative", "B: 20.0", "B: [20.0, -1.0]", r"must be positive semidefinite", "B: [20.0"),
    ("M-wrong-size", "M: 1.5", "M: [1.5, 1.5, 1.5]", r"expected a list of 2 numbers", "M: [1.5"),
    ("M-asymmetric", "M: 1.5", "M: [[1.5, 0.1], [0.0, 1.5]]", r"must be symmetric", "M: [[1.5"),
    ("M-missing-for-impedance", "impedance:\n  M: 1.5     # kg\n", "laws: [impedance]\nimpedance:\n", r"missing key 'M'", "impedance:"),
    ("rigid-body-form-planar", "M: 1.5", "M: {m: 1.5, I: 0.1}", r"rigid-body form", "M: {m"),
    ("runtime-unknown", "K: 400.0   # N/m", "K: 400.0\n  runtime: [X]", r"must be one of M, B, K", "runtime:"),
    ("task-typo", "task: planar", "task: planer", r"must be one of planar, planar_pose, position, pose; got 'planer'", "task: planer"),
    ("joint-type", "type: revolute\n    origin: {xyz: [0.5", "type: spherical\n    origin: {xyz: [0.5", r"must be one of revolute, prismatic", "type: spherical"),
    ("dh-and-origin", "    origin: {xyz: [0.5, 0.0, 0.0]}", "    origin: {xyz: [0.5, 0.0, 0.0]}\n    dh: {convention: classic, a: 0.5}", r"either 'dh' or 'origin'", "origin: {xyz: [0.5"),
    ("dh-convention", "    origin: {xyz: [0.5, 0.0, 0.0]}\n    axis: [0, 0, 1]", "    dh: {convention: craig, a: 0.5}", r"must be one of classic, modified", "dh:"),
    ("axis-zero", "origin: {xyz: [0.5, 0.0, 0.0]}\n    axis: [0, 0, 1]", "origin: {xyz: [0.5, 0.0, 0.0]}\n    axis: [0, 0, 0]", r"non-zero", "axis: [0, 0, 0]"),
    ("gravity-short", "gravity: [0.0, -9.81, 0.0]", "gravity: [0.0, -9.81]", r"expected a list of 3 numbers", "gravity:"),
    ("gravity-nan", "gravity: [0.0, -9.81, 0.0]", "gravity: [0.0, .nan, 0.0]", r"finite", "gravity:"),
    ("limits-order", "    friction: {viscous: 0.1}\n    link:\n      mass: 1.2", "    limits: {lower: 1.0, upper: -1.0}\n    friction: {viscous: 0.1}\n    link:\n      mass: 1.2", r"upper limit must be greater", "limits:"),
    ("friction-negative", "friction: {viscous: 0.1}\n    link:\n      mass: 1.2", "friction: {viscous: -0.1}\n    link:\n      mass: 1.2", r"must be >= 0", "viscous: -0.1"),
    ("eps-zero", "friction: {viscous: 0.1}\n    link:\n      mass: 1.2", "friction: {viscous: 0.1, coulomb: 1.0, eps: 0}\n    link:\n      mass: 1.2", r"must be > 0", "eps: 0"),
    ("law-unknown", "gravity_compensation: true", "laws: [stiffnes]", r"must be one of stiffness", "laws:"),
    ("impedance-underactuated", "task: planar", "task: pose\nlaws: [impedance]", r"needs at least as many joints", "laws:"),
    ("null-space-not-redundant", "gravity_compensation: true", "null_space: {K: 1.0, B: 1.0, q_rest: [0, 0]}", r"needs a redundant arm", "null_space:"),
    ("duplicate-key", "task: planar", "task: planar\ntask: position", r"duplicate key 'task'", "task: position"),
    ("yaml-syntax", "task: planar", "task: [planar", r"invalid YAML", None),
    ("not-a-mapping", None, "- just\n- a list\n", r"expected a mapping", None),
    ("joints-empty", None, "name: a\ngravity: [0, 0, 0]\njoints: []\ntask: planar\nimpedance: {B: 1, K: 1}\n", r"non-empty list of joints", "joints:"),
    ("joint-name-twice", "name: elbow", "name: shoulder", r"used twice", "name: shoulder\n    type: revolute\n    origin: {xyz: [0.5"),
    ("tag-refused", "mass: 2.0", "mass: !!python/object:os.system 2.0", r"invalid YAML", None),
    ("functions-unknown", "task: planar", "task: planar\nfunctions:\n  - gravity\n  - jacobian_dot",
     r"must be one of mobility, forward_dynamics, endpoint, mass_matrix, bias, gravity, jacobian, "
     r"jacobian_dot_qd, momentum_terms; got 'jacobian_dot'", "  - jacobian_dot"),
    ("functions-law", "task: planar", "task: planar\nfunctions: [bias, impedance]",
     r"'impedance' is a law: list it under 'laws'", "functions:"),
    ("functions-repeat", "task: planar", "task: planar\nfunctions:\n  - bias\n  - gravity\n  - bias ",
     r"'bias' is listed twice", "  - bias \n"),
    ("functions-not-list", "task: planar", "task: planar\nfunctions: gravity",
     r"expected a list among mobility, .*\(\[\] for the laws alone\)", "functions:"),
    ("functions-number", "task: planar", "task: planar\nfunctions: [gravity, 3]",
     r"expected a string, got int 3", "functions:"),
]

# Errors found only once the model exists (impgen check runs them).
BAD_MODEL = [
    ("massless-distal", "      mass: 1.2\n      com: [0.2, 0.0, 0.0]\n      inertia: {ixx: 0.0, iyy: 0.016, izz: 0.016}  # 1.2·0.4²/12",
     "      mass: 0.0", r"I\(q\) is singular.*'elbow'", "name: elbow"),
    ("planar-task-spatial-arm", "origin: {xyz: [0.5, 0.0, 0.0]}\n    axis: [0, 0, 1]", "origin: {xyz: [0.5, 0.0, 0.0]}\n    axis: [0, 1, 0]",
     r"needs a planar arm.*'elbow'", "task: planar"),
]


def _line_of(text, marker):
    index = text.index(marker)
    return text.count("\n", 0, index) + 1


@pytest.mark.parametrize("case", BAD, ids=[c[0] for c in BAD])
def test_bad_spec_message_and_line(case):
    _, old, new, message, marker = case
    text = edited(GOOD, [(old, new)])
    with pytest.raises(SpecError) as info:
        loads(text, "arm.yaml")
    err = info.value
    assert re.search(message, err.message), err.message
    assert err.file == "arm.yaml"
    if marker is not None:
        assert err.line == _line_of(text, marker), (err.line, str(err))
    else:
        assert err.line is not None
    assert str(err).startswith(f"arm.yaml:{err.line}:")


@pytest.mark.parametrize("case", BAD_MODEL, ids=[c[0] for c in BAD_MODEL])
def test_bad_model_message_and_line(case, tmp_path):
    _, old, new, message, marker = case
    text = edited(GOOD, [(old, new)])
    path = tmp_path / "arm.yaml"
    path.write_text(text)
    loads(text, "arm.yaml")  # passes the schema
    with pytest.raises(SpecError) as info:
        check(path)
    assert re.search(message, info.value.message), info.value.message
    assert info.value.line == _line_of(text, marker)


def test_cli_check_reports_error_without_traceback(tmp_path, capsys):
    path = tmp_path / "arm.yaml"
    path.write_text(edited(GOOD, [("mass: 2.0", "mass: -2.0")]))
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {path}:{_line_of(path.read_text(), 'mass: -2.0')}:")
    assert "Traceback" not in err and "joints[0].link.mass" in err


def test_cli_check_missing_file(tmp_path, capsys):
    assert main(["check", str(tmp_path / "nope.yaml")]) == 2
    assert "cannot read spec" in capsys.readouterr().err


@pytest.mark.slow
def test_good_specs_pass(capsys):
    for path in sorted((ROOT / "specs").glob("*.yaml")):
        assert main(["check", str(path)]) == 0
    assert capsys.readouterr().out.count(": ok:") >= 2


def test_spec_forms():
    """Scalar, diagonal, full and rigid-body impedance forms, DH joints, run-time inputs."""
    spec = loads(GOOD.replace("M: 1.5", "M: [[1.5, 0.1], [0.1, 1.5]]")
                 .replace("B: 20.0", "B: [20.0, 10.0]").replace("K: 400.0   # N/m", "K: 400.0\n  runtime: [K]"), "a.yaml")
    assert spec.impedance.M[0, 1] == 0.1 and spec.impedance.B[1, 1] == 10.0
    assert spec.impedance.K is None and spec.impedance.runtime == ("K",)
    assert spec.laws == ("stiffness", "damping", "stiffness_damping", "impedance")
    no_m = loads(GOOD.replace("  M: 1.5     # kg\n", ""), "a.yaml")
    assert "impedance" not in no_m.laws  # default laws: only those the spec admits

