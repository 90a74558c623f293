"""The concepts every module shares, each declared once: task kinds, joint kinds and the
status codes of the generated functions (docs/conventions.md).

``Task`` and ``JointKind`` are string enums (``Task.POSE == "pose"``), so specs, manifests
and messages spell them as the YAML does; ``Status`` is an ``IntEnum`` whose values are the
codes the C returns. :mod:`impgen.verify.reference` keeps tables of its own on purpose: it checks
this code and must not share it.
"""

from enum import Enum, IntEnum

__all__ = ["Task", "JointKind", "Precision", "Status", "HOLD_TEXT", "Function", "FUNCTIONS",
           "REGISTRY", "LAWS", "OTHERS", "builds"]


class Task(str, Enum):
    """End-point task kind: which coordinates X, velocity rows V and wrench rows it has."""

    PLANAR = "planar"  # (x, y) of the tool point in the base x–y plane
    PLANAR_POSE = "planar_pose"  # (x, y, φ), φ the tool angle about base z
    POSITION = "position"  # (x, y, z)
    POSE = "pose"  # position and orientation; V = (v, ω)

    def __str__(self):
        return self.value

    __repr__ = lambda self: repr(self.value)  # noqa: E731  (messages quote 'pose')

    @property
    def rows(self):
        """Indices of the task's rows in a six-row (v, ω) quantity, base frame."""
        return {"planar": (0, 1), "planar_pose": (0, 1, 5), "position": (0, 1, 2),
                "pose": (0, 1, 2, 3, 4, 5)}[self.value]

    @property
    def m(self):
        """Number of task coordinates: rows of J, entries of V, F_int and e."""
        return len(self.rows)

    @property
    def linear(self):
        """How many of the rows are linear (m, m/s, N); the rest are angular."""
        return sum(r < 3 for r in self.rows)

    @property
    def angular(self):
        return self.m - self.linear

    @property
    def nx(self):
        """Numbers in X and x0: m, except 7 for a pose (position, quaternion w x y z)."""
        return 7 if self is Task.POSE else self.m

    @property
    def coordinates(self):
        """What X holds, for documentation."""
        return {"planar": "tool point (x, y)",
                "planar_pose": "tool point and angle about z (x, y, phi)",
                "position": "tool point (x, y, z)",
                "pose": "tool position (x, y, z) then orientation as a unit quaternion "
                        "(w, x, y, z)"}[self.value]

    @property
    def planar(self):
        """True for the tasks of an arm moving in the base x–y plane."""
        return self in (Task.PLANAR, Task.PLANAR_POSE)

    def units(self):
        """Units of (x, v, f, M, B, K) per task coordinate, comma-separated."""
        def rows(lin, ang):
            return ", ".join([lin] * self.linear + [ang] * self.angular) if self.angular else lin
        return {
            "x": "m, m, m, 1, 1, 1, 1" if self is Task.POSE else rows("m", "rad"),
            "v": rows("m/s", "rad/s"), "f": rows("N", "N*m"), "M": rows("kg", "kg*m^2"),
            "B": rows("N*s/m", "N*m*s/rad"), "K": rows("N/m", "N*m/rad"),
        }


class JointKind(str, Enum):
    """Joint kind, with the units of its position, velocity, acceleration and force."""

    REVOLUTE = "revolute"
    PRISMATIC = "prismatic"

    def __str__(self):
        return self.value

    __repr__ = lambda self: repr(self.value)  # noqa: E731

    @property
    def units(self):
        """(q, qd, qdd, tau, damping) units."""
        if self is JointKind.REVOLUTE:
            return ("rad", "rad/s", "rad/s^2", "N*m", "N*m*s/rad")
        return ("m", "m/s", "m/s^2", "N", "N*s/m")


class Precision(str, Enum):
    """Floating-point type of a generated build: every argument, constant and intermediate."""

    DOUBLE = "double"  # IEEE binary64
    SINGLE = "single"  # IEEE binary32, for single-precision FPUs (Cortex-M4F)

    def __str__(self):
        return self.value

    __repr__ = lambda self: repr(self.value)  # noqa: E731

    @property
    def c_type(self):
        return "double" if self is Precision.DOUBLE else "float"

    @property
    def dtype(self):
        """numpy dtype name of the arrays a build reads and writes."""
        return "float64" if self is Precision.DOUBLE else "float32"

    @property
    def size(self):
        """Bytes per number."""
        return 8 if self is Precision.DOUBLE else 4


