"""The closed-loop eigenvalues against speed (``bicycle-mb eig --control``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

__all__ = ["plot_closed_loop_eigenvalues"]


def plot_closed_loop_eigenvalues(speeds: np.ndarray, eigs: np.ndarray, path, stable_ranges, *,
                                 title: str | None = None) -> Path:
    """Real parts (solid) and imaginary parts (dotted) of the closed-loop eigenvalues (1/s) against
    speed (m/s), the closed-loop stable ranges shaded; returns the path written."""
    fig = Figure(figsize=(7.5, 4.5), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    for lo, hi in stable_ranges:
        ax.axvspan(lo, hi, color="tab:green", alpha=0.12, lw=0)
    ax.plot(speeds, eigs.real, ".", ms=3, color="k")
    imag = np.abs(eigs.imag)
    v = np.broadcast_to(np.asarray(speeds)[:, None], imag.shape)
    complex_ = imag > 0.0  # a real eigenvalue has no imaginary part to draw
    ax.plot(v[complex_], imag[complex_], ".", ms=2, color="tab:blue")
    ax.plot([], [], ".", color="k", label="real part")
    ax.plot([], [], ".", color="tab:blue", label="|imaginary part| (complex pairs)")
    if stable_ranges:
        ax.fill_between([], [], color="tab:green", alpha=0.12, label="closed loop stable")
    ax.axhline(0.0, color="gray", lw=0.6)
    ax.set_xlabel("forward speed v (m/s)")
    ax.set_ylabel("eigenvalue (1/s)")
    ax.set_ylim(-15, 15)
    ax.legend(loc="lower left", fontsize=8)
    if title:
        ax.set_title(title, fontsize=9)
    path = Path(path)
    fig.savefig(path, dpi=120)
    return path
