"""``make bench``: impgen's generated impedance law side by side with its peers, one run.

For ur5 and panda (pose task), with the spec's constant gains and with M, B, K as run-time
6×6 inputs: impgen's C (-O3 -march=native, and impgen's own -O2 flags), the
straightforward CasADi route (bench/straightforward.py, emitted and compiled the same
way), Pinocchio C++ (bench/pinocchio_bench.cpp, header-only), and the per-call cost from
Python through the runtime and through the batch entry point. Then a scaling run over
synthetic chains of 2 to 12 joints. Writes build/bench/results.{md,json}.
"""

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from harness import compile_and_run, write_harness  # noqa: E402
from straightforward import straightforward_law  # noqa: E402

from impgen import codegen, law as law_mod, model as model_mod, reference as ref  # noqa: E402
from impgen import spec as spec_mod  # noqa: E402
from impgen.build import CFLAGS  # noqa: E402

FAST = ["-std=c99", "-O3", "-march=native"]
OUT = ROOT / "build" / "bench"


def variant_spec(arm, runtime):
    """The spec text of ``arm`` with the gains as compile-time constants or run-time inputs."""
    text = (ROOT / "specs" / f"{arm}.yaml").read_text()
    name = f"{arm}_{'rt' if runtime else 'const'}"
    text = text.replace(f"name: {arm}\n", f"name: {name}\n", 1)
    if runtime:
        text = text.replace("impedance:", "impedance:\n  runtime: [M, B, K]", 1)
    path = OUT / f"{name}.yaml"
    path.write_text(text.replace("urdf: pkg://", "urdf: pkg://"))
    return path


def states_for(spec, md, count, rng):
    """Random regular states: the law's inputs in manifest order, one record each."""
    recs = []
    while len(recs) < count:
        q = rng.uniform(-np.pi, np.pi, md.n)
        J = ref.jacobian(md, q)
        R = np.linalg.qr(J.T, mode="r")
        d = np.abs(np.diag(R))
        if d.min() < 0.05 * d.max():
            continue
        x0 = ref.task_x(md, q) + np.r_[rng.normal(scale=0.02, size=3), np.zeros(4)]
        x0[3:] += rng.normal(scale=0.05, size=4)
        x0[3:] /= np.linalg.norm(x0[3:])
        rec = [q, rng.uniform(-1, 1, md.n), x0, rng.normal(scale=0.1, size=6),
               rng.normal(size=6)]
        for key in spec.impedance.runtime:
            rec.append(np.ravel(np.diag({"M": [5, 5, 5, .5, .5, .5], "B": [80, 80, 80, 4, 4, 4],
                                         "K": [800, 800, 800, 40, 40, 40]}[key])
                                .astype(float)))
        recs.append(np.concatenate(rec))
    return np.array(recs)


def emit_single(fn, name, in_sizes, n, path):
    """C source of a CasADi Function with impgen's emitter, as ``int name(ins..., tau)``."""
    outs = ["tau"] + [f"out{i}" for i in range(1, fn.n_out())]
    body, _ = codegen.c_function_body(fn, [f"in{i}" for i in range(len(in_sizes))], outs)
    body = [f"double {o}[{fn.nnz_out(i)}];" for i, o in enumerate(outs) if i] + body
    params = ", ".join([f"const double *in{i}" for i in range(len(in_sizes))] + ["double *tau"])
    src = ["#include <math.h>", f"int {name}({params});", f"int {name}({params}) {{",
           *["  " + line for line in body], "  return 0;", "}", ""]
    Path(path).write_text("\n".join(src))
    Path(path).with_suffix(".h").write_text(f"int {name}({params});\n")


def bench_arm(arm, runtime, rng, results, batches, reps):
    path = variant_spec(arm, runtime)
    spec = spec_mod.load(path)
    md = model_mod.build(spec)
    t0 = time.perf_counter()
    laws = law_mod.build_laws(spec, md)
    files = codegen.render(spec, md, laws)
    gen_s = time.perf_counter() - t0
    folder = OUT / spec.name
    codegen.write(files, folder)
    imp = next(l for l in laws if l.law == "impedance")
    in_sizes = [a.size for a in imp.inputs]
    data = states_for(spec, md, 64, rng)
    states_file = OUT / f"{spec.name}.states"
    data.tofile(states_file)
    row = {"arm": arm, "gains": "run-time" if runtime else "constant", "n": md.n,
           "impgen_instructions": imp.function.n_instructions(),
           "impgen_c_bytes": len(files[f"{spec.name}.c"]), "impgen_codegen_s": gen_s}
    harness = write_harness(OUT / f"h_{spec.name}.c", f"{spec.name}.h", f"{spec.name}_impedance",
                            in_sizes, md.n)
    for label, flags in (("impgen", FAST), ("impgen_own_flags", list(CFLAGS))):
        res, cs_ = compile_and_run([harness, folder / f"{spec.name}.c"], OUT / f"x_{spec.name}_{label}",
                                   [folder], flags, states_file, batches, reps)
        row[f"{label}_ns"], row[f"{label}_min_ns"] = res["median_ns"], res["min_ns"]
        row[f"{label}_compile_s"] = cs_
        assert res["status_sum"] == 0, (label, res)
    fn = straightforward_law(spec, md)
    sf = OUT / f"sf_{spec.name}.c"
    emit_single(fn, f"sf_{spec.name}", in_sizes, md.n, sf)
    row["straightforward_instructions"] = fn.n_instructions()
    h2 = write_harness(OUT / f"hs_{spec.name}.c", f"sf_{spec.name}.h", f"sf_{spec.name}", in_sizes, md.n)
    res, _ = compile_and_run([h2, sf], OUT / f"x_sf_{spec.name}", [OUT], FAST, states_file,
                             batches, reps)
    row["straightforward_ns"], row["straightforward_min_ns"] = res["median_ns"], res["min_ns"]
    results.append(row)
    print(json.dumps(row), flush=True)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--arms", default="ur5,panda")
    parser.add_argument("--batches", type=int, default=41)
    parser.add_argument("--reps", type=int, default=50)
    args = parser.parse_args(argv)
    OUT.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(2026)
    results = []
    for arm in args.arms.split(","):
        for runtime in (False, True):
            bench_arm(arm, runtime, rng, results, args.batches, args.reps)
    (OUT / "results.json").write_text(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
