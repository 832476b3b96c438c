"""The leaning rider's eigenvalues against speed beside the rigid rider's (Moore 2012's figures 4.15-4.16).

Three panels, 0-10 m/s, for the Batavus Browser with the rider Jason: the rigid rider (the upper body
folded into the rear frame, Appendix A, branches named), the passive hip and the free upper body (the
numerical lateral state matrix of the shipped models, every eigenvalue).  Where BicycleParameters is
installed (the ``test`` extra), its ``MooreRiderLean2012Model`` eigenvalues are overlaid as open circles
at every second speed: an independent derivation that should sit on our dots.

    python scripts/rider_lean_eigenvalues.py [--out scripts/figures/rider_lean_eigenvalues.png]

Also prints each model's self-stable speed range and crossing speeds.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from bicycle_mb.figures.eigenvalues import draw_eigenvalues, draw_numerical_eigenvalues  # noqa: E402
from bicycle_mb.linear.analytic import benchmark_coefficients  # noqa: E402
from bicycle_mb.linear.eigen import eigenvalues  # noqa: E402
from bicycle_mb.linear.numerical_eigen import numerical_eigenvalues  # noqa: E402
from bicycle_mb.model.dynamics import Bicycle  # noqa: E402
from bicycle_mb.model.shipped import find_model  # noqa: E402
from bicycle_mb.model.parameters import load_model  # noqa: E402

SPEEDS = np.linspace(0.0, 10.0, 101)
FREE, PASSIVE = "moore2012_browser_jason_rider_lean", "moore2012_browser_jason_rider_lean_passive"
#: Moore's (k9, c9) of each shipped model (scripts/rider_lean_models.py).
HIP = {FREE: (0.0, 0.0), PASSIVE: (128.0, 50.0)}


def moore_eigenvalues(name: str, speeds) -> np.ndarray | None:
    """BicycleParameters' eigenvalues of Moore's model at ``speeds`` (the six lateral ones: his twelve
    less the six that do not feed back), or None where it is not installed."""
    try:
        from bicycleparameters.models import MooreRiderLean2012Model
        from bicycleparameters.parameter_dicts import mooreriderlean2012_browser_jason
        from bicycleparameters.parameter_sets import MooreRiderLean2012ParameterSet
    except ImportError:
        return None
    model = MooreRiderLean2012Model(MooreRiderLean2012ParameterSet(mooreriderlean2012_browser_jason))
    k9, c9 = HIP[name]
    lateral = [3, 5, 7, 8, 10, 11]
    out = []
    for v in speeds:
        A, _ = model.form_state_space_matrices(v=float(v), k9=k9, c9=c9)
        out.append(np.linalg.eigvals(A[np.ix_(lateral, lateral)]))
    return np.array(out)


def build_figure():
    fig, axes = plt.subplots(1, 3, figsize=(15.0, 5.2), layout="constrained", sharey=True)
    results = {}
    rigid = load_model(find_model(PASSIVE)).frozen
    result = eigenvalues(benchmark_coefficients(rigid), SPEEDS)
    draw_eigenvalues(axes[0], result)
    axes[0].legend(fontsize=7, loc="lower left")
    axes[0].set_title("rigid rider (upper body welded; Appendix A)", fontsize=10)
    ch = result.characteristic
    results["rigid rider"] = (ch.stable_range, f"weave speed {ch.weave_speed:.6f}, capsize speed {ch.capsize_speed:.6f} m/s")
    for ax, name, title in ((axes[1], PASSIVE, "passive hip: k9 = 128 N m/rad, c9 = 50 N m s/rad"),
                            (axes[2], FREE, "free upper body: k9 = c9 = 0")):
        numerical = numerical_eigenvalues(Bicycle(load_model(find_model(name))), SPEEDS)
        draw_numerical_eigenvalues(ax, numerical)
        reference = moore_eigenvalues(name, SPEEDS[::2])
        if reference is not None:
            v = np.repeat(SPEEDS[::2], reference.shape[1])
            ev = reference.ravel()
            ax.plot(v, ev.real, "o", mfc="none", ms=5.5, mew=0.7, color="tab:orange",
                    label="BicycleParameters MooreRiderLean2012Model")
            ax.plot(v[ev.imag != 0], np.abs(ev.imag[ev.imag != 0]), "o", mfc="none", ms=4.5, mew=0.6,
                    color="tab:orange")
        ax.set_title(title, fontsize=10)
        ax.set_ylabel("")
        ax.legend(fontsize=7, loc="lower left")
        speeds = ", ".join(f"{label} {value:.6f} m/s" for label, value in
                           (("weave speed", numerical.weave_speed), ("capsize speed", numerical.capsize_speed))
                           if value is not None)
        results[name] = (numerical.stable_range, f"branches {', '.join(map(str, numerical.names))}; {speeds}; "
                         "crossings of the largest real part " + (", ".join(
                             f"{c['speed']:.6f} m/s ({c['kind']}, {c['direction']})" for c in numerical.crossings)
                             or "none"))
    axes[0].set_ylim(-12.0, 12.0)
    fig.suptitle("Batavus Browser with rider Jason (Moore 2012): eigenvalues of the lateral motion against "
                 "speed", fontsize=11)
    return fig, results


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("scripts/figures/rider_lean_eigenvalues.png"))
    args = parser.parse_args(argv)
    fig, results = build_figure()
    fig.savefig(args.out, dpi=130)
    plt.close(fig)
    for name, (stable, detail) in results.items():
        print(f"{name}: self-stable {[(round(a, 6), round(b, 6)) for a, b in stable]}; {detail}")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
