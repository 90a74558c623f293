"""impgen.analysis: mobility, apparent mass, stiffness, the two sweeps and ``impgen analyze``.

The symbolic path (what the command reports) is compared with :mod:`impgen.verify.reference`,
with the definition of W as an acceleration response, with hand-derived closed forms, and
the feasibility conditions with a brute-force non-negative least-squares fit. Tolerances:
1e-9 relative where two exact computations of the same number meet (rounding only);
Table 1 of the paper is printed to 3 decimals, so 1.5e-3 there.
"""

import dataclasses
import itertools
import json
import math

import numpy as np
import pytest

from impgen import analysis
from impgen.verify import reference
from impgen.__main__ import main
from impgen.arm.geometry import wrap
from impgen.arm.model import rot_z, transform
from impgen.pipeline import check
from support.arms import random_model

from support.cases import ROOT, close  # noqa: E402
TASKS = ("planar", "planar_pose", "position", "pose")
SQRT18 = 3 * math.sqrt(2)  # Fig. 2's end-point height above the shoulder (see below)


class _Arms(dict):
    """(model, Evaluator) of an example spec by name, built on first use."""

    def __missing__(self, name):
        _, model = check(ROOT / "specs" / f"{name}.yaml")
        self[name] = (model, analysis.Evaluator(model))
        return self[name]


@pytest.fixture(scope="module")
def arms():
    """(model, Evaluator) of each example spec, by name (the quick tier builds no Puma)."""
    return _Arms()


def ref_mobility(model, q):
    J = reference.jacobian(model, q)
    return J @ np.linalg.solve(reference.mass_matrix(model, q), J.T)


# ---------------------------------------------------------------- mobility and masses

@pytest.mark.parametrize("task", TASKS)
def test_mobility_matches_reference_on_random_arms(task):
    rng = np.random.default_rng(11)
    for n in (1, 2, 3, 5):
        model = random_model(rng, n, task)
        ev = analysis.Evaluator(model)
        for _ in range(3):
            q = rng.uniform(-np.pi, np.pi, n)
            res = analysis.analyze(model, q, ev=ev)
            W = ref_mobility(model, q)
            assert close(res["mobility"], W)
            d = np.diag(W)
            finite = d > 1e-12 * np.trace(W)  # a joint-less direction (e.g. 1 prismatic)
            assert close(res["effective_mass"][finite], 1 / d[finite])
            assert np.all(np.isinf(res["effective_mass"][~finite]))
            J = reference.jacobian(model, q)
            expect = math.sqrt(np.linalg.det(J @ J.T)) if model.m <= n else 0.0
            assert close(res["manipulability"], expect, 1e-7)


@pytest.mark.parametrize("name", ["planar2", "arm3_planar",
                                  pytest.param("puma560", marks=pytest.mark.slow)])
def test_mobility_is_the_acceleration_response_to_a_force_at_rest(arms, name):
    """W·F = end-point acceleration at zero velocity (Appendix II): difference the forward
    dynamics with F and with 0 (gravity and friction cancel; G = 0 at rest)."""
    model, ev = arms[name]
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = rng.uniform(-1.5, 1.5, model.n)
        zero, tau = np.zeros(model.n), rng.normal(size=model.n)
        J = reference.jacobian(model, q)
        base = reference.forward_dynamics(model, q, zero, tau, np.zeros(model.m))
        cols = [J @ (reference.forward_dynamics(model, q, zero, tau, f) - base)
                for f in np.eye(model.m)]
        assert close(analysis.analyze(model, q, ev=ev)["mobility"], np.array(cols).T, 1e-8)


