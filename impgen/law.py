"""Hogan's impedance-control laws as ``casadi.Function``s (docs/conventions.md, "The laws
as computed").

Each law has named inputs (``q``, ``qd``, ``x0``, ``v0``, ``f_int`` as it needs them, then
run-time impedance parameters ``M``, ``B``, ``K``) and three outputs: ``tau`` (n, joint
forces, N·m or N), ``status`` (a :class:`~impgen.contracts.Status` code) and ``hold`` (n, the safe
hold S(q) − D·qd, see :class:`Hold`). The generated C adds the input and output
finiteness checks (statuses 1 and 5) around it and returns the hold in place of tau on
every status but OK and SINGULAR.
"""

from dataclasses import dataclass

import casadi as cs
import numpy as np

from . import dynamics, exact, lu
from .contracts import FUNCTIONS, REGISTRY, Status, Task
from .linalg import cheapest, householder, householder_q, ldl, ldl_solve, tree_sum

__all__ = ["Arg", "Hold", "Law", "build_laws", "hold_damping", "quantities",
           "task_error", "task_x"]

QUAT_TOL = 1e-3
_ALWAYS = {Status.OK, Status.NONFINITE_INPUT, Status.NONFINITE_OUTPUT}  # every function
FLIP_TOL = 1e-3
# Run-time M, B, K: |A_ij - A_ji| <= GAIN_TOL·s and, for B and K, A + GAIN_TOL·s·1 positive
# definite, s = max_i A_ii (which bounds every |A_ij| of a semidefinite A). A matrix built
# in firmware from symmetric factors (R·diag·Rᵀ) is symmetric to rounding, a few 1e-16
# relative in double and a few 1e-7 in float; 1e-5 accepts both with margin and refuses a
# transposed, half-written or garbage matrix. What passes is used as given (B, K in full,
# M factored from its lower triangle): a non-symmetric or indefinite part of 1e-5 relative
# moves the commanded force by 1e-5 relative, far below what any actuator realises.
GAIN_TOL = 1e-5
# Default hold damping rate (1/s): D_jj = HOLD_RATE·I_jj(q_nominal), see hold_damping.
HOLD_RATE = 10.0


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

    Gaussian elimination with partial pivoting (impgen/lu.py): its row choices depend on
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

    @property
    def work(self):
        """Doubles of stack the kernel adds to its law: the arrays lu_J, lu_b, lu_x and
        lu_regular, and the solve's own locals (impgen/lu.py)."""
        return 2 * self.n + self.n * self.n + 2 * self.n + 4


@dataclass(frozen=True)
class _Solve:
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
    """A generated function: its registry name, the CasADi Function and the documented
    arguments."""

    name: str  # C symbol suffix and impgen.contracts.REGISTRY key, e.g. "impedance"
    equation: str
    function: cs.Function
    inputs: tuple
    outputs: tuple
    statuses: tuple
    kernel: object = None  # Kernel or None
    hold: object = None  # Hold (laws) or None (plant functions: zero outputs on a status)

    @property
    def cost(self):
        """Operations per call: CasADi instructions plus the kernel's planned ones."""
        extra = lu.cost(self.kernel.pattern) if self.kernel else 0
        return self.function.n_instructions() + extra

    def evaluate(self, **values):
        """Numeric outputs and status of the generated function, as the C computes them
        (the kernel's solve by numpy; the hold in place of tau on statuses 2, 3 and 6),
        without the C's finiteness checks."""
        args = [np.ravel(np.asarray(values[a.name], dtype=float)) for a in self.inputs]
        n_out = len(self.outputs)
        lu = n_out + 1 + (self.hold is not None)  # index of lu_J
        if self.kernel is None:
            out = self.function(*args)
            out = out if isinstance(out, tuple) else (out,)
        else:
            n = self.kernel.n
            first = self.function(*args, np.zeros(n), 0.0)
            J = np.array(first[lu], dtype=float).reshape(n, n)
            b = np.array(first[lu + 1], dtype=float).ravel()
            regular = hadamard_ratio(J) >= self.kernel.threshold
            x = np.linalg.solve(J, b) if regular else np.zeros(n)
            out = self.function(*args, x, float(regular))
        outs = [np.array(o, dtype=float).ravel() for o in out[:n_out]]
        status = int(np.array(out[n_out], dtype=float).ravel()[0])
        if self.hold is not None and status not in (Status.OK, Status.SINGULAR):
            outs[0] = np.array(out[n_out + 1], dtype=float).ravel()
        return (*outs, status)


