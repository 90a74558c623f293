"""The joint-limit potential (docs/conventions.md, "Joint-limit potential"): every law's
torque gets −∂U/∂q, or its null-space projection; bad keys are SpecErrors at their lines;
no effect, bit for bit, where no joint is in its margin; the torque against the
reference's own U, differentiated by the complex step; C² at both ends of the barrier;
finite past the limit; and, in closed loop, an arm driven towards a limit by a far X0
stops before it (UR5, Panda).

Tolerances: the potential alone to 1e-12 relative. The barrier's condition number near a
limit is about |q|/margin·3/(1 − s) (≤ 300·|q|/margin, s ≤ 0.99), and the C and the
reference round the depth d differently (mid ± half against limit ∓ margin), so they
agree to that times 1e-16; measured 2e-13 at worst (Panda, 500 states). Projected into the
null space, 1e-11: the C's basis is Householder's, the reference's the SVD's, and the
projector I·N·(Nᵀ·I·N)⁻¹·Nᵀ carries κ(I) (up to 1e3 on the Panda; measured 3.3e-12).
A whole law: cases.RTOL, as for the laws without the potential.
"""

import json
import re

import numpy as np
import pytest

from support.cases import RTOL, close
from support.specs import spec_text
from impgen import SpecError, load
from impgen.arm import model as model_mod
from impgen.contracts import Status
from impgen.law import hold_damping
from impgen.spec import read as spec_mod
from impgen.verify import reference as ref

POTENTIAL = "joint_limit_potential: {margin: 0.2, gain: 5.0}\n"
NULL_ONLY = "joint_limit_potential: {margin: 0.2, gain: 5.0, null_space_only: true}\n"
# joint ranges (rad) given to the planar arms, which ship without limits
RANGES = {"planar2": ((-2.5, 2.5), (-2.8, 2.8)),
          "arm3_planar": ((-2.0, 2.0), (-2.5, 2.5), (-2.5, 2.5))}
DELTA = 0.01  # docs/conventions.md: the barrier holds to (1 − 0.01)·margin
ALONE, PROJECTED = 1e-12, 1e-11  # module docstring


def limited(name, extra=POTENTIAL, rename="lim"):
    """specs/<name>.yaml renamed <name><rename>, with RANGES as each joint's limits (the
    planar arms) and ``extra`` appended."""
    text = spec_text(name).replace(f"name: {name}", f"name: {name}{rename}", 1)
    parts = text.split("    type: revolute\n")
    ranges = RANGES.get(name, ())
    assert len(ranges) in (0, len(parts) - 1)
    for i, (lo, hi) in enumerate(ranges):
        parts[i] += f"    type: revolute\n    limits: {{lower: {lo}, upper: {hi}}}\n"
    if ranges:
        text = "".join(parts)
    return text + extra


def write(folder, text):
    name = re.search(r"^name: (\w+)", text, re.M)[1]
    path = folder / f"{name}.yaml"
    path.write_text(text)
    return path


class Arm:
    """A compiled arm with the potential and, for comparisons, without (the laws alone)."""

    def __init__(self, folder, name, extra=POTENTIAL, laws=None):
        head = "functions: []\n" + ("" if laws is None else f"laws: [{', '.join(laws)}]\n")
        self.path = write(folder, limited(name, head + extra))
        self.bare = write(folder, limited(name, head, rename="bare"))
        self.spec = spec_mod.load(self.path)
        self.model = model_mod.build(self.spec)
        self.c, self.c_bare = load(self.path, folder / "gen"), load(self.bare, folder / "bare")
        imp = self.spec.impedance
        self.params = dict(M=imp.M, B=imp.B, K=imp.K, runtime=imp.runtime,
                           commands=self.spec.commands, null_space=self.spec.null_space,
                           gravity_compensation=self.spec.gravity_compensation,
                           singular_threshold=self.spec.singular_threshold,
                           hold_damping=hold_damping(self.spec, self.model),
                           joint_limit_potential=self.spec.joint_limit_potential)
        lp = self.spec.joint_limit_potential
        self.lower, self.upper = np.array(lp.lower), np.array(lp.upper)
        self.margin = np.array(lp.margin)

    def near(self, rng):
        """q (n,): each joint in its lower or upper margin (up to 2 % past the limit) or
        between the margins, a third of the joints each."""
        u, side = rng.uniform(0.0, 1.02, self.model.n), rng.integers(0, 3, self.model.n)
        inner = rng.uniform(self.lower + self.margin, self.upper - self.margin)
        return np.where(side == 0, self.lower + self.margin * (1 - u),
                        np.where(side == 1, self.upper - self.margin * (1 - u), inner))

    def inside(self, rng):
        """q (n,) with every joint strictly between its margins."""
        return rng.uniform(self.lower + self.margin, self.upper - self.margin) * 0.999

    def alone(self, q, c=None):
        """The C's −P·∂U/∂q at q: the damping law at qd = 0 and V0 = 0, whose own torque
        Jᵀ·B·(0 − J·0) is zero, so tau − ∂U/∂q is −∂U/∂q exactly."""
        n, m = self.model.n, self.model.m
        return (c or self.c).damping.call(q, np.zeros(n), np.zeros(m))

    def inputs(self, rng, q):
        x0 = ref.task_x(self.model, q).copy()
        x0[:self.model.task.linear] += rng.uniform(-0.05, 0.05, self.model.task.linear)
        return dict(q=q, qd=rng.uniform(-1, 1, self.model.n), x0=x0,
                    v0=rng.uniform(-0.1, 0.1, self.model.m),
                    f_int=rng.uniform(-1, 1, self.model.m))