def test_planar2_mobility_closed_form(arms):
    """Two uniform rods (planar2): I(q) and J(q) by hand, W = J·adj(I)·Jᵀ/det(I)."""
    model, ev = arms["planar2"]
    m1, L1, m2, L2 = 2.0, 0.5, 1.2, 0.4
    c1, c2, I1, I2 = L1 / 2, L2 / 2, m1 * L1 ** 2 / 12, m2 * L2 ** 2 / 12
    for q1, q2 in [(0.3, 1.2), (-2.0, 0.4), (1.0, -2.5), (0.0, math.pi / 2)]:
        a = I1 + m1 * c1 ** 2 + I2 + m2 * (L1 ** 2 + c2 ** 2 + 2 * L1 * c2 * math.cos(q2))
        b = I2 + m2 * (c2 ** 2 + L1 * c2 * math.cos(q2))
        d = I2 + m2 * c2 ** 2
        s1, c_1 = math.sin(q1), math.cos(q1)
        s12, c12 = math.sin(q1 + q2), math.cos(q1 + q2)
        J = np.array([[-L1 * s1 - L2 * s12, -L2 * s12], [L1 * c_1 + L2 * c12, L2 * c12]])
        Y = np.array([[d, -b], [-b, a]]) / (a * d - b * b)
        W = J @ Y @ J.T
        res = analysis.analyze(model, [q1, q2], ev=ev)
        assert close(res["mobility"], W)
        assert close(res["effective_mass"], [1 / W[0, 0], 1 / W[1, 1]])
        lam = np.linalg.eigvalsh(W)
        assert close(res["principal_masses"], 1 / lam)


def test_principal_axes_conventions(arms):
    model, ev = arms["arm3_planar"]
    rng = np.random.default_rng(5)
    for _ in range(5):
        res = analysis.analyze(model, rng.uniform(-2, 2, 3), ev=ev)
        W, M, D = res["mobility"], res["principal_masses"], res["principal_directions"]
        assert np.all(np.diff(M) <= 0)  # largest apparent mass first
        assert close(D @ D.T, np.eye(2))
        for mass, d in zip(M, D):
            assert close(W @ d, d / mass)
            assert close(analysis.effective_mass(W, d), mass)
            assert d[np.argmax(np.abs(d))] > 0
        assert close(res["gyration_axes"], np.sqrt(M))


def test_effective_mass_invariant_under_base_rotation(arms):
    """Rotating the base about z by β rotates W: the mass along R·u equals the mass along u."""
    model, ev = arms["arm3_planar"]
    rng = np.random.default_rng(7)
    for beta in (0.4, -2.2):
        first = model.bodies[0]
        turned = dataclasses.replace(model, bodies=(
            dataclasses.replace(first, origin=rot_z(beta) @ first.origin), *model.bodies[1:]))
        R = rot_z(beta)[:2, :2]
        ev2 = analysis.Evaluator(turned)
        q = rng.uniform(-2, 2, 3)
        a, b = analysis.analyze(model, q, ev=ev), analysis.analyze(turned, q, ev=ev2)
        assert close(b["mobility"], R @ a["mobility"] @ R.T)
        assert close(b["principal_masses"], a["principal_masses"])
        for u in rng.normal(size=(4, 2)):
            assert close(analysis.effective_mass(b["mobility"], R @ u),
                         analysis.effective_mass(a["mobility"], u))
        assert close(np.abs(b["principal_directions"] @ (R @ a["principal_directions"].T)),
                     np.eye(2), 1e-8)


def test_singular_arm_has_infinite_mass_and_condition(arms):
    model, ev = arms["planar2"]
    res = analysis.analyze(model, [0.3, 0.0], ev=ev)  # stretched out
    assert math.isinf(res["principal_masses"][0]) and math.isfinite(res["principal_masses"][1])
    assert math.isinf(res["condition_number"])
    assert abs(res["manipulability"]) < 1e-12


# ---------------------------------------------------------------- stiffness

def _spd(rng, n):
    A = rng.normal(size=(n, n))
    return A @ A.T + n * np.eye(n)


@pytest.mark.parametrize("name", ["planar2", pytest.param("puma560", marks=pytest.mark.slow)])
def test_square_stiffness_solves_Ko_equals_JtKxJ(arms, name):
    model, ev = arms[name]
    rng = np.random.default_rng(13)
    q, K_o = rng.uniform(-1, 1, model.n), _spd(rng, model.n)
    st = analysis.analyze(model, q, K_o, ev=ev)["stiffness"]
    J = reference.jacobian(model, q)
    assert close(J.T @ st["K"] @ J, K_o, 1e-8)
    assert close(st["compliance"] @ st["K"], np.eye(model.m), 1e-8)
    assert close(st["principal_stiffnesses"], np.linalg.eigvalsh(st["K"])[::-1], 1e-8)


