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

A spec with ``stages`` has its stateful step measured too (:func:`compare_step`): each
build carries its own state from step_init along short runs of ticks from those states,
so the figures include what the float state carries from tick to tick.
"""

import numpy as np

from .. import progress
from ..contracts import Precision
from ..errors import ImpgenError
from ..spec import sampling

__all__ = ["inputs", "error", "compare", "compare_step", "measure", "report", "add_cli"]

TICKS = 100  # per run of the step: 0.1 s at 1 kHz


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


def _run(values, i, count, ticks, dt, names):
    """The inputs of tick k of run i (a generator of {name: float64 array}): joint
    sinusoids of 0.05 rad about state i's q (qd their derivative), its x0, v0 and f_int
    held, its commands and run-time gains, then state i + 1's from the run's middle on (a
    change for the filter and the tank)."""
    q0 = values["q"][i]
    n = len(q0)
    freq, phase = 2 * np.pi * (0.5 + np.arange(n) / n), np.arange(n)
    r32 = np.float32
    for k in range(ticks):
        t = (k + 1) * dt
        row = i if k < ticks // 2 else (i + 1) % count
        tick = {key: values[key][row] for key in ("c", "M", "B", "K") if key in values}
        tick.update(q=(q0 + 0.05 * np.sin(freq * t + phase)).astype(r32),
                    qd=(0.05 * freq * np.cos(freq * t + phase)).astype(r32),
                    x0=values["x0"][i], v0=values["v0"][i], f_int=values["f_int"][i])
        yield {key: v for key, v in tick.items() if key in names}


def compare_step(double, single, values, count):
    """{("step", output): per-tick errors} and {"step": statuses that differ} of the
    stateful step, or ({}, {}) without one: runs of :data:`TICKS` ticks (dt the smaller of
    1 ms and max_dt) from step_init at ``count // TICKS`` (at least 1) of the states in
    ``values``, the same float32 inputs to both builds, each with its own state. tau is
    measured as :func:`error`; tau_ext (an observer's) relative to the torques,
    |tau|∞ + |tau_ext|∞ + 1e-3, as its float error scales with them; the tank in J,
    |T_single − T_double|."""
    if "state" not in double.manifest:
        return {}, {}
    stages = double.manifest.get("stages", {})
    dt = min(1e-3, stages.get("max_dt") or 1e-3)
    names = [a["name"] for a in double.step.inputs[2:]]
    outs = [o["name"] for o in double.step.outputs]
    gains = [a["name"] for a in double.step_init.inputs[1:]]
    errors = {name: [] for name in outs if name != "f_ext"}
    tank = "tank_energy" in double.step.fields
    if tank:
        errors["tank_energy [J]"] = []
    differ, runs = 0, max(1, count // TICKS)
    with progress.phase("run both steps", runs, "runs") as shown:
        for i in range(runs):
            start = {key: values[key][i] for key in gains}
            d, s = (build.stepper(values["q"][i], **start) for build in (double, single))
            for tick in _run(values, i, len(values["q"]), TICKS, dt, names):
                *yd, sd = d.step(dt, **tick)
                *ys, ss = s.step(dt, **tick)
                differ += int(sd != ss)
                got = dict(zip(outs, zip(yd, ys)))
                tau_d, tau_s = got["tau"]
                errors["tau"].append(error(tau_s[None], tau_d[None])[0])
                if "tau_ext" in got:
                    ext_d, ext_s = got["tau_ext"]
                    scale = np.abs(tau_d).max() + np.abs(ext_d).max() + 1e-3
                    errors["tau_ext"].append(np.abs(ext_s - ext_d).max() / scale)
                if tank:
                    errors["tank_energy [J]"].append(
                        abs(float(s["tank_energy"][0]) - float(d["tank_energy"][0])))
            shown.update(i + 1)
    return ({("step", k): np.array(v) for k, v in errors.items()},
            {"step": differ})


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
    step_errors, step_differ = compare_step(double, single, values, count)
    errors.update(step_errors)
    differ.update(step_differ)
    return {k: (float(np.median(e)), float(e.max())) for k, e in errors.items()}, differ


def report(path, errors, differ, count):
    lines = [f"{path}: single against double precision, {count} random regular states",
             f"{'function':<20}{'output':<16}{'median':>10}{'max':>10}  statuses differing"]
    for (name, out), (median, worst) in errors.items():
        lines.append(f"{name:<20}{out:<16}{median:>10.2e}{worst:>10.2e}  {differ[name]}")
    lines.append("error per state: |y_single - y_double|inf / (|y_double|inf + 1e-3)")
    if "step" in differ:
        lines.append(f"step: per tick, {max(1, count // TICKS)} runs of {TICKS} ticks from "
                     "step_init, each build its own state; tau_ext relative to |tau|inf + "
                     "|tau_ext|inf + 1e-3; tank_energy |T_single - T_double| in J")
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
                    "every function of both on the same random regular states (the "
                    "stateful step, where the spec has stages, along short runs of ticks "
                    "from them) and print the single build's error per function and "
                    "output (docs/precision.md).")
    p.add_argument("spec")
    p.add_argument("--states", type=_positive, default=10_000, help="number of states (10000)")
    p.add_argument("--seed", type=int, default=0, help="random seed (0)")
    p.add_argument("--sigma-min", type=_sigma, default=0.05,
                   help="smallest singular value of J a state must have (0.05)")
    p.add_argument("--gain", type=float, default=100.0,
                   help="scale of random run-time M, B, K, if the spec has any (100)")
    p.set_defaults(func=_precision)
