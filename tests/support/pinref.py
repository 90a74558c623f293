"""Pinocchio's side of the checks of tests/arm/test_pinocchio.py and tests/spec/test_lock.py: its
model of a spec's URDF chain (:class:`Pin`), the laws written out in numpy on its
quantities (:func:`pin_law`), and the comparisons of an arm's quantities, laws and
building blocks with it (:func:`check_quantities`, :func:`check_laws`,
:func:`check_blocks`), which record the largest error per quantity in ERRORS. Imports
pinocchio: import this module after ``pytest.importorskip("pinocchio")``."""

import numpy as np
import pinocchio
import yaml

from impgen.law import quantities
from impgen.spec import read as spec_mod
from impgen.spec.sources import resolve
from impgen.verify import reference

from .arms import states
from .cases import vec
from .compiled import Arm

RTOL = 1e-9  # tests/arm/test_pinocchio.py says why
LWA = pinocchio.ReferenceFrame.LOCAL_WORLD_ALIGNED
ERRORS = {}  # (arm, quantity) -> largest relative error seen


# The Panda's elbow is straight (shoulder, elbow and wrist centres in line, their distance
# extremal) not at q4 = 0 but where its two 0.0825 m offsets line up: q4 = -(atan(0.0825 /
# 0.316) + atan(0.0825 / 0.384)) = -0.4670 rad.
PANDA_ELBOW_STRAIGHT = -(np.arctan2(0.0825, 0.316) + np.arctan2(0.0825, 0.384))
SINGULAR = {  # label, joints (0-based) set, value: the rest of q is random
    "ur5": [("wrist q5=1e-4", [4], 1e-4), ("elbow stretched q3=1e-4", [2], 1e-4),
            ("wrist q5=2e-2", [4], 2e-2), ("elbow and wrist q3=q5=1e-4", [2, 4], 1e-4),
            ("elbow stretched exactly q3=0", [2], 0.0)],
    "panda": [("elbow straight q4=q4*+1e-4", [3], PANDA_ELBOW_STRAIGHT + 1e-4),
              ("elbow straight, wrist q6=1e-4", [3, 5], [PANDA_ELBOW_STRAIGHT + 1e-4, 1e-4]),
              ("stretched up q2=q4=q6=1e-4", [1, 3, 5], 1e-4),
              ("stretched up q2=q4=q6=1e-2", [1, 3, 5], 1e-2),
              ("stretched up exactly q2=q4=q6=0", [1, 3, 5], 0.0)],
}


def near_singular(name, rng, n):
    """States near singularities: (label, q), the joints not set drawn at random."""
    out = []
    for label, joints, value in SINGULAR[name]:
        q = rng.uniform(-np.pi, np.pi, n)
        q[joints] = value
        out.append((label, q))
    return out


class Pin:
    """Pinocchio's model of a spec's URDF chain, in the spec's base frame: every joint off
    the chain locked by ``buildReducedModel`` at the spec's ``lock:`` position, or at 0 with
    its body's inertia zeroed (the links impgen leaves out) if the spec does not lock it."""

    def __init__(self, spec_path):
        self.spec = spec_mod.load(spec_path)
        doc = yaml.safe_load(spec_path.read_text())
        base, tip = doc["base"], doc["tip"]
        full = pinocchio.buildModelFromUrdf(str(resolve(doc["urdf"], spec_path.parent)))
        chain = [j.name for j in self.spec.joints]
        off = [i for i in range(1, full.njoints) if full.names[i] not in chain]
        lock, q_ref = doc.get("lock") or {}, pinocchio.neutral(full)
        for i in off:
            if full.names[i] in lock:
                value, at = lock[full.names[i]], full.idx_qs[i]
                # a continuous joint's configuration is (cos, sin)
                q_ref[at:at + full.nqs[i]] = ([value] if full.nqs[i] == 1
                                              else [np.cos(value), np.sin(value)])
            else:
                full.inertias[i] = pinocchio.Inertia.Zero()  # impgen leaves them out
        self.model = pinocchio.buildReducedModel(full, off, q_ref) if off else full
        assert list(self.model.names)[1:] == chain
        assert self.model.nq == self.model.nv == self.spec.n
        self.data = self.model.createData()
        self.tip = self.model.getFrameId(tip)
        pinocchio.framesForwardKinematics(self.model, self.data, pinocchio.neutral(self.model))
        base_pose = self.data.oMf[self.model.getFrameId(base)]
        self.Rb, self.pb = base_pose.rotation.copy(), base_pose.translation.copy()
        self.model.gravity = pinocchio.Motion(self.Rb @ np.array(self.spec.gravity), np.zeros(3))

    def _to_base(self, six):
        return np.concatenate([self.Rb.T @ six[:3], self.Rb.T @ six[3:]])

    def at(self, q, qd):
        """Everything at (q, qd), base frame: p, R, J (6×n), G, I, C+S, S, V."""
        m, d = self.model, self.data
        pinocchio.forwardKinematics(m, d, q, qd, np.zeros(m.nv))
        pinocchio.updateFramePlacements(m, d)
        pose = d.oMf[self.tip]
        acc = pinocchio.getFrameClassicalAcceleration(m, d, self.tip, LWA).vector
        pinocchio.computeJointJacobians(m, d, q)
        J = pinocchio.getFrameJacobian(m, d, self.tip, LWA)
        J = np.vstack([self.Rb.T @ J[:3], self.Rb.T @ J[3:]])
        inertia = pinocchio.crba(m, d, q).copy()
        inertia = np.triu(inertia) + np.triu(inertia, 1).T
        nle = pinocchio.nonLinearEffects(m, d, q, qd).copy()
        grav = pinocchio.computeGeneralizedGravity(m, d, q).copy()
        fric = m.damping * qd + m.friction * np.tanh(qd / 0.01)  # Coulomb eps as in spec.py
        return dict(p=self.Rb.T @ (pose.translation - self.pb), R=self.Rb.T @ pose.rotation,
                    J=J, G=self._to_base(acc), I=inertia, CS=nle, S=grav, V=fric)

    def rnea(self, q, qd, qdd):
        return pinocchio.rnea(self.model, self.data, q, qd, qdd).copy()

    def aba(self, q, qd, tau):
        return pinocchio.aba(self.model, self.data, q, qd, tau).copy()


