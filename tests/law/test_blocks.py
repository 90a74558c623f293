"""The plant's building blocks in generated C (mass_matrix, bias, gravity, jacobian,
jacobian_dot_qd; impgen/law/blocks.py), through impgen.load, against the numpy reference
(link-by-link inertia, Christoffel-symbol Coriolis torques, column-formula J and J̇·qd: other
algorithms than the generated RNEA and CRBA) on the example YAML arms at random and
near-singular states; their batch and NaN behaviour; and the spec key ``functions:``.
Pinocchio checks them on the URDF arms in tests/arm/test_pinocchio.py, tests/law/test_law.py on
random arms.

Tolerance: 1e-9 relative with the one-SI-unit floor of cases.py (different algorithms
agree to rounding times modest lever arms; a near-singular state conditions none of these
quantities, which are all polynomial in sin, cos and qd).
"""

import json

import numpy as np
import pytest

from support.arms import states
from support.cases import ROOT, close, tiered
from support.specs import variant
from impgen import codegen, load
from impgen.arm import model as model_mod
from impgen.verify import reference as ref
from impgen.spec import read as spec_mod
from impgen.__main__ import main
from impgen.contracts import OTHERS
from impgen.pipeline import validate

pytestmark = pytest.mark.cc
BLOCKS = ("mass_matrix", "bias", "gravity", "jacobian", "jacobian_dot_qd")
NEAR_SINGULAR = {  # joints (0-based) set to each value, the rest random
    "planar2": [([1], 0.0), ([1], 1e-4), ([1], np.pi - 1e-4)],  # stretched, folded
    "arm3_planar": [([1, 2], 0.0), ([1, 2], 1e-4)],
    "puma560": [([4], 0.0), ([4], 1e-4), ([2], 0.0)],  # wrist, then the elbow
}


def expected(model, name, q, qd):
    """The block ``name`` at (q, qd) from the reference, in the C's shape."""
    if name == "mass_matrix":
        return ref.mass_matrix(model, q)
    if name == "bias":  # C(q, qd)·qd + V(qd) + S(q)
        return ref.bias(model, q, qd) + ref.friction(model, qd) + ref.gravity_torque(model, q)
    if name == "gravity":
        return ref.gravity_torque(model, q)
    if name == "jacobian":
        return ref.jacobian(model, q)
    return ref.jdot_qd(model, q, qd)


def call(ctl, name, q, qd):
    fn = ctl.functions[name]
    return fn.call(*([q, qd][:len(fn.inputs)]))


def _states(name, n):
    rng = np.random.default_rng(31)
    out = states(rng, n, count=8)
    for joints, value in NEAR_SINGULAR[name]:
        q = rng.uniform(-np.pi, np.pi, n)
        q[joints] = value
        out.append((q, rng.uniform(-2, 2, n)))
    return out


@pytest.mark.parametrize("path", tiered([ROOT / "specs" / f"{name}.yaml"
                                         for name in NEAR_SINGULAR]))
def test_blocks_match_reference(path):
    spec = spec_mod.load(path)
    model = model_mod.build(spec)
    ctl = load(ROOT / "generated" / spec.name)
    assert set(BLOCKS) <= set(ctl.functions)
    for q, qd in _states(spec.name, model.n):
        for name in BLOCKS:
            out, status = call(ctl, name, q, qd)
            assert status == 0, (name, status)
            assert close(out, expected(model, name, q, qd)), (name, q)
        inertia = call(ctl, "mass_matrix", q, qd)[0]
        assert np.array_equal(inertia, inertia.T)  # symmetric to the bit, as written
        assert np.linalg.eigvalsh(inertia)[0] > 0


def test_blocks_compose_the_plant():
    """I·qdd + bias = tau + Jᵀ·f_int with qdd from the generated forward_dynamics, and
    dV/dt = J·qdd + G: the blocks and the plant function share eq. (14)'s signs."""
    ctl = load(ROOT / "generated" / "planar2")
    rng = np.random.default_rng(32)
    for q, qd in states(rng, 2, count=5):
        tau, f = rng.normal(size=2) * 5, rng.normal(size=2)
        qdd, _ = ctl.forward_dynamics.call(q, qd, tau, f)
        inertia, J = ctl.mass_matrix(q), ctl.jacobian(q)
        assert close(inertia @ qdd + ctl.bias(q, qd), tau + J.T @ f)
        _, v = ctl.endpoint(q, qd)
        assert close(v, J @ qd)


