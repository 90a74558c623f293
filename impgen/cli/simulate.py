"""``impgen simulate``: the command line of :func:`impgen.sim.simulate`."""

from .. import progress
from ..spec import matrix
from ..spec.commands import parse_command
from ..errors import ImpgenError
from ..paths import OutputFile
from ..sim.plot_run import plot
from ..sim.result import write_csv
from ..sim.run import BUDGET, PLANTS, simulate
from ..sim.scenario import ANGLE, OFFSET, PUSH_START, PUSH_WIDTH, SCENARIOS, WALL

# scenario flags: (option, make_scenario keyword, scenarios it applies to, help)
_SCENARIO_FLAGS = (
    ("--offset", "offset", ("step", "trajectory", "pump"), "DX,DY[,DZ]",
     "m, displacement of X0 in the base frame (default "
     + ",".join(f"{v:g}" for v in OFFSET) + "; planar tasks use DX,DY)"),
    ("--angle", "angle", ("step", "trajectory", "pump", "pump_wall"), "RAD",
     f"rad, rotation of X0 for orientation tasks (default {ANGLE:g})"),
    ("--push", "push", ("push",), "F1,...",
     "N then N*m, peak wrench on the end-point in task rows (default: docs/simulate.md)"),
    ("--push-start", "push_start", ("push",), "S",
     f"s, when the push begins (default {PUSH_START:g})"),
    ("--push-width", "push_width", ("push",), "S",
     f"s > 0, how long it lasts (default {PUSH_WIDTH:g})"),
    ("--push-shape", "push_shape", ("push",), "SHAPE",
     "smooth (a sin^2 pulse, the default) or rect (constant over its width)"),
    ("--wall-gap", "wall_gap", ("wall", "pump_wall"), "M",
     f"m >= 0, distance of the wall from the start (default {WALL['gap']:g})"),
    ("--wall-depth", "wall_depth", ("wall", "pump_wall"), "M",
     f"m, how far beyond the wall surface X0 goes (default {WALL['depth']:g})"),
    ("--wall-stiffness", "k_wall", ("wall", "pump_wall"), "N/M",
     f"N/m > 0, stiffness of the wall (default {WALL['k']:g})"),
    ("--wall-damping", "b_wall", ("wall", "pump_wall"), "NS/M",
     f"N*s/m >= 0, damping of the wall (default {WALL['b']:g})"),
    ("--pump-low", "pump_low", ("pump", "pump_wall"), "VALUE",
     "the pumped command's value while the spring stores energy (default its min)"),
    ("--pump-high", "pump_high", ("pump", "pump_wall"), "VALUE",
     "its value while the spring gives energy back (default its max)"),
)

__all__ = ["add_cli"]


def _floats(text):
    return [float(v) for v in text.split(",")]


_floats.__name__ = "comma-separated numbers"  # argparse: "invalid ... value: 'x'"
_X0_KEYS = ("offset", "angle", "wall_depth")  # they shape X0, which a trajectory gives


def _gain_arg(text):
    """``NAME=VALUE`` of --gain: (name, a number or a list of numbers), VALUE spelled as
    every matrix of the command line (:func:`impgen.spec.matrix.numbers`)."""
    import argparse

    key, _, value = text.partition("=")
    try:
        if key not in ("M", "B", "K") or not value:
            raise ImpgenError(text)
        return key, matrix.numbers(value, f"--gain {key}")
    except ImpgenError:
        raise argparse.ArgumentTypeError(
            f"invalid gain {text!r}: expected NAME=VALUE with NAME one of M, B, K and VALUE "
            "a number, a diagonal a,b,... or a full matrix a,b,c,d (row-major)") from None


def add_cli(subparsers):
    """Register ``impgen simulate``."""
    p = subparsers.add_parser(
        "simulate", help="closed-loop simulation of the arm under its generated controller",
        description="Simulate the arm (eq. 14) under the generated C law and compare "
                    "its end-point with the target model (eq. 11). See docs/simulate.md.")
    p.add_argument("spec")
    p.add_argument("--law", help="law to run, or step: the stateful step (default: step "
                   "where the spec has stages, else impedance if generated)")
    p.add_argument("--scenario", choices=SCENARIOS,
                   help="default step, or free with --trajectory (see docs/simulate.md)")
    p.add_argument("--trajectory", metavar="FILE.csv",
                   help="X0(t), optionally V0(t), f_ext(t) and the commands c(t), as CSV "
                        "columns named in docs/simulate.md; replaces the scenario's X0 and V0")
    p.add_argument("--duration", type=float,
                   help="s (default: the trajectory's last time, else 2)")
    p.add_argument("--rate", type=float, default=1000.0,
                   help="controller rate in Hz, zero-order hold; 0 = every RK4 stage")
    p.add_argument("--step", type=float, help="plant step in s (default: automatic)")
    p.add_argument("--q-init", type=_floats, help="starting joint positions, comma-separated")
    p.add_argument("--gain", type=_gain_arg, action="append", default=[],
                   help="run-time gain: K=400, B=20,30 (diagonal) or K=400,0,0,300 "
                        "(m*m values, row-major)")
    p.add_argument("--command", dest="commands", type=parse_command, action="append", default=[],
                   metavar="NAME=VALUE", help="value of one of the spec's commands {c}, "
                   "e.g. f_max=10 (the others at their defaults)")
    for flag, key, _, metavar, text in _SCENARIO_FLAGS:
        p.add_argument(flag, dest=key, metavar=metavar, help=text,
                       type=_floats if "," in metavar else str if metavar == "SHAPE" else float)
    p.add_argument("--plant", default="impgen", choices=PLANTS)
    p.add_argument("--budget", type=float, default=BUDGET,
                   help=f"s of computing allowed; a longer run is refused (default {BUDGET:g})")
    p.add_argument("--plot", type=OutputFile, help="write a PNG figure")
    p.add_argument("--csv", type=OutputFile, help="write the samples as CSV")
    p.set_defaults(func=_cli)


def _scenario_options(args):
    """The scenario flags given, as make_scenario keywords; an ImpgenError for one that
    the scenario does not use (it would be silently ignored)."""
    scenario = args.scenario or ("free" if args.trajectory else "step")
    options = {}
    for flag, key, scenarios, _, _ in _SCENARIO_FLAGS:
        value = getattr(args, key)
        if value is None:
            continue
        if scenario not in scenarios or (args.trajectory and key in _X0_KEYS):
            where = (" with --trajectory (it gives X0)" if args.trajectory and key in _X0_KEYS
                     else f" (scenario {scenario})")
            names = (", ".join(scenarios[:-1]) + " and " if len(scenarios) > 1 else "")
            raise ImpgenError(f"{flag} applies to the {names}{scenarios[-1]} scenario"
                              f"{'s' if len(scenarios) > 1 else ''} only, not here{where}")
        options[key] = value
    return options


def _cli(args):
    result = simulate(args.spec, law=args.law, scenario=args.scenario, duration=args.duration,
                      rate=args.rate, q_init=args.q_init, step=args.step,
                      gains=dict(args.gain), commands=dict(args.commands), plant=args.plant,
                      budget=args.budget, log=progress.note,
                      trajectory=args.trajectory, **_scenario_options(args))
    print(result.summary())
    if args.csv:
        print(f"wrote {write_csv(result, args.csv)}")
    if args.plot:
        print(f"wrote {plot(result, args.plot)}")
    return 0
