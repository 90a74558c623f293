"""The energy tank keeps the target passive whatever the commands do (docs/conventions.md,
"The energy tank"): the target model M·dṽ/dt = F_K(e; c) − B·ṽ, de/dt = −ṽ (a free mass on
a spring and damper, X0 fixed), driven through the C step by an arm placed where the
target is (inverse kinematics: the C measures the target's e and ṽ) and integrated between
ticks with the parameters the step applied: exactly (the matrix exponential of the linear
system in closed form) for planar2,
by RK4 on fine substeps for the UR5's quartic spring.

The budget: H + T never exceeds H(0) + T(0) (nothing enters through the port here). It
is held to EXCESS = 1e-9 relative: the C computes H, ΔH and the refill in double from
states the inverse kinematics reproduces to about 1e-15, and every tick the refill is
below the damper's dissipation by ∫B·|ṽ − mean ṽ|² (Jensen), so only rounding could
show. T stays within [min, max] on every tick. Randomized switching runs (random
requests, and the pump: k raised at each displacement peak and lowered at each zero
crossing), RUNS of them in all, with the closed-form fraction (P affine in k) and the
bisection (k²). Without the tank, the same pump makes the energy grow."""

import math
import shutil

import numpy as np
import pytest

from steps import PLANAR2, IMPEDANCE, Stepped, stages_text

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
EXCESS = 1e-9
RUNS = 100  # per variant: 200 in all
TICKS = 100
L1, L2, MASS, X0 = 0.5, 0.4, 1.5, np.array([0.55, 0.35])

SPRINGS = {"affine": ("k*200*(e[0]**2 + e[1]**2)", lambda k: 400.0 * k),
           "square": ("k**2*200*(e[0]**2 + e[1]**2)", lambda k: 400.0 * k * k)}


def _spec(folder, name, spring, tank=(0.02, 0.005, 0.05), tau=0.02):
    text = PLANAR2.replace("name: planar2", f"name: {name}").replace(
        IMPEDANCE, "commands:\n  k: {default: 1.0, min: 0.1, max: 4.0}\n"
                   "  b: {default: 1.0, min: 0.5, max: 2.0}\n"
                   f"impedance:\n  M: {MASS}\n  B: \"2*b\"\n"
                   f"  K: {{potential: \"{SPRINGS[spring][0]}\"}}\n")
    path = folder / f"{name}.yaml"
    path.write_text(text + stages_text(tank=tank, rate=None, tau=tau, max_dt=None))
    return path


@pytest.fixture(scope="module")
def arms(tmp_path_factory):
    folder = tmp_path_factory.mktemp("tank")
    out = {s: Stepped(_spec(folder, f"tank_{s}", s), folder / s) for s in SPRINGS}
    out["none"] = Stepped(_spec(folder, "tank_none", "affine", tank=None), folder / "none")
    return out


def ik(x):
    """Joint positions of planar2 with its tool point at x (elbow up)."""
    c2 = (x @ x - L1 ** 2 - L2 ** 2) / (2 * L1 * L2)
    q2 = math.acos(c2)
    return np.array([math.atan2(x[1], x[0]) - math.atan2(L2 * math.sin(q2),
                                                         L1 + L2 * math.cos(q2)), q2])


def jacobian(q):
    s1, c1, s12, c12 = math.sin(q[0]), math.cos(q[0]), math.sin(q[0] + q[1]), math.cos(q[0] + q[1])
    return np.array([[-L1 * s1 - L2 * s12, -L2 * s12], [L1 * c1 + L2 * c12, L2 * c12]])


def flow(k, b, dt):
    """exp(A·dt) of one coordinate's (e, ṽ): A = [[0, −1], [k/M, −b/M]], in closed form
    (A² = tr·A − det·1, so exp(A·dt) = e^(tr·dt/2)·(ch·1 + sh·(A − tr/2·1)) with ch, sh the
    cosh and sinh/s of s = dt·√(tr²/4 − det), complex for an oscillator)."""
    A = np.array([[0.0, -1.0], [k / MASS, -b / MASS]])
    tr, det = A[0, 0] + A[1, 1], A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
    s = dt * np.sqrt(complex(tr * tr / 4 - det))
    ch, sh = np.cosh(s), (np.sinh(s) / s if abs(s) > 1e-8 else 1.0 + s * s / 6)
    return (math.exp(tr * dt / 2) * (ch * np.eye(2) + (sh * dt) * (A - tr / 2 * np.eye(2)))).real


def run(arm, rng, ticks, stiffness, pump, size=0.04):
    """One run from |e| up to ``size`` (m); returns (worst relative excess, TANK_LIMITED
    ticks)."""
    e, v = rng.uniform(-size, size, 2), rng.uniform(-7.5 * size, 7.5 * size, 2)
    state = arm.ctl.step_init(ik(X0 - e))
    f = arm.fields(state)
    tank = arm.spec.stages.energy_tank

    def H(e, v, k):
        return 0.5 * MASS * v @ v + 0.5 * stiffness(k) * e @ e

    T = f["tank_energy"][0] if tank else 0.0
    budget = H(e, v, f["c"][0]) + T
    worst, limited, dt, request = -np.inf, 0, 1e-3, np.array([1.0, 1.0])
    for _ in range(ticks):
        q = ik(X0 - e)
        if pump:  # k raised as |e| turns back at a peak (d|e|²/dt = −2e·ṽ < 0 from then
            # on), lowered as e passes zero: each swing adds ½·Δk'·|e|² without a tank
            request[0] = 4.0 if e @ v > 0 else 0.1
        elif rng.random() < 0.2:
            request = np.array([rng.uniform(0.1, 4.0), rng.uniform(0.5, 2.0)])
        tau, status = arm.ctl.step.call(state, dt, q, np.linalg.solve(jacobian(q), v), X0,
                                        np.zeros(2), np.zeros(2), request)
        assert status in (0, 9), status
        limited += status == 9
        k, b = f["c"]
        if tank:
            T = f["tank_energy"][0]
            assert tank.low <= T <= tank.high, T
        worst = max(worst, (H(e, v, k) + T - budget) / budget)
        dt = rng.uniform(0.5e-3, 1.5e-3)  # the next tick's, integrated now
        F = flow(stiffness(k), 2.0 * b, dt)  # each coordinate on its own (M, K, B ∝ 1)
        e, v = F[0, 0] * e + F[0, 1] * v, F[1, 0] * e + F[1, 1] * v
        if not tank and e @ e > 0.05 ** 2:  # the pump took it out of the workspace
            break
    return worst, limited


@pytest.mark.parametrize("spring", SPRINGS)
def test_the_tank_keeps_the_target_passive(arms, spring):
    arm, stiffness = arms[spring], SPRINGS[spring][1]
    rng = np.random.default_rng(len(spring))
    worst, limited = -np.inf, 0
    for i in range(RUNS):
        w, n = run(arm, rng, TICKS, stiffness, pump=i % 2 == 1)
        worst, limited = max(worst, w), limited + n
    assert worst <= EXCESS, worst
    assert limited > RUNS * TICKS // 20, limited  # the tank did limit, often


def test_without_the_tank_the_pump_grows_the_energy(arms):
    """The same pump on the same target without energy_tank: from |e| ≤ 1 mm the energy
    grows more than a hundredfold before 2000 ticks (or it leaves the workspace)."""
    worst, _ = run(arms["none"], np.random.default_rng(9), 2000, SPRINGS["affine"][1],
                   pump=True, size=1e-3)
    assert worst > 100.0, worst
