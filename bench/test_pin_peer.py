"""Standalone check of the Pinocchio C++ peer (bench/pinocchio_bench.cpp); not a pytest file.

    python bench/test_pin_peer.py [--states 256] [--batches 41] [--reps 20]
                                  [--out-dir build/pin_peer] [--seed 7]

For the UR5 (base_link → tool0, n = 6, eq. 15 with J⁻¹) and the Panda (panda_link0 →
panda_hand, n = 7, dynamically consistent with null-space posture impedance), with
M = diag(5,5,5,.5,.5,.5), B = diag(80,80,80,4,4,4), K = diag(800,800,800,40,40,40) and, for
the Panda, K_n = 10·1, B_n = 2·1, q_rest = the "ready" pose, it

1. checks the rebuilt model against the URDF model (pin_model.frame_placement_check);
2. draws random states: q uniform in ±π, rejecting near-singular J (σ_min/σ_max < 0.02,
   condition number above 50), qd in ±1, x0 near the current tool pose (5 cm, 0.1 rad; the
   quaternion scaled off unit norm by up to ±1e-3, to exercise the normalisation), v0 and
   f_int small random; for the run-time-gains variant each state also carries M, B, K:
   the diagonal gains above plus a random symmetric perturbation (M stays SPD);
3. builds the peer once with build_pinocchio_bench (or reuses it) and writes a model file
   per arm and gain mode (constant, run-time);
4. runs --check and compares tau with an independent numpy computation of the same
   formulas on Python pinocchio's quantities, taken from the URDF model itself (not the
   generated header): tolerance 1e-9 relative (error norm over max(|tau|, 1 N·m));
5. if generated/<arm>/<arm>.c exists (impgen's committed output), compiles it into a
   temporary shared library and compares its <arm>_impedance with the peer at the same
   states (constant gains): same formulas, different implementation;
6. prints the timing JSON of each variant.
Exit status 0 if every check passes.
"""

import argparse
import ctypes
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pinocchio

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
import pin_model  # noqa: E402

RTOL = 1e-9
LWA = pinocchio.ReferenceFrame.LOCAL_WORLD_ALIGNED
GAINS = dict(M=[5.0, 5.0, 5.0, 0.5, 0.5, 0.5], B=[80.0, 80.0, 80.0, 4.0, 4.0, 4.0],
             K=[800.0, 800.0, 800.0, 40.0, 40.0, 40.0])
PANDA_NS = dict(K_n=10.0, B_n=2.0, q_rest=[0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])


def _erd(rel):
    """A file of the example-robot-data package (installed as cmeel data)."""
    for parent in Path(pinocchio.__file__).resolve().parents:
        if parent.name == "cmeel.prefix":
            path = parent / "share" / "example-robot-data" / rel
            if path.exists():
                return path
    try:
        import example_robot_data
        return Path(example_robot_data.getModelPath(rel)) / rel
    except ImportError:
        pass
    raise FileNotFoundError(f"example-robot-data: {rel}")


ARMS = {
    "ur5": dict(urdf=_erd("robots/ur_description/urdf/ur5_robot.urdf"), base="base_link",
                tip="tool0", gains=dict(GAINS)),
    "panda": dict(urdf=_erd("robots/panda_description/urdf/panda.urdf"), base="panda_link0",
                  tip="panda_hand", gains=dict(GAINS, **PANDA_NS)),
}


class Reference:
    """Python pinocchio straight from the URDF, the chain reduced as impgen does."""

    def __init__(self, urdf, base, tip, gravity=(0.0, 0.0, -9.81)):
        full = pinocchio.buildModelFromUrdf(str(urdf))
        tip_joint = full.frames[full.getFrameId(tip)].parentJoint
        chain = set(full.supports[tip_joint]) - {0}
        off = [i for i in range(1, full.njoints) if i not in chain]
        for i in off:  # impgen leaves the links below off-chain joints out
            full.inertias[i] = pinocchio.Inertia.Zero()
        self.model = (pinocchio.buildReducedModel(full, off, pinocchio.neutral(full))
                      if off else full)
        self.data = self.model.createData()
        self.tip = self.model.getFrameId(tip)
        self.n = self.model.nv
        pinocchio.framesForwardKinematics(self.model, self.data, pinocchio.neutral(self.model))
        oMb = self.data.oMf[self.model.getFrameId(base)]
        self.Rb, self.pb = oMb.rotation.copy(), oMb.translation.copy()
        self.model.gravity = pinocchio.Motion(self.Rb @ np.asarray(gravity), np.zeros(3))

    def at(self, q, qd):
        m, d = self.model, self.data
        pinocchio.forwardKinematics(m, d, q, qd, np.zeros(m.nv))
        pinocchio.updateFramePlacements(m, d)
        T = d.oMf[self.tip]
        acc = pinocchio.getFrameClassicalAcceleration(m, d, self.tip, LWA).vector.copy()
        pinocchio.computeJointJacobians(m, d, q)
        J = pinocchio.getFrameJacobian(m, d, self.tip, LWA).copy()
        Rb = self.Rb
        J = np.vstack([Rb.T @ J[:3], Rb.T @ J[3:]])
        G = np.concatenate([Rb.T @ acc[:3], Rb.T @ acc[3:]])
        inertia = pinocchio.crba(m, d, q).copy()
        inertia = np.triu(inertia) + np.triu(inertia, 1).T
        h = pinocchio.nonLinearEffects(m, d, q, qd).copy()
        h += m.damping * qd + m.friction * np.tanh(qd / pin_model.COULOMB_EPS)  # V(qd)
        return dict(p=Rb.T @ (T.translation - self.pb), R=Rb.T @ T.rotation, J=J, G=G,
                    I=inertia, h=h)


