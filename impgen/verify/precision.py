"""``impgen precision SPEC``: how far the single-precision build of a spec is from its
double build, measured on random regular states (docs/precision.md).

Both builds get the same inputs, float32 values, so the figures are the float
computation's error and not the rounding of the inputs. Per function and output, per
state: |y_f − y_d|∞ / (|y_d|∞ + 1e-3), reported as median and max, and how many statuses
differ. States: :func:`impgen.spec.sampling.random_inputs` (q uniform within the joint
ranges with the smallest singular value of J(q) at least ``sigma_min``; qd in ±1; x0 the
tool pose moved by up to 5 % of the reach per axis and 0.3 rad; v0 in ±0.2, f_int and tau
in ±10; run-time gains random symmetric positive definite with eigenvalues 0.5–2 times
``gain``, the identity scale, default 100; commands uniform in their ranges).
"""

import numpy as np

from .. import progress
from ..contracts import Precision
from ..errors import ImpgenError
from ..spec import sampling

__all__ = ["inputs", "error", "compare", "measure", "report", "add_cli"]


def inputs(spec, model, controller, rng, count, sigma_min=0.05, gains=100.0):
    """The inputs of every function for ``count`` random regular states, float32 values as
    float64 (:func:`impgen.spec.sampling.random_inputs`): q with σ_min(J(q)) at least
    ``sigma_min``, X(q) from ``controller``'s ``endpoint`` (as the C computes it; the
    model's where the spec generates none), run-time gains around ``gains`` (a number
    times the identity, or {key: m numbers})."""
    from ..law import quantities

    fns = quantities(model)
    jacobian = fns["J"]

    accepted = [0]  # states drawn so far, for the progress line

    def regular(q):
        ok = np.linalg.svd(np.array(jacobian(q)), compute_uv=False)[-1] >= sigma_min
        accepted[0] += bool(ok)
        shown.update(accepted[0])
        return ok

    def x_of(q, qd):
        if "endpoint" in controller.functions:
            return controller.endpoint.batch(q, qd)[0]
        return np.array(fns["x"].map(len(q))(q.T), dtype=float).T

    def r32(a):
        return np.asarray(a, dtype=np.float32).astype(np.float64)

    with progress.phase("draw regular states", count, "states") as shown:
        try:
            return sampling.random_inputs(spec, rng, count, x_of, regular, gains, r32)
        except ImpgenError:
            raise ImpgenError(f"fewer than 1 in 100 random states within the joint ranges "
                              f"have sigma_min(J) >= {sigma_min:g}: lower --sigma-min") from None


def error(y, ref):
    """|y − ref|∞ / (|ref|∞ + 1e-3) per state (row) of ``y`` against ``ref``."""
    y = np.asarray(y, dtype=np.float64).reshape(len(y), -1)
    ref = np.asarray(ref, dtype=np.float64).reshape(len(ref), -1)
    return np.abs(y - ref).max(axis=1) / (np.abs(ref).max(axis=1) + 1e-3)


def compare(double, single, values):
    """{(function, output): per-state :func:`error` of ``single`` against ``double``} and
    {function: statuses that differ}, every function called on ``values`` (rows of
    inputs by name)."""
    errors, differ = {}, {}
    with progress.phase("call both builds", len(double.functions), "functions") as shown:
        for k, (name, fd) in enumerate(double.functions.items(), 1):
            fs = single.functions[name]
            args = [values[a["name"]] for a in fd.inputs]
            *outs_d, st_d = fd.batch(*args)
            *outs_s, st_s = fs.batch(*args)
            differ[name] = int(np.sum(st_d != st_s))
            for arg, yd, ys in zip(fd.outputs, outs_d, outs_s):
                errors[(name, arg["name"])] = error(ys, yd)
            shown.update(k)
    return errors, differ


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
    values = inputs(spec, model, double, np.random.default_rng(seed), count, sigma_min, gain)
    errors, differ = compare(double, single, values)
    return {k: (float(np.median(e)), float(e.max())) for k, e in errors.items()}, differ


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
