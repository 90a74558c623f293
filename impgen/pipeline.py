"""spec → model → checks → laws → generated files: the steps behind ``impgen check`` and
``impgen compile``, one named call each (read → model → checks → build laws → render →
write). A spec is read once, by :func:`read`, and passed on as a :class:`Spec`."""

import dataclasses
from pathlib import Path

from . import checks, codegen, paths, progress
from .arm import model as arm_model
from .contracts import Precision
from .law import build_laws
from .law.step import build_step
from .spec import Spec, load

__all__ = ["read", "checked_model", "validate", "check", "compile_spec", "default_out_dir"]


def read(source, precision=None):
    """The :class:`Spec` of ``source``: a Spec as it is, a path read (and validated as far
    as reading goes) by :func:`impgen.spec.load`; ``precision`` (a
    :class:`~impgen.contracts.Precision` or its name) replaces the spec's own."""
    spec = source if isinstance(source, Spec) else load(source)
    if precision is not None:
        spec = dataclasses.replace(spec, precision=Precision(precision))
    return spec


def checked_model(source):
    """(spec, model) of ``source`` (a Spec or a path) with the checks of the model
    (:func:`impgen.checks.check_model`), without building the laws: for tools that use
    only the model, such as ``impgen analyze``. Raises SpecError."""
    spec = read(source)
    model = arm_model.build(spec)
    checks.check_model(spec, model)
    return spec, model


def validate(source, precision=None):
    """(spec, model, laws, step) of ``source`` (a Spec or a path), every check passed:
    the laws and, with ``stages``, the stateful step around the impedance law (else None);
    ``precision`` replaces the spec's. Raises SpecError."""
    with progress.phase("read the spec, build the model"):
        spec, model = checked_model(read(source, precision))
    laws = build_laws(spec, model)
    step = build_step(spec, model, laws)
    with progress.phase("check the nominal states"):
        checks.check_laws(spec, model, laws, step)
    return spec, model, laws, step


def check(source):
    """(spec, model) of ``source`` (a Spec or a path), every check passed. Raises SpecError."""
    return validate(source)[:2]


def default_out_dir(spec):
    """``generated/<name>`` next to the spec's ``specs/`` folder, else beside the spec."""
    here = Path(spec.file).resolve().parent
    root = here.parent if here.name == "specs" else here
    return root / "generated" / spec.name


def compile_spec(source, out_dir=None, precision=None):
    """Generate the C, header, manifest, make fragment, CMake file and C++ header of
    ``source`` (a Spec or a spec file's path); returns the list of written files.

    ``out_dir`` defaults to :func:`default_out_dir`; it is checked once, as soon as the spec
    is read and before the long work, and written only once everything is rendered, all or
    nothing (:func:`codegen.write`): a failed compile leaves no folder behind and an
    earlier output unchanged. ``precision`` overrides the spec's ``precision:``.
    """
    shown = source.file if isinstance(source, Spec) else source
    with progress.phase(f"compile {shown}" + (f" ({precision})" if precision else "")):
        spec = read(source, precision)
        out_dir = paths.check_output_dir(out_dir or default_out_dir(spec))
        spec, model, laws, step = validate(spec)
        with progress.phase("generate the C"):
            files = codegen.render(spec, model, laws, step)
        return codegen.write(files, out_dir)
