"""The momentum observer of the stateful step (docs/conventions.md, "The momentum observer")
and the building block momentum_terms.

- The spec key ``stages.observer``: every bad value a SpecError at its line.
- momentum_terms (p = I·qd and Cᵀ·qd − S − V by impgen.arm.dynamics.momentum's two
  passes) against the reference's link-by-link I and Christoffel C, on random arms and in
  the generated C of the example arms, to 1e-9 (cases.py: different algorithms).
- The step's C against impgen.verify.refobserver (the update again in numpy, on the
  reference's own p, Cᵀ·qd, S, V and an SVD least squares) inside refstep, over traces of
  good and bad inputs (tests/support/steps.py): tau, tau_ext, f_ext and every state field within
  RTOL, the same statuses, the state finite after every bad input. RTOL = 1e-12 relative
  (floored at one SI unit) as tests/law/test_step.py: the update divides a difference of
  momenta by dt (1e-3 s), which turns the rounding of p (1e-16 relative) into 1e-13 of r,
  and the filter does not accumulate it (a convex combination per tick).
- Closed loop, the step on a plant (tests/support/observers.py; impgen's eq. 14, and MuJoCo with
  the push applied by xfrc_applied and the truth from MuJoCo's own site Jacobian): after
  5/K_O s of a constant push tau_ext and f_ext within 1 % of the truth (the filter leaves
  e^-5 = 0.67 % of a step; the variants' stiff target keeps J'.F within 1e-4 of constant, so
  that the lag of a moving truth does not add); the step push's time constant within 5 % of
  1/K_O; with no push |tau_ext_i| below the discretization's bound (dt²/12)·max|β̈_i|; with
  friction the model lacks, tau_ext that friction, filtered; with ``feed: true``, the wall's
  contact force without a sensor within 2 % of the sensed run's.
"""

import re

import numpy as np
import pytest

from support.arms import states
from support.cases import ROOT, close
from impgen import SpecError, load
from impgen.arm import dynamics, model as model_mod
from impgen.arm.kinematics import Arm
from impgen.spec import read as spec_mod
from impgen.spec.read import loads
from impgen.verify import reference
from impgen.sim.scenario import default_q_init
from support import observers as obs_mod
from support.observers import GAIN, RATE, Observed
from support.arms import random_model
from support.steps import ARM3, PLANAR2, Stepped, stages_text, trace

pytestmark = pytest.mark.cc
RTOL = 1e-12  # module docstring
OBSERVER_FIELDS = ("observer_valid", "observer_p", "observer_beta", "observer_r",
                   "observer_f")

# ---------------------------------------------------------------- the spec key

BAD = [  # (id, observer entry under stages:, message regex, text marking the line)
    ("not-mapping", "  observer: 50.0\n", r"expected a mapping, got float 50", "observer"),
    ("no-gain", "  observer: {feed: true}\n", r"missing required key 'gain'", "observer"),
    ("unknown", "  observer: {gain: 50.0, gian: 3}\n", r"unknown key 'gian'", "observer"),
    ("zero", "  observer:\n    gain: 0.0\n", r"must be > 0, got 0", "gain: 0.0"),
    ("negative", "  observer:\n    gain: -5.0\n", r"must be > 0, got -5", "gain: -5.0"),
    ("nan", "  observer:\n    gain: .nan\n", r"finite", "gain: .nan"),
    ("inf", "  observer:\n    gain: .inf\n", r"finite", "gain: .inf"),
    ("huge", "  observer:\n    gain: 1.0e+12\n", r"at most 1e\+09", "gain: 1.0e+12"),
    ("string", "  observer:\n    gain: fast\n", r"expected a number, got str", "gain: fast"),
    ("length", "  observer:\n    gain: [50.0, 50.0, 50.0]\n",
     r"a list of 2 numbers \(one per joint: shoulder, elbow\), got a list of 3", "gain: ["),
    ("element", "  observer:\n    gain:\n      - 50.0\n      - -1.0\n", r"must be > 0",
     "- -1.0"),
    ("feed", "  observer:\n    gain: 50.0\n    feed: yes please\n", r"expected true or false",
     "feed: yes"),
]


