"""Compile generated C with the system C compiler (``$CC``, default ``cc``)."""

import hashlib
import os
import shutil
import subprocess
from pathlib import Path

from .. import progress
from ..errors import BuildError

__all__ = ["CFLAGS", "cache_dir", "compile_shared", "compile_program"]

CFLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "-Werror")


def cache_dir():
    """impgen's cache folder: ``$XDG_CACHE_HOME/impgen``, else ``~/.cache/impgen``.

    It holds the shared libraries built from generated C and the folders compiled from spec
    files by :func:`impgen.load`; deleting it only costs a rebuild.
    """
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "impgen"


def _cc():
    cc = os.environ.get("CC", "cc")
    if shutil.which(cc) is None:
        raise BuildError(f"C compiler {cc!r} not found; install gcc or set CC")
    return cc


def _run(cmd):
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise BuildError(f"{' '.join(map(str, cmd))} failed:\n{proc.stderr.strip()}")
    return proc


def compile_shared(source, out_dir=None, extra_flags=()):
    """Build ``source`` (a .c file) into a shared library; returns its path.

    The library goes to ``out_dir`` (default: ``lib/`` in :func:`cache_dir`, so that a
    committed or read-only folder of generated C is never written to; pass
    ``source.parent / ".build"`` to keep it beside the source) under a name keyed by the
    source's hash and flags, so an unchanged source is not rebuilt.
    """
    source = Path(source)
    flags = [*CFLAGS, "-fPIC", "-shared", *extra_flags]
    digest = hashlib.sha256(source.read_bytes() + " ".join(flags).encode()).hexdigest()[:16]
    out_dir = Path(out_dir) if out_dir else cache_dir() / "lib"
    out_dir.mkdir(parents=True, exist_ok=True)
    lib = out_dir / f"lib{source.stem}-{digest}.so"
    if not lib.exists():
        tmp = lib.with_suffix(f".{os.getpid()}.tmp")
        with progress.phase(f"cc {source.name}"):
            _run([_cc(), *flags, "-o", str(tmp), str(source), "-lm"])
        os.replace(tmp, lib)
    return lib


def compile_program(sources, output, include_dirs=(), extra_flags=()):
    """Build an executable from C ``sources``; returns its path."""
    cmd = [_cc(), *CFLAGS, *extra_flags, *[f"-I{d}" for d in include_dirs], "-o", str(output),
           *map(str, sources), "-lm"]
    _run(cmd)
    return Path(output)
