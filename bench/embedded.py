"""``make bench-embedded`` (and the second half of ``make bench``): impgen's generated C on an
emulated Cortex-M4F and M7, and the fair CasADi float peer on the same M4F.

For planar2, arm3_planar, puma560, ur5 and panda, and ur5_jlp and panda_jlp (the UR5 and
the Panda with ``joint_limit_potential: {margin: 0.2, gain: 5.0}``), every generated
function, single and double precision, both cores: executed instructions per call (exact, from the emulator;
median and max over random regular states, impgen precision's), the instructions of
IT blocks that failed their condition and the FPU instructions (one traced state), stack
high-water mark and ``.text`` bytes (impgen.firmware). Then, per shipped arm, the impedance law of
the straightforward CasADi route (bench/straightforward.py) as CasADi's float C
(bench/float_peer.py), on the same core, flags and states, with its error against impgen's
double build. Writes build/bench/embedded.{md,json} and prints the table.
"""

import argparse
import json
import re
import statistics
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
for _p in (ROOT, ROOT / "bench", ROOT / "tests"):
    if str(_p) not in sys.path:
        sys.path.insert(0, str(_p))

from float_peer import NO_DOUBLE, impgen_libm, peer_source, to_float  # noqa: E402
from straightforward import straightforward_law  # noqa: E402

from impgen import load, progress  # noqa: E402
from impgen.arm import model as model_mod
from impgen.spec import read as spec_mod
from impgen.firmware import Emulator, cross_compile  # noqa: E402
from impgen.firmware.oncore import OnCore  # noqa: E402
from impgen.pipeline import compile_spec  # noqa: E402
from impgen.verify import precision  # noqa: E402

ARMS = ("planar2", "arm3_planar", "puma560", "ur5", "panda", "ur5_jlp", "panda_jlp")
# a shipped spec with lines added: (spec, text appended); the peer is measured on the spec's
VARIANTS = {"ur5_jlp": ("ur5", "joint_limit_potential: {margin: 0.2, gain: 5.0}\n"),
            "panda_jlp": ("panda", "joint_limit_potential: {margin: 0.2, gain: 5.0}\n")}
BUILDS = (("single", "m4f"), ("single", "m7"), ("double", "m4f"), ("double", "m7"))
STATES, ACCURACY_STATES = 20, 500
TARGETS = {"ur5": 3000, "panda": 6000}  # instructions per impedance call, single on the M4F
STACK_TARGET, RATIO_TARGET = 2048, 1.4
OUT = ROOT / "build" / "bench" / "embedded"


def row(values, i, names):
    """{name: state i of values[name]} for ``names``."""
    return {k: values[k][i] for k in names}


def spread(e):
    return {"median": float(np.median(e)), "max": float(np.max(e))}


def measure(call, count):
    """``call(i, measure)`` -> (status, Call) for states 0..count-1: instruction median, max
    and min, stack high-water (max), IT-skipped and FPU instructions of state 0 (traced;
    its count must equal the block count), statuses that were not 0."""
    counts, stack, bad = [], 0, 0
    for i in range(count):
        status, c = call(i, "measure")
        counts.append(c.instructions)
        stack, bad = max(stack, c.stack), bad + (status != 0)
    _, t = call(0, "trace")
    assert t.instructions == counts[0], (t.instructions, counts[0])
    return {"median": statistics.median(counts), "max": max(counts), "min": min(counts),
            "stack": stack, "skipped": t.skipped, "fpu": t.fpu, "nonzero_status": bad}


def impgen_arm(arm, folders, values, count):
    """{(precision, core): {law: measured}} and the single M4F build (for accuracy)."""
    out, keep = {}, None
    for precision, core in BUILDS:
        oc = OnCore(folders[precision], core, OUT / arm / f"fw-{precision}-{core}")
        if (precision, core) == ("single", "m4f"):
            keep = oc
        out[precision, core] = {}
        for law in oc.entries:
            names = [a["name"] for a in oc.entries[law]["inputs"]]
            res = measure(lambda i, mode: oc.call(law, row(values, i, names), mode == "measure",
                                                  mode == "trace")[1:], count)
            res["text"] = oc.text_bytes(law)
            out[precision, core][law] = res
            progress.echo(f"{arm} {precision} {core} {law}: {res}")
    return out, keep


