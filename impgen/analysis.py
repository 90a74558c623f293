"""End-point mobility, apparent mass and stiffness of an arm, and ``impgen analyze``.

Hogan (1985), Part II: the end-point mobility W = J·I⁻¹·Jᵀ (eq. 19, Appendix II), the
apparent mass 1/(uᵀ·W·u) it gives along a unit direction u at rest, the ellipsoid of
gyration, the end-point stiffness seen through a joint stiffness, K_o = Jᵀ·K_x·J
(Appendix III), and two sweeps: the self-motion of a three-joint planar arm with its
end-point fixed (Fig. 2, Table 1), and where a two-joint planar arm can produce an
end-point stiffness from mono- and biarticular actuator stiffnesses alone (Fig. 3,
Appendix III).

The matrix functions (:func:`mobility` ... :func:`condition_number`) take plain numpy
arrays, so tests can feed them :mod:`impgen.reference` as well; the model functions
(:func:`analyze`, :func:`redundancy_sweep`, :func:`feasibility`) evaluate the symbolic path
(:func:`impgen.law.quantities`) numerically. Everything is SI and in the base frame;
joint angles in rad. An infinite value (the apparent mass along a direction the end-point
cannot be accelerated in, the condition number of a singular J) is ``math.inf`` in Python
and ``null`` in JSON.
"""

import json
import math

import casadi as cs
import numpy as np

from . import dynamics
from .contracts import JointKind
from .errors import ImpgenError
from .paths import OutputFile
from .law import quantities

__all__ = [
    "mobility", "effective_mass", "principal", "endpoint_stiffness", "manipulability",
    "condition_number", "analyze_matrices", "Evaluator", "analyze", "redundancy_sweep",
    "actuator_stiffness", "actuator_split", "feasibility", "parse_matrix", "format_analysis",
    "format_redundancy", "format_feasibility", "plot_analysis", "plot_redundancy",
    "plot_feasibility", "add_cli", "run",
]

ZERO_RTOL = 1e-12  # an eigenvalue at or below ZERO_RTOL × the largest counts as zero
SINGULAR_COND = 1e12  # a square J with a larger condition number counts as singular

_AXES = {"planar": ("x", "y"), "planar_pose": ("x", "y", "phi"), "position": ("x", "y", "z"),
         "pose": ("x", "y", "z", "rx", "ry", "rz")}
_LINEAR = {"planar": 2, "planar_pose": 2, "position": 3, "pose": 3}


# ---------------------------------------------------------------- matrices

def mobility(J, I):
    """End-point mobility W = J·I⁻¹·Jᵀ (m×m), eq. (19).

    ``J`` (m×n) task Jacobian, ``I`` (n×n) joint-space inertia (symmetric positive
    definite). Solves with I; J is never inverted, so any m and n work. At rest, a wrench
    F on the end-point gives the end-point acceleration W·F (Appendix II).
    """
    J = np.asarray(J, dtype=float)
    W = J @ np.linalg.solve(np.asarray(I, dtype=float), J.T)
    return 0.5 * (W + W.T)


def effective_mass(W, u=None):
    """Apparent mass 1/(uᵀ·W·u) felt at rest by a force along the unit vector ``u`` (m,).

    Without ``u``, the m masses along the task axes, 1/W_ii (kg along linear axes, kg·m²
    about angular ones). ``math.inf`` where uᵀ·W·u vanishes (no acceleration that way).
    """
    W = np.asarray(W, dtype=float)
    scale = max(np.trace(W), 0.0)
    if u is None:
        den = np.diag(W)
        return np.array([math.inf if d <= ZERO_RTOL * scale else 1.0 / d for d in den])
    u = np.asarray(u, dtype=float)
    u = u / np.linalg.norm(u)
    den = u @ W @ u
    return math.inf if den <= ZERO_RTOL * scale else 1.0 / den


def _unit_sign(v):
    """``v`` (unit) with the sign making its largest-magnitude component positive (the
    first such component when several tie within 1e-9)."""
    k = int(np.flatnonzero(np.abs(v) >= np.abs(v).max() - 1e-9)[0])
    return v if v[k] > 0 else -v


def principal(W):
    """Principal apparent masses of W, their directions and the axes of gyration.

    Returns ``(masses, directions, gyration)``: masses 1/λ_i for the eigenvalues λ_i of
    W, largest first (``math.inf`` for λ_i ≤ ZERO_RTOL·λ_max); ``directions`` (m×m) the
    unit eigenvectors as rows, each signed so that its largest-magnitude component is
    positive; ``gyration`` the semi-axes √(mass_i) of the ellipsoid of gyration
    pᵀ·W·p = 1, the end-point momenta p (N·s) of kinetic energy ½ J (Appendix II).
    """
    lam, vec = np.linalg.eigh(np.asarray(W, dtype=float))  # ascending: masses descending
    top = max(lam[-1], 0.0)
    masses = np.array([math.inf if x <= ZERO_RTOL * top else 1.0 / x for x in lam])
    directions = np.array([_unit_sign(vec[:, i]) for i in range(len(lam))])
    return masses, directions, np.sqrt(masses)


def _eig_desc(A, invert):
    """(values, directions as rows) of symmetric A, largest value first; with ``invert``,
    the values are 1/eigenvalue (``math.inf`` for a zero eigenvalue)."""
    lam, vec = np.linalg.eigh(0.5 * (A + A.T))
    if invert:
        top = max(np.abs(lam).max(), 0.0)
        vals = np.array([math.inf if abs(x) <= ZERO_RTOL * top else 1.0 / x for x in lam])
    else:
        vals = lam[::-1]
        vec = vec[:, ::-1]
    order = np.argsort(-vals, kind="stable") if invert else np.arange(len(vals))
    return vals[order], np.array([_unit_sign(vec[:, i]) for i in order])


