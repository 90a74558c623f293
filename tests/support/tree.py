"""The state of a git work tree, to tell whether something changed it."""

import subprocess
from pathlib import Path

from . import ROOT

__all__ = ["tree_state"]


def tree_state(root=ROOT):
    """Every changed, untracked or ignored file of the git work tree at ``root`` (a
    ``.build/`` is ignored, so ignored files count) with its size and modification time,
    without the interpreter's and pytest's own caches; None outside git."""
    try:
        out = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--ignored",
                              "--untracked-files=all"], capture_output=True, text=True)
    except OSError:
        return None
    if out.returncode != 0:
        return None
    skip = ("__pycache__", ".pytest_cache", ".egg-info", ".venv")
    state = []
    for line in out.stdout.splitlines():
        if not any(part in line for part in skip):
            path = Path(root) / line[3:]
            stat = path.stat() if path.is_file() else None
            state.append(line + (f" ({stat.st_size} bytes, mtime {stat.st_mtime_ns})"
                                 if stat else ""))
    return sorted(state)
