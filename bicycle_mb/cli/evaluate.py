"""The ``evaluate`` subcommand: the constrained dynamics at one state of the rolling bicycle.

Reads a bicycle parameter file and the independent coordinates and speeds from the command line, solves
the pitch (front contact) and the dependent rates (no-slip), and prints the state, rates, accelerations,
contact forces, drive torque, energies and constraint residuals, by coordinate name, or with ``--json``
the object of :meth:`bicycle_mb.model.dynamics.Evaluation.as_dict`.  Bad input (a state the rolling bicycle
cannot take, a non-finite value, an unreadable model file) raises a
:class:`~bicycle_mb.errors.BicycleError` naming the values, which :func:`bicycle_mb.cli.main` reports in
one line with exit status 2.
"""

from __future__ import annotations

import argparse
import json
import math

from ..model.conventions import COORDINATES
from ..errors import ConfigurationError
from .registry import add_model_argument, model_path

__all__ = ["add_parser", "run"]

#: :data:`bicycle_mb.model.dynamics.MODES`, spelled out so that building the command-line parser does not import
#: Pinocchio (the dynamics are imported when the command runs); a test checks the two agree.
MODES = ("constant-energy", "constant-speed")
CONSTANT_ENERGY = MODES[0]


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "evaluate", help="accelerations, contact forces and energies at one state of the rolling bicycle",
        description="Evaluate the nonlinear constrained equations of motion at one state.  The pitch is solved "
                    "from the front contact condition and the rates of x, y, yaw, pitch and front wheel from the "
                    "no-slip conditions; prints coordinates, rates, accelerations, the ground's contact forces on "
                    "the wheels (ground axes: x forward, y right, z down), the drive torque, energies and "
                    "constraint residuals.  Angles in rad, rates in rad/s, torques in N m.  Exits 2, naming the values, when the state is not one the "
                    "rolling bicycle can take.")
    add_model_argument(p)
    p.add_argument("--lean", type=float, metavar="RAD", required=True,
                   help="lean (roll) of the rear frame, rad, positive right")
    p.add_argument("--steer", type=float, metavar="RAD", required=True,
                   help="steer angle of the front frame about the steer axis, rad, positive right")
    p.add_argument("--yaw", type=float, metavar="RAD", default=0.0,
                   help="heading of the rear frame about the downward z axis, rad (default 0)")
    p.add_argument("--lean-rate", type=float, metavar="RAD_S", required=True, help="lean rate, rad/s")
    p.add_argument("--steer-rate", type=float, metavar="RAD_S", required=True, help="steer rate, rad/s")
    p.add_argument("--rear-wheel-rate", type=float, metavar="RAD_S", required=True,
                   help="rear wheel rate relative to the rear frame, rad/s (forward rolling is negative: "
                        "v = -rR * rate upright)")
    p.add_argument("--lean-torque", type=float, metavar="N_M", default=0.0,
                   help="external torque on the rear frame about its heading axis, N m (default 0)")
    p.add_argument("--steer-torque", type=float, metavar="N_M", default=0.0,
                   help="steer torque between rear and front frame, N m (default 0)")
    p.add_argument("--mode", choices=MODES, default=CONSTANT_ENERGY,
                   help="constant-energy: rear wheel free (default); constant-speed: rear wheel rate held by the "
                        "drive torque it takes")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object: mode, coordinates, rates, accelerations (keyed by coordinate "
                        "name), contact_forces (rear, front: [x, y, z] N), drive_torque, energy, residuals")
    p.set_defaults(run=run)
    return p


def run(args) -> int:
    """Evaluate and print; returns 0.

    Raises
    ------
    BicycleError
        For bad input (the message names the values); :func:`bicycle_mb.cli.main` prints it as
        ``bicycle-mb: error: <message>`` and exits with status 2.
    """
    result = _evaluate(args)
    if args.json:
        print(json.dumps(result.as_dict(), allow_nan=False))
    else:
        print(format_evaluation(result, model=args.model or "meijaard2007_benchmark (embedded)"))
    return 0


def _evaluate(args):
    from ..model.dynamics import Bicycle, Loads

    inputs = {"lean": args.lean, "steer": args.steer, "yaw": args.yaw, "lean rate": args.lean_rate,
              "steer rate": args.steer_rate, "rear wheel rate": args.rear_wheel_rate,
              "lean torque": args.lean_torque, "steer torque": args.steer_torque}
    bad = [f"{k} = {v!r}" for k, v in inputs.items() if not math.isfinite(v)]
    if bad:
        raise ConfigurationError(f"{', '.join(bad)}: every value must be a finite number")
    bike = Bicycle.from_file(model_path(args.model))
    state = bike.state(lean=args.lean, steer=args.steer, yaw=args.yaw, lean_rate=args.lean_rate,
                       steer_rate=args.steer_rate, rear_wheel_rate=args.rear_wheel_rate)
    result = bike.evaluate(state, Loads(lean_torque=args.lean_torque, steer_torque=args.steer_torque), args.mode)
    values = [*result.qddot, *result.contact_forces["rear"], *result.contact_forces["front"], result.drive_torque,
              result.kinetic_energy, result.potential_energy, *state.qdot]
    if not all(math.isfinite(v) for v in values):
        raise ConfigurationError(
            f"the equations of motion gave non-finite values at lean = {args.lean!r} rad, steer = {args.steer!r} "
            f"rad, rates {args.lean_rate!r}, {args.steer_rate!r}, {args.rear_wheel_rate!r} rad/s")
    return result


def format_evaluation(result, model: str = "") -> str:
    """A readable table of an :class:`~bicycle_mb.model.dynamics.Evaluation`, by coordinate name."""
    state = result.state
    drive = ("applied" if result.mode == CONSTANT_ENERGY
             else "taken by the prescribed rear wheel rate")
    lines = [f"{model}: {result.mode} evaluation" if model else f"{result.mode} evaluation", ""]
    lines.append(f"{'coordinate':<12} {'value':>22} {'':<4} {'rate':>22} {'':<6} {'acceleration':>22}")
    for c in COORDINATES:
        lines.append(f"{c.name:<12} {state.coordinate(c.name): .15e} {c.unit:<4} {state.rate(c.name): .15e} "
                     f"{c.rate_unit:<6} {result.accelerations[c.name]: .15e} {c.unit}/s^2")
    lines.append("")
    lines.append(f"{'contact force (N)':<18} {'x':>22} {'y':>22} {'z':>22} {'normal':>22}")
    for wheel in ("rear", "front"):
        fx, fy, fz = result.contact_forces[wheel]
        lines.append(f"{wheel:<18} {fx: .15e} {fy: .15e} {fz: .15e} {result.normal_force(wheel): .15e}")
    lines.append("  (force of the ground on the wheel, ground axes: x forward, y right, z down)")
    lines.append("")
    lines.append(f"drive torque            {result.drive_torque: .15e} N m ({drive})")
    lines.append(f"kinetic energy          {result.kinetic_energy: .15e} J")
    lines.append(f"potential energy        {result.potential_energy: .15e} J")
    lines.append(f"total energy            {result.total_energy: .15e} J")
    lines.append(f"applied power           {result.applied_power: .15e} W")
    lines.append(f"holonomic residual      {result.holonomic_residual: .3e} m")
    lines.append(f"nonholonomic residual   {result.nonholonomic_residual: .3e} m/s")
    return "\n".join(lines)