@pytest.mark.parametrize("case", BAD, ids=[c[0] for c in BAD])
def test_bad_observer_is_a_spec_error_at_its_line(case):
    _, entry, message, marker = case
    text = PLANAR2 + "stages:\n" + entry
    with pytest.raises(SpecError) as err:
        loads(text, "arm.yaml")
    assert re.search(message, str(err.value)), str(err.value)
    assert err.value.line == text.count("\n", 0, text.index(marker)) + 1, str(err.value)
    assert err.value.file == "arm.yaml"


def test_observer_key_read():
    spec = loads(PLANAR2 + "stages:\n  observer: {gain: [40.0, 60.0], feed: true}\n", "a.yaml")
    assert spec.stages.observer.gain == (40.0, 60.0) and spec.stages.observer.feed
    spec = loads(PLANAR2 + "stages:\n  observer: {gain: 50}\n", "a.yaml")
    assert spec.stages.observer.gain == (50.0, 50.0) and not spec.stages.observer.feed


# ---------------------------------------------------------------- momentum_terms

@pytest.mark.parametrize("n, task", [(1, "planar"), (3, "planar_pose"), (4, "position"),
                                     (6, "pose"), (7, "pose")])
def test_momentum_passes_match_the_reference(n, task):
    """dynamics.momentum on random arms (prismatic joints among them): p = I·qd and Cᵀ·qd
    against the reference's I (link by link) and Christoffel C, transposed."""
    import casadi as cs

    rng = np.random.default_rng(n * 7 + len(task))
    md = random_model(rng, n, task)
    q, qd = cs.SX.sym("q", n), cs.SX.sym("qd", n)
    fn = cs.Function("m", [q, qd], list(dynamics.momentum(Arm(md, q), qd)))
    for qn, qdn in states(rng, n):
        p, ct = (np.array(x).ravel() for x in fn(qn, qdn))
        assert close(p, reference.mass_matrix(md, qn) @ qdn)
        assert close(ct, reference.coriolis_matrix(md, qn, qdn).T @ qdn)


@pytest.mark.parametrize("name", ["planar2", pytest.param("arm3_planar", marks=pytest.mark.slow),
                                  pytest.param("puma560", marks=pytest.mark.slow),
                                  pytest.param("panda", marks=pytest.mark.slow)])
def test_momentum_terms_in_c(name):
    """The committed C's momentum_terms: p and Cᵀ·qd − S − V (friction and gravity
    whatever gravity_compensation says) against the reference."""
    md = model_mod.build(spec_mod.load(ROOT / "specs" / f"{name}.yaml"))
    ctl = load(ROOT / "generated" / name)
    for q, qd in states(np.random.default_rng(23), md.n, count=8):
        p, rate, status = ctl.momentum_terms.call(q, qd)
        assert status == 0
        assert close(p, reference.mass_matrix(md, q) @ qd)
        assert close(rate, reference.coriolis_matrix(md, q, qd).T @ qd
                     - reference.gravity_torque(md, q) - reference.friction(md, qd))
    _, _, status = ctl.momentum_terms.call(np.full(md.n, np.nan), np.zeros(md.n))
    assert status == 1


# ---------------------------------------------------------------- C against refobserver

VARIANTS = {  # name: spec text (tests/support/steps.py's arms with an observer)
    # every stage beside it: the observer integrates the rate-limited torque
    "p2obs": PLANAR2 + stages_text() + "  observer: {gain: [50.0, 80.0]}\n",
    # redundant (m < n, the QR's singular rule), f_ext fed to the law
    "a3feed": ARM3 + stages_text(tank=None, tau=None) + "  observer: {gain: 30.0, feed: true}\n",
}


