"""Where a two-joint planar arm produces an end-point stiffness without feedback, from mono-
and biarticular actuator stiffnesses (Hogan 1985, Fig. 3 and Appendix III).

Stiffnesses in N/m at the end-point, N·m/rad at the joints; angles in rad, base frame.
"""

import math

import numpy as np

from .evaluate import Evaluator, planar_geometry
from .roots import bisect, merge, zeros_along

__all__ = ["actuator_stiffness", "actuator_split", "feasibility"]


def actuator_stiffness(Ks, Ke, Kt, signs=(1.0, 1.0)):
    """Joint stiffness (2×2, the spec's joint coordinates q) of a monoarticular shoulder
    stiffness Ks, elbow stiffness Ke and biarticular Kt with equal moment arms, eqs.
    (22)–(23): Ks·e1·e1ᵀ + Ke·e2·e2ᵀ + Kt·b·bᵀ, b = (s1, s2).

    s_i = ±1 is the sign of joint i's axis along base z: the paper's relative angles are
    ρ_i = s_i·q_i (+ a constant), and the biarticular actuator stretches with ρ1 + ρ2, the
    absolute angle of link 2. With s = (1, 1) this is [[Ks + Kt, Kt], [Kt, Ke + Kt]].
    """
    b = np.asarray(signs, dtype=float)
    return np.diag([Ks, Ke]).astype(float) + Kt * np.outer(b, b)


def actuator_split(K_o, signs=(1.0, 1.0)):
    """The unique (Ks, Ke, Kt) with :func:`actuator_stiffness` = K_o (2×2 symmetric):
    Kt = s1·s2·K_o[0,1], Ks = K_o[0,0] − Kt, Ke = K_o[1,1] − Kt (arrays broadcast over
    leading axes). K_o is producible without feedback iff all three are ≥ 0; with Kt = 0
    (no biarticular actuator) iff K_o[0,1] = 0 and both diagonals are ≥ 0."""
    K_o = np.asarray(K_o, dtype=float)
    Kt = signs[0] * signs[1] * K_o[..., 0, 1]
    return K_o[..., 0, 0] - Kt, K_o[..., 1, 1] - Kt, Kt


def _joint_stiffness_fn(ev, Kx):
    """q (2,) → (K_o = Jᵀ·Kx·J, tolerance scale ‖Kx‖·‖J‖²)."""
    def fn(q):
        J = ev.J(q)
        return J.T @ Kx @ J, np.linalg.norm(Kx) * np.sum(J * J)
    return fn


def _isotropic(Kx):
    k = np.trace(Kx) / len(Kx)
    return k > 0 and np.allclose(Kx, k * np.eye(len(Kx)), rtol=0, atol=1e-12 * abs(k))


