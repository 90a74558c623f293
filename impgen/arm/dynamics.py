"""Rigid-body dynamics of a :class:`~impgen.arm.model.Model` in ``casadi.SX``.

Recursive algorithms in link-local frames on an :class:`~impgen.arm.kinematics.Arm`: recursive
Newton–Euler inverse dynamics (RNEA), the composite rigid-body algorithm (CRBA) for I(q),
the end-point mobility J·I⁻¹·Jᵀ (also by the articulated-body recursion in one frame), the
generalized momentum and Cᵀ·qd by two momentum passes, and joint friction. Everything is a
plain expression of the symbols it is given, so the laws in :mod:`impgen.law` share
subexpressions. Plant (eq. 14):
``I(q)·qdd + C(q, qd) + V(qd) + S(q) = tau + J(q)ᵀ·f_int``.
"""

import casadi as cs
import numpy as np

from .. import exact
from ..contracts import JointKind
from .kinematics import dm, forward_linear, skew, sum_passes, task_rows, task_wrench
from .linalg import householder_q, ldl, ldl_half, tree_sum

__all__ = ["crba", "crba_forms", "mobility_forms", "momentum", "null_space_inertia", "rnea",
           "friction", "bias"]


def _origin_inertia(body):
    """(m, h = m·c, I about the link origin) of a body, link frame, numpy."""
    c = np.asarray(body.com)
    io = np.asarray(body.inertia) + body.mass * (exact.dot(c, c) * np.eye(3) - np.outer(c, c))
    return body.mass, body.mass * c, io


def rnea(arm, qd, qdd, gravity=True, wrench=None):
    """Joint forces (n×1) for motion (q, qd, qdd): I·qdd + C + S − Jᵀ·wrench.

    S only if ``gravity``; ``wrench`` (m×1, base frame, at the tool point) is an external
    wrench ON the end-point (None: none). ``qd=None`` means zero velocity. Friction V(qd)
    is not included. Recursive Newton–Euler in link frames; the velocity-product pass is
    shared with G = J̇·qd through :meth:`Arm.velocity_pass`.
    """
    model = arm.model
    a_base = -dm(model.gravity) if gravity and np.any(model.gravity) else None
    lin = forward_linear(arm, qdd, a_base)
    if qd is None:
        ws = [cs.SX.zeros(3, 1)] * model.n
        _, wds, accs = lin
    else:
        ws, wds, accs = sum_passes(arm.velocity_pass(qd), lin)
    n = model.n
    tau = [None] * n
    f_c, n_c = cs.SX.zeros(3, 1), cs.SX.zeros(3, 1)  # force/moment from child, child frame
    for i in reversed(range(n)):
        body = model.bodies[i]
        mass, h, io = _origin_inertia(body)
        w, wd, a = ws[i], wds[i], accs[i]
        h, io = dm(h), dm(io)
        f = mass * a + cs.cross(wd, h) + cs.cross(w, cs.cross(w, h))
        nn = cs.mtimes(io, wd) + cs.cross(w, cs.mtimes(io, w)) + cs.cross(h, a)
        if i + 1 < n:
            Ef = cs.mtimes(arm.E[i + 1], f_c)
            f = f + Ef
            nn = nn + cs.mtimes(arm.E[i + 1], n_c) + cs.cross(arm.r[i + 1], Ef)
        elif wrench is not None:  # the environment's wrench on the tool, into frame n
            f_b, m_b = task_wrench(model.task, wrench)
            f_ext = cs.mtimes(arm.R[-1].T, f_b)
            f = f - f_ext
            nn = nn - cs.mtimes(arm.R[-1].T, m_b) - cs.cross(arm.r_tool, f_ext)
        ax = dm(body.axis)
        tau[i] = cs.dot(ax, nn) if body.kind is JointKind.REVOLUTE else cs.dot(ax, f)
        f_c, n_c = f, nn
    return cs.vertcat(*tau)


def crba_forms(arm, Jg):
    """Joint-space inertia I(q) (n×n, symmetric) by the composite rigid-body algorithm,
    two ways (equal in exact arithmetic; :mod:`impgen.law.choice` keeps the cheaper).

    The off-diagonal I_ij = s_jᵀ·IC_i·s_i is formed by carrying the composite body's
    momentum IC_i·s_i down the chain link by link (cheap where link rotations are sparse,
    as in DH arms), or by expressing it once in the base frame at the tool point and
    taking its product with the columns of ``Jg``, the geometric Jacobian (base frame,
    rows (v at the tool point, ω); cheaper for long chains with general joint axes).
    """
    comp = _composites(arm)
    return [_crba_down_chain(arm, comp), _crba_at_tool(arm, comp, Jg)]