@pytest.fixture(scope="module")
def stepped(tmp_path_factory):
    folder = tmp_path_factory.mktemp("observed")
    out = {}
    for name, text in VARIANTS.items():
        text = re.sub(r"^name: .*$", f"name: {name}", text, count=1, flags=re.M)
        (folder / f"{name}.yaml").write_text(text)
        out[name] = Stepped(folder / f"{name}.yaml", folder / name)
    return out


def _close(a, b):
    a, b = np.ravel(a).astype(float), np.ravel(b).astype(float)
    return bool(np.abs(a - b).max(initial=0.0) <= RTOL * max(np.abs(b).max(initial=0.0), 1.0))


def run_trace(arm, ref, rng, steps, bad=0.03, source=trace):
    """The C and ``ref`` over one trace (tests/support/steps.py's ``trace``, or a closed loop,
    observers.closed_trace, which gets the C's torque back): statuses equal, tau, tau_ext,
    f_ext and every field within RTOL on every tick, the state finite after a bad input;
    now and then an observer field of both states corrupted (BAD_STATE) and step_init
    recovering them. Returns ({status: count}, the largest |tau_ext| seen)."""
    ctl = arm.ctl
    q0 = next(source(arm, np.random.default_rng(rng.integers(1 << 30)), 1, 0.0))[1]["q"]
    state = ctl.step_init(q0)
    rstate, _ = ref.init(q0)
    counts, biggest = {}, 0.0
    ticks = source(arm, rng, steps, bad)
    item, k = next(ticks), 0
    while item is not None:
        dt, values, kind = item
        if rng.random() < 0.003:
            name = OBSERVER_FIELDS[rng.integers(len(OBSERVER_FIELDS))]
            value = 0.5 if name == "observer_valid" else np.nan
            arm.fields(state)[name].flat[0] = value
            rstate[name] = np.array(rstate[name], dtype=float)
            rstate[name].flat[0] = value
        tau, tau_ext, f_ext, status = ctl.step.call(
            state, dt, **{key: np.ravel(v) for key, v in values.items()})
        rtau, rstatus, rstate = ref.step(rstate, dt, **values)
        counts[status] = counts.get(status, 0) + 1
        assert status == rstatus, (k, kind, status, rstatus)
        assert _close(tau, rtau), (k, kind, tau, rtau)
        good = status != 12
        assert _close(tau_ext, rstate["observer_r"] if good else 0), (k, kind, tau_ext)
        assert _close(f_ext, rstate["observer_f"] if good else 0), (k, kind, f_ext)
        for name, v in arm.fields(state).items():
            if good:
                assert _close(v, rstate[name]), (k, kind, status, name, v, rstate[name])
        assert not good or np.all(np.isfinite(state)), (k, kind)
        biggest = max(biggest, np.abs(tau_ext).max())
        if not good and rng.random() < 0.3:  # step_init recovers a corrupted state
            q = values["q"] if np.all(np.isfinite(values["q"])) else q0
            state[:] = ctl.step_init(q)
            rstate, _ = ref.init(q)
        k += 1
        item = _send(ticks, tau)
    return counts, biggest


def _send(ticks, tau):
    try:
        return ticks.send(tau)
    except StopIteration:
        return None


@pytest.mark.slow  # compiles both variants, long traces
@pytest.mark.parametrize("ticks", [1000, pytest.param(10_000, marks=pytest.mark.campaign)])
def test_trace_against_refobserver(stepped, ticks):
    """Planar2 with every stage and a per-joint gain; the law is the C's stateless
    impedance (tests/law/test_law.py checks it against the reference), the observer
    refobserver's: p, Cᵀ·qd, S, V from the reference's algorithms (about 8 ms a tick in
    numpy: 10^4 ticks in the slow tier)."""
    arm = stepped["p2obs"]
    counts, biggest = run_trace(arm, arm.compiled_law(), np.random.default_rng(23), ticks)
    assert counts.get(0, 0) + counts.get(9, 0) + counts.get(10, 0) > 0.8 * ticks, counts
    for code in (1, 11, 12):  # NONFINITE_INPUT, BAD_DT, BAD_STATE: bad inputs seen
        assert counts.get(code, 0) > 0, counts
    assert biggest > 1.0  # the traces are not physical: tau_ext is what the motion needs