PEERS = {  # name: (math and literals made float, its math library, extra flags)
    "peer": (True, "impgen", NO_DOUBLE),
    "peer_compiler_rt": (True, "compiler-rt", NO_DOUBLE),
    "casadi_as_written": (False, "compiler-rt", ()),
}


def peer_build(fn, folder, mapped, libm, flags, literals=True):
    """(Emulator, Firmware, {math call: count}, literals rewritten) of the CasADi float C
    of ``fn`` built for the M4F in ``folder``; ``libm`` "impgen" links impgen_libm for the
    math it calls (sqrtf and fabsf are FPU instructions), "compiler-rt" zig's."""
    path, calls, n_literals = peer_source(fn, folder, "peer", mapped=mapped and literals)
    if mapped and not literals:  # only the calls rewritten: clang's literal flag instead
        text, calls, _ = to_float(path.read_text(), literals=False)
        path.write_text(text)
    sources = [path]
    if libm == "impgen":
        sources.append(impgen_libm(folder / "libm.c", [f"{c}f" for c in calls
                                                       if c not in ("sqrt", "fabs")]))
    fw = cross_compile(sources, "m4f", folder / "fw", flags=flags, allow_libm=True, name="peer")
    return Emulator(fw), fw, calls, n_literals


def peer_code(name, fn_name):
    """True for a function of the peer's own code (locals included): the wrapper, CasADi's
    function and its static helpers (``peer_cg_f0``, ``peer_cg_sq``), not CasADi's metadata
    functions (``straightforward_n_in``, ``peer_cg_casadi_version``) nor the math library."""
    return name in ("peer", fn_name) or (name.startswith("peer_cg_") and "casadi_" not in name)


def math_cost(emu, values):
    """{sinf, cosf: instructions of one call} on the peer's image, at q[0] of state 0."""
    x = np.float32(values["q"][0][0])
    return {f: emu.call(f, x, result="float32", measure=True).instructions
            for f in ("sinf", "cosf") if f in emu.functions}


def peer_call(emu, n, names, values, i, mode=None):
    """(status, Call, tau) of the peer on state i."""
    tau = np.zeros(n, np.float32)
    c = emu.call("peer", *[np.ascontiguousarray(values[k][i], np.float32) for k in names],
                 tau, result="int", measure=mode == "measure", trace=mode == "trace")
    return c.value, c, tau


def peer_arm(arm, spec, md, values, count, double, single_oc, single_folder):
    """The CasADi float peers of ``arm``'s impedance law on the M4F, measured like impgen's;
    their error and impgen's single build's on the core against impgen's double build;
    the core's single results against the host's float build (ulps)."""
    fn = straightforward_law(spec, md)
    names = fn.name_in()
    n_acc = len(values["q"])
    ref, _ = double.impedance.batch(*[values[k].astype(float) for k in names])
    res = {}
    for label, (mapped, libm, flags) in PEERS.items():
        folder = OUT / arm / label
        emu, fw, calls, literals = peer_build(fn, folder, mapped, libm, flags)
        r = measure(lambda i, mode: peer_call(emu, md.n, names, values, i, mode)[:2], count)
        taus = np.array([peer_call(emu, md.n, names, values, i)[2] for i in range(n_acc)])
        own = sum(size for f, (_, size) in emu.functions.items() if peer_code(f, fn.name()))
        r.update(text=own, calls=calls, literals=literals, libm_source=libm,
                 libm=sorted(fw.libm | ({f"{c}f" for c in calls} - {"sqrtf", "fabsf"}
                                        if libm == "impgen" else set())),
                 soft_double=sorted(h for h in fw.helpers if h.startswith("__aeabi_d")),
                 error=spread(precision.error(taus, ref)), math_call=math_cost(emu, values))
        if label == "peer":  # the same C with clang's own literal flag instead of the rewrite
            # (no -Werror=...: clang's warnings see the literals as double all the same)
            cl, _, _, _ = peer_build(fn, OUT / arm / "peer_cl_flag", True, libm,
                                     ("-cl-single-precision-constant",),
                                     literals=False)
            _, c0, t0 = peer_call(emu, md.n, names, values, 0, "measure")
            _, c1, t1 = peer_call(cl, md.n, names, values, 0, "measure")
            r["cl_flag_same"] = bool(c0.instructions == c1.instructions
                                     and np.array_equal(t0, t1))
        res[label] = r
        progress.echo(f"{arm} {label}: {r}")
    taus = np.array([single_oc.call("impedance", row(values, i, names))[0][0]
                     for i in range(n_acc)])
    res["impgen_single_error"] = spread(precision.error(taus, ref))
    host, _ = load(single_folder).impedance.batch(*[values[k] for k in names])
    res["core_vs_host_single"] = ulps(taus, host)
    return res