def call(ctl, law, values):
    fn = ctl.functions[law]
    return fn.call(*[values[a["name"]] for a in fn.inputs])


@pytest.fixture(scope="module")
def arms(tmp_path_factory):
    """planar2 (square), arm3_planar (redundant) and arm3_planar with null_space_only."""
    def make(name, extra, key):
        return Arm(tmp_path_factory.mktemp(key), name, extra)
    return {"planar2": make("planar2", POTENTIAL, "p2"),
            "arm3": make("arm3_planar", POTENTIAL, "a3"),
            "arm3_null": make("arm3_planar", NULL_ONLY, "a3n")}


# ---------------------------------------------------------------- the spec key

def _line(text, marker):
    return text[:text.index(marker)].count("\n") + 1


BAD = [  # (id, arm, key text or (old, new) edit of the limited spec, message, line marker)
    ("gain-zero", "planar2", "joint_limit_potential: {margin: 0.2, gain: 0.0}\n", r"gain.*> 0|must be > 0", "joint_limit"),
    ("gain-negative", "planar2", "joint_limit_potential:\n  margin: 0.2\n  gain: -5.0\n", r"must be > 0", "  gain: -5.0"),
    ("margin-zero", "planar2", "joint_limit_potential:\n  margin: 0\n  gain: 5.0\n", r"must be > 0", "  margin: 0"),
    ("margin-negative", "planar2", "joint_limit_potential:\n  margin: [0.2, -0.1]\n  gain: 5.0\n", r"must be > 0", "  margin: [0.2"),
    ("margin-over-half-range", "planar2", "joint_limit_potential:\n  margin: [0.2, 2.9]\n  gain: 5.0\n",
     r"margin 2.9 of joint 'elbow' is more than half its range \[-2.8, 2.8\] \(2.8\)", "  margin: [0.2"),
    ("margin-list-length", "planar2", "joint_limit_potential:\n  margin: [0.2, 0.2, 0.2]\n  gain: 5.0\n",
     r"a list of 2 numbers \(one per joint: shoulder, elbow\), got a list of 3", "  margin: [0.2"),
    ("no-upper-limit", "planar2", ("    limits: {lower: -2.8, upper: 2.8}", "    limits: {lower: -2.8}"),
     r"joint 'elbow' has no upper position limit: joint_limit_potential needs both", "  - name: elbow"),
    ("no-limits", "planar2", ("    limits: {lower: -2.5, upper: 2.5}\n", ""),
     r"joint 'shoulder' has no lower and upper position limit", "  - name: shoulder"),
    ("null-space-only-square", "planar2", NULL_ONLY,
     r"no null space: its 2 joints and 2 task coordinates make J square", "joint_limit"),
    ("null-space-only-not-bool", "arm3_planar",
     "joint_limit_potential:\n  margin: 0.2\n  gain: 5.0\n  null_space_only: yes please\n",
     r"expected true or false", "  null_space_only"),
    ("unknown-key", "planar2", "joint_limit_potential: {margin: 0.2, gain: 5.0, gian: 1}\n",
     r"unknown key 'gian'", "joint_limit"),
    ("gain-missing", "planar2", "joint_limit_potential: {margin: 0.2}\n", r"missing required key 'gain'", "joint_limit"),
]