@pytest.mark.slow
def test_redundant_fed_trace_through_the_reference_law(stepped):
    """The redundant arm with f_ext fed as F_int, in closed loop under a push (a fed law on
    made-up motion feeds its own torque back as an external one, without the arm's
    response that would balance it): 80 ticks through the reference's own impedance law
    (nothing of the C's in the reference), then 400 through the C's."""
    arm = stepped["a3feed"]
    assert "f_int" not in arm.names
    counts, biggest = run_trace(arm, arm.ref, np.random.default_rng(3), 80, 0.05,
                                obs_mod.closed_trace)
    assert counts.get(0, 0) + counts.get(10, 0) > 50, counts
    counts, biggest = run_trace(arm, arm.compiled_law(), np.random.default_rng(4), 400,
                                source=obs_mod.closed_trace)
    assert counts.get(0, 0) + counts.get(10, 0) > 300, counts
    assert 1.0 < biggest < 100.0, biggest  # the push's torque, and no runaway


@pytest.mark.slow  # the stepped fixture compiles both variants
def test_outputs_header_and_manifest(stepped):
    """The step's outputs after tau, in the prototype, the manifest and Python; the state
    fields; a held step keeps the estimate and restarts the integral."""
    arm = stepped["p2obs"]
    ctl, folder = arm.ctl, arm.ctl.folder
    entry = next(e for e in ctl.manifest["functions"] if e["law"] == "step")
    assert [o["name"] for o in entry["outputs"]] == ["tau", "tau_ext", "f_ext"]
    assert ctl.manifest["stages"]["observer"] == {"gain": [50.0, 80.0], "feed": False}
    names = [f["name"] for f in ctl.manifest["state"]["fields"]]
    assert [f for f in names if f.startswith("observer")] == list(OBSERVER_FIELDS)
    header = (folder / "p2obs.h").read_text()
    assert "double *tau, double *tau_ext, double *f_ext);" in header
    fed = stepped["a3feed"].ctl.manifest
    step = next(e for e in fed["functions"] if e["law"] == "step")
    assert "f_int" not in [a["name"] for a in step["inputs"]]
    # Python: the Stepper's outputs; a NaN qd holds: the estimate kept, the integral anew
    q = np.array([0.3, 1.2])
    stepper = ctl.stepper(q)
    x0 = reference.task_x(arm.model, q)
    for _ in range(3):
        tau, tau_ext, f_ext, status = stepper.step(1e-3, q, np.zeros(2), x0, np.zeros(2),
                                                   np.zeros(2))
        assert status in (0, 10) and tau_ext.shape == (2,) and f_ext.shape == (2,)
    kept = stepper["observer_r"]
    _, tau_ext, _, status = stepper.step(1e-3, q, [np.nan, 0.0], x0, np.zeros(2), np.zeros(2))
    assert status == 1 and np.array_equal(tau_ext, kept)
    assert stepper["observer_valid"][0] == 0


# ---------------------------------------------------------------- closed loop

T0 = 0.0505  # s, the push's start: mid-tick, so no tick sees it at its end point alone


def _push_run(arm_obs, plant_name, duration=T0 + 6 / GAIN):
    q0 = default_q_init(arm_obs.spec, arm_obs.model)
    sc = obs_mod.scenario(arm_obs, "push", q0, push_start=T0, push_width=10.0,
                          push_shape="rect")
    plant = (obs_mod.impgen_plant(arm_obs, sc) if plant_name == "impgen"
             else obs_mod.mujoco_plant(arm_obs, sc))
    return obs_mod.run(arm_obs, plant, sc, duration)


