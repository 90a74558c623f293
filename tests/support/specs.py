"""Spec variants for tests: a spec's text edited as text, so that every line, comment and
number not edited stays as written (and a spec error still points at its line)."""

import re
from pathlib import Path

from . import ROOT

__all__ = ["ROBOT_URDF", "edited", "spec_text", "variant"]


def spec_text(name):
    """The text of specs/<name>.yaml with a relative ``urdf:`` (specs/urdf/...) made
    absolute, for a variant of the spec written into another folder."""
    text = (ROOT / "specs" / f"{name}.yaml").read_text()
    return re.sub(r"^urdf: (?!pkg://|/)(\S+)$", lambda m: f"urdf: {ROOT / 'specs' / m[1]}",
                  text, flags=re.M)


def edited(text, edits=()):
    """``text`` with each ``(old, new)`` of ``edits`` replaced in turn; each ``old`` must
    occur exactly once (asserted), so an edit never lands on a line it was not meant for.
    ``old`` None stands for the whole text."""
    for old, new in edits:
        if old is None:
            text = new
            continue
        assert text.count(old) == 1, f"{old!r} occurs {text.count(old)} times"
        text = text.replace(old, new)
    return text


def variant(folder, base, name=None, edits=(), append="", runtime=()):
    """Write a variant of the shipped spec ``base`` (specs/<base>.yaml) into ``folder`` as
    ``<name>.yaml`` and return its path: its ``urdf:`` made absolute (:func:`spec_text`), its top-level ``name:`` changed to
    ``name`` (None: kept), ``runtime`` (names among M, B, K) declared as the first key of
    its impedance section, ``edits`` applied as by :func:`edited` and ``append`` (YAML
    text, top-level keys) added at the end."""
    text = spec_text(base)
    if name is not None:
        text, count = re.subn(r"^name: .*$", f"name: {name}", text, count=1, flags=re.M)
        assert count == 1, f"specs/{base}.yaml has no top-level name"
    if runtime:
        text, count = re.subn(r"^impedance:.*$", rf"\g<0>\n  runtime: [{', '.join(runtime)}]",
                              text, count=1, flags=re.M)
        assert count == 1, f"specs/{base}.yaml has no block impedance section"
    out = Path(folder) / f"{name or base}.yaml"
    out.write_text(edited(text, edits) + append)
    return out


# A two-joint URDF (base -> l1 -> l2 -> tip, a fixed mount above, a floating 'side' link off
# the chain) for the URDF reader's tests. Each element on its own line, so that a test can
# name the line of any of them.
ROBOT_URDF = """<?xml version="1.0"?>
<robot name="test-bot">
  <link name="world"/>
  <link name="base"/>
  <link name="l1">
    <inertial>
      <mass value="1.0"/>
      <inertia ixx="0.01" iyy="0.01" izz="0.01"/>
    </inertial>
    <visual><geometry><mesh filename="package://x/l1.dae"/></geometry></visual>
  </link>
  <link name="l2">
    <inertial>
      <origin xyz="0.1 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.001" iyy="0.002" izz="0.002"/>
    </inertial>
  </link>
  <link name="tip"/>
  <link name="side"/>
  <joint name="mount" type="fixed">
    <parent link="world"/>
    <child link="base"/>
  </joint>
  <joint name="j1" type="revolute">
    <parent link="base"/>
    <child link="l1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="10" velocity="2"/>
  </joint>
  <joint name="j2" type="revolute">
    <parent link="l1"/>
    <child link="l2"/>
    <origin xyz="0.3 0 0" rpy="1.570796325 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="10" velocity="2"/>
    <dynamics damping="0.2" friction="0.1"/>
  </joint>
  <joint name="tool_fixed" type="fixed">
    <parent link="l2"/>
    <child link="tip"/>
    <origin xyz="0.2 0 0"/>
  </joint>
  <joint name="side_joint" type="floating">
    <parent link="base"/>
    <child link="side"/>
  </joint>
</robot>
"""
