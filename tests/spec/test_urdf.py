"""URDF input: every refusal with its file, element and line; fixed-joint merging against a
hand computation; continuous and prismatic joints; the ``urdf:`` spec keys; the
``impgen import`` round trip; the UR5 and Panda chains of example-robot-data."""

import re
from pathlib import Path

import numpy as np
import pytest

from impgen.pipeline import validate
from impgen import SpecError, codegen
from impgen.spec import read as spec_mod
from impgen.__main__ import main
from impgen.spec.sources import resolve
from impgen.spec.urdf import chain, load_chain, rpy_of
from impgen.spec.xmlsrc import parse
from impgen.exact import rpy_matrix

from support.cases import ROOT  # noqa: E402
from support.specs import ROBOT_URDF, edited  # noqa: E402

GOOD = ROBOT_URDF

# (id, old text, new text, message regex, element path regex, text that marks the line)
BAD = [
    ("floating-on-chain", '<joint name="j2" type="revolute">', '<joint name="j2" type="floating">',
     r"floating joint 'j2' on the chain", r'joint\[@name="j2"\]/@type', '<joint name="j2"'),
    ("planar-on-chain", '<joint name="j1" type="revolute">', '<joint name="j1" type="planar">',
     r"planar joint 'j1' on the chain", r'joint\[@name="j1"\]/@type', '<joint name="j1"'),
    ("mimic-on-chain", '    <dynamics damping="0.2" friction="0.1"/>',
     '    <dynamics damping="0.2" friction="0.1"/>\n    <mimic joint="j1" multiplier="1"/>',
     r"mimic joint 'j2' on the chain", r'joint\[@name="j2"\]/mimic$', "<mimic"),
    ("unknown-parent-link", '    <parent link="l1"/>', '    <parent link="l9"/>',
     r"joint 'j2' names an unknown parent link 'l9'", r'joint\[@name="j2"\]/parent/@link',
     '<parent link="l9"/>'),
    ("closed-chain", '</robot>',
     '  <joint name="loop" type="fixed">\n    <parent link="base"/>\n'
     '    <child link="l2" />\n  </joint>\n</robot>',
     r"link 'l2' is the child of two joints, 'j2' \(line \d+\) and 'loop'.*closed chains",
     r'joint\[@name="loop"\]/child/@link', '<child link="l2" />'),
    ("malformed-number", '<origin xyz="0.3 0 0" rpy="1.570796325 0 0"/>',
     '<origin xyz="0.3 0 0" rpy="1.570796325 O 0"/>', r"malformed number 'O'",
     r'joint\[@name="j2"\]/origin/@rpy', 'rpy="1.570796325 O 0"'),
    ("number-count", '<origin xyz="0 0 0.1" rpy="0 0 0"/>', '<origin xyz="0 0.1" rpy="0 0 0"/>',
     r'xyz="0 0.1": expected 3 numbers, got 2', r'joint\[@name="j1"\]/origin/@xyz', 'xyz="0 0.1"'),
    ("number-nan", '<mass value="0.5"/>', '<mass value="nan"/>', r"malformed number 'nan'",
     r'link\[@name="l2"\]/inertial/mass/@value', 'value="nan"'),
    ("number-overflow", '<mass value="0.5"/>', '<mass value="1e999"/>', r"out of range",
     r'link\[@name="l2"\]/inertial/mass/@value', 'value="1e999"'),
    ("number-python-syntax", '<mass value="0.5"/>', '<mass value="1_0"/>', r"malformed number '1_0'",
     r"mass/@value", 'value="1_0"'),
    ("negative-mass", '<mass value="0.5"/>', '<mass value="-0.5"/>', r"must be >= 0",
     r"mass/@value", 'value="-0.5"'),
    ("inertia-not-physical", '<inertia ixx="0.001" iyy="0.002" izz="0.002"/>',
     '<inertia ixx="0.001" iyy="0.002" izz="0.01"/>', r"triangle inequality",
     r'link\[@name="l2"\]/inertial/inertia$', 'iyy="0.002" izz="0.01"'),
    ("zero-axis", '<axis xyz="0 1 0"/>', '<axis xyz="0 0 0"/>', r"non-zero", r"axis/@xyz",
     '<axis xyz="0 0 0"/>'),
    ("limits-order", '<limit lower="-1" upper="1" effort="10" velocity="2"/>\n    <dynamics',
     '<limit lower="1" upper="-1" effort="10" velocity="2"/>\n    <dynamics',
     r"upper limit -1 must be greater than lower limit 1", r"limit/@upper", 'lower="1" upper="-1"'),
    ("negative-damping", 'damping="0.2"', 'damping="-0.2"', r"must be >= 0", r"dynamics/@damping",
     'damping="-0.2"'),
    ("unknown-joint-type", '<joint name="tool_fixed" type="fixed">',
     '<joint name="tool_fixed" type="welded">', r"unknown joint type 'welded'",
     r'joint\[@name="tool_fixed"\]/@type', "welded"),
    ("duplicate-link", '  <link name="side"/>', '  <link name="side"/>\n  <link name="l1"/>',
     r"link 'l1' is defined twice \(first on line 5\)", r'link\[@name="l1"\]$',
     '<link name="l1"/>'),
    ("two-origins", '    <origin xyz="0.2 0 0"/>', '    <origin xyz="0.2 0 0"/>\n    <origin xyz="0 0 0"/>',
     r"more than one <origin>", r'joint\[@name="tool_fixed"\]/origin$', '<origin xyz="0 0 0"/>'),
    ("joint-without-child", '    <child link="tip"/>\n', '', r"needs a <child> element",
     r'joint\[@name="tool_fixed"\]$', '<joint name="tool_fixed"'),
    ("not-a-robot", None, '<?xml version="1.0"?>\n<sdf version="1.6"/>\n',
     r"root element must be <robot>", r"^/sdf$", "<sdf"),
    ("malformed-xml", '  <link name="tip"/>', '  <link name="tip">', r"malformed XML: mismatched tag",
     None, None),
    ("entity-bomb", None, '<?xml version="1.0"?>\n<!DOCTYPE robot [\n<!ENTITY a "aaaaaaaaaa">\n'
     '<!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">\n]>\n<robot name="&b;"/>\n',
     r"entity declarations are not allowed.*'a'", r"DOCTYPE", '<!ENTITY a'),
    ("external-entity", None, '<?xml version="1.0"?>\n<!DOCTYPE robot [\n'
     '<!ENTITY x SYSTEM "file:///etc/passwd">\n]>\n<robot name="&x;"/>\n',
     r"entity declarations are not allowed", r"DOCTYPE", "<!ENTITY x"),
]


