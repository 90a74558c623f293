"""``simulate()``: set up a closed-loop run (spec, law, gains and commands, scenario, plant,
stepping), run it within a time budget, and collect its :class:`~impgen.sim.result.Result`."""

import time

import numpy as np

from .. import progress as progress_mod
from ..verify import reference
from ..errors import ImpgenError
from . import target as target_model
from .parameters import impedance
from .integrate import companion_rate, stepping
from .plant import ImpgenPlant, Law, Recorder, run_continuous, run_sampled
from .result import Result, Samples, Setup, TargetSamples, deviation_of
from .scenario import Scenario, default_q_init, make_scenario
from .taskspace import axes, lift, task_x
from .trajectory import Trajectory, read_trajectory

__all__ = ["BUDGET", "simulate", "loop_rates"]

BUDGET = 600.0  # s of computing a run may take before simulate() refuses it
PLANTS = ("impgen", "mujoco")


def loop_rates(model, law, target, scenario, quantities, rate, errors=()):
    """(motion, friction) rates of the loop in rad/s, as :class:`~.integrate.Stepping`
    defines them, at q_init; a nonlinear target's local stiffness ∂F_K/∂e is taken at e = 0
    and at the task ``errors`` (m,) given (its damping at de = 0), the fastest kept."""
    q, m = scenario.q_init, model.m
    Iq = np.array(quantities["I"](q))
    rates = [scenario.rate_hint]
    if target is not None:
        M, B = target.M, target.damping(np.zeros(m))
        Kw, Bw = np.zeros((m, m)), np.zeros((m, m))
        if scenario.wall is not None:
            nn = lift(model.task).T @ np.concatenate([scenario.wall["normal"], np.zeros(3)])
            Kw, Bw = scenario.wall["k"] * np.outer(nn, nn), scenario.wall["b"] * np.outer(nn, nn)
        lam = None
        if law != "impedance":
            J = np.array(quantities["J"](q))
            lam = np.linalg.inv(J @ np.linalg.solve(Iq, J.T))
        for e in [np.zeros(m)] + ([] if target.linear else list(errors)):
            K = target.stiffness(e)
            rates.append(companion_rate(M, B + Bw, K + Kw))
            if lam is not None:
                rates.append(companion_rate(lam, B + Bw, K + Kw))
    friction = 0.0
    if rate > 0:
        slopes = np.array([b.viscous + b.coulomb / b.eps for b in model.bodies])
        L = np.linalg.inv(np.linalg.cholesky(Iq))
        friction = float(np.linalg.eigvalsh(L @ np.diag(slopes) @ L.T)[-1])
    return max(rates), friction


def _plant(name, model, qs, sc, st, substeps):
    if name == "impgen":
        return ImpgenPlant(model, qs, sc, st, substeps)
    if name == "mujoco":
        from .mjcf import MujocoPlant

        return MujocoPlant(model, sc, st, substeps)
    raise ImpgenError(f"plant must be one of {', '.join(PLANTS)}, not {name!r}")


def _estimate(plant, law, sc, continuous):
    """Seconds per row of ``plant`` under ``law``: a control period (sampled) or an RK4
    step of four law calls (continuous), timed on a few of them from q_init."""
    n, x = len(sc.q_init), plant.start(sc.q_init)
    begin, done = time.perf_counter(), 0
    while done < 50 and (done < 1 or time.perf_counter() - begin < 0.2):
        f = plant.sense(0.0, x)
        tau, _ = law(x[:n], x[n:], sc.x0(0.0), sc.v0(0.0), f)
        if continuous:
            for _ in range(3):
                law(x[:n], x[n:], sc.x0(0.0), sc.v0(0.0), plant.sense(0.0, x))
            plant.derivative(0.0, x, tau, f)
        else:
            x = plant.advance(0.0, x, tau)
        done += 1
    return (time.perf_counter() - begin) / done


