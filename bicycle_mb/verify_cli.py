"""The ``linearize`` and ``verify`` subcommands."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

# The dynamics (Pinocchio, numba) are imported by the commands when they run, so that the other
# subcommands and --help start without them.
from .errors import BicycleError
from .parameters import MODEL_FILE_HELP
from .scenario import MODES

__all__ = ["add_linearize_parser", "run_linearize", "add_verify_parser", "run_verify"]



def add_linearize_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "linearize", help="recover M, C1, K0, K2 from the nonlinear model by finite differences",
        description="Linearize the nonlinear constrained equations of motion numerically about upright "
                    "straight-ahead running (central differences with Richardson extrapolation through the "
                    "same first-order system the simulations integrate), with a bound on the error of each "
                    "entry.  C1 and K2 are extracted at the reference speed 2 sqrt(g w), where they are well "
                    "conditioned; the state matrix at --speed is linearized too and checked against the one "
                    "assembled from M, C1, K0, K2 (exit 1 if they disagree).  M in kg m^2, C1 in kg m "
                    "(times v), K0 in kg m (times g), K2 in kg (times v^2).")
    p.add_argument("model", metavar="MODEL", help=MODEL_FILE_HELP)
    p.add_argument("--speed", type=float, default=5.0,
                   help="forward speed v (m/s, >= 0) at which the state matrix is checked (default 5)")
    p.add_argument("--mode", choices=MODES, default="constant-speed",
                   help="constant-speed: rear-wheel rate prescribed (as SPACAR); constant-energy: rear wheel free")
    p.add_argument("--step", type=float, default=0.05, help="first finite-difference step, rad and rad/s (default 0.05)")
    p.add_argument("--levels", type=int, default=4, help="Richardson extrapolation levels (default 4; 0: plain central)")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object (model, mode, M, C1, K0, K2, error_estimate, speed_check, ...)")
    p.set_defaults(run=run_linearize)
    return p


def run_linearize(args) -> int:
    if not (math.isfinite(args.speed) and args.speed >= 0):
        raise BicycleError(f"--speed {args.speed!r}: the reference motion needs a finite speed >= 0 (m/s)")
    if not (math.isfinite(args.step) and args.step > 0) or args.levels < 0:
        raise BicycleError(f"--step {args.step!r} must be positive and --levels {args.levels!r} non-negative")
    from .dynamics import Bicycle
    from .linearize import linearize

    bike = Bicycle.from_file(args.model)
    lin = linearize(bike, speed=args.speed, mode=args.mode, step=args.step, levels=args.levels)
    check = lin.speed_check
    if args.json:
        print(json.dumps(lin.as_dict()))
    else:
        print(f"{lin.model}: {lin.mode} linearization, C1 and K2 extracted at v_r = {lin.reference_speed:.6g} m/s "
              f"(step {lin.step:g}, {lin.levels} Richardson levels, {lin.n_evaluations} evaluations); "
              f"+- bounds the error of each entry")
        for name in ("M", "C1", "K0", "K2"):
            value, err = getattr(lin.coefficients, name), lin.error_estimate[name]
            for i in range(2):
                label = name if i == 0 else ""
                cells = "  ".join(f"{value[i, j]: .15e} (+-{err[i, j]:.1e})" for j in range(2))
                print(f"  {label:<3} {cells}")
        print(f"state matrix at v = {lin.speed:g} m/s, linearized there, against the one assembled from M, C1, K0, "
              f"K2: largest difference {check.ratio:.2g} of the sum of their bounds "
              f"({'consistent' if check.passed else 'INCONSISTENT'})")
    if not check.passed:
        print(f"bicycle-mb: the state matrix linearized at v = {lin.speed:g} m/s differs from the one assembled from "
              f"M, C1, K0, K2 by {check.ratio:.3g} times the sum of their error bounds: the model is not of the form "
              f"M q'' + v C1 q' + (g K0 + v^2 K2) q = f at this speed", file=sys.stderr)
        return 1
    return 0


def add_verify_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "verify", help="SPACAR-style verification against the analytic benchmark coefficients",
        description="Verify the nonlinear model the way Meijaard et al. (2007) verified theirs with SPACAR: "
                    "finite-difference linearization at constant speed and at constant energy against the "
                    "Appendix A coefficients and each other, eigenvalues over 0-10 m/s and the weave and capsize "
                    "speeds, and nonlinear small-deviation runs (lean-rate perturbations of 1e-3, 1e-4, 1e-5 "
                    "rad/s) in both modes against each other and against the linear solution.  Exits 1 when a "
                    "check falls short, naming it.")
    p.add_argument("model", nargs="?", default=None,
                   help=f"{MODEL_FILE_HELP} (default: the embedded Meijaard et al. 2007 benchmark bicycle)")
    p.add_argument("--speed", type=float, default=None,
                   help="speed of the linearizations and small-deviation runs, m/s (default: middle of the "
                        "self-stable speed range, or 5 m/s)")
    p.add_argument("--json", action="store_true", help="print the checks as one JSON object")
    p.add_argument("--report", metavar="DIR", help="write a Markdown report with plots into DIR")
    p.set_defaults(run=run_verify)
    return p


def run_verify(args) -> int:
    from .dynamics import Bicycle
    from .report import format_table, write_report
    from .verify import verify

    bike = Bicycle.from_file(args.model)
    if args.report:
        _check_writable(Path(args.report))
    progress = None if args.json else (lambda message: print(message, file=sys.stderr, flush=True))
    report = verify(bike, speed=args.speed, progress=progress)
    if args.json:
        print(json.dumps(report.as_dict()))
    else:
        print(format_table(report))
    if args.report:
        path = write_report(report, args.report)
        if not args.json:
            print(f"report written to {path}")
    if not report.passed:
        print(f"bicycle-mb: verification failed: {', '.join(c.name for c in report.failed)}", file=sys.stderr)
        return 1
    return 0


def _check_writable(folder: Path) -> None:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / ".write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise BicycleError(f"cannot write the report folder {folder}: {exc.strerror}") from None
