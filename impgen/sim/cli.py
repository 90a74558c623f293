"""``impgen simulate``: the command line of :func:`impgen.sim.simulate`."""

import sys
import time

from ..commands import parse_command
from ..paths import OutputFile
from .plot import plot
from .result import write_csv
from .run import BUDGET, PLANTS, simulate
from .scenario import SCENARIOS

__all__ = ["add_cli"]


class _Progress:
    """A percentage line on stderr, shown only once a run has taken more than a second."""

    def __init__(self, stream=sys.stderr):
        self.stream, self.start, self.shown = stream, time.monotonic(), -1

    def __call__(self, fraction):
        pct = int(100 * fraction)
        if time.monotonic() - self.start < 1.0 or pct == self.shown:
            return
        if self.stream.isatty():
            self.stream.write(f"\rsimulate: {pct:3d}%")
            if pct >= 100:
                self.stream.write("\n")
        elif pct % 10 == 0:
            self.stream.write(f"simulate: {pct}%\n")
        self.stream.flush()
        self.shown = pct


def _floats(text):
    return [float(v) for v in text.split(",")]


def _gain_arg(text):
    """``NAME=VALUE`` of --gain: (name, a number or a list of numbers)."""
    import argparse

    key, _, value = text.partition("=")
    try:
        if key not in ("M", "B", "K") or not value:
            raise ValueError
        vals = _floats(value)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"invalid gain {text!r}: expected NAME=VALUE with NAME one of M, B, K and VALUE "
            "a number, a diagonal (comma-separated) or a full matrix (row-major)") from None
    return key, vals[0] if len(vals) == 1 else vals


def _log(text):
    print(text, file=sys.stderr, flush=True)


def add_cli(subparsers):
    """Register ``impgen simulate``."""
    p = subparsers.add_parser(
        "simulate", help="closed-loop simulation of the arm under its generated controller",
        description="Simulate the arm (eq. 14) under the generated C law and compare "
                    "its end-point with the target model (eq. 11). See docs/simulate.md.")
    p.add_argument("spec")
    p.add_argument("--law", help="law to run (default: impedance if generated)")
    p.add_argument("--scenario", default="step", choices=SCENARIOS)
    p.add_argument("--duration", type=float, default=2.0, help="s (default 2)")
    p.add_argument("--rate", type=float, default=1000.0,
                   help="controller rate in Hz, zero-order hold; 0 = every RK4 stage")
    p.add_argument("--step", type=float, help="plant step in s (default: automatic)")
    p.add_argument("--q-init", type=_floats, help="starting joint positions, comma-separated")
    p.add_argument("--gain", type=_gain_arg, action="append", default=[],
                   help="run-time gain, e.g. K=400 or B=20,20 (diagonal)")
    p.add_argument("--command", dest="commands", type=parse_command, action="append", default=[],
                   metavar="NAME=VALUE", help="value of one of the spec's commands {c}, "
                   "e.g. f_max=10 (the others at their defaults)")
    p.add_argument("--plant", default="impgen", choices=PLANTS)
    p.add_argument("--budget", type=float, default=BUDGET,
                   help=f"s of computing allowed; a longer run is refused (default {BUDGET:g})")
    p.add_argument("--plot", type=OutputFile, help="write a PNG figure")
    p.add_argument("--csv", type=OutputFile, help="write the samples as CSV")
    p.set_defaults(func=_cli)


def _cli(args):
    result = simulate(args.spec, law=args.law, scenario=args.scenario, duration=args.duration,
                      rate=args.rate, q_init=args.q_init, step=args.step,
                      gains=dict(args.gain), commands=dict(args.commands), plant=args.plant,
                      progress=_Progress(),
                      budget=args.budget, log=_log)
    print(result.summary())
    if args.csv:
        print(f"wrote {write_csv(result, args.csv)}")
    if args.plot:
        print(f"wrote {plot(result, args.plot)}")
    return 0