def check_push(run):
    """The constant push's estimate (1 %) and the step's time constant (5 %); returns the
    numbers."""
    assert set(run.status.astype(int)) == {0}
    assert np.abs(run.tau_ext[run.t < T0 - 1e-3]).max() < 1e-9  # nothing before the push
    late = run.t >= T0 + 5 / GAIN
    tau_err = np.abs(run.tau_ext[late] - run.truth[late]).max() / np.abs(run.truth[late]).max()
    f_err = np.abs(run.f_ext[late] - run.f[late]).max() / np.abs(run.f[late]).max()
    drift = np.abs(run.truth[late] - run.truth[late][0]).max() / np.abs(run.truth[late]).max()
    assert tau_err <= 0.01 and f_err <= 0.01, (tau_err, f_err)
    assert drift < 1e-3, drift  # the stiff target: the truth holds still
    taus = []
    for est, tru in ((run.tau_ext, run.truth), (run.f_ext, run.f)):
        u = tru[-1] / np.linalg.norm(tru[-1])
        e = 1 - (est @ u) / (tru[-1] @ u)  # the part of the step still to come
        sel = (run.t > T0 + 1e-3) & (e > 0.02) & (e < 0.8)
        taus.append(-1 / np.polyfit(run.t[sel], np.log(e[sel]), 1)[0])
    assert all(abs(t * GAIN - 1) <= 0.05 for t in taus), taus
    return tau_err, f_err, taus


class _Lazy(dict):
    """Variants compiled when first used: {key: Observed} from {key: (arm, options)}."""

    def __init__(self, folder, kinds):
        super().__init__()
        self.folder, self.kinds = folder, kinds

    def __missing__(self, key):
        arm, options = self.kinds[key]
        self[key] = Observed(self.folder, arm, **options)
        return self[key]


@pytest.fixture(scope="module")
def planar(tmp_path_factory):
    return _Lazy(tmp_path_factory.mktemp("planar-obs"), {
        "obs": ("planar2", {}), "feed": ("planar2", {"feed": True}),
        "soft": ("planar2", {"stiff": False}),
        "soft_feed": ("planar2", {"stiff": False, "feed": True})})


@pytest.mark.slow  # a closed-loop run
def test_planar2_push_impgen_plant(planar):
    check_push(_push_run(planar["obs"], "impgen"))


@pytest.mark.mujoco
def test_planar2_push_mujoco_xfrc(planar):
    check_push(_push_run(planar["obs"], "mujoco"))


def no_push_bound(run, dt=1.0 / RATE):
    """Per joint, the discretization's bound on |tau_ext| without an external torque:
    w_k − tau_ext = (∫β − dt·(β_(k−1) + β_k)/2)/dt (the torque is held, so only the
    trapezoid of β errs), at most (dt²/12)·max|β̈| by the trapezoid rule's error, and r is
    a convex combination of the w (r_0 = 0), so |r_k| ≤ max_j |w_j − tau_ext|. max|β̈| is
    taken from the ticks' second differences of β, doubled: they average β̈ over two
    ticks."""
    second = np.abs(np.diff(run.beta[1:], 2, axis=0)).max(axis=0) / dt ** 2
    return 2 * dt ** 2 / 12 * second + 1e-9


@pytest.mark.slow  # a closed-loop run
def test_planar2_no_push_below_the_bound(planar):
    """A step of X0 and no environment: the arm moves fast, β changes, no torque enters."""
    arm = planar["obs"]
    q0 = default_q_init(arm.spec, arm.model)
    sc = obs_mod.scenario(arm, "step", q0)
    run = obs_mod.run(arm, obs_mod.impgen_plant(arm, sc), sc, 0.5)
    bound = no_push_bound(run)
    assert np.all(np.abs(run.tau_ext) <= bound), (np.abs(run.tau_ext).max(axis=0), bound)
    assert np.abs(run.qd).max() > 0.5  # it did move


