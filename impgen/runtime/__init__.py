"""Compiling generated C with the host's C compiler into impgen's cache (:mod:`.compiler`)
and loading it through ctypes (:mod:`.controller`: :func:`load`, :class:`Controller`)."""

from .controller import Controller, load

__all__ = ["Controller", "load"]
