"""The comments that name where a constant of the generated C comes from (codegen.provenance):
each names spec entries whose value the constant is, and a constant that equals an entry by
coincidence (impgen's own literal, or a product of other entries) is not named."""

import re

import pytest

from impgen.pipeline import validate
from impgen import codegen
from impgen.codegen import provenance
from impgen.spec import read as spec_mod

from support.cases import ROOT, tiered
from support.steps import PLANAR2, stages_text

SPECS = sorted((ROOT / "specs").glob("*.yaml"))

# A pose arm whose numbers meet impgen's own: hold_damping[0] is 48, the literal of the
# orientation error's series (0.5 + s²/48), which the stiffness law (no qd, no damping)
# reads alone; masses and lengths give products that other entries are made equal to below.
TRAP = """\
name: trap
gravity: [0.0, 0.0, -9.81]
joints:
  - {name: a, type: revolute, axis: [0, 0, 1],
     link: {mass: 1.5, com: [0.0, 0.0, 0.25], inertia: {ixx: 0.01, iyy: 0.01, izz: 0.01}}}
  - {name: b, type: revolute, origin: {xyz: [0.0, 0.0, 0.3]}, axis: [0, 1, 0],
     link: {mass: 1.25, com: [0.35, 0.0, 0.0], inertia: {ixx: 0.01, iyy: 0.02, izz: 0.02}}}
  - {name: c, type: revolute, origin: {xyz: [0.7, 0.0, 0.0]}, axis: [0, 1, 0],
     link: {mass: 0.75, com: [0.2, 0.0, 0.0], inertia: {ixx: 0.005, iyy: 0.01, izz: 0.01}}}
tool: {xyz: [TOOL, 0.0, 0.0]}
task: pose
laws: [stiffness, damping]
functions: [gravity, jacobian]
impedance: {B: 30.0, K: 300.0}
hold_damping: [48.0, 3.0, 1.5]
"""

# a constant statement with its comment, a kernel declaration's, the kernel threshold's
STATEMENT = re.compile(r"^\s+w\d+ = \(?(-?[0-9.e+-]+)\)?;  /\* (.*) \*/$")
CELL = re.compile(r"\b(a\d+_\d+) = \(?(-?[0-9.e+-]+)\)?[,;]")
NAME = re.compile(r"(-?)(joints\[\d+\]\.[a-z_]+\.[a-z_]+(?:\[\d+\])?|gravity\[\d\]|"
                  r"tool\.xyz\[\d\]|impedance\.[MBK]\[\d+\]\[\d+\]|null_space\.[KB]\[\d+\]"
                  r"\[\d+\]|null_space\.q_rest\[\d+\]|hold_damping\[\d+\]|singular_threshold|"
                  r"commands\.\w+\.(?:min|max)|stages\.energy_tank\.(?:min|max)|"
                  r"stages\.command_filter|stages\.observer\.gain\[\d+\])")


def _lookup(spec, name):
    """The value of spec entry ``name`` (docs/spec.md keys), read from the Spec directly."""
    index = [int(i) for i in re.findall(r"\[(\d+)\]", name)]
    plain = re.sub(r"\[\d+\]", "", name)
    if plain.startswith("joints."):
        joint = spec.joints[index.pop(0)]
        part, field = plain.split(".")[1:]
        holder = {"origin": joint.placement, "dh": joint.placement, "link": joint.inertial,
                  "friction": joint.friction, "limits": joint.limits}[part]
        value = getattr(holder, field)
    elif plain.startswith("commands."):
        _, command, field = plain.split(".")
        command = next(c for c in spec.commands if c.name == command)
        value = getattr(command, {"min": "low", "max": "high"}.get(field, field))
    elif plain.startswith("stages."):
        st = spec.stages
        value = {"stages.energy_tank.min": lambda: st.energy_tank.low,
                 "stages.energy_tank.max": lambda: st.energy_tank.high,
                 "stages.command_filter": lambda: st.command_filter,
                 "stages.observer.gain": lambda: st.observer.gain}[plain]()
    elif plain.startswith(("impedance.", "null_space.")):
        section, key = plain.split(".")
        value = getattr(getattr(spec, section), key)
    else:
        value = getattr(spec, {"tool.xyz": "tool"}.get(plain, plain))
        value = value.xyz if plain == "tool.xyz" else value
    for i in index:
        value = value[i]
    return float(value)


def _comments(text):
    """[(value, comment text)] of every constant comment in C ``text``."""
    out = []
    for line in text.splitlines():
        m = STATEMENT.match(line)
        if m:
            out.append((float(m.group(1)), m.group(2)))
        elif "/* a" in line and re.match(r"\s+(double|float) a\d+_\d+ = ", line):
            cells = dict((k, float(v)) for k, v in CELL.findall(line.split("/*")[0]))
            for said in line.split("/* ")[1][:-3].split("; "):
                cell, text_ = said.split(": ", 1)
                out.append((cells[cell], text_))
    return out


