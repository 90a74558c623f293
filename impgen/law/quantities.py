"""The model's quantities as CasADi Functions, for tests and analysis."""

import casadi as cs

from ..arm import dynamics
from ..arm.kinematics import Arm, task_rows
from ..arm.linalg import ldl, ldl_solve
from . import choice
from .task import task_x

__all__ = ["quantities"]


def quantities(model):
    """CasADi Functions of the model's quantities, for tests and analysis.

    ``fk(q) -> (p, R)`` tool frame in the base; ``x(q)`` task coordinates; ``J(q)``;
    ``G(q, qd)`` = J̇·qd; ``I(q)``; ``C(q, qd)`` Coriolis/centrifugal torques; ``S(q)``
    gravity torques; ``V(qd)`` friction; ``qdd(q, qd, tau, f_int)`` forward dynamics
    (eq. 14).
    """
    n = model.n
    q, qd = cs.SX.sym("q", n), cs.SX.sym("qd", n)
    tau, f = cs.SX.sym("tau", n), cs.SX.sym("f_int", model.m)
    arm = Arm(model, q)
    Imat = choice.inertia(arm)
    C = dynamics.rnea(arm, qd, None, gravity=False)
    S = dynamics.rnea(arm, None, None)
    V = dynamics.friction(model, qd)
    G = task_rows(model.task, arm.tool_acceleration(qd))
    rhs = tau + cs.mtimes(arm.J.T, f) - C - V - S
    qdd = ldl_solve(ldl(Imat), rhs)
    opts = {"cse": True}
    return {
        "fk": cs.Function("fk", [q], [arm.p_tool, arm.R_tool], ["q"], ["p", "R"], opts),
        "x": cs.Function("x", [q], [task_x(model, arm)], ["q"], ["x"], opts),
        "J": cs.Function("J", [q], [arm.J], ["q"], ["J"], opts),
        "G": cs.Function("G", [q, qd], [G], ["q", "qd"], ["G"], opts),
        "I": cs.Function("I", [q], [Imat], ["q"], ["I"], opts),
        "C": cs.Function("C", [q, qd], [C], ["q", "qd"], ["C"], opts),
        "S": cs.Function("S", [q], [S], ["q"], ["S"], opts),
        "V": cs.Function("V", [qd], [V], ["qd"], ["V"], opts),
        "qdd": cs.Function("qdd", [q, qd, tau, f], [qdd], ["q", "qd", "tau", "f_int"],
                           ["qdd"], opts),
    }
