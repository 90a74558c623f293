"""make firmware: the bare-metal UR5 loop (ur5_m4f.c: ur5_nonlinear's stateful step, a
command switched during the loop) on an emulated Cortex-M4F in single precision, against the
same source run on the host in double precision.

Steps: compile specs/ur5_nonlinear.yaml in single precision into build/firmware/ur5f;
cross-compile ur5_m4f.c with it for the M4F (no libm, no soft-float helpers: cross_compile
refuses them); run loop_init and then tick() 1000 times on the emulated core, counting the
instructions of each tick, then run() once (the same 1000 ticks from the firmware's own
loop) for the whole-run count; build the same source with -DLOOP_DOUBLE against the
committed generated/ur5_nonlinear into a host shared library and run it through ctypes;
compare the two end-point trajectories (loop_trace: the pose every 10 ticks) and tanks.

Then the same for ur5_nonlinear with a momentum observer (``observer: {gain: 50.0}``, not
fed: the loop has no force sensor), whose loop pushes the tool from 0.65 s to 0.9 s: the
estimate f_ext against the push, on the core and on the host.
"""

import ctypes
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from impgen.runtime.compiler import compile_program
from impgen.firmware import Emulator, cross_compile
from impgen.pipeline import compile_spec

ROOT = Path(__file__).resolve().parents[2]
SOURCE = ROOT / "examples" / "firmware" / "ur5_m4f.c"
NAME = "ur5_nonlinear"
SPEC = ROOT / "specs" / f"{NAME}.yaml"
DOUBLE = ROOT / "generated" / NAME
# The example and the generated C under the strict flags (the host's: impgen.runtime.compiler.CFLAGS
# and these), on the core with zig's clang, which also flags unused static functions and
# floats used as conditions.
CROSS_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-Wdouble-promotion",
               "-Wfloat-conversion", "-Wunused-function")
HOST_FLAGS = ("-Wdouble-promotion", "-Wfloat-conversion", "-fno-math-errno", "-DLOOP_DOUBLE")
TRACE_EVERY = 10  # ticks between trace entries, as in ur5_m4f.c
TRACE = ("loop_trace", "loop_x0", "loop_tank", "loop_k", "loop_law_status",
         "loop_plant_status")
OBSERVED = ("loop_f_ext", "loop_f_env")  # the observer build's arrays besides TRACE
GAIN = 50.0  # 1/s, K_O of the observer build
PUSH_FROM, PUSH_TO = 650, 900  # ticks of the push, as in ur5_m4f.c
# f_ext against the push at its end (12.5/K_O after it began: the first-order lag is
# exp(-12.5) = 4e-6 of it): the plant is the model (the generated forward dynamics), so
# what is left is the float build's rounding (docs/precision.md: within 1e-5 of the
# torques) and the discretization of the push's own edges; the 1 % after 5/K_O.
PUSH_BOUND = 0.01
OK, TANK_LIMITED, RATE_LIMITED = 0, 9, 10  # the step's statuses that return the law's torque
# Bound on the float trajectory's deviation from the double one, end-point position (m)
# and orientation (rad). Measured: 2.9e-6 m and 1.9e-5 rad over the 1 s run, 1.1e-5 m and
# 3.3e-5 rad over 4 s. It is the simulated plant's, not the law's: the same double loop
# with only q rounded to float after each RK4 step deviates by the same amounts (to 1 %).
# An RK4 step of H = 0.25 ms loses up to half an ulp of q (6e-8 rad for |q| in [1, 2)),
# a velocity error up to 2.4e-4 rad/s per joint, which the impedance holds at an offset
# of (B/K) times it, 0.1 s x 2.4e-4 rad/s = 2.4e-5 rad per joint (and times the lever arm,
# under 0.85 m, for position); the bounds leave room for several joints' errors adding.
POSITION_BOUND, ORIENTATION_BOUND = 2e-5, 1e-4
# The tank's (J): measured 5.8e-5 J over the run, against T up to 3.6 J. Each tick adds the
# refill and the paid change, each rounded to float (half an ulp of 3.6 J is 1.2e-7 J) and
# computed from a trajectory that is itself off by the bounds above; 1000 ticks of
# roundings alone stay under 1.2e-4 J, and the bound leaves as much again for the rest.
TANK_BOUND = 5e-4


