"""``make bench``: impgen's generated impedance law side by side with its peers, one run.

For ur5 and panda (pose task), with the spec's constant gains and with M, B, K as run-time
6×6 inputs, on the same random states:
- impgen's C, compiled ``-O3 -march=native`` and with impgen's own flags (-O2);
- the straightforward CasADi route (bench/straightforward.py: I(q), bias and
  ``casadi.solve`` composed as eq. (15) reads), C from CasADi's own code generator,
  compiled ``-O3 -march=native``;
- Pinocchio C++ (bench/pinocchio_bench.cpp, header-only, ``-O3 -march=native``; one binary
  for all arms, built once and cached in build/bench/pinocchio/), whose torques are checked
  against impgen's on every state before it is timed;
- adam's CasADi route (bench/adam_peer.py: adam-robotics' mass matrix, bias force, Jacobian
  and J̇ composed as eq. (15)), C from CasADi's code generator, ``-O3 -march=native``; its
  torque difference from impgen's is reported (as is the straightforward route's);
- the cost per call from Python through impgen's runtime, and per state through the
  batch entry point.
Timings are medians over rounds that alternate the programs (the machine is shared and
noisy), each round the median over batches of calls. Then a scaling run over synthetic
serial chains of 2 to 12 joints, timed (``--scaling-only``, make bench-scaling: and counted
up to 24 joints, with the growth fits, into build/bench/scaling.{md,json}). Writes
build/bench/results.{md,json}, rewritten after every row measured, so an interrupted run
leaves what it measured.
"""

import argparse
import json
import shutil
import statistics
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import casadi as cs
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))
sys.path.insert(0, str(ROOT / "tests"))

from support.specs import spec_text  # noqa: E402
from harness import write_harness  # noqa: E402
from straightforward import straightforward_law  # noqa: E402

from impgen import codegen, law as law_mod, load, progress  # noqa: E402
from impgen.arm import model as model_mod
from impgen.verify import reference as ref
from impgen.spec import read as spec_mod  # noqa: E402
from impgen.runtime.compiler import CFLAGS  # noqa: E402

FAST = ["-std=c99", "-O3", "-march=native"]
OUT = ROOT / "build" / "bench"


def variant_spec(arm, runtime):
    """The spec of ``arm`` with the gains as compile-time constants or run-time inputs."""
    text = spec_text(arm)  # its urdf: made absolute, for the copy in build/bench
    name = f"{arm}_{'rt' if runtime else 'const'}"
    text = text.replace(f"name: {arm}\n", f"name: {name}\n", 1)
    if runtime:
        text = text.replace("impedance:", "impedance:\n  runtime: [M, B, K]", 1)
    path = OUT / f"{name}.yaml"
    path.write_text(text)
    return path


def states_for(spec, md, count, rng):
    """Random regular states: the law's inputs in manifest order, one record each."""
    recs = []
    gains = {k: np.ravel(getattr(spec_mod.load(ROOT / "specs" / f"{spec.name.rsplit('_', 1)[0]}.yaml")
                                 .impedance, k)) for k in "MBK"}
    while len(recs) < count:
        q = rng.uniform(-np.pi, np.pi, md.n)
        J = ref.jacobian(md, q)
        sv = np.linalg.svd(J, compute_uv=False)
        if sv[-1] < 0.02 * sv[0]:
            continue
        x0 = ref.task_x(md, q) + np.r_[rng.normal(scale=0.02, size=3), np.zeros(4)]
        x0[3:] += rng.normal(scale=0.05, size=4)
        x0[3:] /= np.linalg.norm(x0[3:])
        rec = [q, rng.uniform(-1, 1, md.n), x0, rng.normal(scale=0.1, size=6),
               rng.normal(size=6)] + [gains[k] for k in spec.impedance.runtime]
        recs.append(np.concatenate(rec))
    return np.array(recs)


