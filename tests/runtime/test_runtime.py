"""Run-time behaviour of the generated C through the ctypes runtime: shapes, statuses and
the defined output that comes with each non-zero status (the safe hold, or zero where q or
qd is not finite; tests/law/test_hold.py checks the hold on every status in full)."""

import shutil

import numpy as np
import pytest

from support import holdref
from impgen import StatusError, load
from impgen.arm import model as model_mod
from impgen.verify import reference as ref
from impgen.spec import read as spec_mod

from support.cases import ROOT, close  # noqa: E402
from support.specs import edited, variant  # noqa: E402
pytestmark = pytest.mark.cc


@pytest.fixture(scope="module")
def planar2():
    return load(ROOT / "generated" / "planar2")


@pytest.fixture(scope="module")
def puma():
    return load(ROOT / "generated" / "puma560")


def test_shapes_checked(planar2):
    with pytest.raises(ValueError, match="q must have shape"):
        planar2.stiffness(np.zeros(3), np.zeros(2))
    with pytest.raises(TypeError, match="missing x0"):
        planar2.stiffness(q=np.zeros(2))
    with pytest.raises(ValueError, match="q must have shape"):  # right length, wrong shape
        planar2.stiffness(np.zeros((2, 1)), np.zeros(2))
    tau = planar2.stiffness(q=[0.1, 0.2], x0=[0.5, 0.3])
    assert tau.shape == (2,)
    fast, _ = planar2.stiffness.call(np.array([0.1, 0.2]), np.array([0.5, 0.3]))
    assert np.array_equal(fast, tau)  # the packed fast path gives the same answer


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_nonfinite_input_gives_status_and_hold_or_zero(planar2, bad):
    """Non-finite q or qd: zero torque; non-finite other input: the safe hold."""
    spec = spec_mod.load(ROOT / "specs" / "planar2.yaml")
    md = model_mod.build(spec)
    q, qd = np.array([0.3, 0.8]), np.array([0.4, -0.2])
    for law, args in [("stiffness", ([bad, 0.8], [0.5, 0.3])),
                      ("damping", (q, [0.0, bad], [0, 0])),
                      ("impedance", (q, qd, [0.5, 0.3], [0, 0], [bad, 0]))]:
        tau, status = planar2.functions[law].call(*args)
        want = holdref.reference_hold(law, spec, md, q, qd) if law == "impedance" else [0, 0]
        assert status == 1 and np.all(tau != 0) == (law == "impedance")
        assert close(tau, want), (law, tau, want)
    with pytest.raises(StatusError, match="NaN or infinite"):
        planar2.impedance(q, qd, [0.5, 0.3], [0, 0], [np.nan, 0])


def test_singular_jacobian_falls_back(planar2):
    """Arm stretched out (q2 = 0): det J = 0; the law returns eq. (4)+(7) + C + V + S."""
    spec = spec_mod.load(ROOT / "specs" / "planar2.yaml")
    md = model_mod.build(spec)
    q, qd, x0, v0 = np.array([0.4, 0.0]), np.array([0.2, -0.1]), [0.7, 0.4], [0.1, 0.0]
    tau, status = planar2.functions["impedance"].call(q, qd, x0, v0, [1.0, 2.0])
    assert status == 4 and np.all(np.isfinite(tau))
    J = ref.jacobian(md, q)
    fallback = (J.T @ spec.impedance.K @ ref.task_error(md, np.array(x0), q)
                + J.T @ spec.impedance.B @ (np.array(v0) - J @ qd) + ref.gravity_torque(md, q)
                + ref.bias(md, q, qd) + ref.friction(md, qd))
    assert np.allclose(tau, fallback, rtol=1e-12, atol=1e-12)
    # just above the threshold the full law is back, and bounded
    tau2, status2 = planar2.functions["impedance"].call([0.4, 0.01], qd, x0, v0, [1.0, 2.0])
    assert status2 == 0 and np.all(np.abs(tau2) < 1e6)