def pin_law(law, arm, x, q, qd, x0, v0, f_int, singular=False):
    """Torque of ``law`` (DESIGN.md, "The laws") on Pinocchio's quantities ``x``; for the
    impedance law, ``singular`` selects the documented fallback of status 4."""
    spec, imp = arm.spec, arm.spec.impedance
    J = x["J"]
    R0 = pinocchio.Quaternion(*x0[3:7]).normalized().toRotationMatrix()
    e = np.concatenate([x0[:3] - x["p"], pinocchio.log3(R0 @ x["R"].T)])
    V = J @ qd
    spring = J.T @ imp.K @ e
    damper = J.T @ imp.B @ (v0 - V)
    comp = x["S"] if spec.gravity_compensation else 0.0
    if law == "stiffness":
        return spring + comp
    if law == "damping":
        return damper
    if law == "stiffness_damping":
        return spring + damper + comp
    if singular:  # status 4: the eq. (4)+(7) law plus inverse dynamics at zero acceleration
        return spring + damper + x["CS"] + x["V"]
    a_star = np.linalg.solve(imp.M, imp.K @ e + imp.B @ (v0 - V) + f_int)
    if spec.m == spec.n:  # eq. (15): qdd* = J⁻¹(a* − G), tau = I·qdd* + C + V + S − Jᵀ·F
        qdd = np.linalg.solve(J, a_star - x["G"])
        return arm.pin.rnea(q, qd, qdd) + x["V"] - J.T @ f_int
    # redundant: dynamically consistent, with the projected posture torque tau0
    ns = spec.null_space
    tau0 = ns.K @ (np.array(ns.q_rest) - q) - ns.B @ qd
    Y_Jt = np.linalg.solve(x["I"], J.T)
    lam = np.linalg.solve(J @ Y_Jt, a_star - x["G"] - J @ np.linalg.solve(x["I"], tau0))
    return J.T @ lam + x["CS"] + x["V"] - J.T @ f_int + tau0


class PinArm(Arm):
    """An :class:`~support.compiled.Arm` with its :class:`Pin` (``pin``) and its symbolic
    quantities (``fns``, impgen.law.quantities); ``name`` picks the near-singular states
    of SINGULAR."""

    def __init__(self, path, c, name=None):
        super().__init__(path, c, name)
        self.pin = Pin(self.path)
        self.fns = quantities(self.model)

    def record(self, quantity, ours, theirs):
        """The relative error of ``ours`` against Pinocchio's ``theirs`` (the norm of theirs
        floored at one SI unit), kept in ERRORS if the largest so far."""
        ours, theirs = np.asarray(ours, dtype=float), np.asarray(theirs, dtype=float)
        ours = ours.reshape(theirs.shape)
        err = np.linalg.norm(ours - theirs) / max(np.linalg.norm(theirs), 1.0)
        key = (self.name, quantity)
        ERRORS[key] = max(ERRORS.get(key, 0.0), err)
        return err


def all_states(arm, seed):
    """(label, q, qd): 12 random states, then the near-singular ones of ``arm.name``."""
    rng = np.random.default_rng(seed)
    n = arm.spec.n
    out = [("random", q, qd) for q, qd in states(rng, n, count=12)]
    out += [(label, q, rng.uniform(-2, 2, n)) for label, q in near_singular(arm.name, rng, n)]
    return out


