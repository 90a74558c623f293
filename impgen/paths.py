"""Output paths: checked before the work starts, written all or nothing.

A command-line option that names an output file is declared with ``type=OutputFile``;
``impgen``'s top level runs :func:`check_outputs` on the parsed arguments before any
handler, so a bad ``--plot`` or ``--csv`` fails at once with one line instead of after a
long simulation. An output folder is checked by what writes it, once, before its long work
(:func:`impgen.compile_spec` for ``impgen compile -o``). The checks create nothing: they
probe the nearest existing folder with a temporary file that is removed at once.
"""

import os
import tempfile
from pathlib import Path

from .errors import ImpgenError

__all__ = ["OutputFile", "check_output_file", "check_output_dir", "check_outputs",
           "replace_files"]


class OutputFile(str):
    """An argparse ``type``: a file the command will write (checked by :func:`check_outputs`)."""


def _probe(folder, shown):
    """Raise ImpgenError unless a new file can be created in the existing ``folder``."""
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=".impgen-probe-")
    except OSError as exc:
        raise ImpgenError(f"{shown}: cannot write in {folder}: {exc.strerror or exc}") from None
    os.close(fd)
    os.unlink(tmp)


def check_output_file(path):
    """Refuse ``path`` as a file to write when it is a folder, its folder is missing or is a
    file, or the file or its folder refuses writing. Creates and changes nothing."""
    path = Path(path)
    if path.is_dir():
        raise ImpgenError(f"{path}: is a folder, not a file")
    parent = path.parent
    if not parent.is_dir():
        what = "is not a folder" if parent.exists() else "does not exist"
        raise ImpgenError(f"{path}: the folder {parent} {what}")
    if path.exists():
        try:  # opening for append and closing again changes neither content nor times
            with open(path, "ab"):
                pass
        except OSError as exc:
            raise ImpgenError(f"{path}: cannot write: {exc.strerror or exc}") from None
    else:
        _probe(parent, path)


def check_output_dir(path):
    """Refuse ``path`` as an output folder when it is a file, lies under a file, or its
    nearest existing folder refuses new files. Creates nothing; returns ``path`` as a Path."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ImpgenError(f"{path}: exists and is not a folder")
    existing = path
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise ImpgenError(f"{path}: {existing} is a file, not a folder")
    _probe(existing, path)
    return path


def check_outputs(args):
    """Check every :class:`OutputFile` value of parsed ``args``."""
    for value in vars(args).values():
        if isinstance(value, OutputFile):
            check_output_file(value)


def replace_files(files):
    """Write ``files`` ({path: text}, UTF-8) all or nothing: each text goes to a temporary
    file beside its target first, and only when every one is written are they renamed over
    the targets (each rename atomic). On failure the temporaries are removed and no target
    has changed. A lone surrogate (from a file name that is not UTF-8) is written as a
    backslash escape. Returns the target paths in the given order."""
    temps = []
    try:
        for path, text in files.items():
            path = Path(path)
            fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
            temps.append((tmp, path))
            with os.fdopen(fd, "w", encoding="utf-8", errors="backslashreplace",
                           newline="\n") as fh:
                fh.write(text)
            os.chmod(tmp, 0o644)
        for tmp, path in temps:
            os.replace(tmp, path)
    except BaseException:
        for tmp, _ in temps:
            Path(tmp).unlink(missing_ok=True)
        raise
    return [path for _, path in temps]
