"""``make bench-tank``: the energy tank of the stateful step over 10^4 randomized switching
runs (tests/test_step_tank.py runs 200 of them in ``make test``).

planar2 with a command k scaling its spring (a potential affine in k, the tank's closed
form, and one in k², its bisection), lightly damped, the target model integrated exactly
between ticks with the parameters the C step applied; half the runs switch the requests at
random, half pump (k raised at each displacement peak, lowered at each zero crossing). Per
variant: the worst relative excess of H + T over its start, the range T kept, the share of
ticks the tank limited; and the same pump without a tank. Writes build/bench/tank.md and
prints it (a few minutes on one core).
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

import test_step_tank as tank  # noqa: E402
from steps import Stepped  # noqa: E402

OUT = ROOT / "build" / "bench" / "tank"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10_000, help="runs in all (default 10^4)")
    parser.add_argument("--ticks", type=int, default=tank.TICKS, help="ticks per run")
    args = parser.parse_args(argv)
    OUT.mkdir(parents=True, exist_ok=True)
    rows = ["| spring | runs | ticks | worst excess of H + T (relative) | T seen (J) | "
            "tank-limited ticks | time (s) |", "| --- | --- | --- | --- | --- | --- | --- |"]
    overall = -np.inf
    for spring, (_, stiffness) in tank.SPRINGS.items():
        arm = Stepped(tank._spec(OUT, f"tank_{spring}", spring), OUT / spring)
        low, high = arm.spec.stages.energy_tank.low, arm.spec.stages.energy_tank.high
        rng, worst, limited, start = np.random.default_rng(2026), -np.inf, 0, time.time()
        runs = args.runs // len(tank.SPRINGS)
        for i in range(runs):
            w, n = tank.run(arm, rng, args.ticks, stiffness, pump=i % 2 == 1)
            worst, limited = max(worst, w), limited + n
        rows.append(f"| {spring} | {runs} | {args.ticks} | {worst:.2e} | within [{low:g}, "
                    f"{high:g}] | {limited / (runs * args.ticks):.1%} | "
                    f"{time.time() - start:.0f} |")
        overall = max(overall, worst)
    none = Stepped(tank._spec(OUT, "tank_none", "affine", tank=None), OUT / "none")
    grown, _ = tank.run(none, np.random.default_rng(9), 2000, tank.SPRINGS["affine"][1],
                        pump=True, size=1e-3)
    text = "\n".join(["# The energy tank over randomized switching runs", "", *rows, "",
                      f"Without the tank, the same pump from |e| <= 1 mm: H grew to "
                      f"{grown + 1:.3g} times its start.", ""])
    (OUT / "tank.md").write_text(text)
    print(text)
    return 0 if overall <= tank.EXCESS else 1


if __name__ == "__main__":
    sys.exit(main())
