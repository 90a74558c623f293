""".xacro robot descriptions: the multi-file test arm in tests/data/xacro/ gives the same model
and the same C as the same arm written out by hand (arm_flat.urdf), through a spec's urdf:,
impgen import and impgen links; the expansion is deterministic and its hash covers every
file read; every error is one line at the xacro file and line; nothing impgen is given is
evaluated; a real xacro file of example-robot-data."""

import functools
import re
import shutil
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml

from impgen.pipeline import validate
from impgen import SpecError, codegen
from impgen.__main__ import main
from impgen.errors import SpecWarning
from impgen.spec import read as spec_mod
from impgen.spec.sources import resolve
from impgen.spec.urdf import load_chain
from impgen.spec.xacroopts import package_folder
from impgen.spec.xacrosrc import expand

DATA = Path(__file__).resolve().parents[1] / "data" / "xacro"
XACRO = DATA / "arm.urdf.xacro"
PACKAGE = DATA / "xarm_description"
OPTIONS = ["--xacro-arg", "payload=0.5", "--package", f"xarm_description={PACKAGE}"]


def _line(path, marker):
    """The 1-based line of ``path`` where ``marker`` first occurs."""
    lines = Path(path).read_text().splitlines()
    return next(i for i, line in enumerate(lines, 1) if marker in line)


@functools.lru_cache(maxsize=None)  # tests/data/xacro is never written to: render its specs once
def _render(path):
    spec, md, laws, step = validate(path)
    return spec, md, codegen.render(spec, md, laws, step)


def _without_provenance(text):
    """Generated text without the lines naming the spec file and its hash (the .hpp wraps
    the hash onto a line of its own)."""
    return [line for line in text.splitlines() if "sha256" not in line and ".yaml" not in line
            and not re.search(r"[0-9a-f]{64}", line)]


def _same_model(a, b):
    assert a.n == b.n == 3
    for x, y in zip(a.bodies, b.bodies):
        for field in ("origin", "axis", "com", "inertia"):
            assert np.array_equal(getattr(x, field), getattr(y, field)), (x.name, field)
        assert (x.name, x.kind, x.mass, x.viscous, x.coulomb, x.eps) == (
            y.name, y.kind, y.mass, y.viscous, y.coulomb, y.eps)
    assert np.array_equal(a.tool, b.tool)


@pytest.fixture()
def copy(tmp_path):
    """A copy of tests/data/xacro in a temporary folder, to edit."""
    shutil.copytree(DATA, tmp_path / "xacro")
    return tmp_path / "xacro"


def _fail(capsys, argv):
    """main(argv): exit status 2 and one error line; returns that line."""
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1, err
    return err.strip()


# ------------------------------------------------------------- the same arm, three ways

@pytest.mark.slow  # generates the C of both
def test_spec_gives_the_same_model_and_c_as_the_flat_urdf():
    spec, md, files = _render(DATA / "arm.yaml")
    flat_spec, flat_md, flat_files = _render(DATA / "arm_flat.yaml")
    _same_model(md, flat_md)
    assert spec.joints == flat_spec.joints and spec.tool == flat_spec.tool
    assert spec.lines["joints[]"] == [_line(DATA / "arm.yaml", "urdf:")] * 3
    for name in files:  # every generated file; the hash aside
        mine, flat = _without_provenance(files[name]), _without_provenance(flat_files[name])
        if name.endswith(".hpp"):  # its opening paragraph wraps the spec's name and hash
            mine, flat = mine[mine.index("//"):], flat[flat.index("//"):]
        assert mine == flat, name
    assert files["xarm.c"].splitlines()[2:] == flat_files["xarm.c"].splitlines()[2:]