def casadi_codegen(fn, name, in_sizes, n):
    """C of ``fn`` from CasADi's own generator, behind ``int name(ins..., tau)``."""
    cg = cs.CodeGenerator(f"{name}_cg.c", {"casadi_int": "int", "with_header": True,
                                          "prefix": f"{name}_"})
    cg.add(fn)
    cg.generate(str(OUT) + "/")
    params = ", ".join([f"const double *in{i}" for i in range(len(in_sizes))] + ["double *tau"])
    ins = ", ".join(f"in{i}" for i in range(len(in_sizes)))
    (OUT / f"{name}.h").write_text(f"int {name}({params});\n")
    (OUT / f"{name}.c").write_text(
        f'#include "{name}_cg.h"\n#include "{name}.h"\nint {name}({params}) {{\n'
        f"  const double *arg[{len(in_sizes)}] = {{{ins}}};\n  double *res[1] = {{tau}};\n"
        f"  int iw[{max(fn.sz_iw(), 1)}];\n  double w[{max(fn.sz_w(), 1)}];\n"
        f"  return {fn.name()}(arg, res, iw, w, 0);\n}}\n")
    return [OUT / f"{name}.c", OUT / f"{name}_cg.c"]


def build(exe, sources, flags, include_dirs=(OUT,), cc="cc"):
    t0 = time.perf_counter()
    subprocess.run([cc, *flags, *[f"-I{d}" for d in include_dirs], "-o", str(exe),
                    *map(str, sources), "-lm"], check=True)
    return time.perf_counter() - t0


COPIES = 3
# Per program run: 41 batches of 5 passes over the states (13k calls). Short batches (0.1 ms
# for impgen's UR5 law, 0.7 ms for Pinocchio's) keep the median clear of the scheduler's
# time slices on a loaded machine, where 2.5 ms batches were preempted in most of them.
BATCHES, REPS = 41, 5


def copies_of(exe, count=COPIES):
    """``count`` byte-identical copies of an executable, each its own file. On this VM the
    same binary can run 1.6–2.2× slower, consistently, in about one file in ten (where
    its pages landed), so every program is timed as several copies, the fastest counting."""
    paths = []
    for i in range(count):
        path = exe.with_name(f"{exe.name}.copy{i}")
        shutil.copyfile(exe, path)
        path.chmod(0o755)
        paths.append(path)
    return paths


def timed_rounds(programs, states_file, rounds, regular=True):
    """{label: (median, min) ns per call}: rounds alternate the programs (an executable, or
    a list: the executable and its leading arguments); in each round a program's figure is
    its fastest copy (see copies_of). ``regular``: every state must return status 0."""
    programs = {label: cmd if isinstance(cmd, list) else [cmd] for label, cmd in programs.items()}
    copies = {label: copies_of(Path(cmd[0])) for label, cmd in programs.items()}
    got = {label: [] for label in programs}
    for _ in range(rounds):
        for label, paths in copies.items():
            best = None
            for path in paths:
                cmd = [str(path), *map(str, programs[label][1:]), str(states_file),
                       str(BATCHES), str(REPS)]
                out = subprocess.run(cmd, check=True,
                                     capture_output=True, text=True).stdout
                res = json.loads(out)
                assert res["status_sum"] == 0 or not regular, (label, res)
                best = res["median_ns"] if best is None else min(best, res["median_ns"])
            got[label].append(best)
    return {label: (statistics.median(v), min(v)) for label, v in got.items()}


def python_costs(folder, data, in_sizes, repeats=20000):
    """(µs per single call through the runtime, µs per state through the batch entry),
    each the fastest of three copies of the generated folder (its shared library is a
    file like the harnesses: see copies_of)."""
    import timeit

    cols = np.split(data, np.cumsum(in_sizes)[:-1], axis=1)
    row = [np.ascontiguousarray(c[0]) for c in cols]
    batch_args = [np.ascontiguousarray(np.tile(c, (16, 1))) for c in cols]  # 1024 states
    single, per = [], []
    for i in range(COPIES):
        copy = folder.with_name(f"{folder.name}.copy{i}")
        shutil.rmtree(copy, ignore_errors=True)
        shutil.copytree(folder, copy)
        fn = load(copy).impedance
        single.append(min(timeit.repeat(lambda: fn.call(*row), number=repeats, repeat=5))
                      / repeats)
        per.append(min(timeit.repeat(lambda: fn.batch(*batch_args), number=20, repeat=5))
                   / 20 / len(batch_args[0]))
    return 1e6 * min(single), 1e6 * min(per)


