"""Trajectories given as samples (impgen.sim.trajectory, ``impgen simulate --trajectory``) and
the scenario flags.

Measures and tolerances:
- planar2's target is M = 1.5 kg, B = 20 N·s/m, K = 400 N/m per axis, so the task error
  e = X0 − X of a ramp X0 = X_start + v·t from rest obeys M·ë + B·ė + K·e = c with
  e(0) = 0, ė(0) = v and c = B·v without V0 (the steady lag B·v/K) or c = 0 with V0 = v;
  :func:`ramp_error` is its closed form. In continuous control (rate 0) the arm follows the
  target to RK4 truncation (test_simulate.py: ~1e-10 of the excursion); measured 1.8e-12 m
  against the closed form, 7e-10 of the 2.5 mm lag; asserted 1e-6 of the lag, the suite's
  continuous tolerance. At 1 kHz the hold adds about (T/2)·|v| (docs/simulate.md: the
  distance moved in half a period); measured 9.8e-6 m against (T/2)·|v| = 2.7e-5 m,
  asserted (T/2)·|v|.
- A constant f_ext = F on a constant X0: M·d̈ + B·ḋ + K·d = F for d = X − X0, at rest at
  the start; its closed form, and at the end (e^(−B/2M·2 s) = 2e-6 of the transient left)
  the static deflection K⁻¹·F; same 1e-6 relative in continuous control.
- Interpolation is checked against np.interp and a hand-written slerp to rounding (1e-15
  relative, a few operations on numbers of order one).
"""

import csv

import numpy as np
import pytest

from impgen import ImpgenError, pipeline
from impgen.verify import reference
from impgen.__main__ import main
from impgen.contracts import Task
from impgen.arm.geometry import expm, quaternion
from impgen.sim import Trajectory, default_q_init, read_trajectory, simulate
from impgen.sim.trajectory import Sampled

from support.cases import ROOT  # noqa: E402

pytestmark = pytest.mark.cc
PLANAR2, UR5 = ROOT / "specs" / "planar2.yaml", ROOT / "specs" / "ur5.yaml"
EXAMPLE = ROOT / "examples" / "trajectory_planar2.csv"
M, B, K = 1.5, 20.0, 400.0  # planar2's target, per axis
CONTINUOUS_RTOL = 1e-6


def start(spec_path):
    """(q_init, tool position, orientation) of the default start of ``spec_path``."""
    spec, model = pipeline.check(spec_path)
    q = default_q_init(spec, model)
    frame = reference.tool_frame(model, q)
    return q, frame[:3, 3], frame[:3, :3]


def ramp_error(t, v, c, e0=0.0):
    """e(t) of M·ë + B·ė + K·e = c, e(0) = e0, ė(0) = v (per axis; underdamped)."""
    t = np.asarray(t)[:, None]
    sigma = B / (2 * M)
    wd = np.sqrt(K / M - sigma ** 2)
    ess = np.asarray(c) / K
    a = e0 - ess
    b = (np.asarray(v) + sigma * a) / wd
    return ess + np.exp(-sigma * t) * (a * np.cos(wd * t) + b * np.sin(wd * t))


def write(path, text):
    path.write_text(text)
    return path