@pytest.mark.slow
def test_import_and_links_of_the_xacro_file(tmp_path, capsys):
    out = tmp_path / "imported.yaml"
    assert main(["import", str(XACRO), "--base", "base", "--tip", "flange", *OPTIONS,
                 "-o", str(out)]) == 0
    text = out.read_text()
    assert "# Expanded by xacro with --xacro-arg payload=0.5." in text
    # the joints were written by the macro in joint.xacro
    joint = _line(PACKAGE / "urdf/joint.xacro", "<joint")
    assert f"# URDF joint 'elbow', joint.xacro line {joint}" in text
    flat = tmp_path / "flat.yaml"  # the imported arm with arm_flat.yaml's task and impedance
    tail = (DATA / "arm_flat.yaml").read_text()
    flat.write_text(text[:text.index("task: pose")] + tail[tail.index("task: position"):])
    _, md, files = _render(flat)
    _, flat_md, flat_files = _render(DATA / "arm_flat.yaml")
    _same_model(md, flat_md)
    assert _without_provenance(files["xarm.c"]) == _without_provenance(flat_files["xarm.c"])
    capsys.readouterr()
    assert main(["links", str(XACRO), *OPTIONS]) == 0
    tree = capsys.readouterr().out
    assert main(["links", str(DATA / "arm_flat.urdf")]) == 0
    assert tree == capsys.readouterr().out
    assert tree.splitlines()[0].startswith("robot xarm: 5 links, 4 joints, root base")


def test_arguments_change_the_arm():
    packages = {"xarm_description": package_folder("xarm_description", PACKAGE)}
    _, ch = load_chain(XACRO, "left_base", "left_forearm", xacro_args={
        "payload": "2", "prefix": "left_", "flange": "false"}, packages=packages)
    assert [j.name for j in ch.joints] == ["left_pan", "left_lift", "left_elbow"]
    assert ch.joints[2].inertial.mass == 3.0  # 1.0 + payload, no flange merged
    assert ch.tool.xyz == (0.0, 0.0, 0.0)


# ------------------------------------------------------------- determinism and the hash

def _dump(el):
    return (el.tag, sorted(el.attrib.items()), Path(el.file).name, el.line,
            [_dump(c) for c in el.children])


@pytest.mark.slow
def test_expansion_is_deterministic_and_hashed(copy, tmp_path):
    packages = {"xarm_description": package_folder("xarm_description", PACKAGE)}
    first, read = expand(XACRO, {"payload": "0.5"}, packages)
    again, read_again = expand(XACRO, {"payload": "0.5"}, packages)
    assert _dump(first) == _dump(again) and read == read_again
    # the hash covers the bytes of every file read, in the order read
    files = [XACRO, PACKAGE / "urdf/link.xacro", PACKAGE / "urdf/common.xacro",
             PACKAGE / "urdf/joint.xacro"]
    assert read == b"".join(f.read_bytes() for f in files)
    # elsewhere (the $(find) mesh path differs), the same spec and files: the same files out
    spec, _, files_here = _render(DATA / "arm.yaml")
    moved, _, files_there = _render(copy / "arm.yaml")
    assert moved.sha256 == spec.sha256 and files_there == files_here
    # an included file changed: another hash
    common = copy / "xarm_description/urdf/common.xacro"
    common.write_text(common.read_text().replace('value="0.1"', 'value="0.2"'))
    changed = spec_mod.load(copy / "arm.yaml")
    assert changed.sha256 != spec.sha256 and changed.joints[0].friction.viscous == 0.2


# ------------------------------------------------------------- errors: one line, file:line

def test_missing_package_and_argument(capsys):
    args = ["links", str(XACRO)]
    err = _fail(capsys, args + ["--xacro-arg", "payload=1"])
    assert err == (f"error: {XACRO}:{_line(XACRO, '$(find xarm_description)/urdf')}: xacro: "
                   "package 'xarm_description' is not given: --package "
                   "xarm_description=FOLDER (in a spec: packages: {xarm_description: FOLDER})")
    err = _fail(capsys, args + ["--package", f"xarm_description={PACKAGE}"])
    assert err == (f"error: {XACRO}:{_line(XACRO, '$(arg payload)')}: xacro: argument "
                   "'payload' is not given and the file declares no default: --xacro-arg "
                   "payload=VALUE (in a spec: xacro_args: {payload: VALUE})")


