"""``eig --control FILE`` and ``linearize --control FILE``: the closed loop of the linearized
equations with a ``[control]`` steer-torque law (any TOML file with a ``[control]`` table, a scenario
included)."""

from __future__ import annotations

import argparse
import math

import numpy as np

from ..linear.analytic import benchmark_coefficients
import sys

from ..motion.scenario_loads import load_control_file
from .registry import PROG, format_complex, model_path, print_json, read_model

__all__ = ["CONTROL_HELP", "run_closed_loop_eig", "run_closed_loop_linearize"]

CONTROL_HELP = ("TOML file with a [control] table (a scenario file will do): use the closed loop of the "
                "linearized equations with its steer-torque law T = k_lean (lean - reference_lean) + "
                "k_lean_rate lean_rate + k_steer steer + k_steer_rate steer_rate (N m)")


def _law_and_model(args):
    """The control law and the model to close it on: MODEL if given, else the model the control file
    names (a scenario's own bicycle), else the embedded benchmark.  A MODEL that differs from the one
    the file names is used, with a warning."""
    law, named = load_control_file(args.control)
    if args.model is None:
        return law, named
    if named is not None and model_path(args.model).resolve() != named.resolve():
        print(f"{PROG}: warning: {args.control} names model {str(named)!r}; using MODEL {args.model!r}",
              file=sys.stderr)
    return law, args.model


def _gains(law) -> dict:
    """The law's settings for the output; ``saturation`` None where there is none (JSON has no inf)."""
    gains = {k: getattr(law, k) for k in ("lean", "lean_rate", "steer", "steer_rate", "reference_lean")}
    gains["saturation"] = law.saturation if math.isfinite(law.saturation) else None
    return gains


def _stable_ranges(coeffs, law, speeds: np.ndarray, eigs: np.ndarray) -> list[list[float]]:
    """Speed intervals where every closed-loop eigenvalue has a negative real part: runs of sampled
    speeds, each end refined to where the largest real part crosses zero (brentq)."""
    from scipy.optimize import brentq  # (here: scipy.optimize alone would double the light commands' start-up)

    from ..linear.closed_loop import closed_loop_eigenvalues

    def margin(v: float) -> float:
        return float(closed_loop_eigenvalues(coeffs, law, [v]).real.max())

    stable = eigs.real.max(axis=1) < 0
    ranges, k = [], 0
    while k < len(speeds):
        if not stable[k]:
            k += 1
            continue
        j = k
        while j + 1 < len(speeds) and stable[j + 1]:
            j += 1
        lo = speeds[k] if k == 0 else brentq(margin, speeds[k - 1], speeds[k], xtol=1e-12)
        hi = speeds[j] if j == len(speeds) - 1 else brentq(margin, speeds[j], speeds[j + 1], xtol=1e-12)
        ranges.append([float(lo), float(hi)])
        k = j + 1
    return ranges


def run_closed_loop_eig(args: argparse.Namespace) -> int:
    from ..linear.closed_loop import closed_loop_eigenvalues

    law, model = _law_and_model(args)
    params = read_model(model)
    coeffs = benchmark_coefficients(params)
    speeds = np.asarray(args.speeds, dtype=float)
    eigs = closed_loop_eigenvalues(coeffs, law, speeds)
    ranges = _stable_ranges(coeffs, law, speeds, eigs)
    if args.plot:
        from ..figures.closed_loop import plot_closed_loop_eigenvalues

        plot_closed_loop_eigenvalues(speeds, eigs, args.plot, ranges,
                                     title=f"{params.name}: closed loop with {args.control}")
    if args.json:
        print_json({"model": params.name, "control": _gains(law), "speeds": speeds.tolist(),
                    "eigenvalues": [[[float(z.real), float(z.imag)] for z in row] for row in eigs],
                    "stable_range": ranges})
        return 0
    print(f"model: {params.name} ({params.path or 'embedded'}); control: {args.control}")
    print("closed-loop eigenvalues (1/s) of M s^2 + (v C1 - D) s + g K0 + v^2 K2 - P, sorted by real part; "
          f"gains {_gains(law)}")
    print(f"{'v (m/s)':>10}  " + "  ".join(f"{'eigenvalue ' + str(i + 1):>36}" for i in range(4)))
    for v, row in zip(speeds, eigs):
        print(f"{v:>10.6g}  " + "  ".join(f"{format_complex(z):>36}" for z in row))
    print()
    if ranges:
        print("closed-loop stable (all real parts < 0): " + ", ".join(f"{a!r} to {b!r}" for a, b in ranges) + " m/s")
    else:
        print("closed-loop stable (all real parts < 0): nowhere in the sampled range")
    if args.plot:
        print(f"figure written to {args.plot}")
    return 0


def run_closed_loop_linearize(args: argparse.Namespace) -> int:
    from ..linear.closed_loop import STATE_NAMES, closed_loop_state_matrix, numerical_closed_loop
    from ..model.dynamics import Bicycle

    law, model = _law_and_model(args)
    bike = Bicycle.from_file(model_path(model))
    numeric, error = numerical_closed_loop(bike, law, speed=args.speed, mode=args.mode, step=args.step,
                                           levels=args.levels)
    analytic = closed_loop_state_matrix(benchmark_coefficients(bike.parameters), law, args.speed)
    difference = float(np.max(np.abs(numeric - analytic)))
    eig_n, eig_a = np.linalg.eigvals(numeric), np.linalg.eigvals(analytic)
    if args.json:
        print_json({"model": bike.name, "mode": args.mode, "speed": args.speed, "control": _gains(law),
                    "state": list(STATE_NAMES), "numerical": numeric.tolist(), "error_estimate": error.tolist(),
                    "analytic": analytic.tolist(), "max_difference": difference,
                    "eigenvalues": [[float(z.real), float(z.imag)] for z in np.sort_complex(eig_n)]})
        return 0
    print(f"{bike.name}: closed loop with {args.control}, {args.mode} linearization at v = {args.speed:g} m/s")
    print(f"state matrix of [{', '.join(STATE_NAMES)}] (1/s, 1/s^2): finite differences of the nonlinear model "
          f"(+- error estimate) and the analytic closed loop from M, C1, K0, K2 and the gains")
    for i, name in enumerate(STATE_NAMES):
        cells = "  ".join(f"{numeric[i, j]: .12e} (+-{error[i, j]:.0e})" for j in range(4))
        print(f"  {name:<10} {cells}")
    print(f"largest difference from the analytic closed loop: {difference:.3g}")
    print("eigenvalues (1/s): " + ", ".join(format_complex(z) for z in np.sort_complex(eig_n))
          + f"  (analytic: {', '.join(format_complex(z) for z in np.sort_complex(eig_a))})")
    return 0
