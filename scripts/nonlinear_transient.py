"""Reproduce the paper's nonlinear transient from this project's own results.

The benchmark bicycle (or MODEL) starts upright at 4.6 m/s with a lean rate of 0.5 rad/s and runs for
5 s, once at constant speed (rear-wheel rate prescribed, as SPACAR) and once at constant energy
(free coasting).  Writes one PNG with lean, steer and forward speed against time for both modes,
and prints each run's status, residuals, energy drift and cost.

    python scripts/nonlinear_transient.py [MODEL] [--out nonlinear_transient.png]
"""

from __future__ import annotations

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from bicycle_mb.model.dynamics import MODES, Bicycle  # noqa: E402
from bicycle_mb.motion.simulate import simulate  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("model", nargs="?", help="parameter file (default: embedded benchmark)")
    ap.add_argument("--out", default="nonlinear_transient.png", help="output PNG")
    ap.add_argument("--speed", type=float, default=4.6, help="initial forward speed, m/s (default 4.6)")
    ap.add_argument("--lean-rate", type=float, default=0.5, help="initial lean rate, rad/s (default 0.5)")
    ap.add_argument("--duration", type=float, default=5.0, help="duration, s (default 5)")
    args = ap.parse_args(argv)
    bike = Bicycle.from_file(args.model)

    fig, axes = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    for mode, style in zip(MODES, ("-", "--")):
        result = simulate(bike, mode=mode, duration=args.duration, speed=args.speed,
                          initial={"lean_rate": args.lean_rate})
        s = result.summary()
        print(f"{mode:>15}: {s['status']} at t = {s['t_end']:.3f} s; max residuals {s['max_holonomic_residual']:.1e} m, "
              f"{s['max_nonholonomic_residual']:.1e} m/s; energy drift {s['energy_drift_relative']:.2e}; "
              f"{s['n_rhs']} evaluations, {s['wall_time_s']:.3f} s")
        for ax, column, label in zip(axes, ("lean", "steer", "speed"), ("lean (rad)", "steer (rad)", "speed (m/s)")):
            ax.plot(result.t, result[column], style, label=mode)
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
    axes[0].legend()
    axes[-1].set_xlabel("time (s)")
    axes[0].set_title(f"{bike.name}: {args.speed:g} m/s, lean rate {args.lean_rate:g} rad/s", fontsize=10)
    fig.tight_layout()
    fig.savefig(args.out, dpi=130)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