def hadamard_ratio(J):
    """|det J| / Π_j ‖J_j‖ (columns), in [0, 1]: 0 exactly when J is singular, unchanged by
    rotations of the task frame; the impedance law's singularity measure for square J."""
    norms = np.prod(np.linalg.norm(J, axis=0))
    return abs(np.linalg.det(J)) / norms if norms > 0 else 0.0


def task_x(model, arm):
    """Task coordinates X = L(q) (m×1, or 7×1 (p, quaternion) for ``pose``)."""
    p, R, task = arm.p_tool, arm.R_tool, model.task
    if task.angular == 0:
        return p[0:task.linear]
    if task.angular == 1:  # the angle about base z
        return cs.vertcat(p[0:task.linear], cs.atan2(R[1, 0], R[0, 0]))
    return cs.vertcat(p, _quaternion(R))


def _quaternion(R):
    """Unit quaternion (w, x, y, z), w ≥ 0, of rotation matrix R (for tests and analysis)."""
    w = 0.5 * cs.sqrt(cs.fmax(0, 1 + R[0, 0] + R[1, 1] + R[2, 2]))
    x = 0.5 * cs.sqrt(cs.fmax(0, 1 + R[0, 0] - R[1, 1] - R[2, 2]))
    y = 0.5 * cs.sqrt(cs.fmax(0, 1 - R[0, 0] + R[1, 1] - R[2, 2]))
    z = 0.5 * cs.sqrt(cs.fmax(0, 1 - R[0, 0] - R[1, 1] + R[2, 2]))
    x = cs.if_else(R[2, 1] - R[1, 2] >= 0, x, -x)
    y = cs.if_else(R[0, 2] - R[2, 0] >= 0, y, -y)
    z = cs.if_else(R[1, 0] - R[0, 1] >= 0, z, -z)
    return cs.vertcat(w, x, y, z)


def _rotation_of(u):
    """Rotation matrix of the unit quaternion u = (w, x, y, z)."""
    w, x, y, z = u[0], u[1], u[2], u[3]
    return cs.vertcat(
        cs.horzcat(1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        cs.horzcat(2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        cs.horzcat(2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)))


def task_error(model, arm, x0):
    """e = X0 ⊖ X (m×1) and a status (0, 2 or 3) for pose inputs (docs/conventions.md)."""
    p, R = arm.p_tool, arm.R_tool
    task = model.task
    if task.angular == 0:
        return x0 - p[0:task.linear], cs.SX(0)
    if task.angular == 1:  # planar angle, wrapped into (−π, π]
        c, s = R[0, 0], R[1, 0]
        c0, s0 = cs.cos(x0[2]), cs.sin(x0[2])
        dphi = cs.atan2(s0 * c - c0 * s, c0 * c + s0 * s)
        return cs.vertcat(x0[0:2] - p[0:2], dphi), cs.SX(0)
    quat = x0[3:7]
    norm = cs.sqrt(cs.sumsqr(quat))
    E = cs.mtimes(_rotation_of(quat / norm), R.T)  # R0·Rᵀ
    vee = cs.vertcat(E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1])
    s2 = cs.sqrt(cs.sumsqr(vee))  # 2·sin(angle)
    c2 = E[0, 0] + E[1, 1] + E[2, 2] - 1  # 2·cos(angle)
    angle = cs.atan2(s2, c2)
    # rotation vector = angle/(2 sin angle)·vee; series near zero angle (exact to 1e-17)
    factor = cs.if_else(s2 > 1e-6, angle / s2, 0.5 + s2 * s2 / 48)
    status = cs.if_else(cs.fabs(norm - 1) > QUAT_TOL, Status.BAD_QUATERNION,
                        cs.if_else(angle > np.pi - FLIP_TOL, Status.ORIENTATION_FLIP, Status.OK))
    return cs.vertcat(x0[0:3] - p, factor * vee), status