def crba(arm):
    """I(q) (n×n) by the composite rigid-body algorithm, carried down the chain."""
    return _crba_down_chain(arm, _composites(arm))


def _composites(arm):
    """Per link i, the composite rigid body of links i..n: (m, h = m·c, I about the link
    origin), link frame i."""
    model = arm.model
    n = model.n
    comp = [None] * n
    for i in reversed(range(n)):
        mass, h, io = _origin_inertia(model.bodies[i])
        mass, h, io = cs.SX(mass), dm(h), dm(io)
        if i + 1 < n:
            mc, hc, ic = comp[i + 1]
            E, r = arm.E[i + 1], arm.r[i + 1]
            he = cs.mtimes(E, hc)
            sr, sh = skew(r), skew(he)
            io = io + cs.mtimes(cs.mtimes(E, ic), E.T) - mc * cs.mtimes(sr, sr) \
                - cs.mtimes(sr, sh) - cs.mtimes(sh, sr)
            h = h + he + mc * r
            mass = mass + mc
        comp[i] = (mass, h, io)
    return comp


def _momentum(body, composite):
    """IC_i·s_i as (force, moment about the link origin), link frame, and I_ii."""
    mass, h, io = composite
    ax = dm(body.axis)
    if body.kind is JointKind.REVOLUTE:
        mom_l, mom_a = cs.cross(ax, h), cs.mtimes(io, ax)
        return mom_l, mom_a, cs.dot(ax, mom_a)
    mom_l, mom_a = mass * ax, cs.cross(h, ax)
    return mom_l, mom_a, cs.dot(ax, mom_l)


def _crba_down_chain(arm, comp):
    model = arm.model
    n = model.n
    out = cs.SX.zeros(n, n)
    for i in range(n):
        mom_l, mom_a, out[i, i] = _momentum(model.bodies[i], comp[i])
        for j in range(i - 1, -1, -1):
            mom_l = cs.mtimes(arm.E[j + 1], mom_l)
            mom_a = cs.mtimes(arm.E[j + 1], mom_a) + cs.cross(arm.r[j + 1], mom_l)
            axj = dm(model.bodies[j].axis)
            val = cs.dot(axj, mom_a) if model.bodies[j].kind is JointKind.REVOLUTE else cs.dot(axj, mom_l)
            out[i, j] = val
            out[j, i] = val
    return out


def _crba_at_tool(arm, comp, Jg):
    model = arm.model
    n = model.n
    out = cs.SX.zeros(n, n)
    for i in range(n):
        mom_l, mom_a, out[i, i] = _momentum(model.bodies[i], comp[i])
        if i == 0:
            continue
        f = cs.mtimes(arm.R[i], mom_l)
        moment = cs.mtimes(arm.R[i], mom_a) + cs.cross(arm.p[i] - arm.p_tool, f)
        for j in range(i):
            val = cs.dot(Jg[0:3, j], f) + cs.dot(Jg[3:6, j], moment)
            out[i, j] = val
            out[j, i] = val
    return out


def mobility_forms(arm, inertia, tau0=None, in_frame=True, rows=None):
    """Two ways to (W, w0): the end-point mobility W = J·Y·Jᵀ (m×m, Appendix II) and
    J·Y·tau0 (m×1, None without ``tau0``), Y = I(q)⁻¹, in the Jacobian's frame
    (``in_frame``) or the base. ``inertia`` (I(q), n×n SX) factored as L·D·Lᵀ,
    W = Zᵀ·D⁻¹·Z with Z = L⁻¹·Jᵀ (O(n³), cheap for short chains), and the articulated-body
    recursion (O(n), cheaper for long ones; see :func:`_mobility_aba`).

    ``rows`` (m×m SX, None for the identity): the forms are of P·J instead of J, that is
    W = P·J·Y·Jᵀ·Pᵀ and w0 = P·J·Y·tau0. With P = R⁻ᵀ from the QR Jᵀ = Q·R, P·J = Qᵀ
    has orthonormal rows and W the conditioning of Y alone (:mod:`impgen.law.impedance`).
    """
    if in_frame:
        R, p, P, S = arm.R_rel, arm.p_rel, arm.p_tool_rel, arm.S_frame
    else:
        R, p, P, S = arm.R, arm.p, arm.p_tool, arm.geometric_jacobian()
    J = task_rows(arm.model.task, S)
    return [_mobility_crba(inertia, J if rows is None else cs.mtimes(rows, J), tau0),
            _mobility_aba(arm, R, p, P, S, tau0, rows)]


