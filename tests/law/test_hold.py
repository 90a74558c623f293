"""The safe hold: on every status but OK and SINGULAR, each law of the generated C returns
S(q) − D·qd (S only where the law compensates gravity, D·qd only where it reads qd), or
zero where q or qd is not finite or the hold itself overflows (docs/spec.md, "Safe hold").

Each status is provoked on each law of planar2, the UR5 and the Panda, compiled with run-time
M, B, K (so that BAD_IMPEDANCE and overflowing gains can be reached), and the torque is
compared with S(q) − D·qd built outside impgen.law: S from impgen.verify.reference for planar2 and
from Pinocchio's computeGeneralizedGravity for the URDF arms (loaded as in
tests/arm/test_pinocchio.py), D by the documented default rule on reference.mass_matrix.
Tolerance: cases.RTOL (1e-9 relative, floored at 1 N·m), the rounding of S and D·qd.
Also: the run-time checks of M, B and K, the default hold damping, bad hold_damping specs.
"""

import re

import numpy as np
import pytest

from support import holdref
from support.cases import ROOT, close
from support.compiled import Arm
from support.specs import edited, variant
from impgen import SpecError, StatusError, load
from impgen.arm import model as model_mod
from impgen.verify import reference as ref
from impgen.spec import read as spec_mod
from impgen.law import GAIN_TOL, hold_damping



class HoldArm(Arm):
    """A shipped spec with run-time M, B, K (:func:`_hold_arm`), the shipped compile-time
    gains (``gains``) and an independent S(q): Pinocchio's (``pin``) for the URDF arms."""

    def __init__(self, path, c, name):
        super().__init__(path, c, name)
        shipped = spec_mod.load(ROOT / "specs" / f"{name}.yaml").impedance
        self.gains = {"M": shipped.M, "B": shipped.B, "K": shipped.K}
        self.pin = None
        if name in ("ur5", "panda"):  # the tests of these are marked pinocchio
            from support.pinref import Pin

            self.pin = Pin(self.path)

    def S(self, q):
        """Gravity torque S(q) (n,), N·m: Pinocchio's for URDF arms, else the reference's."""
        if self.pin is None:
            return ref.gravity_torque(self.model, q)
        import pinocchio

        return pinocchio.computeGeneralizedGravity(self.pin.model, self.pin.data, q).copy()

    def hold(self, law, q, qd):
        return holdref.of_spec(law, self.spec, self.model, self.S(q), qd)

    def ok_inputs(self, rng):
        """A state and inputs at which every law returns OK, the gains the shipped ones."""
        n, m = self.model.n, self.model.m
        while True:
            q, qd = rng.uniform(-1.5, 1.5, n), rng.uniform(-1, 1, n)
            if ref.singularity_measure(ref.jacobian(self.model, q)) > 1e-2:
                break
        x0 = ref.task_x(self.model, q)
        lin = 3 if self.model.task == "pose" else m  # position part of x0
        x0[:lin] += rng.normal(scale=0.02, size=lin)
        return dict(q=q, qd=qd, x0=x0, v0=rng.normal(size=m), f_int=rng.normal(size=m),
                    **{k: np.array(v, dtype=float).ravel() for k, v in self.gains.items()})


def _hold_arm(name, folder, edits=()):
    """The shipped spec ``name`` as <name>hold with run-time M, B, K and ``edits`` (old,
    new), compiled into ``folder``."""
    path = variant(folder, name, f"{name}hold", edits, runtime=("M", "B", "K"))
    return HoldArm.compiled(path, folder / "gen", name=name)


def _flipped(model, q):
    """x0 whose orientation is the tool's turned by π about its x axis (error angle π)."""
    x = ref.task_x(model, q)
    w, a, b, c = x[3:]
    return np.r_[x[:3], -a, w, c, -b]  # quat ⊗ (0, 1, 0, 0)