def arm_source(arm):
    """(URDF path, base, tip, spec) of a shipped arm's spec."""
    from impgen.spec.sources import resolve

    doc = __import__("yaml").safe_load((ROOT / "specs" / f"{arm}.yaml").read_text())
    return (resolve(doc["urdf"], ROOT / "specs"), doc["base"], doc["tip"],
            spec_mod.load(ROOT / "specs" / f"{arm}.yaml"))


def pinocchio_model(arm, runtime):
    """The Pinocchio peer's model file (chain and gains) for ``arm``."""
    from pin_model import write_model_file

    urdf, base, tip, spec = arm_source(arm)
    gains = {k: getattr(spec.impedance, k) for k in "MBK"}
    if spec.null_space is not None:
        gains.update(K_n=spec.null_space.K, B_n=spec.null_space.B, q_rest=spec.null_space.q_rest)
    return write_model_file(str(urdf), base, tip, gains, runtime,
                            OUT / f"pin_{arm}_{'rt' if runtime else 'const'}.model",
                            gravity=tuple(spec.gravity))


def adam_function(arm, spec, md):
    """adam's eq. (15) (bench/adam_peer.py) for the variant ``spec`` of ``arm``."""
    from adam_peer import adam_law

    urdf, base, tip, _ = arm_source(arm)
    ns = spec.null_space
    fn, _ = adam_law(Path(urdf).read_text(), base, tip, [b.name for b in md.bodies],
                     spec.gravity, {k: getattr(spec.impedance, k) for k in "MBK"},
                     spec.impedance.runtime,
                     None if ns is None else (ns.K, ns.B, ns.q_rest), md.bodies[0].eps)
    return fn


def tau_diff(tau, tau_ref):
    """(max |tau − tau_ref| in N·m, max relative: the error norm over max(|tau_ref|, 1 N·m)),
    over the states."""
    err = np.linalg.norm(tau - tau_ref, axis=1) / np.maximum(np.linalg.norm(tau_ref, axis=1), 1.0)
    return float(np.abs(tau - tau_ref).max()), float(err.max())


def prepare_arm(arm, runtime, rng, with_adam):
    """Generate, compile and check every route of one arm and gain mode but Pinocchio's;
    returns (row, what time_arm needs). Nothing is timed here, so this runs while the
    Pinocchio peer compiles."""
    path = variant_spec(arm, runtime)
    spec = spec_mod.load(path)
    md = model_mod.build(spec)
    t0 = time.perf_counter()
    laws = law_mod.build_laws(spec, md)
    files = codegen.render(spec, md, laws, None)  # these variants have no stages
    gen_s = time.perf_counter() - t0
    folder = OUT / spec.name
    codegen.write(files, folder)
    imp = next(l for l in laws if l.name == "impedance")
    in_sizes = [a.size for a in imp.inputs]
    data = states_for(spec, md, 64, rng)
    states_file = OUT / f"{spec.name}.states"
    data.tofile(states_file)
    row = {"arm": arm, "gains": "run-time" if runtime else "constant", "n": md.n,
           "impgen_instructions": imp.function.n_instructions(),
           "impgen_c_bytes": len(files[f"{spec.name}.c"].encode()), "impgen_codegen_s": gen_s}
    h = write_harness(OUT / f"h_{spec.name}.c", f"{spec.name}.h", f"{spec.name}_impedance",
                      in_sizes, md.n)
    programs = {}
    for label, flags in (("impgen", FAST), ("impgen_own_flags", list(CFLAGS))):
        exe = OUT / f"x_{spec.name}_{label}"
        row[f"{label}_compile_s"] = build(exe, [h, folder / f"{spec.name}.c"], flags, [folder])
        programs[label] = exe
    cols = np.split(data, np.cumsum(in_sizes)[:-1], axis=1)
    tau_imp, status = load(folder).impedance.batch(*cols)
    assert not status.any()
    peers = [("straightforward", straightforward_law(spec, md))]
    if with_adam:
        peers.append(("adam", adam_function(arm, spec, md)))
    for label, fn in peers:
        row[f"{label}_instructions"] = fn.n_instructions()
        # the CasADi Function's torques (its generated C is the same expression graph)
        tau = np.array(fn.map(len(data))(*[c.T for c in cols])).T
        row[f"{label}_max_abs_diff"], row[f"{label}_max_rel_diff"] = tau_diff(tau, tau_imp)
        src = casadi_codegen(fn, f"{label}_{spec.name}", in_sizes, md.n)
        h2 = write_harness(OUT / f"h_{label}_{spec.name}.c", f"{label}_{spec.name}.h",
                           f"{label}_{spec.name}", in_sizes, md.n)
        exe = OUT / f"x_{label}_{spec.name}"
        row[f"{label}_compile_s"] = build(exe, [h2, *src], FAST)
        programs[label] = exe
    return row, (programs, states_file, tau_imp, folder, data, in_sizes)