@pytest.mark.parametrize("case", BAD, ids=[c[0] for c in BAD])
def test_bad_key_is_a_spec_error_at_its_line(case):
    _, name, edit, message, marker = case
    if isinstance(edit, tuple):
        text = limited(name)
        assert edit[0] in text
        text = text.replace(edit[0], edit[1], 1)
    else:
        text = limited(name, edit)
    with pytest.raises(SpecError) as info:
        spec_mod.loads(text, "arm.yaml")
    err = info.value
    assert re.search(message, err.message), err.message
    assert err.line == _line(text, marker), (err.line, str(err))
    assert str(err).startswith(f"arm.yaml:{err.line}:")


def test_urdf_joint_without_limits_at_the_key(tmp_path):
    """A URDF joint without position limits (continuous) is refused at the key's line."""
    (tmp_path / "arm.urdf").write_text(
        '<robot name="a"><link name="base"/><link name="l1"><inertial><mass value="1"/>'
        '<origin xyz="0.5 0 0"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" '
        'iyz="0"/></inertial></link><joint name="j1" type="continuous"><parent link="base"/>'
        '<child link="l1"/><axis xyz="0 0 1"/></joint></robot>')
    text = ("name: a\nurdf: arm.urdf\nbase: base\ntip: l1\ngravity: [0, 0, 0]\ntask: planar\n"
            "tool: {xyz: [0.5, 0, 0]}\nimpedance: {B: 1.0, K: 1.0}\n" + POTENTIAL)
    path = tmp_path / "a.yaml"
    path.write_text(text)
    with pytest.raises(SpecError) as info:
        spec_mod.load(path)
    assert "joint 'j1' has no lower and upper position limit" in info.value.message
    assert info.value.line == _line(text, "joint_limit")


def test_read_per_joint(tmp_path):
    text = limited("arm3_planar", "joint_limit_potential:\n  margin: [0.1, 0.2, 0.3]\n"
                                  "  gain: 2.0\n  null_space_only: true\n")
    lp = spec_mod.loads(text, "a.yaml").joint_limit_potential
    assert lp.margin == (0.1, 0.2, 0.3) and lp.gain == (2.0,) * 3 and lp.null_space_only
    assert lp.lower == (-2.0, -2.5, -2.5) and lp.upper == (2.0, 2.5, 2.5)


# ---------------------------------------------------------------- header and manifest

@pytest.mark.slow
def test_header_and_manifest_state_the_constants(arms):
    """Each at-limit torque in the manifest is the documented closed form
    gain·margin·(1 − δ)·(8 − δ − δ²)/(6·δ³), and the header states U and each law's term."""
    for key, arm in arms.items():
        folder = arm.c.folder
        manifest = json.loads((folder / f"{arm.spec.name}.json").read_text())
        entry = manifest["joint_limit_potential"]
        assert entry["null_space_only"] is (key == "arm3_null")
        for joint, lo, hi in zip(entry["joints"], arm.lower, arm.upper):
            g, m = joint["gain"], joint["margin"]
            assert (joint["lower"], joint["upper"]) == (lo, hi)
            want = g * m * (1 - DELTA) * (8 - DELTA - DELTA ** 2) / (6 * DELTA ** 3)
            assert joint["torque_at_limit"] == pytest.approx(want, rel=1e-14)
            assert joint["stiffness_past_limit"] == pytest.approx(g * (1 - DELTA) / DELTA ** 4,
                                                                  rel=1e-14)
        header = " ".join((folder / f"{arm.spec.name}.h").read_text().replace("*", " ").split())
        assert "Joint-limit potential (joint_limit_potential): U = sum_i U_i" in header
        assert "s^3/(1 - s)^2 up to s = 0.99" in header
        assert f"{entry['joints'][0]['torque_at_limit']!r} N m at the limit" in header
        note = ("Joint-limit potential, null space only: tau gets P.(-dU/dq)"
                if key == "arm3_null" else "Joint-limit potential: tau gets -dU/dq")
        assert header.count(note) == len(arm.spec.laws), key


# ---------------------------------------------------------------- zero inside, bit for bit