@pytest.mark.slow  # a closed-loop run
def test_planar2_unmodelled_friction_is_estimated(planar):
    """A plant with 0.3 N·m·s/rad more viscous friction per joint than the model: tau_ext
    is that friction torque −0.3·qd, through the observer's own filter, within the no-push
    bound (the friction is reported apart from the push's estimate)."""
    import dataclasses

    arm = planar["obs"]
    extra = 0.3
    plant_model = dataclasses.replace(arm.model, bodies=tuple(
        dataclasses.replace(b, viscous=b.viscous + extra) for b in arm.model.bodies))
    q0 = default_q_init(arm.spec, arm.model)
    sc = obs_mod.scenario(arm, "step", q0)
    run = obs_mod.run(arm, obs_mod.impgen_plant(arm, sc, model=plant_model), sc, 0.5)
    friction = -extra * run.qd
    a, want = -np.expm1(-GAIN / RATE), np.zeros_like(friction)
    for k in range(1, len(friction)):  # the tick's mean (trapezoid), filtered as the step does
        want[k] = want[k - 1] + a * (0.5 * (friction[k - 1] + friction[k]) - want[k - 1])
    err = np.abs(run.tau_ext - want).max(axis=0)
    assert np.all(err <= no_push_bound(run) + 1e-3 * np.abs(friction).max()), err
    assert np.abs(run.tau_ext).max() > 0.1  # the friction is there and seen


@pytest.mark.parametrize("sensed, fed", [pytest.param("soft", "soft_feed",
                                                      marks=pytest.mark.slow),
                                         ("obs", "feed")])
@pytest.mark.slow  # closed-loop runs
def test_planar2_wall_fed_estimate_as_sensed(planar, sensed, fed):
    """The wall scenario: the step fed its own f_ext (no sensor) ends at the contact force
    of the step given the wall's force as f_int, within 2 %; with the spec's own target
    (soft) and the stiff one."""
    runs = []
    for arm in (planar[sensed], planar[fed]):
        q0 = default_q_init(arm.spec, arm.model)
        sc = obs_mod.scenario(arm, "wall", q0)
        runs.append(obs_mod.run(arm, obs_mod.impgen_plant(arm, sc), sc, 1.2))
    sensed, fed = (r.f[-1] for r in runs)
    assert np.linalg.norm(sensed) > 5.0
    assert np.linalg.norm(fed - sensed) <= 0.02 * np.linalg.norm(sensed), (sensed, fed)


# ---------------------------------------------------------------- the larger arms (slow)

@pytest.fixture(scope="module")
def big(tmp_path_factory):
    return _Lazy(tmp_path_factory.mktemp("big-obs"), {
        "ur5": ("ur5", {}), "ur5_feed": ("ur5", {"feed": True}), "panda": ("panda", {})})


@pytest.mark.slow
@pytest.mark.parametrize("plant", ["impgen", pytest.param("mujoco", marks=pytest.mark.mujoco)])
@pytest.mark.parametrize("arm", ["ur5", "panda"])
def test_push_ur5_panda(big, arm, plant):
    """UR5 (square, pose, the LU kernel's Jacobian frame) and Panda (redundant, a posture
    impedance in the null space)."""
    check_push(_push_run(big[arm], plant))


@pytest.mark.slow
@pytest.mark.parametrize("plant", ["impgen", pytest.param("mujoco", marks=pytest.mark.mujoco)])
@pytest.mark.parametrize("arm", ["ur5", "panda"])
def test_no_push_ur5_panda(big, arm, plant):
    """No environment, a step of X0 (position and orientation): |tau_ext| under the bound;
    in MuJoCo plus 1e-6 of the torque (its model is the arm's with masses floored at 1e-9,
    impgen.sim.mjcf.realisable)."""
    arm = big[arm]
    sc = obs_mod.scenario(arm, "step", default_q_init(arm.spec, arm.model))
    run = obs_mod.run(arm, obs_mod.impgen_plant(arm, sc) if plant == "impgen"
                      else obs_mod.mujoco_plant(arm, sc), sc, 0.4)
    bound = no_push_bound(run) + (1e-6 * np.abs(run.beta).max() if plant == "mujoco" else 0)
    assert np.all(np.abs(run.tau_ext) <= bound), (np.abs(run.tau_ext).max(axis=0), bound)


