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

from ..errors import BicycleError  # noqa: E402
from ..linear.eigen import EigenResult  # noqa: E402

__all__ = ["MODE_COLORS", "UNNAMED_COLOR", "draw_eigenvalues", "draw_numerical_eigenvalues", "plot_eigenvalues",
           "plot_numerical_eigenvalues",
           "supported_formats"]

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


#: Colour of a branch where its name does not apply (or the branches are not named).
UNNAMED_COLOR = "0.55"


#: Colours of the modes named after an extra coordinate (a rider's ``upper_body``), in turn.
EXTRA_MODE_COLORS: tuple[str, ...] = ("tab:purple", "tab:orange", "tab:brown", "tab:pink", "tab:olive")


def _branch_color(name, names=()) -> str:
    if name is None:
        return UNNAMED_COLOR
    if name in MODE_COLORS:
        return MODE_COLORS[name]
    extra = [n for n in dict.fromkeys(names) if n is not None and n not in MODE_COLORS]
    return EXTRA_MODE_COLORS[extra.index(name) % len(EXTRA_MODE_COLORS)]


def draw_eigenvalues(ax, result: EigenResult, *, label: bool = True) -> dict:
    """Draw the eigenvalue branches against speed on ``ax``, in the style of Meijaard et al. (2007),
    figure 3.

    Each branch is one continuous line: its real part solid, its imaginary part dashed where
    positive (so each complex pair shows one imaginary line), in its mode's colour where its name
    applies and grey where it does not (:mod:`bicycle_mb.linear.branches`).  If ``result.characteristic``
    is set, the self-stable range is shaded and the double-root, weave and capsize speeds are
    marked.  The speeds are drawn in increasing order, whatever their order in ``result``.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    result : EigenResult
        From :func:`bicycle_mb.linear.eigen.eigenvalues`.
    label : bool
        Give the lines legend labels and name the modes on the curves.

    Returns
    -------
    dict
        ``{"real": [4 Line2D], "imag": [4 Line2D], "speeds": {name: v}}``: the line of each
        branch's real and imaginary part (arrays of the whole sorted speed range, ``nan`` where
        a part is not drawn) and the characteristic speeds marked (m/s).
    """
    order = np.argsort(result.speeds, kind="stable")
    v = result.speeds[order]
    eigs = result.eigenvalues[order]
    modes = result.modes[order]
    names = result.names
    marked = {}
    found = result.characteristic
    if found is not None:
        for k, (start, stop) in enumerate(found.stable_range):
            ax.axvspan(start, stop, color="0.88", zorder=0, label="self-stable" if k == 0 and label else None)
        # v_w label to the left of its line, v_c to the right: they may be close.  v_d lower down.
        for speed, name, dx, dy, ha in ((found.double_root_speed, "v_d", 3, -26, "left"),
                                        (found.weave_speed, "v_w", -3, -12, "right"),
                                        (found.capsize_speed, "v_c", 3, -12, "left")):
            if speed is not None:
                marked[name] = float(speed)
                ax.axvline(speed, color="0.4", lw=0.8, ls=":", gid=name)
                ax.annotate(f"${name}$ = {speed:.3f} m/s", (speed, 1.0), xycoords=("data", "axes fraction"),
                            xytext=(dx, dy), textcoords="offset points", fontsize=8, color="0.3", ha=ha)
    real_lines, imag_lines, labelled = [], [], set()
    for b, name in enumerate(names):
        applies = np.array([m is not None for m in modes[:, b]])
        # Grey underneath for the whole branch, the mode's colour on top where the name applies.
        (line,) = ax.plot(v, eigs[:, b].real, color=UNNAMED_COLOR, lw=1.6, gid=f"branch {b} real")
        real_lines.append(line)
        upper = np.where(eigs[:, b].imag > 0.0, eigs[:, b].imag, np.nan)
        (line,) = ax.plot(v, upper, color=UNNAMED_COLOR, lw=1.2, ls="--", gid=f"branch {b} imag")
        imag_lines.append(line)
        if name is None:
            continue
        text = None
        if label and name not in labelled:
            text = f"{name} (real part)"
            labelled.add(name)
        ax.plot(v, np.where(applies, eigs[:, b].real, np.nan), color=_branch_color(name, names), lw=1.6, label=text)
        if name == "weave" or (name not in MODE_COLORS and np.any(applies & (eigs[:, b].imag > 0.0))):
            ax.plot(v, np.where(applies, upper, np.nan), color=_branch_color(name, names), lw=1.2, ls="--",
                    label=f"{name} (imaginary part)" if label and f"{name} imag" not in labelled else None)
            labelled.add(f"{name} imag")
    if label and any(m is None for m in modes.ravel()):
        ax.plot([], [], color=UNNAMED_COLOR, lw=1.6, label="no name applies" if names[0] is not None
                else "branches not named")
    if label and names[0] is not None:
        # Weave below its curve, capsize above: at high speed the two run close together.
        first = [names.index(n) for n in dict.fromkeys(names) if n not in ("weave", "capsize", "castering")]
        for col, dy, va in ((0, -4, "top"), (2, 4, "bottom"), (3, 4, "bottom"), *((c, -4, "top") for c in first)):
            # castering and the extra coordinates' modes named at low speed, the others at high speed
            target = (3 * len(v)) // 4 if names[col] in ("weave", "capsize") else len(v) // 8
            applies = np.flatnonzero([m is not None for m in modes[:, col]])
            if not applies.size:
                continue
            later = applies[applies >= target]
            i = int(later[0] if later.size else applies[-1])  # a speed at which the name applies
            ax.annotate(names[col], (v[i], eigs[i, col].real), xytext=(0, dy), textcoords="offset points",
                        color=_branch_color(names[col], names), fontsize=9, ha="center", va=va)
    ax.axhline(0.0, color="k", lw=0.6)
    # Frame the weave and capsize branches; castering runs off the bottom, as in the paper.
    framed = [b for b, name in enumerate(names) if name in ("weave", "capsize")] or list(range(len(names)))
    upper = eigs[:, framed].imag[eigs[:, framed].imag > 0.0]
    shown = np.concatenate([eigs[:, framed].real.ravel(), upper])
    if shown.size and np.all(np.isfinite(shown)):
        top = max(float(np.max(np.abs(shown))), 1e-12)
        ax.set_ylim(-1.1 * top, 1.1 * top)
    ax.set_xlim(float(v[0]), float(v[-1]) if v[-1] > v[0] else float(v[0]) + 1.0)
    ax.set_xlabel("forward speed v (m/s)")
    ax.set_ylabel("eigenvalue real part (solid), imaginary part (dashed) (1/s)")
    return {"real": real_lines, "imag": imag_lines, "speeds": marked}