def _gain(spec, key, sym):
    """Compile-time matrix as DM, or the run-time m×m symbol (row-major input) as SX."""
    value = getattr(spec.impedance, key)
    if key in spec.impedance.runtime:
        return sym[key]
    return cs.DM(value)


def _joint_units(model):
    def per_joint(i):
        units = [b.kind.units[i] for b in model.bodies]
        return units[0] if len(set(units)) == 1 else ", ".join(units)
    return {"q": per_joint(0), "qd": per_joint(1), "tau": per_joint(3)}


def build_laws(spec, model):
    """The laws ``spec.laws`` asks for, as :class:`Law` objects, in spec order."""
    n, m, task = model.n, model.m, model.task
    units, junits = task.units(), _joint_units(model)
    nx = task.nx
    sym = {
        "q": cs.SX.sym("q", n), "qd": cs.SX.sym("qd", n), "x0": cs.SX.sym("x0", nx),
        "v0": cs.SX.sym("v0", m), "f_int": cs.SX.sym("f_int", m),
    }
    gain_in = {k: cs.SX.sym(k, m * m) for k in spec.impedance.runtime}
    for k, v in gain_in.items():
        sym[k] = cs.reshape(v, m, m).T  # row-major in C
    frame = "base frame"
    xdoc = f"desired {task.coordinates}, {frame}"
    docs = {
        "q": Arg("q", (n,), junits["q"], "joint positions, base to tip"),
        "qd": Arg("qd", (n,), junits["qd"], "joint velocities, base to tip"),
        "x0": Arg("x0", (nx,), units["x"], xdoc),
        "v0": Arg("v0", (m,), units["v"], "desired end-point velocity"
                  + (" (v, omega)" if task is Task.POSE else "") + ", " + frame),
        "f_int": Arg("f_int", (m,), units["f"], "wrench exerted ON the end-point BY the "
                     "environment, at the tool point, " + frame),
        "M": Arg("M", (m, m), units["M"], "desired inertia, row-major, read in full: "
                 "symmetric to 1e-5 relative and positive definite, else BAD_IMPEDANCE"),
        "B": Arg("B", (m, m), units["B"], "desired damping, row-major, read in full: "
                 "symmetric to 1e-5 relative and positive semidefinite, else BAD_IMPEDANCE"),
        "K": Arg("K", (m, m), units["K"], "desired stiffness, row-major, read in full: "
                 "symmetric to 1e-5 relative and positive semidefinite, else BAD_IMPEDANCE"),
        "tau": Arg("tau", (n,), junits["tau"], "actuator forces T_act, base to tip"),
    }
    D = hold_damping(spec, model)
    best = {}
    for frame in _candidate_frames(model):
        arm = dynamics.Arm(model, sym["q"], frame)
        for fn in _laws(spec, model, arm, sym, gain_in, docs, units, D):
            if fn.name not in best or fn.cost < best[fn.name].cost:
                best[fn.name] = fn
    return [best[law] for law in list(spec.laws) + [f.name for f in FUNCTIONS if not f.law]]


def _candidate_frames(model):
    """Frames tried for the Jacobian: the base and every link (n ≤ 6 here: the arm is
    square); the cheapest law wins. Link-relative poses leave structural zeros in J, the
    more so near the chain's middle, which both the law and the LU kernel skip."""
    if model.m < model.n:  # the redundant singularity measure is defined on the base-frame J
        return [-1]
    return [-1] + list(range(model.n))


