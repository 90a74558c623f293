"""What a generated function is, as data: its arguments, the LU kernel between the two
halves of a law, the safe hold, and :class:`Law`, the CasADi Function with all of it."""

from dataclasses import dataclass

import casadi as cs
import numpy as np

from . import lu_plan
from ..contracts import REGISTRY, Status, Task

__all__ = ["Arg", "Kernel", "Solve", "Hold", "Law", "hadamard_ratio", "make", "hold_note",
           "pattern"]

_ALWAYS = {Status.OK, Status.NONFINITE_INPUT, Status.NONFINITE_OUTPUT}  # every function


@dataclass(frozen=True)
class Arg:
    """One argument of a generated function: name, shape, unit and meaning."""

    name: str
    shape: tuple
    unit: str
    doc: str

    @property
    def size(self):
        return int(np.prod(self.shape))


@dataclass(frozen=True)
class Kernel:
    """A solve J·x = b done in C between two halves of a law's straight-line code.

    Gaussian elimination with partial pivoting (impgen/law/lu_plan.py, emitted by impgen/codegen/lu.py): its row choices depend on
    the data, which C does with exact arithmetic blends and a CasADi graph could only do
    with many selects; ``pattern`` (J's entries that are constant for every q) lets it
    skip what is exactly zero. The law's Function then takes two more inputs, ``x`` (n)
    and ``regular`` (1, 1 when the Hadamard ratio |det J| / Π‖J_j‖ is at least
    ``threshold``, and then x = J⁻¹·b; else 0 and x = 0), and returns two more outputs,
    J (n×n, column-major) and b (n), which do not depend on them.
    """

    n: int
    threshold: float
    pattern: tuple  # pattern[i][j]: None where J_ij varies with q, else its constant value
    INPUTS = ("lu_x", "lu_regular")  # the Function's extra inputs and outputs, by name
    OUTPUTS = ("lu_J", "lu_b")

    def call(self, function, args):
        """The outputs of ``function`` (a Function with this kernel's extra inputs last and
        its extra outputs named lu_J, lu_b) at ``args``, the solve done by numpy as the C
        does it: a first call for J and b, then x (0 where J is not regular), then the
        second call."""
        at = function.name_out().index("lu_J")
        first = function(*args, np.zeros(self.n), 0.0)
        J = np.array(first[at], dtype=float).reshape(self.n, self.n)
        b = np.array(first[at + 1], dtype=float).ravel()
        regular = hadamard_ratio(J) >= self.threshold
        x = np.linalg.solve(J, b) if regular else np.zeros(self.n)
        return function(*args, x, float(regular))

    @property
    def work(self):
        """Doubles of stack the kernel adds to its law: the arrays lu_J, lu_b, lu_x and
        lu_regular, and the solve's own locals (impgen/law/lu_plan.py, emitted by impgen/codegen/lu.py)."""
        return 2 * self.n + self.n * self.n + 2 * self.n + 4


@dataclass(frozen=True)
class Solve:
    """The SX side of a kernel: the symbols ``x`` (n) and ``regular`` (1) the C fills in,
    and the J (n×n) and b (n) it reads; ``threshold`` on the Hadamard ratio."""

    x: object
    regular: object
    J: object
    b: object
    threshold: float


@dataclass(frozen=True)
class Hold:
    """The safe hold a law returns on a non-OK status (docs/conventions.md, "Status codes").

    tau_hold = S(q) − D·qd: gravity compensation S(q) when ``gravity``, joint damping
    ``damping`` = diag(D) (n, N·m·s/rad or N·s/m per joint; empty for a law without a qd
    input). It depends on q and qd only; the C returns zero where they are not finite.
    """

    damping: tuple
    gravity: bool


