"""The package's one integrator, and the rule that picks its method and step.

Two fixed-step schemes share the stage arithmetic below; they work on numpy arrays and on
``casadi.SX`` alike (impgen's plant builds one CasADi step Function from them):

- :func:`rk4`: classical Runge–Kutta 4. At ``h·ω = PHASE = 0.02`` its relative phase error
  is ``(h·ω)⁴/120 ≈ 1.3e-9`` per radian of motion.
- :func:`ros2`: the two-stage Rosenbrock W-method of MATLAB's ode23s (Shampine & Reichelt
  1997), ``d = 1/(2 + √2)``, ``W = 1 − h·d·J``: ``k1 = W⁻¹f(t, y)``,
  ``k2 = W⁻¹(f(t + h/2, y + h/2·k1) − k1) + k1``, ``y⁺ = y + h·k2``. It is second order for
  any approximation J of the Jacobian (a W-method) and L-stable for the stiff part J holds,
  so a stiff relaxation is damped instead of blowing up at any h. J is the joint friction
  and damping only (:class:`Stepping` explains why); the solve is one n×n system
  ``(I(q) + h·d·D)·k_qd = I(q)·r_qd``, D = ∂V/∂qd diagonal.

Why the choice (measured, docs/simulate.md): URDF arms carry Coulomb friction
``f_c·tanh(qd/ε)`` with ε = 0.01 rad/s, a slope f_c/ε = 100 N·m·s/rad on wrist inertias of
~1e-3 kg·m², and Tiago's torso has 1000 N·s/m of damping. Under a held torque these are
relaxations of 10–100 µs, which explicit RK4 can only follow with steps under 1 µs: hours
of computing for a 2 s run. They are dissipative and decay long before the motion the
impedance shapes, so a method that is stable there (ros2) can take a step set by the
impedance alone. Where friction is slow (all the shipped specs) RK4 at its accuracy step is
kept: it is the more accurate scheme per evaluation, and the MuJoCo plant check uses it.
"""

from dataclasses import dataclass

import numpy as np

__all__ = ["H_MAX", "PHASE", "PHASE_W", "rk4", "ros2", "Stepping", "stepping",
           "companion_rate", "divide"]

H_MAX = 1e-3  # s, largest step
PHASE = 0.02  # h·ω for RK4
PHASE_W = 0.002  # h·ω for ros2: its error (h·ω)²/~6 per radian is ~1e-6 there
ROS_D = 1.0 / (2.0 + np.sqrt(2.0))


def rk4(f, t, y, h, k1=None):
    """One classical RK4 step of y' = f(t, y) from (t, y); ``k1`` = f(t, y) if known."""
    k1 = f(t, y) if k1 is None else k1
    k2 = f(t + 0.5 * h, y + 0.5 * h * k1)
    k3 = f(t + 0.5 * h, y + 0.5 * h * k2)
    k4 = f(t + h, y + h * k3)
    return y + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def ros2(f, wsolve, t, y, h):
    """One step of the ode23s W-method; ``wsolve(r)`` returns (1 − h·d·J)⁻¹·r, d = ROS_D."""
    k1 = wsolve(f(t, y))
    k2 = wsolve(f(t + 0.5 * h, y + 0.5 * h * k1) - k1) + k1
    return y + h * k2


def companion_rate(M, B, K):
    """Largest |eigenvalue| of M·s² + B·s + K (rad/s)."""
    m = M.shape[0]
    A = np.block([[np.zeros((m, m)), np.eye(m)],
                  [-np.linalg.solve(M, K), -np.linalg.solve(M, B)]])
    return float(np.max(np.abs(np.linalg.eigvals(A))))


def divide(h, period):
    """The largest step <= h that divides ``period`` (s)."""
    return period / np.ceil(period / h * (1 - 1e-12))


@dataclass(frozen=True)
class Stepping:
    """How a run is integrated.

    ``method`` is "rk4" or "ros2" for the plant, ``h`` its step (s, dividing the control
    period), ``target_h`` the RK4 step of the target model (dividing a sample period).
    ``motion`` (rad/s) is the fastest rate of the motion the impedance shapes: the target's
    modes (M, B, K and the wall's k, b along its normal), the arm's apparent mass under B, K
    for laws that do not impose M, and the inputs' pulses. ``friction`` (rad/s) is the
    fastest relaxation of joint friction and damping under a held torque, the largest
    generalised eigenvalue of (D, I(q_init)), D = diag(b_visc + f_c/ε); the controller
    cancels it at every stage in continuous control, where it is 0.
    """

    method: str
    h: float
    target_h: float
    motion: float
    friction: float

    @property
    def name(self):
        return {"rk4": "RK4", "ros2": "Rosenbrock W (ode23s, friction implicit)"}[self.method]


def stepping(motion, friction, rate, step=None):
    """The :class:`Stepping` of a run: RK4 at ``min(H_MAX, PHASE/max(motion, friction))``,
    unless friction forces it below ros2's ``min(H_MAX, PHASE_W/motion)``: then ros2 there.
    ``step`` (s) overrides the plant step (its method is chosen the same way)."""
    period = 1.0 / rate if rate > 0 else 1.0
    motion = max(motion, 1e-9)
    h_rk4 = min(H_MAX, PHASE / max(motion, friction))
    h_ros = min(H_MAX, PHASE_W / motion)
    method = "rk4" if h_rk4 >= h_ros else "ros2"
    if step is None:
        h = divide(h_rk4 if method == "rk4" else h_ros, period)
    else:
        h = divide(step, period) if rate > 0 else step
    # the target sees no friction: RK4 at its own accuracy step (the plant's if finer)
    target_h = h if method == "rk4" or rate == 0 else divide(min(H_MAX, PHASE / motion),
                                                               period)
    return Stepping(method, float(h), float(target_h), float(motion), float(friction))
