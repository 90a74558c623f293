"""Rigid-body kinematics and dynamics of a :class:`~impgen.model.Model` in ``casadi.SX``.

Recursive algorithms in link-local frames (vectors are 3×1 SX): forward kinematics, the
tool Jacobian, G = J̇·qd, recursive Newton–Euler inverse dynamics (RNEA) and the composite
rigid-body algorithm (CRBA) for I(q); the end-point mobility J·I⁻¹·Jᵀ also by the
articulated-body recursion in one frame. Everything is a plain expression of the symbols it
is given, so the laws in :mod:`impgen.law` share subexpressions. Plant (eq. 14):
``I(q)·qdd + C(q, qd) + V(qd) + S(q) = tau + J(q)ᵀ·f_int``.
"""

import casadi as cs
import numpy as np

from . import exact
from .contracts import JointKind, Task
from .linalg import cheapest, ldl, ldl_half, tree_sum

__all__ = ["Arm", "skew", "crba", "mobility", "mobility_forms", "rnea", "friction",
           "task_rows", "task_wrench"]


def skew(v):
    """3×3 matrix [v×] such that [v×]·w = v × w."""
    return cs.vertcat(cs.horzcat(0, -v[2], v[1]), cs.horzcat(v[2], 0, -v[0]),
                      cs.horzcat(-v[1], v[0], 0))


def _axis_rotation(axis, c, s):
    """Rotation by the angle with cosine c and sine s about the constant unit ``axis``.

    Written as aaᵀ + c·(1 − aaᵀ) + s·[a×] so that constant zeros and ones of a
    coordinate axis stay structural (no ``c + (1 − c)`` left in the graph).
    """
    a = np.asarray(axis, dtype=float)
    outer = np.outer(a, a)
    ax = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    rows = []
    for i in range(3):
        rows.append(cs.horzcat(*[
            outer[i, j] + c * (float(i == j) - outer[i, j]) + s * ax[i, j] for j in range(3)]))
    return cs.vertcat(*rows)


def _dm(a):
    """A numpy constant as DM, with exact zeros kept structural."""
    return cs.DM(np.asarray(a, dtype=float))