def hold_damping(spec, model):
    """D (n numbers, N·m·s/rad or N·s/m per joint) of the safe hold S(q) − D·qd.

    The spec's ``hold_damping``, else D_jj = HOLD_RATE·I_jj(q_nom), rounded to three
    significant digits, with q_nom the middle of each joint's limits (0 where the spec
    does not give both): joint j moving alone under the hold then slows as
    exp(−HOLD_RATE·t), a time constant of 0.1 s (docs/spec.md). I(q_nom) is evaluated
    with CasADi's scalar arithmetic (no BLAS) and the rounding keeps the constants the
    same on every machine.
    """
    if spec.hold_damping is not None:
        return tuple(float(d) for d in spec.hold_damping)
    q_nom = [0.5 * (j.limits.lower + j.limits.upper)
             if j.limits.lower is not None and j.limits.upper is not None else 0.0
             for j in spec.joints]
    q = cs.SX.sym("q", model.n)
    inertia = cs.Function("I", [q], [dynamics.crba(dynamics.Arm(model, q))])(q_nom)
    return tuple(float(f"{HOLD_RATE * float(inertia[j, j]):.3g}") for j in range(model.n))


def _gains_ok(sym, keys):
    """SX true when every run-time matrix among ``keys`` passes the checks of GAIN_TOL:
    symmetric, M positive definite, B and K positive semidefinite (None: no run-time one)."""
    ok = None
    for key in keys:
        if key not in sym or key not in "MBK":
            continue
        A = sym[key]
        k = A.shape[0]
        scale = A[0, 0]
        for i in range(1, k):
            scale = cs.fmax(scale, A[i, i])
        tol = GAIN_TOL * scale
        conds = [cs.fabs(A[i, j] - A[j, i]) <= tol for i in range(k) for j in range(i + 1, k)]
        # M: the same factor the law solves with; B, K: shifted by tol (a zero A passes,
        # as 0 + 1e-300 > 0 and its factor is exact zeros)
        shifted = A if key == "M" else A + (tol + 1e-300) * cs.SX.eye(k)
        conds += [d > 0 for d in ldl(shifted)[1]]
        for c in conds:
            ok = c if ok is None else cs.logic_and(ok, c)
    return ok


def _laws(spec, model, arm, sym, gain_in, docs, units, D):
    """Every generated function, with the task Jacobian in ``arm``'s frame; ``D`` the
    hold damping (n numbers)."""
    n = model.n
    Jk = arm.J_frame
    V = arm.from_frame(cs.mtimes(Jk, sym["qd"]))
    e, x_status = task_error(model, arm, sym["x0"])
    S = dynamics.rnea(arm, None, None) if np.any(model.gravity) else cs.SX.zeros(n, 1)
    Kx, Bx = _gain(spec, "K", sym), _gain(spec, "B", sym)
    gc = spec.gravity_compensation
    comp = S if gc else 0
    stiff = cs.mtimes(Jk.T, arm.to_frame(cs.mtimes(Kx, e)))
    damp = cs.mtimes(Jk.T, arm.to_frame(cs.mtimes(Bx, sym["v0"] - V)))
    brake = -cs.mtimes(cs.diag(cs.DM(D)), sym["qd"])  # −D·qd
    # (tau, status, hold, Hold) per law of the registry (impgen.contracts.FUNCTIONS); the C
    # wrapper returns `hold` in place of tau on statuses other than 0 and SINGULAR (4)
    bodies = {
        "stiffness": (stiff + comp, x_status, comp + cs.SX.zeros(n, 1), Hold((), gc)),
        "damping": (damp, cs.SX(0), brake, Hold(D, False)),
        "stiffness_damping": (stiff + damp + comp, x_status, comp + brake, Hold(D, gc)),
    }
    kernel = None
    if "impedance" in spec.laws:
        tau, status, kernel = _impedance(spec, model, arm, sym, e, V)
        bodies["impedance"] = (tau, status, S + brake, Hold(D, True))
    laws = []
    for law in spec.laws:
        tau, status, hold, about = bodies[law]
        names = [k for k in REGISTRY[law].inputs if k not in "MBK" or k in gain_in]
        gains = _gains_ok(sym, [k for k in names if k in gain_in])
        if gains is not None:  # BAD_IMPEDANCE ranks below the x0 statuses, above SINGULAR
            status = cs.if_else(gains, status, Status.BAD_IMPEDANCE)
        if REGISTRY[law].orientation:
            status = cs.if_else(x_status != 0, x_status, status)
        ins = [gain_in[k] if k in gain_in else sym[k] for k in names]
        laws.append(_function(spec, law, ins, [docs[k] for k in names], [tau], [docs["tau"]],
                              status, kernel if law == "impedance" else None, (hold, about)))
    return laws + _plant_functions(spec, model, arm, sym, docs, units, V)


