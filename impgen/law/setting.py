"""What every law of one spec is built from: the input symbols, the documented arguments,
and the expressions the laws share, for one choice of the Jacobian's frame."""

import casadi as cs
import numpy as np

from ..arm import dynamics
from ..contracts import REGISTRY, Status, Task
from .function import Arg, make
from ..spec.description import ERROR, Nonlinear
from .gains import gains_ok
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
    if spec.commands:
        sym["c"] = cs.SX.sym("c", len(spec.commands))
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
        "c": Arg("c", (len(spec.commands),), "as declared", "the commands {c}: "
                 + ", ".join(_command_doc(c) for c in spec.commands)
                 + ", in this order; outside its range, BAD_COMMAND"),
    }
    return sym, gain_in, docs


def _command_doc(command):
    low = "-inf" if command.low is None else f"{command.low:g}"
    high = "inf" if command.high is None else f"{command.high:g}"
    return f"{command.name} in [{low}, {high}] (default {command.default:g})"


class Setting:
    """The laws' shared expressions on ``arm`` (an :class:`~impgen.arm.kinematics.Arm` whose
    J_frame is the Jacobian the laws use): V = J·qd (base frame), the task error e and its
    status, gravity S(q), the eq. (4) and eq. (7) torques Jᵀ·F_K(e) and Jᵀ·F_B(V0 − V)
    (``forces``, a :class:`~impgen.law.forces.Forces` on ``sym``), the compensation added
    to them, and the hold's −D·qd (``D``, n numbers)."""

    def __init__(self, spec, model, arm, sym, gain_in, docs, D, forces):
        self.spec, self.model, self.arm = spec, model, arm
        self.sym, self.gain_in, self.docs, self.D = sym, gain_in, docs, D
        self.units = model.task.units()
        n = model.n
        Jk = arm.J_frame
        self.V = arm.from_frame(cs.mtimes(Jk, sym["qd"]))
        self.e, self.x_status = task_error(model, arm, sym["x0"])
        self.S = dynamics.rnea(arm, None, None) if np.any(model.gravity) else cs.SX.zeros(n, 1)
        self.forces = forces
        self.FK = self.forces.force("K", self.e)  # F_K(e), base frame
        self.FB = self.forces.force("B", sym["v0"] - self.V)  # F_B(de)
        self.comp = self.S if spec.gravity_compensation else 0
        self.stiff = cs.mtimes(Jk.T, arm.to_frame(self.FK))
        self.damp = cs.mtimes(Jk.T, arm.to_frame(self.FB))
        self.brake = -cs.mtimes(cs.diag(cs.DM(D)), sym["qd"])  # −D·qd

    def law(self, name, tau, status, hold, kernel=None, notes=()):
        """The control law ``name`` of the registry: torque ``tau``, ``status``, and
        ``hold`` = (SX, :class:`~impgen.law.function.Hold`), which the C returns in place
        of tau on statuses other than OK and SINGULAR; BAD_IMPEDANCE (run-time gains) and
        the x0 statuses ranked above the law's own."""
        inputs = REGISTRY[name].inputs
        commands = any(self.forces.reads_commands(k) for k in "KB" if k in inputs)
        names = [k for k in inputs if (k not in "MBKc" or k in self.gain_in
                                       or (k == "c" and commands))]
        ok = gains_ok(self.sym, [k for k in names if k in self.gain_in], self.spec.precision)
        if ok is not None:  # BAD_IMPEDANCE ranks below BAD_COMMAND, above SINGULAR
            status = cs.if_else(ok, status, Status.BAD_IMPEDANCE)
        if commands:  # BAD_COMMAND below the x0 statuses
            status = cs.if_else(self._commands_ok(), status, Status.BAD_COMMAND)
        if REGISTRY[name].orientation:
            status = cs.if_else(self.x_status != 0, self.x_status, status)
        ins = [self.gain_in[k] if k in self.gain_in else self.sym[k] for k in names]
        return make(self.spec, name, ins, [self.docs[k] for k in names], [tau],
                    [self.docs["tau"]], status, kernel, hold, notes)

    def gain_notes(self, keys):
        """The header's account of a nonlinear K or B among ``keys`` (validated expression
        text only: names, numbers, operators and brackets)."""
        notes = []
        for key in keys:
            nonlinear = getattr(self.spec.impedance, key)
            if not isinstance(nonlinear, Nonlinear):
                continue
            texts = [" ".join(e.text.split()).replace("*/", "* /") for e in nonlinear.exprs]
            var = ERROR[key]
            if nonlinear.kind in ("potential", "dissipation"):
                notes.append(f"{key}[.]: F_{key} = d{'P' if key == 'K' else 'D'}/d{var} with "
                             f"{'P' if key == 'K' else 'D'}({var}) = {texts[0]}.")
            elif nonlinear.kind == "force":
                notes.append(f"{key}[.]: F_{key}({var}) = ({', '.join(texts)}).")
            else:
                notes.append(f"{key}(c) row-major: ({', '.join(texts)}); F_{key} = {key}(c).{var}.")
        return notes

    def _commands_ok(self):
        """SX true when every command is within its declared [low, high] (a NaN is not;
        the C reports it as NONFINITE_INPUT first)."""
        ok = None
        for i, command in enumerate(self.spec.commands):
            c = self.sym["c"][i]
            for cond in ([c >= command.low] if command.low is not None else []) + (
                    [c <= command.high] if command.high is not None else []):
                ok = cond if ok is None else cs.logic_and(ok, cond)
        return cs.SX(1) if ok is None else ok