def quat_to_R(w, x, y, z):
    s = np.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / s, x / s, y / s, z / s
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def rotvec(R):
    """Rotation vector of R (angle below π)."""
    c = np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)
    theta = np.arccos(c)
    vee = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if theta < 1e-8:
        return 0.5 * vee
    return theta / (2.0 * np.sin(theta)) * vee


def law_numpy(x, q, qd, x0, v0, f_int, M, B, K, ns=None):
    """eq. (15) regrouped (DESIGN.md), pose task, numpy on pinocchio's quantities."""
    J = x["J"]
    e = np.concatenate([x0[:3] - x["p"], rotvec(quat_to_R(*x0[3:7]) @ x["R"].T)])
    V = J @ qd
    a_star = np.linalg.solve(M, K @ e + B @ (v0 - V) + f_int)
    n = J.shape[1]
    if n == 6:
        qdd = np.linalg.solve(J, a_star - x["G"])
        return x["I"] @ qdd + x["h"] - J.T @ f_int
    Kn, Bn, q_rest = ns
    tau0 = Kn @ (q_rest - q) - Bn @ qd
    W = J @ np.linalg.solve(x["I"], J.T)
    lam = np.linalg.solve(W, a_star - x["G"] - J @ np.linalg.solve(x["I"], tau0))
    return J.T @ lam + x["h"] - J.T @ f_int + tau0


def draw_states(ref, count, rng):
    """Records (const layout), per-state (M, B, K) for the run-time layout, and quantities."""
    n = ref.n
    recs, gains, xs = [], [], []
    rejected = 0
    while len(recs) < count:
        q = rng.uniform(-np.pi, np.pi, n)
        qd = rng.uniform(-1.0, 1.0, n)
        x = ref.at(q, qd)
        sv = np.linalg.svd(x["J"], compute_uv=False)
        if sv[-1] < 0.02 * sv[0]:
            rejected += 1
            continue
        R0 = x["R"] @ pinocchio.exp3(rng.normal(scale=0.1, size=3))
        quat = pinocchio.Quaternion(R0)
        wxyz = np.array([quat.w, quat.x, quat.y, quat.z]) * (1.0 + rng.uniform(-1e-3, 1e-3))
        x0 = np.concatenate([x["p"] + rng.normal(scale=0.05, size=3), wxyz])
        v0 = rng.normal(scale=0.1, size=6)
        f_int = rng.normal(scale=2.0, size=6)
        recs.append(np.concatenate([q, qd, x0, v0, f_int]))
        xs.append(x)
        A = rng.normal(size=(6, 6))
        Mg = np.diag(GAINS["M"]) + 0.02 * (A + A.T)  # symmetric; SPD checked below
        Mg = Mg if np.linalg.eigvalsh(Mg).min() > 0.1 else np.diag(GAINS["M"])
        Bg = np.diag(GAINS["B"]) + rng.normal(scale=1.0, size=(6, 6))
        Kg = np.diag(GAINS["K"]) + rng.normal(scale=10.0, size=(6, 6))
        gains.append((Mg, Bg, Kg))
    return np.array(recs), gains, xs, rejected


def impgen_tau(arm, recs, n):
    """tau of impgen's committed generated C (<arm>_impedance), or None if absent."""
    src = ROOT / "generated" / arm / f"{arm}.c"
    if not src.exists():
        return None, None
    with tempfile.TemporaryDirectory() as tmp:
        lib = Path(tmp) / f"lib{arm}.so"
        subprocess.run(["cc", "-std=c99", "-O2", "-fPIC", "-shared", f"-I{src.parent}",
                        "-o", str(lib), str(src), "-lm"], check=True)
        so = ctypes.CDLL(str(lib))
        fn = getattr(so, f"{arm}_impedance")
        P = ctypes.POINTER(ctypes.c_double)
        fn.argtypes = [P] * 6
        fn.restype = ctypes.c_int
        taus, statuses = [], []
        for r in recs:
            parts = np.split(np.ascontiguousarray(r), np.cumsum([n, n, 7, 6])[:4])
            parts = [np.ascontiguousarray(p) for p in parts]
            out = np.zeros(n)
            st = fn(*[p.ctypes.data_as(P) for p in parts], out.ctypes.data_as(P))
            taus.append(out)
            statuses.append(st)
        return np.array(taus), np.array(statuses)


