"""Kinematic and inertial model of a serial arm, built from a :class:`~impgen.spec.Spec`.

Link i's frame is ``T_i = T_{i-1} · origin_i · motion(axis_i, q_i)`` with ``T_0`` the base
frame; ``motion`` rotates about (revolute) or translates along (prismatic) the unit
``axis_i``, given in link i's frame. Inertials and the tool frame are expressed in link
frames. DH parameters (classic or modified) are turned into this form exactly, so the rest
of impgen sees one kind of joint. Constants are folded by :mod:`impgen.exact` (the same bits
on every machine).
"""

from dataclasses import dataclass

import numpy as np

from .. import exact
from ..exact import cos_sin
from ..contracts import JointKind, Task
from ..spec.description import DH

__all__ = ["Body", "Model", "build", "transform", "rot_x", "rot_z"]


@dataclass(frozen=True)
class Body:
    """One joint and the link it moves; arrays are read-only float64."""

    name: str
    kind: JointKind
    origin: np.ndarray  # 4×4, joint frame in the parent link frame at q = 0
    axis: np.ndarray  # (3,), unit, link frame
    mass: float  # kg
    com: np.ndarray  # (3,), m, link frame
    inertia: np.ndarray  # 3×3, kg·m², about the centre of mass, link-frame axes
    viscous: float  # N·m·s/rad or N·s/m
    coulomb: float  # N·m or N
    eps: float  # rad/s or m/s, tanh smoothing of Coulomb friction

    def __post_init__(self):
        object.__setattr__(self, "kind", JointKind(self.kind))


@dataclass(frozen=True)
class Model:
    """A serial arm: bodies from the base, tool frame on the last link, gravity, task."""

    name: str
    bodies: tuple
    tool: np.ndarray  # 4×4, tool frame in the last link frame
    gravity: np.ndarray  # (3,), m/s², base frame
    task: Task

    def __post_init__(self):
        object.__setattr__(self, "task", Task(self.task))

    @property
    def n(self):
        return len(self.bodies)

    @property
    def m(self):
        return self.task.m


def _frozen(a):
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def transform(rot=None, xyz=(0.0, 0.0, 0.0)):
    """4×4 homogeneous transform from a rotation matrix and a translation."""
    t = np.eye(4)
    if rot is not None:
        t[:3, :3] = rot
    t[:3, 3] = xyz
    return t


def rot_x(angle, snap=0.0):
    c, s = cos_sin(angle, snap)
    return transform(np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]]))


def rot_z(angle, snap=0.0):
    c, s = cos_sin(angle, snap)
    return transform(np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]]))


def trans(x=0.0, y=0.0, z=0.0):
    return transform(xyz=(x, y, z))


def build(spec):
    """The :class:`Model` of ``spec``; DH joints become origin + z-axis placements."""
    bodies = []
    snap = spec.snap_angles
    carry = np.eye(4)  # fixed transform from the last link frame to the next joint's parent
    for joint in spec.joints:
        p = joint.placement
        post = np.eye(4)
        if isinstance(p, DH) and p.convention == "modified":
            # Craig: T = Rx(alpha)·Tx(a)·Rz(theta)·Tz(d); the joint moves theta or d.
            origin = exact.matmul(carry, rot_x(p.alpha, snap), trans(x=p.a),
                                  rot_z(p.theta, snap), trans(z=p.d))
            axis = np.array([0.0, 0.0, 1.0])
        elif isinstance(p, DH):
            # classic: T = Rz(theta)·Tz(d)·Tx(a)·Rx(alpha); motion about/along z comes first
            # (Rz and Tz commute), the rest is a fixed transform into DH frame i.
            origin = carry
            axis = np.array([0.0, 0.0, 1.0])
            post = exact.matmul(rot_z(p.theta, snap), trans(z=p.d), trans(x=p.a),
                                rot_x(p.alpha, snap))
        else:
            origin = exact.matmul(carry, exact.pose(p.xyz, p.rpy, snap))
            axis = np.array(p.axis)
        ine = joint.inertial
        rot = post[:3, :3]
        com = exact.matmul(rot, ine.com) + post[:3, 3]
        inertia = exact.congruence(rot, ine.inertia)
        bodies.append(Body(
            joint.name, joint.type, _frozen(origin),
            _frozen(axis), ine.mass, _frozen(com), _frozen(inertia),
            joint.friction.viscous, joint.friction.coulomb, joint.friction.eps))
        carry = post
    tool = exact.matmul(carry, exact.pose(spec.tool.xyz, spec.tool.rpy, snap))
    return Model(spec.name, tuple(bodies), _frozen(tool), _frozen(spec.gravity), spec.task)
