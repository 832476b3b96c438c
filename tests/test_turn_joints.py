"""Steady turns of an assembled model, the extra joints at their steady angles
(:mod:`bicycle_mb.motion.turn_joints`), on the shipped leaning riders.

Checks, each independent of the solver's own acceptance test:

* the turn is a relative equilibrium of the KKT path too (:meth:`Bicycle.evaluate`, the reference
  equations with the multipliers): every independent acceleration at the turn's state is round-off
  of the accelerations' scale (1e-10 rad/s^2 allowed: the turn is accepted at 1e-8 on the reduced path
  and reached at about 1e-13; the two paths agree to about 1e-14 relative, tests/test_dynamics.py);
* lateral mirror symmetry: the turn at -lean is the mirrored one (steer, steer torque and joint angle
  change sign) to the solver's tolerance;
* a run started on a stable turn (through a scenario's ``[initial.steady_turn]``) stays on it;
* a hip made stiffer approaches the welded rider's turn at the rate 1/k: the joint's deflection is
  its holding torque over k, so the steer's difference from the welded turn is ``c/k + O(1/k^2)``; the
  next term is relative ``O(m g h / k)`` (the upper body's gravitational stiffness, about 130 N m/rad,
  over k), 1.3% at k = 1e4, so successive differences at k, 2k, 4k halve to within 3%.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from bicycle_mb.cli import main
from bicycle_mb.model.dynamics import CONSTANT_ENERGY, Bicycle, Loads
from bicycle_mb.model.parameters import load_model
from bicycle_mb.motion.scenario import load_scenario
from bicycle_mb.motion.simulate import run_scenario
from bicycle_mb.motion.steady_turn import SteadyTurnError, steady_turns
from bicycle_mb.motion.turn_family import bifurcations, turn_family

ROOT = Path(__file__).resolve().parent.parent
FREE = ROOT / "models" / "moore2012_browser_jason_rider_lean.toml"
PASSIVE = ROOT / "models" / "moore2012_browser_jason_rider_lean_passive.toml"


def _small(turns):
    return min(turns, key=lambda t: abs(t.steer))


@pytest.mark.parametrize("path", [FREE, PASSIVE], ids=["free", "passive"])
def test_a_riders_turn_is_a_relative_equilibrium_of_the_kkt_path_and_mirrors(path):
    bike = Bicycle(load_model(path))
    right = _small(steady_turns(bike, lean=0.2, speed=5.0, linearize=False))
    left = _small(steady_turns(bike, lean=-0.2, speed=5.0, linearize=False))
    assert set(right.extra) == {"upper_body"} and right.residual < 1e-12
    ev = bike.evaluate(right.state, Loads(steer_torque=right.steer_torque), CONSTANT_ENERGY)
    independent = [bike.layout.index[n] for n in ("lean", "steer", "rear_wheel", "upper_body")]
    assert np.max(np.abs(ev.qddot[independent])) < 1e-10, ev.qddot[independent]
    for a, b in ((right.steer, left.steer), (right.steer_torque, left.steer_torque),
                 (right.extra["upper_body"], left.extra["upper_body"])):
        assert a == pytest.approx(-b, rel=1e-9, abs=1e-12)
    assert right.speed == 5.0 and right.linearization is None


def test_the_passive_riders_turn_is_held_by_a_run_started_on_it(tmp_path):
    """Stable at constant speed (its leading real part about -0.10 1/s): a 3 s run from it keeps every
    coordinate to the integrator's tolerance (1e-10 relative, over some 300 steps: 1e-9 allowed)."""
    bike = Bicycle(load_model(PASSIVE))
    turn = _small(steady_turns(bike, lean=0.2, speed=5.0))
    assert turn.linearization["constant-speed"].stable
    path = tmp_path / "on_turn.toml"
    path.write_text(f'model = "{PASSIVE.as_posix()}"\nmode = "constant-speed"\nduration = 3.0\nspeed = 5.0\n'
                    '[initial.steady_turn]\nlean = 0.2\n')
    run = run_scenario(load_scenario(path))
    assert run.status == "completed"
    for name, value in (("lean", turn.lean), ("steer", turn.steer), ("upper_body", turn.extra["upper_body"])):
        assert np.max(np.abs(run[name] - value)) <= 1e-9, name
    assert np.max(np.abs(run["steer_torque"] - turn.steer_torque)) == 0.0


def test_a_stiffer_hip_approaches_the_welded_riders_turn_as_one_over_k():
    base = load_model(FREE)
    welded = _small(steady_turns(Bicycle(base.frozen), lean=0.2, speed=5.0, linearize=False))
    differences = []
    for k in (1e4, 2e4, 4e4):
        stiff = Bicycle(base.with_values({"bodies.upper_body.stiffness": k}))
        turn = _small(steady_turns(stiff, lean=0.2, speed=5.0, linearize=False))
        differences.append(turn.steer - welded.steer)
    assert abs(differences[0]) > 1e-7  # the joint does move (9e-7 rad here; the turns are solved to ~1e-13)
    for a, b in zip(differences[:-1], differences[1:]):
        assert a / b == pytest.approx(2.0, rel=0.03), differences


def test_hands_free_turns_of_the_passive_rider():
    bike = Bicycle(load_model(PASSIVE))
    turns = steady_turns(bike, lean=0.2, hands_free=True, linearize=False)
    assert turns and all(t.steer_torque == 0.0 and 0 < t.speed <= 30 for t in turns)
    for turn in turns:
        ev = bike.evaluate(turn.state, Loads(), CONSTANT_ENERGY)
        independent = [bike.layout.index[n] for n in ("lean", "steer", "rear_wheel", "upper_body")]
        assert np.max(np.abs(ev.qddot[independent])) < 1e-8
    assert [t.speed for t in turns] == sorted(t.speed for t in turns)


def test_the_command_prints_the_joint_angles_and_families_are_refused(capsys):
    assert main(["steady-turn", str(PASSIVE), "--lean", "0.2", "--speed", "5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    turn = min(out["solutions"], key=lambda t: abs(t["steer"]))
    assert set(turn["extra"]) == {"upper_body"} and abs(turn["extra"]["upper_body"]) < 0.1
    bike = Bicycle(load_model(PASSIVE))
    for call in (lambda: bifurcations(bike), lambda: turn_family(bike, [0.1, 0.2], speed=5.0)):
        with pytest.raises(SteadyTurnError, match=r"extra coordinates \(upper_body\).*single-lean search"):
            call()