def endpoint_stiffness(J, K_joint):
    """End-point stiffness K_x seen through the joint stiffness K_o (Appendix III).

    ``J`` (m×n), ``K_joint`` K_o (n×n, symmetric; N·m/rad or N/m). Returns a dict:

    - square, regular J (m = n): ``K`` = J⁻ᵀ·K_o·J⁻¹ by two solves, the unique K_x with
      K_o = Jᵀ·K_x·J; ``compliance`` C_x = J·K_o⁻¹·Jᵀ = K_x⁻¹ when K_o is invertible;
    - otherwise the compliance form, which needs an invertible K_o: C_x = J·K_o⁻¹·Jᵀ, the
      end-point displacement per unit end-point force with the joints at static
      equilibrium; ``K`` = C_x⁻¹ when C_x is invertible (m < n: the redundant joints
      settle at minimum potential energy), else None. For m > n (or a singular J) C_x
      is singular: the end-point cannot move off the range of J, K_x is infinite (not
      unique) there, and ``K`` is None;
    - ``principal_stiffnesses`` (largest first, ``math.inf`` where C_x has a zero
      eigenvalue) and ``principal_directions`` (unit rows): the stiffness ellipse or
      ellipsoid; ``form`` names the formula used.
    """
    J = np.asarray(J, dtype=float)
    K_o = np.asarray(K_joint, dtype=float)
    m, n = J.shape
    K_o_regular = np.linalg.cond(K_o) < 1.0 / ZERO_RTOL
    compliance = J @ np.linalg.solve(K_o, J.T) if K_o_regular else None
    if m == n and np.linalg.cond(J) < SINGULAR_COND:
        K = np.linalg.solve(J.T, np.linalg.solve(J.T, K_o).T).T
        K = 0.5 * (K + K.T)
        values, directions = _eig_desc(K, invert=False)
        form = "K_x = J^-T K_o J^-1"
    else:
        if compliance is None:
            raise ImpgenError("the joint stiffness is singular and J is not square and "
                              "regular: the compliance form J K_o^-1 J^T needs an "
                              "invertible joint stiffness")
        compliance = 0.5 * (compliance + compliance.T)
        values, directions = _eig_desc(compliance, invert=True)
        regular = np.all(np.isfinite(values)) and m <= n
        K = np.linalg.solve(compliance, np.eye(m)) if regular else None
        if K is not None:
            K = 0.5 * (K + K.T)
        form = ("K_x = (J K_o^-1 J^T)^-1" if K is not None else
                "compliance C_x = J K_o^-1 J^T only (K_x infinite off the range of J)")
    if compliance is not None:
        compliance = 0.5 * (compliance + compliance.T)
    return {"joint_stiffness": K_o, "K": K, "compliance": compliance,
            "principal_stiffnesses": values, "principal_directions": directions,
            "form": form}


def manipulability(J):
    """Yoshikawa's manipulability √det(J·Jᵀ): the product of J's singular values (0 for
    m > n, where J·Jᵀ is singular)."""
    J = np.asarray(J, dtype=float)
    if J.shape[0] > J.shape[1]:
        return 0.0
    return float(np.prod(np.linalg.svd(J, compute_uv=False)))


def condition_number(J):
    """σ_max/σ_min of J over its min(m, n) singular values; ``math.inf`` if singular."""
    sv = np.linalg.svd(np.asarray(J, dtype=float), compute_uv=False)
    if sv[-1] <= 1e-15 * sv[0] or sv[0] == 0.0:
        return math.inf
    return float(sv[0] / sv[-1])


def analyze_matrices(J, I, K_joint=None):
    """The single-configuration analysis from J (m×n) and I (n×n): a dict with keys
    mobility, effective_mass, principal_masses, principal_directions, gyration_axes,
    stiffness (None without ``K_joint``, else :func:`endpoint_stiffness`),
    manipulability, condition_number."""
    W = mobility(J, I)
    masses, directions, gyration = principal(W)
    return {
        "mobility": W, "effective_mass": effective_mass(W), "principal_masses": masses,
        "principal_directions": directions, "gyration_axes": gyration,
        "stiffness": None if K_joint is None else endpoint_stiffness(J, K_joint),
        "manipulability": manipulability(J), "condition_number": condition_number(J),
    }


# ---------------------------------------------------------------- model evaluation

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
        arm = dynamics.Arm(model, q)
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
    """:func:`analyze_matrices` at joint positions ``q`` (n,), from the symbolic path's
    J(q) and I(q); ``K_joint`` an n×n joint stiffness or None; ``ev`` an
    :class:`Evaluator` of ``model`` to reuse."""
    ev = ev or Evaluator(model)
    q = np.asarray(q, dtype=float)
    return analyze_matrices(ev.J(q), ev.I(q), K_joint)


# ---------------------------------------------------------------- redundancy (Fig. 2)

def _wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def _angle(v):
    return math.atan2(v[1], v[0])


def _planar_geometry(model, ev, n):
    """Joint points, link lengths and angle offsets of an n-joint revolute planar arm."""
    if model.task != "planar" or model.n != n or any(b.kind is not JointKind.REVOLUTE for b in model.bodies):
        raise ImpgenError(f"this sweep needs a planar arm (task 'planar') of {n} revolute "
                          f"joints; {model.name!r} has {model.n} joints, task {model.task!r}")
    zero = np.zeros(n)
    pts = ev.points(zero)[:2, 1:]  # joint origins, then the tool point
    signs = ev.axes(zero)[2]
    if not np.allclose(np.abs(signs), 1.0, atol=1e-9):
        raise ImpgenError("this sweep needs every joint axis along base ±z")
    links = np.diff(pts, axis=1)
    lengths = np.linalg.norm(links, axis=0)
    if np.any(lengths < 1e-9):
        raise ImpgenError("this sweep needs links of non-zero length between the joints")
    return {"origin": pts[:, 0], "L": lengths, "alpha": [_angle(v) for v in links.T],
            "s": np.sign(signs)}


