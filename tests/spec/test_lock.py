"""``lock:`` (and ``impgen import --lock``): movable joints off the base–tip chain fixed at a
position, their subtrees merged as rigid bodies into the moving link they hang from.

Checked against Pinocchio's ``buildReducedModel`` (tests/support/pinref.py's ``Pin``: the
full URDF model with every joint off the chain locked, at the spec's positions, the
unlocked ones' bodies zeroed as impgen leaves them out): a small arm whose locks cover a
revolute joint about an oblique axis, a prismatic and a fixed joint below it, a continuous
joint on a middle link, a mimic joint and an unlocked joint below a locked one; and the
Panda with its fingers locked, every quantity and the generated laws. Tolerance 1e-9
relative as in test_pinocchio.py (the norm of Pinocchio's value floored at one SI unit):
the two sides use different algorithms, so they agree to rounding times the state's
conditioning, and a subtree merged at the wrong place or lock value misses by far more
(the finger checks below measure by how much).
"""

import re

import numpy as np
import pytest
import yaml

from support.arms import states
from support.cases import ROOT, vec
from support.specs import variant
from impgen import SpecError, load
from impgen.arm import model as model_mod
from impgen.verify import reference
from impgen.spec import read as spec_mod
from impgen.__main__ import main
from impgen.law import quantities
from impgen.pipeline import compile_spec
from impgen.spec.sources import resolve
from impgen.spec.urdf import load_chain

RTOL = 1e-9

# Each element on its own line. Chain base -> l1 -> l2 -> l3 (tip fixed to l3); hung off
# it: knob (continuous, on l1), the hand fixed to l3 with finger f1 (oblique revolute
# 'grip') carrying a pad (fixed), a tip (prismatic 'slide') and a dangling link (revolute
# 'dangle_joint', never locked), finger f2 (revolute 'grip2', a mimic of grip), and a stand
# on the base (revolute 'stand_joint': it does not move with the arm).
URDF = """<?xml version="1.0"?>
<robot name="lockbot">
  <link name="base"/>
  <link name="l1">
    <inertial>
      <origin xyz="0 0 0.1"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.015"/>
    </inertial>
  </link>
  <link name="l2">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0.1 0 0.2"/>
      <mass value="0.8"/>
      <inertia ixx="0.004" ixy="0.001" ixz="0" iyy="0.01" iyz="0" izz="0.011"/>
    </inertial>
  </link>
  <link name="l3">
    <inertial>
      <origin xyz="0.05 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/>
    </inertial>
  </link>
  <link name="tip"/>
  <link name="hand">
    <inertial>
      <origin xyz="0.02 0.01 0.03"/>
      <mass value="0.3"/>
      <inertia ixx="0.0005" ixy="0" ixz="0.0001" iyy="0.0006" iyz="0" izz="0.0004"/>
    </inertial>
  </link>
  <link name="f1">
    <inertial>
      <origin xyz="0.01 0.02 0.05" rpy="0.2 0.1 0"/>
      <mass value="0.2"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0003" iyz="0.00002" izz="0.00015"/>
    </inertial>
  </link>
  <link name="f1pad">
    <inertial>
      <mass value="0.05"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00002"/>
    </inertial>
  </link>
  <link name="f1tip">
    <inertial>
      <origin xyz="0 0 0.02"/>
      <mass value="0.04"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00002" iyz="0" izz="0.00001"/>
    </inertial>
  </link>
  <link name="dangle">
    <inertial>
      <mass value="0.1"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/>
    </inertial>
  </link>
  <link name="f2">
    <inertial>
      <origin xyz="0.03 0 0.02"/>
      <mass value="0.15"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0001"/>
    </inertial>
  </link>
  <link name="knob">
    <inertial>
      <origin xyz="0.05 0.02 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0004"/>
    </inertial>
  </link>
  <link name="stand">
    <inertial>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <joint name="j1" type="revolute">
    <parent link="base"/>
    <child link="l1"/>
    <origin xyz="0 0 0.1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="2"/>
  </joint>
  <joint name="j2" type="revolute">
    <parent link="l1"/>
    <child link="l2"/>
    <origin xyz="0 0.05 0.3" rpy="0.3 -0.2 0.1"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="2"/>
  </joint>
  <joint name="j3" type="revolute">
    <parent link="l2"/>
    <child link="l3"/>
    <origin xyz="0.3 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="2"/>
  </joint>
  <joint name="tip_fixed" type="fixed">
    <parent link="l3"/>
    <child link="tip"/>
    <origin xyz="0.1 0 0"/>
  </joint>
  <joint name="hand_fixed" type="fixed">
    <parent link="l3"/>
    <child link="hand"/>
    <origin xyz="0.05 0 0" rpy="0.1 0.2 0.3"/>
  </joint>
  <joint name="grip" type="revolute">
    <parent link="hand"/>
    <child link="f1"/>
    <origin xyz="0.01 0.02 0.03" rpy="0.5 0 -0.4"/>
    <axis xyz="0.6 0 0.8"/>
    <limit lower="-1" upper="1" effort="5" velocity="1"/>
  </joint>
  <joint name="pad_fixed" type="fixed">
    <parent link="f1"/>
    <child link="f1pad"/>
    <origin xyz="0 0 0.04" rpy="0 0.3 0"/>
  </joint>
  <joint name="slide" type="prismatic">
    <parent link="f1"/>
    <child link="f1tip"/>
    <origin xyz="0 0.01 0.05"/>
    <axis xyz="0 0.6 0.8"/>
    <limit lower="0" upper="0.05" effort="5" velocity="1"/>
  </joint>
  <joint name="dangle_joint" type="revolute">
    <parent link="f1"/>
    <child link="dangle"/>
    <origin xyz="0.02 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="5" velocity="1"/>
  </joint>
  <joint name="grip2" type="revolute">
    <parent link="hand"/>
    <child link="f2"/>
    <origin xyz="0.01 -0.02 0.03"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="5" velocity="1"/>
    <mimic joint="grip" multiplier="-0.5" offset="0.1"/>
  </joint>
  <joint name="knob_joint" type="continuous">
    <parent link="l1"/>
    <child link="knob"/>
    <origin xyz="0.05 0 0.1"/>
    <axis xyz="0 0 1"/>
  </joint>
  <joint name="stand_joint" type="revolute">
    <parent link="base"/>
    <child link="stand"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="5" velocity="1"/>
  </joint>
</robot>
"""

