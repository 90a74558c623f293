"""``impgen`` command line: check, compile, and the subcommands in :data:`_SUBCOMMANDS`,
each of which defines ``add_cli(subparsers)`` registering a parser whose
``func`` default is the handler ``func(args) -> int | None``.

Exit status (:data:`EXIT_OK`, :data:`EXIT_INPUT`, :data:`EXIT_INTERNAL`): 0 success; 2 a
problem with the input (spec, URDF, option, output path, file, C compiler), reported as
one ``error: ...`` line; 3 an internal error of impgen, reported as one line asking for a
report, with the traceback under ``--debug``. Long work shows its progress on stderr when
stderr is a terminal (:mod:`impgen.progress`), unless ``--quiet``. Output files are
declared with ``type=OutputFile`` (:mod:`impgen.paths`) and checked before any handler
runs; the output folder of ``compile -o`` is checked by :func:`impgen.compile_spec`, once,
before its work.
"""

import argparse
import contextlib
import re
import sys
import traceback
import warnings
import xml.parsers.expat
from xml.etree.ElementTree import ParseError

import numpy as np
import yaml

from . import progress
from .cli import analyze, simulate
from .contracts import Precision
from .errors import ImpgenError, SpecWarning
from .paths import check_outputs
from .spec import importer, links
from .verify import precision
from .version import __version__

__all__ = ["EXIT_OK", "EXIT_INPUT", "EXIT_INTERNAL", "get_argument_parser", "main"]

EXIT_OK, EXIT_INPUT, EXIT_INTERNAL = 0, 2, 3
_DEBUG_HELP = "on an error, print the Python traceback too"
_QUIET_HELP = ("no progress lines on stderr (they are shown only when stderr is a terminal: "
               "phases, their times, an ETA)")


def get_argument_parser():
    parser = argparse.ArgumentParser(
        prog="impgen", description="Compile Hogan impedance-control laws to verified C99.",
        epilog="Exit status: 0 ok, 2 bad input (spec, option, file; one 'error:' line), "
               "3 internal error (please report it; --debug shows the traceback).")
    parser.add_argument("--version", action="version", version=f"impgen {__version__}")
    parser.add_argument("--debug", action="store_true", help=_DEBUG_HELP)
    parser.add_argument("--quiet", action="store_true", help=_QUIET_HELP)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("check", help="validate a spec; exit 0, or print the error and exit 2")
    p.add_argument("spec")
    p = sub.add_parser("compile", help="generate C, header, manifest, make fragment, CMake "
                                       "file and C++ header")
    p.add_argument("spec")
    p.add_argument("-o", "--out",
                   help="output folder (default: generated/<name>)")
    p.add_argument("--precision", choices=[p.value for p in Precision],
                   help="floating-point type of the generated C (default: the spec's "
                        "`precision:`, else double); single needs no math library")
    for add_cli in _SUBCOMMANDS:
        add_cli(sub)
    for p in sub.choices.values():  # --debug and --quiet also after the command
        p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                       help=_DEBUG_HELP)
        p.add_argument("--quiet", action="store_true", default=argparse.SUPPRESS,
                       help=_QUIET_HELP)
    return parser


# Every subcommand beside check and compile: each registers its parser, whose ``func``
# default is its handler.
_SUBCOMMANDS = (importer.add_cli, links.add_cli, simulate.add_cli, analyze.add_cli,
                precision.add_cli)


def _check(args):
    from .pipeline import check

    from .spec.stages import summary

    spec, model = check(args.spec)
    print(f"{args.spec}: ok: arm '{spec.name}', {model.n} joints, task {spec.task} "
          f"({model.m} coordinates), laws {', '.join(spec.laws)}; other functions "
          f"{', '.join(spec.functions) or 'none'}"
          + (f"; stateful step {spec.name}_step: {summary(spec)}" if spec.stages else ""))


def _compile(args):
    from .pipeline import compile_spec

    for path in compile_spec(args.spec, args.out, precision=args.precision):
        print(path)


def _one_line(text):
    return " ".join(str(text).split())


def _raised_in(exc, package):
    """True if the innermost frame of ``exc``'s traceback is in ``package``'s code."""
    tb = exc.__traceback__
    while tb is not None and tb.tb_next is not None:
        tb = tb.tb_next
    name = tb.tb_frame.f_globals.get("__name__", "") if tb is not None else ""
    return name == package or name.startswith(package + ".")


