"""The planar target of the energy-tank tests (tests/law/test_step_tank.py, which says what is
held and why; ``make bench-tank`` runs more of the same): its spec variants, the inverse
kinematics that places planar2 where the target is, the target's exact flow between
ticks, and one randomized run through the C step."""

import math

import numpy as np

from .specs import variant
from .steps import IMPEDANCE, stages_text

EXCESS = 1e-9  # relative (tests/law/test_step_tank.py says why)
TICKS = 100  # per run
L1, L2, MASS, X0 = 0.5, 0.4, 1.5, np.array([0.55, 0.35])

SPRINGS = {"affine": ("k*200*(e[0]**2 + e[1]**2)", lambda k: 400.0 * k),
           "square": ("k**2*200*(e[0]**2 + e[1]**2)", lambda k: 400.0 * k * k)}


def tank_spec(folder, name, spring, tank=(0.02, 0.005, 0.05), tau=0.02):
    """planar2 as ``name`` with commands k and b, M = MASS, B = 2·b, the potential of
    SPRINGS[spring] and the stages of :func:`stages_text` (``tank``: None leaves the tank
    out), written into ``folder``; returns its path."""
    return variant(folder, "planar2", name, [(IMPEDANCE, (
        "commands:\n  k: {default: 1.0, min: 0.1, max: 4.0}\n"
        "  b: {default: 1.0, min: 0.5, max: 2.0}\n"
        f"impedance:\n  M: {MASS}\n  B: \"2*b\"\n"
        f"  K: {{potential: \"{SPRINGS[spring][0]}\"}}\n"))],
        append=stages_text(tank=tank, rate=None, tau=tau, max_dt=None))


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
