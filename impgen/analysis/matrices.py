"""End-point mobility, apparent mass and stiffness at one configuration, from J and I.

Hogan (1985), Part II: the end-point mobility W = J·I⁻¹·Jᵀ (eq. 19, Appendix II), the
apparent mass 1/(uᵀ·W·u) it gives along a unit direction u at rest, the ellipsoid of
gyration, and the end-point stiffness seen through a joint stiffness, K_o = Jᵀ·K_x·J
(Appendix III). Plain numpy arrays in and out, so tests can feed :mod:`impgen.verify.reference`
as well as the symbolic path. SI, base frame; an infinite value is ``math.inf``.
"""

import math

import numpy as np

from ..errors import ImpgenError

__all__ = ["ZERO_RTOL", "SINGULAR_COND", "mobility", "effective_mass", "principal",
           "eig_desc", "endpoint_stiffness", "manipulability", "condition_number",
           "analyze_matrices"]

ZERO_RTOL = 1e-12  # an eigenvalue at or below ZERO_RTOL × the largest counts as zero
SINGULAR_COND = 1e12  # a square J with a larger condition number counts as singular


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


def eig_desc(A, invert):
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
        values, directions = eig_desc(K, invert=False)
        form = "K_x = J^-T K_o J^-1"
    else:
        if compliance is None:
            raise ImpgenError("the joint stiffness is singular and J is not square and "
                              "regular: the compliance form J K_o^-1 J^T needs an "
                              "invertible joint stiffness")
        compliance = 0.5 * (compliance + compliance.T)
        values, directions = eig_desc(compliance, invert=True)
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
