"""``make mathf-exhaustive``: the error in ulp of the single-precision math functions
(impgen/codegen/templates/mathf.c) over all 2^32 float inputs each (and a 65536 x 65536
net of bit patterns, 2^32 pairs, for atan2) against the C library in double. Not part of
``make test`` (about half an hour of CPU; tests/firmware/test_mathf.py runs a sweep of every
4099th float). Prints a table and writes build/mathf/exhaustive.md."""

import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from support.mathf_measure import build, measure  # noqa: E402

RUNS = ("sincos", "tan", "atan", "atan2", "tanh", "exp", "log")


def main():
    folder = ROOT / "build" / "mathf"
    folder.mkdir(parents=True, exist_ok=True)
    exe = build(folder)
    start = time.time()
    with ThreadPoolExecutor(max_workers=2) as pool:
        parts = list(pool.map(lambda name: measure(exe, 1, 65536, name), RUNS))
    results = {k: v for part in parts for k, v in part.items()}
    lines = ["| function | inputs | max error (ulp) | at | wrong specials |",
             "| --- | ---: | ---: | --- | ---: |"]
    for name, r in results.items():
        at = f"{r.at[0]:.9g}" + (f", {r.at[1]:.9g}" if name == "atan2" else "")
        lines.append(f"| {name} | {r.count} | {r.worst:.3f} | {at} | {r.bad} |")
    text = "\n".join(lines) + f"\n\n{time.time() - start:.0f} s\n"
    (folder / "exhaustive.md").write_text(text, encoding="utf-8")
    print(text)
    return 0 if all(r.bad == 0 for r in results.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