def check_quantities(arm):
    """fk, J, G = J̇·qd, I(q), C + S and V of ``arm`` (a PinArm), symbolic and reference,
    against Pinocchio at the random and near-singular states: each within RTOL."""
    for label, q, qd in all_states(arm, 21):
        x = arm.pin.at(q, qd)
        p, R = arm.fns["fk"](q)
        T = reference.tool_frame(arm.model, q)
        checks = [
            ("fk position", vec(p), x["p"]), ("fk rotation", np.array(R), x["R"]),
            ("fk reference", T[:3, :4], np.column_stack([x["R"], x["p"]])),
            ("J symbolic", np.array(arm.fns["J"](q)), x["J"]),
            ("J reference", reference.jacobian(arm.model, q), x["J"]),
            ("G = Jdot.qd", vec(arm.fns["G"](q, qd)), x["G"]),
            ("G reference", reference.jdot_qd(arm.model, q, qd), x["G"]),
            ("I(q)", np.array(arm.fns["I"](q)), x["I"]),
            ("C + S", vec(arm.fns["C"](q, qd)) + vec(arm.fns["S"](q)), x["CS"]),
            ("V friction", vec(arm.fns["V"](qd)), x["V"]),
        ]
        for quantity, ours, theirs in checks:
            err = arm.record(quantity, ours, theirs)
            assert err <= RTOL, (arm.name, label, quantity, err)


def sample(rng, x):
    """Inputs near the current pose: x0 (position + quaternion w, x, y, z), v0, f_int."""
    R0 = x["R"] @ pinocchio.exp3(rng.normal(scale=0.1, size=3))
    quat = pinocchio.Quaternion(R0)
    x0 = np.concatenate([x["p"] + rng.normal(scale=0.05, size=3),
                         [quat.w, quat.x, quat.y, quat.z]])
    return x0, rng.normal(size=6), rng.normal(size=6)


def check_laws(arm):
    """Every law of ``arm``'s C against :func:`pin_law`, and its mobility and forward
    dynamics, at the random and near-singular states."""
    rng = np.random.default_rng(22)
    statuses = set()
    for label, q, qd in all_states(arm, 23):
        x = arm.pin.at(q, qd)
        x0, v0, f_int = sample(rng, x)
        inputs = dict(q=q, qd=qd, x0=x0, v0=v0, f_int=f_int)
        for law in arm.spec.laws:
            fn = arm.c.functions[law]
            tau, status = fn.call(**{a["name"]: inputs[a["name"]] for a in fn.inputs})
            assert status in ((0, 4) if law == "impedance" else (0,)), (label, law, status)
            if law == "impedance":
                # Which states count as singular is the law's policy (its status 4, tested
                # against the reference in test_law.py); here only: a truly singular J
                # (singular values 1e-2·threshold apart) must be caught, a well-conditioned
                # one (10·threshold) must not.
                sv = np.linalg.svd(x["J"], compute_uv=False)
                ratio, threshold = sv[-1] / sv[0], arm.spec.singular_threshold
                if ratio < 1e-2 * threshold or ratio > 10 * threshold:
                    assert status == (4 if ratio < threshold else 0), (label, ratio, status)
            tau_pin = pin_law(law, arm, x, q, qd, x0, v0, f_int, singular=status == 4)
            statuses.add((law, status))
            err = arm.record(f"tau {law}" + (" (singular)" if status == 4 else ""),
                             tau, tau_pin)
            tol = RTOL
            if law == "impedance" and status == 0:
                # the solve with J amplifies rounding by cond(J): 1e-9 up to cond 1e4, then
                # proportionally (near-singular states that the law still solves)
                sv = np.linalg.svd(x["J"], compute_uv=False)
                tol = RTOL * max(1.0, sv[0] / sv[-1] / 1e4)
            assert err <= tol, (arm.name, label, law, err, tol)
        if "forward_dynamics" in arm.c.functions:
            tau = rng.normal(size=arm.spec.n) * 10
            qdd, status = arm.c.functions["forward_dynamics"].call(q, qd, tau, f_int)
            assert status == 0
            # the environment's wrench enters as Jᵀ·f_int, friction as −V
            expected = arm.pin.aba(q, qd, tau + x["J"].T @ f_int - x["V"])
            assert arm.record("forward_dynamics", qdd, expected) <= RTOL, label
        if "mobility" in arm.c.functions:
            W, _, status = arm.c.functions["mobility"].call(q)
            expected = x["J"] @ np.linalg.solve(x["I"], x["J"].T)
            assert arm.record("mobility W", W, expected) <= RTOL, label
    assert ("impedance", 0) in statuses and ("impedance", 4) in statuses


def check_blocks(arm):
    """The building blocks of the generated C (impgen/law/blocks.py) against Pinocchio's
    CRBA, nonLinearEffects (+ friction), generalised gravity, LOCAL_WORLD_ALIGNED Jacobian
    and classical tip acceleration, at the random and near-singular states."""
    present = [f for f in ("mass_matrix", "bias", "gravity", "jacobian", "jacobian_dot_qd")
               if f in arm.c.functions]
    assert present, "the shipped URDF arms generate every building block"
    for label, q, qd in all_states(arm, 24):
        x = arm.pin.at(q, qd)
        want = {"mass_matrix": x["I"], "bias": x["CS"] + x["V"], "gravity": x["S"],
                "jacobian": x["J"][list(arm.spec.task.rows)], "jacobian_dot_qd": x["G"]}
        for name in present:
            fn = arm.c.functions[name]
            out, status = fn.call(*([q, qd][:len(fn.inputs)]))
            assert status == 0, (label, name, status)
            err = arm.record(name, out, want[name])
            assert err <= RTOL, (arm.name, label, name, err)
