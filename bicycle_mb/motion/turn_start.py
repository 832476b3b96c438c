"""A run that starts on a steady turn: ``[initial.steady_turn]`` of a scenario resolved into the
initial values, speed and loads of :func:`bicycle_mb.motion.simulate.simulate`."""

from __future__ import annotations

import math
from dataclasses import replace

from ..errors import ScenarioError
from ..model.dynamics import Loads
from .schedule import LoadSchedule
from .steady_turn import SteadyTurn, SteadyTurnError, steady_turns

__all__ = ["start_on_turn", "choose_turn"]


def choose_turn(turns: list[SteadyTurn], *, hands_free: bool, speed: float) -> SteadyTurn:
    """The turn a run starts on: given speed, the one with the smallest ``|steer|`` (the others lie
    near 90 degrees of steer); hands-free, the one nearest ``speed`` (nan: the only one)."""
    if not hands_free:
        return min(turns, key=lambda t: abs(t.steer))
    if math.isnan(speed):
        if len(turns) > 1:
            speeds = ", ".join(f"{t.speed:.6g}" for t in turns)
            raise SteadyTurnError(f"{len(turns)} hands-free turns at this lean (speeds {speeds} m/s): give `speed` "
                                  f"to pick the nearest")
        return turns[0]
    return min(turns, key=lambda t: abs(t.speed - speed))


def start_on_turn(scenario) -> tuple[float, dict, object, SteadyTurn]:
    """``(speed, initial, loads, turn)`` for a scenario with ``[initial.steady_turn]``: the turn's lean,
    steer, speed and (an assembled model's) joint angles, the scenario's yaw and rates added, the turn's
    steer torque unless ``[loads]`` gives one, and the torques holding the joints held at the angles
    ``[initial]`` gives.  Raises ScenarioError naming the key when there is no such turn."""
    spec = scenario.steady_turn
    hands_free = spec["hands_free"]
    try:
        turns = steady_turns(scenario.bicycle(), lean=spec["lean"], speed=None if hands_free else scenario.speed,
                             hands_free=hands_free, linearize=False, hold=spec.get("hold"))
        turn = choose_turn(turns, hands_free=hands_free, speed=scenario.speed)
    except SteadyTurnError as exc:
        raise ScenarioError(f"initial.steady_turn.lean = {spec['lean']!r}: {exc}") from None
    initial = dict(scenario.initial)
    initial["lean"], initial["steer"] = turn.lean, turn.steer
    initial.update(turn.extra)
    loads = scenario.loads()
    if turn.joint_torques:  # the held joints' torques, constant, as the steer torque's
        held = tuple(turn.joint_torques.items())
        if isinstance(loads, LoadSchedule):
            loads = replace(loads, base=replace(loads.base, joint_torques=loads.base.joint_torques + held))
        else:
            base = loads if isinstance(loads, Loads) else Loads()
            loads = replace(base, joint_torques=base.joint_torques + held)
    if not spec.get("steer_torque_given", False):
        if isinstance(loads, LoadSchedule):
            loads = replace(loads, base=replace(loads.base, steer_torque=turn.steer_torque))
        else:
            loads = replace(loads if isinstance(loads, Loads) else Loads(), steer_torque=turn.steer_torque)
    return turn.speed, initial, loads, turn
