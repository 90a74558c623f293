"""Rigid-body kinematics of a :class:`~impgen.arm.model.Model` in ``casadi.SX``.

Link poses from the joint positions, in the base or in a chosen link's frame; the tool
Jacobian; and the forward Newton–Euler passes of velocity and acceleration, which give
G = J̇·qd here and the inverse dynamics in :mod:`impgen.arm.dynamics`. Vectors are 3×1 SX,
frames link-local unless said otherwise.
"""

import casadi as cs
import numpy as np

from ..contracts import JointKind, Task

__all__ = ["Arm", "skew", "dm", "task_rows", "task_wrench", "forward_linear", "sum_passes"]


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


def dm(a):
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
            rot0, pos0 = dm(body.origin[:3, :3]), dm(body.origin[:3, 3])
            if body.kind is JointKind.REVOLUTE:
                E = cs.mtimes(rot0, _axis_rotation(body.axis, cs.cos(q[i]), cs.sin(q[i])))
                r = pos0
            else:
                E = rot0
                r = pos0 + cs.mtimes(rot0, dm(body.axis)) * q[i]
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
        self.r_tool = dm(tool[:3, 3])  # tool point in the last link frame
        self.p_tool_rel = pk[-1] + cs.mtimes(Rk[-1], self.r_tool)
        R_tool_rel = cs.mtimes(Rk[-1], dm(tool[:3, :3]))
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
            z = cs.mtimes(R[i], dm(body.axis))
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
            w, wd, a = sum_passes(self.velocity_pass(qd), forward_linear(self, qdd, None))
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
        E, r, ax = arm.E[i], arm.r[i], dm(body.axis)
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


def forward_linear(arm, qdd, a_base):
    """Forward pass of the terms linear in (qdd, a_base) alone: zero velocity.

    Returns per-link (None, ω̇, a); added to the velocity-product pass it gives the full
    pass, by linearity of the accelerations in (qdd, a_base) at fixed (q, qd).
    """
    wd_p, a_p = cs.SX.zeros(3, 1), (a_base if a_base is not None else cs.SX.zeros(3, 1))
    wds, accs = [], []
    for i, body in enumerate(arm.model.bodies):
        E, r, ax = arm.E[i], arm.r[i], dm(body.axis)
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


def sum_passes(vp, lin):
    return vp[0], [a + b for a, b in zip(vp[1], lin[1])], [a + b for a, b in zip(vp[2], lin[2])]


def task_wrench(task, F):
    """A task-space wrench (m×1, base frame) as base-frame force and moment, 3×1 each."""
    six = [cs.SX.zeros(1, 1)] * 6
    for k, row in enumerate(Task(task).rows):
        six[row] = F[k]
    return cs.vertcat(*six[:3]), cs.vertcat(*six[3:])
