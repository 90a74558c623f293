"""Independent numeric reference for every quantity impgen generates (numpy, float64, SI).

This is the standard the symbolic CasADi path is tested against, so it deliberately uses
different algorithms from recursive Newton–Euler / CRBA: geometric Jacobians built column by
column, the joint-space inertia summed link by link from link Jacobians, its derivative taken
analytically from the column formulas, and Coriolis torques from Christoffel symbols of the
first kind. Nothing here uses finite differences, CasADi, ``impgen.arm.dynamics`` or
``impgen.law``; functions take an :class:`impgen.arm.model.Model` and import nothing from impgen
but :mod:`impgen.verify.refexpr`, its own interpreter of the impedance expressions (nonlinear K[·],
B[·] and command-dependent matrices, with exact forward-mode derivatives). It keeps its own
tables of task rows, joint kinds and status codes on purpose, rather than asking
:mod:`impgen.contracts`: a shared table would be checked against itself.

Conventions (docs/conventions.md): everything is in the base frame unless said; joint
``j``'s axis ``z_j`` and origin ``o_j`` are fixed in link ``j − 1`` (the base for ``j = 0``); the plant
is eq. (14) ``I·qdd + C + V + S = tau + Jᵀ·F_int`` with ``F_int`` the wrench of the
environment on the end-point.

The laws take ``(model, params, q, qd, x0, v0, f_int, c=None)``. ``params`` is a dict or an
object with attributes, for a spec for example::

    params = SimpleNamespace(M=imp.M, B=imp.B, K=imp.K, runtime=imp.runtime,  # imp = spec.impedance
                             commands=spec.commands, null_space=spec.null_space,
                             gravity_compensation=spec.gravity_compensation,
                             singular_threshold=spec.singular_threshold, hold_damping=D)
    tau, status = reference.impedance(model, params, q, qd, x0, v0, f_int, c=c)

(a run-time matrix in place of its None), where

- ``K``, ``B``, ``M``: an m×m array (compile-time or run-time; m² numbers row-major, as the
  C takes them, are read as m×m), or for K and B an object with
  ``kind`` and ``exprs`` (impgen.spec.description.Nonlinear; each expression a string or has
  ``.text``): "potential" P(e) (F_K = ∂P/∂e), "dissipation" D(de) (F_B = ∂D/∂de), "force"
  (m expressions F_K(e) or F_B(de)) or "matrix" (m×m row-major expressions of the commands:
  F_K = K(c)·e, F_B = B(c)·de). M may be a "matrix" form too.
- ``commands``: the command set, objects with ``name``, ``default``, ``low``, ``high`` (None:
  open side), in the order of ``c``; absent or () for a spec without commands.
- ``runtime``: names among "M", "B", "K" passed at run time; those are checked as the C
  checks them (status BAD_IMPEDANCE); absent: no check.
- ``gravity_compensation``, ``null_space``, ``singular_threshold``, ``hold_damping``.
- ``torque_limits``: n positive numbers (N·m or N), or absent/None. Every torque a law
  returns (its own, the hold, the singular fallback) is clipped to ±limit; an OK status
  becomes SATURATED where a component was clipped, the others stay.
- ``joint_limit_potential``: an object with ``margin``, ``gain``, ``lower``, ``upper`` (n
  numbers each) and ``null_space_only`` (impgen.spec.description.JointLimitPotential), or
  absent/None. Every law's torque (the singular fallback's too, not the hold) gets
  :func:`joint_limit_torque`.

``c`` (len(commands),) is the command vector; None means the commands' defaults. A law reads
``c`` only when one of its K, B, M (stiffness: K; damping: B; the others all they use) names
a command; then it checks every entry: NaN/inf gives NONFINITE_INPUT, one outside its
[low, high] BAD_COMMAND. Statuses rank NONFINITE_INPUT, BAD_QUATERNION, ORIENTATION_FLIP,
BAD_COMMAND, BAD_IMPEDANCE, SINGULAR (impedance only), then NONFINITE_OUTPUT, then
SATURATED.
:func:`stiffness_force`, :func:`damping_force`, :func:`local_stiffness`,
:func:`local_damping` and :func:`target_energy` evaluate the target impedance alone.

Its modules: :mod:`.kinematics`, :mod:`.dynamics`, :mod:`.targets` (the target
impedance) and :mod:`.laws`; every name below is importable from the package.
"""

from .kinematics import (  # noqa: F401
    link_frames, tool_frame, task_x, jacobian, jdot_qd, task_error, quat_from_rot,
    rot_from_quat)
from .dynamics import (  # noqa: F401
    mass_matrix, mass_matrix_dq, coriolis_matrix, bias, gravity_torque, friction,
    forward_dynamics)
from .targets import (  # noqa: F401
    stiffness_force, damping_force, local_stiffness, local_damping, target_energy)
from .laws import (  # noqa: F401
    stiffness, damping, stiffness_damping, impedance, joint_limit_energy,
    joint_limit_torque, STATUS_OK, STATUS_NONFINITE_INPUT, STATUS_BAD_QUATERNION,
    STATUS_ORIENTATION_FLIP, STATUS_SINGULAR, STATUS_NONFINITE_OUTPUT,
    STATUS_BAD_IMPEDANCE, STATUS_BAD_COMMAND, STATUS_SATURATED, STATUS_MEANINGS,
    singularity_measure)

__all__ = [
    "link_frames", "tool_frame", "task_x", "jacobian", "jdot_qd", "mass_matrix",
    "mass_matrix_dq", "coriolis_matrix", "bias", "gravity_torque", "friction",
    "forward_dynamics", "task_error", "stiffness", "damping", "stiffness_damping",
    "impedance", "stiffness_force", "damping_force", "local_stiffness", "local_damping",
    "target_energy", "joint_limit_energy", "joint_limit_torque", "STATUS_OK",
    "STATUS_NONFINITE_INPUT", "STATUS_BAD_QUATERNION",
    "STATUS_ORIENTATION_FLIP", "STATUS_SINGULAR", "STATUS_NONFINITE_OUTPUT",
    "STATUS_BAD_IMPEDANCE", "STATUS_BAD_COMMAND", "STATUS_SATURATED", "STATUS_MEANINGS",
    "quat_from_rot", "rot_from_quat", "singularity_measure",
]