@pytest.mark.slow
@pytest.mark.campaign  # planar2's wall pairs stay in make test
def test_ur5_wall_fed_estimate_as_sensed(big):
    runs = []
    for arm in (big["ur5"], big["ur5_feed"]):
        sc = obs_mod.scenario(arm, "wall", default_q_init(arm.spec, arm.model))
        runs.append(obs_mod.run(arm, obs_mod.impgen_plant(arm, sc), sc, 1.2))
    sensed, fed = (r.f[-1] for r in runs)
    assert np.linalg.norm(sensed) > 5.0
    assert np.linalg.norm(fed - sensed) <= 0.02 * np.linalg.norm(sensed), (sensed, fed)


@pytest.mark.slow
@pytest.mark.mujoco
def test_mujoco_unmodelled_friction(planar):
    """MuJoCo with 0.3 N·m·s/rad of joint damping the model lacks (qfrc_applied): tau_ext
    is that friction, filtered, as on impgen's plant."""
    arm, extra = planar["obs"], 0.3
    sc = obs_mod.scenario(arm, "step", default_q_init(arm.spec, arm.model))
    run = obs_mod.run(arm, obs_mod.mujoco_plant(arm, sc, extra_damping=extra), sc, 0.5)
    friction = -extra * run.qd
    a, want = -np.expm1(-GAIN / RATE), np.zeros_like(friction)
    for k in range(1, len(friction)):
        want[k] = want[k - 1] + a * (0.5 * (friction[k - 1] + friction[k]) - want[k - 1])
    err = np.abs(run.tau_ext - want).max(axis=0)
    assert np.all(err <= no_push_bound(run) + 1e-3 * np.abs(friction).max()), err


@pytest.mark.slow
@pytest.mark.campaign
def test_ur5_trace_against_refobserver(tmp_path):
    """A pose arm whose law solves J by the LU kernel in a link frame: 200 ticks (the
    reference's observer takes about 0.1 s a tick on the UR5)."""
    name, text = obs_mod.variant_text("ur5", gain=[40.0, 40.0, 50.0, 60.0, 60.0, 60.0],
                                      feed=True)
    text = text.replace("  max_dt: 0.01\n", stages_text(tank=None).split("\n", 1)[1])
    (tmp_path / f"{name}.yaml").write_text(text)
    arm = Stepped(tmp_path / f"{name}.yaml", tmp_path / name)
    counts, biggest = run_trace(arm, arm.compiled_law(), np.random.default_rng(9), 200,
                                source=obs_mod.closed_trace)
    assert counts.get(0, 0) + counts.get(10, 0) > 140, counts
    assert 1.0 < biggest < 100.0, biggest


# ---------------------------------------------------------------- the float step on the M4F