def time_arm(arm, runtime, row, prepared, rounds, pin_exe):
    """Check Pinocchio's torques against impgen's, then time every route of one row."""
    programs, states_file, tau_imp, folder, data, in_sizes = prepared
    if pin_exe is not None:
        from pin_model import run_check

        model_file = pinocchio_model(arm, runtime)
        tau_pin = run_check(pin_exe, model_file, states_file, row["n"])
        row["pinocchio_max_abs_diff"], row["pinocchio_max_rel_diff"] = tau_diff(tau_pin, tau_imp)
        assert row["pinocchio_max_rel_diff"] < 1e-9, \
            f"Pinocchio and impgen disagree: {row['pinocchio_max_rel_diff']:.3g}"
        programs["pinocchio"] = [pin_exe, model_file]
    for label, (med, low) in timed_rounds(programs, states_file, rounds).items():
        row[f"{label}_ns"], row[f"{label}_min_ns"] = med, low
    row["python_call_us"], row["python_batch_us_per_state"] = python_costs(folder, data, in_sizes)
    return row


FORMS = ("crba", "aba", "null_space")  # the redundant law's forms, in impgen.law.impedance's order
TIMED_MAX = 12  # chains compiled and timed
COUNTED_MAX = 24  # joints of the random arm whose first n joints are the chains
COUNTED = {"bench": 12, "scaling": COUNTED_MAX}  # make bench counts to 12, make bench-scaling to 24


def form_counts(spec, md):
    """Instructions of the impedance law built with each of the redundant law's forms
    alone (factored CRBA, articulated-body recursion, null-space method), by the same
    substitution of ``impgen.law.impedance.cheapest`` as tests/law/test_law.py."""
    pick, counts = law_mod.impedance.cheapest, {}
    try:
        for i, form in enumerate(FORMS):
            law_mod.impedance.cheapest = lambda cands, i=i: cands[i]
            fn = next(l for l in law_mod.build_laws(spec, md) if l.name == "impedance")
            counts[form] = fn.function.n_instructions()
    finally:
        law_mod.impedance.cheapest = pick
    return counts


def scaling(rng, rounds, counted=COUNTED_MAX):
    """Synthetic chains: instructions, ns per call, codegen/compile s against joint count.

    Per task, one random 24-joint arm; the n-joint chain is its first n joints (same
    tool), so each step adds one joint and nothing else changes. Chains of 2..12 joints
    are compiled and timed; up to ``counted`` (at most 24) only generated and counted.
    For redundant chains, also the instructions of the law with each of its forms alone."""
    from support.arms import random_spec, write_spec

    for task in ("position", "pose"):
        m = {"position": 3, "pose": 6}[task]
        full = random_spec(rng, COUNTED_MAX, task, gravity=True)
        for n in range(2, counted + 1):
            law = "impedance" if n >= m else "stiffness_damping"
            spec_dict = dict(full, name=f"chain{n}_{task}", joints=full["joints"][:n])
            spec_dict["laws"] = [law]
            path = write_spec(OUT / f"chain{n}_{task}.yaml", spec_dict)
            t0 = time.perf_counter()
            spec = spec_mod.load(path)
            md = model_mod.build(spec)
            laws = law_mod.build_laws(spec, md)
            files = codegen.render(spec, md, laws, None)  # no stages
            gen_s = time.perf_counter() - t0
            fn = next(l for l in laws if l.name == law)
            row = {"task": task, "n": n, "law": law,
                   "instructions": fn.function.n_instructions(), "codegen_s": gen_s}
            if n > m:
                row["forms"] = form_counts(spec, md)
            if n <= TIMED_MAX:
                row.update(time_chain(spec, md, fn, files, rng, rounds))
            progress.echo(json.dumps(row))
            yield row