def _two_link_ik(g, target, elbow):
    """(q1, q2) placing joint 3's origin (2-link wrist) at ``target``, or None if out of
    reach; ``elbow`` ±1 picks the sign of the relative angle between links 1 and 2."""
    L1, L2 = g["L"][0], g["L"][1]
    d = np.asarray(target) - g["origin"]
    c = (d @ d - L1 * L1 - L2 * L2) / (2 * L1 * L2)
    if abs(c) > 1.0 + 1e-12:
        return None
    gamma = elbow * math.acos(min(1.0, max(-1.0, c)))
    theta1 = _angle(d) - math.atan2(L2 * math.sin(gamma), L1 + L2 * math.cos(gamma))
    s, a = g["s"], g["alpha"]
    q1 = (theta1 - a[0]) / s[0]
    q2 = (gamma - (a[1] - a[0])) / s[1]
    return q1, q2


def _within(q, limits):
    """q (n,) moved by multiples of 2π into the joint limits, or None if impossible."""
    q = _wrap(q)
    if limits is None:
        return q
    out = []
    for qi, (lo, hi) in zip(q, limits):
        lo = -math.inf if lo is None else lo
        hi = math.inf if hi is None else hi
        fits = [qi + k * 2 * np.pi for k in (0, -1, 1, -2, 2) if lo <= qi + k * 2 * np.pi <= hi]
        if not fits:
            return None
        out.append(fits[0])
    return np.array(out)


def redundancy_sweep(model, x, phi=None, limits=None, ev=None):
    """Self-motion of a three-joint planar arm with its end-point held at ``x`` (Fig. 2).

    The motion is parameterised by φ, the absolute angle (rad, base x-axis) of the
    distal link, the line from joint 3 to the tool point, of length L3: for each φ the
    wrist point x − L3·(cos φ, sin φ) is placed by the two-link inverse kinematics of
    links 1 and 2, both elbow branches (``elbow`` +1 / −1, the sign of the angle from
    link 1 to link 2), where it is reachable and (``limits``: (lower, upper) per joint,
    None for no limit) within the joint limits. ``phi`` defaults to −180° ... 179° in
    steps of 1°. At each configuration it reports the apparent masses (kg) along the
    radial direction toward the shoulder (joint 1's origin), along the tangential
    direction, along base x and y, and the principal masses of W.

    Returns a dict: ``x``, ``shoulder``, ``radial``, ``tangential`` (unit vectors),
    ``branches`` (a list, per elbow sign, of columns ``phi``, ``q``, ``radial_mass``,
    ``tangential_mass``, ``effective_mass``, ``principal_masses``), and
    ``ninety_degree_ratio``: the largest ratio of radial masses at φ and φ + 90° on one
    branch (the paper's "factor of six"), with its ``phi`` pair and ``elbow``.
    """
    ev = ev or Evaluator(model)
    g = _planar_geometry(model, ev, 3)
    x = np.asarray(x, dtype=float)
    inward = g["origin"] - x
    if np.linalg.norm(inward) < 1e-9:
        raise ImpgenError("the end-point is at the shoulder: no radial direction")
    radial = inward / np.linalg.norm(inward)
    tangential = np.array([-radial[1], radial[0]])
    phi = np.radians(np.arange(-180.0, 180.0, 1.0)) if phi is None else np.asarray(phi, float)
    s, a, L3 = g["s"], g["alpha"], g["L"][2]
    tol = 1e-9 * max(1.0, g["L"].sum())
    branches = []
    for elbow in (1, -1):
        cols = {k: [] for k in ("phi", "q", "radial_mass", "tangential_mass",
                                "effective_mass", "principal_masses")}
        for ph in phi:
            q12 = _two_link_ik(g, x - L3 * np.array([math.cos(ph), math.sin(ph)]), elbow)
            if q12 is None:
                continue
            q3 = (ph - a[2] - s[0] * q12[0] - s[1] * q12[1]) / s[2]
            q = _within(np.array([q12[0], q12[1], q3]), limits)
            if q is None:
                continue
            if np.linalg.norm(ev.x(q).ravel() - x) > tol:
                raise ImpgenError("the redundancy sweep's inverse kinematics does not fit "
                                  "this arm's geometry")
            W = mobility(ev.J(q), ev.I(q))
            cols["phi"].append(float(_wrap(ph)))
            cols["q"].append(q)
            cols["radial_mass"].append(effective_mass(W, radial))
            cols["tangential_mass"].append(effective_mass(W, tangential))
            cols["effective_mass"].append(effective_mass(W))
            cols["principal_masses"].append(principal(W)[0])
        branches.append({"elbow": elbow, **{k: np.array(v) for k, v in cols.items()}})
    return {"x": x, "shoulder": g["origin"], "radial": radial, "tangential": tangential,
            "branches": branches, "ninety_degree_ratio": _ninety_ratio(branches)}