def _line_of(text, marker):
    return text.count("\n", 0, text.index(marker)) + 1


def _chain(text, base="base", tip="tip", tool=None):
    return chain(parse(text.encode(), "robot.urdf"), base, tip, tool)


@pytest.mark.parametrize("case", BAD, ids=[c[0] for c in BAD])
def test_bad_urdf_message_element_and_line(case):
    _, old, new, message, element, marker = case
    text = edited(GOOD, [(old, new)])
    with pytest.raises(SpecError) as info:
        _chain(text)
    err = info.value
    assert re.search(message, err.message), err.message
    assert err.file == "robot.urdf"
    if element is not None:
        assert re.search(element, err.key), err.key
    if marker is not None:
        assert err.line == _line_of(text, marker), (err.line, str(err))
    else:
        assert err.line is not None
    assert str(err).startswith(f"robot.urdf:{err.line}:")


@pytest.mark.parametrize("base, tip, message, marker", [
    ("base", "nope", r"no link 'nope' \(tip\); its links: base, l1, l2, side, tip, world",
     "<robot"),
    ("l9", "tip", r"no link 'l9' \(base\)", "<robot"),
    ("l2", "l1", r"tip link 'l1' is not below base link 'l2' \(going up from 'l1': l1 <- base "
     r"<- world\)", '<link name="l1">'),
    ("base", "side", r"floating joint 'side_joint' on the chain", '<joint name="side_joint"'),
    ("l2", "tip", r"no movable joint between base 'l2' and tip 'tip'", '<link name="tip"/>'),
    ("base", "base", r"no movable joint", '<link name="base"/>'),
])
def test_bad_base_or_tip(base, tip, message, marker):
    with pytest.raises(SpecError) as info:
        _chain(GOOD, base, tip)
    assert re.search(message, info.value.message), info.value.message
    if marker:
        assert info.value.line == _line_of(GOOD, marker)


