"""``impgen precision SPEC``: how far the single-precision build of a spec is from its
double build, measured on random regular states (docs/precision.md).

Both builds get the same inputs, float32 values, so the figures are the float
computation's error and not the rounding of the inputs. Per function and output, per
state: |y_f − y_d|∞ / (|y_d|∞ + 1e-3), reported as median and max, and how many statuses
differ. States: q uniform within the joint limits (±π where a joint has none) with the
smallest singular value of J(q) at least ``sigma_min``; qd in ±1; x0 the tool pose moved
by up to 5 % of the reach per axis and 0.3 rad; v0 in ±0.2, f_int and tau in ±10; run-time
gains random symmetric positive definite with eigenvalues 0.5–2 times ``gain`` (the
identity scale, default 100).
"""

import numpy as np

from ..contracts import Precision, Task
from ..errors import ImpgenError

__all__ = ["measure", "report", "add_cli"]


def _sample(spec, model, double, rng, count, sigma_min, gain):
    """The inputs of every function for ``count`` states, float32 values as float64."""
    from ..law import quantities

    fns = quantities(model)
    jacobian = fns["J"]
    n, m = model.n, model.m
    lo = np.array([j.limits.lower if j.limits.lower is not None else -np.pi
                   for j in spec.joints])
    hi = np.array([j.limits.upper if j.limits.upper is not None else np.pi
                   for j in spec.joints])
    qs, tries = [], 0
    while len(qs) < count:
        tries += 1
        if tries > 100 * count:
            raise ImpgenError(f"fewer than 1 in 100 random states have sigma_min(J) >= "
                              f"{sigma_min:g}: lower --sigma-min")
        q = rng.uniform(lo, hi)
        if np.linalg.svd(np.array(jacobian(q)), compute_uv=False)[-1] >= sigma_min:
            qs.append(q)

    def r32(a):
        return np.asarray(a, dtype=np.float32).astype(np.float64)

    q, qd = r32(qs), r32(rng.uniform(-1, 1, (count, n)))
    x = (double.endpoint.batch(q, qd)[0] if "endpoint" in double.functions  # as the C does
         else np.array(fns["x"].map(count)(q.T), dtype=float).T)
    lin = spec.task.linear
    x0 = x.copy()
    x0[:, :lin] += rng.uniform(-0.05, 0.05, (count, lin)) * np.linalg.norm(
        x[:, :lin], axis=1).max()
    if spec.task is Task.PLANAR_POSE:
        x0[:, 2] += rng.uniform(-0.3, 0.3, count)
    elif spec.task is Task.POSE:  # a rotation of up to 0.3 rad about a random axis
        axis = rng.normal(size=(count, 3))
        axis /= np.linalg.norm(axis, axis=1, keepdims=True)
        half = rng.uniform(0, 0.15, (count, 1))
        w1, v1 = np.cos(half), axis * np.sin(half)
        w2, v2 = x0[:, 3:4], x0[:, 4:]
        x0[:, 3:] = np.hstack([w1 * w2 - np.sum(v1 * v2, axis=1, keepdims=True),
                               w1 * v2 + w2 * v1 + np.cross(v1, v2)])
    values = {"q": q, "qd": qd, "x0": r32(x0), "v0": r32(rng.uniform(-0.2, 0.2, (count, m))),
              "f_int": r32(rng.uniform(-10, 10, (count, m))),
              "tau": r32(rng.uniform(-10, 10, (count, n)))}
    for key in spec.impedance.runtime:
        mats = np.empty((count, m * m))
        for k in range(count):
            Q, _ = np.linalg.qr(rng.normal(size=(m, m)))
            mats[k] = (Q @ np.diag(gain * rng.uniform(0.5, 2.0, m)) @ Q.T).ravel()
        values[key] = r32(mats)
    return values


def measure(spec, count=10_000, seed=0, sigma_min=0.05, gain=100.0):
    """{(function, output): (median, max)} and {function: statuses that differ} of the
    single-precision build of ``spec`` (a Spec, or a spec file's path, read once) against
    its double build."""
    from ..arm import model as model_mod
    from ..pipeline import read
    from ..runtime.controller import load

    spec = read(spec)
    model = model_mod.build(spec)
    double, single = (load(spec, precision=p) for p in (Precision.DOUBLE, Precision.SINGLE))
    values = _sample(spec, model, double, np.random.default_rng(seed), count, sigma_min, gain)
    errors, differ = {}, {}
    for name, fd in double.functions.items():
        fs = single.functions[name]
        args = [values[a["name"]] for a in fd.inputs]
        *outs_d, st_d = fd.batch(*args)
        *outs_s, st_s = fs.batch(*args)
        differ[name] = int(np.sum(st_d != st_s))
        for arg, yd, ys in zip(fd.outputs, outs_d, outs_s):
            yd, ys = yd.reshape(count, -1), ys.reshape(count, -1).astype(np.float64)
            e = np.abs(ys - yd).max(axis=1) / (np.abs(yd).max(axis=1) + 1e-3)
            errors[(name, arg["name"])] = (float(np.median(e)), float(e.max()))
    return errors, differ


def report(path, errors, differ, count):
    lines = [f"{path}: single against double precision, {count} random regular states",
             f"{'function':<20}{'output':<16}{'median':>10}{'max':>10}  statuses differing"]
    for (name, out), (median, worst) in errors.items():
        lines.append(f"{name:<20}{out:<16}{median:>10.2e}{worst:>10.2e}  {differ[name]}")
    lines.append("error per state: |y_single - y_double|inf / (|y_double|inf + 1e-3)")
    return "\n".join(lines)


def _precision(args):
    errors, differ = measure(args.spec, args.states, args.seed, args.sigma_min, args.gain)
    print(report(args.spec, errors, differ, args.states))


def _positive(text):
    import argparse

    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number of at least 1, got {text!r}")
    return value


def _sigma(text):
    import argparse

    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not 0.0 <= value < 1e3:
        raise argparse.ArgumentTypeError(f"expected a number from 0 up to (not including) "
                                         f"1000, got {text!r}")
    return value


def add_cli(subparsers):
    """Register ``impgen precision SPEC [--states N] [--seed S] [--sigma-min V]``."""
    p = subparsers.add_parser(
        "precision", help="measure the single-precision build against the double build",
        description="Compile SPEC in double and single precision (into the cache), call "
                    "every function of both on the same random regular states and print "
                    "the single build's error per function and output (docs/precision.md).")
    p.add_argument("spec")
    p.add_argument("--states", type=_positive, default=10_000, help="number of states (10000)")
    p.add_argument("--seed", type=int, default=0, help="random seed (0)")
    p.add_argument("--sigma-min", type=_sigma, default=0.05,
                   help="smallest singular value of J a state must have (0.05)")
    p.add_argument("--gain", type=float, default=100.0,
                   help="scale of random run-time M, B, K, if the spec has any (100)")
    p.set_defaults(func=_precision)
