"""``simulate()``: set up a closed-loop run (spec, law, gains and commands, scenario, plant,
stepping), run it within a time budget, and collect its :class:`~impgen.sim.result.Result`."""

import copy
import time
from dataclasses import dataclass, replace

import numpy as np

from .. import progress as progress_mod
from ..verify import reference
from ..errors import ImpgenError
from . import target as target_model
from .parameters import impedance
from .integrate import companion_rate, stepping
from .budget import budget as energy_budget, hold_excess
from .fast import Fast
from .observed import observed
from .plant import ImpgenPlant, Law, Recorder, run_continuous, run_sampled
from .stepped import Requests, StepLaw, TargetStep
from .result import Result, Samples, Setup, TargetSamples, deviation_of
from .scenario import Scenario, default_q_init, make_scenario
from .taskspace import axes, lift, task_x
from .trajectory import Trajectory, read_trajectory

__all__ = ["BUDGET", "PLANTS", "Run", "simulate", "loop_rates"]

BUDGET = 600.0  # s of computing a run may take before simulate() refuses it
PLANTS = ("impgen", "mujoco")
IMPEDANCE = ("impedance", "step")  # eq. (15), alone or in the stateful step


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
        if law not in IMPEDANCE:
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
    law.start(sc.q_init)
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


@dataclass(frozen=True)
class Run:
    """How a run goes, once :func:`simulate` has checked its arguments: the ``law`` called,
    ``duration`` (s), controller ``rate`` (Hz, zero-order hold; 0: continuous), plant
    ``step`` (s; None: :func:`~impgen.sim.integrate.stepping` chooses), the ``plant`` (one
    of :data:`PLANTS`) and the ``budget`` (s of computing the run may take)."""

    law: str
    duration: float
    rate: float = 1000.0
    step: float = None
    plant: str = "impgen"
    budget: float = BUDGET


def simulate(spec, law=None, scenario=None, duration=None, rate=1000.0, q_init=None,
             step=None, gains=None, commands=None, plant="impgen", out_dir=None, progress=None,
             budget=BUDGET, log=None, trajectory=None, **scenario_options):
    """Run ``scenario`` on the arm of ``spec`` under its generated ``law``.

    Parameters
    ----------
    spec : the spec, a :class:`~impgen.spec.Spec` or the path of its YAML (read once);
        compiled into a cache folder (or ``out_dir``) by :func:`impgen.load`.
    law : a law of the spec, or ``step`` (the stateful step around ``impedance``, where the
        spec has ``stages``); default ``step`` where it has them, else ``impedance`` if the
        spec has it, else its last law.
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
        and the target model's F_K, F_B are evaluated at them. A trajectory's command
        columns and the pump scenarios vary them over the run (each tick's ``c``).

    With law ``step`` the controller is the stateful step ``<name>_step``
    (:class:`~impgen.sim.stepped.StepLaw`, dt = 1/rate; sampled control only), and the
    target model runs the same step on its own state
    (:class:`~impgen.sim.stepped.TargetStep`). Such a run, and one whose commands vary,
    has the energy budgets ``Result.budget`` (the arm's) and ``Result.target_budget``.
    plant : ``"impgen"`` (eq. 14 with CasADi) or ``"mujoco"`` (:mod:`impgen.sim.mjcf`).
    progress : optional callable(fraction in [0, 1]).
    budget : s; a run estimated (from a few timed periods) to take longer is refused.
    log : optional callable(str), told the integrator, step and estimated time first.

    Returns a :class:`~impgen.sim.result.Result`.
    """
    from ..arm import model as model_mod
    from ..law import quantities as build_quantities
    from ..pipeline import read
    from ..runtime.controller import load

    # the spec alone first, for the argument checks; load() checks it fully when it
    # compiles (a cached build was checked by the same generator)
    spec = read(spec)
    model = model_mod.build(spec)
    trajectory = _trajectory(trajectory, model.task, spec.commands)
    run = _settings(spec, law, duration, rate, step, plant, budget, trajectory)
    inputs, target = impedance(spec, gains, commands)
    qs = build_quantities(model)
    sc = _scenario(spec, model, scenario, q_init, trajectory, scenario_options)
    controller = load(spec, out_dir)
    ctl, requests = _control(spec, controller, run, inputs, target, sc, qs, commands)
    st, substeps, rows = _stepping(model, run, target, sc, qs)
    arm = _plant(run.plant, model, qs, sc, st, substeps)
    _check_budget(arm, ctl, sc, run, st, substeps, rows, log)
    rec, p, R = _record(arm, ctl, sc, run, st.h, rows, progress, requests)
    control = (controller, inputs, requests is not None, isinstance(ctl, StepLaw))
    return _result(spec, model, run, sc, st, rec, p, R, target, qs, control)


