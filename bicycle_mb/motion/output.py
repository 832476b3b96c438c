"""Writing a run's results into its output folder.

* ``trajectory.csv``: a header row of column names (:data:`bicycle_mb.motion.result.COLUMNS`: ``t``, the eight
  coordinates, their rates ``<coordinate>_rate``, ``speed``, the energies, the constraint residuals, the
  normal forces, ``drive_torque``, ``applied_power``, ``front_contact_x``, ``front_contact_y``), then one
  row per sample, every value with round-trip precision.  Units: :data:`~bicycle_mb.motion.result.COLUMN_UNITS`.
* ``summary.json``: :meth:`bicycle_mb.motion.result.SimulationResult.summary` plus the scenario's settings and
  the names of the files written.  Non-finite numbers (``max_step = inf``) are written as strings.
* figures, when the caller passes a function that draws them (the command line passes
  :func:`bicycle_mb.figures.trajectory.draw_run_figures`; this layer draws nothing itself).

Whatever a run computed is written, whether it completed, fell or failed.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np

from ..errors import ScenarioError
from .result import COLUMNS

__all__ = ["TRAJECTORY_FILE", "SUMMARY_FILE", "default_output_folder", "prepare_output_folder",
           "write_trajectory_csv", "write_summary_json", "write_results", "read_trajectory_csv", "build_summary", "jsonable"]

TRAJECTORY_FILE = "trajectory.csv"
SUMMARY_FILE = "summary.json"


def default_output_folder(scenario_path) -> Path:
    """``./out/<scenario stem>`` under the current working directory."""
    return Path.cwd() / "out" / Path(scenario_path).stem


def prepare_output_folder(folder, *, scenario_path=None) -> Path:
    """Create ``folder`` (and parents) and check that files can be written in it.

    Raises
    ------
    ScenarioError
        Naming the scenario file (if given), the folder and the reason, when the folder cannot be
        created or written to.
    """
    folder = Path(folder)
    where = f"{scenario_path}: " if scenario_path is not None else ""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".write-test-", delete=True):
            pass
    except FileExistsError:
        raise ScenarioError(f"{where}output folder --out = {str(folder)!r}: exists and is not a folder") from None
    except OSError as exc:
        raise ScenarioError(f"{where}output folder --out = {str(folder)!r}: cannot be written "
                            f"({exc.strerror or exc})") from None
    if not folder.is_dir():
        raise ScenarioError(f"{where}output folder --out = {str(folder)!r}: not a folder")
    return folder


def write_trajectory_csv(result, path) -> Path:
    """The sampled columns of a :class:`~bicycle_mb.motion.result.SimulationResult` as CSV."""
    path = Path(path)
    data = np.column_stack([result.columns[name] for name in COLUMNS]) if len(result.t) else np.zeros((0, len(COLUMNS)))
    lines = [",".join(COLUMNS)]
    lines.extend(",".join(repr(v) for v in row) for row in data.tolist())
    path.write_text("\n".join(lines) + "\n")
    return path


def read_trajectory_csv(path) -> dict[str, np.ndarray]:
    """Read a ``trajectory.csv`` back: ``{column name: array}``."""
    path = Path(path)
    with path.open() as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: data[:, i] for i, name in enumerate(header)}


def jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, np.integer)):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return repr(obj)  # "inf", "-inf", "nan"
    if isinstance(obj, Path):
        return str(obj)
    return obj


def write_summary_json(summary: dict, path) -> Path:
    path = Path(path)
    path.write_text(json.dumps(jsonable(summary), indent=2, allow_nan=False) + "\n")
    return path


def build_summary(result, scenario=None) -> dict:
    """The run's summary with the scenario's settings (``summary.json`` without the file names)."""
    summary = result.summary()
    if scenario is not None:
        summary["scenario"] = scenario.as_dict()
    return summary


def write_results(result, folder, *, scenario=None, figures=None) -> dict:
    """Write ``trajectory.csv``, the figures (if ``figures`` is given) and ``summary.json`` into ``folder``.

    Parameters
    ----------
    result : SimulationResult
    folder : path
    scenario : Scenario, optional
        Its settings go into the summary.
    figures : callable (result, folder, scenario) -> list of Path, optional
        Draws the run's figures into ``folder`` and returns their paths (e.g.
        :func:`bicycle_mb.figures.trajectory.draw_run_figures`); not called for a run with no samples.

    Returns the summary written (with ``files``: the names written, relative to ``folder``).
    """
    folder = Path(folder)
    files = [write_trajectory_csv(result, folder / TRAJECTORY_FILE).name]
    if figures is not None and len(result.t) > 0:
        files.extend(Path(p).name for p in figures(result, folder, scenario))
    summary = build_summary(result, scenario)
    summary["output_folder"] = os.fspath(folder)
    summary["files"] = files + [SUMMARY_FILE]
    write_summary_json(summary, folder / SUMMARY_FILE)
    return summary