def _check(spec, text):
    """Every comment names only entries of its constant's value (or of its negative)."""
    comments = _comments(text)
    for value, said in comments:
        names = NAME.findall(said)
        assert names, said
        for sign, name in names:
            entry = _lookup(spec, name)
            assert (-entry if sign else entry) == value, (said, value, entry)
    return comments


def _render(path):
    spec, md, laws, step = validate(path)
    return spec, codegen.render(spec, md, laws, step)[f"{spec.name}.c"]


@pytest.mark.parametrize("path", tiered(SPECS))
def test_committed_comments_name_entries_of_their_value(path):
    spec = spec_mod.load(path)
    text = (ROOT / "generated" / spec.name / f"{spec.name}.c").read_text()
    assert len(_check(spec, text)) >= 20  # the masses, lengths, gravity and gains at least
    for line in text.splitlines():
        if "the square of" in line:
            threshold = re.search(r">= ([0-9.e+-]+) \* colsq", line).group(1)
            assert float(threshold) == spec.singular_threshold ** 2


def _function(text, name):
    """The lines of C function ``name`` of ``text``."""
    start = text.index(f"\n{name}(")
    return text[start:text.index("\n}\n", start)].splitlines()


def _constants(lines):
    """{value: [comment or None]} of the constant statements among ``lines``."""
    out = {}
    for line in lines:
        m = re.match(r"^\s+w\d+ = \(?(-?[0-9.e+-]+)\)?;(?:  /\* (.*) \*/)?$", line)
        if m:
            out.setdefault(float(m.group(1)), []).append(m.group(2))
    return out


def test_coincidences_are_not_named(tmp_path):
    """A literal of impgen's own and a product of entries, each equal to another entry,
    get no comment where they stand alone; the entry itself does."""
    first = tmp_path / "trap.yaml"
    first.write_text(TRAP.replace("TOOL", "0.4"))
    spec, text = _render(first)
    _check(spec, text)
    # the series' 48 in the stiffness law is no hold_damping[0], which the hold names
    assert _constants(_function(text, "int trap_stiffness"))[48.0] == [None]
    assert "hold_damping[0]" in "".join(_function(text, "static int trap_damping_hold"))
    # a constant the gravity function derives from masses, lengths and g
    derived = [v for v, said in _constants(_function(text, "int trap_gravity")).items()
               if said == [None] and abs(v) not in (0.0, 1.0, 2.0)]
    assert derived
    second = tmp_path / "trap2.yaml"
    second.write_text(TRAP.replace("TOOL", repr(abs(derived[0]))))
    spec2, text2 = _render(second)
    _check(spec2, text2)
    assert _constants(_function(text2, "int trap_gravity"))[derived[0]] == [None]
    named = _constants(_function(text2, "int trap_jacobian"))[abs(derived[0])]
    assert any(said and "tool.xyz[0]" in said for said in named), named


@pytest.mark.parametrize("stages", [False, pytest.param(True, marks=pytest.mark.slow)],
                         ids=["planar2", "planar2_stages"])
def test_comments_are_only_comments(monkeypatch, tmp_path, stages):
    """Without its comments the C is what it is with no provenance at all; with every
    stage (tank, filter, rate limit, observer), the step's comments name the stages'
    entries and are only comments too."""
    path = ROOT / "specs" / "planar2.yaml"
    if stages:
        path = tmp_path / "planar2.yaml"
        path.write_text(PLANAR2 + stages_text(tank=(0.5, 0.07, 1.0), tau=0.03)
                        + "  observer: {gain: [40.0, 55.0]}\n")
    spec, text = _render(path)
    if stages:
        said = " ".join(c for _, c in _check(spec, text))
        # (the filter's time constant enters as dt/tau, which CasADi may fold into a
        # product with 1/tau: an inverse, which is not labelled)
        for name in ("stages.energy_tank.min", "stages.observer.gain[0]",
                     "stages.observer.gain[1]"):
            assert name in said, name
    monkeypatch.setattr(provenance, "notes", lambda spec, laws, step: (
        {law.name: provenance.Notes({}, {}, {}, None) for law in laws},
        None if step is None else provenance.StepNotes({}, {})))
    _, bare = _render(path)
    def strip(c):  # trailing comments (the step's template has its own, in both)
        return re.sub(r"(?<=[;{])  /\* [^\n]*? \*/$", "", c, flags=re.M)

    assert strip(text) == strip(bare)
    assert text != bare


def test_shifted():
    """The shadow values: distinct, odd, the same for equal values; 0, ±1, ±2 kept."""
    values = [0.5, 0.4, 9.81, 1e-4, 400.0, 1.2, 0.1, 3.0, 1e9, 2.5e-300]
    moved = [provenance.shifted(v) for v in values]
    assert len(set(moved)) == len(values)
    for v, f in zip(values, moved):
        assert f != v and abs(f / v - 1) < 1e-6
        assert provenance.shifted(-v) == -f and provenance.shifted(float(v)) == f
    for v in (0.0, 1.0, -1.0, 2.0, -2.0):
        assert provenance.shifted(v) == v