class Arm:
    """Kinematics of ``model`` at symbolic joint positions ``q`` (n×1 SX).

    Attributes, per body i (0-based): ``E[i]`` rotation of link i in its parent link,
    ``r[i]`` origin of link i in its parent (m), ``R[i]``/``p[i]`` the same in the base
    frame; ``R_tool``/``p_tool`` the tool frame in the base; ``J`` the task Jacobian in
    the base frame; ``S_frame`` all six rows (v, ω) of ``J_frame``.

    ``frame`` (−1 for the base, else a link index k) is the frame in which ``J_frame``,
    the task Jacobian used by the laws, is expressed: the same matrix rotated,
    blkdiag(R_kᵀ, R_kᵀ)·J, but computed natively from link poses relative to link k,
    which for many arms leaves far more structural zeros (and cheaper factorisations).
    ``to_frame``/``from_frame`` rotate task vectors between the base and that frame.
    """

    def __init__(self, model, q, frame=-1):
        self.model, self.q, self.frame = model, q, frame
        self.memo = {}  # quantities built once per Arm and shared by the laws ("I": crba)
        self._vp_qd = self._vp = None  # the last velocity_pass and its qd
        n = model.n
        self.E, self.r = [], []
        for i, body in enumerate(model.bodies):
            rot0, pos0 = _dm(body.origin[:3, :3]), _dm(body.origin[:3, 3])
            if body.kind is JointKind.REVOLUTE:
                E = cs.mtimes(rot0, _axis_rotation(body.axis, cs.cos(q[i]), cs.sin(q[i])))
                r = pos0
            else:
                E = rot0
                r = pos0 + cs.mtimes(rot0, _dm(body.axis)) * q[i]
            self.E.append(E)
            self.r.append(r)
        # link poses relative to frame k (the base for k = -1), then base poses through k
        k = frame
        Rk, pk = [None] * n, [None] * n
        R_prev, p_prev = cs.SX.eye(3), cs.SX.zeros(3, 1)
        if k >= 0:
            Rk[k], pk[k] = R_prev, p_prev
            for i in range(k - 1, -1, -1):
                Rk[i] = cs.mtimes(Rk[i + 1], self.E[i + 1].T)
                pk[i] = pk[i + 1] - cs.mtimes(Rk[i], self.r[i + 1])
        for i in range(k + 1, n):
            p_prev = p_prev + cs.mtimes(R_prev, self.r[i])
            R_prev = cs.mtimes(R_prev, self.E[i])
            Rk[i], pk[i] = R_prev, p_prev
        self.R_rel, self.p_rel = Rk, pk
        if k >= 0:  # base pose of link k, then of every link through it
            Rb, pb = cs.SX.eye(3), cs.SX.zeros(3, 1)
            for i in range(k + 1):
                pb = pb + cs.mtimes(Rb, self.r[i])
                Rb = cs.mtimes(Rb, self.E[i])
            self.R_frame = Rb
            self.R = [cs.mtimes(Rb, R) for R in Rk]
            self.p = [pb + cs.mtimes(Rb, p) for p in pk]
        else:
            self.R_frame = None
            self.R, self.p = Rk, pk
        tool = model.tool
        self.r_tool = _dm(tool[:3, 3])  # tool point in the last link frame
        self.p_tool_rel = pk[-1] + cs.mtimes(Rk[-1], self.r_tool)
        R_tool_rel = cs.mtimes(Rk[-1], _dm(tool[:3, :3]))
        if k >= 0:
            self.p_tool = self.p[k] + cs.mtimes(self.R_frame, self.p_tool_rel)
            self.R_tool = cs.mtimes(self.R_frame, R_tool_rel)
        else:
            self.p_tool, self.R_tool = self.p_tool_rel, R_tool_rel
        self.S_frame = self._jacobian(Rk, pk, self.p_tool_rel)  # 6 rows (v, ω)
        self.J_frame = task_rows(model.task, self.S_frame)
        self.J = self.J_frame if k < 0 else task_rows(model.task, self.geometric_jacobian())

    def _rotated(self, x, R):
        """Task vector ``x`` with its linear and angular parts rotated by R."""
        lin, ang = task_wrench(self.model.task, x)
        return task_rows(self.model.task, cs.vertcat(cs.mtimes(R, lin), cs.mtimes(R, ang)))

    def to_frame(self, x):
        """Task vector from the base frame into the Jacobian's frame."""
        return x if self.R_frame is None else self._rotated(x, self.R_frame.T)

    def from_frame(self, x):
        """Task vector from the Jacobian's frame into the base frame."""
        return x if self.R_frame is None else self._rotated(x, self.R_frame)

    def _jacobian(self, R, p, p_tool):
        cols = []
        for i, body in enumerate(self.model.bodies):
            z = cs.mtimes(R[i], _dm(body.axis))
            if body.kind is JointKind.REVOLUTE:
                cols.append(cs.vertcat(cs.cross(z, p_tool - p[i]), z))
            else:
                cols.append(cs.vertcat(z, cs.SX.zeros(3, 1)))
        return cs.horzcat(*cols)

    def geometric_jacobian(self):
        """6×n base-frame Jacobian of the tool point: rows (v, ω)."""
        return self._jacobian(self.R, self.p, self.p_tool)

    def tool_acceleration(self, qd, qdd=None, in_frame=False):
        """Tool-point (linear, angular) acceleration in the base frame, 6×1.

        With ``qdd=None`` this is the velocity-product part G = J̇·qd (classical
        acceleration at zero qdd, no gravity). ``in_frame``: in the Jacobian's frame.
        """
        if qdd is None:
            w, wd, a = self.velocity_pass(qd)
        else:
            w, wd, a = _sum_passes(self.velocity_pass(qd), _forward_linear(self, qdd, None))
        rt = self.r_tool
        a_t = a[-1] + cs.cross(wd[-1], rt) + cs.cross(w[-1], cs.cross(w[-1], rt))
        R = self.R_rel[-1] if in_frame else self.R[-1]
        return cs.vertcat(cs.mtimes(R, a_t), cs.mtimes(R, wd[-1]))

    def velocity_pass(self, qd):
        """Velocity-product forward pass (qdd = 0, no gravity), computed once per ``qd``."""
        if self._vp_qd is not qd:  # keeps qd alive: no id reuse
            self._vp_qd, self._vp = qd, _forward(self, qd, None, cs.SX.zeros(3, 1))
        return self._vp