def _function(spec, law, ins, in_docs, outs, out_docs, status, kernel=None, hold=None):
    """A :class:`Law` for registry entry ``law``: inputs ``ins`` (documented by ``in_docs``),
    outputs ``outs``, ``status``, then the hold (``hold`` = (SX, Hold), for a law) and the
    kernel's J and b."""
    names = [a.name for a in in_docs]
    extra_in, extra_out, kern = [], [], None
    if kernel is not None:  # a _Solve: the C kernel between the two halves of the law
        extra_in, extra_out = [kernel.x, kernel.regular], [kernel.J, kernel.b]
        names = list(names) + list(Kernel.INPUTS)
        kern = Kernel(kernel.J.shape[0], kernel.threshold, _pattern(kernel.J))
    held = [hold[0]] if hold else []
    fn = cs.Function(f"{spec.name}_{law}", list(ins) + extra_in,
                     [cs.densify(o) for o in list(outs) + [status] + held + extra_out],
                     names, [a.name for a in out_docs] + ["status"]
                     + (["hold"] if hold else []) + (list(Kernel.OUTPUTS) if kern else []),
                     {"cse": True})
    return Law(law, REGISTRY[law].equation, fn, tuple(in_docs), tuple(out_docs),
               tuple(int(c) for c in _statuses(law, spec)), kern, hold[1] if hold else None)


def _pattern(J):
    """Structure of the SX matrix J: None where an entry varies, else its constant value."""
    return tuple(tuple(float(cs.evalf(J[i, j])) if J[i, j].is_constant() else None
                       for j in range(J.shape[1])) for i in range(J.shape[0]))


def _plant_functions(spec, model, arm, sym, docs, units, V):
    """``mobility`` (Appendix II), ``forward_dynamics`` (eq. 14) and ``endpoint``."""
    n, m = model.n, model.m
    q, qd = sym["q"], sym["qd"]
    # base frame: W and the effective masses are base-frame quantities
    W, _ = dynamics.mobility(arm, in_frame=False)  # J·Y·Jᵀ, Y = I⁻¹
    diag = [W[i, i] for i in range(m)]
    eff = cs.vertcat(*[cs.if_else(d > 0, 1 / d, 0) for d in diag])
    ok = diag[0] > 0
    for d in diag[1:]:
        ok = cs.logic_and(ok, d > 0)
    W_doc = Arg("W", (m, m), f"1/({units['M']})", "end-point mobility J.I^-1.J' (inverse "
                "inertia), symmetric, row-major, " + "base frame")
    eff_doc = Arg("effective_mass", (m,), units["M"], "mass felt along each task axis at "
                  "rest, 1/W_ii; 0 marks an axis the arm cannot move along")
    mobility = _function(spec, "mobility", [q], [docs["q"]], [W.T, eff], [W_doc, eff_doc],
                         cs.if_else(ok, Status.OK, Status.SINGULAR))
    tau, f = cs.SX.sym("tau", n), sym["f_int"]
    h = dynamics.rnea(arm, qd, None) + dynamics.friction(model, qd)
    qdd = ldl_solve(ldl(dynamics.crba(arm)), tau + cs.mtimes(arm.J_frame.T, arm.to_frame(f)) - h)
    qdd_doc = Arg("qdd", (n,), docs["q"].unit.replace("rad", "rad/s^2").replace("m", "m/s^2")
                  if docs["q"].unit in ("rad", "m") else "rad/s^2 or m/s^2 per joint",
                  "joint accelerations of the plant I.qdd + C + V + S = tau + J'.f_int")
    tau_doc = Arg("tau", (n,), docs["tau"].unit, "actuator forces applied, base to tip")
    fd = _function(spec, "forward_dynamics", [q, qd, tau, f],
                   [docs["q"], docs["qd"], tau_doc, docs["f_int"]], [qdd], [qdd_doc],
                   cs.SX(Status.OK))
    x_doc = Arg("x", docs["x0"].shape, docs["x0"].unit,
                docs["x0"].doc.replace("desired ", "").replace("(w, x, y, z)", "(w, x, y, z), w >= 0"))
    v_doc = Arg("v", (m,), docs["v0"].unit, docs["v0"].doc.replace("desired ", ""))
    endpoint = _function(spec, "endpoint", [q, qd], [docs["q"], docs["qd"]],
                         [task_x(model, arm), V], [x_doc, v_doc], cs.SX(Status.OK))
    return [mobility, fd, endpoint]