def _control(spec, controller, run, inputs, target, sc, qs, commands):
    """(the loop's law, the :class:`~impgen.sim.stepped.Requests` or None): the stateful
    step for law ``step``, else the stateless law; the
    requests where the commands vary (a pump, a trajectory's command columns). Refuses
    continuous control with either, and a command given twice."""
    given = dict(commands or {})
    varying = set(getattr(sc.move, "commands", lambda t: {})(0.0))
    if sc.pump is not None:
        if target is None:
            raise ImpgenError("the pump switches the target's stiffness: the spec gives no M")
        varying.add(sc.pump["name"])
    twice = sorted(varying & set(given))
    if twice:
        raise ImpgenError(f"command {twice[0]} is given twice: by --command (commands=) and "
                          f"by the {'pump' if sc.pump else 'trajectory'}")
    stepped = run.law == "step"
    if run.rate == 0 and (stepped or varying):
        what = "the stateful step (the spec's stages)" if stepped else "commands that vary"
        raise ImpgenError(f"{what} runs at the control ticks, dt = 1/rate: give a rate > 0 "
                          "(--rate 1000); continuous control (rate 0) has no ticks")
    law = (StepLaw(controller, inputs, run.rate) if stepped
           else Law(controller.functions[run.law], inputs))
    return law, (Requests(spec, inputs["c"], sc, target, qs) if varying else None)


def _settings(spec, law, duration, rate, step, plant, budget, trajectory):
    """The checked :class:`Run` of :func:`simulate`'s arguments, with their defaults."""
    laws = spec.laws + (("step",) if spec.stages is not None else ())
    if law is None:
        law = "step" if "step" in laws else "impedance" if "impedance" in laws else laws[-1]
    if law not in laws:
        raise ImpgenError(f"law {law!r} is not generated for {spec.name} "
                          f"(laws: {', '.join(laws)})")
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
    return Run(law, duration, rate, step, plant, budget)


def _trajectory(trajectory, task, declared):
    """``trajectory`` (None, a CSV path or a Trajectory) as a Trajectory checked for
    ``task`` and the ``declared`` commands, or None."""
    if trajectory is None:
        return None
    if isinstance(trajectory, Trajectory):
        return trajectory.checked(task, declared=declared)
    return read_trajectory(trajectory, task, declared)


def _scenario(spec, model, scenario, q_init, trajectory, options):
    """The :class:`Scenario` of :func:`simulate`'s ``scenario`` (one given, or made by
    :func:`make_scenario` from its name, ``q_init``, ``trajectory`` and ``options``)."""
    if isinstance(scenario, Scenario):
        if trajectory is not None:
            raise ImpgenError("give the trajectory to make_scenario(..., trajectory=...), "
                              "not beside a Scenario")
        return scenario
    q0 = default_q_init(spec, model) if q_init is None else np.asarray(q_init, float)
    if q0.shape != (model.n,):
        raise ImpgenError(f"q_init must have {model.n} values")
    if scenario is None:
        scenario = "step" if trajectory is None else "free"
    return make_scenario(scenario, model, q0, trajectory=trajectory, commands=spec.commands,
                         **options)


