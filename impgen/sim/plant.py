"""The closed loop: a plant stepped under the generated C law, sampled with a zero-order hold.

A plant is any object with

- ``start(q_init) -> x``: the state (q, qd) as one array (2n,), at rest;
- ``sense(t, x) -> F_int`` (m,): the environment wrench on the tool point at state x;
- ``advance(t, x, tau) -> x``: one control period with ``tau`` held, in ``substeps`` steps
  of the run's :class:`~impgen.sim.integrate.Stepping`, the environment and joint friction
  evaluated at every stage;
- ``tool(x) -> (p (3,), R (3×3))``: the tool position and orientation, base frame.

:class:`ImpgenPlant` is eq. (14) with impgen's CasADi dynamics; the MuJoCo plant is in
:mod:`impgen.sim.mjcf`. :func:`run_sampled` is the loop both share; :func:`run_continuous`
evaluates the law at every RK4 stage instead (impgen's plant only, for verification).
"""

import casadi as cs
import numpy as np

from ..contracts import Status
from ..errors import ImpgenError
from ..arm.linalg import ldl, ldl_solve
from .fast import Fast
from .integrate import ROS_D, rk4, ros2
from .taskspace import lift

__all__ = ["Law", "Recorder", "ImpgenPlant", "run_sampled", "run_continuous"]


class Law:
    """The generated C law with this run's fixed inputs (run-time gains, commands) filled
    in: ``law(q, qd, x0, v0, f_int[, c]) -> (tau, status)``, ``c`` (k,) the commands of this
    call where they vary over the run. A stateless law: ``start(q)`` does nothing, and
    ``applied()`` is (the commands of the last call, None: no tank); see
    :class:`~impgen.sim.stepped.StepLaw` for the stateful step."""

    def __init__(self, function, gains):
        self.fn = function
        self.names = [a["name"] for a in function.inputs]
        self.fixed = {k: v for k, v in gains.items() if k in self.names}
        self._c = self.fixed.get("c")

    def start(self, q):
        """Set up for a run from rest at q (nothing to set up: the law keeps no state)."""

    def applied(self):
        """(the commands c the last call applied, the tank T in J or None)."""
        return self._c, None

    def estimate(self):
        """None: no momentum observer (the stateful step's)."""
        return None

    def __call__(self, q, qd, x0, v0, f, c=None):
        values = {"q": q, "qd": qd, "x0": x0, "v0": v0, "f_int": f}
        args = {k: values[k] for k in self.names if k in values}
        fixed = self.fixed if c is None or "c" not in self.names else dict(self.fixed, c=c)
        self._c = fixed.get("c")
        return self.fn.call(**args, **fixed)


class Recorder:
    """Rows of (t, q, qd, tau, status, f_int), a count of every status seen and, where the
    run gives the law commands or a tank, per row the commands requested (``c_request``)
    and applied (``c``), the tank (``tank``, J) and a momentum observer's estimates
    (``tau_ext``, ``f_ext``; None without one); raises :class:`ImpgenError` when the state
    stops being finite (a diverged run)."""

    def __init__(self, n, m, rows, commands=0):
        self.t, self.q, self.qd = np.zeros(rows), np.zeros((rows, n)), np.zeros((rows, n))
        self.tau, self.f = np.zeros((rows, n)), np.zeros((rows, m))
        self.status, self.counts = np.zeros(rows, int), {}
        self.c_request, self.c = np.zeros((rows, commands)), np.zeros((rows, commands))
        self.tank = np.full(rows, np.nan)
        self.tau_ext = self.f_ext = None

    def commands(self, k, request, law):
        """Row k's requested commands and what ``law`` applied (its commands and tank) and
        estimated (its observer's tau_ext and f_ext)."""
        estimate = law.estimate()
        if estimate is not None:
            if self.tau_ext is None:
                rows = len(self.t)
                self.tau_ext = np.zeros((rows, len(estimate[0])))
                self.f_ext = np.zeros((rows, len(estimate[1])))
            self.tau_ext[k], self.f_ext[k] = estimate
        c, tank = law.applied()
        if request is not None:
            self.c_request[k] = request
        if c is not None:
            self.c[k] = c
        if tank is not None:
            self.tank[k] = tank

    def seen(self, status):
        self.counts[status] = self.counts.get(status, 0) + 1

    def row(self, k, t, q, qd, tau, status, f):
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
            bad = {Status(s).name: c for s, c in sorted(self.counts.items()) if s != Status.OK}
            raise ImpgenError(f"the simulation diverged at t = {t:.4g} s (non-finite joint "
                              f"state; controller statuses other than 0 so far: {bad or 'none'}"
                              "); try another q_init or a smaller scenario")
        self.t[k], self.q[k], self.qd[k], self.tau[k], self.status[k], self.f[k] = (
            t, q, qd, tau, status, f)