def time_chain(spec, md, fn, files, rng, rounds):
    """ns per call and -O2 compile seconds of one chain's law on 32 random states."""
    folder = OUT / spec.name
    codegen.write(files, folder)
    in_sizes = [a.size for a in fn.inputs]
    recs = []
    for _ in range(32):
        q = rng.uniform(-np.pi, np.pi, md.n)
        vals = {"q": q, "qd": rng.uniform(-1, 1, md.n), "x0": ref.task_x(md, q),
                "v0": np.zeros(md.m), "f_int": np.zeros(md.m)}
        recs.append(np.concatenate([vals[a.name] for a in fn.inputs]))
    states_file = OUT / f"{spec.name}.states"
    np.array(recs).tofile(states_file)
    h = write_harness(OUT / f"h_{spec.name}.c", f"{spec.name}.h", fn.function.name(),
                      in_sizes, md.n)
    exe = OUT / f"x_{spec.name}"
    cc_s = build(exe, [h, folder / f"{spec.name}.c"], list(CFLAGS), [folder])
    ns = timed_rounds({"impgen": exe}, states_file, rounds, regular=False)["impgen"][0]
    return {"ns": ns, "compile_s": cc_s}


ROUTES = [("impgen (-O3 -march=native)", "impgen"), ("impgen (own flags -O2)", "impgen_own_flags"),
          ("straightforward CasADi", "straightforward"), ("adam CasADi", "adam"),
          ("Pinocchio C++", "pinocchio")]