# grip2 follows grip: -0.5 * 0.5 + 0.1 = -0.15 (listed here for Pinocchio, whose model has
# no mimic joints: buildModelFromUrdf's default)
LOCK = {"grip": 0.5, "slide": 0.03, "knob_joint": 2.0, "grip2": -0.15}


def _spec_text(lock, urdf="lockbot.urdf"):
    lines = ["name: lockbot", f"urdf: {urdf}", "base: base", "tip: tip",
             "gravity: [0.3, -0.2, -9.81]", "task: position",
             "impedance: {M: 2.0, B: 40.0, K: 400.0}"]
    if lock is not None:
        lines.append("lock:")
        lines += [f"  {name}: {value!r}" for name, value in lock.items()]
    return "\n".join(lines) + "\n"


@pytest.fixture
def lockbot(tmp_path):
    """write(lock) -> the path of a lockbot spec with that lock (a dict, or None)."""
    (tmp_path / "lockbot.urdf").write_text(URDF)

    def write(lock, name="lockbot.yaml"):
        path = tmp_path / name
        path.write_text(_spec_text(lock))
        return path
    return write


@pytest.fixture(scope="module")
def tp():
    """support.pinref (Pinocchio's model, PinArm and the checks of test_pinocchio), for
    the tests marked pinocchio."""
    from support import pinref
    return pinref


def _err(a, b):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return np.linalg.norm(a.reshape(b.shape) - b) / max(np.linalg.norm(b), 1.0)