def test_redundant_stiffness_is_the_minimum_energy_form(arms):
    """For m < n, dxᵀ·K_x·dx = min over J·dq = dx of dqᵀ·K_o·dq (the redundant joints
    settle); the minimiser from the KKT system."""
    model, ev = arms["arm3_planar"]
    rng = np.random.default_rng(17)
    q, K_o = rng.uniform(-1, 1, 3), _spd(rng, 3)
    st = analysis.analyze(model, q, K_o, ev=ev)["stiffness"]
    J = reference.jacobian(model, q)
    kkt = np.block([[K_o, J.T], [J, np.zeros((2, 2))]])
    for dx in rng.normal(size=(3, 2)):
        dq = np.linalg.solve(kkt, np.concatenate([np.zeros(3), dx]))[:3]
        assert close(dx @ st["K"] @ dx, dq @ K_o @ dq)
    assert close(st["compliance"], J @ np.linalg.solve(K_o, J.T))


def test_stiffness_with_more_task_coordinates_than_joints():
    """m > n (a 2-joint arm, task planar_pose): only the compliance exists."""
    model = random_model(np.random.default_rng(19), 2, "planar_pose", kinds="RR")
    q, K_o = np.array([0.4, 0.9]), np.diag([30.0, 12.0])
    st = analysis.analyze(model, q, K_o)["stiffness"]
    J = reference.jacobian(model, q)
    assert st["K"] is None
    assert close(st["compliance"], J @ np.linalg.solve(K_o, J.T))
    ks = st["principal_stiffnesses"]
    assert math.isinf(ks[0]) and np.all(np.isfinite(ks[1:]))


# ---------------------------------------------------------------- Fig. 2 and Table 1

TABLE1 = {90: (0.322, 1.823), 135: (0.568, 0.568), 180: (1.824, 0.323)}  # (X1, X2), kg


def test_table1_is_reproduced(arms):
    """Table 1: rods 3, 2, 1 m at 1 kg/m (shoulder to hand), end-point at (0, 3√2) m above
    the shoulder, elbow + branch; distal angles 90°, 135°, 180°. X2 is the radial
    direction (toward the shoulder), X1 the tangential one. At 135° the arm is
    q = (45°, 90°, 0°)."""
    model, ev = arms["arm3_planar"]
    phi = np.radians(sorted(TABLE1))
    sweep = analysis.redundancy_sweep(model, [0.0, SQRT18], phi, ev=ev)
    plus = sweep["branches"][0]
    assert plus["elbow"] == 1 and len(plus["phi"]) == 3
    assert close(sweep["radial"], [0, -1])
    for k, deg in enumerate(sorted(TABLE1)):
        x1, x2 = TABLE1[deg]
        assert abs(plus["tangential_mass"][k] - x1) < 1.5e-3
        assert abs(plus["radial_mass"][k] - x2) < 1.5e-3
        assert close(plus["effective_mass"][k], [plus["tangential_mass"][k],
                                                 plus["radial_mass"][k]])
    assert close(plus["q"][1], np.radians([45, 90, 0]), 1e-9)
    ratio = plus["radial_mass"][0] / plus["radial_mass"][2]
    assert 5.0 < ratio < 6.0  # "changes by almost a factor of six" over 90°


def test_radial_mass_changes_sixfold_over_ninety_degrees(arms):
    model, ev = arms["arm3_planar"]
    sweep = analysis.redundancy_sweep(model, [0.0, SQRT18], ev=ev)
    nr = sweep["ninety_degree_ratio"]
    assert 5.5 < nr["ratio"] < 6.5
    assert abs(abs(wrap(nr["phi"][1] - nr["phi"][0])) - math.pi / 2) < 1e-9
    for b in sweep["branches"]:
        assert len(b["phi"]) > 200


