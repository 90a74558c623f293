"""How the checks draw a spec's states, commands and inputs: joint positions q within the
joint ranges, qd, a set-point x0 near the tool pose X(q), v0, f_int, tau, run-time M, B, K
and commands c within their ranges. One rule each, written here once (docs/spec.md,
"Where the checks look"):

- a joint's range (:func:`joint_ranges`): its limits; a missing limit lies one ``WIDTH``
  (a full turn for a revolute joint, 0.4 m for a prismatic one) beyond the other limit, or
  half a ``WIDTH`` either side of zero when both are missing;
- a command's range (:func:`command_ranges`): its min and max; an open side reaches
  max(|default|, 1) beyond the default.

Two purposes use the joint ranges: the nominal states (:func:`nominal_q`, :func:`middle`:
a few fixed configurations, for the compile-time checks and the hold's default damping)
and the random states (:func:`random_q`, :func:`random_inputs`: for ``impgen precision``
and the tests). SI units: rad or m per joint, the task's coordinates in the base frame.
"""

import math

import numpy as np

from ..contracts import JointKind, Task
from ..errors import ImpgenError

__all__ = ["WIDTH", "joint_ranges", "middle", "nominal_q", "random_q", "command_ranges",
           "command_samples", "random_commands", "near_x0", "random_gains", "random_inputs"]

# The width of a joint's range where the spec leaves a limit out: a revolute joint then
# reaches every angle once; 0.4 m of travel is a long prismatic joint of an arm.
WIDTH = {JointKind.REVOLUTE: 2 * math.pi, JointKind.PRISMATIC: 0.4}


def joint_ranges(spec):
    """(lower, upper), n numbers each (rad or m): the joint limits, a missing one filled
    by the rule of this module (one ``WIDTH`` beyond the other limit, or ±WIDTH/2 when
    both are missing)."""
    lower, upper = [], []
    for joint in spec.joints:
        lo, hi, width = joint.limits.lower, joint.limits.upper, WIDTH[joint.type]
        if lo is None and hi is None:
            lo, hi = -0.5 * width, 0.5 * width
        elif lo is None:
            lo = hi - width
        elif hi is None:
            hi = lo + width
        lower.append(float(lo))
        upper.append(float(hi))
    return np.array(lower), np.array(upper)


def middle(spec):
    """The middle of each joint's range (n,), rad or m: 0 for a joint without limits."""
    lower, upper = joint_ranges(spec)
    return 0.5 * lower + 0.5 * upper


def nominal_q(spec):
    """The joint positions the arm is checked at (distinct, in this order):
    ``null_space.q_rest``, zero moved into the joint ranges, their middle, and 0.5 (rad or
    m) moved into the ranges, a configuration away from the straight-arm singularity that
    zero often is."""
    lower, upper = joint_ranges(spec)
    states = [np.clip(np.zeros(spec.n), lower, upper), middle(spec),
              np.clip(np.full(spec.n, 0.5), lower, upper)]
    if spec.null_space is not None:
        states.insert(0, np.array(spec.null_space.q_rest, dtype=float))
    unique = []
    for q in states:
        if not any(np.array_equal(q, u) for u in unique):
            unique.append(q)
    return unique


def random_q(spec, rng, count, accept=None, tries=100):
    """``count`` joint positions (count, n), uniform in the joint ranges; with ``accept``
    (q -> bool) only accepted ones, an ImpgenError when fewer than 1 in ``tries`` is."""
    lower, upper = joint_ranges(spec)
    qs, drawn = [], 0
    while len(qs) < count:
        drawn += 1
        if drawn > tries * count:
            raise ImpgenError(f"fewer than 1 in {tries} random states within the joint "
                              "ranges are accepted")
        q = rng.uniform(lower, upper)
        if accept is None or accept(q):
            qs.append(q)
    return np.array(qs).reshape(count, spec.n)


def command_ranges(spec):
    """(low, high), one number per command: its min and max, an open side
    max(|default|, 1) beyond the default."""
    span = [max(abs(c.default), 1.0) for c in spec.commands]
    low = [c.low if c.low is not None else c.default - s for c, s in zip(spec.commands, span)]
    high = [c.high if c.high is not None else c.default + s
            for c, s in zip(spec.commands, span)]
    return np.array(low, dtype=float), np.array(high, dtype=float)


