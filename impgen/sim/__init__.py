"""Closed-loop simulation: the arm under its generated controller, against the target model.

The plant is the arm's own dynamics, eq. (14) ``I·qdd + C + V + S = tau + Jᵀ·F_int`` with
the spec's friction and gravity (:class:`~impgen.sim.plant.ImpgenPlant`), or MuJoCo's
(:mod:`impgen.sim.mjcf`). The controller is the generated C, loaded by :func:`impgen.load`;
it is sampled at ``rate`` Hz with a zero-order hold, as firmware runs it, or, with
``rate=0``, evaluated at every RK4 stage (continuous control, for verification). The same
scenario is run on the target model alone, eq. (11) ``M·dV/dt = K[X0 − X] + B[V0 − V] +
F_int`` in task space (:mod:`impgen.sim.target`; K[·], B[·] linear or the nonlinear
F_K, F_B at the run's commands {c}, :mod:`impgen.sim.parameters`), with the same
environment, and the end-point deviation between the two is reported per task axis. The
integrator and its step are chosen in :mod:`impgen.sim.integrate`. A spec with stages runs
its stateful step (:mod:`impgen.sim.stepped`), on the arm and on the target model, and
such a run, or one whose commands vary (a trajectory's command columns, the pump
scenarios), has the energy budget of :mod:`impgen.sim.budget`. See docs/simulate.md.

Modules: ``scenario`` (X0, V0, F_int, q_init), ``trajectory`` (X0, V0, f_ext as samples), ``integrate`` (RK4, the ros2 W-method, the
step), ``plant`` (the loop and impgen's plant), ``mjcf`` (MJCF and MuJoCo's plant),
``parameters`` (the run's gains and commands, the target's forces), ``target``,
``stepped`` (the commands over a run, the stateful step in the loop), ``budget`` (H, T, the
port's and the motion's energy, the excess), ``result``, ``plot_run``; ``taskspace`` and
``fast`` help them.
"""

from .budget import Budget
from .integrate import Stepping, stepping
from .plot_run import plot
from .result import Deviation, Result, Samples, Setup, TargetSamples, write_csv
from .run import BUDGET, simulate
from .scenario import SCENARIOS, Scenario, default_q_init, make_scenario
from .trajectory import Trajectory, read_trajectory

__all__ = ["SCENARIOS", "Scenario", "Result", "Setup", "Samples", "TargetSamples", "Budget",
           "Deviation", "Stepping", "BUDGET", "simulate", "make_scenario", "default_q_init",
           "stepping", "write_csv", "plot", "Trajectory", "read_trajectory"]