def _compare(spec_path, pin, seed, count=8):
    """Largest relative error of impgen's fk, J, I, C + S and S (symbolic and reference)
    against the Pinocchio model ``pin`` at random states; asserts each is within RTOL."""
    md = model_mod.build(spec_mod.load(spec_path))
    fns = quantities(md)
    worst = 0.0
    for q, qd in states(np.random.default_rng(seed), md.n, count):
        x = pin.at(q, qd)
        p, R = fns["fk"](q)
        checks = [
            ("fk position", vec(p), x["p"]), ("fk rotation", np.array(R), x["R"]),
            ("J", np.array(fns["J"](q)), x["J"][:md.m]),  # position task: linear rows
            ("I", np.array(fns["I"](q)), x["I"]),
            ("C + S", vec(fns["C"](q, qd)) + vec(fns["S"](q)), x["CS"]),
            ("S", vec(fns["S"](q)), x["S"]),
            ("reference I", reference.mass_matrix(md, q), x["I"]),
            ("reference S", reference.gravity_torque(md, q), x["S"]),
            ("reference fk", reference.tool_frame(md, q)[:3, :4],
             np.column_stack([x["R"], x["p"]])),
        ]
        for quantity, ours, theirs in checks:
            err = _err(ours, theirs)
            assert err <= RTOL, (spec_path.name, quantity, err)
            worst = max(worst, err)
    return worst


# ---------------------------------------------------------------- the small arm


@pytest.mark.pinocchio
def test_lockbot_matches_pinocchio_reduced_model(lockbot, tp):
    _compare(lockbot(LOCK), tp.Pin(lockbot(LOCK)), seed=41)
    # other positions, the continuous joint past π, the slide at its lower limit
    other = {"grip": -0.9, "slide": 0.0, "knob_joint": -4.0, "grip2": 0.55}
    _compare(lockbot(other, "other.yaml"), tp.Pin(lockbot(other, "other.yaml")), seed=42)


@pytest.mark.pinocchio
def test_lockbot_locks_change_the_dynamics(lockbot, tp):
    """The locks move mass that Pinocchio sees: without them (or with other positions)
    I(q) and S(q) differ from the locked model's by far more than the tolerance."""
    locked, unlocked = tp.Pin(lockbot(LOCK)), tp.Pin(lockbot(None, "none.yaml"))
    other = dict(LOCK, grip=-0.5, grip2=0.35, slide=0.0, knob_joint=0.5)
    moved = tp.Pin(lockbot(other, "other.yaml"))
    for q, qd in states(np.random.default_rng(43), 3, 4):
        x = locked.at(q, qd)
        for pin in (unlocked, moved):
            y = pin.at(q, qd)
            assert _err(y["I"], x["I"]) > 1e-4 and _err(y["S"], x["S"]) > 1e-3


def test_mimic_joint_follows_its_leader(lockbot):
    """grip2 (mimic of grip, multiplier -0.5, offset 0.1) left out of the lock follows grip:
    the model is that of the lock listing it at -0.5·grip + 0.1."""
    listed = spec_mod.load(lockbot(LOCK))
    follows = spec_mod.load(lockbot({k: v for k, v in LOCK.items() if k != "grip2"}, "f.yaml"))
    for a, b in zip(listed.joints, follows.joints):
        assert a.placement == b.placement
        ia, ib = a.inertial, b.inertial
        # -0.5·0.5 + 0.1 is -0.15 to within one rounding
        assert ia.mass == ib.mass and np.allclose(ia.com, ib.com, rtol=0, atol=1e-15)
        assert np.allclose(ia.inertia, ib.inertia, rtol=0, atol=1e-15)
    # and grip2 was merged: the hand's link carries f2's 0.15 kg (and f1's, pad's, tip's)
    assert np.isclose(follows.joints[2].inertial.mass, 0.4 + 0.3 + 0.2 + 0.05 + 0.04 + 0.15)