HOLD_TEXT = "tau is the safe hold S(q) - D.qd"


class Status(IntEnum):
    """Status codes of every generated function (0 is success); ``text`` says when each is
    returned and what the outputs are then (docs/conventions.md)."""

    OK = 0
    NONFINITE_INPUT = 1
    BAD_QUATERNION = 2
    ORIENTATION_FLIP = 3
    SINGULAR = 4
    NONFINITE_OUTPUT = 5
    BAD_IMPEDANCE = 6
    BAD_COMMAND = 7
    SATURATED = 8
    TANK_LIMITED = 9  # the stateful step's (impgen.law.step) from here on
    RATE_LIMITED = 10
    BAD_DT = 11
    BAD_STATE = 12

    @property
    def text(self):
        return _TEXTS[self]

    @property
    def holds(self):
        """True when a law (or the stateful step) returns the safe hold with this status:
        not OK, SINGULAR, SATURATED, TANK_LIMITED or RATE_LIMITED, which return the law's
        own torque (the step's limited to its torque rate)."""
        return self not in (Status.OK, Status.SINGULAR, Status.SATURATED,
                            Status.TANK_LIMITED, Status.RATE_LIMITED)


_TEXTS = {
    Status.OK: "success",
    Status.NONFINITE_INPUT: "an input is NaN or infinite; " + HOLD_TEXT + " if q and qd are "
                            "finite, else zero (other functions: the outputs are zero)",
    Status.BAD_QUATERNION: "the x0 quaternion norm differs from 1 by more than 1e-3; "
                           + HOLD_TEXT,
    Status.ORIENTATION_FLIP: "the orientation error is within 1e-3 rad of 180 degrees, where "
                             "its axis is undefined; " + HOLD_TEXT,
    Status.SINGULAR: "the Jacobian is singular or nearly: for impedance, the Hadamard ratio "
                     "|det J|/prod_j ||J_j|| (for a redundant arm min|R_ii|/max|R_ii| of the "
                     "QR of J') is below the threshold and tau is the eq. (4)+(7) law "
                     "plus C + V + S (inverse dynamics at zero commanded acceleration); for "
                     "mobility, some W_ii is 0 and that effective mass reads 0",
    Status.NONFINITE_OUTPUT: "an output came out NaN or infinite (overflow); " + HOLD_TEXT
                             + " (other functions: the outputs are zero)",
    Status.BAD_IMPEDANCE: "a run-time M, B or K is not symmetric (to 1e-5 relative), or M is "
                          "not positive definite, or B or K not positive semidefinite; "
                          + HOLD_TEXT,
    Status.BAD_COMMAND: "a command c is outside the range its spec declares; " + HOLD_TEXT,
    Status.SATURATED: "the law is otherwise OK but some |tau_i| exceeded its torque limit: "
                      "tau is the law's torque with each component clipped to "
                      "[-limit_i, limit_i], so the commanded impedance is not delivered",
    Status.TANK_LIMITED: "the step is otherwise OK but the energy tank could not pay the "
                         "whole change of commands and run-time M, B, K: the state's c (and "
                         "gains) moved only the fraction of the way the tank pays for, and tau "
                         "is the law at those",
    Status.RATE_LIMITED: "the step is otherwise OK but some tau_i changed by more than "
                         "torque_rate_limit_i*dt since the last step: tau is the law's torque "
                         "with that change clipped",
    Status.BAD_DT: "dt is not positive or exceeds the spec's max_dt; the step returns the "
                   "safe hold moved from the last torque by at most torque_rate_limit*dt "
                   "(dt capped at max_dt; 0 for dt <= 0) and keeps its state",
    Status.BAD_STATE: "the state is not one the step wrote: not initialised by step_init "
                      "(or step_init failed), a NaN or infinite entry, the tank outside "
                      "[0, max], a command outside its range or a run-time M, B or K that "
                      "fails its check; the step returns the safe hold (moved from the "
                      "state's tau at the torque rate where that is finite) and changes only "
                      "the state's tau; step_init recovers it",
}