@pytest.mark.slow  # sweeps of four arms
def test_self_motion_keeps_the_end_point_on_random_planar_arms():
    rng = np.random.default_rng(23)
    for _ in range(4):
        model = random_model(rng, 3, "planar", kinds="RRR")
        x = reference.task_x(model, rng.uniform(-2, 2, 3))
        sweep = analysis.redundancy_sweep(model, x, np.radians(np.arange(-180, 180, 10.0)))
        count = 0
        for b in sweep["branches"]:
            for ph, q, mass in zip(b["phi"], b["q"], b["radial_mass"]):
                assert close(reference.task_x(model, q), x)
                T = reference.link_frames(model, q)[1] @ model.bodies[2].origin
                d = reference.tool_frame(model, q)[:2, 3] - T[:2, 3]
                assert abs(wrap(math.atan2(d[1], d[0]) - ph)) < 1e-9
                assert close(mass, analysis.effective_mass(ref_mobility(model, q),
                                                           sweep["radial"]))
                count += 1
        assert count > 0


# ---------------------------------------------------------------- Fig. 3 and Appendix III

def _nnls_residual(K_o, columns):
    """min ‖K_o − Σ g_i·A_i‖_F over g ≥ 0, by enumerating active sets (exact for the
    handful of columns here); returns (residual, g)."""
    A = np.array([c.ravel() for c in columns]).T
    b = K_o.ravel()
    best = (np.linalg.norm(b), np.zeros(len(columns)))
    for r in range(1, len(columns) + 1):
        for keep in itertools.combinations(range(len(columns)), r):
            g, *_ = np.linalg.lstsq(A[:, keep], b, rcond=None)
            if np.all(g >= -1e-12):
                full = np.zeros(len(columns))
                full[list(keep)] = g
                res = np.linalg.norm(A @ full - b)
                if res < best[0]:
                    best = (res, full)
    return best


def _actuator_columns(model, q):
    """Ks, Ke, Kt joint-stiffness patterns; b = ∂(absolute angle of link 2)/∂q from the
    reference's planar_pose Jacobian."""
    b = reference.jacobian(dataclasses.replace(model, task="planar_pose"), q)[2]
    return [np.diag([1.0, 0.0]), np.diag([0.0, 1.0]), np.outer(b, b)]


@pytest.mark.slow  # a grid of states, brute force
@pytest.mark.parametrize("which", ["planar2", "random"])
def test_feasibility_matches_brute_force(arms, which):
    if which == "planar2":
        model, ev = arms["planar2"]
    else:
        model = random_model(np.random.default_rng(29), 2, "planar", kinds="RR")
        ev = analysis.Evaluator(model)
    rng = np.random.default_rng(31)
    for Kx in (np.eye(2), _spd(rng, 2)):
        q1, q2 = np.linspace(-np.pi, np.pi, 13), np.linspace(-np.pi, np.pi, 25)
        res = analysis.feasibility(model, Kx, q1, q2, ev=ev)
        for i, j in itertools.product(range(len(q1)), range(len(q2))):
            q = np.array([q1[i], q2[j]])
            J = reference.jacobian(model, q)
            K_o = J.T @ Kx @ J
            resid, g = _nnls_residual(K_o, _actuator_columns(model, q))
            feasible = resid <= 1e-9 * np.linalg.norm(K_o)
            assert feasible == res["with_biarticular"]["feasible"][i, j]
            if feasible:
                wb = res["with_biarticular"]
                assert close([wb["Ks"][i, j], wb["Ke"][i, j], wb["Kt"][i, j]], g, 1e-7)
        cols = _actuator_columns(model, np.zeros(2))[:2]
        pts = res["without_biarticular"]["points"]
        for q in pts:  # on the curve: Ks, Ke alone fit exactly
            J = reference.jacobian(model, q)
            K_o = J.T @ Kx @ J
            assert _nnls_residual(K_o, cols)[0] <= 1e-7 * np.linalg.norm(K_o)
        for q in np.array(np.meshgrid(q1, q2)).reshape(2, -1).T:  # elsewhere: not
            if len(pts) and np.min(np.linalg.norm(pts - q, axis=1)) < 0.05:
                continue
            J = reference.jacobian(model, q)
            K_o = J.T @ Kx @ J
            assert _nnls_residual(K_o, cols)[0] > 1e-6 * np.linalg.norm(K_o)