def task_rows(task, six):
    """Rows of a 6-row (v, ω) quantity that a :class:`~impgen.contracts.Task` uses."""
    return six[list(Task(task).rows), :]


def _forward(arm, qd, qdd, a_base):
    """Forward Newton–Euler pass: per-link ω, ω̇ and origin acceleration, link frames.

    ``a_base`` is the base-origin acceleration (use −g to include gravity); ``qdd=None``
    means zero joint acceleration.
    """
    w_p, wd_p, a_p = cs.SX.zeros(3, 1), cs.SX.zeros(3, 1), a_base
    ws, wds, accs = [], [], []
    for i, body in enumerate(arm.model.bodies):
        E, r, ax = arm.E[i], arm.r[i], _dm(body.axis)
        Et = E.T
        a = cs.mtimes(Et, a_p + cs.cross(wd_p, r) + cs.cross(w_p, cs.cross(w_p, r)))
        w_in = cs.mtimes(Et, w_p)
        wd = cs.mtimes(Et, wd_p)
        if body.kind is JointKind.REVOLUTE:
            w = w_in + ax * qd[i]
            wd = wd + cs.cross(w_in, ax * qd[i])
            if qdd is not None:
                wd = wd + ax * qdd[i]
        else:
            w = w_in
            a = a + 2 * cs.cross(w, ax * qd[i])
            if qdd is not None:
                a = a + ax * qdd[i]
        ws.append(w)
        wds.append(wd)
        accs.append(a)
        w_p, wd_p, a_p = w, wd, a
    return ws, wds, accs


def _forward_linear(arm, qdd, a_base):
    """Forward pass of the terms linear in (qdd, a_base) alone: zero velocity.

    Returns per-link (None, ω̇, a); added to the velocity-product pass it gives the full
    pass, by linearity of the accelerations in (qdd, a_base) at fixed (q, qd).
    """
    wd_p, a_p = cs.SX.zeros(3, 1), (a_base if a_base is not None else cs.SX.zeros(3, 1))
    wds, accs = [], []
    for i, body in enumerate(arm.model.bodies):
        E, r, ax = arm.E[i], arm.r[i], _dm(body.axis)
        Et = E.T
        a = cs.mtimes(Et, a_p + cs.cross(wd_p, r))
        wd = cs.mtimes(Et, wd_p)
        if qdd is not None:
            if body.kind is JointKind.REVOLUTE:
                wd = wd + ax * qdd[i]
            else:
                a = a + ax * qdd[i]
        wds.append(wd)
        accs.append(a)
        wd_p, a_p = wd, a
    return [None] * len(wds), wds, accs


def _sum_passes(vp, lin):
    return vp[0], [a + b for a, b in zip(vp[1], lin[1])], [a + b for a, b in zip(vp[2], lin[2])]


def task_wrench(task, F):
    """A task-space wrench (m×1, base frame) as base-frame force and moment, 3×1 each."""
    six = [cs.SX.zeros(1, 1)] * 6
    for k, row in enumerate(Task(task).rows):
        six[row] = F[k]
    return cs.vertcat(*six[:3]), cs.vertcat(*six[3:])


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
    a_base = -_dm(model.gravity) if gravity and np.any(model.gravity) else None
    lin = _forward_linear(arm, qdd, a_base)
    if qd is None:
        ws = [cs.SX.zeros(3, 1)] * model.n
        _, wds, accs = lin
    else:
        ws, wds, accs = _sum_passes(arm.velocity_pass(qd), lin)
    n = model.n
    tau = [None] * n
    f_c, n_c = cs.SX.zeros(3, 1), cs.SX.zeros(3, 1)  # force/moment from child, child frame
    for i in reversed(range(n)):
        body = model.bodies[i]
        mass, h, io = _origin_inertia(body)
        w, wd, a = ws[i], wds[i], accs[i]
        h, io = _dm(h), _dm(io)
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
        ax = _dm(body.axis)
        tau[i] = cs.dot(ax, nn) if body.kind is JointKind.REVOLUTE else cs.dot(ax, f)
        f_c, n_c = f, nn
    return cs.vertcat(*tau)


