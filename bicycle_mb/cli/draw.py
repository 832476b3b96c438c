"""The ``draw`` subcommand: a dimensioned side view of a bicycle in its reference configuration.

``bicycle-mb draw [MODEL] [--out FILE.png]``: MODEL defaults to the embedded benchmark bicycle (Table
1 of Meijaard et al. 2007); the figure is :func:`bicycle_mb.figures.drawing.draw_bicycle`'s.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ..model.parameters import MODEL_FILE_HELP
from .registry import model_path

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "draw", help="side view of a bicycle: wheels, steer axis, trail, wheelbase, mass centres, inertia ellipses",
        description="Draw a bicycle in its upright reference configuration, seen from the right, from the model's "
                    "own kinematics: both wheels, the frames (schematic lines through the axles), the steer axis "
                    "with the trail, wheelbase, steer axis tilt, head angle, fork offset and wheel radii (m, rad, "
                    "deg), the mass centres with their masses (kg), each body's central ellipse of inertia in the "
                    "x-z plane (semi-axes sqrt(eigenvalues of [[Izz, -Ixz], [-Ixz, Ixx]] / m) along its "
                    "eigenvectors), and a table of the mass centres and inertia tensors (m, kg m^2).")
    p.add_argument("model", nargs="?", default=None,
                   help=f"{MODEL_FILE_HELP} (default: the embedded Meijaard et al. 2007 benchmark bicycle)")
    p.add_argument("--out", metavar="FILE.png", default=None,
                   help="image file (default ./<model name>.png); the format follows the suffix (png, pdf, svg)")
    p.set_defaults(run=run)
    return p


def run(args) -> int:
    from ..errors import ScenarioError
    from ..figures.drawing import draw_bicycle
    from ..model.dynamics import Bicycle

    bicycle = Bicycle.from_file(model_path(args.model))
    out = Path(args.out) if args.out else Path.cwd() / f"{bicycle.name}.png"
    if out.suffix.lower() not in (".png", ".pdf", ".svg"):
        raise ScenarioError(f"--out = {str(out)!r}: write a .png, .pdf or .svg file")
    if not out.parent.is_dir():
        raise ScenarioError(f"--out = {str(out)!r}: the folder {str(out.parent)!r} does not exist")
    path = draw_bicycle(bicycle, out)
    print(f"{bicycle.name}: reference configuration drawn to {path}")
    return 0
