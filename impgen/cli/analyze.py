"""``impgen analyze``: the single-configuration analysis (``--q``, with the local stiffness
of a nonlinear K at ``--x0`` and ``--command``), the redundancy sweep
(``--redundancy``) and the stiffness feasibility sweep (``--feasibility``), as text, JSON
(``--json``) and plots (``--plot``). docs/analysis.md describes the output.
"""

import json
import math

import numpy as np

from ..contracts import JointKind
from ..errors import ImpgenError
from ..arm.geometry import wrap
from ..paths import OutputFile
from ..analysis.actuators import feasibility
from ..spec import matrix, sampling
from ..spec.commands import parse_command
from ..analysis.evaluate import Evaluator, analyze, planar_geometry
from ..analysis.local import has_nonlinear_stiffness, local_stiffness
from ..analysis.plot_analysis import plot_analysis, plot_feasibility, plot_redundancy
from ..analysis.redundancy import redundancy_sweep
from ..analysis.report import format_analysis, format_feasibility, format_redundancy, jsonable

__all__ = ["add_cli", "run"]


def _floats(text, what):
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ImpgenError(f"{what}: expected comma-separated numbers, got {text!r}") from None


def add_cli(subparsers):
    """Register ``impgen analyze``."""
    p = subparsers.add_parser(
        "analyze", help="end-point mobility, apparent mass and stiffness; redundancy and "
                        "stiffness-feasibility sweeps",
        description="At one configuration (--q): the end-point mobility W = J I^-1 J^T, "
                    "apparent masses, ellipsoid of gyration, end-point stiffness, "
                    "manipulability. --redundancy: the self-motion of a 3-joint planar arm "
                    "at a fixed end-point. --feasibility: where a 2-joint planar arm makes "
                    "an end-point stiffness from mono- and biarticular actuator stiffnesses. "
                    "A list may start negative: --q -0.5,1 (or --q=-0.5,1).")
    p.add_argument("spec")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--redundancy", action="store_true",
                      help="sweep the self-motion at the end-point --x (3-joint planar arm)")
    mode.add_argument("--feasibility", action="store_true",
                      help="stiffness feasibility over a joint grid (2-joint planar arm)")
    p.add_argument("--q", metavar="Q1,Q2,...", help="joint positions, spec order (rad or m)")
    p.add_argument("--deg", action="store_true",
                   help="--q (revolute joints) and --range in degrees")
    p.add_argument("--json", action="store_true", help="print JSON only")
    p.add_argument("--plot", metavar="FILE.png", type=OutputFile, help="write a plot")
    p.add_argument("--joint-stiffness", metavar="K",
                   help="joint stiffness K_o (positive semidefinite): a number, a diagonal "
                        "a,b,... or n*n values a,b,c,d (row-major)")
    p.add_argument("--x0", metavar="X1,X2,...",
                   help="desired end-point X0 as the law takes it (pose: x,y,z,qw,qx,qy,qz) "
                        "for the local stiffness of a nonlinear K at e = X0 - L(q) "
                        "(default X0 = L(q), e = 0)")
    p.add_argument("--command", dest="commands", type=parse_command, action="append",
                   default=[], metavar="NAME=VALUE",
                   help="a command {c} for the local stiffness (others at their defaults)")
    p.add_argument("--x", metavar="X1,X2", help="fixed end-point for --redundancy (m)")
    p.add_argument("--phi-step", type=float, default=None, metavar="DEG",
                   help="step of the distal link angle for --redundancy, deg (default 1)")
    p.add_argument("--phi", metavar="DEG,...",
                   help="distal link angles (deg) drawn by --redundancy --plot, on the elbow + "
                        "branch where reachable, else elbow -")
    p.add_argument("--kx", metavar="K", default="1",
                   help="end-point stiffness for --feasibility, as --joint-stiffness (N/m; "
                        "default 1: isotropic)")
    p.add_argument("--grid", type=int, default=91, help="grid points per joint (default 91)")
    p.add_argument("--range", metavar="LO1,HI1;LO2,HI2",
                   help="joint ranges of the --feasibility grid (default: limits, else ±180°)")
    p.set_defaults(func=run)
    return p


def _limits(spec):
    return [(j.limits.lower, j.limits.upper) for j in spec.joints]