def test_good_chain_as_written():
    ch = _chain(GOOD)
    assert [j.name for j in ch.joints] == ["j1", "j2"] and ch.robot == "test-bot"
    j1, j2 = ch.joints
    assert j1.placement.xyz == (0.0, 0.0, 0.1) and j1.placement.axis == (0.0, 0.0, 1.0)
    assert j2.placement.rpy == (1.570796325, 0.0, 0.0)  # kept as written, not snapped
    assert (j1.limits.lower, j1.limits.upper, j1.limits.effort, j1.limits.velocity) == (-1, 1, 10, 2)
    assert (j2.friction.viscous, j2.friction.coulomb, j2.friction.eps) == (0.2, 0.1, 0.01)
    assert j1.friction.viscous == 0.0 and j1.inertial.mass == 1.0
    assert j2.inertial.com == (0.1, 0.0, 0.0)  # tip is massless: l2 as written
    assert ch.tool.xyz == (0.2, 0.0, 0.0) and ch.tool.rpy == (0.0, 0.0, 0.0)
    assert ch.links == (("l1",), ("l2", "tip"))
    # the floating joint off the chain is not an error; mesh references are ignored


def test_fixed_joint_merge_against_hand_computation():
    """Link A (2 kg) carries link B (1 kg) through a fixed joint rotated 90° about z, B's
    inertia itself rotated 90° about x; then a revolute joint hangs from B."""
    text = """<robot name="merge">
  <link name="base"/>
  <link name="A">
    <inertial><origin xyz="0.1 0 0"/><mass value="2"/>
      <inertia ixx="0.01" iyy="0.02" izz="0.03"/></inertial>
  </link>
  <link name="B">
    <inertial><origin xyz="0.2 0 0" rpy="1.5707963267948966 0 0"/><mass value="1"/>
      <inertia ixx="0.001" iyy="0.002" izz="0.003"/></inertial>
  </link>
  <link name="C"><inertial><mass value="1"/><inertia ixx="0.1" iyy="0.1" izz="0.1"/></inertial></link>
  <joint name="ja" type="continuous"><parent link="base"/><child link="A"/><axis xyz="0 0 1"/>
    <limit effort="5" velocity="1" lower="-9" upper="9"/></joint>
  <joint name="fab" type="fixed"><parent link="A"/><child link="B"/>
    <origin xyz="0 0 0.5" rpy="0 0 1.5707963267948966"/></joint>
  <joint name="jc" type="prismatic"><parent link="B"/><child link="C"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 3 4"/></joint>
</robot>"""
    ch = _chain(text, "base", "C")
    ja, jc = ch.joints
    ine = ja.inertial
    # By hand, in A's frame: B's centre (0.2, 0, 0)_B -> Rz(90°) -> (0, 0.2, 0) + (0, 0, 0.5).
    # Combined centre: (2·(0.1, 0, 0) + 1·(0, 0.2, 0.5)) / 3.
    assert ine.mass == 3.0
    assert np.allclose(ine.com, [0.2 / 3, 0.2 / 3, 0.5 / 3], rtol=0, atol=1e-15)
    # B's inertia: diag(1, 2, 3)e-3 about axes rotated by Rx(90°) is diag(1, 3, 2)e-3 in B,
    # then Rz(90°) swaps x and y: diag(3, 1, 2)e-3 in A. About A's origin (parallel axis,
    # m(|c|²·1 − c·cᵀ)): A: diag(0.01, 0.02, 0.03) + 2·diag(0, 0.01, 0.01);
    # B: diag(0.003, 0.001, 0.002) + [[0.29, 0, 0], [0, 0.25, -0.1], [0, -0.1, 0.04]].
    about_origin = np.array([[0.303, 0, 0], [0, 0.291, -0.1], [0, -0.1, 0.092]])
    c = np.array(ine.com)
    got = np.array(ine.inertia) + 3.0 * (c @ c * np.eye(3) - np.outer(c, c))
    assert np.allclose(got, about_origin, rtol=0, atol=1e-15), got
    # the fixed transform is folded into the next joint: (0.3, 0, 0)_B -> (0, 0.3, 0.5)_A
    assert np.allclose(jc.placement.xyz, [0, 0.3, 0.5], atol=1e-15)
    assert np.allclose(jc.placement.rpy, [0, 0, np.pi / 2], atol=1e-15)
    # continuous: revolute without position limits; prismatic axis normalised
    assert ja.type == "revolute" and ja.limits.lower is None and ja.limits.upper is None
    assert ja.limits.effort == 5 and ja.limits.velocity == 1
    assert jc.type == "prismatic" and jc.placement.axis == (0.0, 0.6, 0.8)
    assert ja.placement.axis == (0.0, 0.0, 1.0)