def _cases(arm, law, base):
    """(label, changed inputs, expected status, 'hold' or 'zero') for ``law``."""
    n, m = arm.model.n, arm.model.m
    names = {a["name"] for a in arm.c.functions[law].inputs}
    eye = np.eye(m)
    cases = [("NaN q", {"q": np.r_[np.nan, base["q"][1:]]}, 1, "zero")]
    if "qd" in names:
        cases += [("inf qd", {"qd": np.r_[base["qd"][:-1], np.inf]}, 1, "zero"),
                  # the hold overflows: −D·qd = −inf; the law too: zero, NONFINITE_OUTPUT
                  ("qd 1e308", {"qd": np.full(n, 1e308)}, 5, "zero")]
    if "x0" in names:
        cases.append(("NaN x0", {"x0": np.r_[base["x0"][:-1], np.nan]}, 1, "hold"))
    if "v0" in names:
        cases.append(("-inf v0", {"v0": np.r_[-np.inf, base["v0"][1:]]}, 1, "hold"))
    if "f_int" in names:
        cases.append(("NaN f_int", {"f_int": np.r_[base["f_int"][:-1], np.nan]}, 1, "hold"))
    for key in "MBK":
        if key in names:
            bad = base[key].copy()
            bad[m + 1] = np.inf
            cases.append((f"inf {key}", {key: bad}, 1, "hold"))
    if arm.model.task == "pose" and "x0" in names:
        quat = base["x0"].copy()
        quat[3:] *= 2.0
        cases += [("quaternion norm 2", {"x0": quat}, 2, "hold"),
                  ("quaternion zero", {"x0": np.r_[base["x0"][:3], 0, 0, 0, 0]}, 2, "hold"),
                  ("orientation error pi", {"x0": _flipped(arm.model, base["q"])}, 3, "hold")]
    # NONFINITE_OUTPUT: gains that pass the checks but overflow the product
    if "K" in names:
        far = base["x0"].copy()
        far[:3 if arm.model.task == "pose" else m] += 100.0  # 100 m away: K·e = 1e310
        cases.append(("K 1e308, e 100 m", {"K": 1e308 * eye.ravel(), "x0": far}, 5, "hold"))
    if "B" in names and law == "damping":
        cases.append(("B 1e308, v0 100 m/s", {"B": 1e308 * eye.ravel(),
                                              "v0": np.full(m, 100.0)}, 5, "hold"))
    # BAD_IMPEDANCE: each run-time matrix not symmetric, or not definite as required
    skew = eye.copy()
    skew[0, 1] = 0.3
    indefinite = np.diag([1.0] * (m - 1) + [-1e-3])
    for key in "MBK":
        if key in names:
            scale = np.abs(base[key]).max()
            cases += [(f"{key} not symmetric", {key: scale * skew.ravel()}, 6, "hold"),
                      (f"{key} indefinite", {key: scale * indefinite.ravel()}, 6, "hold")]
    if "M" in names:
        cases.append(("M zero", {"M": np.zeros(m * m)}, 6, "hold"))
    return cases


@pytest.fixture(scope="module", params=["planar2", pytest.param("ur5", marks=pytest.mark.pinocchio),
                                        pytest.param("panda", marks=pytest.mark.pinocchio)])
def arm(request, tmp_path_factory):
    return _hold_arm(request.param, tmp_path_factory.mktemp(f"hold_{request.param}"))


@pytest.mark.cc
@pytest.mark.slow
def test_every_status_of_every_law_returns_the_hold(arm):
    """Each status of each law: the hold against an independent S(q) − D·qd, or zero."""
    rng = np.random.default_rng(41)
    seen = set()
    for _ in range(3):
        base = arm.ok_inputs(rng)
        for law in arm.spec.laws:
            tau, status = arm.call(law, base)
            assert status == 0, (arm.name, law, status)
            for label, change, want_status, want in _cases(arm, law, base):
                values = dict(base, **change)
                tau, status = arm.call(law, values)
                assert status == want_status, (arm.name, law, label, status)
                if want == "zero":
                    assert np.all(tau == 0), (arm.name, law, label, tau)
                    continue
                expect = arm.hold(law, values["q"], values["qd"])
                assert close(tau, expect), (arm.name, law, label, tau, expect)
                assert np.any(expect != 0)
                seen.add((law, want_status))
    for law in arm.spec.laws:  # every status a law can give was met with the hold
        codes = {int(c) for c in arm.c.functions[law].status_codes} - {0, 4}
        assert codes <= {s for w, s in seen if w == law}, (law, codes, seen)


@pytest.mark.cc
@pytest.mark.slow
def test_casadi_evaluate_returns_the_hold(arm):
    """Law.evaluate (the CasADi path tests compare against) selects the hold as the C does
    on the statuses it computes itself (2, 3, 6); the same instruction list: 1e-12."""
    laws = arm.laws
    base = arm.ok_inputs(np.random.default_rng(42))
    for law in arm.spec.laws:
        for label, change, want_status, _ in _cases(arm, law, base):
            if want_status not in (2, 3, 6):
                continue
            values = dict(base, **change)
            tau_c, status_c = arm.call(law, values)
            names = [a.name for a in laws[law].inputs]
            tau_s, status_s = laws[law].evaluate(**{k: values[k] for k in names})
            assert status_s == status_c == want_status, (law, label)
            assert np.allclose(tau_s, tau_c, rtol=1e-12, atol=1e-12), (law, label)


