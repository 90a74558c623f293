"""What every law of one spec is built from: the input symbols, the documented arguments,
and the expressions the laws share, for one choice of the Jacobian's frame."""

import casadi as cs
import numpy as np

from .. import dynamics
from ..contracts import REGISTRY, Status, Task
from .function import Arg, make
from .gains import gain, gains_ok
from .task import task_error

__all__ = ["arguments", "Setting"]


def _joint_units(model):
    def per_joint(i):
        units = [b.kind.units[i] for b in model.bodies]
        return units[0] if len(set(units)) == 1 else ", ".join(units)
    return {"q": per_joint(0), "qd": per_joint(1), "tau": per_joint(3)}


def arguments(spec, model):
    """(sym, gain_in, docs): the SX symbols of every input (run-time M, B, K as m×m views
    of their row-major inputs ``gain_in``) and the documented :class:`Arg` of each."""
    n, m, task = model.n, model.m, model.task
    units, junits = task.units(), _joint_units(model)
    nx = task.nx
    sym = {
        "q": cs.SX.sym("q", n), "qd": cs.SX.sym("qd", n), "x0": cs.SX.sym("x0", nx),
        "v0": cs.SX.sym("v0", m), "f_int": cs.SX.sym("f_int", m),
    }
    gain_in = {k: cs.SX.sym(k, m * m) for k in spec.impedance.runtime}
    for k, v in gain_in.items():
        sym[k] = cs.reshape(v, m, m).T  # row-major in C
    frame = "base frame"
    check = "read in full: symmetric to 1e-5 relative and positive {}, else BAD_IMPEDANCE"
    docs = {
        "q": Arg("q", (n,), junits["q"], "joint positions, base to tip"),
        "qd": Arg("qd", (n,), junits["qd"], "joint velocities, base to tip"),
        "x0": Arg("x0", (nx,), units["x"], f"desired {task.coordinates}, {frame}"),
        "v0": Arg("v0", (m,), units["v"], "desired end-point velocity"
                  + (" (v, omega)" if task is Task.POSE else "") + ", " + frame),
        "f_int": Arg("f_int", (m,), units["f"], "wrench exerted ON the end-point BY the "
                     "environment, at the tool point, " + frame),
        "M": Arg("M", (m, m), units["M"], "desired inertia, row-major, "
                 + check.format("definite")),
        "B": Arg("B", (m, m), units["B"], "desired damping, row-major, "
                 + check.format("semidefinite")),
        "K": Arg("K", (m, m), units["K"], "desired stiffness, row-major, "
                 + check.format("semidefinite")),
        "tau": Arg("tau", (n,), junits["tau"], "actuator forces T_act, base to tip"),
    }
    return sym, gain_in, docs


class Setting:
    """The laws' shared expressions on ``arm`` (an :class:`~impgen.kinematics.Arm` whose
    J_frame is the Jacobian the laws use): V = J·qd (base frame), the task error e and its
    status, gravity S(q), the eq. (4) and eq. (7) torques Jᵀ·K·e and Jᵀ·B·(V0 − V), the
    compensation added to them, and the hold's −D·qd (``D``, n numbers)."""

    def __init__(self, spec, model, arm, sym, gain_in, docs, D):
        self.spec, self.model, self.arm = spec, model, arm
        self.sym, self.gain_in, self.docs, self.D = sym, gain_in, docs, D
        self.units = model.task.units()
        n = model.n
        Jk = arm.J_frame
        self.V = arm.from_frame(cs.mtimes(Jk, sym["qd"]))
        self.e, self.x_status = task_error(model, arm, sym["x0"])
        self.S = dynamics.rnea(arm, None, None) if np.any(model.gravity) else cs.SX.zeros(n, 1)
        self.K, self.B = gain(spec, "K", sym), gain(spec, "B", sym)
        self.comp = self.S if spec.gravity_compensation else 0
        self.stiff = cs.mtimes(Jk.T, arm.to_frame(cs.mtimes(self.K, self.e)))
        self.damp = cs.mtimes(Jk.T, arm.to_frame(cs.mtimes(self.B, sym["v0"] - self.V)))
        self.brake = -cs.mtimes(cs.diag(cs.DM(D)), sym["qd"])  # −D·qd

    def law(self, name, tau, status, hold, kernel=None, notes=()):
        """The control law ``name`` of the registry: torque ``tau``, ``status``, and
        ``hold`` = (SX, :class:`~impgen.law.function.Hold`), which the C returns in place
        of tau on statuses other than OK and SINGULAR; BAD_IMPEDANCE (run-time gains) and
        the x0 statuses ranked above the law's own."""
        names = [k for k in REGISTRY[name].inputs if k not in "MBK" or k in self.gain_in]
        ok = gains_ok(self.sym, [k for k in names if k in self.gain_in], self.spec.precision)
        if ok is not None:  # BAD_IMPEDANCE ranks below the x0 statuses, above SINGULAR
            status = cs.if_else(ok, status, Status.BAD_IMPEDANCE)
        if REGISTRY[name].orientation:
            status = cs.if_else(self.x_status != 0, self.x_status, status)
        ins = [self.gain_in[k] if k in self.gain_in else self.sym[k] for k in names]
        return make(self.spec, name, ins, [self.docs[k] for k in names], [tau],
                    [self.docs["tau"]], status, kernel, hold, notes)