def test_default_axis_tool_offset_and_off_chain_links():
    text = edited(GOOD, [
        ('    <axis xyz="0 1 0"/>\n', ""),
        ('<link name="side"/>', '<link name="side"><inertial><mass value="0.3"/></inertial></link>'),
        ('type="floating"', 'type="prismatic"'),
        ('<parent link="base"/>\n    <child link="side"/>', '<parent link="l2"/>\n    <child link="side"/>')])
    tool = spec_mod.Placement((0.0, 0.0, 0.05), (0.0, 0.0, 0.3), (0.0, 0.0, 1.0))
    ch = _chain(text, tool=tool)
    assert ch.joints[1].placement.axis == (1.0, 0.0, 0.0)  # URDF's default axis
    assert ch.joints[1].inertial.mass == 0.5  # the fingers-like 'side' is not merged
    assert ch.ignored == ("side and below (0.3 kg), below movable joint 'side_joint' off the "
                          "chain",)
    assert np.allclose(ch.tool.xyz, [0.2, 0.0, 0.05]) and np.allclose(ch.tool.rpy, [0, 0, 0.3])


def test_rpy_round_trip():
    rng = np.random.default_rng(3)
    for rpy in [*rng.uniform(-3, 3, (20, 3)), (0.3, np.pi / 2, -1.0), (0.3, -np.pi / 2, 2.0)]:
        back = rpy_of(rpy_matrix(rpy))
        assert np.allclose(rpy_matrix(back), rpy_matrix(rpy), atol=1e-15)


# ---------------------------------------------------------------- the spec keys

SPEC = """name: bot
gravity: [0.0, 0.0, -9.81]
urdf: robot.urdf
base: base
tip: tip
task: position
impedance: {B: 1.0, K: 10.0}
"""


@pytest.fixture()
def folder(tmp_path):
    (tmp_path / "robot.urdf").write_text(GOOD)
    return tmp_path


def _spec_error(folder, text):
    path = folder / "arm.yaml"
    path.write_text(text)
    with pytest.raises(SpecError) as info:
        spec_mod.load(path)
    return info.value, text


@pytest.mark.parametrize("old, new, message, marker", [
    ("tip: tip", "tip: nope", r"no link 'nope' in .*robot.urdf \(its links: base, l1,", "tip: nope"),
    ("base: base\n", "", r"missing required key 'base'", None),
    ("urdf: robot.urdf", "urdf: gone.urdf", r"cannot read URDF .*gone.urdf", "urdf:"),
    ("urdf: robot.urdf", "urdf: package://x/robot.urdf", r"only plain paths and pkg://", "urdf:"),
    ("urdf: robot.urdf", "urdf: pkg://no-such-dist-xyz/robot.urdf",
     r"distribution 'no-such-dist-xyz' is not installed", "urdf:"),
    ("urdf: robot.urdf", "urdf: pkg://example-robot-data/robots/nope.urdf", r"no such file", "urdf:"),
    ("task: position", "task: position\njoints: []", r"either 'joints' or 'urdf'", "joints:"),
    ("urdf: robot.urdf\n", "", r"'base' needs 'urdf'", "base:"),
    ("urdf: robot.urdf\nbase: base\ntip: tip\n", "", r"missing required key 'joints' \(or 'urdf'", None),
])
def test_bad_urdf_spec_keys(folder, old, new, message, marker):
    err, text = _spec_error(folder, SPEC.replace(old, new))
    assert re.search(message, err.message), err.message
    assert err.file.endswith("arm.yaml")
    assert err.line == (_line_of(text, marker) if marker else 1)