def quat_mul(a, b):
    """Hamilton product a⊗b of quaternions (w, x, y, z), written out."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw])


# --- reading and interpolation (no simulation) ---------------------------------------------

def test_read_and_interpolate_planar(tmp_path):
    path = write(tmp_path / "a.csv", "# a comment\n t , y, x ,vx,vy\n\n0, 2, 1, 0.5, 0\n"
                 "0.5, 2, 3, -1, 4\n2.0, 0, 3, 0, 0\n")
    tr = read_trajectory(path, Task.PLANAR)
    assert tr.t.tolist() == [0.0, 0.5, 2.0] and tr.f_ext is None and tr.end == 2.0
    assert tr.x0.tolist() == [[1, 2], [3, 2], [3, 0]]  # columns in any order
    s = Sampled(Task.PLANAR, tr, np.array([9.0, 9.0, 0.7]), np.eye(3))
    for t in (-1.0, 0.0, 0.2, 0.5, 1.1, 2.0, 5.0):
        want = [np.interp(t, tr.t, tr.x0[:, j]) for j in range(2)]
        assert np.allclose(s.x0(t), want, rtol=1e-15, atol=1e-15)
        assert np.allclose(s.v0(t), [np.interp(t, tr.t, tr.v0[:, j]) for j in range(2)],
                           rtol=1e-15, atol=1e-15)
    assert s.x0(5.0).tolist() == [3.0, 0.0] and s.x0(-1.0).tolist() == [1.0, 2.0]  # held
    p, r = s.pose(0.2)
    assert p[2] == 0.7 and np.array_equal(r, np.eye(3))  # z and R stay the start's


def test_pose_slerp_by_hand(tmp_path):
    """The quaternion between two samples: the rotation by s·a about the axis u between
    them (slerp), written out as (cos(s·a/2), sin(s·a/2)·u) ⊗ q0; a second sample given
    in the other hemisphere (−q1, the same rotation) gives the same path."""
    r0 = expm(np.array([0.3, -0.2, 1.0]))
    u, a = np.array([0.0, 0.6, 0.8]), 0.9
    q0, q1 = quaternion(r0), quaternion(expm(a * u) @ r0)
    p0, p1 = np.array([0.1, 0.2, 0.3]), np.array([0.2, 0.0, 0.3])
    for sign in (1.0, -1.0):
        path = write(tmp_path / "pose.csv", "t,x,y,z,qw,qx,qy,qz\n" + "\n".join(
            ",".join(repr(float(v)) for v in row)
            for row in ([0.0, *p0, *q0], [2.0, *p1, *(sign * q1)])) + "\n")
        tr = read_trajectory(path, Task.POSE)
        s = Sampled(Task.POSE, tr, p0, r0)
        for t in (0.0, 0.5, 1.3, 2.0, 3.0):
            f = min(t / 2.0, 1.0)
            hand = quat_mul([np.cos(f * a / 2), *(np.sin(f * a / 2) * u)], q0)
            x = s.x0(t)
            assert np.allclose(x[3:], hand, rtol=0, atol=1e-15), (sign, t, x[3:], hand)
            assert np.allclose(x[:3], p0 + f * (p1 - p0), rtol=0, atol=1e-15)
            assert np.allclose(s.pose(t)[1], expm(f * a * u) @ r0, rtol=0, atol=1e-14)
        assert np.array_equal(s.v0(1.0), np.zeros(6))


def test_quaternions_normalised_within_the_tolerance(tmp_path):
    path = write(tmp_path / "q.csv", "t,x,y,z,qw,qx,qy,qz\n0,0,0,0,1.0005,0,0,0\n")
    assert read_trajectory(path, Task.POSE).x0[0, 3:].tolist() == [1.0, 0.0, 0.0, 0.0]


@pytest.mark.parametrize("text,line,message", [
    ("", None, "empty; expected a header row (t, x, y"),
    ("t,x,y\n", 1, "a header but no samples"),
    ("t,x\n0,1\n", 1, "missing column y (a planar trajectory needs t, x, y)"),
    ("x,y\n0,1\n", 1, "missing column t"),
    ("t,x,y,z\n0,1,2,3\n", 1, "unknown column 'z' for a planar task; the columns are t, x, "
     "y (X0), optionally vx, vy (V0) and fx, fy (f_ext)"),
    ("t,x,x,y\n0,1,1,2\n", 1, "column 'x' appears twice"),
    ("t,x,y,vx\n0,1,2,3\n", 1, "V0 needs all of vx, vy, or none (got vx)"),
    ("t,x,y,fy\n0,1,2,3\n", 1, "f_ext needs all of fx, fy, or none (got fy)"),
    ("t,x,y\n0,1,2\n1,1\n", 3, "2 values, but the header (line 1) has 3 columns"),
    ("t,x,y\n0,1,2\n\n# c\n1,1,abc\n", 5, "column y: 'abc' is not a number"),
    ("t,x,y\n0,1,nan\n", 2, "column y: nan is not finite"),
    ("t,x,y\n0,1,2\n1,1,2\n1,1,2\n", 4, "t = 1 s is not after the previous sample's 1 s"),
    ("t,x,y\n0,1,2\n-1,1,2\n", 3, "t = -1 s is not after"),
])
def test_csv_errors_name_file_and_line(tmp_path, text, line, message):
    path = write(tmp_path / "bad.csv", text)
    with pytest.raises(ImpgenError) as exc:
        read_trajectory(path, Task.PLANAR)
    where = f"{path}:{line}: " if line else f"{path}: "
    assert str(exc.value).startswith(where) and message in str(exc.value), str(exc.value)


def test_pose_csv_errors(tmp_path):
    path = write(tmp_path / "q.csv", "t,x,y,z,qw,qx,qy,qz\n0,0,0,0,1,0,0,0\n1,0,0,0,0.5,0,0,0\n")
    with pytest.raises(ImpgenError, match=r"q\.csv:3: the quaternion \(qw, qx, qy, qz\) has "
                                          r"norm 0\.5; it must be a unit quaternion"):
        read_trajectory(path, Task.POSE)
    path = write(tmp_path / "p.csv", "t,x,y,z,phi\n0,0,0,0,1\n")
    with pytest.raises(ImpgenError, match=r"p\.csv:1: unknown column 'phi' for a pose task"):
        read_trajectory(path, Task.POSE)


def test_array_errors():
    with pytest.raises(ImpgenError, match="x0 must be 2x2 .* got shape \\(2, 3\\)"):
        Trajectory([0.0, 1.0], np.zeros((2, 3))).checked(Task.PLANAR)
    with pytest.raises(ImpgenError, match="trajectory, sample 1: t = 0 s is not after"):
        Trajectory([0.0, 0.0], np.zeros((2, 2))).checked(Task.PLANAR)
    with pytest.raises(ImpgenError, match="sample 0: f_ext value inf is not finite"):
        Trajectory([0.0], np.zeros((1, 2)), f_ext=[[np.inf, 0]]).checked(Task.PLANAR)
    with pytest.raises(ImpgenError, match="no samples"):
        Trajectory([], np.zeros((0, 2))).checked(Task.PLANAR)


@pytest.mark.slow  # fifteen refused simulate commands, each reading the spec first
def test_cli_errors_are_one_line(tmp_path, capsys):
    """Bad files, flags and combinations: exit 2 and one 'error:' line, before any run."""
    good = write(tmp_path / "good.csv", "t,x,y\n0,0.36,-0.52\n1,0.37,-0.52\n")
    once = write(tmp_path / "once.csv", "t,x,y\n0,0.36,-0.52\n")
    bad = write(tmp_path / "bad.csv", "t,x,y\n0,0.36,-0.52\n1,0.37\n")
    base = ["simulate", str(PLANAR2), "--duration", "0.01"]
    for extra, message in (
            (["--trajectory", str(bad)], f"error: {bad}:3: 2 values, but the header"),
            (["--trajectory", str(tmp_path / "none.csv")], "No such file"),
            (["--trajectory", str(good), "--scenario", "step"], "the step scenario moves X0 "
             "itself; with a trajectory the scenario is free, push or wall"),
            (["--trajectory", str(good), "--offset", "0.1,0"], "--offset applies to the step, "
             "trajectory and pump scenarios only, not here with --trajectory (it gives X0)"),
            (["--scenario", "wall", "--trajectory", str(good), "--wall-depth", "0.1"],
             "--wall-depth applies to the wall and pump_wall scenarios only, not here with "
             "--trajectory"),
            (["--wall-gap", "0.1"], "--wall-gap applies to the wall and pump_wall scenarios "
             "only, not here (scenario step)"),
            (["--scenario", "wall", "--wall-stiffness", "0"],
             "k_wall (the wall stiffness) must be positive (N/m), not 0"),
            (["--scenario", "wall", "--wall-damping", "-1"],
             "b_wall (the wall damping) must be >= 0 (N*s/m), not -1"),
            (["--scenario", "wall", "--wall-gap", "-0.01"],
             "wall_gap must be a distance >= 0 (m), not -0.01"),
            (["--offset", "1,2,3,4"], "offset must be 2 or 3 finite numbers (m)"),
            (["--scenario", "push", "--push", "-5"], "push must be 2 finite numbers"),
            (["--offset", "nan,0"], "offset must be 2 or 3 finite numbers")):
        code = main([*base, *extra])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2, (extra, err)
        assert [e for e in err if e.startswith("error:")] == err[-1:] and message in err[-1], (
            extra, err)
    # one sample at t = 0 and no --duration: how long to run?
    assert main(["simulate", str(PLANAR2), "--trajectory", str(once)]) == 2
    assert (f"{once} ends at t = 0 s: give the duration of the run (--duration)"
            in capsys.readouterr().err)
    with pytest.raises(SystemExit) as exc:
        main([*base, "--offset", "1,a"])
    assert exc.value.code == 2
    assert "invalid comma-separated numbers value: '1,a'" in capsys.readouterr().err


# --- closed-loop runs ------------------------------------------------------------------------

@pytest.mark.slow  # two closed-loop runs
def test_constant_trajectory_is_the_step():
    """X0 held at the step's target from t = 0 is the step scenario: the same run."""
    offset = (0.03, -0.02, 0.0)
    q, p, _ = start(PLANAR2)
    step = simulate(PLANAR2, scenario="step", offset=offset, duration=0.4, rate=1000.0)
    x0 = p[:2] + np.asarray(offset[:2])
    traj = simulate(PLANAR2, trajectory=Trajectory([0.0, 0.4], [x0, x0]), rate=1000.0)
    assert traj.setup.scenario == "free" and traj.setup.duration == pytest.approx(0.4)
    assert np.array_equal(traj.arm.x0, step.arm.x0)
    for a, b in ((traj.arm.q, step.arm.q), (traj.arm.tau, step.arm.tau),
                 (traj.target.p, step.target.p), (traj.deviation.values, step.deviation.values)):
        assert np.array_equal(a, b)