@pytest.mark.slow  # builds the Puma's C
def test_pose_statuses(puma):
    q = np.array([0.1, 0.4, -0.3, 0.2, 0.5, -0.1])
    fn = puma.functions["stiffness"]
    spec = spec_mod.load(ROOT / "specs" / "puma560.yaml")
    md = model_mod.build(spec)
    hold = holdref.reference_hold("stiffness", spec, md, q, None)  # S(q): no qd
    x0 = np.r_[0.4, 0.0, 0.4, 2.0, 0.0, 0.0, 0.0]  # quaternion of norm 2
    tau, status = fn.call(q, x0)
    assert status == 2 and close(tau, hold) and np.any(hold != 0)
    x0[3:] = [0.0, 0.0, 0.0, 0.0]
    assert fn.call(q, x0)[1] == 2
    x0[3:] = [1.0 + 5e-4, 0.0, 0.0, 0.0]  # close to unit: normalised, accepted
    assert fn.call(q, x0)[1] == 0
    # 180° orientation error: R0 = R·Rx(π)
    R = ref.tool_frame(md, q)[:3, :3]
    flipped = R @ np.diag([1.0, -1.0, -1.0])
    w = np.sqrt(max(0.0, 1 + np.trace(flipped @ R.T))) / 2  # of the error R0·Rᵀ
    quat = ref.task_x(md, q)[3:]  # quaternion of R; compose with x-axis half turn
    qw, qx, qy, qz = quat
    turned = np.array([-qx, qw, qz, -qy])  # quat ⊗ (0, 1, 0, 0)
    x0 = np.r_[ref.task_x(md, q)[:3], turned]
    tau, status = fn.call(q, x0)
    assert status == 3 and close(tau, hold)
    assert w < 1e-6  # the case really is a half turn
    for law in ("stiffness_damping", "impedance"):
        args = {"q": q, "qd": np.zeros(6), "x0": x0, "v0": np.zeros(6), "f_int": np.zeros(6)}
        f = puma.functions[law]
        assert f.call(**{a["name"]: args[a["name"]] for a in f.inputs})[1] == 3


@pytest.mark.slow
def test_every_nonfinite_input_element_is_caught(tmp_path):
    """Each number of each input of each function, NaN or ±inf, gives status 1 (the C
    checks inputs after computing; a missed element would leak NaNs or a wrong status),
    on a pose arm with run-time M, B, K; the outputs are zero, except a law's torque,
    which is the safe hold when q and qd are finite. The extreme finite doubles pass."""
    path = variant(tmp_path, "ur5", "ur5rt", runtime=("M", "B", "K"))
    ctl = load(path, out_dir=tmp_path / "gen")
    spec = spec_mod.load(path)
    md = model_mod.build(spec)
    rng = np.random.default_rng(3)
    good = {"q": rng.uniform(-1, 1, 6), "qd": rng.uniform(-1, 1, 6),
            "x0": np.r_[0.3, 0.2, 0.4, 1.0, 0.0, 0.0, 0.0], "v0": np.zeros(6),
            "f_int": np.zeros(6), "M": np.eye(6).ravel(), "B": 10 * np.eye(6).ravel(),
            "K": 100 * np.eye(6).ravel(), "tau": np.zeros(6)}
    for fn in ctl.functions.values():
        names = [a["name"] for a in fn.inputs]
        base = [good[k].copy() for k in names]
        for i, arr in enumerate(base):
            for j in range(arr.size):
                for bad in (np.nan, np.inf, -np.inf):
                    args = [a.copy() for a in base]
                    args[i][j] = bad
                    *outs, status = fn.call(*args)
                    assert status == 1, (fn.name, names[i], j, bad, status)
                    if fn.law in spec_mod.LAWS and names[i] not in ("q", "qd"):
                        want = holdref.reference_hold(fn.law, spec, md, good["q"], good["qd"])
                        assert close(outs[0], want), (fn.name, names[i], j)
                    else:
                        assert all(np.all(o == 0) for o in outs)
        for extreme in (np.finfo(float).max, -np.finfo(float).tiny, 5e-324, -0.0):
            args = [a.copy() for a in base]
            args[0][0] = extreme
            assert fn.call(*args)[-1] != 1, (fn.name, extreme)


@pytest.mark.slow  # compiles a variant
def test_runtime_impedance_not_positive_definite(tmp_path):
    path = variant(tmp_path, "planar2", "rt", runtime=("M",))
    ctl = load(path, out_dir=tmp_path / "gen")
    args = ([0.3, 0.8], [0.0, 0.0], [0.5, 0.3], [0, 0], [0, 0])
    tau, status = ctl.functions["impedance"].call(*args, M=np.diag([1.5, 1.5]))
    assert status == 0
    spec = spec_mod.load(path)
    hold = holdref.reference_hold("impedance", spec, model_mod.build(spec), args[0], args[1])
    for bad in (np.diag([1.5, -1.0]), np.zeros((2, 2)), np.array([[1.0, 2.0], [2.0, 1.0]]),
                np.array([[1.5, 0.1], [0.0, 1.5]])):  # the last: positive definite, not symmetric
        tau, status = ctl.functions["impedance"].call(*args, M=bad)
        assert status == 6 and close(tau, hold)


def test_reentrant_from_threads(planar2):
    """Concurrent calls from several threads give the same answers as serial calls."""
    from concurrent.futures import ThreadPoolExecutor

    rng = np.random.default_rng(3)
    qs = rng.uniform(-1, 1, (200, 2)) + [0, 1.0]
    serial = [planar2.stiffness_damping(q, [0.1, 0], [0.5, 0.3], [0, 0]) for q in qs]
    with ThreadPoolExecutor(4) as pool:
        par = list(pool.map(lambda q: planar2.stiffness_damping(q, [0.1, 0], [0.5, 0.3], [0, 0]), qs))
    assert all(np.array_equal(a, b) for a, b in zip(serial, par))


