"""The arms every equivalence test runs on: the example specs and random specs.

Tolerance used throughout: 1e-9 relative, the norm of the reference quantity floored at
one SI unit, so that an entry which is zero in exact arithmetic is judged against the
rounding of its neighbours, not against itself. The two paths use different algorithms
(recursive vs link-by-link and Christoffel), so they agree to rounding times modest
condition numbers; 1e-9 leaves room for that and nothing else.
"""

from pathlib import Path

import numpy as np
import pytest

from . import ROOT
from .arms import random_arm, write_spec

EXAMPLES = sorted((ROOT / "specs").glob("*.yaml"))
RTOL = 1e-9
QUICK = ("planar2", "arm3_planar")  # the example specs of the `-m "not slow"` tier
# The single-precision build's documented bound (docs/precision.md): the error measure of
# impgen.verify.precision, its median and its max over random regular states.
MEDIAN, MAX = 1e-6, 1e-4


def tiered(paths, quick=QUICK):
    """``paths`` (spec files) as pytest params named by stem, those not in ``quick`` (the
    larger arms) marked slow."""
    return [pytest.param(p, id=p.stem, marks=() if p.stem in quick else pytest.mark.slow)
            for p in paths]

# (n joints, task, run-time gains, null-space posture impedance)
RANDOM = [
    (1, "planar", (), False), (2, "planar", ("K",), False), (3, "planar_pose", (), False),
    (4, "planar", (), True), (2, "position", (), False), (3, "position", ("M", "B", "K"), False),
    (4, "position", (), True), (5, "pose", (), False), (6, "pose", ("M",), False),
    (6, "pose", (), False), (7, "pose", ("B", "K"), True), (8, "position", (), True),
    (8, "pose", (), False),
]
RANDOM_IDS = [f"rand{n}_{task}{'_rt' if rt else ''}{'_ns' if ns else ''}"
              for n, task, rt, ns in RANDOM]
QUICK_RANDOM = ("rand1_planar",)  # the random arm of the quick tier


def arm_cases():
    """Every example spec and every RANDOM spec as pytest params ("ex", path) or ("rand",
    index), named by stem or RANDOM_IDS; the example specs tiered, the random arms but
    QUICK_RANDOM marked slow."""
    return ([pytest.param(("ex", p.values[0]), id=p.id, marks=p.marks) for p in tiered(EXAMPLES)]
            + [pytest.param(("rand", i), id=name,
                            marks=() if name in QUICK_RANDOM else pytest.mark.slow)
               for i, name in enumerate(RANDOM_IDS)])


def random_case_spec(index, folder):
    """Write random spec number ``index`` of RANDOM into ``folder``; returns its path."""
    n, task, runtime, ns = RANDOM[index]
    rng = np.random.default_rng(1000 + index)
    null = {"K": 10.0, "B": 2.0, "q_rest": [0.1] * n} if ns else None
    spec, _ = random_arm(rng, n, task, name=f"rand{index}", runtime=runtime, null_space=null)
    return write_spec(Path(folder) / f"rand{index}.yaml", spec)


class Closeness:
    """What :func:`close` found: truthy when within tolerance; its repr (which pytest prints
    for a failed ``assert close(...)``) names the error, the tolerance and the worst element
    with both values."""

    def __init__(self, ok, text):
        self.ok, self.text = ok, text

    def __bool__(self):
        return self.ok

    def __repr__(self):
        return self.text


def close(actual, expected, rtol=RTOL):
    """|actual − expected| <= rtol·max(|expected|, 1) in the 2-norm (Frobenius for matrices;
    the floor of one SI unit as in the module docstring). The shapes must agree up to axes of
    length 1 (CasADi returns column vectors); nothing is broadcast."""
    a, b = np.array(actual, dtype=float), np.asarray(expected, dtype=float)
    if a.shape != b.shape:
        if np.squeeze(a).shape != np.squeeze(b).shape:
            return Closeness(False, f"not close: shape {a.shape}, expected {b.shape}")
        a = a.reshape(b.shape)
    err, tol = np.linalg.norm(a - b), rtol * max(np.linalg.norm(b), 1.0)
    if err <= tol:
        return Closeness(True, f"close: |error| {err:.3g} <= {tol:.3g}")
    worst = np.unravel_index(np.argmax(np.abs(a - b)), b.shape)
    at = f"[{', '.join(map(str, worst))}]" if worst else ""
    return Closeness(False, f"not close: |error| {err:.3g} > {tol:.3g} (rtol {rtol:g}); "
                            f"worst element{at} {a[worst]:.17g} vs expected {b[worst]:.17g}")


def vec(value):
    """A CasADi DM (or anything array-like) as a flat float array."""
    return np.array(value, dtype=float).ravel()