_EDITS = {  # file in the copy, (old, new), the error, the marker of its line in that file
    "package": ("arm.urdf.xacro", ("package://xarm_description/", "package://other/"),
                r"xacro: package 'other' is not given", "package://other/"),
    "include": ("xarm_description/urdf/link.xacro", ('"common.xacro"', '"gone.xacro"'),
                r"xacro: cannot read .*gone.xacro: No such file", "gone.xacro"),
    "malformed": ("xarm_description/urdf/joint.xacro", ('friction="${friction}"/>',
                                                         'friction="${friction}">'),
                  r"malformed XML: mismatched tag", "</joint>"),
    "expression": ("arm.urdf.xacro", ("${upper * 3 / 4}", "${uper * 3 / 4}"),
                   r"xacro: name 'uper' is not defined when evaluating expression", "uper"),
    "macro": ("arm.urdf.xacro", ('<xacro:xarm_link name="${prefix}upper_arm"',
                                 '<xacro:xarm_lnk name="${prefix}upper_arm"'),
              r"xacro: unknown macro name: xacro:xarm_lnk", "xarm_lnk"),
    "parameter": ("arm.urdf.xacro", ('mass="2.0" length="${upper}"', 'mass="2.0"'),
                  r"xacro: Undefined parameters \[length\]", 'mass="2.0"'),
    "condition": ("arm.urdf.xacro", ('<xacro:if value="$(arg flange)">',
                                     '<xacro:if value="sometimes">'),
                  r"xacro: Xacro conditional \"sometimes\" evaluated to", "sometimes"),
    "environment": ("arm.urdf.xacro", ('value="0.4"', 'value="$(optenv UPPER 0.4)"'),
                    r"xacro: \$\(env UPPER\) and \$\(optenv UPPER\) are refused", "optenv"),
    "urdf in a macro": ("xarm_description/urdf/joint.xacro", ('xyz="${axis}"', 'xyz="${axis} 1"'),
                        r'\[/robot/joint\[@name="pan"\]/axis/@xyz\] xyz="0 0 1 1": expected 3',
                        'xyz="${axis} 1"'),
    "urdf in a block": ("arm.urdf.xacro", ('xyz="0 0 0.1" rpy="0 0 0"', 'xyz="0 0 0.1" rpy="0 0"'),
                        r'\[/robot/joint\[@name="lift"\]/origin/@rpy\] rpy="0 0": expected 3',
                        'rpy="0 0"'),
    "recursion": ("xarm_description/urdf/link.xacro", ("<inertial>", "<xacro:xarm_link "
                  'name="x" mass="1" length="1" radius="1"/><inertial>'),
                  r"xacro: macros nested too deeply", None),
}


@pytest.mark.parametrize("case", _EDITS)
def test_errors_name_the_xacro_file_and_line(case, copy, capsys):
    name, (old, new), message, marker = _EDITS[case]
    path = copy / name
    assert old in path.read_text()
    path.write_text(path.read_text().replace(old, new, 1))
    err = _fail(capsys, ["import", str(copy / "arm.urdf.xacro"), "--base", "base", "--tip",
                         "flange", "--xacro-arg", "payload=1",
                         "--package", f"xarm_description={copy / 'xarm_description'}"])
    where = re.match(r"error: (.*?):(\d+)?:? ", err)
    assert re.search(message, err), err
    assert Path(where.group(1)).resolve() == path.resolve(), err
    if marker is not None:
        assert int(where.group(2)) == _line(path, marker), err


