"""The subcommand registry of the ``bicycle-mb`` command line, and the argument types and output
helpers the commands share.

A command module either defines ``cmd_<name>(args) -> int`` registered with :func:`register` together
with a ``configure(parser)`` function, or provides ``add(subparsers)``, which adds its parser and sets
``parser.set_defaults(run=run)``, registered with :func:`register_parser` (listed after the first kind).
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..errors import BicycleError
from ..model.parameters import MODEL_FILE_HELP, BicycleParameters, benchmark_parameters, load_model
from ..model.shipped import find_model

__all__ = ["PROG", "EXIT_USAGE", "EXIT_IO", "EXIT_INTERRUPTED", "EXIT_STATUS", "SUBCOMMANDS", "Subcommand",
           "register", "register_parser", "parse_speeds", "print_json", "format_value", "format_complex", "MODEL_HELP",
           "add_model_argument", "model_path", "read_model"]

PROG = "bicycle-mb"

#: Exit status for bad input (a model file, a scenario, an argument, an output folder in use or that is
#: a file), reported before anything runs.
EXIT_USAGE = 2
#: Exit status when a file cannot be written (disk full, permission, read-only file system): sysexits'
#: EX_IOERR.
EXIT_IO = 74
#: Exit status after SIGINT or SIGTERM (128 + SIGINT, the shell's convention for Ctrl-C; see
#: :mod:`bicycle_mb.cli.interrupts`).
EXIT_INTERRUPTED = 130
#: Exit status of ``simulate`` by the run's status (:class:`bicycle_mb.motion.result.Status`, by name):
#: the physical endings 0, a numerical failure 1, an interrupt 130.
EXIT_STATUS: dict[str, int] = {"completed": 0, "fell": 0, "singular": 0, "failed": 1,
                               "interrupted": EXIT_INTERRUPTED}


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


def check_speeds(speeds, parameters) -> None:
    """Refuse (BicycleError, exit 2) sweep speeds past :func:`bicycle_mb.motion.limits.max_speed`, and
    negative ones on a model Appendix A does not describe (its numerical linearization is about forward
    running)."""
    from ..motion.limits import RATE_MAX, max_speed

    low = float(np.min(speeds))
    if low < 0 and not parameters.is_whipple:
        raise BicycleError(f"--speeds: {low!r} m/s: {parameters.name} has extra coordinates "
                           f"({', '.join(parameters.layout.extra)}), whose eigenvalues come from the numerical "
                           f"linearization about forward running, v >= 0 (Appendix A, for a plain Whipple "
                           f"bicycle, takes either sign)")

    top = float(np.max(np.abs(speeds)))
    if top > max_speed(parameters):
        raise BicycleError(f"--speeds: {top!r} m/s: at most {max_speed(parameters):.6g} m/s for {parameters.name} (the "
                           f"rear wheel's spin rate speed / rR at most RATE_MAX = {RATE_MAX:g} 1/s, as for a run)")


def print_json(obj) -> None:
    # json.dumps writes floats with repr precision (shortest round-trip), so no digit is lost.
    print(json.dumps(obj, allow_nan=False))


def format_value(x: float | None, unit: str = "") -> str:
    if x is None:
        return "none in the searched range"
    return f"{float(x)!r}{' ' + unit if unit else ''}"


def format_complex(z: complex) -> str:
    if z.imag == 0.0:
        return f"{z.real:.15g}"
    return f"{z.real:.15g}{z.imag:+.15g}i"



#: Help of the optional MODEL argument every model command takes.
MODEL_HELP = (f"{MODEL_FILE_HELP}, or the name of a shipped model (listed by `bicycle-mb models`); "
              f"default: the embedded Meijaard et al. (2007) benchmark bicycle (Table 1)")


def add_model_argument(parser: argparse.ArgumentParser) -> None:
    """The optional positional MODEL argument."""
    parser.add_argument("model", metavar="MODEL", nargs="?", default=None, help=MODEL_HELP)


def model_path(argument: str | None):
    """The MODEL argument as a path (a shipped model's name resolved), or None for the embedded
    benchmark (what ``Bicycle.from_file`` takes)."""
    return None if argument is None else find_model(argument)


def read_model(argument: str | None) -> BicycleParameters:
    """The parameter set a MODEL argument names: a file, a shipped model, or (None) the embedded benchmark."""
    path = model_path(argument)
    return benchmark_parameters() if path is None else load_model(path)
