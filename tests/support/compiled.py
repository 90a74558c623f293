"""A spec compiled to C and loaded, with what tests compare its functions against: the
laws' CasADi Functions and impgen.verify.reference with the spec's parameters."""

from dataclasses import replace
from functools import cached_property
from pathlib import Path
from types import SimpleNamespace

from impgen import load
from impgen.arm import model as model_mod
from impgen.law import build_laws
from impgen.spec import read as spec_mod, sampling
from impgen.verify import reference as ref

from . import holdref
from .arms import random_gains, random_x0

__all__ = ["ARGS", "Arm", "reference_params"]

ARGS = ("q", "qd", "x0", "v0", "f_int")  # a law's inputs in the reference's order


def reference_params(spec, model, **changes):
    """impgen.verify.reference's ``params`` for ``spec``, as its generated C computes: the
    compile-time M, B, K (None where read at run time), the commands, null space, gravity
    compensation, singular threshold, hold damping (the spec's or the documented default,
    :func:`holdref.damping`) and torque limits; ``changes`` replace any of them."""
    imp = spec.impedance
    return SimpleNamespace(**{
        "M": imp.M, "B": imp.B, "K": imp.K, "runtime": imp.runtime, "commands": spec.commands,
        "null_space": spec.null_space, "gravity_compensation": spec.gravity_compensation,
        "singular_threshold": spec.singular_threshold,
        "hold_damping": holdref.damping(spec, model), "torque_limits": spec.torque_limits,
        **changes})


class Arm:
    """The spec at ``path`` and ``c``, its loaded C (a Controller; :meth:`compiled` makes
    one), with ``spec``, ``model``, ``laws`` (the laws' CasADi Functions, built on first
    use) and ``name`` (the spec's, unless given)."""

    def __init__(self, path, c, name=None):
        self.path = Path(path)
        self.spec = spec_mod.load(self.path)
        self.model = model_mod.build(self.spec)
        self.c = c
        self.name = name or self.spec.name

    @classmethod
    def compiled(cls, path, out_dir, precision=None, **options):
        """The spec at ``path`` compiled into ``out_dir`` (``precision``: the spec's if
        None) and loaded."""
        return cls(path, load(path, out_dir=out_dir, precision=precision), **options)

    @cached_property
    def laws(self):
        """{law: Law}: the laws alone (``functions: []``; the other functions are checked
        in C)."""
        alone = replace(self.spec, functions=())
        return {law.name: law for law in build_laws(alone, self.model)}

    def call(self, function, inputs):
        """(outputs..., status) of the C ``function``, its inputs taken by name from the
        dict ``inputs``."""
        fn = self.c.functions[function]
        return fn.call(**{a["name"]: inputs[a["name"]] for a in fn.inputs})

    def casadi(self, law, inputs):
        """(tau, status) of the CasADi ``law`` at ``inputs`` (a dict, by name)."""
        return self.laws[law].evaluate(**inputs)

    def params(self, inputs=None, **changes):
        """:func:`reference_params` of the spec with the run-time M, B, K of ``inputs`` (a
        dict, as :meth:`inputs` draws) and ``changes``."""
        gains = {k: inputs[k] for k in self.spec.impedance.runtime} if inputs else {}
        return reference_params(self.spec, self.model, **{**gains, **changes})

    def reference(self, law, inputs, **changes):
        """(tau, status) of impgen.verify.reference's ``law`` at ``inputs``, with
        :meth:`params` ``(inputs, **changes)``."""
        return getattr(ref, law)(self.model, self.params(inputs, **changes),
                                 *(inputs[k] for k in ARGS), c=inputs.get("c"))

    def inputs(self, rng, q, qd):
        """The inputs of every function at (q, qd): x0 near X(q) (:func:`random_x0`), the
        run-time M, B, K the spec reads (:func:`random_gains`), v0 and f_int standard
        normal, and c uniform in the commands' ranges (impgen.spec.sampling)."""
        md = self.model
        values = {"q": q, "qd": qd, "x0": random_x0(rng, md.task, ref.task_x(md, q))}
        runtime = self.spec.impedance.runtime
        if runtime:
            values.update((k, v) for k, v in zip("MBK", random_gains(rng, md.m)) if k in runtime)
        values.update(v0=rng.normal(size=md.m), f_int=rng.normal(size=md.m),
                      c=sampling.random_commands(self.spec, rng))
        return values
