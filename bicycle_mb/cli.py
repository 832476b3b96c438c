"""The ``bicycle-mb`` command line.

Subcommands: ``analytic`` and ``eig`` (defined here, each a ``cmd_<name>(args) -> int`` function
registered with :func:`register` together with a ``configure(parser)`` function), and ``evaluate``,
``simulate``, ``linearize`` and ``verify``, whose modules (``evaluate_cli``, ``simulate_cli``,
``verify_cli``) build their own parsers: each provides ``add(subparsers)``, which adds the parser and
sets ``parser.set_defaults(run=run)`` with ``run(args) -> int``, registered with
:func:`register_parser` below the subcommands defined here.

Every help text states units.  Any :class:`bicycle_mb.errors.BicycleError` (and any
``OSError`` from reading or writing a file) raised by a command is reported by :func:`main`
as ``bicycle-mb: error: <message>`` on stderr with exit status 2, never as a traceback;
argparse reports bad arguments the same way.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
from dataclasses import dataclass
from typing import Callable

import numpy as np

from . import evaluate_cli, simulate_cli, verify_cli
from .analytic import benchmark_coefficients
from .errors import BicycleError, ParameterError
from .parameters import MODEL_FILE_HELP, load_model

__all__ = ["PROG", "SUBCOMMANDS", "Subcommand", "build_parser", "main", "parse_speeds", "register",
           "register_parser"]

PROG = "bicycle-mb"

#: Exit status for bad input (a model file, an argument, an unwritable output).
EXIT_USAGE = 2



@dataclass(frozen=True)
class Subcommand:
    """A registered subcommand: its name, one-line help, argument set-up and action."""

    name: str
    help: str
    configure: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]
    description: str | None = None


#: The registered subcommands, in the order they are listed in ``--help``.
SUBCOMMANDS: dict[str, Subcommand] = {}

#: Parser builders registered with :func:`register_parser`, listed after ``SUBCOMMANDS``.
_PARSER_BUILDERS: list[Callable[[argparse._SubParsersAction], argparse.ArgumentParser]] = []


def register(name: str, *, help: str, configure: Callable[[argparse.ArgumentParser], None],
             description: str | None = None):
    """Decorator: register ``run(args) -> int`` as subcommand ``name``."""
    def decorate(run: Callable[[argparse.Namespace], int]):
        if name in SUBCOMMANDS:
            raise ValueError(f"subcommand {name!r} registered twice")
        SUBCOMMANDS[name] = Subcommand(name, help, configure, run, description)
        return run
    return decorate


def register_parser(add: Callable[[argparse._SubParsersAction], argparse.ArgumentParser]):
    """Register ``add(subparsers)``, which adds a subcommand's parser with ``set_defaults(run=...)``.

    Returns ``add``, so it can be used as a decorator.
    """
    if add not in _PARSER_BUILDERS:
        _PARSER_BUILDERS.append(add)
    return add


# --------------------------------------------------------------------------------------------
# Shared argument types and output helpers


def parse_speeds(text: str) -> np.ndarray:
    """``START:STOP:COUNT`` (m/s, m/s, integer) -> ``numpy.linspace(START, STOP, COUNT)``.

    Raises ``argparse.ArgumentTypeError`` with a message saying what is wrong.
    """
    parts = text.split(":")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"{text!r} is not START:STOP:COUNT (e.g. 0:10:101, speeds in m/s)")
    try:
        start, stop = float(parts[0]), float(parts[1])
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: START and STOP must be numbers (m/s)") from None
    try:
        count = int(parts[2])
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: COUNT must be a whole number of speeds") from None
    if not (math.isfinite(start) and math.isfinite(stop)):
        raise argparse.ArgumentTypeError(f"{text!r}: START and STOP must be finite")
    if stop < start:
        raise argparse.ArgumentTypeError(f"{text!r}: STOP ({stop!r} m/s) is below START ({start!r} m/s)")
    if not 1 <= count <= 1_000_000:
        raise argparse.ArgumentTypeError(f"{text!r}: COUNT must be between 1 and 1000000")
    if count == 1 and stop != start:
        raise argparse.ArgumentTypeError(f"{text!r}: COUNT 1 needs START == STOP")
    return np.linspace(start, stop, count)


def _print_json(obj) -> None:
    # json.dumps writes floats with repr precision (shortest round-trip), so no digit is lost.
    print(json.dumps(obj, allow_nan=False))


def _fmt(x: float | None, unit: str = "") -> str:
    if x is None:
        return "none in the searched range"
    return f"{float(x)!r}{' ' + unit if unit else ''}"


def _fmt_complex(z: complex) -> str:
    if z.imag == 0.0:
        return f"{z.real:.15g}"
    return f"{z.real:.15g}{z.imag:+.15g}i"


# --------------------------------------------------------------------------------------------
# analytic

_MATRIX_UNITS = {
    "M": "mass matrix, kg m^2",
    "C1": "damping per unit speed v, kg m (times v in m/s: N m s/rad)",
    "K0": "stiffness per unit gravity g, kg m (times g in m/s^2: N m/rad)",
    "K2": "stiffness per unit v^2, kg (times v^2 in m^2/s^2: N m/rad)",
}


def _configure_analytic(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("model", metavar="MODEL", help=MODEL_FILE_HELP)
    parser.add_argument("--json", action="store_true",
                        help="print one JSON object {model, M, C1, K0, K2}, each matrix a list of two rows "
                             "of two floats (SI units: M kg m^2, C1 kg m, K0 kg m, K2 kg)")


@register("analytic", help="linearized coefficients M, C1, K0, K2 (Appendix A of Meijaard et al. 2007)",
          configure=_configure_analytic,
          description="Print M, C1, K0, K2 of the linearized lean-steer equations "
                      "M q'' + v C1 q' + (g K0 + v^2 K2) q = f, q = [lean, steer] (rad), "
                      "f = [lean torque, steer torque] (N m), v forward speed (m/s), g gravity (m/s^2), "
                      "from the Appendix A formulas of Meijaard et al. (2007).")
def cmd_analytic(args: argparse.Namespace) -> int:
    params = load_model(args.model)
    coeffs = benchmark_coefficients(params)
    if args.json:
        _print_json({"model": params.name, **coeffs.as_dict()})
        return 0
    print(f"model: {params.name} ({params.path})")
    print("M q'' + v C1 q' + (g K0 + v^2 K2) q = f;  q = [lean, steer] (rad), f = [lean torque, steer torque] (N m),")
    print(f"v forward speed (m/s), g = {params.g!r} m/s^2")
    for name, what in _MATRIX_UNITS.items():
        matrix = getattr(coeffs, name)
        print()
        print(f"{name} ({what})")
        print(f"{'':8s}{'lean':>26s}{'steer':>26s}")
        for label, row in zip(("lean", "steer"), matrix):
            print(f"{label:8s}{float(row[0])!r:>26s}{float(row[1])!r:>26s}")
    return 0


# --------------------------------------------------------------------------------------------
# eig


def _configure_eig(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("model", metavar="MODEL", help=MODEL_FILE_HELP)
    parser.add_argument("--speeds", metavar="START:STOP:COUNT", type=parse_speeds, default="0:10:101",
                        help="forward speeds v, COUNT equally spaced from START to STOP, in m/s "
                             "(default 0:10:101); the characteristic speeds are searched in [START, STOP], "
                             "v >= 0, with a finer sweep")
    parser.add_argument("--json", action="store_true",
                        help="print one JSON object: speeds (m/s), eigenvalues (1/s; per speed a list of "
                             "[re, im] pairs, listed by branch: each position is one continuous branch), "
                             "modes (the names in the same order; null where a name does not apply), "
                             "branches (the branch number 0-3 of each eigenvalue), naming_speed (m/s at which "
                             "the branches were named, null if they could not be), weave_speed, capsize_speed, "
                             "double_root_speed (m/s, null if not in the range), double_root (1/s), "
                             "weave_frequency (rad/s), stable_range (list of [start, stop] in m/s)")
    parser.add_argument("--plot", metavar="FILE",
                        help="also write a figure of the eigenvalue branches (1/s) against speed (m/s), with "
                             "v_d, v_w and v_c marked; format from the extension (.png, .pdf, .svg)")


@register("eig", help="eigenvalues (1/s) against forward speed (m/s), weave/capsize/double-root speeds",
          configure=_configure_eig,
          description="Eigenvalues of the linearized lean-steer equations at a range of forward speeds, "
                      "labelled weave, capsize, castering, and the characteristic speeds: weave speed v_w, "
                      "capsize speed v_c, double-root speed v_d (m/s) and the self-stable speed range.")
def cmd_eig(args: argparse.Namespace) -> int:
    from .branches import NAMING_SPEEDS
    from .eigen import eigenvalues

    params = load_model(args.model)
    try:
        result = eigenvalues(benchmark_coefficients(params), args.speeds)
    except ParameterError as exc:  # a valid parameter set whose linearized equations are degenerate
        raise ParameterError(str(exc), source=params.path, key=exc.key, value=exc.value) from None
    if args.plot:
        from .plots import plot_eigenvalues

        plot_eigenvalues(result, args.plot, title=f"{params.name}: eigenvalues of the linearized equations")
    if args.json:
        _print_json({"model": params.name, **result.as_dict()})
        return 0
    found = result.characteristic
    print(f"model: {params.name} ({params.path})")
    print("eigenvalues (1/s) of M s^2 + v C1 s + g K0 + v^2 K2, by branch (each column continuous in v)")
    if result.naming_speed is None:
        print(f"the modes are distinct at none of the naming speeds ({', '.join(f'{v:g}' for v in NAMING_SPEEDS)} "
              f"m/s): the branches are not named")
    headers = ("v (m/s)",) + tuple(f"branch {b}" if m is None else f"{m} {k}" if m == "weave" else m
                                   for b, (m, k) in enumerate(zip(result.names, ("1", "2", "", ""))))
    rows = [(f"{v:.6g}",) + tuple(_fmt_complex(z) + ("*" if m is None and n is not None else "")
                                  for z, m, n in zip(row, modes, result.names))
            for v, row, modes in zip(result.speeds, result.eigenvalues, result.modes)]
    widths = [max(len(c) for c in column) for column in zip(("v (m/s)".rjust(10),) + headers[1:], *rows)]
    for cells in [headers, *rows]:
        print("  ".join(f"{c:>{w}s}" for c, w in zip(cells, widths)))
    if any(m is None and n is not None for row in result.modes for m, n in zip(row, result.names)):
        print("* one of a complex pair of two branches of different names: neither name applies at that speed")
    print()
    lo, hi = found.search_range
    print(f"characteristic speeds, searched for {lo!r} <= v <= {hi!r} m/s:")
    weave = _fmt(found.weave_speed, "m/s")
    if found.weave_frequency is not None:
        weave += f" (weave eigenvalues +-{float(found.weave_frequency)!r}i 1/s)"
    print(f"  weave speed v_w:       {weave}")
    print(f"  capsize speed v_c:     {_fmt(found.capsize_speed, 'm/s')}")
    double = _fmt(found.double_root_speed, "m/s")
    if found.double_root is not None:
        double += f" (double root {float(found.double_root)!r} 1/s)"
    print(f"  double-root speed v_d: {double}")
    if found.stable_range:
        ranges = ", ".join(f"{a!r} to {b!r}" for a, b in found.stable_range)
        print(f"  self-stable (all real parts < 0): {ranges} m/s")
    else:
        print("  self-stable (all real parts < 0): nowhere in the searched range")
    if args.plot:
        print(f"figure written to {args.plot}")
    return 0


# --------------------------------------------------------------------------------------------
# Subcommands with their own parser modules

register_parser(evaluate_cli.add_parser)
register_parser(verify_cli.add_linearize_parser)
register_parser(verify_cli.add_verify_parser)
register_parser(simulate_cli.add_parser)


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
    from . import __version__

    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for sub in SUBCOMMANDS.values():
        child = subparsers.add_parser(sub.name, help=sub.help, description=sub.description or sub.help)
        sub.configure(child)
        child.set_defaults(run=sub.run)
    for add in _PARSER_BUILDERS:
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
