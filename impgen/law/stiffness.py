"""Eq. (4) stiffness control without inverse kinematics, eq. (7) damping control and their
sum: T = Jᵀ·K·(X0 − L(q)) (+ S(q)), T = Jᵀ·B·(V0 − J·qd)."""

import casadi as cs

from ..contracts import builds
from . import limits
from .function import Hold, hold_note

__all__ = ["stiffness", "damping", "stiffness_damping"]


def _gravity_note(spec):
    return "Gravity compensation S(q) is " + ("added." if spec.gravity_compensation
                                              else "not added.")


@builds("stiffness")
def stiffness(s):
    hold = Hold((), s.spec.gravity_compensation)
    return s.law("stiffness", limits.added(s, s.stiff + s.comp), s.x_status,
                 (s.comp + cs.SX.zeros(s.model.n, 1), hold),
                 notes=[_gravity_note(s.spec), hold_note(hold), *limits.notes(s.spec),
                        *s.gain_notes("K")])


@builds("damping")
def damping(s):
    hold = Hold(s.D, False)
    return s.law("damping", limits.added(s, s.damp), cs.SX(0), (s.brake, hold),
                 notes=[hold_note(hold), *limits.notes(s.spec), *s.gain_notes("B")])


@builds("stiffness_damping")
def stiffness_damping(s):
    hold = Hold(s.D, s.spec.gravity_compensation)
    return s.law("stiffness_damping", limits.added(s, s.stiff + s.damp + s.comp), s.x_status,
                 (s.comp + s.brake, hold),
                 notes=[_gravity_note(s.spec), hold_note(hold), *limits.notes(s.spec),
                        *s.gain_notes("KB")])