def plot_eigenvalues(result: EigenResult, path, title: str | None = None) -> Path:
    """Eigenvalue branches against forward speed (see :func:`draw_eigenvalues`), written to a file.

    Parameters
    ----------
    result : EigenResult
        From :func:`bicycle_mb.linear.eigen.eigenvalues`; its speeds may be in any order.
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
    fig, ax = plt.subplots(figsize=(7.0, 4.8), layout="constrained")
    try:
        draw_eigenvalues(ax, result)
        if title:
            ax.set_title(title)
        ax.legend(fontsize=8, loc="lower right")
        fig.savefig(path, dpi=150)
    finally:
        plt.close(fig)
    return path


def draw_numerical_eigenvalues(ax, result) -> dict:
    """Draw a :class:`bicycle_mb.linear.numerical_eigen.NumericalEigen` on ``ax``: its branches as
    :func:`draw_eigenvalues` draws the quartic's (named by their dominant coordinate, the self-stable
    ranges shaded, the weave, capsize and double-root speeds marked), and each speed at which the
    largest real part crosses zero as a dashed line.  Returns what :func:`draw_eigenvalues` does."""
    drawn = draw_eigenvalues(ax, result)
    for c in result.crossings:
        if any(abs(c["speed"] - v) < 1e-6 for v in drawn["speeds"].values()):
            continue  # marked already as the weave's or the capsize's speed
        kind = "a real eigenvalue" if c["kind"] == "real" else "a complex pair"
        ax.axvline(c["speed"], color="tab:red" if c["kind"] == "real" else "tab:blue", lw=0.8, ls="--",
                   label=f"v = {c['speed']:.4f} m/s: {kind} crosses zero")
    return drawn


def plot_numerical_eigenvalues(result, path, title: str | None = None) -> Path:
    """The eigenvalues of a :class:`bicycle_mb.linear.numerical_eigen.NumericalEigen` against speed
    (:func:`draw_numerical_eigenvalues`), written to a file."""
    path = _output_path(path)
    fig, ax = plt.subplots(figsize=(7.0, 4.8), layout="constrained")
    try:
        draw_numerical_eigenvalues(ax, result)
        ax.set_title(title or f"{result.model}:\neigenvalues of the lateral state matrix (numerical)", fontsize=10)
        fig.legend(fontsize=8, loc="outside lower center", ncols=2)
        fig.savefig(path, dpi=150)
    finally:
        plt.close(fig)
    return path
