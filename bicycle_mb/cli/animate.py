"""The ``animate`` subcommand: an animation of a finished run from its folder.

``bicycle-mb animate RUN_DIR [--out FILE] [--fps N] [--speedup X] [--view 3d|top|rear]`` reads
``trajectory.csv`` (and the model named in ``summary.json``, or ``--model``) and writes a GIF (Pillow)
or, for ``--out *.mp4`` where ffmpeg is installed, an MP4; see :mod:`bicycle_mb.figures.animation`.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from ..model.parameters import MODEL_FILE_HELP

__all__ = ["add_parser", "run"]

VIEWS = ("3d", "top", "rear")  # bicycle_mb.figures.animation.VIEWS (a test checks they agree)


#: The most frames an animation may have (8 minutes at 20 fps; each frame is drawn and held in memory
#: until the file is written): beyond it, lower --fps or raise --speedup, or animate part of the run.
MAX_FRAMES = 10_000
#: The resolution's range (dots per inch): a 6.4 x 4.8 inch frame is 64 x 48 to 3840 x 2880 pixels.
DPI_RANGE = (10.0, 600.0)


def _positive(what: str, low: float = 0.0, high: float = math.inf):
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number ({what})") from None
        if not (value > 0 and math.isfinite(value)):
            raise argparse.ArgumentTypeError(f"{text!r}: must be positive and finite ({what})")
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"{text!r}: must be between {low:g} and {high:g} ({what})")
        return value
    return parse


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "animate", help="animate a finished run (GIF, or MP4 with ffmpeg) from its folder",
        description="Animate a run written by `bicycle-mb simulate` from its trajectory.csv: both wheels as "
                    "circles in their planes, the rear frame and the fork as lines through the axles, the steer "
                    "axis, the mass centres and the ground tracks of both contacts, with the clock and the lean "
                    "and steer angles; the camera follows the bicycle.  The bodies are placed by the simulation's "
                    "own kinematics at the recorded coordinates, one recorded sample per frame (the one nearest "
                    "the frame's time), so the drawn wheels touch the ground at the recorded contact points.  "
                    "Frames: floor(t_end * fps / speedup) + 1.")
    p.add_argument("run_dir", metavar="RUN_DIR", help="folder of a run (holding trajectory.csv and summary.json)")
    p.add_argument("--out", metavar="FILE", default=None,
                   help="animation file, .gif or .mp4 (MP4 needs ffmpeg; default RUN_DIR/animation_<view>.gif)")
    p.add_argument("--fps", type=_positive("frames per second"), default=20.0,
                   help="frames per second of the animation (default 20)")
    p.add_argument("--speedup", type=_positive("factor on real time"), default=1.0,
                   help="how many times faster than real time the run plays (default 1; 0.25 is slow motion)")
    p.add_argument("--view", choices=VIEWS, default="3d",
                   help="3d (from behind and to the right, turning with the bicycle), top (from above, y down "
                        "the page) or rear (from behind along the heading); default 3d")
    p.add_argument("--model", metavar="MODEL", default=None,
                   help=f"{MODEL_FILE_HELP}: the run's bicycle (default: the model file named in summary.json)")
    p.add_argument("--dpi", type=_positive("dots per inch", *DPI_RANGE), default=80.0,
                   help=f"resolution: the frames are 6.4 x 4.8 inches at this many dots per inch, {DPI_RANGE[0]:g} to "
                        f"{DPI_RANGE[1]:g} (default 80)")
    p.set_defaults(run=run)
    return p


def run(args) -> int:
    from ..errors import ScenarioError
    from ..figures.animation import frame_count, write_animation
    from ..motion.replay import load_run

    recorded = load_run(args.run_dir)
    frames = frame_count(float(recorded.t[-1] - recorded.t[0]), args.fps, args.speedup)
    if frames > MAX_FRAMES:
        raise ScenarioError(f"--fps {args.fps:g} --speedup {args.speedup:g}: {frames} frames for the run's "
                            f"{recorded.t[-1] - recorded.t[0]:g} s; at most MAX_FRAMES = {MAX_FRAMES} (lower --fps or "
                            f"raise --speedup)")
    bicycle = recorded.bicycle(args.model)
    out = Path(args.out) if args.out else recorded.folder / f"animation_{args.view}.gif"
    if out.suffix.lower() not in (".gif", ".mp4"):
        raise ScenarioError(f"--out = {str(out)!r}: the animation is written as .gif or .mp4")
    if out.suffix.lower() == ".mp4":
        from ..figures.animation import ffmpeg_available

        if not ffmpeg_available():
            raise ScenarioError(f"--out = {str(out)!r}: MP4 needs ffmpeg, which is not installed here; "
                                f"write a .gif instead")
    if not out.parent.is_dir():
        raise ScenarioError(f"--out = {str(out)!r}: the folder {str(out.parent)!r} does not exist")
    title = f"{recorded.name} ({recorded.mode or 'mode not recorded'}), {args.view} view"
    if args.speedup != 1.0:
        title += f", {args.speedup:g}x real time"
    tty = sys.stderr.isatty()

    def progress(i: int, n: int) -> None:
        if tty and (i == n or i % 10 == 0):
            sys.stderr.write(f"\ranimate: frame {i} / {n}")
            sys.stderr.flush()

    path, n = write_animation(bicycle, recorded.columns, out, fps=args.fps, speedup=args.speedup, view=args.view,
                              title=title, dpi=args.dpi, progress=progress)
    if tty:
        sys.stderr.write("\n")
    print(f"{recorded.name}: {n} frames at {args.fps:g} fps ({args.speedup:g}x real time, t = 0 to "
          f"{recorded.t[-1]:g} s), {args.view} view; written to {path}")
    return 0