def _ninety_ratio(branches):
    """Largest radial-mass ratio between φ and φ + 90° on one branch."""
    best = {"ratio": None, "phi": None, "elbow": None}
    for b in branches:
        if len(b["phi"]) == 0:
            continue
        gap = _wrap(b["phi"][None, :] - b["phi"][:, None] - np.pi / 2)
        i, j = np.nonzero(np.abs(gap) < 1e-9)
        for ii, jj in zip(i, j):
            r = b["radial_mass"][ii] / b["radial_mass"][jj]
            r = max(r, 1.0 / r)
            if best["ratio"] is None or r > best["ratio"]:
                best = {"ratio": float(r), "phi": [float(b["phi"][ii]), float(b["phi"][jj])],
                        "elbow": b["elbow"]}
    return best


# ---------------------------------------------------------------- feasibility (Fig. 3)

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


def _bisect(f, a, b, iters=60):
    """A sign change of f in [a, b] (f(a), f(b) of opposite signs), by bisection."""
    fa = f(a)
    for _ in range(iters):
        c = 0.5 * (a + b)
        fc = f(c)
        if (fc > 0) == (fa > 0):
            a, fa = c, fc
        else:
            b = c
    return 0.5 * (a + b)


def _golden_min(f, a, b, iters=60):
    """argmin of f on [a, b] by golden-section search (f unimodal there)."""
    r = (math.sqrt(5) - 1) / 2
    c, d = b - r * (b - a), a + r * (b - a)
    fc, fd = f(c), f(d)
    for _ in range(iters):
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - r * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + r * (b - a)
            fd = f(d)
    return c if fc < fd else d


def _zeros_along(f, grid, vals, scale, tol):
    """The zeros of f on the span of the sorted 1-D ``grid``, given its samples ``vals``
    and tolerance scales ``scale`` there: sampled zeros (|f| ≤ tol·scale), sign changes
    refined by bisection, and touching zeros (local minima of |f| refined by golden
    section, kept if |f| ≤ tol·scale there). ``f(t)`` returns (value, scale)."""
    roots = [t for t, v, s in zip(grid, vals, scale) if abs(v) <= tol * s]
    value = lambda t: f(t)[0]  # noqa: E731
    change = np.sign(vals[:-1]) * np.sign(vals[1:]) < 0
    for k in np.flatnonzero(change):
        roots.append(_bisect(value, grid[k], grid[k + 1]))
    mag = np.abs(vals)
    for k in range(len(grid)):
        lo, hi = max(k - 1, 0), min(k + 1, len(grid) - 1)
        if mag[k] <= tol * scale[k] or mag[k] > min(mag[lo], mag[hi]) or change[lo:hi].any():
            continue
        t = _golden_min(lambda u: abs(value(u)), grid[lo], grid[hi])
        v, s = f(t)
        if abs(v) <= tol * s:
            roots.append(t)
    return _merge(sorted(roots), lambda t: abs(f(t)[0]) / max(f(t)[1], 1e-300),
                  math.sqrt(tol) * (grid[-1] - grid[0]))


def _merge(roots, badness, gap):
    """Sorted ``roots`` with each cluster (neighbours within ``gap``) reduced to its member
    of least ``badness``. Near a touching zero |f| stays under the tolerance over a width
    of about √tol, and rounding there can fake sign changes: one zero, several finds."""
    out, cluster = [], []
    for t in roots + [math.inf]:
        if cluster and t - cluster[-1] > gap:
            out.append(min(cluster, key=badness))
            cluster = []
        cluster.append(t)
    return out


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
    _planar_geometry(model, ev, 2)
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
    scale = scale.reshape(shape)
    points, gains = [], []
    for i, a in enumerate(q1):
        def off(t, a=a):
            K, s = K_of(np.array([a, t]))
            return signs[0] * signs[1] * K[0, 1], s
        for t in _zeros_along(off, q2, off_grid[i], scale[i], tol):
            K, s = K_of(np.array([a, t]))
            if K[0, 0] >= -tol * s and K[1, 1] >= -tol * s:
                points.append((a, t))
                gains.append((K[0, 0], K[1, 1]))
    without = {"points": np.array(points).reshape(-1, 2), "Ks": np.array([g[0] for g in gains]),
               "Ke": np.array([g[1] for g in gains]), "elbow_angles": None}
    if _isotropic(Kx):
        angles = sorted(without["points"][:, 1])
        without["elbow_angles"] = np.array(_merge(
            angles, lambda t: abs(K_of(np.array([q1[0], t]))[0][0, 1]),
            math.sqrt(tol) * (q2[-1] - q2[0])))
        with_bi["elbow_ranges"] = _elbow_ranges(K_of, signs, q1[0], q2, feasible[0], tol)
    return {"K": Kx, "q1": q1, "q2": q2, "signs": signs,
            "x": ev.batch("x", Q)[:, :, 0].reshape(*shape, 2),
            "with_biarticular": with_bi, "without_biarticular": without}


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
        lo = q2[k] if k == 0 else _bisect(margin, q2[k - 1], q2[k])
        hi = q2[j] if j == n - 1 else _bisect(margin, q2[j], q2[j + 1])
        ranges.append((lo, hi))
        k = j + 1
    return np.array(ranges).reshape(-1, 2)


# ---------------------------------------------------------------- parsing and output

def _floats(text, what):
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ImpgenError(f"{what}: expected comma-separated numbers, got {text!r}") from None