def _statuses(name, spec):
    """The codes generated function ``name`` can return, from its registry entry."""
    f, codes = REGISTRY[name], set(_ALWAYS)
    if f.orientation and spec.task is Task.POSE:
        codes |= {Status.BAD_QUATERNION, Status.ORIENTATION_FLIP}
    if f.singular:
        codes.add(Status.SINGULAR)
    if set(f.gains) & set(spec.impedance.runtime):
        codes.add(Status.BAD_IMPEDANCE)
    return sorted(codes)


def _impedance(spec, model, arm, sym, e, V):
    """Eq. (15) torque and status (0 or 4), the task Jacobian in ``arm``'s frame."""
    n, m = model.n, model.m
    q, qd = sym["q"], sym["qd"]
    J = arm.J_frame
    G = dynamics.task_rows(model.task, arm.tool_acceleration(qd, in_frame=True))
    spring_damper = cs.mtimes(_gain(spec, "K", sym), e) \
        + cs.mtimes(_gain(spec, "B", sym), sym["v0"] - V)
    force = spring_damper + sym["f_int"]
    if "M" in spec.impedance.runtime:  # checked by _gains_ok (BAD_IMPEDANCE)
        a_star = ldl_solve(ldl(sym["M"]), force)
    else:
        a_star = cs.mtimes(cs.DM(exact.inv(spec.impedance.M)), force)
    rhs = arm.to_frame(a_star) - G  # J·qdd* = a* − G, in the Jacobian's frame
    fric = dynamics.friction(model, qd)
    kernel = None
    if m == n:
        # J·qdd* = rhs is solved in C with partial pivoting (see Kernel), which also
        # decides `regular` from the Hadamard ratio of J
        qdd, regular = cs.SX.sym(Kernel.INPUTS[0], n), cs.SX.sym(Kernel.INPUTS[1])
        kernel = _Solve(qdd, regular, J, rhs, spec.singular_threshold)
        regular = regular > 0.5
    else:
        # singularity measure: min|R_ii|/max|R_ii| of the unpivoted QR of Jᵀ
        qr = householder(J.T)
        diag = [cs.fabs(d) for d in qr[1]]
        big = diag[0]
        for d in diag[1:]:
            big = cs.fmax(big, d)
        limit = spec.singular_threshold * big
        regular = diag[0] >= limit
        for d in diag[1:]:
            regular = cs.logic_and(regular, d >= limit)
    # Where J is singular the same Newton–Euler pass runs with zero commanded acceleration
    # and the eq. (4)+(7) wrench in place of -f_int: tau = C + V + S + Jᵀ(K e + B(V0 − V)).
    wrench = cs.if_else(regular, sym["f_int"], -spring_damper)
    if m == n:
        tau = dynamics.rnea(arm, qd, qdd, wrench=wrench) + fric
    else:
        if spec.null_space is not None:
            ns = spec.null_space
            tau0 = cs.mtimes(cs.DM(ns.K), cs.DM(ns.q_rest) - q) - cs.mtimes(cs.DM(ns.B), qd)
        else:
            tau0 = None
        h = dynamics.rnea(arm, qd, None, wrench=wrench)
        zero = cs.SX.zeros(n, 1)
        candidates = []
        # The two mobility forms run on the rows of P·J = Q₁ᵀ (P = R⁻ᵀ, Jᵀ = Q₁·R the QR
        # above), so that W does not square J's conditioning (see _mobility_basis):
        # Jᵀ·(J·Y·Jᵀ)⁻¹·r = (P·J)ᵀ·W⁻¹·(P·r), W = P·J·Y·(P·J)ᵀ. The CRBA form has P·J already (for L⁻¹·(P·J)ᵀ); the
        # articulated-body form has not, and takes Jᵀ·(Pᵀ·λ), fewer operations.
        P = _mobility_basis(qr[2])
        PJ, Prhs = cs.mtimes(P, J), _forward_substitution(qr[2], rhs)
        crba, aba = dynamics.mobility_forms(arm, tau0, rows=P)
        for (W, w0), back in ((crba, lambda lam: cs.mtimes(PJ.T, lam)),
                              (aba, lambda lam: cs.mtimes(J.T, cs.mtimes(P.T, lam)))):
            lam = ldl_solve(ldl(W), Prhs if w0 is None else Prhs - w0)
            task = back(lam) + (0 if tau0 is None else tau0)
            candidates.append(cs.if_else(regular, task, zero) + h + fric)
        qdd = _null_space_qdd(arm, qr, rhs, tau0)
        candidates.append(dynamics.rnea(arm, qd, cs.if_else(regular, qdd, zero), wrench=wrench)
                          + fric)
        # the same torque three ways (they share different parts of the law)
        tau = cheapest(candidates)
    return tau, cs.if_else(regular, Status.OK, Status.SINGULAR), kernel


