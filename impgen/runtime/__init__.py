"""Compiling generated C with the host's C compiler into impgen's cache (:mod:`.compiler`)
and loading it through ctypes (:mod:`.controller`: :func:`load`, :class:`Controller`; the
stateful step: :mod:`.stepper`, :class:`Stepper`)."""

from .controller import Controller, load
from .stepper import Stepper

__all__ = ["Controller", "Stepper", "load"]