def parse_matrix(text, size, what="stiffness"):
    """A size×size symmetric matrix from a scalar ``k`` (k·1), a diagonal ``a,b,...``, or
    the full matrix as rows separated by ';' (``a,b;c,d``)."""
    rows = [_floats(r, what) for r in text.split(";") if r.strip()]
    if len(rows) == 1 and len(rows[0]) == 1:
        K = rows[0][0] * np.eye(size)
    elif len(rows) == 1 and len(rows[0]) == size:
        K = np.diag(rows[0])
    elif len(rows) == size and all(len(r) == size for r in rows):
        K = np.array(rows)
    else:
        raise ImpgenError(f"{what}: expected a scalar, {size} diagonal values, or {size} rows "
                          f"of {size} values separated by ';', got {text!r}")
    if not np.all(np.isfinite(K)) or not np.allclose(K, K.T, rtol=0,
                                                      atol=1e-12 * max(np.abs(K).max(), 1)):
        raise ImpgenError(f"{what}: the matrix must be finite and symmetric, got {text!r}")
    return 0.5 * (K + K.T)


def _jsonable(value):
    """Lists, floats and None for json.dumps(allow_nan=False); non-finite floats → None."""
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


def _g(v):
    return "inf" if not math.isfinite(v) else f"{v:.6g}"


def _vec(v):
    return "[" + ", ".join(f"{x + 0.0: .4f}" for x in np.round(v, 4)) + "]"


def _matrix_lines(A, indent="    "):
    A = np.atleast_2d(A)
    cells = [[f"{v:.6g}" for v in row] for row in A]
    width = max(len(c) for row in cells for c in row)
    return [indent + "[ " + "  ".join(c.rjust(width) for c in row) + " ]" for row in cells]


def _mass_units(task):
    lin = _LINEAR[task]
    return ["kg" if i < lin else "kg*m^2" for i in range(len(_AXES[task]))]


def format_analysis(model, q, result):
    """The single-configuration analysis as a readable table (a string)."""
    task, axes = model.task, _AXES[model.task]
    units = _mass_units(task)
    names = ", ".join(b.name for b in model.bodies)
    qs = ", ".join(f"{v:.6g}" for v in q)
    out = [f"{model.name} at q = ({qs}) [{names}], rad/m; task {task} "
           f"({', '.join(axes)}), base frame",
           "mobility W = J I^-1 J^T (end-point acceleration per unit force at rest):"]
    out += _matrix_lines(result["mobility"])
    out.append("effective mass along each task axis, 1/W_ii:")
    out += [f"    {a:>3}  {_g(v)} {u}" for a, v, u in zip(axes, result["effective_mass"], units)]
    if _LINEAR[task] < len(axes):
        out.append("  (W mixes linear and angular axes: its eigenvalues depend on the units)")
    out.append("principal masses (1/eigenvalues of W), unit directions, gyration semi-axes "
               "sqrt(mass) (momentum in N*s at kinetic energy 1/2 J):")
    for mass, d, gy in zip(result["principal_masses"], result["principal_directions"],
                           result["gyration_axes"]):
        out.append(f"    {_g(mass):>12}  along {_vec(d)}  semi-axis {_g(gy)}")
    st = result["stiffness"]
    if st is None:
        out.append("end-point stiffness: none (give --joint-stiffness)")
    else:
        out.append(f"end-point stiffness from joint stiffness K_o ({st['form']}):")
        if st["K"] is not None:
            out += _matrix_lines(st["K"])
        out.append("  principal stiffnesses along unit directions:")
        for k, d in zip(st["principal_stiffnesses"], st["principal_directions"]):
            out.append(f"    {_g(k):>12}  along {_vec(d)}")
    out.append(f"manipulability sqrt(det(J J^T)): {_g(result['manipulability'])}")
    out.append(f"condition number of J: {_g(result['condition_number'])}")
    return "\n".join(out)


def format_redundancy(model, sweep, every_deg=15.0):
    """The redundancy sweep as a table every ``every_deg`` degrees of φ, and its summary."""
    out = [f"{model.name}: self-motion with the end-point at x = {_vec(sweep['x'])} m; "
           f"phi = absolute angle of the distal link (deg)",
           f"radial: unit {_vec(sweep['radial'])} toward the shoulder at "
           f"{_vec(sweep['shoulder'])} m; tangent: {_vec(sweep['tangential'])}; masses in kg"]
    head = (f"{'elbow':>5} {'phi':>7} {'q1':>8} {'q2':>8} {'q3':>8} {'radial':>9} "
            f"{'tangent':>9} {'m_x':>9} {'m_y':>9} {'M_max':>9} {'M_min':>9}")
    out.append(head)
    for b in sweep["branches"]:
        for k, ph in enumerate(b["phi"]):
            deg = round(math.degrees(ph), 9) + 0.0
            if abs(deg / every_deg - round(deg / every_deg)) > 1e-6:
                continue
            q = np.round(np.degrees(b["q"][k]), 2) + 0.0
            pm = b["principal_masses"][k]
            out.append(f"{'+' if b['elbow'] > 0 else '-':>5} {deg:7.1f} {q[0]:8.2f} {q[1]:8.2f} "
                       f"{q[2]:8.2f} {_g(b['radial_mass'][k]):>9} "
                       f"{_g(b['tangential_mass'][k]):>9} {_g(b['effective_mass'][k][0]):>9} "
                       f"{_g(b['effective_mass'][k][1]):>9} {_g(pm[0]):>9} {_g(pm[1]):>9}")
    for b in sweep["branches"]:
        if len(b["phi"]):
            r = b["radial_mass"]
            i, j = int(np.argmin(r)), int(np.argmax(r))
            out.append(f"elbow {'+' if b['elbow'] > 0 else '-'}: radial mass from {_g(r[i])} kg "
                       f"(phi {math.degrees(b['phi'][i]):.1f}) to {_g(r[j])} kg "
                       f"(phi {math.degrees(b['phi'][j]):.1f}), {len(r)} reachable phi")
        else:
            out.append(f"elbow {'+' if b['elbow'] > 0 else '-'}: unreachable")
    nr = sweep["ninety_degree_ratio"]
    if nr["ratio"] is not None:
        a, b = (math.degrees(v) for v in nr["phi"])
        out.append(f"largest change of the radial mass over 90 deg of hand rotation: "
                   f"x{nr['ratio']:.3f} (phi {a:.1f} -> {b:.1f}, elbow "
                   f"{'+' if nr['elbow'] > 0 else '-'})")
    return "\n".join(out)