@pytest.mark.slow  # a grid of states
def test_feasibility_regions_of_planar2_in_closed_form(arms):
    """L1 = 0.5, L2 = 0.4, K_x = k·1: with Kt, −L2/L1 ≤ cos q2 ≤ 0; without, cos q2 = −L2/L1;
    the same for every k > 0."""
    model, ev = arms["planar2"]
    grid = np.linspace(-np.pi, np.pi, 37)
    edge = math.acos(-0.4 / 0.5)
    for k in (1.0, 250.0):
        res = analysis.feasibility(model, k * np.eye(2), grid, grid, ev=ev)
        ranges = res["with_biarticular"]["elbow_ranges"]
        assert close(ranges, [[-edge, -math.pi / 2], [math.pi / 2, edge]], 1e-8)
        assert close(res["without_biarticular"]["elbow_angles"], [-edge, edge], 1e-8)
        assert np.all(res["without_biarticular"]["Ks"] > 0)
        if k == 1.0:
            first = res
    assert np.array_equal(first["with_biarticular"]["feasible"],
                          res["with_biarticular"]["feasible"])


def test_paper_statements_for_equal_links(arms):
    """Appendix III with L1 = L2 and the paper's ranges (shoulder 0–90°, elbow 0–180°):
    with biarticular actuators, isotropic stiffness for 90° ≤ elbow ≤ 180° (the paper's
    region R, 90° < θ2 − θ1 < 180°); without, only at elbow 180°, where the hand is at the
    shoulder (point p), with Ks = 0 and Ke = L²."""
    model, _ = arms["planar2"]
    equal = dataclasses.replace(model, tool=transform(xyz=(0.5, 0.0, 0.0)))
    q1, q2 = np.radians(np.linspace(0, 90, 10)), np.radians(np.linspace(0, 180, 37))
    res = analysis.feasibility(equal, np.eye(2), q1, q2)
    assert close(res["with_biarticular"]["elbow_ranges"], [[math.pi / 2, math.pi]], 1e-8)
    feasible = res["with_biarticular"]["feasible"]
    assert np.all(feasible[:, q2 >= math.pi / 2]) and not np.any(feasible[:, q2 < 1.5])
    without = res["without_biarticular"]
    assert close(without["elbow_angles"], [math.pi])
    assert len(without["points"]) == len(q1)
    for q in without["points"]:  # a touching zero is located to about √ε only
        assert np.linalg.norm(reference.task_x(equal, q)) < 1e-7
    assert np.all(np.abs(without["Ks"]) < 1e-12) and close(without["Ke"], np.full(len(q1), 0.25))


def test_actuator_split_inverts_actuator_stiffness():
    for signs in ((1, 1), (1, -1), (-1, -1)):
        K = analysis.actuator_stiffness(2.0, 3.0, 0.5, signs)
        assert close(analysis.actuator_split(K, signs), (2.0, 3.0, 0.5))
    assert close(analysis.actuator_stiffness(2.0, 3.0, 0.5), [[2.5, 0.5], [0.5, 3.5]])


# ---------------------------------------------------------------- command line

KEYS = {"mobility", "effective_mass", "principal_masses", "principal_directions",
        "gyration_axes", "stiffness", "manipulability", "condition_number"}


def run(capsys, *argv):
    status = main(["analyze", *argv])
    out = capsys.readouterr()
    return status, out.out, out.err


@pytest.mark.parametrize("spec, q, stiff", [
    ("planar2", "0.3,1.2", None), ("planar2", "0.3,0", "10,5"),
    ("arm3_planar", "45,90,0", "20"),
    pytest.param("puma560", "0,45,-135,0,45,0", "100,100,50,5,5,5", marks=pytest.mark.slow)])