@pytest.mark.slow
@pytest.mark.parametrize("given", [False, True])
def test_ramp_lag(given):
    """A ramp X0 = X_start + v·t: without V0 the lag settles at B·v/K (2.5 mm at 0.05 m/s);
    with V0 = v it decays to zero; the arm follows the closed form of the target."""
    q, p, _ = start(PLANAR2)
    v, T = np.array([0.05, -0.02]), 1.5
    tr = Trajectory([0.0, T], [p[:2], p[:2] + v * T], [v, v] if given else None)
    want_end = np.zeros(2) if given else B * v / K
    lag = ramp_error([T], v, B * v if not given else 0.0)[0]
    assert np.allclose(lag, want_end, rtol=0, atol=1e-4 * np.linalg.norm(B * v / K))
    for rate in (0.0, 1000.0):
        r = simulate(PLANAR2, trajectory=tr, rate=rate)
        closed = ramp_error(r.arm.t, v, 0.0 if given else B * v)
        arm, target = r.arm.x0 - r.arm.x, r.arm.x0 - r.target.x
        scale = np.linalg.norm(B * v / K)
        assert np.abs(target - closed).max() < CONTINUOUS_RTOL * scale
        miss = np.abs(arm - closed).max()
        if rate == 0:
            assert miss < CONTINUOUS_RTOL * scale, miss
        else:  # the hold: about the distance moved in half a period
            assert miss < 0.5 / rate * np.linalg.norm(v), miss
        assert np.array_equal(r.arm.v0, np.tile(v if given else np.zeros(2), (len(r.arm.t), 1)))


