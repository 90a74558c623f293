"""impgen.spec.sampling: the joint ranges (a missing limit one full turn, or 0.4 m, beyond
the other; ±half of that without both), the nominal and random states within them, the
command ranges (an open side max(|default|, 1) beyond the default) and the random inputs,
each against numbers written out by hand from docs/spec.md, "Where the checks look"."""

import math
from dataclasses import replace

import numpy as np
import pytest

from support.cases import ROOT
from impgen.contracts import JointKind, Task
from impgen.errors import ImpgenError
from impgen.spec import read as spec_mod, sampling
from impgen.spec.description import Command, Limits, NullSpace

PI = math.pi


def _arm(limits, kinds=None, **changes):
    """planar2 with its joints given ``limits`` ((lower, upper) pairs, None: missing) and
    ``kinds`` (JointKind per joint); other Spec fields from ``changes``."""
    spec = spec_mod.load(ROOT / "specs" / "planar2.yaml")
    joint = spec.joints[0]
    kinds = kinds or [JointKind.REVOLUTE] * len(limits)
    joints = tuple(replace(joint, name=f"j{i}", type=kind, limits=Limits(lo, hi))
                   for i, ((lo, hi), kind) in enumerate(zip(limits, kinds)))
    return replace(spec, joints=joints, **changes)


def test_joint_ranges_fill_a_missing_limit_one_way():
    R, P = JointKind.REVOLUTE, JointKind.PRISMATIC
    spec = _arm([(-1.0, 2.0), (None, None), (0.5, None), (None, -4.0), (None, None),
                 (0.1, None), (-0.3, 0.2)], [R, R, R, R, P, P, P])
    lower, upper = sampling.joint_ranges(spec)
    assert lower.tolist() == [-1.0, -PI, 0.5, -4.0 - 2 * PI, -0.2, 0.1, -0.3]
    assert upper.tolist() == [2.0, PI, 0.5 + 2 * PI, -4.0, 0.2, 0.1 + 0.4, 0.2]
    assert sampling.middle(spec) == pytest.approx([0.5, 0.0, 0.5 + PI, -4.0 - PI, 0.0,
                                                    0.3, -0.05], abs=1e-15)
    assert sampling.middle(spec)[[1, 4]].tolist() == [0.0, 0.0]  # exactly: no limits


def test_nominal_q_in_order_distinct_and_within_the_ranges():
    spec = _arm([(None, None), (None, None)])
    assert [q.tolist() for q in sampling.nominal_q(spec)] == [[0.0, 0.0], [0.5, 0.5]]
    spec = _arm([(0.2, 1.0), (None, -1.0)], kinds=[JointKind.REVOLUTE, JointKind.PRISMATIC])
    got = sampling.nominal_q(spec)
    assert len(got) == 3
    for q, want in zip(got, [[0.2, -1.0], [0.6, -1.2], [0.5, -1.0]]):
        assert q.tolist() == pytest.approx(want, abs=1e-15)
    ns = NullSpace(np.eye(2), np.eye(2), (0.3, 0.0))
    spec = _arm([(None, None), (None, None)], null_space=ns)
    assert [q.tolist() for q in sampling.nominal_q(spec)] == [[0.3, 0.0], [0.0, 0.0],
                                                               [0.5, 0.5]]


def test_random_q_uniform_within_the_ranges_and_accepted():
    spec = _arm([(-1.0, 2.0), (0.5, None)])
    q = sampling.random_q(spec, np.random.default_rng(0), 2000)
    assert q.shape == (2000, 2)
    assert q[:, 0].min() >= -1.0 and q[:, 0].max() <= 2.0
    assert q[:, 1].min() >= 0.5 and q[:, 1].max() <= 0.5 + 2 * PI
    assert q[:, 0].max() > 1.9 and q[:, 1].max() > 0.5 + 2 * PI - 0.1  # the whole range
    q = sampling.random_q(spec, np.random.default_rng(0), 50, accept=lambda q: q[0] > 1.5)
    assert q[:, 0].min() > 1.5
    with pytest.raises(ImpgenError, match="fewer than 1 in 100"):
        sampling.random_q(spec, np.random.default_rng(0), 5, accept=lambda q: False)


