"""What a validated arm spec is: the frozen dataclasses :mod:`impgen.spec` (YAML) and
:mod:`impgen.spec.urdf` (URDF chains) both produce, and the rules they share (C identifiers,
magnitude bounds, rigid-body inertia). SI units throughout; docs/spec.md documents each.
"""

import keyword
import re
from dataclasses import dataclass, field

import numpy as np

from ..contracts import LAWS, OTHERS, JointKind, Precision, Task

__all__ = [
    "Spec", "Joint", "Placement", "DH", "Inertial", "Friction", "Limits", "Impedance",
    "NullSpace", "JointLimitPotential", "Command", "Expression", "Nonlinear", "ERROR", "Tank",
    "Observer", "Stages", "LAWS", "OTHERS", "MAX_JOINTS",
    "LENGTH_MAX", "MASS_MAX", "GRAVITY_MAX", "GAIN_MAX",
    "is_identifier", "INERTIA_KEYS", "inertia_matrix", "check_inertia",
]

# C identifiers that CasADi also accepts as (parts of) Function names: no leading, trailing
# or double underscore (CasADi refuses "_a" and "a__b"; "a_" would make "a__stiffness")
IDENT = re.compile(r"[A-Za-z][A-Za-z0-9]*(?:_[A-Za-z0-9]+)*")
MAX_JOINTS = 32  # compile: 24 joints ~3 s, 32 ~13 s, 48 ~50 s and 300 MB (docs/spec.md)
C_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto "
    "if inline int long register restrict return short signed sizeof static struct switch "
    "typedef union unsigned void volatile while _Bool _Complex _Imaginary".split()
)
# ... and C++'s (with its alternative tokens), since <name>.hpp puts the spec's name and
# command names in C++ code; std too, which namespace impgen::std would hide.
CXX_KEYWORDS = frozenset(
    "alignas alignof and and_eq asm bitand bitor bool catch char8_t char16_t char32_t class "
    "compl concept consteval constexpr constinit const_cast co_await co_return co_yield "
    "decltype delete dynamic_cast explicit export false friend mutable namespace new "
    "noexcept not not_eq nullptr operator or or_eq private protected public "
    "reinterpret_cast requires static_assert static_cast template this thread_local throw "
    "true try typeid typename using virtual wchar_t xor xor_eq std".split()
)




def is_identifier(text):
    """True if ``text`` may name generated C symbols (see :data:`IDENT`), C, C++ and Python
    keywords excluded."""
    return (bool(IDENT.fullmatch(text)) and text not in C_KEYWORDS | CXX_KEYWORDS
            and not keyword.iskeyword(text))


# Magnitude bounds of spec numbers (docs/spec.md, "Ranges"), in the key's SI unit: far
# beyond any real arm, and small enough that no product the generated functions form from
# them at the nominal states can overflow a double (pipeline.check tests that too).
LENGTH_MAX = 1e3  # m: origins, com, DH a and d, tool offset; rad: angles; q_rest
MASS_MAX = 1e6  # kg, and kg·m² for inertia entries
GRAVITY_MAX = 1e3  # m/s² per component (about 100 g)
GAIN_MAX = 1e9  # impedance and null-space M, B, K entries; friction; joint limits unbounded


@dataclass(frozen=True)
class Placement:
    """URDF-style joint placement: joint frame in the parent link frame at q = 0."""

    xyz: tuple
    rpy: tuple
    axis: tuple  # unit vector, joint frame


@dataclass(frozen=True)
class DH:
    """Denavit–Hartenberg parameters (m, rad); ``theta``/``d`` are the joint offsets."""

    convention: str  # "classic" (distal) or "modified" (Craig, proximal)
    a: float
    alpha: float
    d: float
    theta: float


@dataclass(frozen=True)
class Inertial:
    """Link inertia: mass (kg), centre of mass (m) and inertia about it (kg·m²), link frame."""

    mass: float
    com: tuple
    inertia: tuple  # 3×3 row tuples, about the centre of mass, link-frame axes


@dataclass(frozen=True)
class Friction:
    """Joint friction V(qd) = viscous·qd + coulomb·tanh(qd/eps)."""

    viscous: float = 0.0
    coulomb: float = 0.0
    eps: float = 0.01


@dataclass(frozen=True)
class Limits:
    lower: float = None
    upper: float = None
    velocity: float = None
    effort: float = None


@dataclass(frozen=True)
class Joint:
    name: str
    type: JointKind
    placement: object  # Placement or DH
    inertial: Inertial
    friction: Friction
    limits: Limits


@dataclass(frozen=True)
class Command:
    """One of the command set {c} (the paper's eq. 9-11): a named run-time scalar, an entry
    of the C input ``c`` in spec order; ``low``/``high`` its allowed range (None: open)."""

    name: str
    default: float
    low: float = None
    high: float = None


@dataclass(frozen=True)
class Expression:
    """One scalar expression of the impedance language (docs/spec.md), as written in the
    spec, and the line it is on; :mod:`impgen.spec.expr` reads it."""

    text: str
    line: int
    key: str = None  # dotted path in the spec, for messages


ERROR = {"K": "e", "B": "de"}  # the variable of each force: task error, velocity error


