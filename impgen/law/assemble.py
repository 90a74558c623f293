"""Every generated function of a spec, built from the registry
(:data:`impgen.contracts.FUNCTIONS`): for each frame the Jacobian may be expressed in, one
:class:`~impgen.law.setting.Setting` and each entry's builder; per function, the cheapest
frame is kept."""

import dataclasses

import casadi as cs

from .. import progress
from ..contracts import REGISTRY
from ..arm.kinematics import Arm
from ..spec import sampling
from . import (blocks, choice, impedance, arm_functions as plant, stiffness)  # noqa: F401  (each registers its builders)
from .forces import Forces
from .setting import Setting, arguments

__all__ = ["HOLD_RATE", "build_laws", "hold_damping"]

# Default hold damping rate (1/s): D_jj = HOLD_RATE·I_jj(q_nominal), see hold_damping.
HOLD_RATE = 10.0


def build_laws(spec, model, frames=None):
    """The laws ``spec.laws`` asks for, then the other functions ``spec.functions`` asks
    for, both in registry order, as :class:`~impgen.law.Law` objects, each at the
    cheapest of the candidate Jacobian frames; ``frames`` ({name: frame}) builds each at
    the frame given instead (the shadow build of :mod:`impgen.codegen.provenance`, which
    must pair the same instructions)."""
    sym, gain_in, docs = arguments(spec, model)
    D = hold_damping(spec, model)
    entries = [REGISTRY[name] for name in spec.laws + spec.functions]
    forces = Forces(spec, sym)  # the expressions parsed once, for every frame
    tries = [(entry, frame) for frame in _candidate_frames(model) for entry in entries
             if frames is None or frames[entry.name] == frame]
    settings, best = {}, {}
    with progress.phase("build the laws", len(tries), "functions") as shown:
        for i, (entry, frame) in enumerate(tries, 1):
            if frame not in settings:
                settings[frame] = Setting(spec, model, Arm(model, sym["q"], frame), sym,
                                          gain_in, docs, D, forces)
            fn = dataclasses.replace(entry.build(settings[frame]), frame=frame)
            if entry.name not in best or fn.cost < best[entry.name].cost:
                best[entry.name] = fn
            shown.update(i)
    return [best[entry.name] for entry in entries]


def _candidate_frames(model):
    """Frames tried for the Jacobian: the base and every link (n ≤ 6 here: the arm is
    square); the cheapest law wins. Link-relative poses leave structural zeros in J, the
    more so near the chain's middle, which both the law and the LU kernel skip."""
    if model.m < model.n:  # the redundant singularity measure is defined on the base-frame J
        return [-1]
    return [-1] + list(range(model.n))


def hold_damping(spec, model):
    """D (n numbers, N·m·s/rad or N·s/m per joint) of the safe hold S(q) − D·qd.

    The spec's ``hold_damping``, else D_jj = HOLD_RATE·I_jj(q_nom), rounded to three
    significant digits, with q_nom the middle of each joint's range
    (:func:`impgen.spec.sampling.middle`): joint j moving alone under the hold then slows as
    exp(−HOLD_RATE·t), a time constant of 0.1 s (docs/spec.md). I(q_nom) is evaluated
    with CasADi's scalar arithmetic (no BLAS) and the rounding keeps the constants the
    same on every machine.
    """
    if spec.hold_damping is not None:
        return tuple(float(d) for d in spec.hold_damping)
    q_nom = sampling.middle(spec)
    q = cs.SX.sym("q", model.n)
    inertia = cs.Function("I", [q], [choice.inertia(Arm(model, q))])(q_nom)
    return tuple(float(f"{HOLD_RATE * float(inertia[j, j]):.3g}") for j in range(model.n))