def _stepping(model, run, target, sc, qs):
    """(:class:`~.integrate.Stepping`, plant steps per control period, rows of samples)
    of ``run``: its rates taken where the run begins and ends (X0 ⊖ the start)."""
    start = reference.tool_frame(model, sc.q_init)
    errors = [target_model.task_error(model.task, sc, t, start[:3, 3], start[:3, :3])
              for t in (0.0, run.duration)]
    st = stepping(*loop_rates(model, run.law, target, sc, qs, run.rate, errors), run.rate,
                  run.step)
    if run.rate > 0:
        return st, int(round(1.0 / run.rate / st.h)), int(round(run.duration * run.rate)) + 1
    return st, 1, int(round(run.duration / st.h)) + 1


def _check_budget(arm, ctl, sc, run, st, substeps, rows, log):
    """Tell ``log`` the integrator, its steps and the estimated time of ``rows`` samples
    (``substeps`` plant steps each); refuse a run whose estimate is over ``run.budget``."""
    eta = _estimate(arm, ctl, sc, run.rate == 0) * (rows - 1)  # the arm's loop, s
    text = (f"simulate: {run.plant} plant, {st.name}, step {st.h:.3g} s "
            f"({substeps * (rows - 1)} steps; motion {st.motion:.3g} rad/s, joint friction "
            f"{st.friction:.3g} rad/s), estimated {eta:.3g} s")
    if log:
        log(text)
    if eta > run.budget:
        raise ImpgenError(f"{text}, over the budget of {run.budget:g} s: shorten the "
                          "duration, set a larger step, or raise the budget (--budget)")


def _record(arm, ctl, sc, run, h, rows, progress, requests=None):
    """Run the loop (plant step ``h`` s when continuous; the commands of ``requests``):
    the :class:`Recorder` of ``rows`` samples and the tool positions p (rows, 3) and
    orientations R (rows, 3, 3) at them."""
    rec = Recorder(arm.model.n, arm.model.m, rows, len(ctl.applied()[0] if ctl.applied()[0]
                                                       is not None else ()))
    poses = []
    with progress_mod.phase(f"closed loop, {rows - 1} periods" if run.rate > 0 else
                            f"closed loop, {rows - 1} steps", 1.0) as shown:
        def tick(fraction):
            shown.update(fraction)
            if progress:
                progress(fraction)

        if run.rate > 0:
            run_sampled(arm, ctl, sc, rows, run.rate, rec, tick,
                        on_row=lambda k, x: poses.append(arm.tool(x)), request=requests)
        else:
            run_continuous(arm, ctl, sc, rows, h, rec, tick)
            poses = [arm.tool(np.concatenate([q, qd])) for q, qd in zip(rec.q, rec.qd)]
    if progress:
        progress(1.0)
    return rec, np.array([a for a, _ in poses]), np.array([b for _, b in poses])


