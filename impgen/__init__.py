"""impgen: Hogan impedance-control laws compiled from an arm spec to verified C99."""

__version__ = "0.1.0"

from .errors import BuildError, ImpgenError, SpecError, StatusError  # noqa: E402
from .pipeline import check, compile_spec  # noqa: E402
from .runtime import Controller, load  # noqa: E402

__all__ = ["__version__", "BuildError", "ImpgenError", "SpecError", "StatusError", "check",
           "compile_spec", "Controller", "load"]
