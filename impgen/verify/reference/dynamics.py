"""Dynamics of the numeric reference: I(q) summed link by link from link Jacobians, ∂I/∂q
analytically from the column formulas, Coriolis torques from Christoffel symbols of the
first kind, S(q), friction and the forward dynamics of eq. (14). Base frame, SI."""

import numpy as np

from .kinematics import jacobian, joint_axes, joint_kinds, point_jacobian, skew_matrix


# ---------------------------------------------------------------- dynamics

def _links(model, q):
    """Per link: (mass, 6×n Jacobian of its centre of mass, 3×3 inertia about it in base
    axes R·I·Rᵀ, com position in base), with the axes ``z`` and origins ``o``."""
    frames, z, o = joint_axes(model, q)
    kinds, out = joint_kinds(model), []
    for i, (body, t) in enumerate(zip(model.bodies, frames)):
        r = t[:3, :3]
        pc = r @ body.com + t[:3, 3]
        out.append((body.mass, point_jacobian(kinds, z, o, pc, i), r @ body.inertia @ r.T, pc))
    return out, z, o


def mass_matrix(model, q):
    """Joint-space inertia I(q) (n×n, SI) of eq. (14), summed link by link:
    I = Σ_i m_i·Jv_iᵀ·Jv_i + Jω_iᵀ·(R_i·I_i·R_iᵀ)·Jω_i, with Jv_i of link i's centre of mass."""
    links, _, _ = _links(model, q)
    return sum(mass * jac[:3].T @ jac[:3] + jac[3:].T @ ine @ jac[3:]
               for mass, jac, ine, _ in links)


def mass_matrix_dq(model, q):
    """∂I/∂q as an (n, n, n) array ``d`` with ``d[k] = ∂I/∂q_k`` (``d[k, i, j] = ∂I_ij/∂q_k``).

    Analytic: for a point p or vector v fixed in link a, ∂p/∂q_k = z_k × (p − o_k)
    (revolute) or z_k (prismatic) and ∂v/∂q_k = z_k × v (revolute) when k <= a, else 0;
    applied to every column of every link Jacobian and to R_i·I_i·R_iᵀ.
    """
    kinds, n = joint_kinds(model), model.n
    links, z, o = _links(model, q)

    def dpoint(k, p, a):
        if k > a:
            return np.zeros(3)
        return np.cross(z[k], p - o[k]) if kinds[k] == "R" else z[k]

    def dvec(k, v, a):
        return np.cross(z[k], v) if (k <= a and kinds[k] == "R") else np.zeros(3)

    d = np.zeros((n, n, n))
    for i, (mass, jac, ine, pc) in enumerate(links):
        for k in range(n):
            djac = np.zeros((6, n))
            for j in range(i + 1):
                dz = dvec(k, z[j], j - 1)
                if kinds[j] == "R":
                    djac[:3, j] = (np.cross(dz, pc - o[j])
                                   + np.cross(z[j], dpoint(k, pc, i) - dpoint(k, o[j], j - 1)))
                    djac[3:, j] = dz
                else:
                    djac[:3, j] = dz
            w = skew_matrix(z[k]) if (k <= i and kinds[k] == "R") else np.zeros((3, 3))
            dine = w @ ine - ine @ w
            lin = mass * djac[:3].T @ jac[:3]
            ang = djac[3:].T @ ine @ jac[3:]
            d[k] += lin + lin.T + ang + ang.T + jac[3:].T @ dine @ jac[3:]
    return d


def coriolis_matrix(model, q, qd):
    """Coriolis/centrifugal matrix C(q, qd) (n×n) from Christoffel symbols of the first kind:
    C_ij = Σ_k ½(∂I_ij/∂q_k + ∂I_ik/∂q_j − ∂I_jk/∂q_i)·qd_k, so that İ − 2C is skew."""
    qd = np.asarray(qd, dtype=float)
    d = mass_matrix_dq(model, q)
    return 0.5 * (np.einsum("kij,k->ij", d, qd) + np.einsum("jik,k->ij", d, qd)
                  - np.einsum("ijk,k->ij", d, qd))


def bias(model, q, qd):
    """C(q, qd) of eq. (14) as a torque vector C·qd (n,; N·m or N), without gravity/friction."""
    return coriolis_matrix(model, q, qd) @ np.asarray(qd, dtype=float)


def gravity_torque(model, q):
    """Gravity torques S(q) = −Σ_i Jv_iᵀ·m_i·g (n,) of eq. (14), g = model.gravity (base)."""
    links, _, _ = _links(model, q)
    g = np.asarray(model.gravity, dtype=float)
    return -sum(mass * jac[:3].T @ g for mass, jac, _, _ in links)


def friction(model, qd):
    """Joint friction V(qd) (n,) of eq. (14): viscous·qd + coulomb·tanh(qd/eps)."""
    qd = np.asarray(qd, dtype=float)
    viscous = np.array([b.viscous for b in model.bodies], dtype=float)
    coulomb = np.array([b.coulomb for b in model.bodies], dtype=float)
    eps = np.array([b.eps for b in model.bodies], dtype=float)
    return viscous * qd + coulomb * np.tanh(qd / eps)


def forward_dynamics(model, q, qd, tau, f_int):
    """Joint accelerations qdd (n,) of the plant, eq. (14):
    I·qdd + C + V + S = tau + Jᵀ·f_int, f_int the wrench on the tool point (base frame)."""
    rhs = (np.asarray(tau, dtype=float) + jacobian(model, q).T @ np.asarray(f_int, dtype=float)
           - bias(model, q, qd) - friction(model, qd) - gravity_torque(model, q))
    return np.linalg.solve(mass_matrix(model, q), rhs)