@pytest.mark.slow
def test_external_force_static_deflection():
    """f_ext = F from t = 0 on a held X0: X − X0 follows M·d̈ + B·ḋ + K·d = F to K⁻¹·F."""
    q, p, _ = start(PLANAR2)
    F = np.array([4.0, -6.0])
    tr = Trajectory([0.0, 2.0], [p[:2], p[:2]], f_ext=[F, F])
    r = simulate(PLANAR2, trajectory=tr, rate=0.0)
    d = r.arm.x - r.arm.x0
    closed = ramp_error(r.arm.t, np.zeros(2), F)
    scale = np.linalg.norm(F / K)
    assert np.abs(d - closed).max() < CONTINUOUS_RTOL * scale
    assert np.allclose(d[-1], F / K, rtol=0, atol=1e-5 * scale)  # 2e-6 of it still moving
    assert np.array_equal(r.arm.f_int[-1], F) and np.array_equal(r.target.f_int[-1], F)
    assert r.deviation.relative["position"] < CONTINUOUS_RTOL


@pytest.mark.slow
def test_wall_with_a_trajectory(capsys):
    """The wall's environment with X0 from a file: X0 held 2 cm beyond a wall 1 cm away
    (flags --wall-gap, --wall-stiffness) presses with K·k/(K + k)·depth."""
    q, p, _ = start(PLANAR2)
    gap, depth, k = 0.01, 0.02, 2000.0
    x0 = p[:2] - np.array([0.0, gap + depth])  # the wall's normal is +y: X0 along -y
    tr = Trajectory([0.0, 0.2, 1.5], [p[:2], x0, x0])
    r = simulate(PLANAR2, scenario="wall", trajectory=tr, rate=1000.0, wall_gap=gap,
                 k_wall=k)
    assert "a wall 0.01 m away" in r.setup.description and "k = 2000 N/m" in r.setup.description
    assert r.contact["static"] == pytest.approx(K * k / (K + k) * depth, rel=1e-9)
    assert r.contact["final"] == pytest.approx(r.contact["static"], rel=1e-3)


