"""The ``bicycle-mb`` command line: the parser of every subcommand and the entry point.

One module per group of subcommands: :mod:`.linear` (``analytic`` and ``eig``, registered with
:func:`bicycle_mb.cli.registry.register`, and ``linearize``), :mod:`.evaluate`, :mod:`.simulate` and
:mod:`.verify`, whose parsers are added by the ``add(subparsers)`` functions registered below with
:func:`bicycle_mb.cli.registry.register_parser`.

Every help text states units.  Any :class:`bicycle_mb.errors.BicycleError` (and any
``OSError`` from reading or writing a file) raised by a command is reported by :func:`main`
as ``bicycle-mb: error: <message>`` on stderr, never as a traceback: with exit status 2
(:data:`~bicycle_mb.cli.registry.EXIT_USAGE`), or 74 (:data:`~bicycle_mb.cli.registry.EXIT_IO`) for an
:class:`~bicycle_mb.errors.OutputError` (a file that cannot be written); argparse reports bad arguments
the same way.  SIGINT and SIGTERM exit with 130 (:mod:`bicycle_mb.cli.interrupts`).
Warnings issued while a command runs (such as a
:class:`bicycle_mb.errors.ParameterWarning` for an implausible parameter) are printed on stderr
as ``bicycle-mb: warning: <message>``, each once, and the command goes on.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import warnings

from ..errors import BicycleError, CompileNotice, OutputError, ParameterWarning
from . import animate, catalog, draw, evaluate, linear, plot, simulate, steady_turn, study, verify
from . import registry
from .interrupts import INTERRUPTS, Interrupted
from .registry import EXIT_INTERRUPTED, EXIT_IO, EXIT_USAGE, PROG, register_parser

__all__ = ["build_parser", "main"]

register_parser(evaluate.add_parser)
register_parser(linear.add_linearize_parser)
register_parser(verify.add_verify_parser)
register_parser(simulate.add_parser)
register_parser(catalog.add_models_parser)
register_parser(catalog.add_scenarios_parser)
register_parser(steady_turn.add_turn_parser)
register_parser(steady_turn.add_family_parser)
register_parser(plot.add_parser)
register_parser(animate.add_parser)
register_parser(draw.add_parser)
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

    def _print_message(self, message, file=None):
        """As argparse's, but a help or version text that cannot be written to stdout (a full disk) is an
        error (:func:`_main`: exit 74), not silently lost; stderr's messages as before."""
        file = sys.stderr if file is None else file
        if message and file is sys.stdout:
            file.write(message)
            file.flush()
            return
        super()._print_message(message, file)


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


def _error(message: str, code: int = EXIT_USAGE) -> int:
    print(f"{PROG}: error: {message}", file=sys.stderr)
    return code


def _silence_stdout() -> None:
    """Point stdout at /dev/null so that the interpreter's final flush does not fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # stdout is not a real file (tests)
        pass


def _warning_printer():
    """A ``warnings.showwarning`` that prints each distinct warning once, without a source line."""
    shown: set[str] = set()

    def show(message, category, filename, lineno, file=None, line=None):
        kind = "" if issubclass(category, ParameterWarning) else f"{category.__name__}: "
        text = f"{PROG}: {message}" if issubclass(category, CompileNotice) else f"{PROG}: warning: {kind}{message}"
        if text not in shown:
            shown.add(text)
            print(text, file=sys.stderr)
    return show


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status (0 success, 1 a failed run, 2 bad input, 74 a
    file that cannot be written, 130 SIGINT or SIGTERM)."""
    try:
        with INTERRUPTS.installed():
            try:
                return _main(argv)
            except Interrupted:
                return EXIT_INTERRUPTED
            except Exception:
                if INTERRUPTS.requested():  # a library turned the interrupt into its own error
                    return EXIT_INTERRUPTED
                raise
    except Interrupted:  # a second signal while the first one's exit was on its way
        return EXIT_INTERRUPTED


#: Options whose value is a range ``START:STOP:COUNT`` that may start with a minus sign.
_RANGE_OPTIONS = ("--speeds", "--lean")