def null_space_inertia(arm, reflectors, m):
    """(N, IN, G) of a redundant arm, from the Householder ``reflectors`` of Jᵀ = Q·R (m
    task rows): N, an orthonormal basis of J's null space, the last r = n − m columns of Q
    (r lists of n SX); IN, the columns of I(q)·N, one Newton–Euler pass each at zero
    velocity and without gravity; G = Nᵀ·I·N (r×r SX, symmetric positive definite)."""
    n = arm.model.n
    N = [householder_q(reflectors, [0] * (m + k) + [1] + [0] * (n - m - k - 1))
         for k in range(n - m)]
    IN = [rnea(arm, None, cs.vertcat(*col), gravity=False) for col in N]
    r = len(N)
    G = cs.SX(r, r)
    for a in range(r):
        for b in range(a, r):
            G[a, b] = G[b, a] = tree_sum(N[a][t] * IN[b][t] for t in range(n))
    return N, IN, G


def _mobility_crba(inertia, J, tau0):
    n, m = inertia.shape[0], J.shape[0]
    B = J.T if tau0 is None else cs.horzcat(J.T, tau0)
    Z, d = ldl_half(ldl(inertia), B)
    ZD = cs.horzcat(*[Z[i, :].T * (2 / d[i]) for i in range(n)]).T * 0.5  # D⁻¹·Z
    W = cs.mtimes(Z[:, :m].T, ZD[:, :m])
    return W, (None if tau0 is None else cs.mtimes(Z[:, :m].T, ZD[:, m]))


def _mobility_aba(arm, R, p, P, S, tau0, rows=None):
    """W and J·Y·tau0 by the articulated-body recursion, every spatial quantity in one
    frame (R, p: link poses in it) about the tool point P, so no inertia is transformed
    link to link. Spatial vectors are (linear, angular), like the Jacobian's rows: s_i is
    column i of S. From the tip: U_i = IA_i·s_i, D_i = s_iᵀ·U_i, IA_{i−1} = I_{i−1} + IA_i
    − U_i·U_iᵀ/D_i; the tool's task directions Ψ (6×m) are carried down the same way,
    Ψ ← Ψ − U_i·y_iᵀ/D_i with y_i = Ψᵀ·s_i, and W = Σ y_i·y_iᵀ/D_i. With tau0, the bias
    force p ← p + U_i·u_i/D_i, u_i = tau0_i − s_iᵀ·p, gives J·Y·tau0 = Σ y_i·u_i/D_i.
    ``rows`` P: the task directions start as selᵀ·Pᵀ, for the rows of P·J.
    """
    model = arm.model
    n = model.n
    sel = np.array(task_rows(model.task, cs.DM.eye(6)))  # m×6
    m = sel.shape[0]
    if rows is None:
        psi = [[cs.SX(sel[c, r]) for c in range(m)] for r in range(6)]
    else:
        psi = [[tree_sum([rows[c, k] for k in range(m) if sel[k, r]] or [cs.SX(0)])
                for c in range(m)] for r in range(6)]
    W = [[cs.SX(0)] * m for _ in range(m)]
    w0, bias = [cs.SX(0)] * m, [cs.SX(0)] * 6
    IA = _rigid_at(model.bodies[-1], R[-1], p[-1], P)
    for i in reversed(range(n)):
        s = [S[r, i] for r in range(6)]
        U = [_dot([IA[r][c] for c in range(6)], s) for r in range(6)]
        inv = 1 / _dot(s, U)
        y = [_dot([psi[r][c] for r in range(6)], s) for c in range(m)]
        yd = [v * inv for v in y]
        for a in range(m):
            for b in range(a, m):
                W[a][b] = W[a][b] + yd[a] * y[b]
        if tau0 is not None:
            u = tau0[i] - _dot(s, bias)
            w0 = [w + v * u for w, v in zip(w0, yd)]
        if i == 0:
            break
        Ud = [v * inv for v in U]
        psi = [[psi[r][c] - Ud[r] * y[c] for c in range(m)] for r in range(6)]
        if tau0 is not None:
            bias = [b + v * u for b, v in zip(bias, Ud)]
        rigid = _rigid_at(model.bodies[i - 1], R[i - 1], p[i - 1], P)
        IA = _symmetric([[rigid[a][b] + IA[a][b] - Ud[a] * U[b] for b in range(6)]
                         for a in range(6)])
    Wm = cs.SX(m, m)
    for a in range(m):
        for b in range(a, m):
            Wm[a, b] = Wm[b, a] = W[a][b]
    return Wm, (None if tau0 is None else cs.vertcat(*w0))


def _dot(a, b):
    return tree_sum(x * y for x, y in zip(a, b))


def _symmetric(A):
    """The 6×6 nested list A with its lower triangle taken from the upper."""
    return [[A[min(a, b)][max(a, b)] for b in range(6)] for a in range(6)]


