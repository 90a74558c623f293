"""Progress of long work on a terminal: each phase with its time, and an ETA where the
amount of work is known.

Off unless a caller turns it on with :func:`shown` (the CLI does, for stderr, unless
``--quiet``), and even then written only to a terminal: a library call, a pipe, a log
file and the tests see no progress lines. Work that reports progress needs no argument
for it: it wraps each phase in :func:`phase`, which, when progress is off, costs one
context-variable lookup and :meth:`Phase.update` a comparison.

On the terminal each phase is one line, indented by how deeply it is nested, rewritten
in place while it runs (``build the laws: 40% (34/84 functions), 2.1 s, ETA 3 s``) and
left as ``build the laws: 5.2 s`` when it ends.
"""

import contextlib
import contextvars
import sys
import time

__all__ = ["shown", "phase", "note", "echo", "Phase"]

REDRAW = 0.1  # s: a running phase's line is rewritten at most this often
_ETA_AFTER = 0.5  # s: no ETA before a phase has run this long (too few samples)
_DISPLAY = contextvars.ContextVar("impgen_progress", default=None)


def _seconds(s):
    """``0.42 s``, ``12.3 s``, ``2 min 05 s``."""
    if s < 10:
        return f"{s:.2f} s"
    if s < 60:
        return f"{s:.1f} s"
    return f"{int(s // 60)} min {int(s % 60):02d} s"


class _Display:
    """The lines on one terminal stream. The line of the innermost running phase is open
    (no newline yet) and is rewritten in place; a phase that starts inside it closes it."""

    def __init__(self, stream, clock):
        self.stream, self.clock, self.depth, self.open = stream, clock, 0, None

    def line(self, owner, depth, text, done=False):
        if self.open is not None and self.open is not owner:
            self.stream.write("\n")  # an enclosing phase's line stays as it was
        self.stream.write(f"\r{'  ' * depth}{text}\x1b[K" + ("\n" if done else ""))
        self.stream.flush()
        self.open = None if done else owner


def _is_terminal(stream):
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # no isatty, or a closed stream
        return False


@contextlib.contextmanager
def shown(stream=None, quiet=False, clock=time.monotonic):
    """Show the progress of the work inside the block on ``stream`` (default
    ``sys.stderr``) if it is a terminal and not ``quiet``; yields whether it is shown."""
    stream = sys.stderr if stream is None else stream
    display = None if quiet or not _is_terminal(stream) else _Display(stream, clock)
    token = _DISPLAY.set(display)
    try:
        yield display is not None
    finally:
        _DISPLAY.reset(token)


class Phase:
    """A running phase: :meth:`update` with the work done so far (of ``total``, in
    ``unit``: then the line shows the share done and an ETA). Does nothing when off."""

    def __init__(self, display, name, total=None, unit=None):
        self.display, self.name, self.total, self.unit = display, name, total, unit
        self.depth = display.depth if display is not None else 0
        self.start = display.clock() if display is not None else 0.0
        self.last = self.start

    def update(self, done):
        if self.display is None:
            return
        now = self.display.clock()
        if now - self.last < REDRAW:
            return
        self.last = now
        elapsed = now - self.start
        text = f"{self.name}: {_seconds(elapsed)}"
        if self.total:
            share = min(max(done / self.total, 0.0), 1.0)
            count = f" ({done:g}/{self.total:g} {self.unit})" if self.unit else ""
            text = f"{self.name}: {100 * share:.0f}%{count}, {_seconds(elapsed)}"
            if share > 0 and elapsed >= _ETA_AFTER:
                text += f", ETA {_seconds(elapsed * (1 - share) / share)}"
        self.display.line(self, self.depth, text)


@contextlib.contextmanager
def phase(name, total=None, unit=None):
    """A phase of the work named ``name``: ``name ...`` when it starts, ``name: 1.23 s``
    when it ends (``name: stopped after 1.23 s`` on an exception). Yields a
    :class:`Phase`; give ``total`` (and ``unit``) where the amount of work is known."""
    display = _DISPLAY.get()
    step = Phase(display, name, total, unit)
    if display is None:
        yield step
        return
    display.line(step, step.depth, f"{name} ...")
    display.depth += 1
    try:
        yield step
    except BaseException:
        display.line(step, step.depth, f"{name}: stopped after "
                     f"{_seconds(display.clock() - step.start)}", done=True)
        raise
    finally:
        display.depth -= 1
    display.line(step, step.depth, f"{name}: {_seconds(display.clock() - step.start)}",
                 done=True)


def note(text):
    """One line of information (an estimate, a choice made) where progress is shown."""
    display = _DISPLAY.get()
    if display is not None:
        display.line(None, display.depth, text, done=True)


def echo(text):
    """``print(text)`` to stdout, after ending a progress line left open on the terminal, so
    that a result printed while a phase runs gets a line of its own."""
    display = _DISPLAY.get()
    if display is not None and display.open is not None:
        display.stream.write("\n")
        display.stream.flush()
        display.open = None
    print(text, flush=True)
