"""The symbolic path of a model (:func:`impgen.law.quantities`) evaluated numerically, and the
single-configuration analysis of a model built on it.

Everything is SI and in the base frame; joint positions in rad (m for prismatic joints).
"""

import math

import casadi as cs
import numpy as np

from ..arm.kinematics import Arm
from ..contracts import JointKind, Task
from ..errors import ImpgenError
from ..law import quantities
from .matrices import analyze_matrices

__all__ = ["Evaluator", "analyze", "planar_geometry"]


class Evaluator:
    """The symbolic path of ``model``, evaluated numerically at joint positions q (n,).

    ``J(q)`` (m×n), ``I(q)`` (n×n), ``x(q)`` task coordinates, ``points(q)`` (3×(n+2)):
    the base origin, each link frame's origin (joint i's origin for revolute joints) and
    the tool point, base frame, m; ``axes(q)`` (3×n) the joint axes, unit, base frame.
    ``batch(name, Q)`` evaluates ``J``, ``I`` or ``x`` at the columns of Q (n×N).
    """

    def __init__(self, model):
        self.model = model
        fns = quantities(model)
        self._fn = {"J": fns["J"], "I": fns["I"], "x": fns["x"]}
        q = cs.SX.sym("q", model.n)
        arm = Arm(model, q)
        pts = cs.horzcat(cs.SX.zeros(3, 1), *arm.p, arm.p_tool)
        axes = cs.horzcat(*[cs.mtimes(arm.R[i], cs.DM(np.asarray(b.axis, dtype=float)))
                            for i, b in enumerate(model.bodies)])
        self._fn["points"] = cs.Function("points", [q], [pts])
        self._fn["axes"] = cs.Function("axes", [q], [axes])

    def _call(self, name, q):
        return np.array(self._fn[name](np.asarray(q, dtype=float)), dtype=float)

    def J(self, q):
        return self._call("J", q)

    def I(self, q):  # noqa: E743 (the paper's name)
        return self._call("I", q)

    def x(self, q):
        return self._call("x", q)

    def points(self, q):
        return self._call("points", q)

    def axes(self, q):
        return self._call("axes", q)

    def batch(self, name, Q):
        """``name`` at every column of Q (n×N): array (N, rows, cols)."""
        Q = np.asarray(Q, dtype=float)
        fn = self._fn[name]
        out = np.array(fn.map(Q.shape[1])(Q), dtype=float)
        rows, cols = fn.size_out(0)
        return out.reshape(rows, Q.shape[1], cols).transpose(1, 0, 2)


def analyze(model, q, K_joint=None, ev=None):
    """:func:`~impgen.analysis.matrices.analyze_matrices` at joint positions ``q`` (n,), from
    the symbolic path's J(q) and I(q); ``K_joint`` an n×n joint stiffness or None; ``ev`` an
    :class:`Evaluator` of ``model`` to reuse."""
    ev = ev or Evaluator(model)
    q = np.asarray(q, dtype=float)
    return analyze_matrices(ev.J(q), ev.I(q), K_joint)


def planar_geometry(model, ev, n):
    """Joint points, link lengths and angle offsets of an n-joint revolute planar arm.

    Returns a dict: ``origin`` joint 1's origin (2,), m; ``L`` the n distances from each
    joint's origin to the next (the last to the tool point), m; ``alpha`` their absolute
    angles at q = 0, rad; ``s`` the sign (±1) of each joint axis along base z. Raises
    :class:`ImpgenError` for any other arm (the sweeps' precondition).
    """
    if (model.task is not Task.PLANAR or model.n != n
            or any(b.kind is not JointKind.REVOLUTE for b in model.bodies)):
        raise ImpgenError(f"this sweep needs a planar arm (task {Task.PLANAR!r}) of {n} "
                          f"revolute joints; {model.name!r} has {model.n} joints, "
                          f"task {model.task!r}")
    zero = np.zeros(n)
    pts = ev.points(zero)[:2, 1:]  # joint origins, then the tool point
    signs = ev.axes(zero)[2]
    if not np.allclose(np.abs(signs), 1.0, atol=1e-9):
        raise ImpgenError("this sweep needs every joint axis along base ±z")
    links = np.diff(pts, axis=1)
    lengths = np.linalg.norm(links, axis=0)
    if np.any(lengths < 1e-9):
        raise ImpgenError("this sweep needs links of non-zero length between the joints")
    return {"origin": pts[:, 0], "L": lengths,
            "alpha": [math.atan2(v[1], v[0]) for v in links.T], "s": np.sign(signs)}
