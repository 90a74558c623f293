"""The target impedance in the numeric reference: K, B and M as matrices or as expressions
(:mod:`impgen.verify.refexpr`), F_K and F_B, their local slopes, the target's energy, and
the checks of the commands and the run-time gains."""

import math

import numpy as np

from .. import refexpr


GAIN_TOLERANCE = 1e-5  # run-time M, B, K: asymmetry and indefiniteness allowed, × max A_ii


# ---------------------------------------------------------------- the laws

def param(params, key, default=None):
    """``params[key]`` for a dict, ``params.key`` otherwise (``default`` when absent)."""
    if isinstance(params, dict):
        return params.get(key, default)
    return getattr(params, key, default)


def matrix_param(params, key):
    return np.asarray(param(params, key), dtype=float)


# ---------------------------------------------------------------- nonlinear impedance

def is_expr(gain):
    """True for a K, B or M given by expressions (an object with ``kind`` and ``exprs``)."""
    return hasattr(gain, "kind") and hasattr(gain, "exprs")


def _texts(gain):
    return [getattr(x, "text", x) for x in gain.exprs]


def command_env(params, c):
    """{command name: value} at the command vector ``c`` (None: the defaults)."""
    commands = tuple(param(params, "commands", ()) or ())
    if c is None:
        return {cmd.name: float(cmd.default) for cmd in commands}
    c = np.asarray(c, dtype=float).ravel()
    if c.size != len(commands):
        raise ValueError(f"c has {c.size} entries, the spec declares {len(commands)} commands")
    return {cmd.name: float(v) for cmd, v in zip(commands, c)}


def _square(a):
    """An m×m array as given; m² numbers (a row-major run-time matrix) as m×m."""
    a = np.asarray(a, dtype=float)
    if a.ndim == 1:
        size = math.isqrt(a.size)
        return a.reshape(size, size)
    return a


def gain_matrix(params, key, env):
    """The m×m matrix M, B or K: constant, run-time, or a matrix form at the commands."""
    gain = param(params, key)
    if not is_expr(gain):
        return _square(gain)
    if gain.kind != "matrix":
        raise ValueError(f"{key} is a {gain.kind!r} form, not a matrix")
    return _square([refexpr.value(t, env) for t in _texts(gain)])


_VARIABLE = {"K": "e", "B": "de"}  # what F_K and F_B are functions of


def target_force(params, key, x, env, order=1):
    """F_K(e) (``key`` "K", ``x`` = e) or F_B(de) (``key`` "B", ``x`` = de), (m,), at the
    commands ``env``; with ``order=2`` also its Jacobian ∂F/∂x (m×m), exact to rounding."""
    gain, var = param(params, key), _VARIABLE[key]
    x = np.asarray(x, dtype=float)
    if not is_expr(gain) or gain.kind == "matrix":
        mat = gain_matrix(params, key, env)
        return (mat @ x, mat) if order == 2 else mat @ x
    env = dict(env, **{var: x})
    if gain.kind in ("potential", "dissipation"):  # F = ∇P, ∂F/∂x = ∇²P
        _, grad, hess = refexpr.hessian(_texts(gain)[0], env, var)
        return (grad, hess) if order == 2 else grad
    if gain.kind != "force":
        raise ValueError(f"unknown kind {gain.kind!r} of {key}")
    rows = [refexpr.gradient(t, env, var) for t in _texts(gain)]
    force = np.array([v for v, _ in rows])
    return (force, np.array([g for _, g in rows])) if order == 2 else force


def stiffness_force(params, e, c=None):
    """F_K(e, c) (m,; N or N·m per task row): K·e, K(c)·e, ∂P/∂e or the force form, at the
    task error ``e`` = X0 ⊖ X (m,; rotation vector for pose) and commands ``c``."""
    return target_force(params, "K", e, command_env(params, c))


def damping_force(params, de, c=None):
    """F_B(de, c) (m,): B·de, B(c)·de, ∂D/∂de or the force form, at ``de`` = V0 − V (m,)."""
    return target_force(params, "B", de, command_env(params, c))


def local_stiffness(params, e, c=None):
    """The local stiffness ∂F_K/∂e (m×m) at ``e`` and ``c``: the Hessian of P for a
    potential, the Jacobian of F_K for a force form, K(c) or K for a matrix."""
    return target_force(params, "K", e, command_env(params, c), order=2)[1]


def local_damping(params, de, c=None):
    """The local damping ∂F_B/∂de (m×m) at ``de`` and ``c`` (Hessian of D, Jacobian, B)."""
    return target_force(params, "B", de, command_env(params, c), order=2)[1]


def target_energy(params, e, v, c=None):
    """The target's energy P(e) + ½·vᵀ·M·v (J) at the task error ``e`` and the end-point
    velocity ``v`` (m,; V − V0 for a moving target), with P = ½·eᵀ·K·e for a matrix K (K(c)
    at the commands). A force-form K has no potential: ValueError."""
    env, gain = command_env(params, c), param(params, "K")
    e, v = np.asarray(e, dtype=float), np.asarray(v, dtype=float)
    if is_expr(gain) and gain.kind == "potential":
        energy = refexpr.value(_texts(gain)[0], dict(env, e=e))
    elif is_expr(gain) and gain.kind != "matrix":
        raise ValueError(f"a {gain.kind!r} stiffness has no potential energy")
    else:
        energy = 0.5 * e @ gain_matrix(params, "K", env) @ e
    return float(energy + 0.5 * v @ gain_matrix(params, "M", env) @ v)


def reads_commands(law, params):
    """True when one of the gains ``law`` reads is written with a command name."""
    used = set()
    for key in PARAMS[law]:
        gain = param(params, key)
        if is_expr(gain):
            used.update(*(refexpr.names(t) for t in _texts(gain)))
    return bool(used)


def commands_ok(params, env):
    """True when every command in ``env`` lies in its [low, high] (None: open side)."""
    for cmd in tuple(param(params, "commands", ()) or ()):
        x = env.get(cmd.name, cmd.default)
        if (cmd.low is not None and x < cmd.low) or (cmd.high is not None and x > cmd.high):
            return False
    return True


def runtime_gain_ok(key, a):
    """A run-time M, B or K as the C accepts it (docs/spec.md): with s = max_i A_ii,
    |A_ij − A_ji| <= 1e-5·s; M's lower triangle positive definite; B, K plus 1e-5·s·1
    (plus 1e-300, so that zero passes) positive definite. By eigenvalues, not LDLᵀ."""
    s = np.max(np.diag(a))
    tol = GAIN_TOLERANCE * s
    if not np.all(np.abs(a - a.T) <= tol):
        return False
    shift = 0.0 if key == "M" else tol + 1e-300
    return bool(np.linalg.eigvalsh(a + shift * np.eye(len(a)), UPLO="L").min() > 0)




# the parameters each law reads
PARAMS = {"stiffness": ("K",), "damping": ("B",), "stiffness_damping": ("K", "B"),
           "impedance": ("K", "B", "M")}
