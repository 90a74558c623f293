"""Support for the stateful step's tests: spec variants with ``stages``, the independent
step of impgen.verify.refstep set up for a spec, the state's fields by name, and random
traces of good and bad inputs."""

from types import SimpleNamespace

import numpy as np

from . import ROOT
from .specs import variant
from impgen import load
from impgen.arm import model as model_mod
from impgen.law import hold_damping
from impgen.pipeline import compile_spec
from impgen.spec import read as spec_mod
from impgen.verify import refstep

PLANAR2 = (ROOT / "specs" / "planar2.yaml").read_text()
ARM3 = (ROOT / "specs" / "arm3_planar.yaml").read_text()
IMPEDANCE = "impedance:\n  M: 1.5     # kg\n  B: 20.0    # N·s/m\n  K: 400.0   # N/m\n"
assert IMPEDANCE in PLANAR2


def stages_text(tank=(0.5, 0.1, 1.0), rate=1000.0, tau=0.05, max_dt=0.01):
    """A ``stages:`` section (None leaves a stage out)."""
    lines = ["stages:"]
    if tank is not None:
        lines.append(f"  energy_tank: {{initial: {tank[0]}, min: {tank[1]}, max: {tank[2]}}}")
    if rate is not None:
        lines.append(f"  torque_rate_limit: {rate}")
    if tau is not None:
        lines.append(f"  command_filter: {tau}")
    if max_dt is not None:
        lines.append(f"  max_dt: {max_dt}")
    return "\n".join(lines) + "\n"


# The variants the traces run on: name: (shipped spec, edits, text added)
VARIANTS = {
    # planar2, a potential affine in its command: the tank's closed form
    "p2c": ("planar2", [(IMPEDANCE, "commands:\n  k: {default: 1.0, min: 0.1, max: 4.0}\n"
                                    "impedance:\n  M: 1.5\n  B: 20.0\n"
                                    "  K: {potential: \"k*200*(e[0]**2 + e[1]**2)\"}\n")],
            stages_text()),
    # not affine in k (the bisection), B a matrix of a second command (the refill reads it)
    "p2q": ("planar2", [(IMPEDANCE, "commands:\n  k: {default: 1.0, min: 0.1, max: 4.0}\n"
                                    "  b: {default: 1.0, min: 0.2, max: 2.0}\n"
                                    "impedance:\n  M: 1.5\n  B: \"20*b\"\n"
                                    "  K: {potential: \"k**2*200*(e[0]**2 + e[1]**2)\"}\n")],
            stages_text(tank=(0.2, 0.05, 0.4), rate=500.0)),
    # square planar_pose arm, run-time M, B, K, torque limits: the angle in the refill
    "a3rt": ("arm3_planar", [
        ("task: planar", "task: planar_pose"),
        ("null_space:\n  K: 20.0\n  B: 5.0\n  q_rest: [0.0, 1.2, 0.8]\n", ""),
        ("  M: 2.0\n  B: 30.0\n  K: 300.0\n",
         "  M: 2.0\n  B: 30.0\n  K: 300.0\n  runtime: [M, B, K]\n")],
             stages_text(tank=(1.0, 0.2, 2.0), rate=2000.0, tau=0.02, max_dt=0.005)
             + "torque_limits: [400.0, 300.0, 60.0]\n"),
    # a pose arm with a run-time B that couples the rows: the refill's Schur complement
    "u5b": ("ur5", [("  K: [800.0, 800.0, 800.0, 40.0, 40.0, 40.0]",
                     "  runtime: [B]\n  K: [800.0, 800.0, 800.0, 40.0, 40.0, 40.0]")],
            stages_text(tank=(2.0, 0.1, 5.0))),
    # redundant (no LU kernel), a dissipation-form B (no refill), no filter, no max_dt
    "a3d": ("arm3_planar",
            [("  B: 30.0\n", "  B: {dissipation: \"15*(de[0]**2 + de[1]**2)\"}\n")],
            stages_text(tau=None, max_dt=None)),
}


def variant_path(folder, name):
    """Write variant ``name`` of VARIANTS into ``folder`` (support.specs.variant); returns
    its path."""
    base, edits, extra = VARIANTS[name]
    return variant(folder, base, name, edits, append=extra)