def _input_error(exc, args):
    """The ``error:`` line for an exception that user input can cause, else None."""
    if isinstance(exc, ImpgenError):
        return str(exc)
    source = getattr(args, "spec", None) or getattr(args, "urdf", None) or "impgen"
    if isinstance(exc, ModuleNotFoundError) and (exc.name or "").startswith("matplotlib"):
        return "plotting needs matplotlib: pip install 'impgen[plot]'"
    if isinstance(exc, OSError):
        where = exc.filename if exc.filename is not None else source
        return f"{where}: {_one_line(exc.strerror or exc)}"
    if isinstance(exc, MemoryError):
        return f"{source}: out of memory"
    if isinstance(exc, RecursionError):
        return f"{source}: nested too deeply ({_one_line(exc)})"
    if isinstance(exc, (UnicodeError, OverflowError)):
        return f"{source}: {_one_line(exc)}"
    if isinstance(exc, yaml.YAMLError):
        return f"{source}: YAML: {_one_line(exc)}"
    if isinstance(exc, (ParseError, xml.parsers.expat.ExpatError)):
        return f"{source}: XML: {_one_line(exc)}"
    if isinstance(exc, np.linalg.LinAlgError):
        return f"{source}: linear algebra failed: {_one_line(exc)}"
    if isinstance(exc, RuntimeError) and _raised_in(exc, "casadi"):
        return f"{source}: CasADi: {_one_line(exc)}"
    return None


@contextlib.contextmanager
def _escaping_output():
    """Let stdout and stderr print any text, a file name that is not valid in their encoding
    (surrogates from a non-UTF-8 name in argv) included, as backslash escapes."""
    saved = []
    for stream in (sys.stdout, sys.stderr):
        if hasattr(stream, "reconfigure"):
            saved.append((stream, stream.errors))
            stream.reconfigure(errors="backslashreplace")
    try:
        yield
    finally:
        for stream, errors in saved:
            stream.reconfigure(errors=errors)


def _show_warning(message, category, filename, lineno, file=None, line=None):
    """A SpecWarning as ``warning: file:line: message``; others as Python shows them."""
    if issubclass(category, SpecWarning):
        print(f"warning: {filename}:{lineno}: {message}", file=file or sys.stderr)
    else:
        _PYTHON_SHOWWARNING(message, category, filename, lineno, file, line)


_PYTHON_SHOWWARNING = warnings.showwarning


_NEGATIVE = re.compile(r"-\.?\d")  # a value such as -0.3,1.2 or -.5 (argparse: an option)


def _glue_negative_values(argv):
    """``--q-init -0.3,1.2`` as ``--q-init=-0.3,1.2``: argparse takes a token that starts
    with '-' for an option unless it is one plain number, so a list of numbers that starts
    negative would need the '='. No option of impgen takes a value that looks like that
    and no positional argument is a negative number."""
    out = []
    for token in argv:
        if out and _NEGATIVE.match(token) and out[-1].startswith("--") and "=" not in out[-1]:
            out[-1] = f"{out[-1]}={token}"
        else:
            out.append(token)
    return out


def main(argv=None):
    """Run the CLI; returns the exit status (0 ok, 2 bad input, 3 internal error)."""
    with _escaping_output(), warnings.catch_warnings():
        warnings.showwarning = _show_warning
        argv = _glue_negative_values(sys.argv[1:] if argv is None else list(argv))
        args = get_argument_parser().parse_args(argv)
        handler = {"check": _check, "compile": _compile}.get(args.command) or args.func
        try:
            check_outputs(args)
            with progress.shown(sys.stderr, quiet=args.quiet):
                return int(handler(args) or EXIT_OK)
        except KeyboardInterrupt:
            print("impgen: interrupted", file=sys.stderr)
            return 130
        except Exception as exc:  # noqa: BLE001: the one place that reports every error
            if args.debug:
                traceback.print_exc()
            message = _input_error(exc, args)
            if message is not None:
                print(f"error: {message}", file=sys.stderr)
                return EXIT_INPUT
            print(f"impgen: internal error, please report: {type(exc).__name__}: "
                  f"{_one_line(exc)[:300]} (run with --debug for the traceback)",
                  file=sys.stderr)
            return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
