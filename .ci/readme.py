#!/usr/bin/env python3
"""The README's commands as a new user runs them: every command of its "Using it" and
"More commands" blocks, in a fresh copy of the clone, right after ``make demo`` (a venv
with the run-time dependencies alone), each to exit 0. A command whose comment names the
extra it needs ("the plot extra") must instead exit 2 with the one line that says which
``pip install 'impgen[EXTRA]'`` it needs. The ``make`` lines are left out: they install
their own extras and take minutes (make bench, make firmware).

Usage: python3 .ci/readme.py [--keep]   (the standard library only: it runs before any
venv exists; --keep leaves the copy in place and prints where it is)
"""

import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
# modules of the extras: none may be importable in the venv of make demo
NOT_AT_RUN_TIME = ("matplotlib", "pytest", "pinocchio", "mujoco", "sympy", "unicorn")


def commands(readme):
    """[(command, extra it needs or None)] of the two blocks, in order, make lines too."""
    using = readme.split("\n## Using it\n", 1)[1]
    blocks = [re.search(r"```\n(.*?)```", using, re.S)[1],
              re.search(r"\nMore commands:\n\n```\n(.*?)```", readme, re.S)[1]]
    out = []
    for line in "".join(blocks).splitlines():
        command, _, comment = re.match(r"(.*?)(\s+#\s*(.*))?$", line).group(1, 2, 3)
        extra = re.search(r"\bthe (\w+) extra\b", comment or "")
        out.append((command.strip(), extra[1] if extra else None))
    return out


def _copy_of_the_clone(where):
    """The clone's files (tracked, and new ones git does not ignore) copied to ``where``."""
    listed = subprocess.run(["git", "ls-files", "-z", "--cached", "--others",
                             "--exclude-standard"], cwd=ROOT, check=True,
                            capture_output=True).stdout.decode().split("\0")
    for name in filter(None, listed):
        source = ROOT / name
        if source.is_file():
            (where / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, where / name)


def _run(command, cwd, env):
    begin = time.monotonic()
    proc = subprocess.run(command, shell=True, cwd=cwd, env=env, capture_output=True,
                          text=True)
    return proc, time.monotonic() - begin


def main(argv):
    keep = "--keep" in argv
    work = Path(tempfile.mkdtemp(prefix="impgen-readme-"))
    clone = work / "clone"
    failed = []
    try:
        _copy_of_the_clone(clone)
        proc, took = _run("make demo", clone, dict(os.environ))
        print(f"make demo: exit {proc.returncode}, {took:.0f} s")
        if proc.returncode != 0:
            print(proc.stdout[-3000:], proc.stderr[-3000:])
            return 1
        env = dict(os.environ, XDG_CACHE_HOME=str(work / "cache"),
                   PATH=f"{clone / '.venv' / 'bin'}{os.pathsep}{os.environ['PATH']}")
        probe = ("import importlib.util as u; print(' '.join(m for m in "
                 f"{NOT_AT_RUN_TIME!r} if u.find_spec(m)))")
        extras = _run(f"python -c \"{probe}\"", clone, env)[0].stdout.split()
        if extras:
            print(f"the venv of make demo has packages of the extras: {extras}")
            return 1
        for command, extra in commands((clone / "README.md").read_text(encoding="utf-8")):
            if command.startswith("make "):
                continue
            proc, took = _run(command, clone, env)
            hint = f"pip install 'impgen[{extra}]'"
            ok = (proc.returncode == 0 if extra is None
                  else proc.returncode == 2 and hint in proc.stderr)
            want = "exit 0" if extra is None else f"exit 2 with {hint}"
            print(f"{'ok  ' if ok else 'FAIL'} {took:5.1f} s  {command}  ({want}; got "
                  f"exit {proc.returncode})")
            if not ok:
                failed.append(command)
                print(proc.stdout[-2000:], proc.stderr[-2000:], sep="\n")
    finally:
        if keep:
            print(f"kept {work}")
        else:
            shutil.rmtree(work, ignore_errors=True)
    print(f"{len(failed)} README command(s) failed" if failed else "every README command ran")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
