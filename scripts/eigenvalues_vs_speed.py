"""Reproduce figure 3 of Meijaard et al. (2007) from this project's own results.

Reads a bicycle parameter file (default: the embedded benchmark bicycle), computes the eigenvalues
against speed from the analytic Appendix A coefficients and from the finite-difference linearization
of the nonlinear model in both modes, and writes one PNG with all three overlaid: the analytic
eigenvalues as continuous branches (real parts solid, imaginary parts dashed, coloured by mode where
the mode's name applies), the numerical ones as markers, the self-stable range shaded and the
double-root, weave and capsize speeds v_d, v_w, v_c marked.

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
from bicycle_mb.linear.eigen import eigenvalues  # noqa: E402
from bicycle_mb.linear.linearize import linearize  # noqa: E402
from bicycle_mb.figures.eigenvalues import draw_eigenvalues  # noqa: E402

#: Speeds (m/s) of the analytic branches and of the numerical markers.
FINE_SPEEDS = np.linspace(0.0, 10.0, 1001)
COARSE_SPEEDS = np.linspace(0.0, 10.0, 41)


def _speed_text(v) -> str:
    return "none" if v is None else f"{v:.6f}"


def build_figure(bike: Bicycle):
    """The figure and what is drawn on it.

    Returns
    -------
    fig : matplotlib.figure.Figure
    drawn : dict
        ``analytic``: the :class:`~bicycle_mb.linear.eigen.EigenResult` at :data:`FINE_SPEEDS`;
        ``lines``: :func:`bicycle_mb.figures.eigenvalues.draw_eigenvalues`'s lines and marked speeds;
        ``numerical``: ``{mode: (real-part Line2D, imaginary-part Line2D)}`` of the markers.
    """
    analytic = eigenvalues(benchmark_coefficients(bike.parameters), FINE_SPEEDS)
    found = analytic.characteristic
    fig, ax = plt.subplots(figsize=(7, 5))
    lines = draw_eigenvalues(ax, analytic)
    numerical = {}
    for mode, marker, color in zip(MODES, ("o", "x"), ("tab:red", "tab:blue")):
        coeffs = linearize(bike, speed=5.0, mode=mode).coefficients
        num = eigenvalues(coeffs, COARSE_SPEEDS, characteristic=False).eigenvalues
        v = np.repeat(COARSE_SPEEDS, 4)
        (re,) = ax.plot(v, num.real.ravel(), marker, color=color, ms=4, mfc="none",
                        label=f"numerical ({mode}), Re", gid=f"numerical {mode} real")
        im = num.imag.ravel()
        (up,) = ax.plot(v[im > 0], im[im > 0], marker, color=color, ms=3, alpha=0.6,
                        gid=f"numerical {mode} imag")
        numerical[mode] = (re, up)
    ax.set_ylim(-10, 10)
    ax.set_ylabel("eigenvalue (1/s)")
    ax.set_title(f"{bike.name}: eigenvalues against speed (v_d = {_speed_text(found.double_root_speed)}, "
                 f"v_w = {_speed_text(found.weave_speed)}, v_c = {_speed_text(found.capsize_speed)} m/s)",
                 fontsize=9)
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles))
    ax.legend(unique.values(), unique.keys(), fontsize=8, loc="lower right", framealpha=0.9)
    fig.tight_layout()
    return fig, {"analytic": analytic, "lines": lines, "numerical": numerical}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("model", nargs="?", help="parameter file (default: embedded benchmark)")
    ap.add_argument("--out", default="eigenvalues_vs_speed.png", help="output PNG")
    args = ap.parse_args(argv)
    fig, _ = build_figure(Bicycle.from_file(args.model))
    try:
        fig.savefig(args.out, dpi=130)
    finally:
        plt.close(fig)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
