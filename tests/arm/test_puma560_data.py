"""Data checks for specs/puma560.yaml (Corke's mdl_puma560 link parameters).

The DH table, masses and inertials are written out here again from the source and the
forward kinematics is recomputed with plain numpy products of classic DH matrices
Rz(theta)·Tz(d)·Tx(a)·Rx(alpha), independent of impgen.arm.model.
"""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from impgen import law
from impgen.arm import model
from impgen.spec import read as spec

SPEC = Path(__file__).resolve().parents[2] / "specs" / "puma560.yaml"

# mdl_puma560 (RTB for MATLAB, params of 8/95): classic DH rows (a, alpha, d, theta offset).
DH_TABLE = [
    (0.0, np.pi / 2, 0.0, 0.0),
    (0.4318, 0.0, 0.0, 0.0),
    (0.0203, -np.pi / 2, 0.15005, 0.0),
    (0.0, np.pi / 2, 0.4318, 0.0),
    (0.0, -np.pi / 2, 0.0, 0.0),
    (0.0, 0.0, 0.0, 0.0),
]
MASSES = [0.0, 17.4, 4.8, 0.82, 0.34, 0.09]
COMS = [
    (0.0, 0.0, 0.0),
    (-0.3638, 0.006, 0.2275),
    (-0.0203, -0.0141, 0.070),
    (0.0, 0.019, 0.0),
    (0.0, 0.0, 0.0),
    (0.0, 0.0, 0.032),
]
# Published principal moments (Ixx, Iyy, Izz) about the COM, DH frame i; products are zero.
PUBLISHED_I = [
    (0.0, 0.35, 0.0),
    (0.13, 0.524, 0.539),
    (0.066, 0.086, 0.0125),
    (0.0018, 0.0013, 0.0018),
    (0.0003, 0.0004, 0.0003),
    (0.00015, 0.00015, 0.00004),
]
# The spec's physically realisable completions (documented in the spec header).
SPEC_I = list(PUBLISHED_I)
SPEC_I[0] = (0.175, 0.35, 0.175)
SPEC_I[2] = (0.0735, 0.086, 0.0125)
DEG = np.pi / 180
LIMITS_DEG = [(-160, 160), (-45, 225), (-225, 45), (-110, 170), (-100, 100), (-266, 266)]

Q_OTHER = np.array([0.3, -0.7, 1.1, -0.4, 0.9, 2.0])


def _rz(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _rx(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[1.0, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])


def _tz(d):
    t = np.eye(4)
    t[2, 3] = d
    return t


def _tx(a):
    t = np.eye(4)
    t[0, 3] = a
    return t


def _dh(a, alpha, d, theta):
    return _rz(theta) @ _tz(d) @ _tx(a) @ _rx(alpha)


def _fk_by_hand(q):
    t = np.eye(4)
    for (a, alpha, d, offset), qi in zip(DH_TABLE, q):
        t = t @ _dh(a, alpha, d, offset + qi)
    return t


@pytest.fixture(scope="module")
def loaded():
    s = spec.load(SPEC)
    m = model.build(s)
    return s, m, law.quantities(m)


def _fk(quantities, q):
    p, R = quantities["fk"](np.asarray(q, dtype=float))
    return np.array(p).ravel(), np.array(R)


def test_spec_matches_source_table(loaded):
    s, _, _ = loaded
    assert s.n == 6 and s.task == "pose"
    assert s.gravity == (0.0, 0.0, -9.81)
    assert s.tool.xyz == (0.0, 0.0, 0.0) and s.tool.rpy == (0.0, 0.0, 0.0)
    for i, joint in enumerate(s.joints):
        p = joint.placement
        assert joint.type == "revolute"
        assert p.convention == "classic"
        assert (p.a, p.alpha, p.d, p.theta) == pytest.approx(DH_TABLE[i], abs=1e-15)
        assert joint.inertial.mass == MASSES[i]
        assert joint.inertial.com == COMS[i]
        np.testing.assert_array_equal(np.array(joint.inertial.inertia), np.diag(SPEC_I[i]))
        assert joint.friction.viscous == 0.0 and joint.friction.coulomb == 0.0
        lo, hi = LIMITS_DEG[i]
        assert joint.limits.lower == pytest.approx(lo * DEG, abs=1e-15)
        assert joint.limits.upper == pytest.approx(hi * DEG, abs=1e-15)


def test_total_mass(loaded):
    s, m, _ = loaded
    source_total = 0.0 + 17.4 + 4.8 + 0.82 + 0.34 + 0.09  # = 23.45 kg
    assert sum(j.inertial.mass for j in s.joints) == pytest.approx(source_total, abs=1e-12)
    assert sum(b.mass for b in m.bodies) == pytest.approx(source_total, abs=1e-12)
    assert source_total == pytest.approx(23.45, abs=1e-12)


def test_fk_at_zero(loaded):
    _, _, qs = loaded
    p, R = _fk(qs, np.zeros(6))
    hand = _fk_by_hand(np.zeros(6))
    np.testing.assert_allclose(p, hand[:3, 3], rtol=0, atol=1e-12)
    np.testing.assert_allclose(R, hand[:3, :3], rtol=0, atol=1e-12)
    # Closed form at qz: (a2 + a3, -d3, d4), base orientation.
    np.testing.assert_allclose(p, [0.4318 + 0.0203, -0.15005, 0.4318], rtol=0, atol=1e-12)
    np.testing.assert_allclose(R, np.eye(3), rtol=0, atol=1e-12)


@pytest.mark.parametrize("q", [Q_OTHER, np.array([0.0, np.pi / 4, np.pi, 0.0, np.pi / 4, 0.0])],
                         ids=["generic", "qn"])
def test_fk_other_configuration(loaded, q):
    _, _, qs = loaded
    p, R = _fk(qs, q)
    hand = _fk_by_hand(q)
    np.testing.assert_allclose(p, hand[:3, 3], rtol=0, atol=1e-12)
    np.testing.assert_allclose(R, hand[:3, :3], rtol=0, atol=1e-12)


def test_inertia_completions_only_touch_joint1_inertia(loaded):
    """With the published (unrealisable) tensors the joint-space inertia differs from the
    spec's only in I[0,0], by 0 .. 0.0075 kg·m², and gravity torques are identical."""
    _, m, qs = loaded
    bodies = []
    for i, body in enumerate(m.bodies):
        # Body inertia is stored in the joint frame; DH frame i is reached from it by the
        # fixed part Rz(theta)·Tz(d)·Tx(a)·Rx(alpha) (theta offset 0, joint motion excluded).
        a, alpha, d, offset = DH_TABLE[i]
        rot = _dh(a, alpha, d, offset)[:3, :3]
        published = rot @ np.diag(PUBLISHED_I[i]) @ rot.T
        bodies.append(dataclasses.replace(body, inertia=published))
    qp = law.quantities(dataclasses.replace(m, bodies=tuple(bodies)))
    rng = np.random.default_rng(560)
    for q in [np.zeros(6), Q_OTHER, *rng.uniform(-np.pi, np.pi, size=(5, 6))]:
        diff = np.array(qs["I"](q)) - np.array(qp["I"](q))
        d00 = diff[0, 0]
        diff[0, 0] = 0.0
        np.testing.assert_allclose(diff, 0.0, rtol=0, atol=1e-12)
        assert -1e-12 <= d00 <= 0.0075 + 1e-12
        np.testing.assert_allclose(np.array(qs["S"](q)), np.array(qp["S"](q)), rtol=0,
                                   atol=1e-12)
