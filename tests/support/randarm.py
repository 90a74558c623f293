"""Random serial arms and random states for tests (SI units, built as impgen.arm.model types).

``random_model`` draws a physically valid arm: random joint placements, unit axes, joint
kinds (mostly revolute), masses, centres of mass, inertia tensors that satisfy the triangle
inequality, and friction. Planar tasks get a planar arm (every joint frame rotated about
base z only, offsets in the xy plane, revolute axes along z, prismatic axes in the plane),
so that the planar task coordinates are exact.
"""

import numpy as np

from impgen.verify import reference
from impgen.arm.model import Body, Model

__all__ = ["random_model", "random_state", "random_rotation", "PLANAR_TASKS"]

PLANAR_TASKS = ("planar", "planar_pose")
PRISMATIC_PROBABILITY = 0.2
MASSLESS_PROBABILITY = 0.3


def _frozen(a):
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def _unit(v):
    return v / np.linalg.norm(v)


def random_rotation(rng):
    """Uniformly random 3×3 rotation matrix (from a normalised Gaussian quaternion)."""
    w, x, y, z = _unit(rng.normal(size=4))
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def _rot_z(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _placement(rng, planar, lo, hi):
    """4×4 transform: random rotation (about z if planar) and an offset of lo–hi m."""
    t = np.eye(4)
    if planar:
        t[:3, :3] = _rot_z(rng.uniform(-np.pi, np.pi))
        direction = np.array([*_unit(rng.normal(size=2)), 0.0])
    else:
        t[:3, :3] = random_rotation(rng)
        direction = _unit(rng.normal(size=3))
    t[:3, 3] = rng.uniform(lo, hi) * direction
    return t


def _inertia(rng):
    """R·diag(a, b, c)·Rᵀ (kg·m²) with principal moments that satisfy the triangle inequality:
    moments of a point-mass distribution, a = sy + sz etc. for second moments sx, sy, sz > 0."""
    sx, sy, sz = rng.uniform(0.002, 0.05, size=3)
    rot = random_rotation(rng)
    return rot @ np.diag([sy + sz, sx + sz, sx + sy]) @ rot.T


def _axis(rng, kind, planar):
    if not planar:
        return _unit(rng.normal(size=3))
    if kind == "R":
        return np.array([0.0, 0.0, rng.choice([-1.0, 1.0])])
    return np.array([*_unit(rng.normal(size=2)), 0.0])


def random_model(rng, n, task, gravity=True, friction=True, massless_some=False, kinds=None):
    """A random n-joint :class:`~impgen.arm.model.Model` for ``task``.

    Origins: random rotation plus a 0.1–0.6 m offset; unit axes; joints revolute, or
    prismatic with probability 0.2 (``kinds``, a string such as ``"RPR"``, fixes them);
    masses 0.5–3 kg, centres of mass within 0.3 m of the link origin, valid inertia tensors;
    viscous 0–0.5, Coulomb 0–0.5 and eps 0.01–0.1 friction (zero if not ``friction``);
    gravity of 9.81 m/s² in a random direction (in the xy plane for planar tasks; zero if
    not ``gravity``). ``massless_some`` makes about 30 % of the links other than the last
    massless (mass and inertia 0), redrawing until I(q) stays positive definite.
    """
    planar = task in PLANAR_TASKS
    if kinds is None:
        kinds = ["P" if rng.uniform() < PRISMATIC_PROBABILITY else "R" for _ in range(n)]
    bodies = []
    for i, kind in enumerate(kinds):
        massless = massless_some and i < n - 1 and rng.uniform() < MASSLESS_PROBABILITY
        mass, inertia = (0.0, np.zeros((3, 3))) if massless else (
            rng.uniform(0.5, 3.0), _inertia(rng))
        com = rng.uniform(0.0, 0.3) * _unit(rng.normal(size=3))
        viscous, coulomb, eps = (rng.uniform(0, 0.5), rng.uniform(0, 0.5),
                                 rng.uniform(0.01, 0.1)) if friction else (0.0, 0.0, 0.01)
        bodies.append(Body(
            f"joint{i + 1}", {"R": "revolute", "P": "prismatic"}[kind], _frozen(_placement(rng, planar, 0.1, 0.6)),
            _frozen(_axis(rng, kind, planar)), float(mass), _frozen(com),
            _frozen(inertia), float(viscous), float(coulomb), float(eps)))
    g = np.zeros(3)
    if gravity:
        g = 9.81 * (np.array([*_unit(rng.normal(size=2)), 0.0]) if planar
                    else _unit(rng.normal(size=3)))
    tool = _placement(rng, planar, 0.05, 0.3)
    model = Model(f"rand{n}_{task}", tuple(bodies), _frozen(tool), _frozen(g), task)
    if massless_some and not _positive_definite(model, rng):
        return random_model(rng, n, task, gravity, friction, massless_some, kinds)
    return model


def _positive_definite(model, rng):
    inertia = reference.mass_matrix(model, rng.uniform(-np.pi, np.pi, size=model.n))
    eig = np.linalg.eigvalsh(inertia)
    return eig[0] > 1e-6 * eig[-1]


def random_state(rng, n):
    """(q, qd, qdd): q in [−π, π], qd in [−2, 2], qdd in [−5, 5] (rad or m, per s, per s²)."""
    return (rng.uniform(-np.pi, np.pi, size=n), rng.uniform(-2.0, 2.0, size=n),
            rng.uniform(-5.0, 5.0, size=n))