@pytest.mark.slow  # the arms fixture compiles three arms
def test_no_effect_inside_the_margins_bit_for_bit(arms):
    """Where no joint is in its margin, every law's torque and status are those of the same
    spec without the key, bit for bit (signed zeros too: qd = 0 and V0 = 0 give them)."""
    rng, negative_zeros = np.random.default_rng(23), 0
    for key, arm in arms.items():
        for i in range(40):
            values = arm.inputs(rng, arm.inside(rng))
            if i % 2:
                values["qd"], values["v0"] = np.zeros(arm.model.n), np.zeros(arm.model.m)
            for law in arm.spec.laws:
                tau, status = call(arm.c, law, values)
                bare, bare_status = call(arm.c_bare, law, values)
                assert status == bare_status, (key, law)
                assert tau.tobytes() == bare.tobytes(), (key, law, tau, bare)
                negative_zeros += np.sum((bare == 0) & np.signbit(bare))
    assert negative_zeros > 0  # tau + (+0) would have made them +0


# ---------------------------------------------------------------- against the reference

@pytest.mark.slow  # the arms fixture compiles three arms
def test_potential_against_the_reference(arms):
    """−P·∂U/∂q of the C against the reference's complex-step gradient of its own U, to
    ALONE (whole torque) or PROJECTED (null space only) relative, on states with joints in
    their margins and up to 2 % past a limit; exactly zero where no joint is."""
    rng = np.random.default_rng(24)
    for key, arm in arms.items():
        tol = PROJECTED if key == "arm3_null" else ALONE
        for _ in range(200):
            q = arm.near(rng)
            tau, status = arm.alone(q)
            want = ref.joint_limit_torque(arm.model, arm.params, q)
            assert status == 0
            if not np.any(want):
                assert not np.any(tau), (key, q)
                continue
            assert np.linalg.norm(tau - want) <= tol * np.linalg.norm(want), (key, q, tau, want)


@pytest.mark.slow  # the arms fixture compiles three arms
def test_laws_against_the_reference(arms):
    """Every law with the potential against the reference law (which adds its own
    −P·∂U/∂q), cases.RTOL, on states near the limits."""
    rng = np.random.default_rng(25)
    for key, arm in arms.items():
        for _ in range(20):
            values = arm.inputs(rng, arm.near(rng))
            for law in arm.spec.laws:
                tau, status = call(arm.c, law, values)
                want, want_status = getattr(ref, law)(arm.model, arm.params, **values)
                assert status == want_status, (key, law)
                assert close(tau, want, RTOL), (key, law)


@pytest.mark.slow  # the arms fixture compiles three arms
def test_null_space_torque_moves_no_end_point(arms):
    """null_space_only: the potential's torque adds no end-point acceleration,
    J·I⁻¹·Δτ = 0 (reference J and I), and none at all where J is singular (arm3_planar
    stretched, q2 = q3 = 0, with the shoulder in its margin)."""
    arm, rng = arms["arm3_null"], np.random.default_rng(26)
    for _ in range(50):
        q = arm.near(rng)
        tau, _ = arm.alone(q)
        acc = np.linalg.solve(ref.mass_matrix(arm.model, q), tau)
        J = ref.jacobian(arm.model, q)
        assert np.linalg.norm(J @ acc) <= 1e-11 * np.linalg.norm(J) * np.linalg.norm(acc)
    whole = arms["arm3"]
    q = np.array([1.95, 0.0, 0.0])
    assert np.any(whole.alone(q)[0]) and not np.any(arm.alone(q)[0])


# ---------------------------------------------------------------- the function's shape

@pytest.mark.slow  # the arms fixture compiles three arms
def test_c2_at_both_ends_of_the_barrier(arms):
    """U is C²: the C's torque and its slope (central differences) are 0 at the margin's
    inner edge, and continuous where the barrier hands over to its quadratic, at depth
    0.99·margin; there the slope is the documented gain·s/(1 − s)⁴."""
    arm = arms["planar2"]
    hi, m, g = arm.upper[0], arm.margin[0], 5.0

    def torque(d):
        return arm.alone(np.array([hi - m + d, 0.0]))[0][0]

    h = 1e-6
    assert torque(0.0) == 0.0 and torque(-h) == 0.0
    # U' = gain·d²/(2·margin)·(1 + O(d/margin)): 0, with zero slope, at the edge
    assert -torque(h) == pytest.approx(g * h * h / (2 * m), rel=1e-4)
    assert -(torque(2 * h) - torque(h)) / h == pytest.approx(1.5 * g * h / m, rel=1e-4)
    dc, s, h = (1 - DELTA) * m, 1 - DELTA, 1e-9  # the third derivative is ~1e12 here
    below = -(torque(dc - h) - torque(dc - 2 * h)) / h
    above = -(torque(dc + 2 * h) - torque(dc + h)) / h
    curvature = g * s / DELTA ** 4
    assert below == pytest.approx(curvature, rel=1e-4)
    assert above == pytest.approx(curvature, rel=1e-4)
    assert abs(torque(dc + 1e-12) - torque(dc - 1e-12)) < 1e-6 * abs(torque(dc))


