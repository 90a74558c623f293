"""End-point mobility, apparent mass and stiffness of an arm, and ``impgen analyze``.

Hogan (1985), Part II: the end-point mobility W = J·I⁻¹·Jᵀ (eq. 19, Appendix II), the
apparent mass 1/(uᵀ·W·u) it gives along a unit direction u at rest, the ellipsoid of
gyration, the end-point stiffness seen through a joint stiffness, K_o = Jᵀ·K_x·J
(Appendix III), and two sweeps: the self-motion of a three-joint planar arm with its
end-point fixed (Fig. 2, Table 1), and where a two-joint planar arm can produce an
end-point stiffness from mono- and biarticular actuator stiffnesses alone (Fig. 3,
Appendix III).

Modules, each importing only those above it:

- :mod:`~impgen.analysis.matrices`: the quantities from plain numpy J and I
  (:func:`mobility` ... :func:`condition_number`), so tests can feed
  :mod:`impgen.verify.reference` as well;
- :mod:`~impgen.analysis.evaluate`: the symbolic path (:func:`impgen.law.quantities`)
  evaluated numerically (:class:`Evaluator`) and :func:`analyze` at one configuration;
- :mod:`~impgen.analysis.local`: the local stiffness ∂F_K/∂e of a nonlinear K (the
  Hessian of a potential, the Jacobian of a force, K(c)) at a configuration and commands;
- :mod:`~impgen.analysis.redundancy` (Fig. 2), :mod:`~impgen.analysis.roots` and
  :mod:`~impgen.analysis.actuators` (Fig. 3, :func:`feasibility`): the sweeps;
- :mod:`~impgen.analysis.report` (text, JSON), :mod:`~impgen.analysis.plot_analysis` (PNG);
  ``impgen analyze`` is :mod:`impgen.cli.analyze`.

Everything is SI and in the base frame; joint angles in rad. An infinite value (the
apparent mass along a direction the end-point cannot be accelerated in, the condition
number of a singular J) is ``math.inf`` in Python and ``null`` in JSON.
"""

from .evaluate import Evaluator, analyze
from .local import has_nonlinear_stiffness, local_stiffness
from .actuators import actuator_split, actuator_stiffness, feasibility
from .matrices import (SINGULAR_COND, ZERO_RTOL, analyze_matrices, condition_number,
                       effective_mass, endpoint_stiffness, manipulability, mobility,
                       principal)
from .plot_analysis import plot_analysis, plot_feasibility, plot_redundancy
from .redundancy import redundancy_sweep
from .report import format_analysis, format_feasibility, format_redundancy

__all__ = [
    "mobility", "effective_mass", "principal", "endpoint_stiffness", "manipulability",
    "condition_number", "analyze_matrices", "Evaluator", "analyze", "local_stiffness",
    "has_nonlinear_stiffness", "redundancy_sweep",
    "actuator_stiffness", "actuator_split", "feasibility", "format_analysis",
    "format_redundancy", "format_feasibility", "plot_analysis", "plot_redundancy",
    "plot_feasibility", "SINGULAR_COND", "ZERO_RTOL",
]
