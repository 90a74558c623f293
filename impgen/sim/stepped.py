"""The commands over a run and the stateful step in the loop (docs/simulate.md, "Commands
over time and the stateful step"): :class:`Requests`, the commands {c} the controller is
given at each tick (a trajectory's command columns, the pump's switching); :class:`StepLaw`,
the generated ``<name>_step`` through a :class:`~impgen.runtime.stepper.Stepper` at
dt = 1/rate, with the interface of :class:`~impgen.sim.plant.Law`; and :class:`TargetStep`,
the same step driven by the target model's own state (the arm placed where the target is),
so that the target model runs with the parameters and tank its own tank allows. Base frame,
SI units."""

import numpy as np

from ..contracts import Status
from ..errors import ImpgenError
from .fast import Fast
from .target import task_error
from .taskspace import difference

__all__ = ["Requests", "StepLaw", "TargetStep", "IK_TOL"]

IK_TOL = 1e-13  # m or rad, the target's pose reproduced by the joints (below H's rounding)
_IK_ITERATIONS = 30


def _least_norm(J, r):
    """The least-norm x (n,) with J·x = r, J (m×n) of full row rank m ≤ n."""
    if J.shape[0] == J.shape[1]:
        return np.linalg.solve(J, r)
    return J.T @ np.linalg.solve(J @ J.T, r)


class Requests:
    """``requests(t, q, qd) -> c`` (k,): the commands the controller is given at time t and
    the measured joint state: the run's ``base`` (k,), with a trajectory's command columns
    at t, and the pump's command at its high value while the spring gives energy back
    (F_K(e)·ṽ ≥ 0: from each peak of the stored energy on) and at its low value while it
    stores it (from each minimum, the zero crossings of a one-axis swing)."""

    def __init__(self, spec, base, scenario, target, quantities):
        self.base, self.sc, self.target = np.asarray(base, float), scenario, target
        self.index = {c.name: i for i, c in enumerate(spec.commands)}
        self.task = spec.task
        self._fk, self._J = Fast(quantities["fk"]), Fast(quantities["J"])

    def __call__(self, t, q, qd):
        c = self.base.copy()
        for name, value in getattr(self.sc.move, "commands", lambda t: {})(t).items():
            c[self.index[name]] = value
        pump = self.sc.pump
        if pump is not None:
            p, r = self._fk(q)
            e = task_error(self.task, self.sc, t, p, r.reshape(3, 3, order="F"))
            m = len(e)
            vt = self._J(q)[0].reshape(m, -1, order="F") @ qd - self.sc.v0(t)
            power = self.target.spring(e, c) @ vt
            c[pump["index"]] = pump["high"] if power >= 0 else pump["low"]
        return c


class StepLaw:
    """``<name>_step`` of ``controller`` as the loop's law: ``start(q)`` sets a fresh state
    up (step_init, at rest at q, with the run's run-time M, B, K); each call is one tick of
    dt = 1/``rate`` s with the requested commands ``c`` (the run's where not given) and the
    run's gains; ``applied()`` reads the commands and tank the tick left in the state."""

    def __init__(self, controller, inputs, rate):
        self.controller, self.dt = controller, 1.0 / rate
        names = [a["name"] for a in controller.step.inputs]
        self.gains = {k: v for k, v in inputs.items() if k in ("M", "B", "K") and k in names}
        self.c = inputs.get("c") if "c" in names else None
        self.f_int = "f_int" in names  # not where a momentum observer feeds its estimate
        self.stepper, self._estimate = None, None

    def start(self, q):
        self.stepper = self.controller.stepper(q, **self.gains)
        if self.stepper.status != Status.OK:
            raise ImpgenError(f"{self.controller.name}_step_init failed at q_init with status "
                              f"{self.stepper.status} ({Status(self.stepper.status).name})")

    def __call__(self, q, qd, x0, v0, f, c=None):
        """(tau, status) of one tick; a momentum observer's tau_ext and f_ext are kept for
        :meth:`estimate`."""
        args = dict(q=q, qd=qd, x0=x0, v0=v0, **self.gains)
        if self.f_int:
            args["f_int"] = f
        if self.c is not None:
            args["c"] = self.c if c is None else c
        out = self.stepper.step(self.dt, **args)
        self._estimate = (out[1], out[2]) if len(out) == 4 else None
        return out[0], out[-1]

    def estimate(self):
        """(tau_ext (n,), f_ext (m,)) of the momentum observer at the last tick, or None
        without one."""
        return self._estimate

    def applied(self):
        fields = self.stepper.fields
        c = self.stepper["c"] if "c" in fields else self.c
        tank = float(self.stepper["tank_energy"][0]) if "tank_energy" in fields else None
        return c, tank


class TargetStep:
    """The step driven by the target model, for :func:`~impgen.sim.target.run_target`'s
    ``tick``: at row k the joints are solved for the target's pose (Newton's method on
    X(q) ⊖ X_target from the previous row's joints, q_init at the start, to IK_TOL) and
    velocity (the least-norm qd with J·qd = V), and the step gets them with X0, V0, the
    target's F_int and the commands the arm's controller was given (``requests``, rows × k),
    so that it measures the target's e and ṽ and refills from the target's motion.
    ``tank`` (rows,) holds the tank each tick left, ``statuses`` a count of its statuses."""

    def __init__(self, law, model, quantities, scenario, rows, requests):
        self.law, self.model, self.sc, self.requests = law, model, scenario, requests
        self._fk, self._J = Fast(quantities["fk"]), Fast(quantities["J"])
        self.tank = np.full(rows, np.nan)
        self.statuses, self._q = {}, None

    def _jacobian(self, q):
        return self._J(q)[0].reshape(self.model.m, self.model.n, order="F")

    def solve(self, p, r, q):
        """Joints (n,) whose tool pose is (p, r), by Newton's method from q."""
        task = self.model.task
        for _ in range(_IK_ITERATIONS):
            pq, rq = self._fk(q)
            err = difference(task, p, r, pq, rq.reshape(3, 3, order="F"))
            if np.max(np.abs(err)) <= IK_TOL:
                return q
            q = q + _least_norm(self._jacobian(q), err)
        raise ImpgenError(f"the target model's pose has no joint solution near the last one "
                          f"(error {np.max(np.abs(err)):.3g} after {_IK_ITERATIONS} Newton "
                          "steps): its stateful step cannot measure it")

    def __call__(self, k, t, p, r, V, f):
        if k == 0:
            self.law.start(self.sc.q_init)
            self._q = np.array(self.sc.q_init, dtype=float)
        q = self._q = self.solve(p, r, self._q)
        qd = _least_norm(self._jacobian(q), V)
        request = self.requests[k] if self.requests is not None else None
        _, status = self.law(q, qd, self.sc.x0(t), self.sc.v0(t), f, request)
        self.statuses[status] = self.statuses.get(status, 0) + 1
        c, tank = self.law.applied()
        if tank is not None:
            self.tank[k] = tank
        return c
