"""What a build has compiled in, stated once for the header comment and the manifest:
gravity (base frame, m/s²), the tool frame (in the last joint's link frame), joint friction,
the joints locked off the chain, the end-point impedance M, B, K, on a redundant arm the
posture impedance, and the joint-limit potential. Numbers
are written with the shortest digits that read back to the same double (``repr``), so
the text is the same on every machine."""

import numpy as np

from ..law.limits import DELTA, sides
from ..spec.description import Nonlinear

__all__ = ["compiled_in", "compiled_in_lines", "CALLING_RULES"]

# The calling rules every function follows; the header states them once.
CALLING_RULES = (
    "Arrays: inputs are only read. No output may overlap an input or another output (a "
    "function writes its outputs before it has finished reading its inputs, which it "
    "checks last). Stack: each function's intermediates are local variables of at most "
    "the bytes given as 'Stack' below (work_bytes in the manifest), which the compiler "
    "keeps in registers or on the stack; impgen's tests hold gcc -O2's frame "
    "(-fstack-usage) to 1.5 times that plus 256 bytes. Nothing is allocated on the heap.")


def _num(x):
    return repr(float(x))


def _matrix_json(a):
    return [[float(v) for v in row] for row in np.asarray(a, dtype=float)]


def _matrix_text(a, units):
    """``diag(...)`` for a diagonal matrix, else its rows; ``units`` per row, comma-joined."""
    a = np.asarray(a, dtype=float)
    if not np.count_nonzero(a - np.diag(np.diag(a))):
        return f"diag({', '.join(map(_num, np.diag(a)))}) ({units})"
    rows = "; ".join(", ".join(map(_num, row)) for row in a)
    return f"[{rows}] (row-major; rows in {units})"


def _gain(spec, key):
    """(JSON value, text) of compiled-in gain ``key`` (M, B or K)."""
    value = getattr(spec.impedance, key)
    if key in spec.impedance.runtime:
        return "runtime", "a run-time input (the laws' argument " + key + ")"
    if value is None:
        return None, "none (no law that reads it is generated)"
    if isinstance(value, Nonlinear):
        exprs = [e.text for e in value.exprs]
        return ({"kind": value.kind, "expressions": exprs},
                f"nonlinear, {value.kind} " + "; ".join(exprs) + " (see the laws below)")
    return _matrix_json(value), _matrix_text(value, spec.task.units()[key])


def _friction_text(joints):
    """Joint friction, one clause per joint, or one for all when every joint has the same."""
    def clause(j):
        u, f = j.type.units, j.friction
        return (f"viscous {_num(f.viscous)} {u[4]}, coulomb {_num(f.coulomb)} {u[3]}, "
                f"eps {_num(f.eps)} {u[1]}")
    if not any(j.friction.viscous or j.friction.coulomb for j in joints):
        return "Joint friction: none (every viscous and Coulomb coefficient is 0)."
    head = "Joint friction V(qd) = viscous.qd + coulomb.tanh(qd/eps): "
    clauses = {clause(j) for j in joints}
    if len(clauses) == 1:
        return head + "every joint " + clauses.pop() + "."
    return head + "; ".join(f"{j.name} {clause(j)}" for j in joints) + "."


def compiled_in(spec, model):
    """The manifest's account of the compiled-in constants (JSON-ready)."""
    out = {
        "gravity": [float(g) for g in spec.gravity],
        "tool": {"link_of": model.bodies[-1].name,
                 "xyz": [float(v) for v in model.tool[:3, 3]],
                 "rotation": _matrix_json(model.tool[:3, :3])},
        "friction": [{"joint": j.name, "viscous": j.friction.viscous,
                      "coulomb": j.friction.coulomb, "eps": j.friction.eps}
                     for j in spec.joints],
        "impedance": {key: _gain(spec, key)[0] for key in "MBK"},
    }
    if spec.locked:
        out["locked_joints"] = [{"joint": name, "position": float(value),
                                 **({"follows": leader} if leader else {})}
                                for name, value, leader in spec.locked]
    if spec.null_space is not None:
        ns = spec.null_space
        out["null_space"] = {"K": _matrix_json(ns.K), "B": _matrix_json(ns.B),
                             "q_rest": [float(v) for v in ns.q_rest]}
    if spec.joint_limit_potential is not None:
        lp = spec.joint_limit_potential
        out["joint_limit_potential"] = {
            "null_space_only": lp.null_space_only, "barrier_to": 1.0 - DELTA,
            "joints": [{"joint": j.name, "lower": lo, "upper": hi, "margin": margin,
                        "gain": gain, "torque_at_limit": side.at_limit,
                        "stiffness_past_limit": side.stiffness}
                       for j, lo, hi, margin, gain, side in zip(
                           spec.joints, lp.lower, lp.upper, lp.margin, lp.gain, sides(lp))]}
    return out