def test_chain_records_what_it_locked(tmp_path):
    path = tmp_path / "lockbot.urdf"
    path.write_text(URDF)
    _, ch = load_chain(path, "base", "tip", lock={"grip": 0.5, "slide": 0.03})
    assert [(n, v, lead) for n, v, lead in ch.locked] == [
        ("grip", 0.5, None), ("slide", 0.03, None), ("grip2", -0.5 * 0.5 + 0.1, "grip")]
    assert ch.links[2] == ("l3", "tip", "hand", "f1 (grip locked at 0.5 rad)",
                           "f2 (grip2 locked at -0.15 rad)", "f1pad",
                           "f1tip (slide locked at 0.03 m)")
    assert ch.ignored == ("knob and below (0.3 kg), below movable joint 'knob_joint' off the "
                          "chain", "dangle and below (0.1 kg), below movable joint "
                          "'dangle_joint' off the chain")


def _line(text, marker):
    return next(i for i, line in enumerate(text.splitlines(), 1) if marker in line)


# (lock, the entry whose line is reported, message regex)
BAD = [
    ({"gripp": 0.1}, "gripp", r"no joint 'gripp' in the URDF \(did you mean 'grip' or 'grip2'"
     r"\?\); its movable joints off the chain: grip, slide, dangle_joint, grip2, knob_joint, "
     r"stand_joint"),
    ({"j2": 0.1}, "j2", r"joint 'j2' is on the chain from base to tip: its position is the "
     r"arm's q, it cannot be locked"),
    ({"pad_fixed": 0.0}, "pad_fixed", r"joint 'pad_fixed' is fixed"),
    ({"tip_fixed": 0.0}, "tip_fixed", r"joint 'tip_fixed' is fixed"),
    ({"grip": 1.5}, "grip", r"1.5 rad is outside the limits \[-1, 1\] of joint 'grip' "
     r"\(URDF line \d+\)"),
    ({"grip": 0.5, "slide": -0.01}, "slide", r"-0.01 m is outside the limits \[0, 0.05\]"),
    ({"grip": "open"}, "grip", r"expected a number, got str 'open'"),
    ({"grip": 1e6}, "grip", r"magnitude must be at most 1000"),
    ({"grip2": 0.1}, "grip2", r"mimic joint 'grip2' follows joint 'grip' \(URDF line \d+\), "
     r"which is not locked: lock it too"),
    ({"grip": 0.5, "grip2": 0.1}, "grip2", r"mimic joint 'grip2' follows 'grip' \(URDF line "
     r"\d+\): its position is -0.5·grip \+ 0.1 = -0.15 rad, not 0.1; leave it out"),
    ({"slide": 0.01}, "slide", r"joint 'slide' hangs below movable joint 'grip' off the "
     r"chain, which is not locked: lock it too"),
    ({"stand_joint": 0.2}, "stand_joint", r"joint 'stand_joint' does not move with the arm "
     r"\(it hangs from link 'base', fixed to the base 'base' or not below it\)"),
]


@pytest.mark.parametrize("lock, key, message", BAD, ids=[str(b[0]) for b in BAD])
def test_bad_lock_is_refused_at_its_line(lockbot, lock, key, message):
    path = lockbot(lock)
    text = path.read_text()
    with pytest.raises(SpecError) as exc:
        spec_mod.load(path)
    e = exc.value
    assert (e.file, e.line, e.key) == (str(path), _line(text, f"  {key}:"), f"lock.{key}"), e
    assert re.search(message, e.message), e.message


def test_follower_outside_its_limits_is_refused(lockbot):
    """grip = -1 is within grip's limits, but grip2 would follow to 0.6: fine (within ±1);
    with offset 0.8 it would follow to 1.3, outside, reported at the leader's entry."""
    path = lockbot({"grip": -1.0})
    spec_mod.load(path)  # 0.6 rad: within grip2's limits
    urdf = path.parent / "lockbot.urdf"
    urdf.write_text(URDF.replace('offset="0.1"', 'offset="0.8"'))
    with pytest.raises(SpecError, match=r"\[lock.grip\] mimic joint 'grip2' follows it to "
                                        r"-0.5·grip \+ 0.8 = 1.3 rad: 1.3 rad is outside the "
                                        r"limits \[-1, 1\] of joint 'grip2'") as exc:
        spec_mod.load(path)
    assert exc.value.line == _line(path.read_text(), "  grip:")


