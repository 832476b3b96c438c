"""The ``steady-turn`` and ``steady-turns`` subcommands: steady circular motions of the nonlinear
bicycle, the steer torque that holds them, and their stability.

``steady-turn [MODEL] --lean L (--speed V | --hands-free) [--json]`` solves the turns at one lean
(:func:`bicycle_mb.motion.steady_turn.steady_turns`); ``steady-turns [MODEL] --lean A:B:N (--speed V |
--hands-free) [--json] [--plot FILE]`` follows their families along lean by continuation
(:func:`bicycle_mb.motion.turn_family.turn_family`).  A lean at or past 90 degrees, a speed that is
not positive, or no turn in the search range is bad input: exit status 2 with the message.
"""

from __future__ import annotations

import argparse
import math

from ..errors import BicycleError
from ..model.parameters import MODEL_FILE_HELP
from .registry import format_complex, model_path, print_json

__all__ = ["add_turn_parser", "add_family_parser", "run_turn", "run_family", "parse_leans"]

_MODES = ("constant-speed", "constant-energy")


#: The most leans a family is followed over (about 30 ms each on this machine: a minute at most).
MAX_LEANS = 2001


def parse_leans(text: str) -> list[float]:
    """``START:STOP:COUNT`` (rad, rad, integer) -> COUNT leans equally spaced from START to STOP."""
    parts = text.split(":")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"{text!r} is not START:STOP:COUNT (leans in rad, e.g. 0:1:101)")
    try:
        start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: START and STOP must be numbers (rad), COUNT a whole "
                                         f"number") from None
    if not (abs(start) < math.pi / 2 and abs(stop) < math.pi / 2):
        raise argparse.ArgumentTypeError(f"{text!r}: leans must be finite and within (-pi/2, pi/2) rad")
    if stop < start:
        raise argparse.ArgumentTypeError(f"{text!r}: STOP ({stop!r} rad) is below START ({start!r} rad)")
    if not 1 <= count <= MAX_LEANS or (count == 1 and stop != start):
        raise argparse.ArgumentTypeError(f"{text!r}: COUNT must be between 1 and {MAX_LEANS} (1 only with START == "
                                         f"STOP): a family takes about 30 ms a lean, so at most about a minute")
    if count == 1:
        return [start]
    return [start + (stop - start) * k / (count - 1) for k in range(count)]


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("model", metavar="MODEL", nargs="?", default=None,
                   help=MODEL_FILE_HELP + " (default: the embedded benchmark bicycle)")
    group = p.add_mutually_exclusive_group(required=True)
    group.add_argument("--speed", type=float, metavar="M_S",
                       help="forward speed v, m/s (> 0): solve steer and the steer torque that holds the turn")
    group.add_argument("--hands-free", action="store_true",
                       help="steer torque zero: solve speed and steer (all turns with 0 < v <= 30 m/s and "
                            "|steer| < pi/2)")


_JSON_HELP = ("lean, steer, pitch (rad), speed (m/s), yaw_rate (rad/s, positive turning right), radius and "
              "front_radius (m, of the rear and front contacts' circles, positive turning right, null for straight "
              "running), rear_wheel_rate, front_wheel_rate (rad/s, relative to their frames), steer_torque (N m), "
              "contact_forces {rear, front: [x, y, z] N, ground axes}, residual (rad/s^2, largest independent "
              "acceleration) and linearization {constant_speed, constant_energy: {eigenvalues: [[re, im], ...] "
              "1/s, stable, leading_real_part, family_eigenvalue (constant energy)}}")


def parse_hold(text: str) -> tuple[str, float]:
    """``JOINT=RAD`` -> (name, angle); the name is checked against the model later."""
    name, sep, value = text.partition("=")
    if not sep or not name.strip():
        raise argparse.ArgumentTypeError(f"{text!r} is not JOINT=RAD (e.g. upper_body=0.1)")
    try:
        angle = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: the angle {value!r} is not a number (rad)") from None
    if not abs(angle) < math.pi / 2:
        raise argparse.ArgumentTypeError(f"{text!r}: a held joint's angle must be finite and within pi/2 of "
                                         f"upright (rad)")
    return name.strip(), angle


