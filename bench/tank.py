"""``make bench-tank``: the energy tank of the stateful step over 10^4 randomized switching
runs (tests/law/test_step_tank.py runs 200 of them in ``make test``).

planar2 with a command k scaling its spring (a potential affine in k, the tank's closed
form, and one in k², its bisection), lightly damped, the target model integrated exactly
between ticks with the parameters the C step applied; half the runs switch the requests at
random, half pump (k raised at each displacement peak, lowered at each zero crossing). Per
variant: the worst relative excess of H + T over its start, the range T kept, the share of
ticks the tank limited; and the same pump without a tank.

Then the closed loop (``impgen simulate``'s pump scenarios, tests/support/pumps.py's lightly damped
planar2 and ur5_nonlinear): per spec, scenario (free, against the wall), plant (impgen's,
MuJoCo's where installed) and commands (pumped, or constant from the start: at the pump's
high value, and at the default), with and without the tank: the largest excess of the
arm's budget and the zero-order hold's predicted injection (an upper bound of it), the target
model's, the tank's range; with the tank, the pump's largest excess must stay within the
constant run's at the high value. Writes
build/bench/tank/tank.md and prints it (2 to 10 minutes on an idle core for the runs,
126 s on the last machine measured, then about a minute for the closed loop); exits 1 if
a target model's excess is above 1e-9 or a pump's above its constant run's.
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
for _p in (ROOT, ROOT / "tests"):
    if str(_p) not in sys.path:
        sys.path.insert(0, str(_p))

from support import pumps  # noqa: E402
from support import tanks  # noqa: E402
from support.steps import Stepped  # noqa: E402

OUT = ROOT / "build" / "bench" / "tank"


# The closed-loop runs: (spec, scenario, tank, pump (low, high), ("held", value): the
# command constant at value from the start (its default), or None: its range, options);
# the UR5's from a smaller step (its torque-rate limit follows), the gentle pumps from
# smaller ones (a full one diverges)
P2, U5 = dict(duration=1.0), dict(duration=1.0, offset=(0.01, -0.01, 0.01), angle=0.05)
P2_HIGH, U5_HIGH = pumps.RANGES["planar2"][1], pumps.RANGES["ur5"][1]
CLOSED = [("planar2", "pump", True, None, P2), ("planar2", "pump", True, ("held", P2_HIGH), P2),
          ("planar2", "pump", True, ("held", 1.0), P2),
          ("planar2", "pump_wall", True, None, P2),
          ("planar2", "pump_wall", True, ("held", P2_HIGH), P2),
          ("planar2", "pump_wall", True, ("held", 1.0), P2),
          ("planar2", "pump", False, None, P2),
          ("planar2", "pump", False, (0.8, 1.25), dict(P2, offset=(0.01, -0.008))),
          ("ur5", "pump", True, None, U5), ("ur5", "pump", True, ("held", U5_HIGH), U5),
          ("ur5", "pump", True, ("held", 1.0), U5), ("ur5", "pump", False, None, U5)]


def _row(name, scenario, plant, tank_on, pump, options):
    """One row of the closed-loop table, the target's relative excess (None if the run
    diverged) and the arm's budget (None likewise)."""
    from impgen.errors import ImpgenError
    from impgen.sim import simulate

    default = None
    if pump is not None and pump[0] == "held":
        default = pump[1]
        pump = (default, default)
    path = pumps.write(OUT, name, tank_on, default)
    low, high = pump or (None, None)
    what = "pumped" if pump is None else (f"constant at {low:g}" if low == high
                                          else f"pumped {low:g} to {high:g}")
    head = f"| {name} | {scenario} | {plant} | {'yes' if tank_on else 'no'} | {what} | "
    begin = time.time()
    try:
        r = simulate(path, scenario=scenario, plant=plant, pump_low=low, pump_high=high,
                     out_dir=OUT / path.stem, **options)
    except ImpgenError as exc:
        return (head + f"{str(exc).split(' (')[0]} | | | | {time.time() - begin:.0f} |",
                None, None)
    b, tb = r.budget, r.target_budget
    T = (f"{np.nanmin(r.arm.tank):.3g} to {np.nanmax(r.arm.tank):.3g}" if tank_on
         else "no tank")
    return (head + f"{b.excess.max():.2e}, {b.relative:.2e} | {b.hold.max():.2e} | "
            f"{tb.relative:.2e} | {T} | {time.time() - begin:.0f} |"), tb.relative, b


