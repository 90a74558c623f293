"""Self-motion of a three-joint planar arm with its end-point fixed (Hogan 1985, Fig. 2 and
Table 1): how the apparent mass at the end-point changes as the arm turns about it.

Masses in kg, lengths in m, angles in rad, base frame.
"""

import math

import numpy as np

from ..errors import ImpgenError
from ..arm.geometry import wrap
from .evaluate import Evaluator, planar_geometry
from .matrices import effective_mass, mobility, principal

__all__ = ["redundancy_sweep"]

# geometry.wrap's range is (−π, π]; which end an angle of exactly ±π lands on does not matter
# here: joint angles and φ only enter through sin/cos and 2π shifts into the limits, and every
# comparison is of |wrap(difference)| with a small threshold. The default grid's first angle
# stays −π (the double nearest −π has sin < 0), so the sweep still starts at φ = −π.


def _angle(v):
    return math.atan2(v[1], v[0])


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
    q = wrap(q)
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
    g = planar_geometry(model, ev, 3)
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
            cols["phi"].append(float(wrap(ph)))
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
        gap = wrap(b["phi"][None, :] - b["phi"][:, None] - np.pi / 2)
        i, j = np.nonzero(np.abs(gap) < 1e-9)
        for ii, jj in zip(i, j):
            r = b["radial_mass"][ii] / b["radial_mass"][jj]
            r = max(r, 1.0 / r)
            if best["ratio"] is None or r > best["ratio"]:
                best = {"ratio": float(r), "phi": [float(b["phi"][ii]), float(b["phi"][jj])],
                        "elbow": b["elbow"]}
    return best
