"""``impgen links``: the URDF tree printed exactly, a real arm, and bad inputs as one line."""

import re

import pytest

from impgen.__main__ import main
from impgen.spec.links import link_tree
from impgen.spec.xmlsrc import parse

FORKED = """<robot name="forked">
  <link name="base"/>
  <link name="upper"><inertial><mass value="2.5"/></inertial></link>
  <link name="left"><inertial><mass value="0.5"/></inertial></link>
  <link name="right"/>
  <link name="tool"/>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="upper"/>
    <axis xyz="0 0 1"/><limit lower="-1.5" upper="1.5" effort="40" velocity="2"/>
  </joint>
  <joint name="left_slide" type="prismatic">
    <parent link="upper"/><child link="left"/><limit upper="0.1"/>
  </joint>
  <joint name="right_spin" type="continuous">
    <parent link="upper"/><child link="right"/><axis xyz="0 1 0"/>
  </joint>
  <joint name="flange" type="fixed">
    <parent link="left"/><child link="tool"/>
  </joint>
</robot>
"""

FORKED_TREE = """\
robot forked: 5 links, 4 joints, root base; [n] = movable joints from the root
base  no inertial  [0]
  shoulder (revolute, axis 0 0 1, lower -1.5, upper 1.5, effort 40, velocity 2) -> upper  2.5 kg  [1]
    left_slide (prismatic, axis 1 0 0, upper 0.1) -> left  0.5 kg  [2]
      flange (fixed) -> tool  no inertial  [2]
    right_spin (continuous, axis 0 1 0) -> right  no inertial  [2]
"""

PANDA = "pkg://example-robot-data/robots/panda_description/urdf/panda.urdf"


def _links(tmp_path, capsys, text, name="robot.urdf"):
    path = tmp_path / name
    path.write_text(text)
    status = main(["links", str(path)])
    return status, capsys.readouterr(), path


def test_forked_tree_is_printed_exactly(tmp_path, capsys):
    status, out, _ = _links(tmp_path, capsys, FORKED)
    assert status == 0 and out.err == ""
    assert out.out == FORKED_TREE


def test_children_in_file_order_and_refused_joints_named():
    # the two branches swapped in the file swap in the output; a floating joint marks below
    left = FORKED[FORKED.index('  <joint name="left_slide"'):FORKED.index('  <joint name="right_spin"')]
    swapped = FORKED.replace(left, "").replace('  <joint name="flange"', left + '  <joint name="flange"')
    lines = link_tree(parse(swapped.encode(), "x.urdf")).splitlines()
    assert [l.split()[0] for l in lines[2:]] == ["shoulder", "right_spin", "left_slide", "flange"]
    floating = FORKED.replace('name="shoulder" type="revolute"', 'name="shoulder" type="floating"')
    lines = link_tree(parse(floating.encode(), "x.urdf")).splitlines()
    assert lines[2] == ("  shoulder (floating, lower -1.5, upper 1.5, effort 40, velocity 2) -> "
                        "upper  2.5 kg  [1; not importable from the root: floating joint shoulder]")
    assert lines[4].endswith("tool  no inertial  [2; not importable from the root: floating "
                             "joint shoulder]")


def test_panda_lists_the_arm_and_both_fingers(capsys):
    assert main(["links", PANDA]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == ("robot panda: 13 links, 12 joints, root panda_link0; "
                      "[n] = movable joints from the root")
    assert out[1] == "panda_link0  0.629769 kg  [0]"
    assert out[2] == ("  panda_joint1 (revolute, axis 0 0 1, lower -2.8973, upper 2.8973, "
                      "effort 87, velocity 2.175) -> panda_link1  4.970684 kg  [1]")
    links = [re.search(r"(\S+)  (\S+ kg|no inertial)  \[", line).group(1) for line in out[1:]]
    assert links[:8] == [f"panda_link{i}" for i in range(8)]
    assert links[8:] == ["panda_link8", "panda_hand", "panda_hand_tcp", "panda_leftfinger",
                         "panda_rightfinger"]
    hand = next(l for l in out if "-> panda_hand " in l)
    assert hand.endswith("panda_hand  0.73 kg  [7]")  # the chain --tip panda_hand: 7 joints
    fingers = [l for l in out if "panda_finger_joint" in l]
    assert len(fingers) == 2
    assert "(prismatic, axis 0 1 0, lower 0, upper 0.04, effort 100, velocity 0.2)" in fingers[0]
    assert fingers[0].endswith("[8]")
    assert "mimic of panda_finger_joint1" in fingers[1]
    assert fingers[1].endswith("[8; not importable from the root: mimic joint "
                               "panda_finger_joint2]")
    # the finger joints are one level below the hand
    indent = len(hand) - len(hand.lstrip())
    assert all(len(l) - len(l.lstrip()) == indent + 2 for l in fingers)


_CYCLE = """<robot name="c"><link name="r"/><link name="a"/><link name="b"/>
<joint name="j1" type="fixed"><parent link="a"/><child link="b"/></joint>
<joint name="j2" type="fixed"><parent link="b"/><child link="a"/></joint>
</robot>"""


@pytest.mark.parametrize("text, line, message", [
    ("<robot name='x'><link name='a'>\n</robot>", 2, "malformed XML: mismatched tag"),
    (FORKED.replace('<parent link="left"/><child link="tool"/>',
                    '<parent link="left"/><child link="upper"/>'), 18,
     "link 'upper' is the child of two joints, 'shoulder' (line 7) and 'flange'"),
    (_CYCLE, 3, "the joints form a cycle (a <- b <- a): a URDF is a tree"),
    (_CYCLE.replace('<link name="r"/>', ""), 3,
     "the joints form a cycle (a <- b <- a): a URDF is a tree"),
    ("<robot name='x'><link name='a'/>\n<link name='b'/></robot>", 2,
     "two root links, 'a' (line 1) and 'b'"),
    ("<robot name='x'/>", 1, "the robot has no <link>"),
    (FORKED.replace('effort="40"', 'effort="4O"'), 9, "effort=\"4O\": malformed number"),
    (FORKED.replace('<mass value="2.5"/>', ""), 3, "<inertial> needs a <mass> element"),
], ids=["xml", "two-parents", "cycle", "cycle-no-root", "two-roots", "empty", "number", "mass"])
def test_bad_urdf_is_one_error_line(tmp_path, capsys, text, line, message):
    status, out, path = _links(tmp_path, capsys, text)
    assert status == 2 and out.out == ""
    assert out.err.count("\n") == 1
    assert out.err.startswith(f"error: {path}:{line}: ")
    assert message in out.err


@pytest.mark.parametrize("arg, message", [
    ("/nonexistent/robot.urdf", "error: /nonexistent/robot.urdf: cannot read URDF: No such file"),
    ("pkg://no-such-dist-xyz/r.urdf", "error: pkg://no-such-dist-xyz/r.urdf: 'pkg://no-such-"
                                      "dist-xyz/r.urdf': Python distribution"),
])
def test_missing_file_is_one_error_line(capsys, arg, message):
    assert main(["links", arg]) == 2
    out = capsys.readouterr()
    assert out.out == "" and out.err.count("\n") == 1 and out.err.startswith(message)
