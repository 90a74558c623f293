"""The functions beside the laws: the end-point mobility (Appendix II), the arm's own
forward dynamics (eq. 14, a plant for closed-loop simulation) and the end-point
coordinates and velocity."""

import casadi as cs

from ..arm import dynamics
from ..contracts import Status, builds
from ..arm.linalg import ldl, ldl_solve
from . import choice
from .function import Arg, make
from .task import task_x

__all__ = ["mobility", "forward_dynamics", "endpoint"]


@builds("mobility")
def mobility(s):
    """W = J·I⁻¹·Jᵀ and the effective masses 1/W_ii, base frame (W and the effective masses
    are base-frame quantities whatever frame the laws' Jacobian is in)."""
    m, units, docs = s.model.m, s.units, s.docs
    W, _ = choice.mobility(s.arm, in_frame=False)  # J·Y·Jᵀ, Y = I⁻¹
    diag = [W[i, i] for i in range(m)]
    eff = cs.vertcat(*[cs.if_else(d > 0, 1 / d, 0) for d in diag])
    ok = diag[0] > 0
    for d in diag[1:]:
        ok = cs.logic_and(ok, d > 0)
    W_doc = Arg("W", (m, m), f"1/({units['M']})", "end-point mobility J.I^-1.J' (inverse "
                "inertia), symmetric, row-major, " + "base frame")
    eff_doc = Arg("effective_mass", (m,), units["M"], "mass felt along each task axis at "
                  "rest, 1/W_ii; 0 marks an axis the arm cannot move along")
    return make(s.spec, "mobility", [s.sym["q"]], [docs["q"]], [W.T, eff], [W_doc, eff_doc],
                cs.if_else(ok, Status.OK, Status.SINGULAR))


@builds("forward_dynamics")
def forward_dynamics(s):
    """qdd of I·qdd + C + V + S = tau + Jᵀ·f_int."""
    arm, docs, n = s.arm, s.docs, s.model.n
    q, qd = s.sym["q"], s.sym["qd"]
    tau, f = cs.SX.sym("tau", n), s.sym["f_int"]
    h = dynamics.bias(arm, s.model, qd)
    qdd = ldl_solve(ldl(choice.inertia(arm)),
                    tau + cs.mtimes(arm.J_frame.T, arm.to_frame(f)) - h)
    qdd_doc = Arg("qdd", (n,), docs["q"].unit.replace("rad", "rad/s^2").replace("m", "m/s^2")
                  if docs["q"].unit in ("rad", "m") else "rad/s^2 or m/s^2 per joint",
                  "joint accelerations of the plant I.qdd + C + V + S = tau + J'.f_int")
    tau_doc = Arg("tau", (n,), docs["tau"].unit, "actuator forces applied, base to tip")
    return make(s.spec, "forward_dynamics", [q, qd, tau, f],
                [docs["q"], docs["qd"], tau_doc, docs["f_int"]], [qdd], [qdd_doc],
                cs.SX(Status.OK))


@builds("endpoint")
def endpoint(s):
    """X = L(q) and V = J·qd, base frame."""
    docs, m = s.docs, s.model.m
    x_doc = Arg("x", docs["x0"].shape, docs["x0"].unit,
                docs["x0"].doc.replace("desired ", "").replace("(w, x, y, z)",
                                                               "(w, x, y, z), w >= 0"))
    v_doc = Arg("v", (m,), docs["v0"].unit, docs["v0"].doc.replace("desired ", ""))
    return make(s.spec, "endpoint", [s.sym["q"], s.sym["qd"]], [docs["q"], docs["qd"]],
                [task_x(s.model, s.arm), s.V], [x_doc, v_doc], cs.SX(Status.OK))
