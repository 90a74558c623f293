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
STATE_SIZE = 19  # ur5_nonlinear's UR5_NONLINEAR_STATE_SIZE (the manifest's state.size)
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


def build(out_dir):
    """The single build, the M4F firmware and the host library, under ``out_dir``;
    returns (Firmware, path of the host shared library)."""
    out_dir = Path(out_dir)
    single = out_dir / "ur5f"
    compile_spec(SPEC, single, precision="single")
    firmware = cross_compile([SOURCE, single / f"{NAME}.c"], "m4f", out_dir,
                             include_dirs=[single], flags=CROSS_FLAGS, name="ur5_m4f")
    lib = compile_program([SOURCE, DOUBLE / f"{NAME}.c"], out_dir / "libur5_loop.so",
                          include_dirs=[DOUBLE], extra_flags=(*HOST_FLAGS, "-fPIC", "-shared"))
    return firmware, lib


def _cut(values, ticks):
    """The recorded part of ``values`` {name: flat array} after ``ticks`` ticks, as a Run."""
    entries = ticks // TRACE_EVERY + 1
    return Run(values["loop_trace"].astype(np.float64).reshape(-1, 7)[:entries],
               values["loop_x0"].astype(np.float64),
               values["loop_tank"].astype(np.float64)[:entries],
               values["loop_k"].astype(np.float64)[:entries], values["loop_law_status"][:ticks],
               values["loop_plant_status"][:ticks])


def read_loop(emulator):
    """{name: flat array} of the loop's arrays in the emulated core's RAM."""
    return {name: emulator.read(name, np.int32 if "status" in name else np.float32)
            for name in TRACE}


def on_core(emulator, ticks):
    """loop_init, then ``ticks`` measured ticks on the emulated core; a :class:`Run`, with
    ``law`` the measured :class:`~impgen.firmware.Call` of ur5_nonlinear_step at the start
    (on a copy of the state loop_init set up)."""
    if emulator.call("loop_init", result="int").value != 0:
        raise RuntimeError("loop_init: ur5_nonlinear_step_init or the endpoint failed")
    plant = emulator.read("loop_plant", np.float32)
    state = emulator.read("loop_state", np.float32)[:STATE_SIZE].copy()
    zeros = np.zeros(6, np.float32)
    law = emulator.call(f"{NAME}_step", state, np.array([1e-3], np.float32), plant[:6],
                        plant[6:], emulator.read("loop_x0", np.float32), zeros, zeros,
                        np.ones(1, np.float32), zeros.copy(), result="int", measure=True)
    calls = [emulator.call("tick", measure=True) for _ in range(ticks)]
    run = _cut(read_loop(emulator), ticks)
    run.instructions = np.array([c.instructions for c in calls])
    run.stack = max(c.stack for c in calls)
    run.law = law
    return run


def on_host(lib_path, ticks, lengths):
    """loop_init, then ``ticks`` ticks of the double build on the host; a :class:`Run`.
    ``lengths`` {name: elements} of the loop's arrays (the firmware's: the same source)."""
    lib = ctypes.CDLL(str(lib_path))
    lib.loop_init.restype = ctypes.c_int
    lib.tick.restype = None
    if lib.loop_init() != 0:
        raise RuntimeError("loop_init: ur5_nonlinear_step_init or the endpoint failed")
    for _ in range(ticks):
        lib.tick()
    values = {}
    for name in TRACE:
        ctype = ctypes.c_int if "status" in name else ctypes.c_double
        values[name] = np.ctypeslib.as_array((ctype * lengths[name]).in_dll(lib, name)).copy()
    return _cut(values, ticks)


def lengths(emulator):
    """{name: elements} of the loop's arrays in the firmware (4-byte floats and ints)."""
    return {name: emulator.data[name][1] // 4 for name in TRACE}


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


def main(out_dir=ROOT / "build" / "firmware", ticks=1000):
    t0 = time.perf_counter()
    firmware, lib = build(out_dir)
    emulator = Emulator(firmware)
    t1 = time.perf_counter()
    core = on_core(emulator, ticks)
    t2 = time.perf_counter()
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
          f"{t2 - t1:.1f} s (builds {t1 - t0:.1f} s)")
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
    print("OK" if ok else "FAILED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
