"""The state of the stateful step ``<name>_step``: a caller-owned array of the build's
real type, laid out as named fields at fixed offsets (docs/conventions.md, "The stateful
step"), which the header, the manifest and the Python runtime all give the same way."""

from dataclasses import dataclass

import numpy as np

from ..contracts import Task
from ..spec.description import Nonlinear
from . import observer

__all__ = ["Field", "layout", "refill_rows"]


@dataclass(frozen=True)
class Field:
    """One field of the state: ``name``, ``offset`` (numbers from the start), ``shape``,
    ``unit`` and meaning."""

    name: str
    offset: int
    shape: tuple
    unit: str
    doc: str

    @property
    def size(self):
        return int(np.prod(self.shape))


def refill_rows(spec):
    """(numbers of X the refill measures, numbers of V0 it subtracts), or None where the
    damper cannot refill the tank: the task's linear rows (x, y, z), and for planar_pose
    also the tool angle as (cos, sin) and its rate. Without a tank, or with a B given as
    a dissipation function (whose dissipation the law cannot bound from below), None."""
    stages = spec.stages
    if stages is None or stages.energy_tank is None:
        return None
    B = spec.impedance.B
    if isinstance(B, Nonlinear) and B.kind != "matrix":
        return None
    task = spec.task
    if task is Task.PLANAR_POSE:
        return 4, 3
    return task.linear, task.linear


def layout(spec, model, params, tau_unit):
    """The state's fields, in order, for a step whose law reads the run-time ``params``
    (names among "c", "M", "B", "K"), its torque in ``tau_unit``: ``ready``, ``tau``, the applied parameters, the tank
    (``tank_energy`` and the last step's account, ``energy``, ``energy_change``,
    ``refill``), the momentum observer's (:func:`.observer.fields`) and what the refill
    measures from (``x_valid``, ``x_last``, ``v0_last``)."""
    n, m, task = model.n, model.m, model.task
    units = task.units()
    specs = [("ready", (1,), "1", "1 once step_init has set the state up; 0 after a "
                                  "failed step_init (the step returns BAD_STATE)"),
             ("tau", (n,), tau_unit, "the torque the last step returned (the rate limit's "
                                     "start), base to tip")]
    docs = {"c": ("commands c applied by the last step, after the filter and the tank, in "
                  "the spec's order", "as declared"),
            "M": ("run-time M applied by the last step, row-major", units["M"]),
            "B": ("run-time B applied by the last step, row-major", units["B"]),
            "K": ("run-time K applied by the last step, row-major", units["K"])}
    for key in params:
        shape = (len(spec.commands),) if key == "c" else (m, m)
        specs.append((key, shape, docs[key][1], docs[key][0]))
    if spec.stages.energy_tank is not None:
        specs += [("tank_energy", (1,), "J", "the energy tank T, within [min, max]"),
                  ("energy", (1,), "J", "the target's stored energy H = 1/2 v~'.M.v~ + "
                                        "P(e; c) at the last step, with its parameters"),
                  ("energy_change", (1,), "J", "what the last step's parameter change "
                                               "added to H at the measured state, paid "
                                               "from the tank (negative: released into it)"),
                  ("refill", (1,), "J", "what the damper returned to the tank at the last "
                                        "step (a lower bound of its dissipation)")]
    if spec.stages.observer is not None:
        specs += observer.fields(spec, model, tau_unit)
    rows = refill_rows(spec)
    if rows is not None:
        x_doc = ("tool point (x, y) and (cos, sin) of the tool angle" if
                 task is Task.PLANAR_POSE else "tool point position")
        specs += [("x_valid", (1,), "1", "1 when x_last and v0_last are the last step's (the "
                                         "refill measures the motion since); 0 after a step "
                                         "that returned the hold"),
                  ("x_last", (rows[0],), "m, m, 1, 1" if task is Task.PLANAR_POSE else "m",
                   f"{x_doc} at the last step, base frame"),
                  ("v0_last", (rows[1],), ", ".join(units["v"].split(", ")[:rows[1]]),
                   "the v0 of the last step in those rows, base frame")]
    fields, offset = [], 0
    for name, shape, unit, doc in specs:
        fields.append(Field(name, offset, shape, unit, doc))
        offset += int(np.prod(shape))
    return tuple(fields), offset
