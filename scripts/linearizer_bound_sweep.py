"""The linearizer's error bound against the analytic coefficients on many random valid bicycles.

Reads nothing and writes nothing on disk.  Draws ``--bicycles`` seeded random perturbations of Table 1
(:func:`bicycle_mb.model.random_bicycles.random_parameters`), linearizes each in both modes at each asked
speed, and prints, against the Appendix A coefficients evaluated in extended precision:

* per matrix, the ratio true error / bound over all entries (min, median, max) and the fraction of
  entries where the bound fails (ratio > 1);
* per asked speed, the worst relative error of each matrix as digits, per entry (zeros: relative to
  the matrix's largest entry, as ``verify`` counts them) and relative to the matrix's largest entry,
  and the same for the state matrix linearized at that speed against the analytic one;
* the worst ratio of the speed check (direct state matrix against the assembled one, <= 1 passes).

    python3 scripts/linearizer_bound_sweep.py [--bicycles 200] [--seed 2024] [--spread 0.3]
        [--speeds 0.001,0.01,0.1,1,5] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from bicycle_mb import benchmark_coefficients
from bicycle_mb.linear.bound_check import bound_ratios, extended_coefficients
from bicycle_mb.model.dynamics import MODES, Bicycle
from bicycle_mb.linear.linearize import MATRIX_NAMES, linearize
from bicycle_mb.model.random_bicycles import random_parameters
from bicycle_mb.verification.verify import digits_of, relative_errors


def sweep(n_bicycles: int, seed: int, spread: float, speeds: list[float]) -> dict:
    rng = np.random.default_rng(seed)
    ratios = {name: [] for name in MATRIX_NAMES}
    names = (*MATRIX_NAMES, "state_matrix")
    worst = {v: {name: 0.0 for name in names} for v in speeds}
    worst_max = {v: {name: 0.0 for name in names} for v in speeds}
    check, n_lin, start = 0.0, 0, time.perf_counter()
    for i in range(n_bicycles):
        params = random_parameters(rng, spread=spread, name=f"random_{seed}_{i}")
        bike = Bicycle(params)
        ref, ref_double = extended_coefficients(params), benchmark_coefficients(params)
        for mode in MODES:
            for v in speeds:
                lin = linearize(bike, speed=v, mode=mode)
                n_lin += 1
                for name in MATRIX_NAMES:
                    ratios[name].extend(bound_ratios(lin.coefficients, lin.error_estimate, ref, name).ravel())
                pairs = [(getattr(lin.coefficients, n), getattr(ref_double, n)) for n in MATRIX_NAMES]
                pairs.append((lin.speed_check.state_matrix, ref_double.state_matrix(v)))
                for name, (value, reference) in zip(names, pairs):
                    worst[v][name] = max(worst[v][name], float(relative_errors(value, reference).max()))
                    normwise = float(np.max(np.abs(value - reference)) / np.max(np.abs(reference)))
                    worst_max[v][name] = max(worst_max[v][name], normwise)
                check = max(check, lin.speed_check.ratio)
    elapsed = time.perf_counter() - start
    stats = {}
    for name, r in ratios.items():
        r = np.asarray(r)
        stats[name] = {"min": float(r.min()), "median": float(np.median(r)), "max": float(r.max()),
                       "fraction_failed": float(np.mean(r > 1))}
    everything = np.concatenate([np.asarray(r) for r in ratios.values()])
    stats["all"] = {"min": float(everything.min()), "median": float(np.median(everything)),
                    "max": float(everything.max()), "fraction_failed": float(np.mean(everything > 1))}
    return {"bicycles": n_bicycles, "seed": seed, "spread": spread, "speeds": speeds, "linearizations": n_lin,
            "seconds_per_linearization": elapsed / n_lin, "ratio_true_error_to_bound": stats,
            "worst_relative_error": {str(v): w for v, w in worst.items()},
            "worst_error_relative_to_matrix_max": {str(v): w for v, w in worst_max.items()},
            "worst_speed_check_ratio": check}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bicycles", type=int, default=200, help="number of random bicycles (default 200)")
    ap.add_argument("--seed", type=int, default=2024, help="seed of the draws (default 2024)")
    ap.add_argument("--spread", type=float, default=0.3, help="size of the perturbation of Table 1 (default 0.3)")
    ap.add_argument("--speeds", default="0.001,0.01,0.1,1,5", help="asked speeds, m/s, comma-separated")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)
    speeds = [float(s) for s in args.speeds.split(",")]
    if args.bicycles < 1 or not all(math.isfinite(v) and v >= 0 for v in speeds):
        ap.error("--bicycles must be >= 1 and every speed finite and >= 0")
    out = sweep(args.bicycles, args.seed, args.spread, speeds)
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"{out['bicycles']} random bicycles (seed {out['seed']}, spread {out['spread']:g}), both modes, "
          f"{out['linearizations']} linearizations, {1e3 * out['seconds_per_linearization']:.1f} ms each")
    print("\ntrue error / bound over all entries")
    print(f"{'matrix':<8}{'min':>10}{'median':>10}{'max':>10}{'failed':>10}")
    for name, s in out["ratio_true_error_to_bound"].items():
        print(f"{name:<8}{s['min']:>10.2e}{s['median']:>10.2e}{s['max']:>10.2e}{s['fraction_failed']:>10.4f}")
    names = (*MATRIX_NAMES, "state_matrix")
    for key, what in (("worst_relative_error", "per entry"), ("worst_error_relative_to_matrix_max",
                                                             "relative to the matrix's largest entry")):
        print(f"\ndigits and worst error ({what}) over the bicycles and modes, by asked speed")
        print(f"{'v (m/s)':<10}" + "".join(f"{n:>14}" for n in names))
        for v, w in out[key].items():
            print(f"{v:<10}" + "".join(f"{digits_of(w[n]):>7.2f} {w[n]:6.0e}" for n in names))
    print(f"\nworst speed-check ratio {out['worst_speed_check_ratio']:.3g} (passes at <= 1)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