def _grid_ranges(args, spec):
    if args.range:
        rows = [_floats(r, "--range") for r in args.range.split(";") if r.strip()]
        if len(rows) != 2 or any(len(r) != 2 or r[0] >= r[1] for r in rows):
            raise ImpgenError(f"--range: expected 'LO1,HI1;LO2,HI2' with LO < HI, got "
                              f"{args.range!r}")
        return [np.radians(r) if args.deg else np.array(r) for r in rows]
    return list(zip(*sampling.joint_ranges(spec)))


def _branch_of(sweep, phi):
    """+1 if the elbow + branch reaches the distal angle ``phi``, else −1."""
    plus = sweep["branches"][0]
    return 1 if len(plus["phi"]) and np.abs(wrap(plus["phi"] - phi)).min() < 1e-6 else -1


def _emit(args, data, text, indent=2):
    if args.json:
        print(json.dumps(jsonable(data), indent=indent, allow_nan=False))
    else:
        print(text)


def _configuration(args, spec, model, ev):
    """``--q``: the analysis at one configuration."""
    if not args.q:
        raise ImpgenError("give the configuration --q Q1,Q2,... (or --redundancy, "
                          "--feasibility)")
    q = np.array(_floats(args.q, "--q"))
    if len(q) != model.n:
        raise ImpgenError(f"--q: {model.name} has {model.n} joints, got {len(q)} values")
    if args.deg:
        q = np.array([math.radians(v) if b.kind is JointKind.REVOLUTE else v
                      for v, b in zip(q, model.bodies)])
    K_o = (matrix.parse(args.joint_stiffness, model.n, matrix.SEMIDEFINITE,
                        "--joint-stiffness") if args.joint_stiffness else None)
    result = analyze(model, q, K_o, ev)
    if has_nonlinear_stiffness(spec):
        x0 = _floats(args.x0, "--x0") if args.x0 else None
        result["local_stiffness"] = local_stiffness(spec, model, q, x0, dict(args.commands))
    elif args.x0 or args.commands:
        raise ImpgenError(f"--x0 and --command are for a K given by expressions; "
                          f"{spec.name}'s K is a matrix")
    _emit(args, result, format_analysis(model, q, result))
    if args.plot:
        plot_analysis(model, q, result, args.plot, ev)


def _redundancy(args, spec, model, ev):
    """``--redundancy``: the self-motion at the end-point ``--x``."""
    if not args.x:
        raise ImpgenError("--redundancy needs the end-point --x X1,X2")
    x = _floats(args.x, "--x")
    if len(x) != 2:
        raise ImpgenError(f"--x: expected 2 numbers, got {args.x!r}")
    step = math.radians(1.0 if args.phi_step is None else args.phi_step)
    if step <= 0:
        raise ImpgenError("--phi-step must be positive")
    phi = np.arange(-np.pi, np.pi - 1e-12, step)
    sweep = redundancy_sweep(model, x, phi, _limits(spec), ev)
    _emit(args, sweep, format_redundancy(model, sweep), indent=None)
    if args.plot:
        shown = None
        if args.phi:
            shown = [(math.radians(v), _branch_of(sweep, math.radians(v)))
                     for v in _floats(args.phi, "--phi")]
        plot_redundancy(model, sweep, args.plot, ev, shown)


def _feasibility(args, spec, model, ev):
    """``--feasibility``: the stiffness feasibility over a joint grid."""
    if args.grid < 2:
        raise ImpgenError("--grid needs at least 2 points per joint")
    planar_geometry(model, ev, 2)
    Kx = matrix.parse(args.kx, 2, matrix.SEMIDEFINITE, "--kx")
    (a1, b1), (a2, b2) = _grid_ranges(args, spec)
    res = feasibility(model, Kx, np.linspace(a1, b1, args.grid),
                      np.linspace(a2, b2, args.grid), ev=ev)
    data = {k: v for k, v in res.items() if k != "x"}
    _emit(args, data, format_feasibility(model, res), indent=None)
    if args.plot:
        plot_feasibility(model, res, args.plot, ev)


def run(args):
    """Handler of ``impgen analyze``; returns the exit status."""
    from ..pipeline import checked_model

    spec, model = checked_model(args.spec)
    ev = Evaluator(model)
    if (args.redundancy or args.feasibility) and (args.q or args.joint_stiffness or args.x0
                                                   or args.commands):
        raise ImpgenError("--q, --joint-stiffness, --x0 and --command are for the "
                          "single-configuration analysis, not the sweeps")
    mode = (_redundancy if args.redundancy else _feasibility if args.feasibility
            else _configuration)
    mode(args, spec, model, ev)
    if args.plot and not args.json:
        print(f"plot: {args.plot}")
    return 0
