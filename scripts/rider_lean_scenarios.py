"""The two shipped leaning-rider scenarios side by side: the passive hip's kick dying away, the free upper body falling.

Runs ``scenarios/rider_lean_passive_coast_5p5.toml`` and ``scenarios/rider_lean_free_fall_6p0.toml`` and
draws, for each, the frame's lean, the steer angle and the upper body's angle on its hip (rad) against
time (s), with the run's energy balance and constraint residuals in the panel's caption.

    python scripts/rider_lean_scenarios.py [--out scripts/figures/rider_lean_scenarios.png]

Also prints each run's end state and accuracy.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from bicycle_mb.model.shipped import find_scenario  # noqa: E402
from bicycle_mb.motion.scenario import load_scenario  # noqa: E402
from bicycle_mb.motion.simulate import run_scenario  # noqa: E402

SCENARIOS = (("rider_lean_passive_coast_5p5", "passive hip at 5.5 m/s (inside its stable range)"),
             ("rider_lean_free_fall_6p0", "free upper body at 6.0 m/s (the rigid rider is self-stable there)"))
CURVES = (("lean", "frame lean", "tab:blue", "-"), ("steer", "steer", "tab:green", "-"),
          ("upper_body", "upper body on the hip", "tab:purple", "--"))


def build_figure():
    fig, axes = plt.subplots(1, 2, figsize=(12.0, 4.6), layout="constrained")
    lines = []
    for ax, (name, title) in zip(axes, SCENARIOS):
        run = run_scenario(load_scenario(find_scenario(name)))
        for column, label, color, style in CURVES:
            ax.plot(run["t"], run[column], style, color=color, lw=1.5, label=label)
        ax.axhline(0.0, color="0.4", lw=0.6)
        ax.set_xlabel("time t (s)")
        ax.set_ylabel("angle (rad)")
        ax.set_title(title, fontsize=10)
        ax.legend(fontsize=8, loc="best")
        accuracy = (f"{run.status}; constraints {run.max_holonomic_residual:.1e} m, "
                    f"{run.max_nonholonomic_residual:.1e} m/s; energy balance {run.max_energy_balance_relative:.1e}")
        ax.text(0.01, 0.01, accuracy, transform=ax.transAxes, fontsize=7, color="0.3", va="bottom")
        lines.append(f"{name}: {run.status} at t = {run['t'][-1]:.3g} s; lean {run['lean'][-1]:.4g}, steer "
                     f"{run['steer'][-1]:.4g}, upper body {run['upper_body'][-1]:.4g} rad; {accuracy}")
    fig.suptitle("Batavus Browser with rider Jason (Moore 2012): the shipped leaning-rider scenarios", fontsize=11)
    return fig, lines


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("scripts/figures/rider_lean_scenarios.png"))
    args = parser.parse_args(argv)
    fig, lines = build_figure()
    fig.savefig(args.out, dpi=130)
    plt.close(fig)
    for line in lines:
        print(line)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