def test_lock_shapes_refused(lockbot, tmp_path):
    path = lockbot(None)
    for extra, key, message in [("lock: [grip]\n", "lock", "expected a mapping"),
                                ("lock: {1: 0.5}\n", "lock[1]", "expected a joint name")]:
        text = _spec_text(None) + extra
        path.write_text(text)
        with pytest.raises(SpecError, match=message) as exc:
            spec_mod.load(path)
        assert (exc.value.line, exc.value.key) == (text.count("\n"), key)
    # lock without urdf
    text = ("name: a\ngravity: [0, 0, -9.81]\ntask: planar\nimpedance: {M: 1.0, B: 1.0, "
            "K: 1.0}\njoints:\n  - {type: revolute, link: {mass: 1.0, com: [0.1, 0, 0]}}\n"
            "lock: {j: 0.1}\n")
    with pytest.raises(SpecError, match=r"\[lock\] 'lock' needs 'urdf'") as exc:
        spec_mod.loads(text, "x.yaml")
    assert exc.value.line == 7
    # a floating joint off the chain cannot be locked (one number is no pose)
    (tmp_path / "lockbot.urdf").write_text(URDF.replace('name="knob_joint" type="continuous"',
                                                        'name="knob_joint" type="floating"'))
    path = lockbot({"knob_joint": 0.1})
    with pytest.raises(SpecError, match=r"floating joint 'knob_joint' cannot be locked"):
        spec_mod.load(path)


def test_the_hash_covers_the_lock(lockbot):
    a = spec_mod.load(lockbot({"grip": 0.5}, "a.yaml"))
    b = spec_mod.load(lockbot({"grip": 0.4}, "b.yaml"))
    assert a.sha256 != b.sha256
    assert a.joints[2].inertial != b.joints[2].inertial


# ---------------------------------------------------------------- impgen import --lock


def test_import_lock_round_trip(lockbot, tmp_path, capsys):
    """``impgen import --lock`` inlines the same joints as a ``urdf:`` spec with ``lock:``,
    and writes that ``lock:`` (every lock merged, the followed mimic joint included)."""
    urdf = tmp_path / "lockbot.urdf"
    out = tmp_path / "imported.yaml"
    assert main(["import", str(urdf), "--base", "base", "--tip", "tip", "--lock", "grip=0.5",
                 "--lock=slide=0.03", "--lock", "knob_joint=-4.0", "-o", str(out)]) == 0
    text = out.read_text()
    line = next(l for l in text.splitlines() if l.startswith("# lock: "))
    recorded = yaml.safe_load(line[2:])["lock"]
    assert recorded == {"grip": 0.5, "slide": 0.03, "grip2": -0.5 * 0.5 + 0.1,
                        "knob_joint": -4.0}
    assert "# (grip2 follows grip: a mimic joint.)" in text
    assert "# Not modelled: dangle and below (0.1 kg)" in text and "--lock JOINT=VALUE" in text
    imported = spec_mod.load(out)
    direct = spec_mod.load(lockbot(recorded, "direct.yaml"))
    assert imported.joints == direct.joints and imported.tool == direct.tool
    # what was written is what the chain computed, number for number
    md_a, md_b = model_mod.build(imported), model_mod.build(direct)
    for a, b in zip(md_a.bodies, md_b.bodies):
        for field in ("origin", "axis", "com", "inertia"):
            assert np.array_equal(getattr(a, field), getattr(b, field)), (a.name, field)
        assert a.mass == b.mass