class Function:
    """One generated function as the registry declares it: the C name suffix, the paper's
    equation, the header title, its inputs (names of impgen.law's arguments; a run-time
    M, B or K only where the spec asks for it, the commands c only where its K or B
    reads them), which statuses it can return, and
    ``build``, how it is built: the function of :mod:`impgen.law` that registers itself
    with :func:`builds` (it takes an ``impgen.law.setting.Setting`` and returns an
    ``impgen.law.Law``, whose notes the header prints under the title)."""

    build = None

    def __init__(self, name, equation, title, inputs, law=False, orientation=False,
                 singular=False):
        self.name, self.equation, self.title, self.inputs = name, equation, title, inputs
        self.law = law  # a control law (the spec's `laws:`), returning the safe hold
        self.orientation = orientation  # reads x0: BAD_QUATERNION, ORIENTATION_FLIP (pose)
        self.singular = singular  # may return SINGULAR
        self.gains = "".join(k for k in inputs if k in "MBK")  # run-time gains it can read

    def __repr__(self):
        return f"Function({self.name!r})"


# The registry: every generated function, in the order of the generated files. The laws
# come first, in the order `laws:` is normalised to; the other functions (the plant's and
# its building blocks, chosen by `functions:`) follow every law, in this order too.
FUNCTIONS = tuple(Function(*args, **kw) for args, kw in (
    (("stiffness", "eq. (4)", "T = J'.K.(X0 - L(q))", ("q", "x0", "c", "K")),
     dict(law=True, orientation=True)),
    (("damping", "eq. (7)", "T = J'.B.(V0 - J.qd)", ("q", "qd", "v0", "c", "B")),
     dict(law=True)),
    (("stiffness_damping", "eqs. (4) + (7)", "T = J'.(K.(X0 - L(q)) + B.(V0 - J.qd))",
      ("q", "qd", "x0", "v0", "c", "B", "K")), dict(law=True, orientation=True)),
    (("impedance", "eq. (15)", "full impedance with inertia shaping and force feedback",
      ("q", "qd", "x0", "v0", "f_int", "c", "M", "B", "K")),
     dict(law=True, orientation=True, singular=True)),
    (("mobility", "Appendix II",
      "end-point mobility W = J.I^-1.J' and effective masses 1/W_ii", ("q",)),
     dict(singular=True)),
    (("forward_dynamics", "eq. (14)",
      "the arm's own dynamics, qdd from the applied tau and f_int", ("q", "qd", "tau", "f_int")),
     {}),
    (("endpoint", "X = L(q), V = J.qd", "end-point task coordinates and velocity", ("q", "qd")),
     {}),
    (("mass_matrix", "eq. (14)", "joint-space inertia I(q) of the plant", ("q",)), {}),
    (("bias", "eq. (14)", "the plant's bias torques C(q, qd) + V(qd) + S(q)", ("q", "qd")),
     {}),
    (("gravity", "eq. (14)", "gravity torques S(q) of the plant", ("q",)), {}),
    (("jacobian", "eq. (2)", "task Jacobian J(q) of the tool point, V = J.qd", ("q",)), {}),
    (("jacobian_dot_qd", "G = Jdot.qd", "velocity-product end-point acceleration "
      "G = Jdot(q, qd).qd", ("q", "qd")), {}),
    (("momentum_terms", "eq. (14)", "generalized momentum p = I(q).qd and the rest of its "
      "rate, C'(q, qd).qd - S(q) - V(qd)", ("q", "qd")), {}),
))
REGISTRY = {f.name: f for f in FUNCTIONS}
LAWS = tuple(f.name for f in FUNCTIONS if f.law)  # what a spec's `laws:` may list
OTHERS = tuple(f.name for f in FUNCTIONS if not f.law)  # what its `functions:` may list


def builds(name):
    """Decorator: the decorated function builds registry entry ``name`` (one builder per
    entry; the registry stays the only list of functions)."""
    def register(build):
        entry = REGISTRY[name]
        if entry.build is not None and _where(entry.build) != _where(build):  # not a reload
            raise RuntimeError(f"two builders for {name!r}")
        entry.build = build
        return build
    return register


def _where(fn):
    return fn.__module__, fn.__qualname__