def _rigid_at(body, R, p, P):
    """Spatial inertia (6×6 nested list, (linear, angular)) of ``body`` about the point P,
    in the frame where the link has rotation R and origin p: [[m·1, −[h×]], [[h×],
    Ī_c + m·(d·d·1 − d·dᵀ)]] with d = c − P and h = m·d."""
    mass = body.mass
    d = p + cs.mtimes(R, dm(body.com)) - P
    Ic = cs.mtimes(cs.mtimes(R, dm(body.inertia)), R.T)
    h = [mass * d[k] for k in range(3)]
    hd = _dot(h, [d[k] for k in range(3)])
    Sh = skew(cs.vertcat(*h))
    A = [[cs.SX(0)] * 6 for _ in range(6)]
    for a in range(3):
        A[a][a] = cs.SX(mass)
        for b in range(3):
            A[a][3 + b], A[3 + b][a] = -Sh[a, b], Sh[b, a]
        for b in range(a, 3):
            A[3 + a][3 + b] = A[3 + b][3 + a] = Ic[a, b] - h[a] * d[b] + (hd if a == b else 0)
    return A


def friction(model, qd):
    """V(qd) (n×1): viscous·qd + coulomb·tanh(qd/eps) per joint."""
    terms = []
    for i, body in enumerate(model.bodies):
        term = body.viscous * qd[i]
        if body.coulomb:
            term = term + body.coulomb * cs.tanh(qd[i] / body.eps)
        terms.append(term)
    return cs.vertcat(*terms)


def bias(arm, model, qd):
    """C(q, qd)·qd + V(qd) + S(q) (n×1): the joint forces at qdd = 0, friction included
    (the plant's side of I·qdd + C + V + S = tau + Jᵀ·f_int)."""
    return rnea(arm, qd, None) + friction(model, qd)


def momentum(arm, qd):
    """(p, Cᵀ(q, qd)·qd) (n×1 each): the generalized momentum p = I(q)·qd and the Coriolis
    matrix's transpose times qd, the terms of ṗ = tau + Cᵀ·qd − S − V + tau_ext (the
    momentum observer's, :mod:`impgen.law.observer`), without forming I or C.

    Two O(n) passes in link frames. Forward: each link's spatial velocity V_i = (ω_i, v_i
    at its origin). Backward: the momentum of the subtree from link i to the tip,
    h_i = (L_i, K_i about link i's origin), carried down as rnea carries forces. Then
    p_i = S_iᵀ·h_i and (Cᵀ·qd)_i = ∂T/∂q_i = h_iᵀ·(V_i × S_i), T = ½·qdᵀ·I·qd, S_i the
    joint's axis as a spatial motion (revolute (ax, 0), prismatic (0, ax)): turning the
    subtree about axis i at fixed joint rates changes T only through the parent's velocity
    seen from the subtree, −S_i × V_(i−1), and V_(i−1) × S_i = V_i × S_i. Half the
    instructions, or fewer, of the gradient of T by reverse-mode AD or of İ·qd − C·qd with
    İ·qd by forward-mode AD, on random 2- to 7-joint arms.
    """
    model = arm.model
    n = model.n
    ws, vs = [], []
    w_p, v_p = cs.SX.zeros(3, 1), cs.SX.zeros(3, 1)
    for i, body in enumerate(model.bodies):
        Et, ax = arm.E[i].T, dm(body.axis)
        w = cs.mtimes(Et, w_p)
        v = cs.mtimes(Et, v_p + cs.cross(w_p, arm.r[i]))
        if body.kind is JointKind.REVOLUTE:
            w = w + ax * qd[i]
        else:
            v = v + ax * qd[i]
        ws.append(w)
        vs.append(v)
        w_p, v_p = w, v
    p, ct = [None] * n, [None] * n
    L_c = K_c = None
    for i in reversed(range(n)):
        body = model.bodies[i]
        mass, h, io = _origin_inertia(body)
        h, io, w, v, ax = dm(h), dm(io), ws[i], vs[i], dm(body.axis)
        L = mass * v + cs.cross(w, h)
        K = cs.mtimes(io, w) + cs.cross(h, v)
        if L_c is not None:
            EL = cs.mtimes(arm.E[i + 1], L_c)
            L = L + EL
            K = K + cs.mtimes(arm.E[i + 1], K_c) + cs.cross(arm.r[i + 1], EL)
        if body.kind is JointKind.REVOLUTE:
            p[i] = cs.dot(ax, K)
            ct[i] = cs.dot(K, cs.cross(w, ax)) + cs.dot(L, cs.cross(v, ax))
        else:
            p[i] = cs.dot(ax, L)
            ct[i] = cs.dot(L, cs.cross(w, ax))
        L_c, K_c = L, K
    return cs.vertcat(*p), cs.vertcat(*ct)