def closed_loop():
    """The closed-loop table's rows (markdown), the worst relative excess of a target
    model with its tank, and the pumped runs (with the tank) whose largest excess is above
    that of the same run constant at the high value (a list of text)."""
    try:
        import mujoco  # noqa: F401
        plants = ("impgen", "mujoco")
    except ImportError:
        plants = ("impgen",)
    rows = ["| spec | scenario | plant | tank | commands | arm: largest excess (J, relative) | "
            "the hold's injection (J) | target model: largest excess (relative) | T seen (J) | "
            "time (s) |", "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    worst, budgets = -np.inf, {}
    for name, scenario, tank_on, pump, options in CLOSED:
        for plant in plants if tank_on else plants[:1]:
            row, target, b = _row(name, scenario, plant, tank_on, pump, options)
            rows.append(row)
            if tank_on:
                worst = max(worst, np.inf if target is None else target)
                budgets[name, scenario, plant, pump] = b
    above = []
    for (name, scenario, plant, pump), b in budgets.items():
        held = budgets.get((name, scenario, plant, ("held", pumps.RANGES[name][1])))
        if pump is None and (b is None or held is None or np.max(b.excess) > np.max(
                held.excess) + tanks.EXCESS * b.start):
            above.append(f"{name} {scenario} {plant}")
    return rows, worst, above


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10_000, help="runs in all (default 10^4)")
    parser.add_argument("--ticks", type=int, default=tanks.TICKS, help="ticks per run")
    parser.add_argument("--no-closed-loop", action="store_true",
                        help="the target model's runs only")
    args = parser.parse_args(argv)
    OUT.mkdir(parents=True, exist_ok=True)
    rows = ["| spring | runs | ticks | worst excess of H + T (relative) | T seen (J) | "
            "tank-limited ticks | time (s) |", "| --- | --- | --- | --- | --- | --- | --- |"]
    overall = -np.inf
    for spring, (_, stiffness) in tanks.SPRINGS.items():
        arm = Stepped(tanks.tank_spec(OUT, f"tank_{spring}", spring), OUT / spring)
        low, high = arm.spec.stages.energy_tank.low, arm.spec.stages.energy_tank.high
        rng, worst, limited, start = np.random.default_rng(2026), -np.inf, 0, time.time()
        runs = args.runs // len(tanks.SPRINGS)
        for i in range(runs):
            w, n = tanks.run(arm, rng, args.ticks, stiffness, pump=i % 2 == 1)
            worst, limited = max(worst, w), limited + n
        rows.append(f"| {spring} | {runs} | {args.ticks} | {worst:.2e} | within [{low:g}, "
                    f"{high:g}] | {limited / (runs * args.ticks):.1%} | "
                    f"{time.time() - start:.0f} |")
        overall = max(overall, worst)
    none = Stepped(tanks.tank_spec(OUT, "tank_none", "affine", tank=None), OUT / "none")
    grown, _ = tanks.run(none, np.random.default_rng(9), 2000, tanks.SPRINGS["affine"][1],
                        pump=True, size=1e-3)
    lines = ["# The energy tank over randomized switching runs", "", *rows, "",
             f"Without the tank, the same pump from |e| <= 1 mm: H grew to "
             f"{grown + 1:.3g} times its start.", ""]
    if not args.no_closed_loop:
        closed, target_worst, above = closed_loop()
        overall = max(overall, target_worst)
        lines += ["## The closed loop: the pump scenarios of impgen simulate", "", *closed, "",
                  "The pump's largest excess against the same run constant at the high value: "
                  + (f"above it in {', '.join(above)}" if above else "within it in every run"),
                  ""]
    text = "\n".join(lines)
    (OUT / "tank.md").write_text(text)
    print(text)
    return 0 if overall <= tanks.EXCESS and not above else 1


if __name__ == "__main__":
    sys.exit(main())
