"""Finding and reading spec and URDF files: a spec's ``urdf:`` value resolved to a file,
regular files only, bounded in size, never blocking, and UTF-8 decoding with the line of
the first bad byte."""

import importlib.metadata
import os
import re
import stat
from pathlib import Path

from ..errors import SpecError

__all__ = ["MAX_FILE_BYTES", "read_source", "read_input", "decode", "resolve"]

MAX_FILE_BYTES = 16 * 2**20  # spec and URDF files: read at most 16 MiB


def read_source(path):
    """The bytes of the regular file at ``path``, at most :data:`MAX_FILE_BYTES`.

    Anything else (a directory, FIFO, device such as /dev/zero, or a larger file) raises
    ValueError with the reason, without blocking: the file is opened non-blocking and only
    after ``os.stat`` says it is a regular file. OSError as from ``open``.
    """
    def regular(info):
        if not stat.S_ISREG(info.st_mode):
            kind = next((k for k, test in (("a directory", stat.S_ISDIR),
                                           ("a FIFO", stat.S_ISFIFO),
                                           ("a device", stat.S_ISCHR), ("a device", stat.S_ISBLK),
                                           ("a socket", stat.S_ISSOCK))
                         if test(info.st_mode)), "not a regular file")
            raise ValueError(f"{kind}, not a regular file")
        if info.st_size > MAX_FILE_BYTES:
            raise ValueError(f"{info.st_size} bytes, more than the limit of 16 MiB")

    regular(os.stat(path))
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    with os.fdopen(fd, "rb") as stream:
        regular(os.fstat(fd))  # the same file as stat'ed (it may have been replaced)
        data = stream.read(MAX_FILE_BYTES + 1)
    if len(data) > MAX_FILE_BYTES:
        raise ValueError("more than the limit of 16 MiB")
    return data


def read_input(path, what):
    """:func:`read_source` of ``path``, any failure a SpecError "cannot read WHAT: reason"
    naming the file."""
    try:
        return read_source(path)
    except OSError as exc:
        raise SpecError(f"cannot read {what}: {exc.strerror or exc}", str(path)) from None
    except ValueError as exc:
        raise SpecError(f"cannot read {what}: {exc}", str(path)) from None


def decode(data, file):
    """``data`` (bytes) as UTF-8 text; a SpecError at the line of the first bad byte."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        column = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise SpecError(f"not UTF-8 text: byte 0x{data[exc.start]:02x} at column {column}",
                        file, line) from None


def resolve(value, relative_to):
    """The URDF file a spec's ``urdf:`` value names; raises ValueError with the reason.

    A plain path (relative to the folder ``relative_to``, or absolute), or
    ``pkg://DIST/PATH``: file PATH of the installed Python distribution DIST, looked up
    with importlib.metadata in DIST's cmeel data folder ``<site>/cmeel.prefix/share/DIST/``
    (how example-robot-data and the other robotpkg wheels install their files), then
    relative to the folder the distribution is installed in (site-packages).
    """
    if value.startswith("pkg://"):
        dist_name, _, rest = value[len("pkg://"):].partition("/")
        if not dist_name or not rest:
            raise ValueError(f"{value!r}: expected pkg://DISTRIBUTION/PATH")
        try:
            dist = importlib.metadata.distribution(dist_name)
        except importlib.metadata.PackageNotFoundError:
            raise ValueError(f"{value!r}: Python distribution {dist_name!r} is not installed "
                             f"(pip install {dist_name})") from None
        tried = []
        for folder in (f"cmeel.prefix/share/{dist_name}", ""):
            root = Path(dist.locate_file(folder))
            found = root / rest
            if not found.resolve().is_relative_to(root.resolve()):
                raise ValueError(f"{value!r}: the path leaves the folder of distribution "
                                 f"{dist_name!r} ({root})")
            if found.is_file():
                return found
            tried.append(str(found))
        raise ValueError(f"{value!r}: no such file in distribution {dist_name!r} "
                         f"(looked for {' and '.join(tried)})")
    if re.match(r"^[A-Za-z][A-Za-z0-9+.-]*://", value):
        raise ValueError(f"{value!r}: only plain paths and pkg://DISTRIBUTION/PATH are "
                         "understood (ROS package:// URLs need a ROS workspace)")
    path = Path(value)
    return path if path.is_absolute() else Path(relative_to) / path