def test_spec_errors(copy, capsys):
    spec = copy / "arm.yaml"
    text = spec.read_text()
    for old, new, message, marker in [
        ("{payload: 0.5}", "{payload: 0.5)}", r"expected|contains", "xacro_args"),
        ("{payload: 0.5}", "{payload: \"__import__('os')\"}",
         r"contains '\(': only letters, digits, spaces and _ \. , : \+ - / = ~ @ are allowed",
         "xacro_args"),
        ("{payload: 0.5}", "[0.5]", r"expected a mapping \{NAME: VALUE\}", "xacro_args"),
        ("{payload: 0.5}", "{payload: [1]}", r"expected a string, a number or a boolean",
         "xacro_args"),
        ("{xarm_description: xarm_description}", "{xarm_description: gone}",
         r"package 'xarm_description': '.*gone' is not a folder", "packages"),
        ("urdf: arm.urdf.xacro", "urdf: arm_flat.urdf",
         r"'xacro_args' needs a \.xacro file as 'urdf'", "xacro_args"),
    ]:
        spec.write_text(text.replace(old, new))
        with pytest.raises(SpecError) as info:
            spec_mod.load(spec)
        err = info.value
        assert re.search(message, err.message), err
        assert (err.file, err.line) == (str(spec), _line(spec, marker)), err
    # a missing argument: at the xacro file's line
    spec.write_text(text.replace("xacro_args: {payload: 0.5}\n", ""))
    err = _fail(capsys, ["check", str(spec)])
    assert err.startswith(f"error: {copy / 'arm.urdf.xacro'}:{_line(XACRO, '$(arg payload)')}: "
                          "xacro: argument 'payload' is not given")
    # xacro_args without urdf
    spec.write_text(text.replace("urdf: arm.urdf.xacro\n", "").replace("base: base\n", "")
                    .replace("tip: flange\n", ""))
    assert "'xacro_args' needs 'urdf'" in _fail(capsys, ["check", str(spec)])


def test_cli_option_errors(capsys):
    flat = DATA / "arm_flat.urdf"
    assert _fail(capsys, ["links", str(flat), "--xacro-arg", "payload=1"]) == (
        f"error: {flat}: --xacro-arg applies to .xacro files only")
    assert _fail(capsys, ["links", str(XACRO), *OPTIONS, "--xacro-arg", "payload=2"]) == (
        f"error: {XACRO}: --xacro-arg payload is given twice")
    for option in (["--xacro-arg", "payload=(1)"], ["--xacro-arg", "=1"],
                   ["--package", "xarm_description=/no/such/folder"]):
        with pytest.raises(SystemExit) as info:  # argparse: usage and one error line, exit 2
            main(["links", str(XACRO), *option])
        assert info.value.code == 2
        assert re.search(r"error: argument --(xacro-arg|package): '.*': ",
                         capsys.readouterr().err)


def test_a_folder_that_could_act_as_code_is_refused(tmp_path):
    folder = tmp_path / "it's"
    folder.mkdir()
    with pytest.raises(ValueError, match=r"contains \"'\": only letters"):
        package_folder("pkg", folder)


def test_without_the_xacro_package(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "xacro", None)  # import xacro raises ImportError
    hint = "reading a .xacro file needs the xacro package: install 'impgen[xacro]'"
    for argv in (["links", str(XACRO), *OPTIONS],
                 ["import", str(XACRO), "--base", "base", "--tip", "flange", *OPTIONS]):
        assert _fail(capsys, argv).startswith(f"error: {XACRO}: {hint}")
    err = _fail(capsys, ["check", str(DATA / "arm.yaml")])
    assert err.startswith(f"error: {DATA / 'arm.yaml'}:{_line(DATA / 'arm.yaml', 'urdf:')}: "
                          f"[urdf] {hint}")
    assert main(["links", str(DATA / "arm_flat.urdf")]) == 0  # a plain URDF needs no xacro


# ------------------------------------------------------------- xacro's own behaviour kept

