"""The redundant impedance law just above its singularity threshold, against a 40-digit
reference (tests/support/mpref.py): every form the law may be built with, and the generated C.

Near a singularity the law's measure μ = min|R_ii|/max|R_ii| (QR of Jᵀ) is small and
κ(J) ≈ 1/μ: a form that went through J·I⁻¹·Jᵀ squared that (κ² ≈ 1e7–1e8 at
μ = 1.2e-4..1e-3) and lost up to 5e-7 of |tau|; the forms on an orthonormal basis of J's
rows lose about κ·ε ≈ 1e-12 (measured: within 3e-11 on these arms).

Tolerance: 1e-9 of max(|tau|∞, 1 N·m), as in tests/support/cases.py: the reference is exact to
far below double rounding, so what is left is the law's own rounding, κ(J)·κ(I)·ε at most
(about 1e-10 here); the floor of one SI unit judges a torque that is small in exact
arithmetic against the rounding of the terms it is made of, not against itself.
"""

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from support import mpref
from support.arms import random_spec, random_x0, write_spec
from impgen import law as law_mod, load
from impgen.arm import model as model_mod
from impgen.verify import reference as ref
from impgen.spec import read as spec_mod

RTOL = 1e-9
BAND = (1.2, 10.0)  # states with μ in BAND·threshold: regular, as close to singular as that
# (n joints, task, null-space posture impedance); seeds 3000 + index
ARMS = [(4, "planar", False), (5, "position", True), (6, "planar", True), (7, "pose", True),
        (9, "pose", False), (10, "position", True)]
FORMS = ("crba", "aba", "null_space")  # the order of impgen.law.impedance's candidates


def measure(md, q):
    return ref.singularity_measure(ref.jacobian(md, q))


def singular(md, q, iters=30):
    """A configuration near q where J loses rank, or None: Gauss–Newton with minimum-norm
    steps on Jᵀ(q)·u = 0, |u| = 1 (n + 1 equations in q and u)."""
    n, m = md.n, md.m
    u = np.linalg.svd(ref.jacobian(md, q))[0][:, -1]
    h = 1e-7  # forward differences of J: the solve only has to converge, not be exact
    for _ in range(iters):
        J = ref.jacobian(md, q)
        r = np.concatenate([J.T @ u, [u @ u - 1]])
        if np.linalg.norm(r) < 1e-14:
            return q
        A = np.zeros((n + 1, n + m))
        for k in range(n):
            A[:n, k] = (ref.jacobian(md, q + h * np.eye(n)[k]) - J).T @ u / h
        A[:n, n:], A[n, n:] = J.T, 2 * u
        step = np.linalg.lstsq(A, -r, rcond=None)[0]
        step *= min(1.0, 0.5 / np.linalg.norm(step))
        q, u = q + step[:n], u + step[n:]
    return None


def near_singular(md, rng, threshold):
    """q with μ within 5 % of a random target in BAND·threshold: a singular configuration,
    then bisection along a random direction away from it (None if none was found)."""
    for _ in range(20):
        qs = singular(md, rng.uniform(-np.pi, np.pi, md.n))
        d = rng.normal(size=md.n)
        d *= 0.2 / np.linalg.norm(d)
        if qs is None or measure(md, qs) > BAND[0] * threshold \
                or measure(md, qs + d) < BAND[1] * threshold:
            continue
        target = threshold * np.exp(rng.uniform(*np.log(BAND)))
        lo, hi = 0.0, 1.0
        for _ in range(100):
            t = 0.5 * (lo + hi)
            mu = measure(md, qs + t * d)
            if abs(np.log(mu / target)) < 0.05:
                return qs + t * d
            lo, hi = (t, hi) if mu < target else (lo, t)
    return None  # e.g. two prismatic joints of a planar arm that keep J's rank


def forms(spec, md, monkeypatch):
    """The impedance law built with each of its forms alone (as tests/law/test_law.py)."""
    out = []
    for pick in range(len(FORMS)):
        monkeypatch.setattr(law_mod.impedance, "cheapest", lambda c, p=pick: c[p])
        alone = replace(spec, laws=("impedance",), functions=())
        out.append(law_mod.build_laws(alone, md)[0])
    monkeypatch.undo()
    return out