def _forward_substitution(R, b):
    """y (m×1 SX) with Rᵀ·y = b, for R (m×m upper triangular, a list of rows), b (m×1)."""
    y = []
    for i in range(len(R)):
        y.append((b[i] - tree_sum([R[s][i] * y[s] for s in range(i)] or [0])) / R[i][i])
    return cs.vertcat(*y)


def _mobility_basis(R):
    """P = R⁻ᵀ (m×m SX, lower triangular, structural zeros above the diagonal) for the
    R of the QR Jᵀ = Q₁·R: the rows of P·J = Q₁ᵀ are an orthonormal basis of J's.

    Why: W = J·Y·Jᵀ (Y = I⁻¹) has a condition number up to κ(J)²·κ(I), and solving with
    it loses that many rounding units; the law accepts a measure down to its threshold
    (1e-4 by default, κ(J) near 1e4), where the torque of the CRBA and articulated-body
    forms was off by up to 7e-7 of |tau|∞ against a 40-digit reference (the null-space
    form, on the QR, by 1e-11). Jᵀ·W⁻¹·r equals Q₁·(Q₁ᵀ·Y·Q₁)⁻¹·R⁻ᵀ·r exactly, with
    κ(Q₁ᵀ·Y·Q₁) ≤ κ(I) and R⁻ᵀ·r a triangular solve: κ(J) enters once, as in the
    null-space form, and all three forms are within 2e-11 there
    (tests/test_accuracy.py). It costs P, P·r and P·J or Pᵀ·λ: where a W form is the
    cheapest, 0.3–2.1 % more instructions for the law on position chains and 1.1–6.6 %
    on pose chains of up to 24 joints (docs/benchmarks.md); always taking the null-space
    form instead would have cost up to 5.3× (24 joints).
    """
    m = len(R)
    P = cs.SX(m, m)
    for i in range(m):
        inv = 1 / R[i][i]
        P[i, i] = inv
        for j in range(i):
            P[i, j] = -tree_sum([R[s][i] * P[s, j] for s in range(j, i)]) * inv
    return P