def test_cli_json_keys(capsys, arms, spec, q, stiff):
    argv = [str(ROOT / "specs" / f"{spec}.yaml"), "--q", q, "--json"]
    argv += ["--deg"] if spec != "planar2" else []
    argv += ["--joint-stiffness", stiff] if stiff else []
    status, out, _ = run(capsys, *argv)
    assert status == 0
    data = json.loads(out)
    assert set(data) == KEYS
    model, ev = arms[spec]
    qv = np.array([float(v) for v in q.split(",")])
    qv = qv if spec == "planar2" else np.radians(qv)
    assert close(data["mobility"], ref_mobility(model, qv))
    assert (data["stiffness"] is None) == (stiff is None)
    if q == "0.3,0":  # singular: infinite values are null
        assert data["principal_masses"][0] is None and data["condition_number"] is None


def test_cli_text_and_errors(capsys):
    spec = str(ROOT / "specs" / "planar2.yaml")
    status, out, _ = run(capsys, spec, "--q=-0.3,1.2")
    assert status == 0 and "mobility W" in out and "condition number" in out
    assert run(capsys, spec)[0] == 2
    assert run(capsys, spec, "--q", "1,2,3")[0] == 2
    assert run(capsys, spec, "--q", "1,2", "--joint-stiffness", "1,2;3")[0] == 2
    assert run(capsys, spec, "--redundancy", "--x", "0,1")[0] == 2  # 2 joints, not 3
    assert run(capsys, str(ROOT / "specs" / "arm3_planar.yaml"), "--feasibility")[0] == 2


@pytest.mark.slow
def test_cli_matrices_as_simulate_spells_them(capsys):
    """--joint-stiffness and --kx take a number, a diagonal or n*n values row-major (as
    impgen simulate's --gain); rows separated by ';' give the same result with one warning
    line; a matrix that is not symmetric positive semidefinite is refused, naming the option."""
    spec = str(ROOT / "specs" / "planar2.yaml")
    base = [spec, "--q", "0.3,1.2", "--json"]
    status, out, err = run(capsys, *base, "--joint-stiffness", "10,2,2,5")
    assert status == 0 and err == ""
    assert json.loads(out)["stiffness"]["joint_stiffness"] == [[10, 2], [2, 5]]
    status, alias, err = run(capsys, *base, "--joint-stiffness", "10,2;2,5")
    assert status == 0 and alias == out
    assert err.count("\n") == 1 and err.startswith("warning: --joint-stiffness: rows ")
    for bad, message in (("10,2,3,5", "must be symmetric"),
                         ("-1", "must be positive semidefinite")):
        status, _, err = run(capsys, *base, "--joint-stiffness", bad)
        assert status == 2 and err.startswith(f"error: --joint-stiffness: {message}"), err
    status, _, err = run(capsys, spec, "--feasibility", "--grid", "5", "--kx", "1,2,2,1")
    assert status == 2 and err.startswith("error: --kx: must be positive semidefinite"), err
    status, out, _ = run(capsys, spec, "--feasibility", "--grid", "5", "--kx", "2,0,0,1",
                         "--json")
    assert status == 0 and json.loads(out) == json.loads(
        run(capsys, spec, "--feasibility", "--grid", "5", "--kx", "2,1", "--json")[1])


@pytest.mark.slow  # both sweeps
def test_cli_sweeps_json(capsys):
    status, out, _ = run(capsys, str(ROOT / "specs" / "arm3_planar.yaml"), "--redundancy",
                         "--x", f"0,{SQRT18}", "--phi-step", "5", "--json")
    assert status == 0
    data = json.loads(out)
    assert 5.0 < data["ninety_degree_ratio"]["ratio"] < 6.5
    status, out, _ = run(capsys, str(ROOT / "specs" / "planar2.yaml"), "--feasibility",
                         "--grid", "19", "--json")
    data = json.loads(out)
    assert status == 0 and len(data["with_biarticular"]["feasible"]) == 19


