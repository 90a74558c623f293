"""Exceptions raised by impgen: one module, each class subclassing a builtin."""

__all__ = ["ImpgenError", "SpecError", "SpecWarning", "BuildError", "EmulatorError",
           "StatusError"]


class ImpgenError(Exception):
    """Base class of every error impgen raises on purpose."""


class SpecError(ImpgenError, ValueError):
    """A spec (YAML or URDF) that is malformed or physically invalid.

    ``file``, ``line`` (1-based, or None) and ``key`` (a dotted path such as
    ``joints[1].link.mass``) locate the problem; ``str()`` gives all three.
    """

    def __init__(self, message, file=None, line=None, key=None):
        self.message, self.file, self.line, self.key = message, file, line, key
        super().__init__(str(self))

    def __str__(self):
        where = str(self.file or "<spec>")
        if self.line is not None:
            where += f":{self.line}"
        key = f" [{self.key}]" if self.key else ""
        return f"{where}:{key} {self.message}"


class SpecWarning(UserWarning):
    """Something in a spec or URDF that is read in a documented, non-literal way (issued
    with ``warnings.warn_explicit`` at the file and line it concerns)."""


class BuildError(ImpgenError, RuntimeError):
    """The C compiler failed or is missing."""


class EmulatorError(ImpgenError, RuntimeError):
    """Firmware run on the emulated core faulted, did not return, or was called wrongly."""


class StatusError(ImpgenError, RuntimeError):
    """A generated function returned a non-zero status; ``status`` holds it and
    ``outputs`` what the function returned with it (for a law: the safe hold, or zero)."""

    def __init__(self, function, status, meaning):
        self.function, self.status, self.meaning = function, status, meaning
        super().__init__(f"{function} returned status {status}: {meaning}")