def _join_negative_ranges(argv: list[str]) -> list[str]:
    """``--speeds -5:5:11`` as ``--speeds=-5:5:11``: argparse takes a value starting with ``-`` that is
    not a plain number for an option and refuses it, so a range below zero would need the ``=``."""
    out, i = [], 0
    while i < len(argv):
        if argv[i] in _RANGE_OPTIONS and i + 1 < len(argv) and re.match(r"-[0-9.]", argv[i + 1]):
            out.append(f"{argv[i]}={argv[i + 1]}")
            i += 2
            continue
        out.append(argv[i])
        i += 1
    return out


#: matplotlib's built-in backends (``matplotlib.rcsetup``; names compared in lower case).
_MPL_BACKENDS = frozenset(("gtk3agg", "gtk3cairo", "gtk4agg", "gtk4cairo", "macosx", "nbagg", "notebook", "qtagg",
                           "qtcairo", "qt5agg", "qt5cairo", "tkagg", "tkcairo", "webagg", "wx", "wxagg", "wxcairo",
                           "agg", "cairo", "pdf", "pgf", "ps", "svg", "template", "inline"))


def _checked_environment() -> None:
    """The environment variables matplotlib and numba read when they are imported, checked before a
    command imports them: an invalid ``MPLBACKEND`` is replaced by Agg (the package draws to files
    only) and an invalid ``NUMBA_NUM_THREADS`` dropped, each with a warning; ``NUMBA_DISABLE_JIT``
    set is refused (BicycleError, exit 2): the kernels need numba's compiler."""
    backend = os.environ.get("MPLBACKEND")
    if backend is not None and backend.lower() not in _MPL_BACKENDS and not backend.startswith("module://"):
        # (checked without importing matplotlib, whose import would raise on it)
        print(f"{PROG}: warning: MPLBACKEND={backend!r} is not a matplotlib backend; drawing with Agg",
              file=sys.stderr)
        os.environ["MPLBACKEND"] = "Agg"
    threads = os.environ.get("NUMBA_NUM_THREADS")
    if threads is not None and not (threads.strip().isdigit() and int(threads) >= 1):
        print(f"{PROG}: warning: NUMBA_NUM_THREADS={threads!r} is not a positive whole number; ignored",
              file=sys.stderr)
        del os.environ["NUMBA_NUM_THREADS"]
    if os.environ.get("NUMBA_DISABLE_JIT", "0").strip() not in ("", "0"):
        raise BicycleError(f"NUMBA_DISABLE_JIT={os.environ['NUMBA_DISABLE_JIT']!r}: the model's kernels are compiled "
                           f"by numba and do not run without it; unset NUMBA_DISABLE_JIT")


def _main(argv: list[str] | None) -> int:
    try:
        _checked_environment()
    except BicycleError as exc:
        return _error(str(exc))
    parser = build_parser()
    argv = _join_negative_ranges(list(sys.argv[1:] if argv is None else argv))
    try:
        args = parser.parse_args(argv)
    except BrokenPipeError:  # help piped into `head`: stop quietly
        _silence_stdout()
        return 1
    except OSError as failure:  # the help or version text could not be written
        return _error(f"stdout: {failure.strerror or failure}", EXIT_IO)
    except SystemExit as exc:  # --help, --version, or an argparse error (already printed)
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else EXIT_USAGE)
        if code == 0:  # the help or version text must reach stdout, as a command's output must
            try:
                sys.stdout.flush()
            except BrokenPipeError:
                _silence_stdout()
                return 1
            except OSError as failure:
                return _error(f"stdout: {failure.strerror or failure}", EXIT_IO)
        return code
    with warnings.catch_warnings():
        warnings.simplefilter("always", ParameterWarning)
        warnings.showwarning = _warning_printer()
        return _run(args)


def _run(args: argparse.Namespace) -> int:
    try:
        return int(args.run(args))
    except OutputError as exc:
        return _error(str(exc), EXIT_IO)
    except BicycleError as exc:
        return _error(str(exc))
    except BrokenPipeError:  # output piped into `head` and the like: stop quietly
        _silence_stdout()
        return 1
    except OSError as exc:
        if not exc.filename:  # no file named: standard output could not take the command's output (a full disk)
            return _error(f"stdout: {exc.strerror or exc}", EXIT_IO)
        return _error(f"{exc.filename}: {exc.strerror or exc}")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
