"""The analysis results as text tables and as JSON-ready values.

Text for people (``impgen analyze`` without ``--json``); :func:`jsonable` for
``json.dumps(allow_nan=False)``, where an infinite value becomes ``null``.
"""

import math

import numpy as np

__all__ = ["jsonable", "number", "vector", "axis_names", "mass_units", "format_analysis",
           "format_redundancy", "format_feasibility"]

_ROW_NAMES = ("x", "y", "z", "rx", "ry", "rz")  # rows of a six-row (v, ω), base frame


def jsonable(value):
    """Lists, floats and None for json.dumps(allow_nan=False); non-finite floats → None."""
    if isinstance(value, dict):
        return {k: jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


def number(v):
    """``v`` to 6 significant digits, ``inf`` if not finite."""
    return "inf" if not math.isfinite(v) else f"{v:.6g}"


def vector(v):
    """``v`` as ``[ a, b]`` to 4 decimals (no minus zero)."""
    return "[" + ", ".join(f"{x + 0.0: .4f}" for x in np.round(v, 4)) + "]"


def _matrix_lines(A, indent="    "):
    """Rows of A as aligned ``[ a  b ]`` lines, 6 significant digits."""
    A = np.atleast_2d(A)
    cells = [[f"{v:.6g}" for v in row] for row in A]
    width = max(len(c) for row in cells for c in row)
    return [indent + "[ " + "  ".join(c.rjust(width) for c in row) + " ]" for row in cells]


def axis_names(task):
    """Names of the :class:`~impgen.contracts.Task` coordinates: its rows of (x, y, z, rx,
    ry, rz), the rotation about base z being ``phi`` on a planar arm."""
    return tuple("phi" if task.planar and r == 5 else _ROW_NAMES[r] for r in task.rows)


def mass_units(task):
    """Unit of the apparent mass along each task coordinate (kg, or kg*m^2 about an angular
    one), from :meth:`Task.units` (one unit there means every row has it)."""
    units = task.units()["M"].split(", ")
    return units * task.m if len(units) == 1 else units


def format_analysis(model, q, result):
    """The single-configuration analysis as a readable table (a string)."""
    task, axes = model.task, axis_names(model.task)
    units = mass_units(task)
    names = ", ".join(b.name for b in model.bodies)
    qs = ", ".join(f"{v:.6g}" for v in q)
    out = [f"{model.name} at q = ({qs}) [{names}], rad/m; task {task} "
           f"({', '.join(axes)}), base frame",
           "mobility W = J I^-1 J^T (end-point acceleration per unit force at rest):"]
    out += _matrix_lines(result["mobility"])
    out.append("effective mass along each task axis, 1/W_ii:")
    out += [f"    {a:>3}  {number(v)} {u}"
            for a, v, u in zip(axes, result["effective_mass"], units)]
    if task.angular:
        out.append("  (W mixes linear and angular axes: its eigenvalues depend on the units)")
    out.append("principal masses (1/eigenvalues of W), unit directions, gyration semi-axes "
               "sqrt(mass) (momentum in N*s at kinetic energy 1/2 J):")
    for mass, d, gy in zip(result["principal_masses"], result["principal_directions"],
                           result["gyration_axes"]):
        out.append(f"    {number(mass):>12}  along {vector(d)}  semi-axis {number(gy)}")
    st = result["stiffness"]
    if st is None:
        out.append("end-point stiffness: none (give --joint-stiffness)")
    else:
        out.append(f"end-point stiffness from joint stiffness K_o ({st['form']}):")
        if st["K"] is not None:
            out += _matrix_lines(st["K"])
        out.append("  principal stiffnesses along unit directions:")
        for k, d in zip(st["principal_stiffnesses"], st["principal_directions"]):
            out.append(f"    {number(k):>12}  along {vector(d)}")
    if "local_stiffness" in result:
        out += _local_lines(result["local_stiffness"])
    out.append(f"manipulability sqrt(det(J J^T)): {number(result['manipulability'])}")
    out.append(f"condition number of J: {number(result['condition_number'])}")
    return "\n".join(out)


_LOCAL = {"potential": "Hessian of P", "force": "Jacobian of F_K", "matrix": "K(c)"}


def _local_lines(local):
    """The local stiffness of a nonlinear K (:func:`~impgen.analysis.local.local_stiffness`)."""
    cmds = ", ".join(f"{k} = {v:g}" for k, v in local["commands"].items()) or "no commands"
    at = "e = 0" if not np.any(local["e"]) else f"e = {vector(local['e'])}"
    out = [f"local stiffness dF_K/de ({_LOCAL[local['form']]}) at {at}, {cmds}:"]
    out += _matrix_lines(local["K"])
    if np.any(local["e"]):
        out.append(f"  F_K(e) = {vector(local['F_K'])}")
    if not local["symmetric"]:
        out.append("  (not symmetric: F_K is not a potential's gradient here; principal "
                   "values of its symmetric part)")
    out.append("  principal stiffnesses along unit directions:")
    for k, d in zip(local["principal_stiffnesses"], local["principal_directions"]):
        out.append(f"    {number(k):>12}  along {vector(d)}")
    return out


def _sign(branch):
    return "+" if branch["elbow"] > 0 else "-"


def format_redundancy(model, sweep, every_deg=15.0):
    """The redundancy sweep as a table every ``every_deg`` degrees of φ, and its summary."""
    out = [f"{model.name}: self-motion with the end-point at x = {vector(sweep['x'])} m; "
           f"phi = absolute angle of the distal link (deg)",
           f"radial: unit {vector(sweep['radial'])} toward the shoulder at "
           f"{vector(sweep['shoulder'])} m; tangent: {vector(sweep['tangential'])}; masses in kg"]
    head = (f"{'elbow':>5} {'phi':>7} {'q1':>8} {'q2':>8} {'q3':>8} {'radial':>9} "
            f"{'tangent':>9} {'m_x':>9} {'m_y':>9} {'M_max':>9} {'M_min':>9}")
    out.append(head)
    for b in sweep["branches"]:
        for k, ph in enumerate(b["phi"]):
            deg = round(math.degrees(ph), 9) + 0.0
            if abs(deg / every_deg - round(deg / every_deg)) > 1e-6:
                continue
            q = np.round(np.degrees(b["q"][k]), 2) + 0.0
            masses = (b["radial_mass"][k], b["tangential_mass"][k], *b["effective_mass"][k][:2],
                      *b["principal_masses"][k][:2])
            out.append(f"{_sign(b):>5} {deg:7.1f} {q[0]:8.2f} {q[1]:8.2f} {q[2]:8.2f} "
                       + " ".join(f"{number(v):>9}" for v in masses))
    for b in sweep["branches"]:
        if len(b["phi"]):
            r = b["radial_mass"]
            i, j = int(np.argmin(r)), int(np.argmax(r))
            out.append(f"elbow {_sign(b)}: radial mass from {number(r[i])} kg "
                       f"(phi {math.degrees(b['phi'][i]):.1f}) to {number(r[j])} kg "
                       f"(phi {math.degrees(b['phi'][j]):.1f}), {len(r)} reachable phi")
        else:
            out.append(f"elbow {_sign(b)}: unreachable")
    nr = sweep["ninety_degree_ratio"]
    if nr["ratio"] is not None:
        a, b = (math.degrees(v) for v in nr["phi"])
        out.append(f"largest change of the radial mass over 90 deg of hand rotation: "
                   f"x{nr['ratio']:.3f} (phi {a:.1f} -> {b:.1f}, elbow {_sign(nr)})")
    return "\n".join(out)


def _ranges_text(ranges):
    return ", ".join(f"[{math.degrees(a):.2f}, {math.degrees(b):.2f}]" for a, b in ranges)


def format_feasibility(model, res):
    """The feasibility sweep's summary as text."""
    K = res["K"]
    wb, wo = res["with_biarticular"], res["without_biarticular"]
    n1, n2 = len(res["q1"]), len(res["q2"])
    out = [f"{model.name}: end-point stiffness K_x (N/m) produced without feedback by "
           f"actuator stiffnesses Ks, Ke, Kt >= 0",
           *_matrix_lines(K),
           f"grid: q1 {math.degrees(res['q1'][0]):.1f}..{math.degrees(res['q1'][-1]):.1f} deg "
           f"x q2 {math.degrees(res['q2'][0]):.1f}..{math.degrees(res['q2'][-1]):.1f} deg, "
           f"{n1} x {n2} points",
           f"with the biarticular term Kt: feasible at {wb['feasible'].sum()} of {n1 * n2} grid "
           f"points ({100 * wb['fraction']:.1f} %)"]
    if wb["elbow_ranges"] is not None:
        out.append(f"  q2 ranges (deg): {_ranges_text(wb['elbow_ranges']) or 'none'}")
    out.append(f"without it (Kt = 0; needs K_o12 = 0, a curve): {len(wo['points'])} points on "
               f"the {n1} q1 rows")
    if wo["elbow_angles"] is not None:
        angles = ", ".join(f"{math.degrees(v):.2f}" for v in wo["elbow_angles"])
        out.append(f"  q2 (deg): {angles or 'none'}")
    return "\n".join(out)