def test_urdf_errors_name_the_urdf_file(folder):
    (folder / "robot.urdf").write_text(edited(GOOD, [('rpy="1.570796325 0 0"',
                                                      'rpy="1.570796325 0"')]))
    err, _ = _spec_error(folder, SPEC)
    assert err.file == str(folder / "robot.urdf") and "expected 3 numbers" in err.message


def test_urdf_spec_relative_path_tool_and_hash(folder):
    path = folder / "arm.yaml"
    path.write_text(SPEC + "tool: {xyz: [0.0, 0.0, 0.05]}\n")
    spec = spec_mod.load(path)
    assert spec.n == 2 and spec.tool.xyz == (0.2, 0.0, 0.05)
    assert spec.lines["joints[]"] == [3, 3]
    # the hash covers the URDF: the same spec over a changed URDF is a different spec
    (folder / "robot.urdf").write_text(GOOD.replace('damping="0.2"', 'damping="0.3"'))
    assert spec_mod.load(path).sha256 != spec.sha256
    assert main(["check", str(path)]) == 0


def test_resolve_pkg():
    found = resolve("pkg://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf", ".")
    assert found.is_file() and found.parts[-4:] == ("robots", "ur_description", "urdf",
                                                    "ur5_robot.urdf")
    assert resolve("a/b.urdf", "/x") == Path("/x/a/b.urdf")
    assert resolve("/abs/b.urdf", "/x") == Path("/abs/b.urdf")


# ---------------------------------------------------------------- real arms, impgen import

ARMS = {"ur5": ("robots/ur_description/urdf/ur5_robot.urdf", "base_link", "tool0", 6),
        "panda": ("robots/panda_description/urdf/panda.urdf", "panda_link0", "panda_hand", 7)}


@pytest.mark.parametrize("name", ARMS)
def test_example_arms_load(name):
    spec = spec_mod.load(ROOT / "specs" / f"{name}.yaml")
    assert spec.n == ARMS[name][3] and spec.task == "pose"
    assert all(j.type == "revolute" for j in spec.joints)
    if name == "panda":
        # panda_link8, panda_hand and panda_hand_tcp are merged into panda_link7
        assert np.isclose(spec.joints[-1].inertial.mass, 0.735522 + 0.73)
        assert spec.joints[0].friction.viscous == 0.003


SHIPPED = {"ur5": ("ur5_robot.urdf", "LICENSE.example-robot-data"),
           "panda": ("panda.urdf", "LICENSE.panda_description")}


@pytest.mark.parametrize("name", ARMS)
def test_shipped_urdf_is_the_package_file(name):
    """specs/urdf/ holds example-robot-data's URDF with one comment added after the XML
    declaration (its source and licences, whose texts sit beside it); the rest of the file
    is the package's, byte for byte, and ``pkg://`` reads the same arm."""
    filename, licence = SHIPPED[name]
    ours = (ROOT / "specs" / "urdf" / filename).read_text()
    declaration, comment, rest = re.match(r"(<\?xml[^\n]*\n)(<!--.*?-->\n)(.*)", ours,
                                          re.S).groups()
    assert "SOURCE" in comment and "LICENCE" in comment and ARMS[name][0] in comment
    assert "LICENSE.example-robot-data" in comment and licence in comment
    for text in ("LICENSE.example-robot-data", licence):
        assert (ROOT / "specs" / "urdf" / text).stat().st_size > 1000
    spec_file = ROOT / "specs" / f"{name}.yaml"
    assert f"\nurdf: urdf/{filename}\n" in spec_file.read_text()
    try:
        upstream = resolve(f"pkg://example-robot-data/{ARMS[name][0]}", ".")
    except ValueError:
        pytest.skip("example-robot-data is not installed")
    assert declaration + rest == upstream.read_text()
    via_pkg = spec_mod.loads(spec_file.read_text().replace(
        f"urdf: urdf/{filename}", f"urdf: pkg://example-robot-data/{ARMS[name][0]}"),
        str(spec_file))
    assert via_pkg.joints == spec_mod.load(spec_file).joints
    assert via_pkg.tool == spec_mod.load(spec_file).tool