@dataclass(frozen=True)
class Nonlinear:
    """A stiffness K[·] or damping B[·] given by expressions (eqs. 9-11): ``kind`` is
    "potential" (K: one P(e), F_K = dP/de), "dissipation" (B: one D(de), F_B = dD/dde),
    "force" (m expressions F(e) or F(de)) or "matrix" (m×m expressions of the commands,
    row-major); ``exprs`` the Expressions and ``parsed`` each one read and checked once,
    when the spec is (:class:`impgen.spec.expr.Parsed`, the same order)."""

    kind: str
    exprs: tuple
    parsed: tuple = field(default=(), compare=False, repr=False)


@dataclass(frozen=True)
class Impedance:
    """Desired end-point impedance (eq. 11): m×m matrices, None where a run-time input;
    K and B may be :class:`Nonlinear` instead."""

    M: object
    B: object
    K: object
    runtime: tuple  # names among ("M", "B", "K") passed to the C at run time


@dataclass(frozen=True)
class NullSpace:
    """Posture impedance for redundant arms: tau0 = K·(q_rest − q) − B·qd, projected."""

    K: object  # n×n
    B: object  # n×n
    q_rest: tuple


@dataclass(frozen=True)
class Tank:
    """The stateful step's energy tank (J): it starts at ``initial`` and stays within
    [``low``, ``high``] (the spec's ``min`` and ``max``)."""

    initial: float
    low: float
    high: float


@dataclass(frozen=True)
class Observer:
    """The stateful step's generalized-momentum observer (docs/conventions.md, "The
    momentum observer"): ``gain`` K_O per joint (1/s), and whether the step feeds its
    estimate f_ext to the law as F_int (``feed``) or only reports it."""

    gain: tuple
    feed: bool = False


@dataclass(frozen=True)
class Stages:
    """What the stateful step ``<name>_step`` adds around the impedance law (docs/spec.md,
    "Stages"); None where the spec leaves a stage out."""

    energy_tank: object = None  # Tank
    torque_rate_limit: tuple = None  # n numbers > 0, N·m/s or N/s per joint
    command_filter: float = None  # s, time constant of the first-order filter
    max_dt: float = None  # s, the largest dt the step accepts
    observer: object = None  # Observer: the momentum observer's tau_ext and f_ext, or None


@dataclass(frozen=True)
class JointLimitPotential:
    """The joint-limit potential U(q) = sum_i U_i(q_i) (docs/conventions.md, "Joint-limit
    potential"): per joint (n numbers each) the ``margin`` (rad or m) inside each limit where
    U_i rises, the ``gain`` (N·m/rad or N/m) that scales it, and the limits ``lower`` and
    ``upper`` (rad or m) it keeps the joint from; ``null_space_only``: its torque projected
    into the null space of J (redundant arms only)."""

    margin: tuple
    gain: tuple
    lower: tuple
    upper: tuple
    null_space_only: bool = False


@dataclass(frozen=True)
class Spec:
    name: str
    file: str
    sha256: str
    gravity: tuple  # base frame, m/s²
    joints: tuple
    tool: Placement  # tool frame in the last link frame (axis unused)
    task: Task
    impedance: Impedance
    laws: tuple
    gravity_compensation: bool = True
    null_space: object = None  # NullSpace or None
    # flags cond(J) beyond about 1e3-1e4 on 6-joint arms (docs/spec.md)
    singular_threshold: float = 1e-4
    snap_angles: float = 0.0  # rad; 0 snaps only rounding-level differences from k·π/2
    lines: dict = field(default_factory=dict, compare=False, repr=False)
    hold_damping: tuple = None  # n numbers, N·m·s/rad or N·s/m; None: the computed default
    precision: Precision = Precision.DOUBLE  # of the generated C
    commands: tuple = ()  # Command, in the order of the C input c
    locked: tuple = ()  # (URDF joint, position rad or m, mimic leader or None) merged rigidly
    torque_limits: tuple = None  # n numbers > 0 (N·m or N per joint), or None: no clipping
    functions: tuple = OTHERS  # the functions beside the laws, registry order (`functions:`)
    stages: object = None  # Stages: the stateful step around the impedance law, or None
    joint_limit_potential: object = None  # JointLimitPotential or None

    @property
    def n(self):
        """Number of joints."""
        return len(self.joints)

    @property
    def m(self):
        """Number of task coordinates (rows of J)."""
        return self.task.m


INERTIA_KEYS = ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")  # as URDF and spec files name them


def inertia_matrix(ixx, iyy, izz, ixy=0.0, ixz=0.0, iyz=0.0):
    """The symmetric 3×3 inertia tensor (kg·m²) of its six entries."""
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def check_inertia(tensor, where):
    """Refuse an inertia tensor that no rigid body has (raises ``where.error``)."""
    tensor = np.asarray(tensor, dtype=float)
    scale = max(np.abs(tensor).max(), 1e-300)
    if np.abs(tensor - tensor.T).max() > 1e-9 * scale:
        raise where.error("inertia tensor must be symmetric")
    eig = np.linalg.eigvalsh(tensor)
    if eig.min() < -1e-9 * scale:
        raise where.error(f"inertia tensor must be positive semidefinite "
                          f"(principal moments {', '.join(f'{e:.6g}' for e in eig)})")
    a, b, c = eig
    tol = 1e-9 * scale
    if a + b < c - tol or a + c < b - tol or b + c < a - tol:
        raise where.error(f"principal moments {a:.6g}, {b:.6g}, {c:.6g} violate the "
                          "triangle inequality (no rigid body has them)")