def simulate(spec_path, law=None, scenario=None, duration=None, rate=1000.0, q_init=None,
             step=None, gains=None, commands=None, plant="impgen", out_dir=None, progress=None,
             budget=BUDGET, log=None, trajectory=None, **scenario_options):
    """Run ``scenario`` on the arm of ``spec_path`` under its generated ``law``.

    Parameters
    ----------
    spec_path : the spec (YAML); compiled into a cache folder (or ``out_dir``) by
        :func:`impgen.load`.
    law : a law of the spec; default ``impedance`` if the spec has it, else its last law.
    scenario : a name in :data:`SCENARIOS` (options in ``scenario_options``, see
        :func:`make_scenario`) or a :class:`Scenario`; default ``step``, or ``free`` with a
        trajectory.
    trajectory : X0(t), optionally V0(t) and f_ext(t): a CSV file (path; columns in
        docs/simulate.md, :func:`~impgen.sim.trajectory.read_trajectory`) or a
        :class:`~impgen.sim.trajectory.Trajectory` of arrays. It replaces the scenario's X0
        and V0 (scenario ``free``, ``push`` or ``wall``) and adds f_ext to its F_int.
    duration : s; default the trajectory's last sample time, else 2.
    rate : controller rate in Hz (zero-order hold), 0 for continuous.
    q_init : (n,) starting configuration (default :func:`default_q_init`).
    step : plant step in s (default :func:`~impgen.sim.integrate.stepping`; rounded to
        divide the period).
    gains : values of the spec's run-time M, B, K (a number, m diagonal values or m×m).
    commands : values of the spec's commands {c} (name -> number; the others at their
        defaults), checked against the declared ranges; every law call gets them as ``c``
        and the target model's F_K, F_B are evaluated at them.
    plant : ``"impgen"`` (eq. 14 with CasADi) or ``"mujoco"`` (:mod:`impgen.sim.mjcf`).
    progress : optional callable(fraction in [0, 1]).
    budget : s; a run estimated (from a few timed periods) to take longer is refused.
    log : optional callable(str), told the integrator, step and estimated time first.

    Returns a :class:`~impgen.sim.result.Result`.
    """
    from ..arm import model as model_mod
    from ..spec import read as spec_mod
    from ..law import quantities as build_quantities
    from ..runtime.controller import load

    # the spec alone first, for the argument checks; load() validates it fully when it
    # compiles (a cached build was validated by the same generator)
    spec = spec_mod.load(spec_path)
    if law is None:
        law = "impedance" if "impedance" in spec.laws else spec.laws[-1]
    if law not in spec.laws:
        raise ImpgenError(f"law {law!r} is not generated for {spec.name} "
                          f"(laws: {', '.join(spec.laws)})")
    model = model_mod.build(spec)
    if trajectory is not None and not isinstance(trajectory, Trajectory):
        trajectory = read_trajectory(trajectory, model.task)
    elif trajectory is not None:
        trajectory = trajectory.checked(model.task)
    if duration is None:
        duration = 2.0 if trajectory is None else trajectory.end
        if duration <= 0:
            raise ImpgenError(f"{trajectory.source} ends at t = {duration:g} s: give the "
                              "duration of the run (--duration)")
    if not (rate >= 0 and duration > 0):
        raise ImpgenError("rate must be >= 0 and duration > 0")
    if plant not in PLANTS:
        raise ImpgenError(f"plant must be one of {', '.join(PLANTS)}, not {plant!r}")
    if plant != "impgen" and rate == 0:
        raise ImpgenError(f"the {plant} plant needs rate > 0: the controller runs between "
                          "its steps")
    inputs, target = impedance(spec, gains, commands)
    ctl = Law(load(spec_path, out_dir).functions[law], inputs)
    qs = build_quantities(model)
    if isinstance(scenario, Scenario):
        if trajectory is not None:
            raise ImpgenError("give the trajectory to make_scenario(..., trajectory=...), "
                              "not beside a Scenario")
        sc = scenario
    else:
        q0 = default_q_init(spec, model) if q_init is None else np.asarray(q_init, float)
        if q0.shape != (model.n,):
            raise ImpgenError(f"q_init must have {model.n} values")
        if scenario is None:
            scenario = "step" if trajectory is None else "free"
        sc = make_scenario(scenario, model, q0, trajectory=trajectory, **scenario_options)
    start = reference.tool_frame(model, sc.q_init)
    errors = [target_model.task_error(model.task, sc, t, start[:3, 3], start[:3, :3])
              for t in (0.0, duration)]  # X0 ⊖ the start, where the run begins and ends
    st = stepping(*loop_rates(model, law, target, sc, qs, rate, errors), rate, step)
    if rate > 0:
        period = 1.0 / rate
        substeps = int(round(period / st.h))
        rows = int(round(duration * rate)) + 1
    else:
        substeps, rows = 1, int(round(duration / st.h)) + 1
    arm = _plant(plant, model, qs, sc, st, substeps)
    eta = _estimate(arm, ctl, sc, rate == 0) * (rows - 1)  # the arm's loop, s
    text = (f"simulate: {plant} plant, {st.name}, step {st.h:.3g} s ({substeps * (rows - 1)} "
            f"steps; motion {st.motion:.3g} rad/s, joint friction {st.friction:.3g} rad/s), "
            f"estimated {eta:.3g} s")
    if log:
        log(text)
    if eta > budget:
        raise ImpgenError(f"{text}, over the budget of {budget:g} s: shorten the duration, "
                          "set a larger step, or raise the budget (--budget)")
    rec = Recorder(model.n, model.m, rows)
    poses = []
    with progress_mod.phase(f"closed loop, {rows - 1} periods" if rate > 0 else
                            f"closed loop, {rows - 1} steps", 1.0) as shown:
        def tick(fraction):
            shown.update(fraction)
            if progress:
                progress(fraction)

        if rate > 0:
            run_sampled(arm, ctl, sc, rows, rate, rec, tick,
                        on_row=lambda k, x: poses.append(arm.tool(x)))
        else:
            run_continuous(arm, ctl, sc, rows, st.h, rec, tick)
            poses = [arm.tool(np.concatenate([q, qd])) for q, qd in zip(rec.q, rec.qd)]
    if progress:
        progress(1.0)
    p = np.array([a for a, _ in poses])
    R = np.array([b for _, b in poses])
    task = model.task
    x = np.array([task_x(task, p[k], R[k]) for k in range(rows)])
    x0 = np.array([sc.x0(t) for t in rec.t])
    v0 = np.array([sc.v0(t) for t in rec.t])
    samples = Samples(rec.t, rec.q, rec.qd, rec.tau, rec.status, dict(rec.counts), rec.f, x,
                      x0, p, R, v0)
    setup = Setup(model.name, law, sc.name, sc.description, plant, task, float(rate), st,
                  float(rec.t[-1]), sc.q_init, tuple(b.name for b in model.bodies), axes(task))
    if target is None:
        return Result(setup, samples, wall=sc.wall, model=model)
    per_row = int(round(1.0 / rate / st.target_h)) if rate > 0 else 1
    with progress_mod.phase("target model", 1.0) as shown:
        pt, rt, vt, ft = target_model.run_target(model, target, sc, rec.t, st.target_h, per_row,
                                                 shown.update)
    xt = np.array([task_x(task, pt[k], rt[k]) for k in range(rows)])
    tgt = TargetSamples(xt, pt, rt, vt, ft)
    predicted = None
    if rate > 0 and law == "impedance":
        predicted = target_model.hold_prediction(model, qs, target, sc, rate, rec.t, rec.q,
                                                 rec.tau, pt, rt, vt)
    dev = deviation_of(task, setup.axes, samples, tgt, predicted)
    contact = (target_model.contact(model, target, sc, rec.t[-1], rec.f, ft)
               if sc.wall is not None else None)
    return Result(setup, samples, tgt, dev, contact, sc.wall, model)
