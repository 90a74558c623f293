"""Support for the momentum observer's tests: spec variants with ``stages.observer``, and
a closed loop that runs the stateful step on a plant (impgen's eq. 14, or MuJoCo with the
environment's wrench applied by ``xfrc_applied``) and records the estimate beside the
truth."""

from dataclasses import dataclass

import numpy as np

from .specs import spec_text
from impgen import load
from impgen.arm import model as model_mod
from impgen.law import quantities
from impgen.pipeline import compile_spec
from impgen.sim.integrate import stepping
from impgen.sim.plant import ImpgenPlant
from impgen.sim.scenario import make_scenario
from impgen.spec import read as spec_mod
from impgen.verify import reference

GAIN = 50.0  # 1/s, K_O of the closed-loop variants
RATE = 1000.0  # Hz
STIFF = {  # a stiff target (N/m, N·m/rad; B near critical damping): the truth J'.F barely moves
    "planar2": "impedance:\n  M: 1.5\n  B: 150.0\n  K: 4000.0\n",
    "ur5": "impedance:\n  M: [5.0, 5.0, 5.0, 0.5, 0.5, 0.5]\n  B: [250.0, 250.0, 250.0, 12.0, "
           "12.0, 12.0]\n  K: [8000.0, 8000.0, 8000.0, 400.0, 400.0, 400.0]\n",
}
STIFF["panda"] = STIFF["ur5"]


def variant_text(arm, gain=GAIN, feed=False, stiff=True, extra=""):
    """(name, text): specs/<arm>.yaml renamed ``<arm>_obs[_feed][_soft]``, its URDF path
    absolute, with ``stages: {max_dt: 0.01, observer: ...}`` and, unless not ``stiff``, the
    target of STIFF; ``extra`` appended."""
    text = spec_text(arm)
    name = f"{arm}_obs" + ("_feed" if feed else "") + ("" if stiff else "_soft")
    lines, out, skip = text.splitlines(), [], False
    for line in lines:
        if skip and line.startswith("  "):
            continue
        skip = False
        if line.startswith("name: "):
            line = f"name: {name}"
        elif stiff and line.startswith("impedance:"):
            out.append(STIFF[arm].rstrip("\n"))
            skip = True
            continue
        out.append(line)
    gains = gain if np.isscalar(gain) else list(gain)
    out += ["stages:", "  max_dt: 0.01",
            f"  observer: {{gain: {gains}, feed: {'true' if feed else 'false'}}}"]
    return name, "\n".join(out) + "\n" + extra


class Observed:
    """A compiled variant: ``ctl``, ``spec``, ``model``."""

    def __init__(self, folder, arm, **kw):
        name, text = variant_text(arm, **kw)
        path = folder / f"{name}.yaml"
        path.write_text(text)
        compile_spec(path, folder / name)
        self.ctl = load(folder / name)
        self.spec = spec_mod.load(path)
        self.model = model_mod.build(self.spec)
        self.feed = self.spec.stages.observer.feed


@dataclass
class Run:
    """A closed-loop run, one row per tick: t (s), q, tau_ext and f_ext (the step's),
    truth (J'.F of the environment at the tick) and f (F), beta (the state's), status."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau_ext: np.ndarray
    f_ext: np.ndarray
    truth: np.ndarray
    f: np.ndarray
    beta: np.ndarray
    status: np.ndarray


def scenario(obs, name, q0, **options):
    return make_scenario(name, obs.model, q0, **options)


def impgen_plant(obs, sc, rate=RATE, model=None):
    """Eq. (14) of the variant's arm, or of ``model`` (an arm the controller's model is
    not), RK4 at 1/200 of the control period's rad/s."""
    model = obs.model if model is None else model
    st = stepping(200.0, 0.0, rate)
    return ImpgenPlant(model, quantities(model), sc, st, int(round(1 / rate / st.h)))