def _render(path):
    spec, md, laws, step = validate(path)
    return md, codegen.render(spec, md, laws, step)


def _strip_provenance(text):
    """Generated text without the lines naming the spec file and its hash."""
    return "\n".join(line for line in text.splitlines()
                     if "sha256" not in line and ".yaml" not in line and "description" not in line)


@pytest.mark.slow
@pytest.mark.parametrize("name", [pytest.param(a, marks=pytest.mark.campaign) if a == "ur5"
                                  else a for a in ARMS])
def test_import_round_trip(name, tmp_path, capsys):
    """``impgen import`` writes a spec that compiles to the same model and C as ``urdf:``."""
    rel, base, tip, n = ARMS[name]
    urdf = resolve(f"pkg://example-robot-data/{rel}", ".")
    out = tmp_path / "imported.yaml"
    assert main(["import", str(urdf), "--base", base, "--tip", tip, "-o", str(out)]) == 0
    text = out.read_text()
    assert "PLACEHOLDER" in text and f"name: {name}\n" in text and "task: pose" in text
    impedance = text[text.index("\nimpedance:") + 1:text.index("gravity_compensation")]
    direct = tmp_path / "direct.yaml"
    direct.write_text(f"name: {name}\ngravity: [0.0, 0.0, -9.81]\nurdf: {urdf}\nbase: {base}\n"
                      f"tip: {tip}\ntask: pose\n{impedance}")
    (md_a, files_a), (md_b, files_b) = _render(out), _render(direct)
    assert md_a.n == md_b.n == n
    for a, b in zip(md_a.bodies, md_b.bodies):
        for field in ("origin", "axis", "com", "inertia"):
            assert np.array_equal(getattr(a, field), getattr(b, field)), (a.name, field)
        assert (a.name, a.kind, a.mass, a.viscous, a.coulomb, a.eps) == (
            b.name, b.kind, b.mass, b.viscous, b.coulomb, b.eps)
    assert np.array_equal(md_a.tool, md_b.tool)
    c = f"{name}.c"
    assert _strip_provenance(files_a[c]) == _strip_provenance(files_b[c])
    # without -o the spec goes to standard output
    capsys.readouterr()
    assert main(["import", str(urdf), "--base", base, "--tip", tip]) == 0
    assert capsys.readouterr().out == text


def test_import_cli_errors(tmp_path, capsys):
    path = tmp_path / "robot.urdf"
    path.write_text(GOOD)
    assert main(["import", str(path), "--base", "base", "--tip", "nope"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {path}:{_line_of(GOOD, '<robot')}: [/robot] no link 'nope'")
    assert main(["import", str(tmp_path / "missing.urdf"), "--base", "a", "--tip", "b"]) == 2
    assert "cannot read URDF" in capsys.readouterr().err


def test_import_sanitises_names(tmp_path):
    path = tmp_path / "robot.urdf"
    path.write_text(GOOD.replace('name="j1"', 'name="1st-joint"').replace(
        'robot name="test-bot"', 'robot name="double"'))
    _, ch = load_chain(path, "base", "tip")
    assert ch.joints[0].name == "joint_1st_joint" and ch.urdf_names[0] == "1st-joint"
    out = tmp_path / "x.yaml"
    assert main(["import", str(path), "--base", "base", "--tip", "tip", "-o", str(out)]) == 0
    spec = spec_mod.load(out)
    # a keyword gets a suffix, not a trailing "_" (CasADi refuses "double__stiffness")
    assert spec.name == "double_robot" and spec.joints[0].name == "joint_1st_joint"
    assert spec.joints[1].placement.rpy == (1.570796325, 0.0, 0.0)
    # so does a C++ keyword (<name>.hpp is C++)
    from impgen.spec.urdf import identifier
    assert identifier("class", "robot") == "class_robot"