def rel_err(a, b):
    return np.linalg.norm(a - b, axis=1) / np.maximum(np.linalg.norm(b, axis=1), 1.0)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--states", type=int, default=256)
    ap.add_argument("--batches", type=int, default=41)
    ap.add_argument("--reps", type=int, default=20)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--out-dir", default=str(ROOT / "build" / "pin_peer"))
    ap.add_argument("--arms", default="ur5,panda")
    args = ap.parse_args()
    out_dir = Path(args.out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    arms = args.arms.split(",")
    ok = True

    print(f"pinocchio {pinocchio.__version__}; binaries in {out_dir}")
    for arm in arms:
        a = ARMS[arm]
        errs = pin_model.frame_placement_check(a["urdf"], a["base"], a["tip"])
        print(f"[{arm}] rebuilt model vs URDF model, max rel. error: "
              + ", ".join(f"{k} {v:.1e}" for k, v in errs.items()))

    t0 = time.perf_counter()
    exe = pin_model.build_pinocchio_bench(out_dir)
    print(f"peer {exe.name} ready in {time.perf_counter() - t0:.0f} s (compiled in "
          f"{pin_model.compile_seconds(exe)} s; a cached binary is reused)")
    models = {(arm, rt): pin_model.write_model_file(
        ARMS[arm]["urdf"], ARMS[arm]["base"], ARMS[arm]["tip"], ARMS[arm]["gains"], rt,
        out_dir / f"{arm}_{'rt' if rt else 'const'}.model") for arm in arms for rt in (False, True)}

    results = {}
    for arm in arms:
        a = ARMS[arm]
        ref = Reference(a["urdf"], a["base"], a["tip"])
        n = ref.n
        rng = np.random.default_rng(args.seed)
        recs, gains, xs, rejected = draw_states(ref, args.states, rng)
        ns = None
        if n > 6:
            ns = (np.eye(n) * a["gains"]["K_n"], np.eye(n) * a["gains"]["B_n"],
                  np.array(a["gains"]["q_rest"]))
        Mc, Bc, Kc = (np.diag(a["gains"][k]) for k in ("M", "B", "K"))
        with tempfile.TemporaryDirectory() as tmp:
            f_const = pin_model.write_states(Path(tmp) / f"{arm}_const.bin", recs)
            rt = np.array([np.concatenate([r, Mg.ravel(), Bg.ravel(), Kg.ravel()])
                           for r, (Mg, Bg, Kg) in zip(recs, gains)])
            f_rt = pin_model.write_states(Path(tmp) / f"{arm}_rt.bin", rt)
            for runtime, fname in ((False, f_const), (True, f_rt)):
                model = models[(arm, runtime)]
                tau_c = pin_model.run_check(exe, model, fname, n)
                tau_np = []
                for r, x, (Mg, Bg, Kg) in zip(recs, xs, gains):
                    q, qd = r[:n], r[n:2 * n]
                    x0, v0, f_int = r[2 * n:2 * n + 7], r[2 * n + 7:2 * n + 13], r[2 * n + 13:]
                    M, B, K = (Mg, Bg, Kg) if runtime else (Mc, Bc, Kc)
                    tau_np.append(law_numpy(x, q, qd, x0, v0, f_int, M, B, K, ns))
                tau_np = np.array(tau_np)
                err = rel_err(tau_c, tau_np)
                label = "run-time" if runtime else "constant"
                passed = bool(np.all(np.isfinite(tau_c)) and err.max() <= RTOL)
                ok &= passed
                print(f"[{arm}] {label} gains: tau vs numpy on Python pinocchio, {len(recs)} "
                      f"states ({rejected} near-singular draws rejected): max rel. error "
                      f"{err.max():.2e}, median {np.median(err):.1e}, "
                      f"max |tau| {np.abs(tau_np).max():.1f} N·m -> "
                      f"{'PASS' if passed else 'FAIL'}")
                if not runtime:
                    tau_i, st = impgen_tau(arm, recs, n)
                    if tau_i is not None:
                        good = st == 0
                        e_i = rel_err(tau_c[good], tau_i[good])
                        passed_i = bool(good.all() and e_i.max() <= RTOL)
                        ok &= passed_i
                        print(f"[{arm}] constant gains: tau vs impgen's generated/{arm}/{arm}.c: "
                              f"statuses {sorted(set(st.tolist()))}, max rel. error "
                              f"{e_i.max():.2e} -> {'PASS' if passed_i else 'FAIL'}")
                res = pin_model.run_timing(exe, model, fname, args.batches, args.reps)
                results[(arm, label)] = res
                print(f"[{arm}] {label} gains timing: {json.dumps(res)}")

    print("\nmedian ns per call (min), Pinocchio C++ peer:")
    for (arm, label), res in results.items():
        print(f"  {arm:6s} {label:9s} gains: {res['median_ns']:9.2f} ({res['min_ns']:.2f}), "
              f"{res['states']} states, status_sum {res['status_sum']}")
    print("ALL CHECKS PASS" if ok else "SOME CHECKS FAILED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