def _result(spec, model, run, sc, st, rec, p, R, target, qs, control):
    """The :class:`Result` of a recorded run: the arm's samples and, with a target model,
    the target's run beside it, the deviation, (with a wall) the contact and (where the
    step runs or the commands vary) the energy budgets. ``control``: (the controller, the
    law's fixed inputs, whether the commands varied, whether the step ran)."""
    task, rows = model.task, len(rec.t)
    x = np.array([task_x(task, p[k], R[k]) for k in range(rows)])
    x0 = np.array([sc.x0(t) for t in rec.t])
    v0 = np.array([sc.v0(t) for t in rec.t])
    estimate = None
    if rec.tau_ext is not None:
        J = Fast(qs["J"])
        Js = np.array([J(q)[0].reshape(model.m, model.n, order="F") for q in rec.q])
        estimate = observed(spec.stages.observer, rec.t, Js, rec.tau_ext, rec.f_ext, rec.f)
    samples = Samples(rec.t, rec.q, rec.qd, rec.tau, rec.status, dict(rec.counts), rec.f, x,
                      x0, p, R, v0, rec.c, rec.c_request if control[2] else None, rec.tank,
                      estimate)
    setup = Setup(model.name, run.law, sc.name, sc.description, run.plant, task,
                  float(run.rate), st, float(rec.t[-1]), sc.q_init,
                  tuple(b.name for b in model.bodies), axes(task),
                  spec.joint_limit_potential, tuple(c.name for c in spec.commands))
    if target is None:
        return Result(setup, samples, wall=sc.wall, model=model)
    per_row = int(round(1.0 / run.rate / st.target_h)) if run.rate > 0 else 1
    tick = _target_tick(model, qs, sc, run, rec, control)
    with progress_mod.phase("target model", 1.0) as shown:
        tr = target_model.run_target(model, target, sc, rec.t, st.target_h, per_row,
                                     shown.update, tick)
    xt = np.array([task_x(task, tr.p[k], tr.R[k]) for k in range(rows)])
    tgt = TargetSamples(xt, tr.p, tr.R, tr.V, tr.f_int, tr.c, getattr(tick, "tank", None))
    predicted = None
    if run.rate > 0 and run.law in IMPEDANCE:
        predicted = target_model.hold_prediction(model, qs, target, sc, run.rate, rec.t,
                                                 rec.q, rec.tau, tr.p, tr.R, tr.V, tr.c)
    dev = deviation_of(task, setup.axes, samples, tgt, predicted)
    contact = None
    if sc.wall is not None:
        final = copy.copy(target)
        final.c = tr.c[-1]
        contact = target_model.contact(model, final, sc, rec.t[-1], rec.f, tr.f_int)
    budgets = (None, None)
    if tick is not None and target.has_potential:
        controller, inputs, _, stepped = control
        law = Law(controller.functions["impedance" if stepped else run.law], inputs)
        budgets = _budgets(spec, model, qs, sc, target, samples, tgt, tr.port, stepped, law,
                           run.rate)
    return Result(setup, samples, tgt, dev, contact, sc.wall, model, *budgets)


def _target_tick(model, qs, sc, run, rec, control):
    """The target model's tick (:func:`~impgen.sim.target.run_target`): the step on its own
    state (a :class:`TargetStep`) where the arm ran the step, the arm's commands of each
    row where they varied, else None (the run's commands throughout)."""
    controller, inputs, varied, stepped = control
    requests = rec.c_request if varied else None
    if stepped:
        return TargetStep(StepLaw(controller, inputs, run.rate), model, qs, sc, len(rec.t),
                          requests)
    if varied:
        return lambda k, *state: requests[k]
    return None


def _budgets(spec, model, qs, sc, target, arm, tgt, port, stepped, law, rate):
    """(the arm's :class:`~impgen.sim.budget.Budget`, the target model's): H at the arm's
    measured state and at the target's, each with the commands and tank its own step
    applied; the arm's port energy by the trapezoid rule, the target's integrated. They
    start from the step_init's commands (the defaults) and tank where the step ran, else
    from the first tick's commands. ``law``: the stateless law (the step's impedance) for
    the hold's predicted injection at ``rate`` Hz."""
    J = Fast(qs["J"])
    m, n = model.m, model.n
    V = np.array([J(q)[0].reshape(m, n, order="F") @ qd for q, qd in zip(arm.q, arm.qd)])
    c0, T0 = arm.c[0], np.nan
    if stepped:
        c0 = np.array([c.default for c in spec.commands])
        tank = spec.stages.energy_tank
        T0 = tank.initial if tank is not None else np.nan
    none = np.full(len(arm.t), np.nan)
    held = hold_excess(law, qs, arm, target.M, rate)
    return (replace(energy_budget(target, model.task, sc, arm.t, arm.p, arm.R, V, arm.c,
                                  arm.tank, c0, T0, f=arm.f_int), hold=held),
            energy_budget(target, model.task, sc, arm.t, tgt.p, tgt.R, tgt.V, tgt.c,
                          none if tgt.tank is None else tgt.tank, c0, T0, port=port))
