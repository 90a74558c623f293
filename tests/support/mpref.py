"""An extended-precision reference of the impedance law (eq. 15) for tests, in mpmath.

The same double inputs (model constants, q, qd, x0, v0, f_int, gains) are taken exactly
and everything after is computed with ``DIGITS`` significant digits, so its result is the
exact law to far better than double rounding even where J is near singular. Independent
of impgen's CasADi code: kinematics as in :mod:`impgen.verify.reference` (Rodrigues link
motions, geometric Jacobians column by column); I(q) summed link by link from link
Jacobians; C(q, qd) by the Newton–Euler equations of every link projected with its
Jacobian (each link's centre-of-mass acceleration and angular acceleration at qdd = 0
from J̇·qd of that link, written out column by column); the redundant law as the
constrained minimisation it is (DESIGN.md, eq. 15 for m < n): minimise
½·qddᵀ·I·qdd − tau0ᵀ·qdd subject to J·qdd = a* − G, solved as one KKT system.
"""

import functools

import mpmath as mp
import numpy as np

__all__ = ["DIGITS", "impedance", "jacobian", "mass_matrix", "bias", "gravity_torque",
           "measure"]

DIGITS = 40
_ROWS = {"planar": [0, 1], "planar_pose": [0, 1, 5], "position": [0, 1, 2],
         "pose": [0, 1, 2, 3, 4, 5]}


def _mpf(a):
    """A float array (any shape) as an object array of mpf, exactly."""
    return np.vectorize(mp.mpf, otypes=[object])(np.asarray(a, dtype=float))


def _zeros(*shape):
    return np.full(shape, mp.mpf(0), dtype=object)


def _eye(k):
    e = _zeros(k, k)
    for i in range(k):
        e[i, i] = mp.mpf(1)
    return e


def _cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]], dtype=object)


def _skew(v):
    z = mp.mpf(0)
    return np.array([[z, -v[2], v[1]], [v[2], z, -v[0]], [-v[1], v[0], z]], dtype=object)


def _frames(model, q):
    """Link frames T_i (4×4 mpf, base) and the joint axes z_j, origins o_j (base)."""
    t, parent = _eye(4), _eye(4)
    frames, z, o = [], [], []
    for body, qi in zip(model.bodies, q):
        joint = parent @ _mpf(body.origin)
        axis = _mpf(body.axis)
        z.append(joint[:3, :3] @ axis)
        o.append(joint[:3, 3])
        motion = _eye(4)
        if body.kind == "revolute":
            k = _skew(axis)
            motion[:3, :3] = motion[:3, :3] + mp.sin(qi) * k + (1 - mp.cos(qi)) * (k @ k)
        else:
            motion[:3, 3] = qi * axis
        t = joint @ motion
        frames.append(t)
        parent = t
    return frames, z, o


def _column(kind, z, o, p):
    """Column of the 6-row geometric Jacobian (v; ω) of point p for one joint."""
    if kind == "R":
        return np.concatenate([_cross(z, p - o), z])
    return np.concatenate([z, _zeros(3)])


def _point_jacobian(kinds, z, o, p, link):
    jac = _zeros(6, len(kinds))
    for j in range(link + 1):
        jac[:, j] = _column(kinds[j], z[j], o[j], p)
    return jac


def _point_jdot_qd(kinds, z, o, p, link, qd):
    """J̇·qd (6,) of point p fixed in link ``link``: the column formulas differentiated,
    ż_j = ω_{j−1} × z_j, ȯ_j the velocity of o_j in link j − 1, ṗ = J_v·qd."""
    pdot = _point_jacobian(kinds, z, o, p, link)[:3] @ qd
    g = _zeros(6)
    for j in range(link + 1):
        parent = _point_jacobian(kinds, z, o, o[j], j - 1) @ qd  # (ȯ_j, ω_{j−1})
        zdot = _cross(parent[3:], z[j])
        if kinds[j] == "R":
            g[:3] = g[:3] + qd[j] * (_cross(zdot, p - o[j]) + _cross(z[j], pdot - parent[:3]))
            g[3:] = g[3:] + qd[j] * zdot
        else:
            g[:3] = g[:3] + qd[j] * zdot
    return g