def test_batch_equals_single_calls():
    ctl = load(ROOT / "generated" / "planar2")
    rng = np.random.default_rng(33)
    N = 20
    q, qd = rng.uniform(-np.pi, np.pi, (N, 2)), rng.uniform(-2, 2, (N, 2))
    q[3, 1] = np.nan  # one bad state: its status, zero outputs, the others untouched
    for name in BLOCKS:
        fn = ctl.functions[name]
        out, status = fn.batch(*([q, qd][:len(fn.inputs)]))
        for k in range(N):
            single, st = call(ctl, name, q[k], qd[k])
            assert st == status[k] and np.array_equal(single, out[k]), (name, k)
        assert status[3] == 1 and not out[3].any() and np.count_nonzero(status) == 1


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_nonfinite_input_gives_status_and_zero_outputs(bad):
    ctl = load(ROOT / "generated" / "planar2")
    good = (np.array([0.3, 1.1]), np.array([0.5, -0.2]))
    for name in BLOCKS:
        fn = ctl.functions[name]
        for i in range(len(fn.inputs)):
            for j in range(2):
                args = [a.copy() for a in good[:len(fn.inputs)]]
                args[i][j] = bad
                out, status = fn.call(*args)
                assert status == 1 and not out.any(), (name, i, j)
        assert set(fn.status_codes) == {0, 1, 5}


def test_functions_selects_what_is_generated(tmp_path):
    """`functions: [bias, gravity]` generates the laws and those two, nothing else, and the
    header and manifest say so; with gravity compensation off the bias still holds S(q)."""
    path = variant(tmp_path, "planar2", "sel",
                   [("gravity_compensation: true", "gravity_compensation: false")],
                   append="functions: [gravity, bias]\n")
    spec, model, laws, step = validate(path)
    assert spec.functions == ("bias", "gravity")  # registry order
    files = codegen.render(spec, model, laws, step)
    manifest = json.loads(files["sel.json"])
    assert [f["law"] for f in manifest["functions"]] == list(spec.laws) + ["bias", "gravity"]
    header = files["sel.h"]
    assert "int sel_gravity(const double *q, double *S);" in header
    assert "int sel_bias(const double *q, const double *qd, double *bias);" in header
    for absent in set(OTHERS) - {"bias", "gravity"}:
        assert f"sel_{absent}(" not in header and f"sel_{absent}(" not in files["sel.c"]
    assert "The other functions (bias, gravity) return zero" in header
    assert "whatever gravity_compensation says" in header
    codegen.write(files, tmp_path / "gen")
    ctl = load(tmp_path / "gen")
    assert set(ctl.functions) == set(spec.laws) | {"bias", "gravity"}
    q, qd = np.array([0.4, -0.7]), np.array([0.3, 1.2])
    assert np.linalg.norm(ref.gravity_torque(model, q)) > 1  # gravity does act
    assert close(ctl.bias(q, qd), expected(model, "bias", q, qd))
    assert close(ctl.gravity(q), ref.gravity_torque(model, q))
    # and the stiffness law, without compensation, holds no gravity
    assert close(ctl.stiffness(q, ref.task_x(model, q)), np.zeros(2))


def test_functions_empty_generates_the_laws_alone(tmp_path, capsys):
    path = variant(tmp_path, "planar2", "bare", append="functions: []\n")
    assert main(["check", str(path)]) == 0  # the nominal check needs no endpoint
    assert capsys.readouterr().out.rstrip().endswith("; other functions none")
    spec, model, laws, step = validate(path)
    assert spec.functions == () and [law.name for law in laws] == list(spec.laws)
    header = codegen.render(spec, model, laws, step)["bare.h"]
    assert "The other functions" not in header and "bare_endpoint(" not in header
    assert spec_mod.load(ROOT / "specs" / "planar2.yaml").functions == OTHERS