@pytest.mark.slow
@pytest.mark.cc
@pytest.mark.parametrize("index", [  # 6 joints and more: the campaign
    pytest.param(i, marks=pytest.mark.campaign if n >= 6 else ()) for i, (n, _, _) in enumerate(ARMS)],
                         ids=[f"{n}{task}{'_ns' if ns else ''}" for n, task, ns in ARMS])
def test_redundant_law_near_singular(index, tmp_path, monkeypatch):
    n, task, posture = ARMS[index]
    rng = np.random.default_rng(3000 + index)
    null = {"K": 10.0, "B": 2.0, "q_rest": [0.1] * n} if posture else None
    q = None
    while q is None:  # redraw arms whose J never loses rank
        path = write_spec(tmp_path / "arm.yaml", random_spec(rng, n, task, name=f"acc{index}",
                                                             null_space=null))
        spec = spec_mod.load(path)
        md = model_mod.build(spec)
        threshold = spec.singular_threshold
        q = near_singular(md, rng, threshold)
    laws = forms(spec, md, monkeypatch)
    c = load(path, out_dir=tmp_path / "gen").functions["impedance"]
    for k in range(3):
        q = q if k == 0 else near_singular(md, rng, threshold)
        assert BAND[0] * threshold < float(mpref.measure(md, q)) < BAND[1] * threshold
        qd = rng.uniform(-2, 2, n)
        x0 = random_x0(rng, task, ref.task_x(md, q))
        v0, f_int = rng.normal(size=md.m), rng.normal(size=md.m)
        tau_ref = mpref.impedance(md, spec, q, qd, x0, v0, f_int)
        scale = max(np.max(np.abs(tau_ref)), 1.0)
        for form, law in zip(FORMS, laws):
            tau, status = law.evaluate(q=q, qd=qd, x0=x0, v0=v0, f_int=f_int)
            err = np.max(np.abs(tau - tau_ref)) / scale
            assert status == 0 and err <= RTOL, (form, err)
        tau, status = c.call(q, qd, x0, v0, f_int)
        err = np.max(np.abs(tau - tau_ref)) / scale
        assert status == 0 and err <= RTOL, ("C", err)


@pytest.mark.parametrize("n, task, posture", [
    (3, "position", False), (7, "pose", True), (5, "planar_pose", True),
    pytest.param(6, "pose", False, marks=pytest.mark.slow)])
def test_mpref_agrees_with_reference(tmp_path, n, task, posture):
    """The 40-digit reference itself against the double reference (different algorithms
    for C and for the redundant law) on regular states, square and redundant arms."""
    rng = np.random.default_rng(n)
    null = {"K": 10.0, "B": 2.0, "q_rest": [0.1] * n} if posture else None
    spec = spec_mod.load(write_spec(tmp_path / "arm.yaml",
                                    random_spec(rng, n, task, null_space=null)))
    md = model_mod.build(spec)
    imp = spec.impedance
    params = SimpleNamespace(M=imp.M, B=imp.B, K=imp.K, null_space=spec.null_space,
                             singular_threshold=spec.singular_threshold)
    checked = 0
    while checked < 3:
        q, qd = rng.uniform(-np.pi, np.pi, n), rng.uniform(-2, 2, n)
        if measure(md, q) < 1e-2:
            continue  # regular states only: there the double reference is accurate too
        x0 = random_x0(rng, task, ref.task_x(md, q))
        v0, f_int = rng.normal(size=md.m), rng.normal(size=md.m)
        tau_ref, status = ref.impedance(md, params, q, qd, x0, v0, f_int)
        tau = mpref.impedance(md, spec, q, qd, x0, v0, f_int)
        assert status == 0
        assert np.max(np.abs(tau - tau_ref)) <= RTOL * max(np.max(np.abs(tau_ref)), 1.0)
        checked += 1
