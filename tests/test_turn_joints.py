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
from bicycle_mb.motion.steady_turn import steady_turns
from bicycle_mb.motion.turn_family import bifurcations, turn_family

ROOT = Path(__file__).resolve().parent.parent
FREE = ROOT / "models" / "moore2012_browser_jason_rider_lean.toml"
PASSIVE = ROOT / "models" / "moore2012_browser_jason_rider_lean_passive.toml"
#: The passive hip's stiffness (N m/rad, rest angle 0; scripts/rider_lean_models.py, Moore's k9).
K9_PASSIVE = 128.0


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


def test_the_command_prints_the_joint_angles(capsys):
    assert main(["steady-turn", str(PASSIVE), "--lean", "0.2", "--speed", "5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    turn = min(out["solutions"], key=lambda t: abs(t["steer"]))
    assert set(turn["extra"]) == {"upper_body"} and abs(turn["extra"]["upper_body"]) < 0.1


def test_a_riders_family_of_turns_passes_through_the_single_lean_turns_and_mirrors(capsys):
    """The continuation (joint angles among its unknowns, their accelerations among its equations) and
    the single-lean search (joint angles eliminated by an inner Newton solve) are two solvers of the same
    equations, each converged to ~1e-13: the branch through straight running meets the single-lean turn
    at each lean to 1e-11, and the branch is mirror symmetric to the same."""
    assert main(["steady-turns", str(PASSIVE), "--speed", "5", "--lean=-0.2:0.2:2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    through_zero = [t for t in out["turns"] if t["branch"] == 0]
    assert [round(t["lean"], 12) for t in through_zero] == [-0.2, 0.2]
    left, right = through_zero
    bike = Bicycle(load_model(PASSIVE))
    single = _small(steady_turns(bike, lean=0.2, speed=5.0, linearize=False))
    assert right["steer"] == pytest.approx(single.steer, abs=1e-11)
    assert right["extra"]["upper_body"] == pytest.approx(single.extra["upper_body"], abs=1e-11)
    assert right["steer_torque"] == pytest.approx(single.steer_torque, abs=1e-9)
    assert left["steer"] == pytest.approx(-right["steer"], abs=1e-11)
    assert left["extra"]["upper_body"] == pytest.approx(-right["extra"]["upper_body"], abs=1e-11)
    assert all(t["residual"] < 1e-10 for t in out["turns"])


def test_the_riders_hands_free_turns_bifurcate_at_its_capsize_speed():
    """Hands-free turns leave straight running where the upright equilibrium's stiffness is singular,
    det(D0 + v^2 D2) = 0 on lean, steer and the hip: there a real eigenvalue of the lateral motion is
    zero, the capsize eigenvalue crossing (its speed from numerical_eigen's bisection, 1e-9 m/s, and
    the matrices' ~1e-12; the bifurcation from Richardson differences good to ~1e-10): 1e-8 m/s."""
    from bicycle_mb.linear.numerical_eigen import numerical_eigenvalues

    bike = Bicycle(load_model(PASSIVE))
    speeds = [v for v, _ in bifurcations(bike)]
    eig = numerical_eigenvalues(bike, np.linspace(0.0, 10.0, 11))
    assert speeds == pytest.approx([eig.capsize_speed], abs=1e-8)


def _held(path, angle, **kw):
    bike = Bicycle(load_model(path))
    return bike, _small(steady_turns(bike, lean=0.2, speed=5.0, hold={"upper_body": angle}, **kw))


def test_a_joint_held_at_its_steady_angle_needs_no_torque():
    """Held where the passive hip rests in the turn anyway, the hip torque is zero and the turn the same:
    both solves stop at ~1e-13 of torques of order 1 N m (their tolerances), so 1e-10."""
    bike = Bicycle(load_model(PASSIVE))
    free = _small(steady_turns(bike, lean=0.2, speed=5.0, linearize=False))
    _, held = _held(PASSIVE, free.extra["upper_body"], linearize=False)
    assert set(held.joint_torques) == {"upper_body"} and abs(held.joint_torques["upper_body"]) < 1e-10
    assert held.steer == pytest.approx(free.steer, abs=1e-12)
    assert held.steer_torque == pytest.approx(free.steer_torque, abs=1e-10)


def test_the_hip_torque_holding_a_lean_differs_between_free_and_passive_riders_by_the_spring():
    """The two models differ only by the hip's spring (k9 = 128 N m/rad, rest angle 0) and damper (idle at
    a steady angle): held at the same angle the turn is the same configuration, and the rider's torque
    with the spring is the free rider's less the spring's own, -k9 (angle - 0)."""
    angle = -0.1
    free_bike, free = _held(FREE, angle, linearize=False)
    passive_bike, passive = _held(PASSIVE, angle, linearize=False)
    (body,) = passive_bike.parameters.bodies
    assert (body.stiffness, body.rest_angle) == (128.0, 0.0)
    assert passive.steer == pytest.approx(free.steer, abs=1e-12)
    assert passive.steer_torque == pytest.approx(free.steer_torque, abs=1e-10)
    spring = -body.stiffness * (angle - body.rest_angle)
    assert passive.joint_torques["upper_body"] == pytest.approx(free.joint_torques["upper_body"] - spring, abs=1e-9)
    assert abs(spring) > 5 * abs(passive.joint_torques["upper_body"])  # the spring does most of the holding
    for bike, turn in ((free_bike, free), (passive_bike, passive)):
        loads = Loads(steer_torque=turn.steer_torque, joint_torques=tuple(turn.joint_torques.items()))
        ev = bike.evaluate(turn.state, loads, CONSTANT_ENERGY)  # the KKT path: a relative equilibrium
        independent = [bike.layout.index[n] for n in ("lean", "steer", "rear_wheel", "upper_body")]
        assert np.max(np.abs(ev.qddot[independent])) < 1e-10, ev.qddot[independent]


def test_a_run_with_the_held_turns_torques_keeps_the_turn(tmp_path):
    """The held turn of the passive rider is stable at constant speed; started on it with its steer and hip
    torques applied as constant loads, a 3 s run keeps every coordinate to the integrator's tolerance (as
    the unheld turn's run above: 1e-9)."""
    _, turn = _held(PASSIVE, -0.1)
    assert turn.linearization["constant-speed"].stable
    path = tmp_path / "held.toml"
    path.write_text(f'model = "{PASSIVE.as_posix()}"\nmode = "constant-speed"\nduration = 3.0\nspeed = 5.0\n'
                    f'[initial]\nlean = {turn.lean!r}\nsteer = {turn.steer!r}\nupper_body = {turn.extra["upper_body"]!r}\n'
                    f'[loads]\nsteer_torque = {turn.steer_torque!r}\n'
                    f'[loads.joint_torques]\nupper_body = {turn.joint_torques["upper_body"]!r}\n')
    run = run_scenario(load_scenario(path))
    assert run.status == "completed"
    for name in ("lean", "steer", "upper_body"):
        value = turn.lean if name == "lean" else turn.steer if name == "steer" else turn.extra[name]
        assert np.max(np.abs(run[name] - value)) <= 1e-9, name


def test_the_command_holds_a_joint_and_refuses_bad_holds(capsys):
    assert main(["steady-turn", str(FREE), "--lean", "0.2", "--speed", "5", "--hold", "upper_body=-0.1",
                 "--json"]) == 0
    turn = min(json.loads(capsys.readouterr().out)["solutions"], key=lambda t: abs(t["steer"]))
    assert turn["extra"] == {"upper_body": -0.1} and set(turn["joint_torques"]) == {"upper_body"}
    for argv, message in ((["--hold", "elbow=0.1"], "'elbow' is not a joint"),
                          (["--hold", "upper_body=0.1", "--hold", "upper_body=0.2"], "held twice"),
                          (["--hold", "upper_body=2"], "within pi/2"),
                          (["--hold", "upper_body"], "is not JOINT=RAD")):
        assert main(["steady-turn", str(FREE), "--lean", "0.2", "--speed", "5", *argv]) == 2
        assert message in capsys.readouterr().err


def test_a_run_starts_on_a_turn_with_the_rider_held_at_its_initial_angle(tmp_path):
    """``[initial] upper_body`` beside ``[initial.steady_turn]``: the hip is held there by the torque
    steady-turn --hold reports, applied for the whole run (its column), and the run keeps the turn (the
    held turn of the passive rider at 5 m/s is stable; 1e-9 as the runs above)."""
    path = tmp_path / "held_start.toml"
    path.write_text(f'model = "{PASSIVE.as_posix()}"\nmode = "constant-speed"\nduration = 2.0\nspeed = 5.0\n'
                    '[initial]\nupper_body = 0.1\n[initial.steady_turn]\nlean = 0.2\n')
    _, turn = _held(PASSIVE, 0.1, linearize=False)
    run = run_scenario(load_scenario(path))
    assert run.status == "completed"
    assert np.all(run["upper_body_torque"] == turn.joint_torques["upper_body"])
    for name, value in (("lean", 0.2), ("steer", turn.steer), ("upper_body", 0.1)):
        assert np.max(np.abs(run[name] - value)) <= 1e-9, name


def test_a_joint_torque_beside_a_turn_start_is_refused(tmp_path):
    from bicycle_mb.errors import ScenarioError

    path = tmp_path / "torque_start.toml"
    path.write_text(f'model = "{PASSIVE.as_posix()}"\nmode = "constant-speed"\nduration = 1.0\nspeed = 5.0\n'
                    '[initial.steady_turn]\nlean = 0.2\n[loads.joint_torques]\nupper_body = 2.0\n')
    with pytest.raises(ScenarioError, match=r"loads.joint_torques.upper_body = 2.0: conflicts with "
                                            r"\[initial.steady_turn\]") as info:
        load_scenario(path)
    assert str(path) in str(info.value)


def test_the_family_table_shows_the_joint_angles(capsys):
    assert main(["steady-turns", str(PASSIVE), "--speed", "5", "--lean=0.2:0.2:1"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert "upper_body (rad)" in lines[1]
    single = _small(steady_turns(Bicycle(load_model(PASSIVE)), lean=0.2, speed=5.0, linearize=False))
    assert f"{single.extra['upper_body']:.9g}" in lines[2]


@pytest.mark.parametrize("hands_free", [False, True], ids=["given speed", "hands-free"])
def test_a_family_with_the_hip_held_upright_is_the_welded_riders(hands_free):
    """Held at 0 by its own torque, the upper body is welded: the family (continuation on lean, steer, the
    hip torque and p) is the frozen rider's (the Whipple path: TurnEquations, the quartic's
    bifurcations), two solvers of the same turns, each converged to ~1e-13; 1e-10 on steer and speed.
    Hands-free, the branch starts at the bifurcation of D(v) with the hip's torque column: the welded
    rider's capsize speed."""
    base = load_model(FREE)
    welded, held = Bicycle(base.frozen), Bicycle(base)
    kw = dict(hands_free=True) if hands_free else dict(speed=5.0)
    leans = [0.1, 0.2]
    reference = turn_family(welded, leans, linearize=False, **kw)
    family = turn_family(held, leans, linearize=False, hold={"upper_body": 0.0}, **kw)
    ours = {(round(t.lean, 12), b) for t, b in zip(family.turns, family.branches)}
    assert len(ours) == len(family.turns)
    for turn in reference.turns:
        match = min(family.turns, key=lambda t: abs(t.lean - turn.lean) + abs(t.steer - turn.steer))
        assert match.lean == turn.lean and match.steer == pytest.approx(turn.steer, abs=1e-10)
        assert match.speed == pytest.approx(turn.speed, abs=1e-10)
        assert match.extra == {"upper_body": 0.0} and set(match.joint_torques) == {"upper_body"}
    assert len(family.turns) >= len(reference.turns)


def test_held_families_of_the_free_and_passive_rider_differ_by_the_springs_torque():
    angle = -0.1
    free = turn_family(Bicycle(load_model(FREE)), [0.1, 0.2], speed=5.0, linearize=False, hold={"upper_body": angle})
    passive = turn_family(Bicycle(load_model(PASSIVE)), [0.1, 0.2], speed=5.0, linearize=False,
                          hold={"upper_body": angle})
    assert len(free.turns) == len(passive.turns) >= 2
    for a, b in zip(free.turns, passive.turns):
        assert b.steer == pytest.approx(a.steer, abs=1e-11)
        assert b.joint_torques["upper_body"] == pytest.approx(a.joint_torques["upper_body"] + K9_PASSIVE * angle,
                                                              abs=1e-8 * max(1.0, abs(a.joint_torques["upper_body"])))