@dataclass
class Run:
    """One run of the loop: ``trace`` (entries x 7: position m, quaternion w, x, y, z) of
    the end-point every TRACE_EVERY ticks from tick 0, ``x0`` (7) the desired pose, the tank
    (J) and the applied k_scale at the same ticks, the per-tick statuses, and on the core
    the instructions of each tick."""

    trace: np.ndarray
    x0: np.ndarray
    tank: np.ndarray
    k: np.ndarray
    law_status: np.ndarray
    plant_status: np.ndarray
    instructions: np.ndarray = None
    stack: int = None
    law: object = None
    f_ext: np.ndarray = None  # the observer build: f_ext and the push at the trace ticks
    f_env: np.ndarray = None


def observer_spec(out_dir):
    """specs/ur5_nonlinear.yaml with ``observer: {gain: GAIN}`` in its stages (the URDF
    path made absolute), written into ``out_dir``; its path."""
    text = SPEC.read_text(encoding="utf-8").replace(
        "\nurdf: urdf/", f"\nurdf: {(SPEC.parent / 'urdf').as_posix()}/")
    path = Path(out_dir) / "observer" / f"{NAME}.yaml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text + f"  observer: {{gain: {GAIN}}}  # 1/s, not fed\n", encoding="utf-8")
    return path


def build(out_dir, observer=False):
    """The single build, the M4F firmware and the host library, under ``out_dir`` (of
    :func:`observer_spec` if ``observer``, with a double build of it beside); returns
    (Firmware, path of the host shared library)."""
    out_dir = Path(out_dir)
    spec, double, tag = SPEC, DOUBLE, ""
    if observer:
        spec, tag = observer_spec(out_dir), "_obs"
        double = out_dir / f"ur5{tag}"
        compile_spec(spec, double)
    single = out_dir / f"ur5f{tag}"
    compile_spec(spec, single, precision="single")
    firmware = cross_compile([SOURCE, single / f"{NAME}.c"], "m4f", out_dir,
                             include_dirs=[single], flags=CROSS_FLAGS, name=f"ur5_m4f{tag}")
    lib = compile_program([SOURCE, double / f"{NAME}.c"], out_dir / f"libur5_loop{tag}.so",
                          include_dirs=[double], extra_flags=(*HOST_FLAGS, "-fPIC", "-shared"))
    return firmware, lib


def _cut(values, ticks):
    """The recorded part of ``values`` {name: flat array} after ``ticks`` ticks, as a Run."""
    entries = ticks // TRACE_EVERY + 1
    wrench = {k: values[k].astype(np.float64).reshape(-1, 6)[:entries] if k in values
              else None for k in OBSERVED}
    return Run(values["loop_trace"].astype(np.float64).reshape(-1, 7)[:entries],
               values["loop_x0"].astype(np.float64),
               values["loop_tank"].astype(np.float64)[:entries],
               values["loop_k"].astype(np.float64)[:entries], values["loop_law_status"][:ticks],
               values["loop_plant_status"][:ticks], f_ext=wrench["loop_f_ext"],
               f_env=wrench["loop_f_env"])


def names(emulator):
    """The loop's arrays this firmware has: TRACE, and OBSERVED in the observer build."""
    return TRACE + tuple(k for k in OBSERVED if k in emulator.data)


def read_loop(emulator):
    """{name: flat array} of the loop's arrays in the emulated core's RAM."""
    return {name: emulator.read(name, np.int32 if "status" in name else np.float32)
            for name in names(emulator)}


def on_core(emulator, ticks):
    """loop_init, then ``ticks`` measured ticks on the emulated core; a :class:`Run`, with
    ``law`` the measured :class:`~impgen.firmware.Call` of ur5_nonlinear_step at the start
    (on a copy of the state loop_init set up)."""
    if emulator.call("loop_init", result="int").value != 0:
        raise RuntimeError("loop_init: ur5_nonlinear_step_init or the endpoint failed")
    plant = emulator.read("loop_plant", np.float32)
    state = emulator.read("loop_state", np.float32).copy()
    zeros = np.zeros(6, np.float32)
    outputs = [zeros.copy() for _ in range(3 if "loop_f_ext" in emulator.data else 1)]
    law = emulator.call(f"{NAME}_step", state, np.array([1e-3], np.float32), plant[:6],
                        plant[6:], emulator.read("loop_x0", np.float32), zeros, zeros,
                        np.ones(1, np.float32), *outputs, result="int", measure=True)
    calls = [emulator.call("tick", measure=True) for _ in range(ticks)]
    run = _cut(read_loop(emulator), ticks)
    run.instructions = np.array([c.instructions for c in calls])
    run.stack = max(c.stack for c in calls)
    run.law = law
    return run