def ulps(a, b):
    """{bit_identical: states equal bit for bit, states, max_ulp: largest difference in
    float ulps} of float32 rows ``a`` and ``b``."""
    a, b = np.asarray(a, np.float32), np.asarray(b, np.float32)
    ia, ib = (x.view(np.int32).astype(np.int64) for x in (a, b))
    ia, ib = (np.where(i < 0, -(i & 0x7FFFFFFF), i) for i in (ia, ib))  # ordered integers
    return {"bit_identical": int(np.sum(np.all(a == b, axis=1))), "states": len(a),
            "max_ulp": int(np.abs(ia - ib).max())}


def spec_path(arm, folder):
    """specs/<arm>.yaml, or the variant ``arm`` of :data:`VARIANTS` written into ``folder``
    (named ``arm``, its relative urdf made absolute)."""
    if arm not in VARIANTS:
        return ROOT / "specs" / f"{arm}.yaml"
    base, extra = VARIANTS[arm]
    text = (ROOT / "specs" / f"{base}.yaml").read_text().replace(f"name: {base}",
                                                                 f"name: {arm}", 1)
    text = re.sub(r"^urdf: (?!pkg://|/)(\S+)$", lambda m: f"urdf: {ROOT / 'specs' / m[1]}",
                  text, flags=re.M)
    Path(folder).mkdir(parents=True, exist_ok=True)
    path = Path(folder) / f"{arm}.yaml"
    path.write_text(text + extra)
    return path


def run_arm(arm, count, accuracy_states):
    path = spec_path(arm, OUT / arm)
    spec = spec_mod.load(path)
    md = model_mod.build(spec)
    folders = {p: OUT / arm / p for p in ("single", "double")}
    for kind, folder in folders.items():  # not `precision`: that is the module
        compile_spec(path, folder, precision=kind)
    double = load(folders["double"])
    values = precision.inputs(spec, md, double, np.random.default_rng(2026),
                              max(count, accuracy_states))
    impgen, single_oc = impgen_arm(arm, folders, values, count)
    peers = {}
    if "impedance" in single_oc.entries and arm not in VARIANTS:
        peers = peer_arm(arm, spec, md, {k: v[:accuracy_states] for k, v in values.items()},
                         count, double, single_oc, folders["single"])
    return {"impgen": {f"{p}-{c}": laws for (p, c), laws in impgen.items()}, "peers": peers}


def _n(x):
    return f"{x:,.0f}" if x == int(x) else f"{x:,.1f}"


def _calls(peer):
    return " / ".join(str(peer["math_call"].get(f, "—")) for f in ("sinf", "cosf"))


