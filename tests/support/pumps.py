"""Spec variants for the pump (tests/sim/test_sim_pump.py, ``make bench-tank``): lightly damped
targets with a commanded stiffness and stages, with and without the energy tank.

- ``planar2``: specs/planar2.yaml with a command k scaling its spring, P = k·200·|e|²
  (400·k N/m, k in [0.25, 4]), M = 1.5 kg and B = 1 N·s/m (damping ratio 0.02 at k = 1),
  a tank {initial 0.5, min 0.05, max 1} J and a 5 ms command filter.
- ``ur5``: specs/ur5_nonlinear.yaml (its quartic spring, k_scale in [0.1, 2], its stages:
  tank, 1000 N·m/s rate limit, 50 ms filter) with a tenth of its damping, B = 8 N·s/m and
  0.4 N·m·s/rad (damping ratios 0.04 to 0.13 at k_scale = 1): the shipped B = 80 damps a
  swing too much to pump.

``write(folder, name, tank=True, default=None)`` writes one into ``folder``; without the tank
the stages keep the rest; ``default`` replaces the command's default (step_init's k or
k_scale: the run with constant commands at that value from the start)."""

from .specs import variant

_P2_IMPEDANCE = "impedance:\n  M: 1.5     # kg\n  B: 20.0    # N·s/m\n  K: 400.0   # N/m\n"
_UR5_B = "  B: [80.0, 80.0, 80.0, 4.0, 4.0, 4.0]        # N·s/m x3, N·m·s/rad x3\n"
_UR5_K = "  k_scale: {default: 1.0, min: 0.1, max: 2.0}  # stiffness scale, 1\n"
_UR5_TANK = "  energy_tank: {initial: 2.0, min: 0.1, max: 5.0}  # J\n"

TANKS = {"planar2": (0.5, 0.05, 1.0), "ur5": (2.0, 0.1, 5.0)}  # initial, min, max (J)
RANGES = {"planar2": (0.25, 4.0), "ur5": (0.1, 2.0)}  # the pumped command's min, max


def write(folder, name, tank=True, default=None):
    """Write variant ``name`` ("planar2" or "ur5") into ``folder`` (support.specs.variant),
    its command's default ``default`` (None: kept, 1); returns its path."""
    spec = f"pump_{name}" + ("" if tank else "_no_tank") + (
        "" if default is None else f"_default_{default:g}".replace(".", "_"))
    low, high = RANGES[name]
    k = f"{{default: {1.0 if default is None else float(default)!r}, min: {low!r}, max: {high!r}}}"
    if name == "planar2":
        lines = ["stages:"]
        if tank:
            lines.append("  energy_tank: {initial: %r, min: %r, max: %r}" % TANKS["planar2"])
        return variant(folder, "planar2", spec, [(_P2_IMPEDANCE, (
            f"commands:\n  k: {k}\n"
            "impedance:\n  M: 1.5\n  B: 1.0\n  K: {potential: \"k*200*(e[0]**2 + e[1]**2)\"}\n"))],
            append="\n".join(lines + ["  command_filter: 0.005", "  max_dt: 0.01", ""]))
    return variant(folder, "ur5_nonlinear", spec,
                   [(_UR5_B, "  B: [8.0, 8.0, 8.0, 0.4, 0.4, 0.4]\n"),
                    (_UR5_K, f"  k_scale: {k}  # stiffness scale, 1\n")]
                   + ([] if tank else [(_UR5_TANK, "")]))