def _ranges_text(ranges):
    return ", ".join(f"[{math.degrees(a):.2f}, {math.degrees(b):.2f}]" for a, b in ranges)


def format_feasibility(model, res):
    """The feasibility sweep's summary as text."""
    K = res["K"]
    wb, wo = res["with_biarticular"], res["without_biarticular"]
    n1, n2 = len(res["q1"]), len(res["q2"])
    out = [f"{model.name}: end-point stiffness K_x (N/m) produced without feedback by "
           f"actuator stiffnesses Ks, Ke, Kt >= 0",
           *_matrix_lines(K),
           f"grid: q1 {math.degrees(res['q1'][0]):.1f}..{math.degrees(res['q1'][-1]):.1f} deg "
           f"x q2 {math.degrees(res['q2'][0]):.1f}..{math.degrees(res['q2'][-1]):.1f} deg, "
           f"{n1} x {n2} points",
           f"with the biarticular term Kt: feasible at {wb['feasible'].sum()} of {n1 * n2} grid "
           f"points ({100 * wb['fraction']:.1f} %)"]
    if wb["elbow_ranges"] is not None:
        out.append(f"  q2 ranges (deg): {_ranges_text(wb['elbow_ranges']) or 'none'}")
    out.append(f"without it (Kt = 0; needs K_o12 = 0, a curve): {len(wo['points'])} points on "
               f"the {n1} q1 rows")
    if wo["elbow_angles"] is not None:
        angles = ", ".join(f"{math.degrees(v):.2f}" for v in wo["elbow_angles"])
        out.append(f"  q2 (deg): {angles or 'none'}")
    return "\n".join(out)


# ---------------------------------------------------------------- plots

def _figure(size):
    from matplotlib.figure import Figure

    return Figure(figsize=size, layout="constrained")


def _draw_planar(ax, pts, W, scale, color="C0", label=None):
    """Arm segments (points 2×k) and the ellipse of gyration of the 2×2 W at the tip."""
    from matplotlib.patches import Ellipse

    ax.plot(pts[0], pts[1], "-o", color=color, lw=2, ms=4, label=label)
    masses, dirs, gy = principal(W)
    tip = pts[:, -1]
    if np.all(np.isfinite(gy)):
        ang = math.degrees(math.atan2(dirs[0][1], dirs[0][0]))
        ax.add_patch(Ellipse(tip, 2 * scale * gy[0], 2 * scale * gy[1], angle=ang,
                             fill=False, color=color, lw=1.5))
    else:
        for g, d in zip(gy, dirs):
            half = scale * (g if math.isfinite(g) else 1e3)
            ax.plot(*np.array([tip - half * d, tip + half * d]).T, color=color, lw=1.5)


def _gyration_scale(reach, gys):
    finite = [g for g in np.ravel(gys) if math.isfinite(g)]
    return 0.25 * reach / max(finite) if finite and max(finite) > 0 else 1.0


def plot_analysis(model, q, result, path, ev=None):
    """Draw the arm at q with its ellipse (planar) or ellipsoid axes (spatial) of gyration,
    semi-axes ∝ √(apparent mass), scaled so the largest is a quarter of the arm's reach."""
    ev = ev or Evaluator(model)
    pts = ev.points(q)
    reach = np.linalg.norm(np.diff(pts, axis=1), axis=0).sum() or 1.0
    lin = _LINEAR[model.task]
    W = np.asarray(result["mobility"])[:lin, :lin]  # force without moment at the tool
    fig = _figure((6, 6))
    if lin == 2:
        ax = fig.add_subplot()
        scale = _gyration_scale(reach, principal(W)[2])
        _draw_planar(ax, pts[:2], W, scale)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
    else:
        ax = fig.add_subplot(projection="3d")
        ax.plot(*pts, "-o", color="C0", lw=2, ms=4)
        masses, dirs, gy = principal(W)
        scale = _gyration_scale(reach, gy)
        tip = pts[:, -1]
        for k, (g, d) in enumerate(zip(gy, dirs)):
            half = scale * (g if math.isfinite(g) else 2 * max(gy[np.isfinite(gy)], default=1))
            seg = np.array([tip - half * d, tip + half * d]).T
            ax.plot(*seg, color=f"C{k + 1}", lw=2, label=f"{_g(masses[k])} kg")
        u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 25), np.linspace(0, np.pi, 13))
        sphere = np.array([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)])
        if np.all(np.isfinite(gy)):
            ell = np.einsum("ji,j,jab->iab", dirs, scale * gy, sphere) + tip[:, None, None]
            ax.plot_wireframe(*ell, color="0.6", lw=0.4)
        lo, hi = pts.min(axis=1), pts.max(axis=1)
        mid, half = (lo + hi) / 2, max((hi - lo).max() / 2, 0.25 * reach) * 1.1
        ax.set_xlim(mid[0] - half, mid[0] + half)
        ax.set_ylim(mid[1] - half, mid[1] + half)
        ax.set_zlim(mid[2] - half, mid[2] + half)
        ax.set_box_aspect((1, 1, 1))
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zlabel("z (m)")
        ax.legend(title="principal masses, force at the tool", fontsize=8)
    shape = "ellipse" if lin == 2 else "ellipsoid"
    ax.set_title(f"{model.name}: {shape} of gyration (semi-axes ∝ √mass)", fontsize=10)
    fig.savefig(path, dpi=110)