def markdown(results, count, accuracy_states):
    out = ["# On a Cortex-M core (emulated)", "",
           f"Executed instructions per call, exact (unicorn; condition-failed IT instructions "
           f"included): median / max over {count} random regular states; stack high-water "
           "mark and `.text` of the function, bytes. Flags: the toolchain's (`-O2 "
           "-ffreestanding -fno-math-errno`, M4F `-mcpu=cortex_m4+vfp4d16sp` = "
           "`-mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard`).", "",
           "## impedance, single precision on the M4F, against the CasADi float peer", "",
           "| arm | impgen instructions | IT-skipped / FPU (1 state) | stack | .text | target "
           "| peer instructions | ratio peer/impgen | peer, compiler-rt sinf | CasADi as written "
           "| peer stack | peer .text | peer error median / max | impgen error median / max |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for arm, r in results.items():
        if not r["peers"]:
            continue
        i, p = r["impgen"]["single-m4f"]["impedance"], r["peers"]
        target = TARGETS.get(arm)
        met = "—" if target is None else f"≤ {target:,}: {'met' if i['max'] <= target else 'MISSED'}"
        out.append(
            f"| {arm} | {_n(i['median'])} / {_n(i['max'])} | {i['skipped']} / {i['fpu']} | "
            f"{i['stack']:,} | {i['text']:,} | {met} | {_n(p['peer']['median'])} / "
            f"{_n(p['peer']['max'])} | {p['peer']['median'] / i['median']:.2f} | "
            f"{_n(p['peer_compiler_rt']['median'])} "
            f"({p['peer_compiler_rt']['median'] / i['median']:.1f}×) | "
            f"{_n(p['casadi_as_written']['median'])} | {p['peer']['stack']:,} | "
            f"{p['peer']['text']:,} | {p['peer']['error']['median']:.1e} / "
            f"{p['peer']['error']['max']:.1e} | {p['impgen_single_error']['median']:.1e} / "
            f"{p['impgen_single_error']['max']:.1e} |")
    out += ["", f"Errors: |τ − τ_d|∞ / (|τ_d|∞ + 1e-3 N·m) against impgen's double build on the "
            f"host, {accuracy_states} states, both float builds run on the emulated M4F. "
            "peer: CasADi's float C with its math calls and literals made float, linked with "
            "impgen's float math functions as sinf/cosf/atan2f; 'compiler-rt sinf': the same C "
            "linked with zig's compiler-rt math (musl's sinf and cosf, which compute in "
            "software double on an M4F); 'as written': `casadi_real` float only.", ""]
    for arm, r in results.items():
        p = r["peers"]
        if p:
            v = p["core_vs_host_single"]
            out.append(f"- {arm}: peer calls {p['peer']['calls']}, {p['peer']['literals']} "
                       f"literals made float, libm {p['peer']['libm']}, software-double "
                       f"helpers {p['peer']['soft_double'] or 'none'}; clang's "
                       f"`-cl-single-precision-constant` instead of the literal rewrite gives "
                       f"the same code: {p['peer']['cl_flag_same']}. One sinf / cosf call: "
                       f"{_calls(p['peer'])} with impgen's float math, "
                       f"{_calls(p['peer_compiler_rt'])} with compiler-rt's. impgen single on the M4F "
                       f"against the host float build: {v['bit_identical']}/{v['states']} "
                       f"states bit-identical, at most {v['max_ulp']} ulp apart.")
    out += ["", "## Every function", "",
            "Per build: instructions median / max, stack B, .text B. Double on the M4F is "
            "software floating point (compiler-rt).", "",
            "| arm | function | single M4F | single M7 | double M4F (software) | double M7 |",
            "|---|---|---|---|---|---|"]
    for arm, r in results.items():
        for law in r["impgen"]["single-m4f"]:
            cells = []
            for precision, core in BUILDS:
                m = r["impgen"][f"{precision}-{core}"][law]
                cells.append(f"{_n(m['median'])} / {_n(m['max'])}, {m['stack']:,}, {m['text']:,}")
            out.append(f"| {arm} | {law} | " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--arms", default=",".join(ARMS))
    parser.add_argument("--states", type=int, default=STATES)
    parser.add_argument("--accuracy-states", type=int, default=ACCURACY_STATES)
    parser.add_argument("--quiet", action="store_true",
                        help="no progress lines on stderr (shown only on a terminal)")
    args = parser.parse_args(argv)
    OUT.mkdir(parents=True, exist_ok=True)
    arms, results = args.arms.split(","), {}
    with progress.shown(sys.stderr, quiet=args.quiet), \
            progress.phase("arms on the emulated cores", len(arms), "arms") as shown:
        for arm in arms:
            with progress.phase(arm):
                results[arm] = run_arm(arm, args.states, args.accuracy_states)
            shown.update(len(results))
    (OUT.parent / "embedded.json").write_text(json.dumps(results, indent=2))
    text = markdown(results, args.states, args.accuracy_states)
    (OUT.parent / "embedded.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