@pytest.mark.slow  # the arms fixture compiles three arms
def test_finite_past_the_limit(arms):
    """Past a limit the torque pushes back with the documented at-limit torque plus the
    stiffness past the limit times the excess (finite for any q); where that overflows,
    NONFINITE_OUTPUT and the safe hold, never NaN."""
    arm = arms["planar2"]
    entry = json.loads((arm.c.folder / f"{arm.spec.name}.json").read_text())[
        "joint_limit_potential"]["joints"][0]
    for excess in (0.0, 0.5, 10.0):
        tau, status = arm.alone(np.array([arm.upper[0] + excess, 0.0]))
        want = -(entry["torque_at_limit"] + entry["stiffness_past_limit"] * excess)
        assert status == 0 and tau[0] == pytest.approx(want, rel=1e-12), excess
        tau, _ = arm.alone(np.array([arm.lower[0] - excess, 0.0]))
        assert tau[0] == pytest.approx(-want, rel=1e-12)
    tau, status = arm.alone(np.array([1e303, 0.0]))
    assert status == Status.NONFINITE_OUTPUT and not np.any(tau)  # the hold −D·qd, qd = 0


@pytest.mark.slow  # compiles in float
def test_float_build(arms, tmp_path):
    """The single-precision build with the potential: float only, strict flags, no libm;
    against the double build at the same float inputs within the bound measured near the
    limits (docs/precision.md, "Near a joint limit": 6e-4 for the potential alone, 1.5e-4
    for the laws; held at twice that), same statuses."""
    import subprocess

    from impgen.pipeline import compile_spec

    arm = arms["arm3_null"]
    compile_spec(arm.path, tmp_path / "single", precision="single")
    single = load(tmp_path / "single")
    source = tmp_path / "single" / f"{arm.spec.name}.c"
    assert not re.search(r"\bdouble\b", re.sub(r"/\*.*?\*/", "", source.read_text(), flags=re.S))
    subprocess.run(["cc", "-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "-Werror",
                    "-Wdouble-promotion", "-Wfloat-conversion", "-fno-math-errno", "-c",
                    f"-I{source.parent}", "-o", str(tmp_path / "x.o"), str(source)], check=True)
    rng, worst = np.random.default_rng(28), {"alone": 0.0, "laws": 0.0}
    for _ in range(300):
        q = arm.near(rng).astype(np.float32).astype(float)
        values = {k: v.astype(np.float32).astype(float) for k, v in arm.inputs(rng, q).items()}
        for law in arm.spec.laws:
            (tau, status), (f, fs) = call(arm.c, law, values), call(single, law, values)
            assert status == fs
            worst["laws"] = max(worst["laws"], np.abs(f - tau).max() / (np.abs(tau).max() + 1e-3))
        tau, f = arm.alone(q)[0], arm.alone(q, single)[0]
        if np.any(tau):
            worst["alone"] = max(worst["alone"], np.abs(f - tau).max() / np.abs(tau).max())
    assert worst["alone"] <= 1.2e-3 and worst["laws"] <= 3e-4, worst


@pytest.mark.slow  # the arms fixture compiles three arms
def test_simulate_reports_the_margins(arms):
    """simulate()'s summary says how many rows had a joint within its margin and the
    closest approach to a limit."""
    from impgen.sim.run import simulate

    arm = arms["planar2"]
    run = simulate(arm.path, law="stiffness_damping", duration=0.02,
                   out_dir=arm.c.folder.parent / "sim")
    line = run.summary().splitlines()[-1]
    assert line.startswith("joint-limit potential: a joint within its margin on 0 of 21 rows; "
                           "closest to a limit: "), line
    assert "(the target model leaves the potential out)" in line


# ---------------------------------------------------------------- URDF arms

@pytest.mark.slow
@pytest.mark.parametrize("name, extra", [("ur5", POTENTIAL), ("panda", POTENTIAL),
                                         ("panda", NULL_ONLY)],
                         ids=["ur5", "panda", "panda_null"])