def add_turn_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "steady-turn", help="steady turns at one lean: steer, steer torque or speed, radius, stability",
        description="Steady circular motions of the nonlinear bicycle at a given lean (rad): constant lean, "
                    "steer and pitch, no lean or drive torque.  Given a speed, the steer angle and the steer "
                    "torque (N m) that holds the turn; hands-free, the speeds (m/s) and steer angles.  Every turn "
                    "with |steer| < pi/2 (and hands-free 0 < v <= 30 m/s) is found and listed, with its "
                    "linearization's eigenvalues (1/s) at constant speed and at constant energy.")
    _common(p)
    p.add_argument("--lean", type=float, metavar="RAD", required=True,
                   help="lean of the rear frame, rad (|lean| < pi/2), positive right")
    p.add_argument("--hold", action="append", type=parse_hold, metavar="JOINT=RAD", default=[],
                   help="an assembled model's joint (a rider's upper_body) held at this angle (rad, |angle| < "
                        "pi/2) by a torque of its own, which the turn reports (N m; JSON joint_torques); repeat for "
                        "more joints.  Without it every joint takes its steady angle, the torque at it zero")
    p.add_argument("--json", action="store_true",
                   help="print {model, solutions: [...]}, each solution with " + _JSON_HELP
                        + "; on an assembled model also extra {joint: rad} and, with --hold, joint_torques "
                          "{joint: N m}")
    p.set_defaults(run=run_turn)
    return p


def add_family_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "steady-turns", help="families of steady turns along lean, by continuation; folds, stability changes",
        description="Follow the branches of steady turns along lean by pseudo-arclength continuation (given "
                    "speed: from straight running; hands-free: from the bifurcations of straight running, plus "
                    "any other branch a coarse search finds), and report each branch's turns at the requested "
                    "leans, its folds and where its stability changes.  Angles in rad, speed in m/s, torque in "
                    "N m, eigenvalues in 1/s.")
    _common(p)
    p.add_argument("--lean", type=parse_leans, metavar="START:STOP:COUNT", required=True,
                   help="leans (rad) at which turns are reported: COUNT equally spaced from START to STOP (write "
                        "--lean=-0.5:0.5:21 when START is negative)")
    p.add_argument("--json", action="store_true",
                   help="print {model, speed, hands_free, turns: [...], folds, stability_changes}, each turn with a "
                        "branch number and " + _JSON_HELP)
    p.add_argument("--hold", action="append", type=parse_hold, metavar="JOINT=RAD", default=[],
                   help="as for steady-turn: an assembled model's joint held at this angle by its own torque, "
                        "reported for each turn; repeat for more joints")
    p.add_argument("--plot", metavar="FILE",
                   help="also write a figure: steer angle and steer torque (hands-free: speed) against lean, "
                        "stable parts solid, unstable dashed; format from the extension")
    p.add_argument("--stability", choices=_MODES, default=None,
                   help="the linearization whose verdict the figure draws (default: constant-speed with --speed, "
                        "constant-energy hands-free, where nothing holds the speed)")
    p.set_defaults(run=run_family)
    return p


def _bicycle(model):
    from ..model.dynamics import Bicycle

    return Bicycle.from_file(model_path(model))


def _check_speed(args) -> None:
    if args.speed is not None and not (math.isfinite(args.speed) and args.speed > 0):
        raise BicycleError(f"--speed {args.speed!r}: a steady turn needs a positive, finite speed (m/s)")


def _eigen_text(lin) -> str:
    return ", ".join(format_complex(z) for z in lin.eigenvalues)


def _print_turn(turn, label: str = "") -> None:
    radius = "straight" if not math.isfinite(turn.radius) else f"{turn.radius:.6g} m"
    print(f"{label}lean {turn.lean:.6g} rad, steer {turn.steer:.12g} rad, pitch {turn.pitch:.9g} rad, "
          f"speed {turn.speed:.12g} m/s, steer torque {turn.steer_torque:.9g} N m")
    print(f"    yaw rate {turn.yaw_rate:.9g} rad/s, radius {radius} (front {turn.front_radius:.6g} m), "
          f"wheel rates {turn.rear_wheel_rate:.9g} / {turn.front_wheel_rate:.9g} rad/s, residual {turn.residual:.2g} "
          f"rad/s^2")
    normal = {w: -float(f[2]) for w, f in turn.contact_forces.items()}
    print(f"    normal forces rear {normal['rear']:.6g} N, front {normal['front']:.6g} N")
    if turn.extra:
        steady = {n: v for n, v in turn.extra.items() if n not in turn.joint_torques}
        if steady:
            print("    joints at their steady angles: " + ", ".join(f"{n} {v:.9g} rad" for n, v in steady.items()))
        for n, torque in turn.joint_torques.items():
            print(f"    {n} held at {turn.extra[n]:.9g} rad by a torque of {torque:.9g} N m")
    for mode in _MODES:
        lin = turn.linearization[mode]
        verdict = "stable" if lin.stable else "unstable"
        print(f"    {mode}: {verdict}; eigenvalues (1/s) {_eigen_text(lin)}")


