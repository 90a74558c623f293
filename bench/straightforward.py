"""The straightforward CasADi route to eq. (15), the benchmark's peer: the mass matrix,
the bias vector and ``casadi.solve`` composed as the equation is written."""

import casadi as cs

from impgen.arm import dynamics
from impgen import law
from impgen.arm.kinematics import Arm


def straightforward_law(spec, model):
    """A CasADi Function with the impedance law's inputs: tau = I·J⁻¹(a* − G) + h − Jᵀ·f.

    J̇·qd comes from CasADi's own directional derivative of J; redundant arms use the
    dynamically consistent inverse with explicit solves (no null-space term unless the
    spec has one).
    """
    n, m = model.n, model.m
    q, qd = cs.SX.sym("q", n), cs.SX.sym("qd", n)
    x0 = cs.SX.sym("x0", 7 if model.task == "pose" else m)
    v0, f = cs.SX.sym("v0", m), cs.SX.sym("f_int", m)
    ins, names = [q, qd, x0, v0, f], ["q", "qd", "x0", "v0", "f_int"]
    gains = {}
    for key in ("M", "B", "K"):
        if key in spec.impedance.runtime:
            sym = cs.SX.sym(key, m * m)
            ins.append(sym)
            names.append(key)
            gains[key] = cs.reshape(sym, m, m).T
        else:
            gains[key] = cs.SX(cs.DM(getattr(spec.impedance, key)))
    arm = Arm(model, q)
    J = arm.J
    I = dynamics.crba(arm)
    h = dynamics.rnea(arm, qd, None) + dynamics.friction(model, qd)
    G = cs.mtimes(cs.jtimes(J, q, qd), qd)
    e, _ = law.task_error(model, arm, x0)
    a = cs.solve(gains["M"], cs.mtimes(gains["K"], e) + cs.mtimes(gains["B"], v0 - cs.mtimes(J, qd)) + f)
    if m == n:
        tau = cs.mtimes(I, cs.solve(J, a - G)) + h - cs.mtimes(J.T, f)
    else:
        YJt = cs.solve(I, J.T)
        tau0 = cs.SX.zeros(n, 1)
        if spec.null_space is not None:
            ns = spec.null_space
            tau0 = cs.mtimes(cs.DM(ns.K), cs.DM(ns.q_rest) - q) - cs.mtimes(cs.DM(ns.B), qd)
        lam = cs.solve(cs.mtimes(J, YJt), a - G - cs.mtimes(J, cs.solve(I, tau0)))
        tau = cs.mtimes(J.T, lam) + h - cs.mtimes(J.T, f) + tau0
    return cs.Function("straightforward", ins, [tau], names, ["tau"], {"cse": True})