def _with_gaps(x, *ys):
    """x sorted, and NaN rows inserted where x jumps by more than 1.5 of its usual step,
    so that plotted lines break across unreachable stretches."""
    order = np.argsort(x)
    x, ys = x[order], [np.asarray(y, dtype=float)[order] for y in ys]
    if len(x) < 3:
        return (x, *ys)
    step = np.median(np.diff(x))
    cut = np.flatnonzero(np.diff(x) > 1.5 * step) + 1
    return (np.insert(x, cut, np.nan), *[np.insert(y, cut, np.nan) for y in ys])


def plot_redundancy(model, sweep, path, ev=None, phi=None):
    """Fig. 2-style: the arm at a few distal angles with its ellipses of gyration at the
    fixed end-point (``phi``: (angle, elbow) pairs; default the pair of the largest 90°
    ratio and their midpoint), and the masses along the sweep."""
    ev = ev or Evaluator(model)
    fig = _figure((12, 5.5))
    ax, bx = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    nr = sweep["ninety_degree_ratio"]
    if phi is None and nr["ratio"] is not None:
        a, c = nr["phi"]
        phi = [(ph, nr["elbow"]) for ph in (a, float(_wrap(a + _wrap(c - a) / 2)), c)]
    shown = []
    for ph, elbow in phi or []:
        b = next(b for b in sweep["branches"] if b["elbow"] == elbow)
        gap = np.abs(_wrap(b["phi"] - ph))
        if len(gap) and gap.min() < 1e-6:
            k = int(np.argmin(gap))
            shown.append((b["phi"][k], b["q"][k], elbow))
    Ws = [mobility(ev.J(q), ev.I(q)) for _, q, _ in shown]
    reach = np.linalg.norm(np.diff(ev.points(np.zeros(model.n)), axis=1), axis=0).sum()
    scale = _gyration_scale(reach, [principal(W)[2] for W in Ws])
    for k, ((ph, q, elbow), W) in enumerate(zip(shown, Ws)):
        _draw_planar(ax, ev.points(q)[:2], W, scale, color=f"C{k}",
                     label=f"phi = {math.degrees(ph):.0f} deg, elbow {'+' if elbow > 0 else '-'}")
    x, sh = sweep["x"], sweep["shoulder"]
    ax.plot(*np.array([x, x + 0.15 * reach * sweep["radial"]]).T, "k-", lw=1)
    ax.plot(*sh, "ks", ms=6)
    ax.set_aspect("equal")
    ax.legend(fontsize=8)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{model.name}: end-point fixed at {_vec(x)} m", fontsize=10)
    for b in sweep["branches"]:
        if not len(b["phi"]):
            continue
        style = "-" if b["elbow"] > 0 else "--"
        deg, radial, tangential = _with_gaps(np.degrees(b["phi"]), b["radial_mass"],
                                             b["tangential_mass"])
        sign = "+" if b["elbow"] > 0 else "-"
        bx.plot(deg, radial, "C3" + style, label=f"radial, elbow {sign}")
        bx.plot(deg, tangential, "C0" + style, label=f"tangential, elbow {sign}")
    bx.set_yscale("log")
    bx.set_xlabel("distal link angle phi (deg)")
    bx.set_ylabel("apparent mass (kg)")
    bx.grid(True, which="both", alpha=0.3)
    bx.legend(fontsize=8)
    if nr["ratio"] is not None:
        bx.set_title(f"largest radial change over 90 deg: x{nr['ratio']:.2f}", fontsize=10)
    fig.savefig(path, dpi=110)


def plot_feasibility(model, res, path):
    """Two workspace panels: end-points where K_x is producible without (Kt = 0) and with
    the biarticular stiffness, over the grid."""
    fig = _figure((11, 5.5))
    x = res["x"].reshape(-1, 2)
    ok = res["with_biarticular"]["feasible"].ravel()
    Q = res["without_biarticular"]["points"]
    ev = Evaluator(model)
    xs = np.array([ev.x(q).ravel() for q in Q]).reshape(-1, 2)
    for k, title in enumerate(("without biarticular (Kt = 0)", "with biarticular Kt >= 0")):
        ax = fig.add_subplot(1, 2, k + 1)
        ax.plot(x[:, 0], x[:, 1], ".", color="0.85", ms=3, label="grid end-points")
        if k == 0:
            ax.plot(xs[:, 0], xs[:, 1], "o", color="C3", ms=4, label="feasible")
        else:
            ax.plot(x[ok, 0], x[ok, 1], ".", color="C0", ms=4, label="feasible")
        ax.plot(0, 0, "ks", ms=6)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_title(f"{model.name}: {title}", fontsize=10)
        ax.legend(fontsize=8, loc="upper right")
    fig.savefig(path, dpi=110)


# ---------------------------------------------------------------- command line