def on_host(lib_path, ticks, lengths):
    """loop_init, then ``ticks`` ticks of the double build on the host; a :class:`Run`.
    ``lengths`` {name: elements} of the loop's arrays (the firmware's: the same source, the
    names it has)."""
    lib = ctypes.CDLL(str(lib_path))
    lib.loop_init.restype = ctypes.c_int
    lib.tick.restype = None
    if lib.loop_init() != 0:
        raise RuntimeError("loop_init: ur5_nonlinear_step_init or the endpoint failed")
    for _ in range(ticks):
        lib.tick()
    values = {}
    for name in lengths:
        ctype = ctypes.c_int if "status" in name else ctypes.c_double
        values[name] = np.ctypeslib.as_array((ctype * lengths[name]).in_dll(lib, name)).copy()
    return _cut(values, ticks)


def lengths(emulator):
    """{name: elements} of the loop's arrays in the firmware (4-byte floats and ints)."""
    return {name: emulator.data[name][1] // 4 for name in names(emulator)}


def rotation_angle(a, b):
    """Angle (rad) of the rotation between unit quaternions (w, x, y, z), rows of ``a``, ``b``."""
    wa, va, wb, vb = a[..., 0], a[..., 1:], b[..., 0], b[..., 1:]
    v = wa[..., None] * vb - wb[..., None] * va - np.cross(va, vb)
    w = wa * wb + np.sum(va * vb, axis=-1)
    return 2 * np.arctan2(np.linalg.norm(v, axis=-1), np.abs(w))


def pose_distance(a, b):
    """(position distance m, rotation angle rad) between poses, rows of ``a`` and ``b``."""
    return np.linalg.norm(a[..., :3] - b[..., :3], axis=-1), rotation_angle(a[..., 3:], b[..., 3:])


def faults(run):
    """Ticks whose step status is not one that returns the law's torque (OK, TANK_LIMITED,
    RATE_LIMITED) or whose plant status is not OK."""
    law = ~np.isin(run.law_status, (OK, TANK_LIMITED, RATE_LIMITED))
    return int(np.count_nonzero(law | (run.plant_status != OK)))


def _tank_lines(core, host):
    """The tank and the applied k_scale every 100 ms, and the float's difference."""
    every = 100 // TRACE_EVERY
    entries = range(0, len(core.tank), every)
    return [f"tank T [J] every 0.1 s: " + " ".join(f"{core.tank[i]:.3f}" for i in entries),
            f"k_scale applied:        " + " ".join(f"{core.k[i]:.3f}" for i in entries),
            f"ticks TANK_LIMITED {np.count_nonzero(core.law_status == TANK_LIMITED)}, "
            f"RATE_LIMITED {np.count_nonzero(core.law_status == RATE_LIMITED)} on the core "
            f"({np.count_nonzero(host.law_status == TANK_LIMITED)}, "
            f"{np.count_nonzero(host.law_status == RATE_LIMITED)} on the host); tank, float "
            f"against double: {np.max(np.abs(core.tank - host.tank)):.2e} J (bound "
            f"{TANK_BOUND:.0e})"]


def _vector(v):
    return "[" + ", ".join(f"{x:.4g}" for x in v) + "]"


def observer_errors(run):
    """(f_ext at the push's end, the push there, |f_ext − F| / |F| there, the largest
    |f_ext| before the push, the largest 0.1 s after it) of an observer build's run."""
    end, before = PUSH_TO // TRACE_EVERY, PUSH_FROM // TRACE_EVERY
    after = (PUSH_TO + 100) // TRACE_EVERY
    F = run.f_env[end]
    quiet = np.linalg.norm(run.f_ext, axis=1)
    return (run.f_ext[end], F, np.linalg.norm(run.f_ext[end] - F) / np.linalg.norm(F),
            quiet[:before + 1].max(), quiet[after:].max() if after < len(quiet) else np.nan)


def _observer_lines(core, host):
    f, F, err, quiet, settled = observer_errors(core)
    fh, _, err_h, quiet_h, settled_h = observer_errors(host)
    return [f"momentum observer (K_O {GAIN:g} /s, not fed: no force sensor): the plant's tool "
            f"pushed with {_vector(F)} N, N*m from {PUSH_FROM / 1000:g} s to "
            f"{PUSH_TO / 1000:g} s",
            f"f_ext at {PUSH_TO / 1000:g} s: {_vector(f)} on the core ({100 * err:.3g} % of "
            f"|F|), {_vector(fh)} on the host ({100 * err_h:.3g} %); bound "
            f"{100 * PUSH_BOUND:g} %",
            f"|f_ext| with no push: up to {quiet:.3g} before it (the arm moving, the "
            f"stiffness switched) on the core, {quiet_h:.3g} on the host; from 0.1 s after "
            f"it {settled:.3g} and {settled_h:.3g} (the first-order decay: "
            f"exp(-{0.1 * GAIN:g})·|F| = {np.exp(-0.1 * GAIN) * np.linalg.norm(F):.3g})"]


def run_loop(firmware, lib, ticks):
    """Run ``firmware`` on the emulated core and ``lib`` on the host, print what they did;
    True when every check passed."""
    t0 = time.perf_counter()
    emulator = Emulator(firmware)
    core = on_core(emulator, ticks)
    t1 = time.perf_counter()
    whole = emulator.call("run", result="int", measure=True)
    same = np.array_equal(_cut(read_loop(emulator), ticks).trace, core.trace)
    host = on_host(lib, ticks, lengths(emulator))
    dev_p, dev_r = pose_distance(core.trace, host.trace)
    err_p, err_r = pose_distance(core.trace, core.x0)
    bad, bad_host = faults(core), faults(host)
    n = core.instructions
    print(f"{firmware.elf.name} ({os.path.relpath(firmware.elf.parent)}): M4F, single precision, "
          f"libm calls: {sorted(firmware.libm) or 'none'}, "
          f"run-time helpers: {sorted(firmware.helpers) or 'none'}")
    print(f"{ticks} ticks at 1 kHz (simulated plant: RK4, 4 steps per tick), emulated in "
          f"{t1 - t0:.1f} s")
    print(f"instructions per tick: median {np.median(n):,.0f}, max {n.max():,}, "
          f"stack {core.stack} B;"
          f" {NAME}_step alone {core.law.instructions:,} and {core.law.stack} B "
          f"(the rest is the simulated plant)")
    print(f"whole run(): {whole.instructions:,} instructions, {whole.stack} B of stack; "
          f"same trace as tick by tick: {same}")
    print(f"faults (statuses other than OK, TANK_LIMITED, RATE_LIMITED): {bad} on the core, "
          f"{bad_host} on the host")
    print("\n".join(_tank_lines(core, host)))
    print(f"end-point error against X0: start {1e3 * err_p[0]:.1f} mm, {err_r[0]:.4f} rad; "
          f"at {ticks / 1000:g} s {1e3 * err_p[-1]:.3f} mm, {err_r[-1]:.5f} rad")
    print(f"M4F (float) against host (double), max over {len(dev_p)} trace samples: "
          f"{dev_p.max():.2e} m (bound {POSITION_BOUND:.0e}), {dev_r.max():.2e} rad "
          f"(bound {ORIENTATION_BOUND:.0e})")
    ok = (bad == 0 and bad_host == 0 and core.law.value in (OK, RATE_LIMITED) and same
          and whole.value == 0 and dev_p.max() <= POSITION_BOUND
          and dev_r.max() <= ORIENTATION_BOUND
          and np.max(np.abs(core.tank - host.tank)) <= TANK_BOUND)
    if core.f_ext is not None:
        print("\n".join(_observer_lines(core, host)))
        ok = ok and max(observer_errors(core)[2], observer_errors(host)[2]) <= PUSH_BOUND
    return ok


def main(out_dir=ROOT / "build" / "firmware", ticks=1000):
    t0 = time.perf_counter()
    builds = build(out_dir), build(out_dir, observer=True)
    print(f"builds: {time.perf_counter() - t0:.1f} s")
    ok = run_loop(*builds[0], ticks)
    print(f"\nThe same loop on {NAME} with a momentum observer, and a push on the tool:")
    ok = run_loop(*builds[1], ticks) and ok
    print("OK" if ok else "FAILED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
