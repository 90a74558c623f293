"""impgen: Hogan impedance-control laws compiled from an arm spec to verified C99."""

from .errors import BuildError, ImpgenError, SpecError, StatusError
from .pipeline import check, compile_spec
from .runtime.controller import Controller, load
from .runtime.stepper import Stepper
from .version import __version__

__all__ = ["__version__", "BuildError", "ImpgenError", "SpecError", "StatusError", "check",
           "compile_spec", "Controller", "Stepper", "load"]