@pytest.mark.cc
@pytest.mark.slow  # compiles a variant
def test_runtime_gain_checks_accept_what_they_should(tmp_path):
    """Run-time M, B, K: symmetric within GAIN_TOL·max A_ii passes, beyond it not; B and
    K may be singular (zero damping or stiffness), M may not."""
    arm = _hold_arm("planar2", tmp_path)
    base = arm.ok_inputs(np.random.default_rng(43))
    for law in arm.spec.laws:
        names = {a["name"] for a in arm.c.functions[law].inputs}
        for key in "MBK":
            if key not in names:
                continue
            A = np.array([[2.0, 0.5], [0.5, 1.0]]) * 10.0
            for delta, status in ((0.5 * GAIN_TOL, 0), (2 * GAIN_TOL, 6)):
                bent = A.copy()
                bent[0, 1] += delta * 20.0  # s = max A_ii = 20
                assert arm.call(law, dict(base, **{key: bent.ravel()}))[1] == status
            singular = np.array([[1.0, 1.0], [1.0, 1.0]])  # semidefinite
            want = 6 if key == "M" else 0
            assert arm.call(law, dict(base, **{key: singular.ravel()}))[1] == want, (law, key)
            assert arm.call(law, dict(base, **{key: np.zeros(4)}))[1] == want, (law, key)


@pytest.mark.slow  # compiles a variant
@pytest.mark.cc
def test_hold_without_gravity_compensation_and_explicit_damping(tmp_path):
    """gravity_compensation false: every law holds without S (the robot's own controller
    holds the arm up); hold_damping given per joint."""
    arm = _hold_arm("planar2", tmp_path, [("gravity_compensation: true", "gravity_compensation: "
                                     "false\nhold_damping: [3.0, 0.25]")])
    assert arm.spec.hold_damping == (3.0, 0.25) and not arm.spec.gravity_compensation
    base = arm.ok_inputs(np.random.default_rng(44))
    bad_K = np.array([[400.0, 1.0], [0.0, 400.0]]).ravel()
    D = np.array([3.0, 0.25])
    want = {"stiffness": np.zeros(2), "damping": -D * base["qd"],
            "stiffness_damping": -D * base["qd"], "impedance": -D * base["qd"]}
    for law in arm.spec.laws:
        names = {a["name"] for a in arm.c.functions[law].inputs}
        change = {"K": bad_K} if "K" in names else {"B": bad_K}
        tau, status = arm.call(law, dict(base, **change))
        assert status == 6 and close(tau, want[law]), (law, tau, want[law])


def test_default_hold_damping_is_documented_rule():
    """The shipped specs' D: 10/s·I_jj(q_nom) to three digits (holdref.default_damping,
    on the reference's I(q)); the manifest and header state it; every D_jj > 0."""
    import json

    for path in sorted((ROOT / "specs").glob("*.yaml")):
        spec = spec_mod.load(path)
        md = model_mod.build(spec)
        D = hold_damping(spec, md)
        assert np.array_equal(D, holdref.default_damping(spec, md)), (path.stem, D)
        assert all(d > 0 for d in D)
        manifest = json.loads((ROOT / "generated" / spec.name / f"{spec.name}.json").read_text())
        header = (ROOT / "generated" / spec.name / f"{spec.name}.h").read_text()
        for fn in manifest["functions"]:
            if fn["law"] in spec_mod.LAWS:
                want = [] if fn["law"] == "stiffness" else list(D)
                assert fn["safe_hold"]["damping"] == want
                assert fn["safe_hold"]["gravity"] == (fn["law"] == "impedance" or (
                    fn["law"] != "damping" and spec.gravity_compensation))
            else:
                assert "safe_hold" not in fn
        flat = " ".join(header.replace("\n * ", " ").split())
        for body, d in zip(md.bodies, D):
            assert f"{body.name} {d!r} N*m*s/rad" in flat


GOOD = (ROOT / "specs" / "planar2.yaml").read_text()
END = "gravity_compensation: true"
# (id, replacement of the last line, message regex, text that marks the expected line)
BAD = [
    ("negative", END + "\nhold_damping: -1.0", r"must be >= 0, got -1", "hold_damping"),
    ("negative-element", END + "\nhold_damping: [1.0,\n  -2.0]", r"must be >= 0, got -2", "-2.0"),
    ("nan", END + "\nhold_damping: .nan", r"finite", "hold_damping"),
    ("inf-element", END + "\nhold_damping: [1.0, .inf]", r"finite", "hold_damping"),
    ("wrong-length", END + "\nhold_damping: [1.0, 2.0, 3.0]",
     r"a number or a list of 2 numbers \(one per joint\), got a list of 3", "hold_damping"),
    ("string", END + "\nhold_damping: soft", r"expected a number, got str 'soft'", "hold_damping"),
    ("nested", END + "\nhold_damping: [[1.0], [2.0]]", r"expected a number, got a list",
     "hold_damping"),
    ("typo", END + "\nhold_dampng: 1.0", r"unknown key 'hold_dampng' \(did you mean 'hold_damping'",
     "hold_dampng"),
]


