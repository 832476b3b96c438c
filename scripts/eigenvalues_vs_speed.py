"""Reproduce figure 3 of Meijaard et al. (2007) from this project's own results.

Reads a bicycle parameter file (default: the embedded benchmark bicycle), computes the eigenvalues
against speed from the analytic Appendix A coefficients and from the finite-difference linearization
of the nonlinear model in both modes, and writes one PNG with all three overlaid (real parts solid,
imaginary parts dashed, numerical results as markers, the self-stable range shaded).

    python scripts/eigenvalues_vs_speed.py [MODEL] [--out eigenvalues_vs_speed.png]
"""

from __future__ import annotations

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from bicycle_mb import benchmark_coefficients  # noqa: E402
from bicycle_mb.model.dynamics import MODES, Bicycle  # noqa: E402
from bicycle_mb.linear.eigen import characteristic_speeds, eigenvalues  # noqa: E402
from bicycle_mb.linear.linearize import linearize  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("model", nargs="?", help="parameter file (default: embedded benchmark)")
    ap.add_argument("--out", default="eigenvalues_vs_speed.png", help="output PNG")
    args = ap.parse_args(argv)
    bike = Bicycle.from_file(args.model)
    analytic = benchmark_coefficients(bike.parameters)
    fine = np.linspace(0.0, 10.0, 1001)
    coarse = np.linspace(0.0, 10.0, 41)
    ref = eigenvalues(analytic, fine, characteristic=False).eigenvalues
    speeds = characteristic_speeds(analytic, 0.0, 10.0)

    fig, ax = plt.subplots(figsize=(7, 5))
    for lo, hi in speeds.stable_range:
        ax.axvspan(lo, hi, color="tab:green", alpha=0.12, label="self-stable (analytic)")
    for col in range(4):
        ax.plot(fine, ref[:, col].real, "k-", lw=1.2, label="analytic, Re" if col == 0 else None)
        im = np.abs(ref[:, col].imag)
        ax.plot(fine, np.where(im > 0, im, np.nan), "k--", lw=1.0, label="analytic, |Im|" if col == 0 else None)
    for mode, marker, color in zip(MODES, ("o", "x"), ("tab:red", "tab:blue")):
        coeffs = linearize(bike, speed=5.0, mode=mode).coefficients
        num = eigenvalues(coeffs, coarse, characteristic=False).eigenvalues
        ax.plot(np.repeat(coarse, 4), num.real.ravel(), marker, color=color, ms=4, mfc="none",
                label=f"numerical ({mode}), Re")
        im = np.abs(num.imag.ravel())
        ax.plot(np.repeat(coarse, 4)[im > 0], im[im > 0], marker, color=color, ms=3, alpha=0.6)
    ax.set_ylim(-10, 10)
    ax.axhline(0, color="gray", lw=0.5)
    ax.set_xlabel("forward speed v (m/s)")
    ax.set_ylabel("eigenvalue (1/s)")
    ax.set_title(f"{bike.name}: eigenvalues against speed (v_w = {speeds.weave_speed:.6f}, "
                 f"v_c = {speeds.capsize_speed:.6f} m/s)", fontsize=9)
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles))
    ax.legend(unique.values(), unique.keys(), fontsize=8, loc="lower right", framealpha=0.9)
    fig.tight_layout()
    fig.savefig(args.out, dpi=130)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