def test_command_ranges_widen_an_open_side_by_the_default_or_one():
    cmds = (Command("a", 3.0, 0.0, 4.0), Command("b", -5.0), Command("c", 0.25, low=0.0),
            Command("d", 2.0, high=2.5))
    spec = _arm([(None, None), (None, None)], commands=cmds)
    low, high = sampling.command_ranges(spec)
    assert low.tolist() == [0.0, -10.0, 0.0, 0.0]
    assert high.tolist() == [4.0, 0.0, 1.25, 2.5]
    samples = sampling.command_samples(spec, count=40)
    assert samples[0].tolist() == [3.0, -5.0, 0.25, 2.0]  # the defaults first
    assert [s.tolist() for s in samples[1:5]] == [[0.0, -5.0, 0.25, 2.0], [4.0, -5.0, 0.25, 2.0],
                                                 [3.0, -5.0, 0.0, 2.0], [3.0, -5.0, 0.25, 2.5]]
    rand = np.array(samples[5:])
    assert rand.shape == (40, 4) and np.all(rand >= low) and np.all(rand <= high)
    assert all(np.array_equal(a, b) for a, b in zip(samples, sampling.command_samples(spec, 40)))
    c = sampling.random_commands(spec, np.random.default_rng(1), 500)
    assert c.shape == (500, 4) and np.all(c >= low) and np.all(c <= high)
    none = _arm([(None, None), (None, None)])
    assert [s.tolist() for s in sampling.command_samples(none)] == [[]]


def _angle(q1, q2):
    """Rotation angle between unit quaternions (w, x, y, z) rows."""
    return 2 * np.arccos(np.minimum(np.abs(np.sum(q1 * q2, axis=1)), 1.0))


def test_near_x0_moves_by_the_documented_amounts():
    rng = np.random.default_rng(2)
    x = np.hstack([rng.uniform(-1, 1, (400, 3)), np.tile([1.0, 0, 0, 0], (400, 1))])
    x[:, 3:] = sampling.near_x0(Task.POSE, x, rng)[:, 3:]  # random unit orientations
    reach = np.linalg.norm(x[:, :3], axis=1).max()
    x0 = sampling.near_x0(Task.POSE, x, rng)
    assert np.abs(x0[:, :3] - x[:, :3]).max() <= 0.05 * reach
    assert np.allclose(np.linalg.norm(x0[:, 3:], axis=1), 1.0, rtol=0, atol=1e-15)
    angle = _angle(x0[:, 3:], x[:, 3:])
    assert angle.max() <= 0.3 + 1e-12 and angle.max() > 0.29
    planar = np.hstack([rng.uniform(-1, 1, (400, 2)), rng.uniform(-3, 3, (400, 1))])
    x0 = sampling.near_x0(Task.PLANAR_POSE, planar, rng)
    assert np.abs(x0[:, 2] - planar[:, 2]).max() <= 0.3


def test_random_gains_are_spd_within_a_factor_two():
    scale = np.array([1.0, 10.0, 100.0])
    mats = sampling.random_gains(np.random.default_rng(3), scale, 200).reshape(200, 3, 3)
    assert np.allclose(mats, np.swapaxes(mats, 1, 2), rtol=0, atol=1e-12)
    eig = np.linalg.eigvalsh(mats)  # ascending; the three factor-2 bands do not overlap
    assert np.all(eig >= 0.5 * scale * (1 - 1e-12)) and np.all(eig <= 2 * scale * (1 + 1e-12))


def test_random_inputs_every_input_rounded_as_asked():
    cmds = (Command("k", 1.0, 0.0, 4.0),)
    spec = _arm([(None, None), (None, None)], commands=cmds)
    spec = replace(spec, impedance=replace(spec.impedance, runtime=("K",)))
    seen = []

    def x_of(q, qd):
        seen.append(q.copy())
        return np.column_stack([np.cos(q[:, 0]), np.sin(q[:, 0])])

    def r32(a):
        return np.asarray(a, dtype=np.float32).astype(np.float64)

    values = sampling.random_inputs(spec, np.random.default_rng(4), 30, x_of, rounding=r32)
    assert {k: v.shape for k, v in values.items()} == {
        "q": (30, 2), "qd": (30, 2), "x0": (30, 2), "v0": (30, 2), "f_int": (30, 2),
        "tau": (30, 2), "K": (30, 4), "c": (30, 1)}
    for v in values.values():
        assert np.array_equal(v, r32(v))  # float32 values
    assert np.array_equal(seen[0], values["q"])  # X(q) of the rounded q
    assert np.abs(values["qd"]).max() <= 1 and np.abs(values["v0"]).max() <= 0.2
    assert np.all(values["c"] >= 0) and np.all(values["c"] <= 4)
