"""The local end-point stiffness of a nonlinear K[·] (eqs. 9-11): ∂F_K/∂e at the task error
e = X0 ⊖ L(q) and the commands c, from the laws' own F_K (:class:`impgen.law.forces.Forces`)
and task error (:func:`impgen.law.task_error`). For a potential it is the Hessian of P, for
a force form the Jacobian of F_K (not symmetric unless F_K is a potential's gradient), for
a matrix of commands K(c). Base frame, task coordinates; N/m, N/rad, N·m/m, N·m/rad."""

import casadi as cs
import numpy as np

from ..spec.commands import command_vector
from ..spec.description import Nonlinear
from ..errors import ImpgenError
from ..arm.kinematics import Arm
from ..law import task_error
from .matrices import eig_desc

__all__ = ["has_nonlinear_stiffness", "local_stiffness"]


def has_nonlinear_stiffness(spec):
    """True when the spec's K is given by expressions (potential, force or matrix)."""
    return isinstance(spec.impedance.K, Nonlinear)


def local_stiffness(spec, model, q, x0=None, commands=None):
    """∂F_K/∂e (m×m) of ``spec``'s nonlinear K at joint positions ``q`` (n,), desired
    end-point ``x0`` (task.nx, as the C takes it: a quaternion (w, x, y, z) for pose; None:
    X0 = L(q), e = 0) and ``commands`` (name -> value, the others at their defaults).

    Returns a dict: ``form`` (potential, force or matrix), ``commands`` {name: value},
    ``e`` (m,), ``F_K`` (m,) the stiffness force at e, ``K`` the m×m Jacobian,
    ``symmetric`` (to 1e-9 relative), ``principal_stiffnesses`` (eigenvalues of the
    symmetric part, largest first) and ``principal_directions`` (unit rows)."""
    from ..law.forces import Forces

    if not has_nonlinear_stiffness(spec):
        raise ImpgenError(f"{spec.name}'s K is a matrix, not an expression: its stiffness "
                          "is K itself")
    c_val = command_vector(spec, commands)
    m, nx = spec.m, model.task.nx
    q_sym, x0_sym = cs.SX.sym("q", model.n), cs.SX.sym("x0", nx)
    e_sym, status = task_error(model, Arm(model, q_sym), x0_sym)
    x_fn = cs.Function("error", [q_sym, x0_sym], [e_sym, status])
    c = cs.SX.sym("c", len(spec.commands))
    err = cs.SX.sym("e", m)
    FK = Forces(spec, {"c": c}).force("K", err)
    k_fn = cs.Function("stiffness", [err, c], [FK, cs.jacobian(FK, err)])
    q = np.asarray(q, dtype=float)
    if x0 is None:
        e = np.zeros(m)
    else:
        x0 = np.asarray(x0, dtype=float)
        if x0.shape != (nx,) or not np.all(np.isfinite(x0)):
            raise ImpgenError(f"--x0: {model.task} takes {nx} finite numbers "
                              f"({model.task.coordinates})")
        e_dm, st = x_fn(q, x0)
        if int(st) != 0:
            raise ImpgenError("--x0: its quaternion is not of unit norm, or the orientation "
                              "error is 180 degrees (the rotation vector is undefined)")
        e = np.array(e_dm, dtype=float).ravel()
    f, K = (np.array(v, dtype=float) for v in k_fn(e, c_val))
    scale = max(np.abs(K).max(), 1e-300)
    values, directions = eig_desc(K, invert=False)  # of its symmetric part
    return {"form": spec.impedance.K.kind,
            "commands": {cm.name: float(v) for cm, v in zip(spec.commands, c_val)},
            "e": e, "F_K": f.ravel(), "K": K,
            "symmetric": bool(np.abs(K - K.T).max() <= 1e-9 * scale),
            "principal_stiffnesses": values, "principal_directions": directions}