def _small(tmp_path, body):
    path = tmp_path / "small.urdf.xacro"
    path.write_text('<robot name="small" xmlns:xacro="http://www.ros.org/wiki/xacro">\n'
                    f'{body}\n<link name="base"/>\n</robot>\n')
    return path


def test_optional_include_and_spliced_argument(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "tip.xacro").write_text(
        '<robot xmlns:xacro="http://www.ros.org/wiki/xacro"><link name="${name}"/></robot>')
    path = _small(tmp_path, '<xacro:include filename="missing.xacro" optional="true"/>\n'
                            '<xacro:property name="name" value="t${$(arg n)}"/>\n'
                            '<xacro:include filename="sub/tip.xacro"/>')
    root, _ = expand(path, {"n": "2 + 4"}, {})  # the file evaluates its argument: a number
    assert [c.attrib["name"] for c in root.children] == ["t6", "base"]
    assert root.children[0].file == str(tmp_path / "sub" / "tip.xacro")


def test_yaml_of_the_file_and_pyyaml_left_as_it_was(tmp_path):
    """xacro.load_yaml gives PyYAML's SafeLoader tags (!degrees ...) whose constructors
    evaluate the scalar: they work inside the expansion and are gone after it."""
    (tmp_path / "joint.yaml").write_text("upper: !degrees 90\n")
    path = _small(tmp_path, '<xacro:property name="c" value="${xacro.load_yaml(\'joint.yaml\')}"/>'
                            '<link name="l${int(c.upper * 2 / pi)}"/>')
    root, read = expand(path, {}, {})
    assert root.children[0].attrib["name"] == "l1"
    assert read == path.read_bytes() + (tmp_path / "joint.yaml").read_bytes()  # hashed too
    assert "!degrees" not in yaml.SafeLoader.yaml_constructors
    with pytest.raises(yaml.YAMLError):
        yaml.safe_load("x: !degrees 90")


def test_xacro_warnings_are_spec_warnings(tmp_path):
    path = _small(tmp_path, '<xacro:property name="pi" value="3.14"/>')
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        expand(path, {}, {})
    assert [(w.category, w.filename, w.lineno, str(w.message)) for w in caught] == [
        (SpecWarning, str(path), 2, "xacro: redefining global symbol: pi")]


# ------------------------------------------------------------- a real xacro file

HECTOR = "pkg://example-robot-data/robots/hector_description/robots/quadrotor_base.xacro"


def test_example_robot_data_quadrotor(tmp_path, capsys):
    """example-robot-data ships hector_description's xacro files, the top one including the
    other as package://example-robot-data/robots/hector_description/urdf/..., a folder the
    package does not have (the file is in robots/): that is an error at the include's line;
    with the package's folder laid out as the include expects, the expansion works."""
    top = resolve(HECTOR, ".")
    share = top.parents[3]  # cmeel.prefix/share/example-robot-data
    err = _fail(capsys, ["links", HECTOR, "--package", f"example-robot-data={share}"])
    assert err.startswith(f"error: {top}:{_line(top, 'xacro:include')}: xacro: cannot read "
                          f"{share}/robots/hector_description/urdf/quadrotor_base.urdf.xacro: ")
    fixed = tmp_path / "robots" / "hector_description" / "urdf"
    fixed.mkdir(parents=True)
    macro = top.parent / "quadrotor_base.urdf.xacro"
    shutil.copy(macro, fixed)
    assert main(["links", HECTOR, "--package", f"example-robot-data={tmp_path}"]) == 0
    out = capsys.readouterr()
    assert out.out == ("robot hector: 1 links, 0 joints, root base_link; [n] = movable joints "
                       "from the root\nbase_link  1.477 kg  [0]\n")
    pi = _line(macro, '<xacro:property name="pi"')
    assert out.err == (f"warning: {fixed / macro.name}:{pi}: xacro: redefining global symbol: "
                       "pi\n")
