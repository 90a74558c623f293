"""Reading a spec's ``stages:``, what the stateful step ``<name>_step`` adds around the
impedance law (docs/spec.md, "Stages"): the energy tank, the torque-rate limit, the command
filter, the largest dt and the momentum observer, each checked where it sits (file, line,
key)."""

from .description import GAIN_MAX, Nonlinear, Observer, Stages, Tank
from .yamlsrc import Seq

__all__ = ["stages", "summary", "ENERGY_MAX", "TIME_MAX"]

ENERGY_MAX = 1e9  # J: the tank's bounds (a 1 kg mass at 45 km/s)
TIME_MAX = 1e3  # s: the filter's time constant and max_dt

_KEYS = ("energy_tank", "torque_rate_limit", "command_filter", "max_dt", "observer")


def _tank(at):
    value = at.mapping({"initial", "min", "max"}, required=("initial", "min", "max"))
    got = {k: at.child(value, k).number(lo=0.0, limit=ENERGY_MAX) for k in value}
    if not got["min"] < got["max"]:
        raise at.child(value, "max").error(f"max ({got['max']:g} J) must be greater than "
                                           f"min ({got['min']:g} J)")
    if not got["min"] <= got["initial"] <= got["max"]:
        raise at.child(value, "initial").error(
            f"initial ({got['initial']:g} J) must lie in [min, max] = [{got['min']:g}, "
            f"{got['max']:g}] J")
    return Tank(got["initial"], got["min"], got["max"])


def _rates(at, joints):
    """One number for every joint, or a list of one per joint; each > 0 (a torque rate,
    N·m/s or N/s; the observer's gain, 1/s)."""
    value = at.value()
    if not isinstance(value, Seq):
        return (at.number(lo=0.0, lo_open=True, limit=GAIN_MAX),) * len(joints)
    if len(value) != len(joints):
        raise at.error(f"expected a number or a list of {len(joints)} numbers (one per joint: "
                       f"{', '.join(j.name for j in joints)}), got a list of {len(value)}")
    return tuple(at.child(value, i).number(lo=0.0, lo_open=True, limit=GAIN_MAX)
                 for i in range(len(joints)))


def _observer(at, joints):
    """The momentum observer ``{gain: K_O, feed: false}`` (gain in 1/s, required)."""
    value = at.mapping({"gain", "feed"}, required=("gain",))
    gain = _rates(at.child(value, "gain"), joints)
    feed = at.child(value, "feed").boolean() if "feed" in value else False
    return Observer(gain, feed)


def stages(at, joints, impedance, laws):
    """The :class:`~impgen.spec.description.Stages` at ``at``, for an arm with ``joints``
    whose desired behaviour is ``impedance`` and whose laws are ``laws``. The step wraps
    the impedance law, so a spec without it is refused; so is an energy tank beside a
    force-form K or B, which has no potential (or dissipation) to meter."""
    value = at.mapping(set(_KEYS))
    if "impedance" not in laws:
        raise at.error("stages wrap the impedance law, which this spec does not generate "
                       "(list 'impedance' under 'laws' and give M)")
    tank = _tank(at.child(value, "energy_tank")) if "energy_tank" in value else None
    if tank is not None:
        for key, what in (("K", "no potential P(e; c), so the energy a change of its "
                                "commands adds cannot be computed"),
                          ("B", "no dissipation function, so what the damper dissipates "
                                "cannot be bounded from below to refill the tank")):
            gain = getattr(impedance, key)
            if isinstance(gain, Nonlinear) and gain.kind == "force":
                raise at.child(value, "energy_tank").error(
                    f"energy_tank cannot meter a force-form {key}: it has {what}; give {key} "
                    f"as a {'potential' if key == 'K' else 'dissipation or a matrix'} "
                    "(docs/spec.md, Nonlinear impedance), or leave energy_tank out")
    rates = _rates(at.child(value, "torque_rate_limit"), joints) if (
        "torque_rate_limit" in value) else None
    times = {k: at.child(value, k).number(lo=0.0, lo_open=True, limit=TIME_MAX)
             for k in ("command_filter", "max_dt") if k in value}
    observer = _observer(at.child(value, "observer"), joints) if "observer" in value else None
    return Stages(tank, rates, times.get("command_filter"), times.get("max_dt"), observer)


def summary(spec):
    """One line on a spec's stages, for ``impgen check``: each stage with its numbers, and
    what refills the tank."""
    st, parts = spec.stages, []
    if st.command_filter is not None:
        parts.append(f"command filter {st.command_filter:g} s")
    if st.energy_tank is not None:
        t = st.energy_tank
        B = spec.impedance.B
        refill = ("no refill (a dissipation-form B)" if isinstance(B, Nonlinear)
                  and B.kind == "dissipation" else "refilled by the damper")
        parts.append(f"energy tank {t.initial:g} J in [{t.low:g}, {t.high:g}] J, {refill}")
    if st.torque_rate_limit is not None:
        rates = sorted({(r, j.type.units[3]) for r, j in zip(st.torque_rate_limit, spec.joints)})
        parts.append("torque rate limit " + ", ".join(f"{r:g} {u}/s" for r, u in rates))
    if st.max_dt is not None:
        parts.append(f"max_dt {st.max_dt:g} s")
    if st.observer is not None:
        gains = sorted(set(st.observer.gain))
        parts.append("momentum observer K_O " + ", ".join(f"{k:g}" for k in gains) + " 1/s"
                     + (", its f_ext fed to the law as F_int" if st.observer.feed else ""))
    return ", ".join(parts) or "no stages (the state and the dt check only)"