def add_cli(subparsers):
    """Register ``impgen analyze``."""
    p = subparsers.add_parser(
        "analyze", help="end-point mobility, apparent mass and stiffness; redundancy and "
                        "stiffness-feasibility sweeps",
        description="At one configuration (--q): the end-point mobility W = J I^-1 J^T, "
                    "apparent masses, ellipsoid of gyration, end-point stiffness, "
                    "manipulability. --redundancy: the self-motion of a 3-joint planar arm "
                    "at a fixed end-point. --feasibility: where a 2-joint planar arm makes "
                    "an end-point stiffness from mono- and biarticular actuator stiffnesses. "
                    "Write negative values as --q=-0.5,1.")
    p.add_argument("spec")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--redundancy", action="store_true",
                      help="sweep the self-motion at the end-point --x (3-joint planar arm)")
    mode.add_argument("--feasibility", action="store_true",
                      help="stiffness feasibility over a joint grid (2-joint planar arm)")
    p.add_argument("--q", metavar="Q1,Q2,...", help="joint positions, spec order (rad or m)")
    p.add_argument("--deg", action="store_true",
                   help="--q (revolute joints) and --range in degrees")
    p.add_argument("--json", action="store_true", help="print JSON only")
    p.add_argument("--plot", metavar="FILE.png", type=OutputFile, help="write a plot")
    p.add_argument("--joint-stiffness", metavar="K",
                   help="joint stiffness K_o: scalar, diagonal 'a,b,...' or rows 'a,b;c,d'")
    p.add_argument("--x", metavar="X1,X2", help="fixed end-point for --redundancy (m)")
    p.add_argument("--phi-step", type=float, default=None, metavar="DEG",
                   help="step of the distal link angle for --redundancy, deg (default 1)")
    p.add_argument("--phi", metavar="DEG,...",
                   help="distal link angles (deg) drawn by --redundancy --plot, on the elbow + "
                        "branch where reachable, else elbow -")
    p.add_argument("--kx", metavar="K", default="1",
                   help="end-point stiffness for --feasibility (N/m; default 1: isotropic)")
    p.add_argument("--grid", type=int, default=91, help="grid points per joint (default 91)")
    p.add_argument("--range", metavar="LO1,HI1;LO2,HI2",
                   help="joint ranges of the --feasibility grid (default: limits, else ±180°)")
    p.set_defaults(func=run)
    return p


def _limits(spec):
    return [(j.limits.lower, j.limits.upper) for j in spec.joints]


def _grid_ranges(args, spec):
    if args.range:
        rows = [_floats(r, "--range") for r in args.range.split(";") if r.strip()]
        if len(rows) != 2 or any(len(r) != 2 or r[0] >= r[1] for r in rows):
            raise ImpgenError(f"--range: expected 'LO1,HI1;LO2,HI2' with LO < HI, got "
                              f"{args.range!r}")
        return [np.radians(r) if args.deg else np.array(r) for r in rows]
    return [(-np.pi if lo is None else lo, np.pi if hi is None else hi)
            for lo, hi in _limits(spec)]


def _branch_of(sweep, phi):
    """+1 if the elbow + branch reaches the distal angle ``phi``, else −1."""
    plus = sweep["branches"][0]
    return 1 if len(plus["phi"]) and np.abs(_wrap(plus["phi"] - phi)).min() < 1e-6 else -1


def _emit(args, data, text, indent=2):
    if args.json:
        print(json.dumps(_jsonable(data), indent=indent, allow_nan=False))
    else:
        print(text)


def run(args):
    """Handler of ``impgen analyze``; returns the exit status."""
    from .pipeline import check

    spec, model = check(args.spec)
    ev = Evaluator(model)
    if args.redundancy or args.feasibility:
        if args.q or args.joint_stiffness:
            raise ImpgenError("--q and --joint-stiffness are for the single-configuration "
                              "analysis, not the sweeps")
    if args.redundancy:
        if not args.x:
            raise ImpgenError("--redundancy needs the end-point --x X1,X2")
        x = _floats(args.x, "--x")
        if len(x) != 2:
            raise ImpgenError(f"--x: expected 2 numbers, got {args.x!r}")
        step = math.radians(1.0 if args.phi_step is None else args.phi_step)
        if step <= 0:
            raise ImpgenError("--phi-step must be positive")
        phi = np.arange(-np.pi, np.pi - 1e-12, step)
        sweep = redundancy_sweep(model, x, phi, _limits(spec), ev)
        _emit(args, sweep, format_redundancy(model, sweep), indent=None)
        if args.plot:
            shown = None
            if args.phi:
                shown = [(math.radians(v), _branch_of(sweep, math.radians(v)))
                         for v in _floats(args.phi, "--phi")]
            plot_redundancy(model, sweep, args.plot, ev, shown)
    elif args.feasibility:
        if args.grid < 2:
            raise ImpgenError("--grid needs at least 2 points per joint")
        _planar_geometry(model, ev, 2)
        Kx = parse_matrix(args.kx, 2, "--kx")
        (a1, b1), (a2, b2) = _grid_ranges(args, spec)
        res = feasibility(model, Kx, np.linspace(a1, b1, args.grid),
                          np.linspace(a2, b2, args.grid), ev=ev)
        data = {k: v for k, v in res.items() if k != "x"}
        _emit(args, data, format_feasibility(model, res), indent=None)
        if args.plot:
            plot_feasibility(model, res, args.plot)
    else:
        if not args.q:
            raise ImpgenError("give the configuration --q Q1,Q2,... (or --redundancy, "
                              "--feasibility)")
        q = np.array(_floats(args.q, "--q"))
        if len(q) != model.n:
            raise ImpgenError(f"--q: {model.name} has {model.n} joints, got {len(q)} values")
        if args.deg:
            q = np.array([math.radians(v) if b.kind is JointKind.REVOLUTE else v
                          for v, b in zip(q, model.bodies)])
        K_o = (parse_matrix(args.joint_stiffness, model.n, "--joint-stiffness")
               if args.joint_stiffness else None)
        result = analyze(model, q, K_o, ev)
        _emit(args, result, format_analysis(model, q, result))
        if args.plot:
            plot_analysis(model, q, result, args.plot, ev)
    if args.plot and not args.json:
        print(f"plot: {args.plot}")
    return 0