@pytest.mark.slow
def test_pose_trajectory_on_ur5():
    """ur5 follows a pose trajectory (position and a 0.4 rad turn, the second quaternion in
    the other hemisphere): the run's X0 is the slerp, and the deviation is the hold's."""
    q, p, r0 = start(UR5)
    u, a = np.array([0.0, 0.6, 0.8]), 0.4
    q0, q1 = quaternion(r0), quaternion(expm(a * u) @ r0)
    tr = Trajectory([0.0, 1.0], [np.r_[p, q0], np.r_[p + [0.02, -0.01, 0.01], -q1]])
    r = simulate(UR5, trajectory=tr, rate=1000.0, duration=1.2)
    for k in (0, 250, 700, 1000, 1200):
        f = min(r.arm.t[k], 1.0)
        hand = quat_mul([np.cos(f * a / 2), *(np.sin(f * a / 2) * u)], q0)
        assert np.allclose(r.arm.x0[k, 3:], hand, rtol=0, atol=1e-15)
    dev, pred = r.deviation.values, r.deviation.predicted
    for sl in (slice(0, 3), slice(3, 6)):
        worst = np.linalg.norm(pred[:, sl], axis=1).max()
        assert np.linalg.norm((dev - pred)[:, sl], axis=1).max() <= 0.10 * worst
    assert r.deviation.excursion["orientation"] == pytest.approx(a, rel=0.05)
    assert r.arm.status_counts.keys() == {0}


@pytest.mark.slow
def test_cli_example_and_csv_columns(tmp_path, capsys):
    """The shipped example through the CLI: its length is the run's, and the output CSV has
    X0, V0, X and the target's X, X0 being the file interpolated at the rows' times."""
    out = tmp_path / "run.csv"
    assert main(["simulate", str(PLANAR2), "--trajectory", str(EXAMPLE), "--csv",
                 str(out)]) == 0
    assert "scenario free (X0 from" in capsys.readouterr().out
    with open(out) as fh:
        rows = list(csv.reader(fh))
    head = rows[0]
    for name in ("x0_x", "x0_y", "v0_vx", "v0_vy", "x_x", "x_target_y", "f_int_fy"):
        assert name in head, name
    data = np.array(rows[1:], dtype=float)
    col = {n: data[:, i] for i, n in enumerate(head)}
    assert len(data) == 2001 and col["t"][-1] == pytest.approx(2.0)
    tr = read_trajectory(EXAMPLE, Task.PLANAR)
    for c, j in (("x", 0), ("y", 1)):
        assert np.allclose(col[f"x0_{c}"], np.interp(col["t"], tr.t, tr.x0[:, j]),
                           rtol=1e-15, atol=1e-15)
        assert np.abs(col[f"x_target_{c}"] - col[f"x_{c}"]).max() < 1e-4  # the hold's
    assert np.array_equal(col["v0_vx"], np.zeros(2001))
    # the f_ext ramp reaches the plant: the measured F_int is its interpolation
    assert np.allclose(col["f_int_fy"], np.interp(col["t"], tr.t, tr.f_ext[:, 1]),
                       rtol=1e-12, atol=1e-12)


@pytest.mark.slow
def test_scenario_flags_reach_the_run(tmp_path, capsys):
    """--offset (negative, without '='), --angle and the wall flags change the run."""
    q, p, _ = start(PLANAR2)
    out = tmp_path / "o.csv"
    assert main(["simulate", str(PLANAR2), "--duration", "0.05", "--offset", "-0.02,0.01",
                 "--csv", str(out)]) == 0
    assert "a step of X0 by [-0.02, 0.01] m" in capsys.readouterr().out
    with open(out) as fh:
        rows = list(csv.reader(fh))
    first = dict(zip(rows[0], map(float, rows[1])))
    assert first["x0_x"] == p[0] - 0.02 and first["x0_y"] == p[1] + 0.01
    assert main(["simulate", str(ROOT / "specs" / "puma560.yaml"), "--duration", "0.02",
                 "--angle", "-0.1", "--offset", "-0.01,-0.01,-0.01"]) == 0
    assert "by [-0.01, -0.01, -0.01] m and -0.1 rad" in capsys.readouterr().out
    assert main(["simulate", str(PLANAR2), "--scenario", "wall", "--duration", "0.02",
                 "--wall-gap", "0.05", "--wall-stiffness", "3000", "--wall-damping", "5",
                 "--wall-depth", "-0.01"]) == 0
    assert ("a wall 0.05 m away (normal [0.0, 1.0, 0.0], k = 3000 N/m, b = 5 N*s/m); X0 "
            "moves -0.01 m beyond it") in capsys.readouterr().out
    assert main(["simulate", str(PLANAR2), "--scenario", "push", "--duration", "0.02",
                 "--push", "-3,2"]) == 0
    assert "F_int = [-3.0, 2.0]" in capsys.readouterr().out