def _null_space_qdd(arm, qr, rhs, tau0):
    """The redundant law's joint acceleration by the null-space method, from the QR of Jᵀ.

    qdd* = Y·(Jᵀ·λ + tau0) with J·qdd* = rhs is the minimiser of ½·qddᵀ·I·qdd − tau0ᵀ·qdd
    on J·qdd = rhs. With Jᵀ = Q·R, the least-norm solution x = Q·[R⁻ᵀ·rhs; 0] and the
    null-space basis N = Q·[0; 1] (n×r, r = n − m), qdd* = x + N·z where
    (Nᵀ·I·N)·z = Nᵀ·(tau0 − I·x); I·x is never formed: Nᵀ·I·x = (I·N)ᵀ·x, and each
    column of I·N is one Newton–Euler pass at zero velocity. O(n·r) passes, so this is the
    cheap form when the redundancy r is small (a 7-joint arm on a pose task: one pass).
    """
    n = arm.model.n
    reflectors, _, R = qr
    m = len(R)
    y = _forward_substitution(R, rhs)  # Rᵀ·y = rhs
    x = householder_q(reflectors, [y[i] for i in range(m)] + [0] * (n - m))
    N = [householder_q(reflectors, [0] * (m + k) + [1] + [0] * (n - m - k - 1))
         for k in range(n - m)]
    IN = [dynamics.rnea(arm, None, cs.vertcat(*col), gravity=False) for col in N]
    r = len(N)
    G = cs.SX(r, r)
    for a in range(r):
        for b in range(a, r):
            G[a, b] = G[b, a] = tree_sum(N[a][t] * IN[b][t] for t in range(n))
    b = [tree_sum(IN[k][t] * x[t] for t in range(n)) for k in range(r)]
    if tau0 is not None:
        b = [tree_sum(N[k][t] * tau0[t] for t in range(n)) - b[k] for k in range(r)]
    else:
        b = [-bk for bk in b]
    z = ldl_solve(ldl(G), cs.vertcat(*b))
    return cs.vertcat(*[x[t] + tree_sum(N[k][t] * z[k] for k in range(r)) for t in range(n)])


def quantities(model):
    """CasADi Functions of the model's quantities, for tests and analysis.

    ``fk(q) -> (p, R)`` tool frame in the base; ``x(q)`` task coordinates; ``J(q)``;
    ``G(q, qd)`` = J̇·qd; ``I(q)``; ``C(q, qd)`` Coriolis/centrifugal torques; ``S(q)``
    gravity torques; ``V(qd)`` friction; ``qdd(q, qd, tau, f_int)`` forward dynamics
    (eq. 14).
    """
    n = model.n
    q, qd = cs.SX.sym("q", n), cs.SX.sym("qd", n)
    tau, f = cs.SX.sym("tau", n), cs.SX.sym("f_int", model.m)
    arm = dynamics.Arm(model, q)
    Imat = dynamics.crba(arm)
    C = dynamics.rnea(arm, qd, None, gravity=False)
    S = dynamics.rnea(arm, None, None)
    V = dynamics.friction(model, qd)
    G = dynamics.task_rows(model.task, arm.tool_acceleration(qd))
    rhs = tau + cs.mtimes(arm.J.T, f) - C - V - S
    qdd = ldl_solve(ldl(Imat), rhs)
    opts = {"cse": True}
    return {
        "fk": cs.Function("fk", [q], [arm.p_tool, arm.R_tool], ["q"], ["p", "R"], opts),
        "x": cs.Function("x", [q], [task_x(model, arm)], ["q"], ["x"], opts),
        "J": cs.Function("J", [q], [arm.J], ["q"], ["J"], opts),
        "G": cs.Function("G", [q, qd], [G], ["q", "qd"], ["G"], opts),
        "I": cs.Function("I", [q], [Imat], ["q"], ["I"], opts),
        "C": cs.Function("C", [q, qd], [C], ["q", "qd"], ["C"], opts),
        "S": cs.Function("S", [q], [S], ["q"], ["S"], opts),
        "V": cs.Function("V", [qd], [V], ["qd"], ["V"], opts),
        "qdd": cs.Function("qdd", [q, qd, tau, f], [qdd], ["q", "qd", "tau", "f_int"],
                           ["qdd"], opts),
    }