@pytest.mark.slow  # builds the Puma's C
def test_batch_entry_point_matches_single_calls(puma):
    rng = np.random.default_rng(5)
    fn = puma.functions["stiffness_damping"]
    N = 50
    q, qd, v0 = rng.uniform(-1, 1, (N, 6)), rng.uniform(-1, 1, (N, 6)), rng.normal(size=(N, 6))
    x0 = np.tile([0.4, 0.0, 0.4, 1.0, 0.0, 0.0, 0.0], (N, 1))
    x0[7] = [0.4, 0.0, 0.4, 2.0, 0.0, 0.0, 0.0]  # one bad quaternion: status 2, the hold
    tau, status = fn.batch(q, qd, x0, v0)
    for k in range(N):
        single, st = fn.call(q[k], qd[k], x0[k], v0[k])
        assert st == status[k] and np.array_equal(single, tau[k])
    spec = spec_mod.load(ROOT / "specs" / "puma560.yaml")
    hold = holdref.reference_hold("stiffness_damping", spec, model_mod.build(spec), q[7], qd[7])
    assert status[7] == 2 and close(tau[7], hold) and np.count_nonzero(status) == 1


@pytest.mark.slow  # compiles planar2 twice
def test_load_recompiles_a_changed_spec(tmp_path):
    path = variant(tmp_path, "planar2")
    args = ([0.3, 0.8], [0.5, 0.3])
    first = load(path, out_dir=tmp_path / "gen").stiffness(*args)
    path.write_text(edited(path.read_text(), [("K: 400.0", "K: 800.0")]))
    second = load(path, out_dir=tmp_path / "gen").stiffness(*args)
    assert not np.allclose(first, second)


@pytest.mark.slow  # four interpreters on a copy of the package
def test_generator_id_covers_subpackages_and_templates(tmp_path):
    """A cached compile is keyed by every source impgen generates from, not only the
    top-level modules: a changed C template or subpackage module gives a new id."""
    import shutil
    import subprocess
    import sys

    shutil.copytree(ROOT / "impgen", tmp_path / "impgen",
                    ignore=shutil.ignore_patterns("__pycache__"))
    probe = "from impgen.runtime.controller import _generator_id; print(_generator_id())"

    def generator_id():
        return subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, check=True,
                              capture_output=True, text=True).stdout.strip()

    ids = [generator_id()]
    for changed in ("codegen/templates/hold.c", "codegen/emit.py", "sim/run.py",
                    "contracts.py"):
        with open(tmp_path / "impgen" / changed, "a", encoding="utf-8") as fh:
            fh.write("\n")
        ids.append(generator_id())
    assert len(set(ids)) == len(ids), ids


@pytest.mark.slow  # compiles planar2 in float
def test_functions_explain_themselves(planar2, tmp_path):
    """help() and inspect.signature show each function's own arguments (shape, unit, frame),
    outputs and statuses, read from the manifest; repr names arm, precision and functions."""
    import inspect
    import json
    import pydoc

    manifest = json.loads((ROOT / "generated" / "planar2" / "planar2.json").read_text())
    docs = set()
    for entry in manifest["functions"]:
        fn = getattr(planar2, entry["law"])
        sig = inspect.signature(fn)
        assert list(sig.parameters) == [a["name"] for a in entry["inputs"]]
        for arg in entry["inputs"]:
            shape = "(" + ", ".join(map(str, arg["shape"])) + ("," if len(arg["shape"]) == 1
                                                                else "") + ")"
            assert sig.parameters[arg["name"]].annotation == f"{shape} float64, {arg['unit']}"
        text = pydoc.render_doc(fn, renderer=pydoc.plaintext)
        assert f"{entry['law']}{sig}" in text  # documented as a routine with its signature
        flat = " ".join(text.split())
        assert f"{entry['name']}: {entry['equation']}" in flat
        for arg in entry["inputs"] + entry["outputs"]:
            assert f"{arg['name']} : " in text and " ".join(arg["doc"].split()) in flat
        for code, status in entry["status_codes"].items():
            assert f"{code} {status['name']}: {' '.join(status['meaning'].split())}" in flat
        docs.add(fn.__doc__)
    assert len(docs) == len(manifest["functions"])  # no generic docstring shared
    sig = inspect.signature(planar2.impedance)
    assert "base frame" in planar2.impedance.__doc__ and str(sig.return_annotation).startswith(
        "tau (2,) float64, N*m")
    assert "W (2, 2) float64" in str(inspect.signature(planar2.mobility).return_annotation)
    text = repr(planar2)
    assert text.startswith("<impgen.Controller 'planar2': 2 joints, task planar, double "
                           "precision; functions stiffness, ")
    assert all(f["law"] in text for f in manifest["functions"])
    assert repr(planar2.gravity) == "<impgen function planar2_gravity(q)>"
    single = load(ROOT / "specs" / "planar2.yaml", out_dir=tmp_path / "f", precision="single")
    assert "single precision" in repr(single)
    assert "q: '(2,) float32, rad'" in str(inspect.signature(single.stiffness))