def _potential_text(spec):
    """The header's sentence on the joint-limit potential."""
    lp = spec.joint_limit_potential
    units = [j.type.units for j in spec.joints]
    limits = ", ".join(f"{j.name} [{_num(lo)}, {_num(hi)}] {u[0]}"
                       for j, u, lo, hi in zip(spec.joints, units, lp.lower, lp.upper))
    each = [f"margin {_num(margin)} {u[0]}, gain {_num(gain)} {u[3]}/{u[0]} "
            f"({_num(side.at_limit)} {u[3]} at the limit, {_num(side.stiffness)} "
            f"{u[3]}/{u[0]} beyond)"
            for u, margin, gain, side in zip(units, lp.margin, lp.gain, sides(lp))]
    per_joint = (each[0] + " for every joint" if len(set(each)) == 1 else
                 "; ".join(f"{j.name} {e}" for j, e in zip(spec.joints, each)))
    return ("Joint-limit potential (joint_limit_potential): U = sum_i U_i, with d the depth "
            "of q_i into the margin next to either limit and s = d/margin, U_i = "
            f"gain.margin^2/6 . s^3/(1 - s)^2 up to s = {_num(1.0 - DELTA)}, continued beyond "
            "by its Taylor polynomial of degree 2, and 0 outside the margins (C2 "
            "everywhere). Its torque -dU_i/dq_i pushes joint i away from the limit: "
            "|dU_i/dq_i| = gain.margin/6 . s^2.(3 - s)/(1 - s)^3, which reaches "
            "the torque below at the limit and grows linearly beyond. "
            + ("It acts in the null space of J only (null_space_only, see the laws). "
               if lp.null_space_only else "")
            + f"Limits: {limits}; {per_joint}.")


def compiled_in_lines(spec, model):
    """The header's sentences on the compiled-in constants (plain text, to be wrapped)."""
    last = model.bodies[-1].name
    R, p = model.tool[:3, :3], model.tool[:3, 3]
    lines = [
        "Gravity (base frame): (" + ", ".join(map(_num, spec.gravity)) + ") m/s^2.",
        f"Tool frame, in the moving frame of joint {last} (for a URDF, its child link's "
        "frame): origin ("
        + ", ".join(map(_num, p)) + ") m, rotation rows ["
        + "; ".join(", ".join(map(_num, row)) for row in R) + "].",
    ]
    lines.append(_friction_text(spec.joints))
    if spec.locked:
        lines.append("Locked joints off the chain, their links merged into the arm as rigid "
                     "bodies (the spec's lock; rad for a revolute joint, m for a prismatic "
                     "one): " + ", ".join(
                         f"{name} at {_num(value)}" + (f" (follows {leader})" if leader else "")
                         for name, value, leader in spec.locked) + ".")
    lines.append("End-point impedance: " + "; ".join(
        f"{key} = {_gain(spec, key)[1]}" for key in "MBK") + ".")
    if spec.null_space is not None:
        ns = spec.null_space
        kinds = [j.type.units for j in spec.joints]
        lines.append("Posture impedance (null space): K = "
                     + _matrix_text(ns.K, ", ".join(f"{u[3]}/{u[0]}" for u in kinds))
                     + "; B = " + _matrix_text(ns.B, ", ".join(u[4] for u in kinds))
                     + "; q_rest = ("
                     + ", ".join(map(_num, ns.q_rest)) + ").")
    if spec.joint_limit_potential is not None:
        lines.append(_potential_text(spec))
    if spec.stages is not None:
        from .stepdoc import stages_text

        lines.append(stages_text(spec, model))
    return lines