def test_import_lock_errors(tmp_path, capsys):
    urdf = tmp_path / "lockbot.urdf"
    urdf.write_text(URDF)
    args = ["import", str(urdf), "--base", "base", "--tip", "tip"]
    # a negative value needs no '='; the position reaches the limit check
    assert main(args + ["--lock", "grip=-0.3"]) == 0
    assert "# lock: {grip: -0.3, grip2: 0.25}" in capsys.readouterr().out
    for bad in ("grip", "grip=", "=0.1", "grip=abc", "grip=nan", "grip=1e9"):
        with pytest.raises(SystemExit) as exc:
            main(args + ["--lock", bad])
        err = capsys.readouterr().err
        assert exc.value.code == 2 and f"argument --lock: invalid lock {bad!r}: expected " \
            "NAME=VALUE" in err and "Traceback" not in err, err
    assert main(args + ["--lock", "gripp=0.1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {urdf}: --lock gripp: no joint 'gripp' in the URDF (did "
                          "you mean 'grip' or 'grip2'?)"), err
    assert main(args + ["--lock", "grip=0.1", "--lock", "grip=0.2"]) == 2
    assert "--lock grip is given twice" in capsys.readouterr().err
    assert main(args + ["--lock", "j1=0.1"]) == 2
    assert "--lock j1: joint 'j1' is on the chain" in capsys.readouterr().err


# ---------------------------------------------------------------- the Panda

PANDA_URDF = "pkg://example-robot-data/robots/panda_description/urdf/panda.urdf"
FINGERS = ("panda_finger_joint1", "panda_finger_joint2")


def _panda_spec(folder, opening, name="panda_locked", fingers=FINGERS):
    """specs/panda.yaml with ``lock`` of ``fingers`` at ``opening`` (m), as ``name``."""
    try:
        resolve(PANDA_URDF, ".")
    except ValueError:
        pytest.skip("example-robot-data is not installed")
    lock = "lock: {" + ", ".join(f"{f}: {opening!r}" for f in fingers) + "}\n"
    return variant(folder, "panda", name, [("tip: panda_hand\n", "tip: panda_hand\n" + lock)])


@pytest.fixture(scope="module")
def locked_panda(tmp_path_factory, tp):
    """The PinArm of the Panda with both fingers locked open (0.04 m), its generated C
    compiled into a temporary folder; named panda for the Panda's near-singular states."""
    folder = tmp_path_factory.mktemp("panda_locked")
    path = _panda_spec(folder, 0.04)
    compile_spec(path, folder / "gen")
    return tp.PinArm(path, load(folder / "gen"), name="panda")


@pytest.mark.slow
@pytest.mark.pinocchio
@pytest.mark.cc
def test_locked_panda_quantities_match_pinocchio(locked_panda, tp):
    """fk, J, J̇·qd, I(q), C + S, friction (test_pinocchio's checks) and S(q), and the
    reference on the same model, against the reduced model, at random and near-singular
    states."""
    arm = locked_panda
    tp.check_quantities(arm)
    _compare(arm.path, arm.pin, seed=44)
    # the fingers are in: the hand's link carries panda_link7 + hand + 2 x 0.015 kg
    assert np.isclose(arm.spec.joints[-1].inertial.mass, 0.735522 + 0.73 + 0.03)


@pytest.mark.slow
@pytest.mark.pinocchio
@pytest.mark.cc
def test_locked_panda_laws_match_pinocchio(locked_panda, tp):
    """Every generated law (impedance with its null space included, through the C) against
    the law written out on Pinocchio's reduced model (pinref.pin_law), with the
    generated mobility and forward dynamics."""
    tp.check_laws(locked_panda)


@pytest.mark.slow
@pytest.mark.pinocchio
@pytest.mark.cc
def test_locked_fingers_change_the_panda(locked_panda, tp, tmp_path):
    """The locked fingers (2 x 0.015 kg) change I(q) and S(q) by far more than the
    tolerance, so a model that dropped them would fail above; and the finger opening
    changes I(q) as Pinocchio says. It leaves S(q) alone, in both: the fingers open
    symmetrically (mimic, axes ±y), so their combined centre of mass stays put."""
    opened = locked_panda.pin
    dropped = tp.Pin(ROOT / "specs" / "panda.yaml")
    closed_path = _panda_spec(tmp_path, 0.0, "panda_closed")
    closed = tp.Pin(closed_path)
    md = model_mod.build(spec_mod.load(closed_path))
    rng = np.random.default_rng(45)
    for q, qd in states(rng, 7, 6):
        x, y, z = opened.at(q, qd), dropped.at(q, qd), closed.at(q, qd)
        # 30 g at about 0.1-0.8 m from the joints: 1e-4 to 1e-2 of I and S
        assert _err(y["I"], x["I"]) > 1e-5 and _err(y["S"], x["S"]) > 1e-4
        # opening by 2 x 4 cm: 2·0.015·0.04² = 4.8e-5 kg·m² about the wrist joints
        assert _err(z["I"], x["I"]) > 1e-6
        assert _err(z["S"], x["S"]) < 1e-14
        # impgen's closed-finger model follows Pinocchio's closed one, not the open one
        ours = reference.mass_matrix(md, q)
        assert _err(ours, z["I"]) <= RTOL < _err(ours, x["I"])
        assert _err(reference.gravity_torque(md, q), z["S"]) <= RTOL
    _compare(closed_path, closed, seed=46, count=4)


@pytest.mark.slow
def test_panda_leader_alone_locks_both_fingers(tmp_path):
    """panda_finger_joint2 is a mimic of panda_finger_joint1 (multiplier 1, offset 0): the
    lock of the leader alone gives the very same spec joints as listing both."""
    both = spec_mod.load(_panda_spec(tmp_path, 0.04))
    leader = spec_mod.load(_panda_spec(tmp_path, 0.04, "panda_leader", FINGERS[:1]))
    assert leader.joints == both.joints and leader.tool == both.tool


@pytest.mark.slow
def test_panda_import_lock_round_trip(tmp_path):
    """``impgen import --lock`` of both fingers: the emitted spec loads to the hand-written
    one's joints and tool frame exactly."""
    hand = spec_mod.load(_panda_spec(tmp_path, 0.04))
    out = tmp_path / "imported.yaml"
    urdf = resolve(PANDA_URDF, ".")
    assert main(["import", str(urdf), "--base", "panda_link0", "--tip", "panda_hand",
                 "--lock", f"{FINGERS[0]}=0.04", "--lock", f"{FINGERS[1]}=0.04",
                 "-o", str(out)]) == 0
    text = out.read_text()
    assert "# lock: {panda_finger_joint1: 0.04, panda_finger_joint2: 0.04}\n" in text
    assert "Not modelled" not in text
    imported = spec_mod.load(out)
    assert imported.joints == hand.joints and imported.tool == hand.tool


@pytest.mark.slow  # compiles the lockbot
def test_header_and_manifest_state_the_locks(lockbot, tmp_path):
    """The generated header and manifest name every locked joint and its position, the
    mimic follower with its leader (the model they were compiled with)."""
    import json

    from impgen.__main__ import main

    spec = spec_mod.load(lockbot({k: v for k, v in LOCK.items() if k != "grip2"}))
    out = tmp_path / "out"
    assert main(["compile", str(spec.file), "-o", str(out)]) == 0
    manifest = json.loads((out / "lockbot.json").read_text())
    got = {e["joint"]: (e["position"], e.get("follows")) for e in manifest["locked_joints"]}
    assert got == {"grip": (0.5, None), "slide": (0.03, None), "knob_joint": (2.0, None),
                   "grip2": (-0.5 * 0.5 + 0.1, "grip")}
    top = (out / "lockbot.h").read_text().split("*/")[0]
    flat = " ".join(line.lstrip(" *") for line in top.splitlines())
    for name, (value, leader) in got.items():
        assert f"{name} at {value!r}" + (f" (follows {leader})" if leader else "") in flat
    # a spec without lock says nothing of it
    plain = json.loads((ROOT / "generated" / "ur5" / "ur5.json").read_text())
    assert "locked_joints" not in plain