def _precise(fn):
    """Run ``fn`` at ``DIGITS`` significant digits (mpmath's precision restored after)."""
    @functools.wraps(fn)
    def wrapped(*args, **kwargs):
        with mp.workdps(DIGITS):
            return fn(*args, **kwargs)
    return wrapped


def _state(model, q):
    q = _mpf(q)
    frames, z, o = _frames(model, q)
    return q, frames, z, o, ["R" if b.kind == "revolute" else "P" for b in model.bodies]


def _tool(model, frames):
    return frames[-1] @ _mpf(model.tool)


@_precise
def jacobian(model, q):
    """m×n task Jacobian (base frame, tool point), mpf."""
    _, frames, z, o, kinds = _state(model, q)
    p = _tool(model, frames)[:3, 3]
    return _point_jacobian(kinds, z, o, p, model.n - 1)[_ROWS[model.task]]


def _links(model, frames, z, o, kinds):
    """Per link: mass, com Jacobian (6×n), inertia about the com in base axes, com."""
    out = []
    for i, (body, t) in enumerate(zip(model.bodies, frames)):
        r = t[:3, :3]
        pc = r @ _mpf(body.com) + t[:3, 3]
        out.append((mp.mpf(body.mass), _point_jacobian(kinds, z, o, pc, i),
                    r @ _mpf(body.inertia) @ r.T, pc))
    return out


@_precise
def _dynamics(model, q, qd):
    """(I, C·qd, S) at (q, qd): I = Σ m·Jvᵀ·Jv + Jωᵀ·Ī·Jω, C·qd = Σ Jvᵀ·m·(J̇v·qd) +
    Jωᵀ·(Ī·(J̇ω·qd) + ω × Ī·ω), S = −Σ m·Jvᵀ·g."""
    q, frames, z, o, kinds = _state(model, q)
    qd = _mpf(qd)
    g = _mpf(model.gravity)
    n = model.n
    inertia, coriolis, gravity = _zeros(n, n), _zeros(n), _zeros(n)
    for i, (mass, jac, ine, pc) in enumerate(_links(model, frames, z, o, kinds)):
        jv, jw = jac[:3], jac[3:]
        inertia = inertia + mass * (jv.T @ jv) + jw.T @ ine @ jw
        acc = _point_jdot_qd(kinds, z, o, pc, i, qd)
        w = jw @ qd
        coriolis = coriolis + jv.T @ (mass * acc[:3]) + jw.T @ (ine @ acc[3:]
                                                                + _cross(w, ine @ w))
        gravity = gravity - jv.T @ (mass * g)
    return inertia, coriolis, gravity


def mass_matrix(model, q):
    return _dynamics(model, q, np.zeros(model.n))[0]


def bias(model, q, qd):
    """C(q, qd) as a torque vector (n,), mpf."""
    return _dynamics(model, q, qd)[1]


def gravity_torque(model, q):
    return _dynamics(model, q, np.zeros(model.n))[2]