def run_sampled(plant, law, scenario, rows, rate, rec, progress=None, on_row=None,
                request=None):
    """The loop of firmware: every 1/rate s the law gets q, qd, X0, V0, the measured F_int
    and, with ``request(t, q, qd)``, the commands c it returns, and its torque is held over
    the period. ``on_row(k, x)`` sees each sampled state."""
    n = len(scenario.q_init)
    x = plant.start(scenario.q_init)
    law.start(scenario.q_init)
    period, last = 1.0 / rate, rows - 1
    for k in range(rows):
        t = k * period
        f = plant.sense(t, x)
        c = None if request is None else request(t, x[:n], x[n:])
        tau, status = law(x[:n], x[n:], scenario.x0(t), scenario.v0(t), f, c)
        rec.seen(status)
        rec.row(k, t, x[:n], x[n:], tau, status, f)
        rec.commands(k, c, law)
        if on_row:
            on_row(k, x)
        if k < last:
            x = plant.advance(t, x, tau)
        if progress and k % 20 == 0:
            progress(k / last)
    return rec


def run_continuous(plant, law, scenario, rows, h, rec, progress=None):
    """Continuous control: the law evaluated at every RK4 stage, rows every step ``h``."""
    n = len(scenario.q_init)
    x = plant.start(scenario.q_init)
    last = rows - 1

    def stage(t, y):
        f = plant.sense(t, y)
        tau, status = law(y[:n], y[n:], scenario.x0(t), scenario.v0(t), f)
        rec.seen(status)
        return plant.derivative(t, y, tau, f), tau, status, f

    for k in range(rows):
        t = k * h
        k1, tau, status, f = stage(t, x)
        rec.row(k, t, x[:n], x[n:], tau, status, f)
        if k == last:
            break
        x = rk4(lambda tt, y: stage(tt, y)[0], t, x, h, k1)
        if progress and k % 50 == 0:
            progress(k / last)
    return rec


def friction_slope(model, qd):
    """D = ∂V/∂qd (n,): viscous + coulomb/ε·(1 − tanh²(qd/ε)) per joint (N·m·s/rad, N·s/m);
    ``qd`` numpy or casadi."""
    out = []
    for i, b in enumerate(model.bodies):
        d = b.viscous
        if b.coulomb:
            d = d + b.coulomb / b.eps * (1 - cs.tanh(qd[i] / b.eps) ** 2)
        out.append(d)
    return cs.vertcat(*out)


class ImpgenPlant:
    """Eq. (14), ``I·qdd + C + V + S = tau + Jᵀ·F_int``, with impgen's CasADi dynamics
    (``quantities(model)``), the environment wrench of ``scenario.force`` at the tool."""

    name = "impgen"

    def __init__(self, model, quantities, scenario, stepping, substeps):
        self.model, self.qs, self.n = model, quantities, model.n
        n = model.n
        t, q, qd = cs.SX.sym("t"), cs.SX.sym("q", n), cs.SX.sym("qd", n)
        p = quantities["fk"](q)[0]
        tw = cs.mtimes(cs.DM(lift(model.task)), cs.mtimes(quantities["J"](q), qd))
        self._env_sym = cs.Function("f_arm", [t, q, qd], [scenario.force(t, p, tw)])
        self._env, self._qdd = Fast(self._env_sym), Fast(quantities["qdd"])
        self._fk = Fast(quantities["fk"])
        self.stepping, self.substeps = stepping, substeps
        self._step = Fast(self._step_function(stepping))

    def _step_function(self, stepping):
        """casadi (t, x, tau) -> x after one step of ``stepping`` with tau held."""
        n, h = self.n, stepping.h
        t, x, tau = cs.SX.sym("t"), cs.SX.sym("x", 2 * n), cs.SX.sym("tau", n)

        def f(tt, y):
            q, qd = y[:n], y[n:]
            return cs.vertcat(qd, self.qs["qdd"](q, qd, tau, self._env_sym(tt, q, qd)))

        if stepping.method == "rk4":
            x1 = rk4(f, t, x, h)
        else:
            hd = h * ROS_D
            Iq = self.qs["I"](x[:n])
            factor = ldl(Iq + cs.diag(hd * friction_slope(self.model, x[n:])))

            def wsolve(r):  # W = 1 - h·d·[[0, 1], [0, -I⁻¹D]]
                kv = ldl_solve(factor, cs.mtimes(Iq, r[n:]))
                return cs.vertcat(r[:n] + hd * kv, kv)

            x1 = ros2(f, wsolve, t, x, h)
        return cs.Function("plant_step", [t, x, tau], [x1], {"cse": True})

    def start(self, q_init):
        return np.concatenate([q_init, np.zeros(self.n)])

    def sense(self, t, x):
        return self._env(t, x[:self.n], x[self.n:])[0]

    def derivative(self, t, x, tau, f):
        return np.concatenate([x[self.n:], self._qdd(x[:self.n], x[self.n:], tau, f)[0]])

    def advance(self, t, x, tau):
        h = self.stepping.h
        for i in range(self.substeps):
            x = self._step(t + i * h, x, tau)[0]
        return x

    def tool(self, x):
        p, r = self._fk(x[:self.n])
        return p, r.reshape(3, 3, order="F")