@pytest.mark.slow
def test_ur5_observer_step_on_the_m4f(tmp_path):
    """The float step with the observer (UR5) on the emulated M4F: tau, tau_ext, f_ext,
    the status and the whole state equal the host float build's bit for bit on every tick
    of a trace of good and bad inputs (why exactly: tests/firmware/test_embedded_budget.py); tau
    within the single build's bound of the double build's, tau_ext within 1e-5 of the
    torques |tau|∞ + |tau_ext|∞ (docs/precision.md); the
    instructions per tick that ran the law within 10 % of the budget recorded in
    tests/embedded_budget.json (step_m4f), the stack within 2 KiB."""
    import json

    from impgen.firmware.oncore import OnCore
    from impgen.pipeline import compile_spec

    budget = json.loads((ROOT / "tests" / "embedded_budget.json").read_text())
    name, text = obs_mod.variant_text("ur5")  # not fed: made-up motion (steps.trace)
    path = tmp_path / f"{name}.yaml"
    path.write_text(text)
    arm = Stepped(path, tmp_path / "double")
    compile_spec(path, tmp_path / "single", precision="single")
    single = load(tmp_path / "single")
    oncore = OnCore(tmp_path / "single", "m4f", tmp_path / "fw")
    entry = next(e for e in oncore.manifest["functions"] if e["law"] == "step")
    names = [a["name"] for a in entry["inputs"][1:]]
    q0 = next(trace(arm, np.random.default_rng(1), 1))[1]["q"].astype(np.float32)
    host, status = single.step_init.call(q0)
    assert status == 0
    core, dbl = host.copy(), arm.ctl.step_init(q0.astype(np.float64))
    counts, stack, worst, worst_ext = [], 0, 0.0, 0.0
    for k, (dt, values, kind) in enumerate(trace(arm, np.random.default_rng(6), 60, bad=0.1)):
        ins = {"dt": np.array([dt], np.float32),
               **{key: np.ravel(v).astype(np.float32) for key, v in values.items()}}
        *want, st_h = single.step.call(host, *[ins[n] for n in names])
        got = [np.zeros_like(w) for w in want]
        call = oncore.emulator.call(entry["name"], core, *[ins[n] for n in names], *got,
                                    result="int", measure=True)
        assert call.value == st_h, (k, kind, call.value, st_h)
        assert all(np.array_equal(g, w) for g, w in zip(got, want)), (k, kind)
        assert np.array_equal(core, host), (k, kind)
        tau_d, ext_d, _, st_d = arm.ctl.step.call(dbl, *[ins[n].astype(np.float64)
                                                          for n in names])
        assert st_d == st_h, (k, kind, st_d, st_h)
        scale = np.abs(tau_d).max() + 1e-3
        worst = max(worst, np.abs(want[0] - tau_d).max() / scale)
        worst_ext = max(worst_ext, np.abs(want[1] - ext_d).max()
                        / (scale + np.abs(ext_d).max()))
        if st_h in (0, 4, 10):
            counts.append(call.instructions)
        stack = max(stack, call.stack)
    assert worst <= 1e-4, worst
    assert worst_ext <= 1e-5, worst_ext  # docs/precision.md: relative to the torques
    median = float(np.median(counts))
    expected = budget["step_m4f"]["ur5_observer"]
    assert abs(median - expected) <= 0.10 * expected, (
        f"ur5 observer step: {median:.0f} instructions per tick on the M4F, budget {expected} "
        "(±10 %); if intended, record it in tests/embedded_budget.json")
    assert stack <= 2048, stack


@pytest.mark.slow  # the stepped fixture compiles both variants
def test_singular_j_gives_no_wrench(stepped):
    """planar2 stretched (q2 = 0, J singular): the step says SINGULAR, tau_ext is the
    estimate all the same, f_ext is 0 (no wrench explains it), as in the reference."""
    arm = stepped["p2obs"]
    q = np.array([0.3, 0.0])
    ref = arm.compiled_law()
    state, (rstate, _) = arm.ctl.step_init(q), ref.init(q)
    x0 = reference.task_x(arm.model, q)
    for qd in ([0.0, 0.0], [0.2, -0.1]):
        values = dict(q=q, qd=np.array(qd), x0=x0, v0=np.zeros(2), f_int=np.zeros(2))
        tau, tau_ext, f_ext, status = arm.ctl.step.call(state, 1e-3, **values)
        _, rstatus, rstate = ref.step(rstate, 1e-3, **values)
        assert status == rstatus == 4
    assert np.abs(tau_ext).max() > 1e-3 and np.array_equal(f_ext, np.zeros(2))
    assert _close(tau_ext, rstate["observer_r"]) and not rstate["observer_f"].any()