def mujoco_plant(obs, sc, rate=RATE, extra_damping=0.0):
    """MuJoCo with the scenario's wrench on the tool through ``xfrc_applied`` (its body's
    centre of mass; the moment of the force about it added) and MuJoCo's own site Jacobian
    for the truth; ``extra_damping`` (N·m·s/rad per joint) is friction the model lacks."""
    from impgen.sim.mjcf import MujocoPlant

    class XfrcPlant(MujocoPlant):
        def derivative(self, t, x, tau, f=None):
            d = self._at(t, x)
            w = self.P @ self._wrench(d)
            arm = d.site_xpos[self.site] - d.xipos[self.body]
            d.xfrc_applied[:] = 0.0
            d.xfrc_applied[self.body, :3] = w[:3]
            d.xfrc_applied[self.body, 3:] = w[3:] + np.cross(arm, w[:3])
            d.qfrc_applied[:] = (tau - self.fc * np.tanh(d.qvel / self.eps)
                                 - extra_damping * d.qvel)
            self._mj.mj_forward(self.mj, d)
            return np.concatenate([d.qvel, d.qacc])

        def truth(self, t, x):
            """J'.F by MuJoCo's site Jacobian, and F (the task's rows)."""
            d = self._at(t, x)
            F = self._wrench(d)
            jp, jr = np.zeros((3, self.n)), np.zeros((3, self.n))
            self._mj.mj_jacSite(self.mj, d, jp, jr, self.site)
            return np.vstack([jp, jr]).T @ (self.P @ F), F

    st = stepping(200.0, 0.0, rate)
    return XfrcPlant(obs.model, sc, st, int(round(1 / rate / st.h)))


def run(obs, plant, sc, duration, rate=RATE, sensed=None):
    """The step on ``plant`` for ``duration`` s from rest at sc.q_init, x0 and v0 the
    scenario's; the law gets the plant's F_int unless the variant feeds its own
    (``sensed`` overrides: False gives it zero)."""
    md, n, dt = obs.model, obs.model.n, 1.0 / rate
    x = plant.start(sc.q_init)
    stepper = obs.ctl.stepper(sc.q_init)
    rows = int(round(duration * rate)) + 1
    rec = {k: [] for k in Run.__dataclass_fields__}
    give_f = not obs.feed if sensed is None else sensed
    for k in range(rows):
        t = k * dt
        if hasattr(plant, "truth"):
            truth, f = plant.truth(t, x)
        else:
            f = plant.sense(t, x)
            truth = reference.jacobian(md, x[:n]).T @ f
        args = [x[:n], x[n:], sc.x0(t), sc.v0(t)]
        if not obs.feed:
            args.append(f if give_f else np.zeros_like(f))
        tau, tau_ext, f_ext, status = stepper.step(dt, *args)
        for key, v in (("t", t), ("q", x[:n]), ("qd", x[n:]), ("tau_ext", tau_ext),
                       ("f_ext", f_ext), ("truth", truth), ("f", f),
                       ("beta", stepper["observer_beta"]), ("status", status)):
            rec[key].append(np.array(v, dtype=float))
        x = plant.advance(t, x, tau)
    return Run(**{k: np.array(v) for k, v in rec.items()})


BAD_KINDS = ("q_nan", "qd_inf", "x0_nan", "v0_nan", "f_nan", "dt_nan", "dt_zero",
             "dt_negative", "dt_big")


def closed_trace(arm, rng, steps, bad=0.03, rate=RATE):
    """Ticks (dt, {input: value}, bad kind or None) as tests/support/steps.py's trace gives them,
    but of a closed loop: a push (a sin² pulse from 20 ms, 0.3 s) on impgen's plant of
    ``arm`` (a tests/steps.Stepped) at its default_q_init, the plant advanced by the torque
    sent back for each tick (``generator.send(tau)``); with probability ``bad`` per tick
    one input made bad (the plant keeps its own state and period)."""
    from impgen.sim.scenario import default_q_init

    md, n, period = arm.model, arm.model.n, 1.0 / rate
    q0 = default_q_init(arm.spec, md)
    sc = make_scenario("push", md, q0, push_start=0.02, push_width=0.3)
    plant = impgen_plant(arm, sc, rate)
    x = plant.start(q0)
    max_dt = arm.spec.stages.max_dt
    for k in range(steps):
        t = k * period
        values = {"q": x[:n].copy(), "qd": x[n:].copy(), "x0": sc.x0(t), "v0": sc.v0(t),
                  "f_int": plant.sense(t, x)}
        values = {key: v for key, v in values.items() if key in arm.names}
        dt, kind = period, None
        if k and rng.random() < bad:
            kind = BAD_KINDS[rng.integers(len(BAD_KINDS))]
            key = kind.split("_")[0].replace("f", "f_int")
            if key == "dt":
                dt = {"dt_nan": np.nan, "dt_zero": 0.0, "dt_negative": -period,
                      "dt_big": 2.5 * (max_dt or 1.0)}[kind]
            elif key in values:
                values[key] = values[key].copy()
                values[key][rng.integers(values[key].size)] = (np.inf if "inf" in kind
                                                               else np.nan)
            else:
                kind = None
        tau = yield dt, values, kind
        x = plant.advance(t, x, tau)