PNG = b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow  # matplotlib draws each
@pytest.mark.parametrize("spec, argv", [
    ("planar2", ["--q", "0.3,1.2"]), ("puma560", ["--q", "0,45,-135,0,45,0", "--deg"]),
    ("arm3_planar", ["--redundancy", "--x", f"0,{SQRT18}", "--phi-step", "5",
                     "--phi", "90,135,180"]),
    ("planar2", ["--feasibility", "--grid", "19"])])
def test_cli_plots(capsys, tmp_path, spec, argv):
    path = tmp_path / f"{spec}.png"
    status, out, _ = run(capsys, str(ROOT / "specs" / f"{spec}.yaml"), *argv,
                         "--plot", str(path))
    assert status == 0 and f"plot: {path}" in out
    assert path.read_bytes()[:8] == PNG and path.stat().st_size > 10_000


def _reach(ev):
    return np.linalg.norm(np.diff(ev.points(np.zeros(ev.model.n)), axis=1), axis=0).sum()


def _plots(arms, tmp_path):
    """(name, Figure, the arm's reach in m) of every plot kind on the example arms."""
    out = []
    for spec, q in (("planar2", [0.3, 1.2]), ("planar2", [0.3, 0.0]),  # regular, singular
                    ("puma560", np.radians([0, 45, -135, 0, 45, 0]))):
        model, ev = arms[spec]
        res = analysis.analyze(model, q, ev=ev)
        fig = analysis.plot_analysis(model, q, res, tmp_path / "a.png", ev)
        out.append((spec, fig, _reach(ev)))
    model, ev = arms["arm3_planar"]
    sweep = analysis.redundancy_sweep(model, [0.0, SQRT18], np.radians(np.arange(-180, 180, 5.0)),
                                      ev=ev)
    out.append(("redundancy", analysis.plot_redundancy(model, sweep, tmp_path / "r.png", ev),
                _reach(ev)))
    model, ev = arms["planar2"]
    grid = np.linspace(-np.pi, np.pi, 19)
    res = analysis.feasibility(model, np.eye(2), grid, grid, ev=ev)
    out.append(("feasibility", analysis.plot_feasibility(model, res, tmp_path / "f.png", ev),
                _reach(ev)))
    return out


@pytest.mark.slow  # draws every plot kind, the Puma's too
def test_plots_label_units_and_keep_legends_off_the_data(arms, tmp_path):
    """Every axis names its unit; every legend lies outside every axes' data area; the arm
    fills the view (even at a singularity, where a mass is infinite); the caller's backend
    and pyplot figures are untouched (each plot has its own Figure)."""
    import matplotlib
    import matplotlib.pyplot as plt

    backend, figures = matplotlib.get_backend(), plt.get_fignums()
    for name, fig, reach in _plots(arms, tmp_path):
        for ax in fig.axes:
            if ax.get_xlabel() == "base x (m)":  # the view is at most about the workspace
                assert max(np.ptp(ax.get_xlim()), np.ptp(ax.get_ylim())) < 2.5 * reach, name
            labels = [ax.get_xlabel(), ax.get_ylabel()]
            labels += [ax.get_zlabel()] if hasattr(ax, "get_zlabel") else []
            for label in labels:
                assert label.endswith(("(m)", "(kg)")) or "(deg" in label, (name, label)
        legends = fig.legends + [ax.get_legend() for ax in fig.axes if ax.get_legend()]
        assert legends, name
        for legend in legends:
            box = legend.get_window_extent()  # the saved layout
            for ax in fig.axes:
                assert not box.overlaps(ax.get_window_extent()), name
    assert matplotlib.get_backend() == backend and plt.get_fignums() == figures


def test_task_axis_names_and_mass_units_follow_the_task():
    """The text table's axis names and mass units per task (as the output always was)."""
    from impgen.analysis.report import axis_names, mass_units
    from impgen.contracts import Task

    assert {t: axis_names(t) for t in Task} == {
        Task.PLANAR: ("x", "y"), Task.PLANAR_POSE: ("x", "y", "phi"),
        Task.POSITION: ("x", "y", "z"), Task.POSE: ("x", "y", "z", "rx", "ry", "rz")}
    for t in Task:
        assert mass_units(t) == ["kg"] * t.linear + ["kg*m^2"] * t.angular


