"""Figures, as plain functions that take results and write an image file.

The Agg backend is selected before pyplot is imported, so that plotting works without a
display (command line, CI).  Each function opens its own figure and closes it when done.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from ..linear.eigen import MODE_NAMES, EigenResult  # noqa: E402
from ..errors import BicycleError  # noqa: E402

__all__ = ["MODE_COLORS", "plot_eigenvalues", "supported_formats"]

#: Colour of each mode in every figure.
MODE_COLORS: dict[str, str] = {"weave": "tab:blue", "capsize": "tab:red", "castering": "tab:green"}


_FORMATS: dict[str, str] = dict(Figure().canvas.get_supported_filetypes())


def supported_formats() -> dict[str, str]:
    """Image formats the figures can be written in: ``{extension: description}``."""
    return dict(_FORMATS)


def _output_path(path) -> Path:
    """The output path, checked: a known image extension and an existing directory."""
    path = Path(path)
    suffix = path.suffix.lower().lstrip(".")
    if suffix not in _FORMATS:
        raise BicycleError(f"cannot write figure {str(path)!r}: unknown image format {path.suffix!r}; use one of "
                           f"{', '.join('.' + k for k in sorted(_FORMATS))}")
    if not path.parent.is_dir():
        raise BicycleError(f"cannot write figure {str(path)!r}: directory {str(path.parent)!r} does not exist")
    return path


def plot_eigenvalues(result: EigenResult, path, title: str | None = None) -> Path:
    """Eigenvalues against forward speed, in the style of Meijaard et al. (2007), figure 3.

    Real parts solid, imaginary parts dashed (the weave's positive one; the other modes
    are real), one colour per mode, labelled.  If ``result.characteristic`` is set, the
    self-stable speed range is shaded and the weave and capsize speeds are marked.

    Parameters
    ----------
    result : EigenResult
        From :func:`bicycle_mb.linear.eigen.eigenvalues`; its speeds should be increasing.
    path : str or Path
        Output image file; the format follows the extension (.png, .pdf, .svg, ...).
    title : str, optional
        Figure title.

    Returns
    -------
    Path
        The file written.
    """
    path = _output_path(path)
    v = result.speeds
    eigs = result.eigenvalues
    fig, ax = plt.subplots(figsize=(7.0, 4.8), layout="constrained")
    try:
        found = result.characteristic
        if found is not None:
            for k, (start, stop) in enumerate(found.stable_range):
                ax.axvspan(start, stop, color="0.88", zorder=0, label="self-stable" if k == 0 else None)
            # v_w label to the left of its line, v_c to the right: they may be close.
            for speed, name, dx, ha in ((found.weave_speed, "$v_w$", -3, "right"),
                                        (found.capsize_speed, "$v_c$", 3, "left")):
                if speed is not None:
                    ax.axvline(speed, color="0.4", lw=0.8, ls=":")
                    ax.annotate(f"{name} = {speed:.3f} m/s", (speed, 1.0), xycoords=("data", "axes fraction"),
                                xytext=(dx, -12), textcoords="offset points", fontsize=8, color="0.3", ha=ha)
        labelled = set()
        for col, mode in enumerate(MODE_NAMES):
            color = MODE_COLORS[mode]
            ax.plot(v, eigs[:, col].real, color=color, lw=1.6,
                    label=f"{mode} (real part)" if mode not in labelled else None)
            labelled.add(mode)
        weave_im = np.abs(eigs[:, 0].imag)
        weave_im = np.where(weave_im > 0.0, weave_im, np.nan)  # no imaginary part while real
        ax.plot(v, weave_im, color=MODE_COLORS["weave"], lw=1.2, ls="--", label="weave (imaginary part)")
        # Weave below its curve, capsize above: at high speed the two run close together.
        for col, mode, dy, va in ((0, "weave", -4, "top"), (2, "capsize", 4, "bottom"), (3, "castering", 4, "bottom")):
            i = len(v) // 8 if mode == "castering" else (3 * len(v)) // 4
            ax.annotate(mode, (v[i], eigs[i, col].real), xytext=(0, dy), textcoords="offset points",
                        color=MODE_COLORS[mode], fontsize=9, ha="center", va=va)
        ax.axhline(0.0, color="k", lw=0.6)
        # Frame the weave and capsize branches; castering runs off the bottom, as in the paper.
        shown = np.concatenate([eigs[:, :3].real.ravel(), weave_im[np.isfinite(weave_im)]])
        if shown.size and np.all(np.isfinite(shown)):
            top = max(float(np.max(np.abs(shown))), 1e-12)
            ax.set_ylim(-1.1 * top, 1.1 * top)
        ax.set_xlim(float(v.min()), float(v.max()) if v.max() > v.min() else float(v.min()) + 1.0)
        ax.set_xlabel("forward speed v (m/s)")
        ax.set_ylabel("eigenvalue real part (solid), imaginary part (dashed) (1/s)")
        if title:
            ax.set_title(title)
        ax.legend(fontsize=8, loc="lower right")
        fig.savefig(path, dpi=150)
    finally:
        plt.close(fig)
    return path