def _quat_from_rot(r):
    """Unit quaternion (w, x, y, z), w ≥ 0 (Shepperd's method), mpf."""
    tr = r[0, 0] + r[1, 1] + r[2, 2]
    i = int(np.argmax([tr, r[0, 0], r[1, 1], r[2, 2]]))
    if i == 0:
        s = 2 * mp.sqrt(1 + tr)
        quat = [s / 4, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
    elif i == 1:
        s = 2 * mp.sqrt(1 + r[0, 0] - r[1, 1] - r[2, 2])
        quat = [(r[2, 1] - r[1, 2]) / s, s / 4, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s]
    elif i == 2:
        s = 2 * mp.sqrt(1 - r[0, 0] + r[1, 1] - r[2, 2])
        quat = [(r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, s / 4, (r[1, 2] + r[2, 1]) / s]
    else:
        s = 2 * mp.sqrt(1 - r[0, 0] - r[1, 1] + r[2, 2])
        quat = [(r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, s / 4]
    quat = np.array(quat, dtype=object)
    quat = quat / mp.sqrt(sum(x * x for x in quat))
    return -quat if quat[0] < 0 else quat


def _task_error(model, frames, x0):
    """e = X0 ⊖ L(q) (m,), mpf, as in DESIGN.md (rotation vector of R0·Rᵀ for pose)."""
    t = _tool(model, frames)
    p, r = t[:3, 3], t[:3, :3]
    x0 = _mpf(x0)
    if model.task == "planar":
        return x0 - p[:2]
    if model.task == "position":
        return x0 - p
    if model.task == "planar_pose":
        dphi = x0[2] - mp.atan2(r[1, 0], r[0, 0])
        return np.array([x0[0] - p[0], x0[1] - p[1], mp.atan2(mp.sin(dphi), mp.cos(dphi))],
                        dtype=object)
    w, x, y, zq = x0[3:7] / mp.sqrt(sum(v * v for v in x0[3:7]))
    r0 = np.array([
        [1 - 2 * (y * y + zq * zq), 2 * (x * y - w * zq), 2 * (x * zq + w * y)],
        [2 * (x * y + w * zq), 1 - 2 * (x * x + zq * zq), 2 * (y * zq - w * x)],
        [2 * (x * zq - w * y), 2 * (y * zq + w * x), 1 - 2 * (x * x + y * y)]], dtype=object)
    quat = _quat_from_rot(r0 @ r.T)
    s = mp.sqrt(sum(v * v for v in quat[1:]))
    rot = quat[1:] * (2 * mp.atan2(s, quat[0]) / s) if s != 0 else _zeros(3)
    return np.concatenate([x0[:3] - p, rot])


def _solve(A, b):
    """A⁻¹·b (object arrays of mpf) by mpmath's pivoted LU at the working precision."""
    x = mp.lu_solve(mp.matrix(A.tolist()), mp.matrix(list(b)))
    return np.array([x[i] for i in range(len(b))], dtype=object)


@_precise
def measure(model, q):
    """The law's singularity measure min|R_ii|/max|R_ii| of the QR of Jᵀ (redundant
    arms), from the Gram–Schmidt residual norms of J's rows, mpf."""
    J = jacobian(model, q)
    basis, diag = [], []
    for row in J:
        v = row.copy()
        for b in basis:
            v = v - (b @ v) * b
        norm = mp.sqrt(v @ v)
        diag.append(norm)
        basis.append(v / norm)
    return min(diag) / max(diag)


@_precise
def impedance(model, spec, q, qd, x0, v0, f_int, M=None, B=None, K=None):
    """tau (n,) of eq. (15), regular branch, as floats rounded from ``DIGITS`` digits.

    Gains M, B, K (m×m) default to the spec's; for a redundant arm tau0 is the spec's
    null-space posture torque K_n·(q_rest − q) − B_n·qd (zero without one). Square J:
    qdd* = J⁻¹·(a* − G); redundant: (qdd*, λ) from [[I, −Jᵀ], [J, 0]]·(qdd, λ) = (tau0,
    a* − G). Then tau = I·qdd* + C + V + S − Jᵀ·f_int.
    """
    imp = spec.impedance
    M, B, K = (_mpf(imp.M if M is None else M), _mpf(imp.B if B is None else B),
               _mpf(imp.K if K is None else K))
    n, m = model.n, model.m
    inertia, coriolis, gravity = _dynamics(model, q, qd)
    qm, frames, z, o, kinds = _state(model, q)
    qdm, v0, f_int = _mpf(qd), _mpf(v0), _mpf(f_int)
    p = _tool(model, frames)[:3, 3]
    J = _point_jacobian(kinds, z, o, p, n - 1)[_ROWS[model.task]]
    G = _point_jdot_qd(kinds, z, o, p, n - 1, qdm)[_ROWS[model.task]]
    force = K @ _task_error(model, frames, x0) + B @ (v0 - J @ qdm) + f_int
    rhs = _solve(M, force) - G
    if m == n:
        qdd = _solve(J, rhs)
    else:
        tau0 = _zeros(n)
        if spec.null_space is not None:
            ns = spec.null_space
            tau0 = _mpf(ns.K) @ (_mpf(ns.q_rest) - qm) - _mpf(ns.B) @ qdm
        kkt = _zeros(n + m, n + m)
        kkt[:n, :n], kkt[:n, n:], kkt[n:, :n] = inertia, -J.T, J
        qdd = _solve(kkt, np.concatenate([tau0, rhs]))[:n]
    fric = np.array([mp.mpf(b.viscous) * v + mp.mpf(b.coulomb) * mp.tanh(v / mp.mpf(b.eps))
                     for b, v in zip(model.bodies, qdm)], dtype=object)
    tau = inertia @ qdd + coriolis + fric + gravity - J.T @ f_int
    return np.array([float(t) for t in tau])
