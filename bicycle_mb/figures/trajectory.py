"""Figures of a simulated trajectory (matplotlib, Agg canvas; no pyplot, no global state).

Each function takes the sampled columns by name (``SimulationResult.columns``, or the columns of a
``trajectory.csv`` read back), writes one figure and returns its path.  Units are those of
:data:`bicycle_mb.motion.result.COLUMN_UNITS`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..linear.analytic import benchmark_coefficients
from ..linear.eigen import characteristic_speeds

__all__ = ["plot_lean_steer", "plot_speed", "plot_energy", "plot_ground_tracks", "plot_all", "draw_run_figures", "FIGURES"]

#: File name of each figure that :func:`plot_all` writes.
FIGURES = {
    "lean_steer": "lean_steer.png",
    "speed": "speed.png",
    "energy": "energy.png",
    "ground_tracks": "ground_tracks.png",
}


def _figure(rows: int = 1, height: float = 3.6) -> tuple[Figure, list]:
    fig = Figure(figsize=(8.0, height * rows), layout="constrained")
    FigureCanvasAgg(fig)
    axes = [fig.add_subplot(rows, 1, i + 1) for i in range(rows)]
    return fig, axes


def _save(fig: Figure, path) -> Path:
    path = Path(path)
    fig.savefig(path, dpi=110)
    return path


def _title(fig: Figure, title: str | None) -> None:
    if title:
        fig.suptitle(title, fontsize=10)


def plot_lean_steer(columns: Mapping[str, np.ndarray], path, *, title: str | None = None) -> Path:
    """Lean and steer (rad) and their rates (rad/s) against time (s)."""
    fig, (ax_angle, ax_rate) = _figure(2, 3.0)
    t = columns["t"]
    ax_angle.plot(t, columns["lean"], label="lean")
    ax_angle.plot(t, columns["steer"], label="steer")
    ax_angle.set_ylabel("angle (rad)")
    ax_rate.plot(t, columns["lean_rate"], label="lean rate")
    ax_rate.plot(t, columns["steer_rate"], label="steer rate")
    ax_rate.set_ylabel("rate (rad/s)")
    ax_rate.set_xlabel("t (s)")
    for ax in (ax_angle, ax_rate):
        ax.axhline(0.0, color="0.7", lw=0.6)
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    _title(fig, title)
    return _save(fig, path)


def plot_speed(columns: Mapping[str, np.ndarray], path, *, title: str | None = None,
               weave_speed: float | None = None, capsize_speed: float | None = None) -> Path:
    """Forward speed of the rear contact (m/s) against time (s), with the self-stable range's ends
    as reference lines when given."""
    fig, (ax,) = _figure(1)
    t = columns["t"]
    ax.plot(t, columns["speed"], label="forward speed of the rear contact")
    for value, label, style in ((weave_speed, "weave speed", "--"), (capsize_speed, "capsize speed", ":")):
        if value is not None:
            ax.axhline(value, color="0.4", ls=style, lw=0.9, label=f"{label} {value:.3f} m/s")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("speed (m/s)")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    _title(fig, title)
    return _save(fig, path)


def plot_energy(columns: Mapping[str, np.ndarray], path, *, title: str | None = None) -> Path:
    """Kinetic, potential and total energy (J), and the total's change relative to its initial value."""
    fig, (ax, ax_rel) = _figure(2, 3.0)
    t = columns["t"]
    total = columns["total_energy"]
    ax.plot(t, columns["kinetic_energy"], label="kinetic")
    ax.plot(t, columns["potential_energy"], label="potential")
    ax.plot(t, total, label="total", color="k")
    ax.set_ylabel("energy (J)")
    ax.legend(loc="best", fontsize=8)
    e0 = total[0] if len(total) else 1.0
    ax_rel.plot(t, (total - e0) / abs(e0), color="k")
    ax_rel.set_ylabel("(E - E(0)) / |E(0)|")
    ax_rel.set_xlabel("t (s)")
    for a in (ax, ax_rel):
        a.grid(alpha=0.3)
    _title(fig, title)
    return _save(fig, path)


def plot_ground_tracks(columns: Mapping[str, np.ndarray], path, *, title: str | None = None) -> Path:
    """Paths of the rear and front contact points on the ground (m), seen from above.

    Ground axes are x forward and y to the right with z down, so seen from above y points down the
    page: the y axis is drawn inverted, and a right turn curves downward.
    """
    fig, (ax,) = _figure(1, 4.5)
    ax.plot(columns["x"], columns["y"], label="rear contact")
    ax.plot(columns["front_contact_x"], columns["front_contact_y"], label="front contact", lw=0.9)
    ax.plot(columns["x"][:1], columns["y"][:1], "ko", ms=3, label="start")
    ax.set_xlabel("x (m, forward)")
    ax.set_ylabel("y (m, to the right)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.invert_yaxis()
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    _title(fig, title)
    return _save(fig, path)


def plot_all(columns: Mapping[str, np.ndarray], folder, *, title: str | None = None,
             weave_speed: float | None = None, capsize_speed: float | None = None) -> list[Path]:
    """Write every figure of :data:`FIGURES` into ``folder``; returns their paths."""
    folder = Path(folder)
    return [
        plot_lean_steer(columns, folder / FIGURES["lean_steer"], title=title),
        plot_speed(columns, folder / FIGURES["speed"], title=title, weave_speed=weave_speed,
                   capsize_speed=capsize_speed),
        plot_energy(columns, folder / FIGURES["energy"], title=title),
        plot_ground_tracks(columns, folder / FIGURES["ground_tracks"], title=title),
    ]


def _characteristic_speeds(parameters):
    """Weave and capsize speeds of the linearized equations (m/s), or (None, None)."""
    try:
        found = characteristic_speeds(benchmark_coefficients(parameters))
        return found.weave_speed, found.capsize_speed
    except Exception:  # a reference line on a figure is not worth failing the output for
        return None, None


def draw_run_figures(result, folder, scenario=None) -> list[Path]:
    """Every figure of :data:`FIGURES` of a finished run into ``folder``, titled after the scenario
    (if given) with the weave and capsize speeds of its bicycle marked on the speed plot; returns
    their paths.  The ``figures`` argument of :func:`bicycle_mb.motion.output.write_results`."""
    weave = capsize = None
    title = None
    if scenario is not None:
        weave, capsize = _characteristic_speeds(scenario.parameters)
        title = f"{scenario.name} ({scenario.mode}, {result.status} at t = {result.t_end:.3f} s)"
    return plot_all(result.columns, folder, title=title, weave_speed=weave, capsize_speed=capsize)
