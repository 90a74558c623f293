"""Hogan's impedance-control laws as ``casadi.Function``s (docs/conventions.md, "The laws
as computed").

Each law has named inputs (``q``, ``qd``, ``x0``, ``v0``, ``f_int`` as it needs them, then
run-time impedance parameters ``M``, ``B``, ``K``) and three outputs: ``tau`` (n, joint
forces, N·m or N), ``status`` (a :class:`~impgen.contracts.Status` code) and ``hold`` (n,
the safe hold S(q) − D·qd, see :class:`Hold`). The generated C adds the input and output
finiteness checks (statuses 1 and 5) around it and returns the hold in place of tau on
every status but OK and SINGULAR.

Modules: ``function`` (what a generated function is), ``setting`` (the symbols and shared
expressions), ``task`` and ``gains`` (the error and the parameters), one module per family
of laws (``stiffness``: eqs. (4), (7); ``impedance``: eq. (15); ``plant``; ``blocks``, the
plant's building blocks), ``limits`` (the joint-limit potential every law adds),
``choice`` (the cheapest of equivalent forms), ``build`` (the registry walk),
``quantities``, and ``step`` with ``state``: the stateful step around the impedance law (a
spec's ``stages``) and its state's layout.
"""

from .assemble import HOLD_RATE, build_laws, hold_damping
from .function import Arg, Hold, Kernel, Law, hadamard_ratio
from .gains import GAIN_TOL
from .quantities import quantities
from .task import FLIP_TOL, QUAT_TOL, task_error, task_x

__all__ = ["Arg", "Hold", "Kernel", "Law", "build_laws", "hold_damping", "quantities",
           "task_error", "task_x", "hadamard_ratio", "GAIN_TOL", "HOLD_RATE", "QUAT_TOL",
           "FLIP_TOL"]