@dataclass(frozen=True)
class Law:
    """A generated function: its registry name, the CasADi Function, the documented
    arguments and the header's notes on what it computes."""

    name: str  # C symbol suffix and impgen.contracts.REGISTRY key, e.g. "impedance"
    equation: str
    function: cs.Function
    inputs: tuple
    outputs: tuple
    statuses: tuple
    kernel: object = None  # Kernel or None
    hold: object = None  # Hold (laws) or None (plant functions: zero outputs on a status)
    notes: tuple = ()  # sentences for the header, after the title
    # the safe hold as a Function of the law's q (and qd): computed only where returned
    hold_function: object = None
    # n numbers (N·m or N): the C clips tau, the hold too, to ±limit (None: no clipping)
    torque_limits: tuple = None
    frame: int = -1  # the frame of the Jacobian it was built in (-1 the base, else a link)

    @property
    def cost(self):
        """Operations per call that returns OK: CasADi instructions plus the kernel's
        planned ones (the safe hold is computed only on the statuses that return it)."""
        extra = lu_plan.cost(self.kernel.pattern) if self.kernel else 0
        return self.function.n_instructions() + extra

    def evaluate(self, **values):
        """Numeric outputs and status of the generated function, as the C computes them
        (the kernel's solve by numpy; the hold in place of tau on statuses 2, 3 and 6;
        tau clipped to the torque limits, OK then SATURATED where one was clipped),
        without the C's finiteness checks."""
        args = [np.ravel(np.asarray(values[a.name], dtype=float)) for a in self.inputs]
        n_out = len(self.outputs)
        if self.kernel is None:
            out = self.function(*args)
            out = out if isinstance(out, tuple) else (out,)
        else:
            out = self.kernel.call(self.function, args)
        outs = [np.array(o, dtype=float).ravel() for o in out[:n_out]]
        status = int(np.array(out[n_out], dtype=float).ravel()[0])
        if self.hold is not None and Status(status).holds:
            state = [np.ravel(np.asarray(values[name], dtype=float))
                     for name in self.hold_function.name_in()]
            outs[0] = np.array(self.hold_function(*state), dtype=float).ravel()
        if self.torque_limits is not None:
            limit = np.array(self.torque_limits)
            clipped = np.any((outs[0] > limit) | (outs[0] < -limit))
            outs[0] = np.clip(outs[0], -limit, limit)
            status = Status.SATURATED if clipped and status == Status.OK else status
        return (*outs, int(status))


def hadamard_ratio(J):
    """|det J| / Π_j ‖J_j‖ (columns), in [0, 1]: 0 exactly when J is singular, unchanged by
    rotations of the task frame; the impedance law's singularity measure for square J."""
    norms = np.prod(np.linalg.norm(J, axis=0))
    return abs(np.linalg.det(J)) / norms if norms > 0 else 0.0


def hold_note(hold):
    """The header's sentence on a law's safe hold."""
    g, d = hold.gravity, bool(hold.damping)
    text = {(True, True): "S(q) - D.qd", (True, False): "S(q)",
            (False, True): "-D.qd", (False, False): "0"}[g, d]
    return f"Safe hold: tau = {text}" + ("." if d else " (no qd input: no damping).")


def make(spec, name, ins, in_docs, outs, out_docs, status, kernel=None, hold=None, notes=()):
    """The :class:`Law` for registry entry ``name``: inputs ``ins`` (documented by
    ``in_docs``), outputs ``outs``, ``status``, then the kernel's J and b (``kernel``, a
    :class:`Solve`); ``hold`` = (SX of q and qd, Hold) for a law, its own Function."""
    names = [a.name for a in in_docs]
    extra_in, extra_out, kern = [], [], None
    if kernel is not None:  # the C kernel between the two halves of the law
        extra_in, extra_out = [kernel.x, kernel.regular], [kernel.J, kernel.b]
        names = list(names) + list(Kernel.INPUTS)
        kern = Kernel(kernel.J.shape[0], kernel.threshold, pattern(kernel.J))
    fn = cs.Function(f"{spec.name}_{name}", list(ins) + extra_in,
                     [cs.densify(o) for o in list(outs) + [status] + extra_out],
                     names, [a.name for a in out_docs] + ["status"]
                     + (list(Kernel.OUTPUTS) if kern else []), {"cse": True})
    hold_fn = None
    if hold:
        state = [(x, a) for x, a in zip(ins, names) if a in ("q", "qd")]
        hold_fn = cs.Function(f"{spec.name}_{name}_hold", [x for x, _ in state],
                              [cs.densify(hold[0])], [a for _, a in state], ["hold"],
                              {"cse": True})
    notes = list(notes)
    if spec.task is Task.POSE and "x0" in names:
        notes.append("Orientation error: rotation vector of R0.R' (base frame).")
    return Law(name, REGISTRY[name].equation, fn, tuple(in_docs), tuple(out_docs),
               tuple(int(c) for c in _statuses(name, spec, names)), kern,
               hold[1] if hold else None,
               tuple(notes), hold_fn, spec.torque_limits if hold else None)


def pattern(J):
    """Structure of the SX matrix J: None where an entry varies, else its constant value."""
    return tuple(tuple(float(cs.evalf(J[i, j])) if J[i, j].is_constant() else None
                       for j in range(J.shape[1])) for i in range(J.shape[0]))


def _statuses(name, spec, names):
    """The codes generated function ``name`` with inputs ``names`` can return, from its
    registry entry."""
    f, codes = REGISTRY[name], set(_ALWAYS)
    if "c" in names:
        codes.add(Status.BAD_COMMAND)
    if f.orientation and spec.task is Task.POSE:
        codes |= {Status.BAD_QUATERNION, Status.ORIENTATION_FLIP}
    if f.singular:
        codes.add(Status.SINGULAR)
    if set(f.gains) & set(spec.impedance.runtime):
        codes.add(Status.BAD_IMPEDANCE)
    if f.law and spec.torque_limits is not None:
        codes.add(Status.SATURATED)
    return sorted(codes)