def feasibility(model, Kx, q1, q2, tol=1e-9, ev=None):
    """Where a two-joint planar arm produces the end-point stiffness ``Kx`` (2×2, N/m)
    without feedback, from actuator stiffnesses Ks, Ke, Kt ≥ 0 (Appendix III).

    At q the joint stiffness needed is K_o = Jᵀ·Kx·J (J = ∂X/∂q in the spec's joint
    coordinates); the actuators give :func:`actuator_stiffness`. Equality has the unique
    solution :func:`actuator_split`, so Kx is feasible with the biarticular term iff
    Kt = s1·s2·K_o12 ≥ 0, Ks = K_o11 − Kt ≥ 0, Ke = K_o22 − Kt ≥ 0, and without it iff
    K_o12 = 0, K_o11 ≥ 0, K_o22 ≥ 0. The achievable joint stiffnesses form a convex cone,
    so the answer is the same for every positive multiple of Kx. Tolerance: ``tol`` ×
    ‖Kx‖·‖J‖_F².

    ``q1``, ``q2``: sorted grids (rad) of the two joints. Returns a dict: ``K``, ``q1``,
    ``q2``, ``signs``; ``x`` (len q1 × len q2 × 2) the end-points; ``with_biarticular``:
    ``feasible`` (bool grid, [i, j] at q1[i], q2[j]), the ``Ks``, ``Ke``, ``Kt`` grids,
    ``fraction``, and for an isotropic Kx (only q2 matters then) ``elbow_ranges``, the q2
    intervals with their ends refined by bisection; ``without_biarticular``: ``points``
    (q1, q2), for each grid q1 the q2 where K_o12 = 0 (a curve, of zero area on the grid,
    so found by root finding along q2: sign changes and touching zeros), with their
    ``Ks``, ``Ke``, and for an isotropic Kx the ``elbow_angles``.
    """
    ev = ev or Evaluator(model)
    planar_geometry(model, ev, 2)
    signs = tuple(float(v) for v in np.sign(ev.axes(np.zeros(2))[2]))
    Kx = np.asarray(Kx, dtype=float)
    q1, q2 = np.asarray(q1, dtype=float), np.asarray(q2, dtype=float)
    Q = np.array(np.meshgrid(q1, q2, indexing="ij")).reshape(2, -1)
    Js = ev.batch("J", Q)
    K_o = np.einsum("kai,ab,kbj->kij", Js, Kx, Js)
    scale = np.linalg.norm(Kx) * np.sum(Js * Js, axis=(1, 2))
    Ks, Ke, Kt = actuator_split(K_o, signs)
    margin = np.minimum(np.minimum(Ks, Ke), Kt) / np.where(scale > 0, scale, 1.0)
    shape = (len(q1), len(q2))
    feasible = (margin >= -tol).reshape(shape)
    with_bi = {"feasible": feasible, "Ks": Ks.reshape(shape), "Ke": Ke.reshape(shape),
               "Kt": Kt.reshape(shape), "fraction": float(feasible.mean()),
               "elbow_ranges": None}
    K_of = _joint_stiffness_fn(ev, Kx)
    off_grid = (signs[0] * signs[1] * K_o[:, 0, 1]).reshape(shape)
    without = _without_biarticular(K_of, signs, q1, q2, off_grid, scale.reshape(shape), tol)
    if _isotropic(Kx):
        angles = sorted(without["points"][:, 1])
        without["elbow_angles"] = np.array(merge(
            angles, lambda t: abs(K_of(np.array([q1[0], t]))[0][0, 1]),
            math.sqrt(tol) * (q2[-1] - q2[0])))
        with_bi["elbow_ranges"] = _elbow_ranges(K_of, signs, q1[0], q2, feasible[0], tol)
    return {"K": Kx, "q1": q1, "q2": q2, "signs": signs,
            "x": ev.batch("x", Q)[:, :, 0].reshape(*shape, 2),
            "with_biarticular": with_bi, "without_biarticular": without}


def _without_biarticular(K_of, signs, q1, q2, off_grid, scale, tol):
    """:func:`feasibility`'s ``without_biarticular`` (``elbow_angles`` left None): for each
    q1, the q2 where K_o12 = 0 (roots along q2 from the grid values ``off_grid`` of
    s1·s2·K_o12, ``scale`` their tolerance scale) with K_o11, K_o22 ≥ 0 there."""
    points, gains = [], []
    for i, a in enumerate(q1):
        def off(t, a=a):
            K, s = K_of(np.array([a, t]))
            return signs[0] * signs[1] * K[0, 1], s
        for t in zeros_along(off, q2, off_grid[i], scale[i], tol):
            K, s = K_of(np.array([a, t]))
            if K[0, 0] >= -tol * s and K[1, 1] >= -tol * s:
                points.append((a, t))
                gains.append((K[0, 0], K[1, 1]))
    return {"points": np.array(points).reshape(-1, 2), "Ks": np.array([g[0] for g in gains]),
            "Ke": np.array([g[1] for g in gains]), "elbow_angles": None}


def _elbow_ranges(K_of, signs, a, q2, column_ok, tol):
    """Maximal q2 intervals where ``column_ok``, ends refined by bisection of the margin."""
    def margin(t):
        K, s = K_of(np.array([a, t]))
        Ks, Ke, Kt = actuator_split(K, signs)
        return min(Ks, Ke, Kt) / s + tol  # the same tolerance as the grid's verdict
    ranges, k, n = [], 0, len(q2)
    while k < n:
        if not column_ok[k]:
            k += 1
            continue
        j = k
        while j + 1 < n and column_ok[j + 1]:
            j += 1
        lo = q2[k] if k == 0 else bisect(margin, q2[k - 1], q2[k])
        hi = q2[j] if j == n - 1 else bisect(margin, q2[j], q2[j + 1])
        ranges.append((lo, hi))
        k = j + 1
    return np.array(ranges).reshape(-1, 2)