def crba(arm):
    """Joint-space inertia I(q) (n×n, symmetric) by the composite rigid-body algorithm.

    Two ways to form the off-diagonal I_ij = s_jᵀ·IC_i·s_i: carrying the composite
    body's momentum IC_i·s_i down the chain link by link (cheap where link rotations are
    sparse, as in DH arms), or expressing it once in the base frame at the tool point
    and taking its product with the columns of the geometric Jacobian (cheaper for long
    chains with general joint axes). The one with fewer CasADi instructions is kept,
    once per ``arm``: the laws, the mobility and the forward dynamics share it.
    """
    if "I" not in arm.memo:
        comp = _composites(arm)
        Jg = arm.geometric_jacobian()  # base frame, (v at the tool point, ω) per joint
        arm.memo["I"] = cheapest([_crba_down_chain(arm, comp), _crba_at_tool(arm, comp, Jg)],
                                 also=[Jg])
    return arm.memo["I"]


def _composites(arm):
    """Per link i, the composite rigid body of links i..n: (m, h = m·c, I about the link
    origin), link frame i."""
    model = arm.model
    n = model.n
    comp = [None] * n
    for i in reversed(range(n)):
        mass, h, io = _origin_inertia(model.bodies[i])
        mass, h, io = cs.SX(mass), _dm(h), _dm(io)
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
    ax = _dm(body.axis)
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
            axj = _dm(model.bodies[j].axis)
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


def mobility(arm, tau0=None, in_frame=True):
    """(W, w0): the end-point mobility W = J·Y·Jᵀ (m×m, Appendix II) and J·Y·tau0 (m×1,
    None without ``tau0``), Y = I(q)⁻¹, in the Jacobian's frame (``in_frame``) or the base;
    of :func:`mobility_forms`, the one with fewer CasADi instructions."""
    return cheapest(mobility_forms(arm, tau0, in_frame),
                    also=[arm.J_frame if in_frame else arm.J])


def mobility_forms(arm, tau0=None, in_frame=True, rows=None):
    """Two ways to (W, w0) of :func:`mobility`: the CRBA's I(q) factored as L·D·Lᵀ,
    W = Zᵀ·D⁻¹·Z with Z = L⁻¹·Jᵀ (O(n³), cheap for short chains), and the articulated-body
    recursion (O(n), cheaper for long ones; see :func:`_mobility_aba`).

    ``rows`` (m×m SX, None for the identity): the forms are of P·J instead of J, that is
    W = P·J·Y·Jᵀ·Pᵀ and w0 = P·J·Y·tau0. With P = R⁻ᵀ from the QR Jᵀ = Q·R, P·J = Qᵀ
    has orthonormal rows and W the conditioning of Y alone (:func:`impgen.law._impedance`).
    """
    if in_frame:
        R, p, P, S = arm.R_rel, arm.p_rel, arm.p_tool_rel, arm.S_frame
    else:
        R, p, P, S = arm.R, arm.p, arm.p_tool, arm.geometric_jacobian()
    J = task_rows(arm.model.task, S)
    return [_mobility_crba(arm, J if rows is None else cs.mtimes(rows, J), tau0),
            _mobility_aba(arm, R, p, P, S, tau0, rows)]


def _mobility_crba(arm, J, tau0):
    n, m = arm.model.n, J.shape[0]
    B = J.T if tau0 is None else cs.horzcat(J.T, tau0)
    Z, d = ldl_half(ldl(crba(arm)), B)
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
    d = p + cs.mtimes(R, _dm(body.com)) - P
    Ic = cs.mtimes(cs.mtimes(R, _dm(body.inertia)), R.T)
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