def random_commands(spec, rng, count=None):
    """Commands c uniform in :func:`command_ranges`: one vector (k,), or (count, k)."""
    low, high = command_ranges(spec)
    return rng.uniform(low, high, None if count is None else (count, len(low)))


def command_samples(spec, count=16, seed=0):
    """Command vectors a check looks at: the defaults first, each command at each bound it
    declares (the others at their defaults), then ``count`` random ones (seed ``seed``)."""
    default = np.array([c.default for c in spec.commands], dtype=float)
    samples = [default]
    for i, c in enumerate(spec.commands):
        for bound in (c.low, c.high):
            if bound is not None:
                v = default.copy()
                v[i] = bound
                samples.append(v)
    if spec.commands:
        rng = np.random.default_rng(seed)
        samples += [random_commands(spec, rng) for _ in range(count)]
    return samples


def _rotate(quat, axis, angle):
    """Quaternions (w, x, y, z) rows of R(axis, angle)·R(quat)."""
    w1, v1 = np.cos(angle / 2), axis * np.sin(angle / 2)
    w2, v2 = quat[:, :1], quat[:, 1:]
    return np.hstack([w1 * w2 - np.sum(v1 * v2, axis=1, keepdims=True),
                      w1 * v2 + w2 * v1 + np.cross(v1, v2)])


def near_x0(task, x, rng):
    """Set-points x0 near the tool poses ``x`` (count rows as the laws take X0): each
    position coordinate moved by up to 5 % of the reach (the largest |position| among the
    rows, m), a planar angle by up to 0.3 rad, an orientation rotated by up to 0.3 rad
    about a random axis."""
    x = np.array(x, dtype=float)
    count, lin = len(x), task.linear
    x0 = x.copy()
    x0[:, :lin] += rng.uniform(-0.05, 0.05, (count, lin)) * np.linalg.norm(
        x[:, :lin], axis=1).max()
    if task is Task.PLANAR_POSE:
        x0[:, 2] += rng.uniform(-0.3, 0.3, count)
    elif task is Task.POSE:
        axis = rng.normal(size=(count, 3))
        axis /= np.linalg.norm(axis, axis=1, keepdims=True)
        x0[:, 3:] = _rotate(x0[:, 3:], axis, 2 * rng.uniform(0, 0.15, (count, 1)))
    return x0


def random_gains(rng, scale, count):
    """``count`` random symmetric positive definite m×m matrices, row-major rows (count,
    m·m): eigenvalues ``scale`` (m numbers) times 0.5 to 2, random eigenvectors."""
    scale = np.asarray(scale, dtype=float)
    m = len(scale)
    out = np.empty((count, m * m))
    for k in range(count):
        Q, _ = np.linalg.qr(rng.normal(size=(m, m)))
        out[k] = (Q @ np.diag(scale * rng.uniform(0.5, 2.0, m)) @ Q.T).ravel()
    return out


def random_inputs(spec, rng, count, x_of, accept=None, gains=100.0, rounding=None):
    """{input name: (count, size) array} of every input a generated function may take, for
    ``count`` random states: q by :func:`random_q` (``accept`` as there), qd in ±1, x0 by
    :func:`near_x0` from ``x_of(q, qd)`` (the tool poses, count rows), v0 in ±0.2, f_int
    and tau in ±10, each run-time M, B, K by :func:`random_gains` around ``gains`` (a
    number, or {key: m numbers}), c by :func:`random_commands`. ``rounding`` (an array ->
    array function, e.g. to float32 values) is applied to every value as it is drawn, q
    before X(q) is computed from it."""
    r = rounding or (lambda a: np.asarray(a, dtype=float))
    n, m = spec.n, spec.m
    q = r(random_q(spec, rng, count, accept))
    qd = r(rng.uniform(-1, 1, (count, n)))
    values = {"q": q, "qd": qd, "x0": r(near_x0(spec.task, x_of(q, qd), rng)),
              "v0": r(rng.uniform(-0.2, 0.2, (count, m))),
              "f_int": r(rng.uniform(-10, 10, (count, m))),
              "tau": r(rng.uniform(-10, 10, (count, n)))}
    for key in spec.impedance.runtime:
        scale = gains[key] if isinstance(gains, dict) else np.full(m, float(gains))
        values[key] = r(random_gains(rng, scale, count))
    if spec.commands:
        values["c"] = r(random_commands(spec, rng, count))
    return values
