"""The ``bicycle-mb`` command line: the parser of every subcommand and the entry point.

One module per group of subcommands: :mod:`.linear` (``analytic`` and ``eig``, registered with
:func:`bicycle_mb.cli.registry.register`, and ``linearize``), :mod:`.evaluate`, :mod:`.simulate` and
:mod:`.verify`, whose parsers are added by the ``add(subparsers)`` functions registered below with
:func:`bicycle_mb.cli.registry.register_parser`.

Every help text states units.  Any :class:`bicycle_mb.errors.BicycleError` (and any
``OSError`` from reading or writing a file) raised by a command is reported by :func:`main`
as ``bicycle-mb: error: <message>`` on stderr with exit status 2, never as a traceback;
argparse reports bad arguments the same way.
"""

from __future__ import annotations

import argparse
import os
import re
import sys

from ..errors import BicycleError
from . import evaluate, linear, simulate, study, verify
from . import registry
from .registry import EXIT_USAGE, PROG, register_parser

__all__ = ["build_parser", "main"]

register_parser(evaluate.add_parser)
register_parser(linear.add_linearize_parser)
register_parser(verify.add_verify_parser)
register_parser(simulate.add_parser)
register_parser(study.add_parser)


# --------------------------------------------------------------------------------------------
# Parser and entry point


class _Parser(argparse.ArgumentParser):
    """argparse, with negative numbers in exponent notation (``--rear-wheel-rate -1.5e1``) read as
    values: Python 3.11's argparse only recognizes ``-15`` and ``-1.5`` as negative numbers and would
    take ``-1.5e1`` for an option.  (None of this CLI's options looks like a number.)"""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_NUMBER


_NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|nan)$", re.IGNORECASE)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every registered subcommand."""
    parser = _Parser(
        prog=PROG,
        description="Nonlinear multibody Whipple bicycle, verified against Meijaard et al. (2007). "
                    "SI units throughout: m, kg, s, rad, N, N m; speeds in m/s, eigenvalues in 1/s.")
    from .. import __version__

    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for sub in registry.SUBCOMMANDS.values():
        child = subparsers.add_parser(sub.name, help=sub.help, description=sub.description or sub.help)
        sub.configure(child)
        child.set_defaults(run=sub.run)
    for add in registry._PARSER_BUILDERS:
        add(subparsers)
    return parser


def _error(message: str) -> int:
    print(f"{PROG}: error: {message}", file=sys.stderr)
    return EXIT_USAGE


def _silence_stdout() -> None:
    """Point stdout at /dev/null so that the interpreter's final flush does not fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # stdout is not a real file (tests)
        pass


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status (0 success, 2 bad input)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, or an argparse error (already printed)
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else EXIT_USAGE)
    try:
        return int(args.run(args))
    except BicycleError as exc:
        return _error(str(exc))
    except BrokenPipeError:  # output piped into `head` and the like: stop quietly
        _silence_stdout()
        return 1
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename else ""
        return _error(f"{where}{exc.strerror or exc}")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

