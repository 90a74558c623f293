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

import numpy as np
import pytest

from support.steps import Stepped
from support.tanks import EXCESS, SPRINGS, TICKS, run, tank_spec

pytestmark = pytest.mark.cc
RUNS = 100  # per variant: 200 in all


class _Arms(dict):
    """The springs' variants (and "none", without a tank), compiled when first asked for."""

    def __init__(self, folder):
        super().__init__()
        self.folder = folder

    def __missing__(self, name):
        path = (tank_spec(self.folder, "tank_none", "affine", tank=None) if name == "none"
                else tank_spec(self.folder, f"tank_{name}", name))
        arm = self[name] = Stepped(path, self.folder / name)
        return arm


@pytest.fixture(scope="module")
def arms(tmp_path_factory):
    return _Arms(tmp_path_factory.mktemp("tank"))


@pytest.mark.slow  # many runs of the step
@pytest.mark.parametrize("spring", list(SPRINGS))
def test_the_tank_keeps_the_target_passive(arms, spring):
    arm, stiffness = arms[spring], SPRINGS[spring][1]
    rng = np.random.default_rng(len(spring))
    worst, limited = -np.inf, 0
    for i in range(RUNS):
        w, n = run(arm, rng, TICKS, stiffness, pump=i % 2 == 1)
        worst, limited = max(worst, w), limited + n
    assert worst <= EXCESS, worst
    assert limited > RUNS * TICKS // 20, limited  # the tank did limit, often


@pytest.mark.slow
def test_without_the_tank_the_pump_grows_the_energy(arms):
    """The same pump on the same target without energy_tank: from |e| ≤ 1 mm the energy
    grows more than a hundredfold before 2000 ticks (or it leaves the workspace)."""
    worst, _ = run(arms["none"], np.random.default_rng(9), 2000, SPRINGS["affine"][1],
                   pump=True, size=1e-3)
    assert worst > 100.0, worst


# ur5_nonlinear's spring and damper (specs/ur5_nonlinear.yaml)
UR5_M = np.array([5.0, 5.0, 5.0, 0.5, 0.5, 0.5])
UR5_B = np.array([80.0, 80.0, 80.0, 4.0, 4.0, 4.0])


def _ur5_spring(e, k):
    """(P, ∂P/∂e) of ur5_nonlinear's potential."""
    P = k * (0.5 * (200 * e[0] ** 2 + 200 * e[1] ** 2 + 2000 * e[2] ** 2)
             + 20000 * (e[0] ** 4 + e[1] ** 4) + 20 * (e[3] ** 2 + e[4] ** 2 + e[5] ** 2))
    g = k * np.array([200 * e[0] + 80000 * e[0] ** 3, 200 * e[1] + 80000 * e[1] ** 3,
                      2000 * e[2], 40 * e[3], 40 * e[4], 40 * e[5]])
    return P, g


def _rot(w):
    """Rotation matrix of the rotation vector w (Rodrigues)."""
    a = np.linalg.norm(w)
    K = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    if a < 1e-12:
        return np.eye(3) + K
    return np.eye(3) + np.sin(a) / a * K + (1 - np.cos(a)) / a ** 2 * K @ K


def _quat_rot(u):
    w, x, y, z = u
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _vee(R):
    """Rotation vector of R (away from 180 degrees)."""
    c = np.clip((np.trace(R) - 1) / 2, -1, 1)
    a = np.arccos(c)
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return v * (0.5 if a < 1e-8 else a / (2 * np.sin(a)))


def _ur5_ik(ctl, q, p_goal, R_goal):
    """q with the tool at (p_goal, R_goal): Newton on the geometric Jacobian, to 1e-14."""
    for _ in range(30):
        x = ctl.endpoint(q, np.zeros(6))[0]
        r = np.concatenate([p_goal - x[:3], _vee(R_goal @ _quat_rot(x[3:]).T)])
        if np.abs(r).max() < 1e-14:
            return q
        q = q + np.linalg.solve(ctl.jacobian(q), r)
    raise AssertionError(f"no inverse kinematics: residual {np.abs(r).max():.3g}")


@pytest.mark.slow
def test_the_tank_keeps_ur5_nonlinear_passive():
    """ur5_nonlinear (committed, with its tank): its quartic target integrated by RK4 on
    40 substeps a tick, the arm placed by inverse kinematics where the target is, X0 fixed;
    random k requests and the pump. The refill credits the translational damper only (the
    orientation's ∫ω dt is not measured): H + T still never rises above its start."""
    from support.cases import ROOT
    from impgen import load

    ctl = load(ROOT / "generated" / "ur5_nonlinear")
    tank = ctl.manifest["stages"]["energy_tank"]
    fields = {f["name"]: f["offset"] for f in ctl.manifest["state"]["fields"]}
    q_home = np.array([0.3, -1.2, 1.5, -1.8, -1.5, 0.4])
    x_home = ctl.endpoint(q_home, np.zeros(6))[0]
    p0, R0 = x_home[:3], _quat_rot(x_home[3:])
    rng, worst, limited = np.random.default_rng(11), -np.inf, 0

    def accel(e, v, k):
        return (_ur5_spring(e, k)[1] - UR5_B * v) / UR5_M

    for run_ in range(4):
        e = np.concatenate([rng.uniform(-0.1, 0.1, 2), rng.choice([-1, 1], 1)
                            * rng.uniform(0.06, 0.1, 1), rng.uniform(-0.05, 0.05, 3)])
        v = rng.uniform(-0.3, 0.3, 6)  # P 4 to 10 J at k = 1 (the stiff z): the tank limits
        q = _ur5_ik(ctl, q_home, p0 - e[:3], _rot(-e[3:]) @ R0)
        state = ctl.step_init(q)
        H = lambda e, v, k: 0.5 * UR5_M @ (v * v) + _ur5_spring(e, k)[0]  # noqa: E731
        budget = H(e, v, state[fields["c"]]) + state[fields["tank_energy"]]
        request, dt = 1.0, 1e-3
        for _ in range(100):
            q = _ur5_ik(ctl, q, p0 - e[:3], _rot(-e[3:]) @ R0)
            qd = np.linalg.solve(ctl.jacobian(q), v)
            if run_ % 2:
                request = 2.0 if e @ v > 0 else 0.1
            elif rng.random() < 0.2:
                request = rng.uniform(0.1, 2.0)
            _, status = ctl.step.call(state, dt, q, qd, x_home, np.zeros(6), np.zeros(6),
                                      [request])
            assert status in (0, 9, 10), status
            limited += status == 9
            k, T = state[fields["c"]], state[fields["tank_energy"]]
            assert tank["min"] <= T <= tank["max"]
            worst = max(worst, (H(e, v, k) + T - budget) / budget)
            dt = rng.uniform(0.5e-3, 1.5e-3)
            h = dt / 40
            for _ in range(40):  # RK4 on (e, ṽ): de/dt = −ṽ
                k1e, k1v = -v, accel(e, v, k)
                k2e, k2v = -(v + h / 2 * k1v), accel(e + h / 2 * k1e, v + h / 2 * k1v, k)
                k3e, k3v = -(v + h / 2 * k2v), accel(e + h / 2 * k2e, v + h / 2 * k2v, k)
                k4e, k4v = -(v + h * k3v), accel(e + h * k3e, v + h * k3v, k)
                e = e + h / 6 * (k1e + 2 * k2e + 2 * k3e + k4e)
                v = v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    assert worst <= EXCESS, worst
    assert limited > 10, limited