@pytest.mark.parametrize("case", BAD, ids=[c[0] for c in BAD])
def test_bad_hold_damping_message_and_line(case):
    _, new, message, marker = case
    text = edited(GOOD, [(END, new)])
    with pytest.raises(SpecError) as info:
        spec_mod.loads(text, "arm.yaml")
    err = info.value
    assert re.search(message, err.message), err.message
    assert err.file == "arm.yaml"
    assert err.line == text.count("\n", 0, text.index(marker)) + 1, str(err)
    assert str(err).startswith(f"arm.yaml:{err.line}:")


def test_hold_damping_forms():
    """A number applies to every joint; a list gives one per joint; zero is allowed."""
    assert spec_mod.loads(GOOD + "hold_damping: 2\n", "a.yaml").hold_damping == (2.0, 2.0)
    assert spec_mod.loads(GOOD + "hold_damping: [0, 1.5]\n", "a.yaml").hold_damping == (0.0, 1.5)
    assert spec_mod.loads(GOOD, "a.yaml").hold_damping is None


@pytest.mark.cc
def test_python_runtime_returns_the_hold(tmp_path):
    """Controller: ``.call`` returns the hold with the status; calling the function raises
    StatusError, which carries the hold in ``outputs``."""
    ctl = load(ROOT / "generated" / "planar2")
    spec = spec_mod.load(ROOT / "specs" / "planar2.yaml")
    md = model_mod.build(spec)
    q, qd = np.array([0.3, 0.8]), np.array([0.5, -1.0])
    args = (q, qd, [0.5, 0.3], [0.0, 0.0], [np.nan, 0.0])
    want = holdref.reference_hold("impedance", spec, md, q, qd)
    tau, status = ctl.impedance.call(*args)
    assert status == 1 and close(tau, want)
    with pytest.raises(StatusError, match="safe hold") as info:
        ctl.impedance(*args)
    assert info.value.status == 1 and close(info.value.outputs[0], want)
    taus, statuses = ctl.impedance.batch(*[np.tile(a, (3, 1)) for a in args])
    assert all(close(t, want) for t in taus) and list(statuses) == [1, 1, 1]


@pytest.mark.slow  # compiles a variant
@pytest.mark.cc
def test_impedance_without_gravity_compensation(tmp_path):
    """gravity_compensation: false removes S(q) from the impedance law too (issue 15: a
    robot whose firmware compensates gravity must not get it twice): the torque is the
    compensated law's minus S(q), on the OK path, in the singular fallback and in the
    hold; the header says so."""
    from types import SimpleNamespace

    from impgen import load
    from impgen.verify import reference as ref

    path = variant(tmp_path, "planar2", "nogc",
                   [("gravity_compensation: true", "gravity_compensation: false")])
    ctl, full = load(path, out_dir=tmp_path / "gen"), load(ROOT / "generated" / "planar2")
    spec = spec_mod.load(path)
    md = model_mod.build(spec)
    params = SimpleNamespace(M=spec.impedance.M, B=spec.impedance.B, K=spec.impedance.K,
                             gravity_compensation=False, null_space=None,
                             singular_threshold=spec.singular_threshold)
    rng = np.random.default_rng(4)
    for q in (np.array([0.3, 1.2]), np.array([0.7, 0.0]), rng.uniform(-2, 2, 2)):
        qd, v0, f = rng.normal(size=2), rng.normal(size=2), rng.normal(size=2)
        x0 = ref.task_x(md, q) + rng.uniform(-0.05, 0.05, 2)
        tau, status = ctl.impedance.call(q, qd, x0, v0, f)
        tau_full, status_full = full.impedance.call(q, qd, x0, v0, f)
        tau_r, status_r = ref.impedance(md, params, q, qd, x0, v0, f)
        assert status == status_full == status_r
        S = ref.gravity_torque(md, q)
        assert close(tau, tau_full - S) and close(tau, tau_r)
        held, code = ctl.impedance.call(q, qd, x0, v0, np.array([np.nan, 0.0]))
        assert code == 1 and close(held, -np.asarray(ctl.manifest["functions"][3]
                                                      ["safe_hold"]["damping"]) * qd)
    header = (tmp_path / "gen" / "nogc.h").read_text()
    assert "S(q) is not added (gravity_compensation: false)" in header.replace("\n *", "")