class Stepped:
    """A compiled spec with stages: ``ctl`` (the C), ``spec``, ``model``, the reference's
    ``params`` and ``ref`` (impgen.verify.refstep around the reference's impedance)."""

    def __init__(self, path, out=None, precision=None):
        if out is not None:
            compile_spec(path, out, precision=precision)
        self.ctl = load(out if out is not None else path)
        self.spec = spec_mod.load(path if out is not None else
                                  ROOT / "specs" / f"{self.ctl.name}.yaml")
        self.model = model_mod.build(self.spec)
        imp = self.spec.impedance
        self.params = SimpleNamespace(
            M=imp.M, B=imp.B, K=imp.K, runtime=imp.runtime, commands=self.spec.commands,
            null_space=self.spec.null_space,
            gravity_compensation=self.spec.gravity_compensation,
            singular_threshold=self.spec.singular_threshold,
            hold_damping=np.array(hold_damping(self.spec, self.model)),
            torque_limits=self.spec.torque_limits)
        self.ref = refstep.RefStep(self.model, self.params, self.spec.stages)
        self.names = [a["name"] for a in self.ctl.step.inputs[1:]]
        self._slices = {f["name"]: slice(f["offset"], f["offset"] + int(np.prod(f["shape"])))
                        for f in self.ctl.manifest["state"]["fields"]}

    def compiled_law(self):
        """A RefStep around the C's stateless impedance law (checked against the
        reference by tests/law/test_law.py): the stages alone, fast."""
        names = [a["name"] for a in self.ctl.impedance.inputs]

        def law(model, params, q, qd, x0, v0, f_int, c=None):
            values = dict(q=q, qd=qd, x0=x0, v0=v0, f_int=f_int, c=c)
            values.update({k: np.ravel(getattr(params, k, None) if not isinstance(
                params, dict) else params[k]) for k in ("M", "B", "K") if k in names})
            return self.ctl.impedance.call(*[values[k] for k in names])
        return refstep.RefStep(self.model, self.params, self.spec.stages, law=law)

    def fields(self, state):
        """{field name: view of ``state``} as the manifest lays it out."""
        return {name: state[at] for name, at in self._slices.items()}

    def layout(self, rstate):
        """The reference's state dict as one vector in the C's layout, and the index of
        each number's field (for a per-field scale)."""
        fields = self.ctl.manifest["state"]["fields"]
        values = np.concatenate([np.ravel(rstate[f["name"]]) for f in fields])
        which = np.concatenate([np.full(int(np.prod(f["shape"])), i)
                                for i, f in enumerate(fields)])
        return values, which

    def gains(self, rng):
        """Random requested run-time gains around the compile-time ones (m×m)."""
        m = self.model.m
        out = {}
        for k, scale in (("M", 2.0), ("B", 30.0), ("K", 300.0)):
            if k in self.spec.impedance.runtime:
                Q, _ = np.linalg.qr(rng.normal(size=(m, m)))
                out[k] = Q @ np.diag(scale * rng.uniform(0.5, 2.0, m)) @ Q.T
                out[k] = 0.5 * (out[k] + out[k].T)
        return out


BAD_KINDS = ("dt_nan", "dt_inf", "dt_zero", "dt_negative", "dt_big", "q_nan", "qd_inf", "x0_nan",
             "v0_inf", "f_nan", "c_out", "c_nan", "gain_bad", "gain_nan", "quat")


def trace(arm, rng, steps, bad=0.03):
    """(dt, {input name: value}, bad kind or None) for ``steps`` ticks: a smooth motion
    (joint sinusoids), x0 near the tool, commands and run-time gains switched now and then,
    and with probability ``bad`` per tick one bad input of BAD_KINDS."""
    md, spec = arm.model, arm.spec
    n, m = md.n, md.m
    amp, freq, phase = (rng.uniform(0.1, 0.4, n), rng.uniform(0.3, 2.0, n),
                        rng.uniform(0, 2 * np.pi, n))
    centre = rng.uniform(-1.0, 1.0, n)
    offset = rng.normal(0, 0.02, md.m)
    c = np.array([cmd.default for cmd in spec.commands])
    gains = arm.gains(rng)
    t, max_dt = 0.0, spec.stages.max_dt or 0.01
    for _ in range(steps):
        dt = float(rng.uniform(0.8, 1.2) * min(1e-3, max_dt))
        t += dt
        q = centre + amp * np.sin(freq * t + phase)
        qd = amp * freq * np.cos(freq * t + phase)
        x0 = arm.ctl.endpoint(q + 0.05 * np.sin(0.7 * t), np.zeros(n))[0]  # X of a pose nearby
        lin = spec.task.linear
        x0[:lin] += offset[:lin] * np.cos(t)
        if rng.random() < 0.02:
            c = np.array([rng.uniform(cmd.low, cmd.high) for cmd in spec.commands])
            gains = arm.gains(rng) if rng.random() < 0.5 else gains
        values = dict(q=q, qd=qd, x0=x0, v0=0.05 * np.sin(t + np.arange(m)),
                      f_int=np.sin(3 * t + np.arange(m)), c=c.copy(),
                      **{k: g.copy() for k, g in gains.items()})
        kind = None
        if rng.random() < bad:
            kind = BAD_KINDS[rng.integers(len(BAD_KINDS))]
            dt = _spoil(kind, values, dt, spec, rng)
            if dt is None:
                kind = None
                dt = float(rng.uniform(0.8, 1.2) * min(1e-3, max_dt))
        yield dt, {k: v for k, v in values.items() if k in arm.names}, kind


def _spoil(kind, values, dt, spec, rng):
    """Make input ``kind`` bad in ``values`` (in place); the dt; None where the spec has
    no such input (no commands, no run-time gains, no quaternion, no max_dt)."""
    if kind.startswith("dt_"):
        if kind == "dt_big" and spec.stages.max_dt is None:
            return None
        return {"dt_nan": float("nan"), "dt_inf": float("inf"), "dt_zero": 0.0, "dt_negative": -1e-3,
                "dt_big": 2.5 * (spec.stages.max_dt or 1.0)}[kind]
    key = {"q": "q", "qd": "qd", "x0": "x0", "v0": "v0", "f": "f_int", "c": "c",
           "gain": None, "quat": "x0"}[kind.split("_")[0]]
    if key is None:
        names = [k for k in ("M", "B", "K") if k in values]
        if not names:
            return None
        key = names[rng.integers(len(names))]
    if key == "c" and not len(values["c"]):
        return None
    v = values[key] = np.array(values[key], dtype=float)
    if kind == "quat":
        if v.size != 7:
            return None
        v[3:7] *= 1.1
    elif kind == "c_out":
        cmd = spec.commands[0]
        v[0] = (cmd.high if cmd.high is not None else 0.0) + 10.0
    elif kind == "gain_bad":
        v[0, 1] += 0.1 * abs(v[0, 0])  # not symmetric
    else:
        v.flat[rng.integers(v.size)] = np.inf if "inf" in kind else np.nan
    return dt
