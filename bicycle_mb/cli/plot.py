"""The ``plot`` subcommand: re-draw every figure of a finished run from its folder, without re-simulating.

``bicycle-mb plot RUN_DIR [--model MODEL] [--out DIR]`` reads ``trajectory.csv`` and ``summary.json``
from RUN_DIR (a folder written by ``bicycle-mb simulate``) and writes the figures of
:data:`bicycle_mb.figures.trajectory.FIGURES` into DIR (default RUN_DIR).  The contact forces, which
the CSV holds only as normal forces, are re-derived from the recorded states with the run's model,
mode and loads; a model that does not reproduce the recorded columns is refused (exit 2).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ..model.parameters import MODEL_FILE_HELP
from .registry import model_path

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "plot", help="re-draw every figure of a finished run from its folder (no re-simulation)",
        description="Re-draw the figures of a run written by `bicycle-mb simulate` from its trajectory.csv and "
                    "summary.json: lean and steer, speed, energy (with the work of the applied loads, E - W, "
                    "where loads do work), ground tracks, pitch and yaw, and the normal, lateral and "
                    "longitudinal ground forces on both wheels (N), re-derived from the recorded states with "
                    "the run's model, mode and loads.  Exit status 2 when the folder holds no run or the model "
                    "does not reproduce the recorded normal forces, drive torque, applied power and energy.")
    p.add_argument("run_dir", metavar="RUN_DIR", help="folder of a run (holding trajectory.csv and summary.json)")
    p.add_argument("--model", metavar="MODEL", default=None,
                   help=f"{MODEL_FILE_HELP}: the run's bicycle (default: the model file named in summary.json)")
    p.add_argument("--out", metavar="DIR", default=None, help="folder for the figures (default RUN_DIR)")
    p.set_defaults(run=run)
    return p


def run(args) -> int:
    from ..errors import ScenarioError
    from ..figures.trajectory import draw_recorded_run_figures
    from ..motion.replay import load_run

    recorded = load_run(args.run_dir)
    bicycle = recorded.bicycle(model_path(args.model))
    folder = Path(args.out) if args.out else recorded.folder
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ScenarioError(f"--out = {str(folder)!r}: cannot be created ({exc.strerror or exc})") from None
    paths = draw_recorded_run_figures(recorded, folder, bicycle=bicycle)
    print(f"{recorded.name}: {len(recorded.t)} samples, t = {recorded.t[0]:g} to {recorded.t[-1]:g} s, "
          f"model {bicycle.name}, {recorded.mode}")
    print(f"written to {folder}: {', '.join(p.name for p in paths)}")
    return 0