def test_urdf_arms_against_the_reference(tmp_path, name, extra):
    """The UR5 and the Panda (their URDF limits): the potential alone and every law."""
    arm = Arm(tmp_path, name, extra)
    rng = np.random.default_rng(27)
    tol = PROJECTED if "null_space_only" in extra else ALONE
    for i in range(100):
        q = arm.near(rng)
        want = ref.joint_limit_torque(arm.model, arm.params, q)
        tau, _ = arm.alone(q)
        assert np.linalg.norm(tau - want) <= tol * max(np.linalg.norm(want), 1e-300), (q,)
        if i % 5 == 0:
            values = arm.inputs(rng, q)
            for law in arm.spec.laws:
                tau, status = call(arm.c, law, values)
                got = getattr(ref, law)(arm.model, arm.params, **values)
                assert status == got[1] and close(tau, got[0], RTOL), law


# ---------------------------------------------------------------- closed loop

# (arm, law, joint driven, its q_init, how X0 moves: "pan" rotates the whole pose by 1 rad
# about base z, "tool" turns the tool by 1.5 rad about its own z), both beyond the joint's
# upper limit; UR5 stiffness_damping without M (no target model to integrate: the law's
# rates would need a 0.08 ms step there)
CLOSED = [("ur5", "stiffness_damping", 0, 5.9, "pan"),
          pytest.param("ur5", "impedance", 0, 5.9, "pan", marks=pytest.mark.campaign),
          ("panda", "impedance", 6, 2.0, "tool")]


def _drive(folder, name, law, joint, qj, how, extra, step=None):
    """simulate() of ``law`` from q_init (``joint`` at ``qj``) under the trajectory
    scenario: X0 moves by minimum jerk over 1 s as ``how`` says, 1 kHz; the run's q."""
    from impgen.sim.run import simulate
    from impgen.sim.scenario import default_q_init

    text = limited(name, f"laws: [{law}]\nfunctions: []\n" + extra,
                   rename="jl" if extra else "free")
    if law != "impedance":
        text = re.sub(r"(?m)^  M: .*\n", "", text)
    path = write(folder, text)
    spec = spec_mod.load(path)
    model = model_mod.build(spec)
    q0 = (np.array(spec.null_space.q_rest) if spec.null_space is not None
          else default_q_init(spec, model))
    q0[joint] = qj
    frame = ref.tool_frame(model, q0)
    if how == "pan":
        c, s = np.cos(1.0), np.sin(1.0)
        p = frame[:3, 3]
        move = dict(offset=np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ p - p, angle=1.0,
                    axis=(0.0, 0.0, 1.0))
    else:
        move = dict(offset=(0.0, 0.0, 0.0), angle=1.5, axis=tuple(frame[:3, 2]))
    run = simulate(path, law=law, scenario="trajectory", q_init=q0, duration=2.0,
                   rate=1000.0, move_start=0.0, move_time=1.0, step=step,
                   out_dir=folder / f"gen-{spec.name}", **move)
    return spec, run


@pytest.mark.slow
@pytest.mark.parametrize("name, law, joint, qj, how", CLOSED,
                         ids=["ur5-stiffness_damping", "ur5-impedance", "panda-impedance"])
def test_driven_towards_a_limit_stops_before_it(tmp_path, name, law, joint, qj, how):
    """A far X0 beyond a joint's upper limit: without the key the joint goes past the
    limit; with the spec's joint_limit_potential {margin: 0.2, gain: 5.0} it stops before
    it (at rest at the end, held in its margin, every joint within its limits all along),
    and a plant step 10 times finer gives the same run (not an artefact of the step)."""
    _, free = _drive(tmp_path, name, law, joint, qj, how, "")
    spec, run = _drive(tmp_path, name, law, joint, qj, how, POTENTIAL)
    lp = spec.joint_limit_potential
    upper, margin = lp.upper[joint], lp.margin[joint]
    assert free.arm.q[:, joint].max() > upper + 0.05
    q = run.arm.q
    assert q[:, joint].max() < upper - 1e-3, q[:, joint].max()
    assert np.all(q >= np.array(lp.lower)) and np.all(q <= np.array(lp.upper))
    assert upper - margin < q[-1, joint] and np.abs(run.arm.qd[-1]).max() < 0.05
    assert set(run.arm.status_counts) == {Status.OK}
    assert "joint-limit potential: a joint within its margin on" in run.summary()
    if law == "stiffness_damping":  # the cheap one: the same run at a 0.1 ms plant step
        (tmp_path / "fine").mkdir()
        _, fine = _drive(tmp_path / "fine", name, law, joint, qj, how, POTENTIAL, step=1e-4)
        assert np.abs(fine.arm.q - q).max() < 1e-6
