"""``impgen`` command line: check, compile, and the subcommands of the modules in
:data:`_PLUGINS`, each of which defines ``add_cli(subparsers)`` registering a parser whose
``func`` default is the handler ``func(args) -> int | None``."""

import argparse
import importlib
import sys

from . import __version__
from .errors import ImpgenError, SpecError

__all__ = ["get_argument_parser", "main"]


def get_argument_parser():
    parser = argparse.ArgumentParser(
        prog="impgen", description="Compile Hogan impedance-control laws to verified C99.")
    parser.add_argument("--version", action="version", version=f"impgen {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("check", help="validate a spec; exit 0, or print the error and exit 2")
    p.add_argument("spec")
    p = sub.add_parser("compile", help="generate C, header, manifest and make fragment")
    p.add_argument("spec")
    p.add_argument("-o", "--out", help="output folder (default: generated/<name>)")
    for module in _PLUGINS:
        try:
            importlib.import_module(f"impgen.{module}").add_cli(sub)
        except ModuleNotFoundError as exc:
            if exc.name != f"impgen.{module}":
                raise
    return parser


_PLUGINS = ("urdf", "simulate", "analysis")


def _check(args):
    from .pipeline import check

    spec, model = check(args.spec)
    print(f"{args.spec}: ok: arm '{spec.name}', {model.n} joints, task {spec.task} "
          f"({model.m} coordinates), laws {', '.join(spec.laws)}")


def _compile(args):
    from .pipeline import compile_spec

    for path in compile_spec(args.spec, args.out):
        print(path)


def main(argv=None):
    """Run the CLI; returns the exit status (0 ok, 2 bad spec or build failure)."""
    args = get_argument_parser().parse_args(argv)
    handler = {"check": _check, "compile": _compile}.get(args.command) or args.func
    try:
        status = handler(args)
    except SpecError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except ImpgenError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return int(status or 0)


if __name__ == "__main__":
    sys.exit(main())