# ---------------------------------------------------------------- local stiffness of a nonlinear K

@pytest.mark.slow
def test_local_stiffness_of_nonlinear_specs(capsys):
    """∂F_K/∂e of planar2_nonlinear is 400·k_scale·sech²(400·k_scale·e/f_max) per axis (at
    e = 0: 400·k_scale·1), of ur5_nonlinear k_scale·diag(200 + 240000·e_x², 200 +
    240000·e_y², 2000, 40, 40, 40) (the Hessian of its P); X0 from reference.tool_frame.
    1e-12 relative: the same few operations, rounding only."""
    from impgen.arm.geometry import quaternion

    planar, ur5 = (str(ROOT / "specs" / f"{s}.yaml") for s in ("planar2_nonlinear",
                                                                  "ur5_nonlinear"))
    status, out, _ = run(capsys, planar, "--q", "0.3,1.2", "--json", "--command", "k_scale=2")
    local = json.loads(out)["local_stiffness"]
    assert status == 0 and local["form"] == "force" and local["symmetric"]
    assert local["commands"] == {"k_scale": 2.0, "f_max": 20.0}
    assert close(local["K"], 800 * np.eye(2), 1e-12) and local["e"] == [0.0, 0.0]
    _, model = check(planar)
    x = reference.tool_frame(model, np.array([0.3, 1.2]))[:3, 3]
    x0 = f"{float(x[0]) + 0.05!r},{float(x[1]) - 0.01!r}"
    status, out, _ = run(capsys, planar, "--q", "0.3,1.2", "--x0", x0, "--json",
                         "--command", "f_max=10")
    local = json.loads(out)["local_stiffness"]
    e = np.array(local["e"])
    assert close(e, [0.05, -0.01], 1e-9)
    assert close(local["K"], np.diag(400 / np.cosh(40 * e) ** 2), 1e-12)
    assert close(local["F_K"], 10 * np.tanh(40 * e), 1e-12)

    status, out, _ = run(capsys, ur5, "--q", "0,-1,1.5,0,1,0", "--json")
    local = json.loads(out)["local_stiffness"]
    assert status == 0 and local["form"] == "potential"
    assert close(local["K"], np.diag([200, 200, 2000, 40, 40, 40.0]), 1e-12)
    assert local["principal_stiffnesses"][0] == pytest.approx(2000, rel=1e-12)
    _, model = check(ur5)
    frame = reference.tool_frame(model, np.array([0, -1, 1.5, 0, 1, 0.0]))
    p = frame[:3, 3] + [0.02, -0.03, 0.01]
    x0 = ",".join(repr(float(v)) for v in [*p, *quaternion(frame[:3, :3])])
    status, out, _ = run(capsys, ur5, "--q", "0,-1,1.5,0,1,0", "--x0", x0, "--json",
                         "--command", "k_scale=0.5")
    local = json.loads(out)["local_stiffness"]
    e = np.array(local["e"])
    assert close(e[:3], [0.02, -0.03, 0.01], 1e-9) and np.abs(e[3:]).max() < 1e-12
    want = 0.5 * np.diag([200 + 240000 * e[0] ** 2, 200 + 240000 * e[1] ** 2, 2000, 40, 40, 40])
    assert close(local["K"], want, 1e-12)
    status, out, _ = run(capsys, ur5, "--q", "0,-1,1.5,0,1,0", "--command", "k_scale=2")
    assert status == 0 and "local stiffness dF_K/de (Hessian of P) at e = 0, k_scale = 2" in out
    assert run(capsys, ur5, "--q", "0,-1,1.5,0,1,0", "--command", "k_scale=3")[0] == 2
    assert run(capsys, ur5, "--q", "0,-1,1.5,0,1,0", "--x0", "1,2,3")[0] == 2
    linear = str(ROOT / "specs" / "planar2.yaml")
    status, _, err = run(capsys, linear, "--q", "0.3,1.2", "--command", "k_scale=2")
    assert status == 2 and "K is a matrix" in err