def _hold(args) -> dict:
    names = [n for n, _ in args.hold]
    if len(set(names)) != len(names):
        raise BicycleError(f"--hold: a joint is held twice ({', '.join(names)})")
    return dict(args.hold)


def run_turn(args) -> int:
    from ..motion.steady_turn import steady_turns

    _check_speed(args)
    bike = _bicycle(args.model)
    turns = steady_turns(bike, lean=args.lean, speed=args.speed, hands_free=args.hands_free, hold=_hold(args))
    if args.json:
        print_json({"model": bike.name, "solutions": [t.as_dict() for t in turns]})
        return 0
    what = "hands-free" if args.hands_free else f"at v = {args.speed!r} m/s"
    print(f"{bike.name}: {len(turns)} steady turn(s) {what}, lean {args.lean!r} rad "
          f"(searched |steer| < pi/2{', 0 < v <= 30 m/s' if args.hands_free else ''})")
    for k, turn in enumerate(turns):
        _print_turn(turn, f"[{k}] ")
    print("constant energy: the last eigenvalue is the family of neighbouring turns' (zero), not in the verdict")
    return 0


def run_family(args) -> int:
    from ..motion.turn_family import turn_family

    _check_speed(args)
    bike = _bicycle(args.model)
    hold = _hold(args)
    family = turn_family(bike, args.lean, speed=args.speed, hands_free=args.hands_free, hold=hold)
    mode = args.stability or ("constant-energy" if args.hands_free else "constant-speed")
    if args.plot:
        from ..figures.steady_turns import plot_turn_family

        plot_turn_family(family, args.plot, mode=mode, title=f"{bike.name}: " + (
            "hands-free steady turns" if args.hands_free else f"steady turns at v = {args.speed:g} m/s"))
    if args.json:
        print_json({"model": bike.name, **family.as_dict()})
        return 0
    other = "speed (m/s)" if args.hands_free else "steer torque (N m)"
    print(f"{bike.name}: {len(family.turns)} steady turns on {len(set(family.branches))} branch(es)")
    joints = bike.parameters.layout.extra  # an assembled model's joint angles (held: torques), a column each
    print(f"{'branch':>6} {'lean (rad)':>12} {'steer (rad)':>14} {other:>20} {'radius (m)':>12}  "
          + "".join(f"{n + (' torque (N m)' if n in hold else ' (rad)'):>24} " for n in joints)
          + "constant speed / energy")
    for turn, branch in zip(family.turns, family.branches):
        value = turn.speed if args.hands_free else turn.steer_torque
        verdicts = " / ".join("stable" if turn.linearization[m].stable else "unstable" for m in _MODES)
        angles = "".join(f"{turn.joint_torques[n] if n in hold else turn.extra[n]:>24.9g} " for n in joints)
        print(f"{branch:>6} {turn.lean:>12.6g} {turn.steer:>14.9g} {value:>20.9g} {turn.radius:>12.6g}  {angles}"
              f"{verdicts}")
    for fold in family.folds:
        print(f"fold on branch {fold['branch']}: lean {fold['lean']:.9g} rad, steer {fold['steer']:.9g} rad, "
              f"speed {fold['speed']:.9g} m/s, steer torque {fold['steer_torque']:.9g} N m")
    for change in family.stability_changes:
        print(f"{change['mode']} stability change on branch {change['branch']} (becomes {change['becomes']}): "
              f"lean {change['lean']:.9g} rad, steer {change['steer']:.9g} rad, speed {change['speed']:.9g} m/s, "
              f"steer torque {change['steer_torque']:.9g} N m")
    if args.plot:
        print(f"figure written to {args.plot}")
    return 0
