"""The plant's building blocks as functions of their own, for controller writers who compose
a law themselves: I(q), the bias C + V + S, the gravity S, the task Jacobian J, G = J̇·qd
and the momentum observer's terms p and Cᵀ·qd − S − V, with the signs of eq. (14),
I·qdd + C(q, qd) + V(qd) + S(q) = tau + Jᵀ·f_int. Task quantities are in the base frame,
rows and units as the laws' V; of the forms :mod:`impgen.arm.dynamics` and
:mod:`impgen.arm.kinematics` give, the cheapest is kept."""

import casadi as cs

from ..arm import dynamics
from ..contracts import JointKind, Status, builds
from ..arm.kinematics import task_rows
from ..arm.linalg import cheapest
from . import choice
from .function import Arg, make

__all__ = ["mass_matrix", "bias", "gravity", "jacobian", "jacobian_dot_qd", "momentum_terms",
           "momentum_unit"]

_SIGNS = ("Signs as in forward_dynamics: I.qdd + C + V + S = tau + J'.f_int, so S(q) is the "
          "torque that holds the arm still against the spec's gravity.")


def _inertia_unit(model):
    """Unit of I_ij: kg*m^2 between revolute joints, kg between prismatic, kg*m mixed."""
    kinds = {b.kind for b in model.bodies}
    if kinds == {JointKind.REVOLUTE}:
        return "kg*m^2"
    if kinds == {JointKind.PRISMATIC}:
        return "kg"
    return "kg*m^2, kg*m or kg (revolute-revolute, mixed, prismatic-prismatic joint pairs)"


def _state(s, *names):
    return [s.sym[k] for k in names], [s.docs[k] for k in names]


@builds("mass_matrix")
def mass_matrix(s):
    """I(q) (n×n, symmetric positive definite), the form the laws use (choice.inertia)."""
    n = s.model.n
    ins, docs = _state(s, "q")
    # not named I: <complex.h> defines I as a macro, which would break the prototype
    doc = Arg("inertia", (n, n), _inertia_unit(s.model), "joint-space inertia I(q), "
              "symmetric positive definite, joints base to tip")
    return make(s.spec, "mass_matrix", ins, docs, [choice.inertia(s.arm).T], [doc],
                cs.SX(Status.OK))


@builds("bias")
def bias(s):
    """C(q, qd) + V(qd) + S(q) (n): inverse dynamics at qdd = 0 plus friction."""
    n = s.model.n
    ins, docs = _state(s, "q", "qd")
    h = dynamics.bias(s.arm, s.model, s.sym["qd"])
    doc = Arg("bias", (n,), s.docs["tau"].unit, "C(q, qd) + V(qd) + S(q): Coriolis and "
              "centrifugal torques (C(q, qd).qd in matrix form), joint friction and gravity, "
              "base to tip; tau = I.qdd + bias - J'.f_int")
    note = ("Includes friction V and gravity S whatever gravity_compensation says (that key "
            "chooses what the laws add, not what the arm is). " + _SIGNS)
    return make(s.spec, "bias", ins, docs, [h], [doc], cs.SX(Status.OK), notes=[note])


@builds("gravity")
def gravity(s):
    """S(q) (n), zero for a spec without gravity."""
    n = s.model.n
    ins, docs = _state(s, "q")
    doc = Arg("S", (n,), s.docs["tau"].unit, "gravity torques S(q) for the spec's gravity, "
              "base to tip: the tau that holds the arm at rest at q")
    return make(s.spec, "gravity", ins, docs, [s.S], [doc], cs.SX(Status.OK), notes=[_SIGNS])


def _rows_to_base(arm, A):
    """The task-row matrix A (m×k) of the Jacobian's frame, column by column in the base."""
    return cs.horzcat(*[arm.from_frame(A[:, j]) for j in range(A.shape[1])])


def _velocity_doc(s):
    """What V holds, as the laws' v0 says it (desired dropped)."""
    return s.docs["v0"].doc.replace("desired ", "")


@builds("jacobian")
def jacobian(s):
    """J(q) (m×n), the task rows of the tool point's geometric Jacobian, base frame."""
    m, n = s.model.m, s.model.n
    ins, docs = _state(s, "q")
    arm = s.arm
    J = cheapest([arm.J, _rows_to_base(arm, arm.J_frame)])
    doc = Arg("J", (m, n), f"({s.units['v']}) per ({s.docs['qd'].unit})",
              f"task Jacobian, V = J.qd with V the {_velocity_doc(s)} (the rows of endpoint's "
              "v and the laws' v0), columns base to tip")
    return make(s.spec, "jacobian", ins, docs, [J.T], [doc], cs.SX(Status.OK))


@builds("jacobian_dot_qd")
def jacobian_dot_qd(s):
    """G = J̇·qd (m): the tool point's acceleration at qdd = 0, without gravity, base frame."""
    m = s.model.m
    ins, docs = _state(s, "q", "qd")
    arm, task, qd = s.arm, s.model.task, s.sym["qd"]
    G = cheapest([task_rows(task, arm.tool_acceleration(qd)),
                  arm.from_frame(task_rows(task, arm.tool_acceleration(qd, in_frame=True)))])
    unit = ", ".join(u.replace("/s", "/s^2") for u in s.units["v"].split(", "))
    doc = Arg("G", (m,), unit, f"Jdot(q, qd).qd, the velocity-product part of dV/dt = J.qdd "
              f"+ G, V the {_velocity_doc(s)}")
    return make(s.spec, "jacobian_dot_qd", ins, docs, [G], [doc], cs.SX(Status.OK))


def momentum_unit(model):
    """Unit of p_i, per joint: N*m*s (revolute) or N*s (prismatic)."""
    units = [f"{b.kind.units[3]}*s" for b in model.bodies]
    return units[0] if len(set(units)) == 1 else ", ".join(units)


@builds("momentum_terms")
def momentum_terms(s):
    """p = I(q)·qd and Cᵀ(q, qd)·qd − S(q) − V(qd) (n each), by the momentum passes of
    :func:`impgen.arm.dynamics.momentum`: what a momentum observer integrates,
    ṗ = tau + (Cᵀ·qd − S − V) + tau_ext."""
    n = s.model.n
    ins, docs = _state(s, "q", "qd")
    p, ctqd = dynamics.momentum(s.arm, s.sym["qd"])
    rest = ctqd - s.S - dynamics.friction(s.model, s.sym["qd"])
    p_doc = Arg("p", (n,), momentum_unit(s.model), "generalized momentum I(q).qd, base to tip")
    rate_doc = Arg("p_rate", (n,), s.docs["tau"].unit, "C'(q, qd).qd - S(q) - V(qd), base to "
                   "tip: the rate of p but for the torques applied, dp/dt = tau + p_rate + "
                   "tau_ext (tau_ext = J'.f_int, the environment's)")
    note = ("For a momentum observer (De Luca and Mattone 2003): r = K_O.(p - p(0) - "
            "integral of (tau + p_rate + r) dt) tends to tau_ext with time constant 1/K_O. "
            "C' is the transpose of the Coriolis matrix (C(q, qd) = C.qd of eq. (14), "
            "Idot = C + C'); neither C nor I is formed. S and V whatever "
            "gravity_compensation says. " + _SIGNS)
    return make(s.spec, "momentum_terms", ins, docs, [p, rest], [p_doc, rate_doc],
                cs.SX(Status.OK), notes=[note])