def markdown(rows, scale, notes=()):
    """The results as Markdown tables (any rows measured so far)."""
    out = ["# impgen benchmark", "",
           f"Machine: {platform_line()}. Medians over alternating rounds; ns per call of the "
           "impedance law (eq. 15, pose task) on 64 random regular states.", *notes, "",
           "| arm | gains | route | median ns | min ns | × vs Pinocchio | × vs straightforward "
           "| × vs adam | CasADi instructions |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        for label, key in ROUTES:
            if f"{key}_ns" not in r:
                continue
            instr = r.get(f"{key.replace('_own_flags', '')}_instructions", "—")
            ratios = [f"{r[peer + '_ns'] / r[key + '_ns']:.2f}" if f"{peer}_ns" in r else "—"
                      for peer in ("pinocchio", "straightforward", "adam")]
            out.append(f"| {r['arm']} | {r['gains']} | {label} | {r[key + '_ns']:.0f} | "
                       f"{r[key + '_min_ns']:.0f} | " + " | ".join(ratios) + f" | {instr} |")
    out += ["", "Torque difference from impgen's over the same states: max |Δtau| (N·m) / max "
                "relative (error norm over max(|tau|, 1 N·m)).", "",
            "| arm | gains | Pinocchio C++ | adam CasADi | straightforward CasADi |",
            "|---|---|---|---|---|"]
    for r in rows:
        cells = [f"{r[k + '_max_abs_diff']:.1e} / {r[k + '_max_rel_diff']:.1e}"
                 if f"{k}_max_rel_diff" in r else "—"
                 for k in ("pinocchio", "adam", "straightforward")]
        out.append(f"| {r['arm']} | {r['gains']} | " + " | ".join(cells) + " |")
    out += ["", "| arm | gains | Python call µs | batch µs/state | batch vs C harness | "
                "C bytes | codegen s | compile s (-O2) |",
            "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        ratio = r["python_batch_us_per_state"] * 1e3 / r["impgen_own_flags_ns"]
        out.append(f"| {r['arm']} | {r['gains']} | {r['python_call_us']:.2f} | "
                   f"{r['python_batch_us_per_state']:.3f} | {ratio:.2f} | {r['impgen_c_bytes']} | "
                   f"{r['impgen_codegen_s']:.2f} | {r['impgen_own_flags_compile_s']:.2f} |")
    if scale:
        out += ["", "Scaling, synthetic chains (impgen's own flags; the n-joint chain is the "
                f"first n joints of one random {COUNTED_MAX}-joint arm per task; timed up to "
                f"{TIMED_MAX} joints). For redundant chains, the instructions of the law built "
                "with each of its forms alone: factored CRBA, articulated-body recursion "
                "(O(n)), null-space method; the law keeps the cheapest:", "",
                "| task | n | law | instructions | CRBA form | articulated-body form | "
                "null-space form | ns | codegen s | compile s |",
                "|---|---|---|---|---|---|---|---|---|---|"]
        for s in scale:
            forms = s.get("forms", {})
            cells = [str(forms.get(f, "—")) for f in FORMS]
            timed = (f"{s['ns']:.0f} | {s['codegen_s']:.2f} | {s['compile_s']:.2f}" if "ns" in s
                     else f"— | {s['codegen_s']:.2f} | —")
            out.append(f"| {s['task']} | {s['n']} | {s['law']} | {s['instructions']} | "
                       + " | ".join(cells) + f" | {timed} |")
        fits = growth(scale)  # needs chains past 12 joints (make bench-scaling)
        if fits:
            out += ["", "Growth past the task dimension m (redundant chains): least-squares "
                    "exponent p of instructions ∝ n^p and the mean instructions added per "
                    f"joint, over n = m+1..{TIMED_MAX} and n = {TIMED_MAX}..{COUNTED_MAX}, for "
                    "the law and for each form alone:", ""]
        for task, g in fits.items():
            parts = []
            for key, label in (("law", "law"), ("crba", "CRBA form"),
                               ("aba", "articulated-body form"), ("null_space", "null-space form")):
                lo, hi = g[key]
                parts.append(f"{label} p = {lo['exponent']:.2f} / {hi['exponent']:.2f}, "
                             f"per joint {lo['step_mean']:.0f} / {hi['step_mean']:.0f}")
            out.append(f"- {task} (m = {g['m']}): " + "; ".join(parts) + ". The law is at most "
                       f"the articulated-body form at every n: {'yes' if g['law_le_aba'] else 'NO'}; "
                       f"{TIMED_MAX}-joint generate + compile {g['gen_compile_12_s']:.1f} s.")
    return "\n".join(out) + "\n"


def growth(scale):
    """Per task, over the redundant chains (n > m): for the law and each form alone, the
    fitted exponent and mean per-joint increment of the instruction count on n = m+1..12
    and n = 12..24; whether the law never exceeds the articulated-body form; the 12-joint
    chain's generate + compile seconds."""
    def fit(rows, key):
        n = np.array([r["n"] for r in rows], float)
        ops = np.array([r["instructions"] if key == "law" else r["forms"][key] for r in rows],
                       float)
        return {"exponent": float(np.polyfit(np.log(n), np.log(ops), 1)[0]),
                "step_mean": float(np.diff(ops).mean()), "from": int(n[0]), "to": int(n[-1])}

    out = {}
    for task, m in (("position", 3), ("pose", 6)):
        rows = sorted((r for r in scale if r["task"] == task and r["n"] > m), key=lambda r: r["n"])
        low = [r for r in rows if r["n"] <= TIMED_MAX]
        high = [r for r in rows if r["n"] >= TIMED_MAX]
        if len(low) < 2 or len(high) < 2:
            continue
        twelve = next(r for r in rows if r["n"] == TIMED_MAX)
        out[task] = {"m": m, **{key: (fit(low, key), fit(high, key)) for key in ("law",) + FORMS},
                     "law_le_aba": all(r["instructions"] <= r["forms"]["aba"] for r in rows),
                     "gen_compile_12_s": twelve["codegen_s"] + twelve["compile_s"]}
    return out


def platform_line():
    import platform

    cpu = next((line.split(":", 1)[1].strip() for line in
                Path("/proc/cpuinfo").read_text().splitlines() if line.startswith("model name")),
               platform.processor())
    import os

    return f"{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}"


def save(rows, scale, notes, stem="results"):
    """Write build/bench/<stem>.{json,md} with what is measured so far (atomic renames)."""
    for name, text in ((f"{stem}.json", json.dumps({"arms": rows, "scaling": scale,
                                                    "growth": growth(scale), "notes": notes},
                                                   indent=2)),
                       (f"{stem}.md", markdown(rows, scale, notes))):
        tmp = OUT / f".{name}.tmp"
        tmp.write_text(text)
        tmp.replace(OUT / name)


def run_scaling(rows, scale, notes, rounds, counted, stem="results"):
    """The synthetic chains up to ``counted`` joints, each row appended to ``scale`` and
    saved to build/bench/<stem>.{md,json} as soon as it is measured. They draw from a
    generator of their own, and only the timed chains (up to TIMED_MAX) draw states from
    it, so any ``counted`` >= TIMED_MAX (make bench's 12, make bench-scaling's 24) builds
    the same arms."""
    with progress.phase("scaling chains", 2 * (counted - 1), "chains") as shown:
        for k, row in enumerate(scaling(np.random.default_rng(2027), max(3, rounds // 3),
                                        counted), 1):
            scale.append(row)
            save(rows, scale, notes, stem)
            shown.update(k)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--arms", default="ur5,panda")
    parser.add_argument("--rounds", type=int, default=9)
    parser.add_argument("--no-pinocchio", action="store_true")
    parser.add_argument("--no-adam", action="store_true")
    parser.add_argument("--no-scaling", action="store_true")
    parser.add_argument("--scaling-only", action="store_true",
                        help="only the synthetic chains, counted up to 24 joints (make "
                             "bench-scaling), into build/bench/scaling.{md,json}")
    parser.add_argument("--quiet", action="store_true",
                        help="no progress lines on stderr (shown only on a terminal)")
    args = parser.parse_args(argv)
    with progress.shown(sys.stderr, quiet=args.quiet):
        run(args)


def run(args):
    """The runs ``main``'s arguments ask for, in order (their progress on a terminal)."""
    OUT.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    if args.scaling_only:
        scale, notes = [], []
        run_scaling([], scale, notes, args.rounds, COUNTED["scaling"], "scaling")
        notes.append(f"bench/run.py --scaling-only took {time.perf_counter() - t_start:.0f} s.")
        save([], scale, notes, "scaling")
        print(markdown([], scale, notes))
        return
    notes, pin_exe = [], None
    with ThreadPoolExecutor(1) as pool:
        if not args.no_pinocchio:  # compiles (a few minutes) while the routes are generated
            from pin_model import build_pinocchio_bench, compile_seconds

            pin_build = pool.submit(build_pinocchio_bench, OUT / "pinocchio")
        rng = np.random.default_rng(2026)
        variants = [(arm, runtime) for arm in args.arms.split(",") for runtime in (False, True)]
        prepared = []
        with progress.phase("generate and check the routes", len(variants), "arms") as shown:
            for arm, runtime in variants:
                with progress.phase(f"{arm}, {'run-time' if runtime else 'constant'} gains"):
                    prepared.append(prepare_arm(arm, runtime, rng, not args.no_adam))
                shown.update(len(prepared))
        if not args.no_pinocchio:
            waited = time.perf_counter()
            with progress.phase("wait for the Pinocchio peer's compile"):
                pin_exe = pin_build.result()
            notes.append(f"Pinocchio peer {pin_exe.name}: compiled in "
                         f"{compile_seconds(pin_exe)} s (if this run compiled it, the last "
                         f"{time.perf_counter() - waited:.0f} s of it waited for).")
            progress.echo(notes[-1])
    rows, scale = [], []
    with progress.phase("time the routes", len(variants), "arms") as shown:
        for (arm, runtime), (row, prep) in zip(variants, prepared):
            rows.append(time_arm(arm, runtime, row, prep, args.rounds, pin_exe))
            progress.echo(json.dumps(rows[-1]))
            save(rows, scale, notes)
            shown.update(len(rows))
    if not args.no_scaling:
        run_scaling(rows, scale, notes, args.rounds, COUNTED["bench"])
    notes.append(f"bench/run.py took {time.perf_counter() - t_start:.0f} s.")
    save(rows, scale, notes)
    print(markdown(rows, scale, notes))


if __name__ == "__main__":
    main()
