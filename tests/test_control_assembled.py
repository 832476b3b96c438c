"""Control of an assembled model: a PD law that reads its extra coordinates and drives the steer or a
joint (a rider's hip torque), in the nonlinear right-hand side, the scenario's ``[control]`` table and
the closed loop of ``eig --control`` / ``linearize --control``.

The oracle: a hip law ``T = -k q9 - c q9'`` on the free leaning rider is, term for term, the passive
hip's spring and damper (``stiffness = k``, ``damping = c``, rest angle 0): the same generalized force
at the same joint.  So the free rider closed by it must have the passive rider's state matrix, its
eigenvalues and stable speeds, and its nonlinear motion.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from bicycle_mb.cli import main
from bicycle_mb.errors import ScenarioError
from bicycle_mb.linear.closed_loop import numerical_closed_loop, state_closed_loop
from bicycle_mb.linear.numerical_eigen import numerical_eigenvalues
from bicycle_mb.linear.state_matrix import lateral_state_matrix
from bicycle_mb.model.control import ControllerError, PDController
from bicycle_mb.model.dynamics import CONSTANT_ENERGY, CONSTANT_SPEED, Bicycle
from bicycle_mb.model.parameters import load_model
from bicycle_mb.motion.result import ENERGY_BALANCE_TOLERANCE
from bicycle_mb.motion.scenario import load_scenario
from bicycle_mb.motion.simulate import simulate

ROOT = Path(__file__).resolve().parent.parent
FREE = ROOT / "models" / "moore2012_browser_jason_rider_lean.toml"
PASSIVE = ROOT / "models" / "moore2012_browser_jason_rider_lean_passive.toml"
K9, C9 = 128.0, 50.0  # the passive model's hip (scripts/rider_lean_models.py)
HIP = PDController(actuator="upper_body", extra=(("upper_body", -K9, -C9),))
#: A steer law that also reads the rider's lean (gains illustrative: the closed loop is what is checked).
STEER = PDController(lean=20.0, lean_rate=5.0, steer=-3.0, steer_rate=-1.0, extra=(("upper_body", 15.0, 2.0),))
CONTROL_FILE = """model = "{model}"
[control]
kind = "pd"
{actuator}
[control.gains]
lean = 0.0
lean_rate = 0.0
steer = 0.0
steer_rate = 0.0
{extra}
"""


@pytest.fixture(scope="module")
def free() -> Bicycle:
    return Bicycle(load_model(FREE))


@pytest.fixture(scope="module")
def passive() -> Bicycle:
    return Bicycle(load_model(PASSIVE))


def test_the_law_as_matrices_on_the_lateral_coordinates():
    coordinates = ("lean", "steer", "upper_body")
    P, D, f0 = HIP.feedback_matrices(coordinates)
    assert np.array_equal(P, np.diag([0.0, 0.0, -K9])) and np.array_equal(D, np.diag([0.0, 0.0, -C9]))
    assert np.array_equal(f0, np.zeros(3))
    P, D, _ = STEER.feedback_matrices(coordinates)
    assert P.tolist() == [[0, 0, 0], [20.0, -3.0, 15.0], [0, 0, 0]] and D.tolist() == [[0, 0, 0], [5.0, -1.0, 2.0], [0, 0, 0]]
    with pytest.raises(ValueError, match="upper_body"):
        HIP.feedback_matrices()  # the Whipple's lean and steer only
    with pytest.raises(ValueError, match="at most once"):
        PDController(extra=(("upper_body", 1.0, 0.0), ("upper_body", 2.0, 0.0)))


@pytest.mark.parametrize("speed", [2.0, 5.0, 8.0])
def test_a_hip_law_closes_the_free_rider_into_the_passive_one(free, passive, speed):
    """``A + B [P D]`` of the free rider with the hip law equals the passive rider's ``A``: the exact
    matrices are equal, so the difference is bounded by the two differentiation bounds and the input
    matrix's bound times the gains."""
    open_loop = lateral_state_matrix(free, speed=speed)
    closed = state_closed_loop(open_loop, HIP)
    reference = lateral_state_matrix(passive, speed=speed)
    P, D, _ = HIP.feedback_matrices(open_loop.coordinates)
    bound = open_loop.A_bound + reference.A_bound + open_loop.B_bound @ np.abs(np.hstack([P, D]))
    assert np.all(np.abs(closed - reference.A) <= bound + 4 * np.finfo(float).eps * np.abs(reference.A))
    # and the nonlinear closed loop, differentiated, is the same matrix (the linearizer's accuracy)
    numeric, error = numerical_closed_loop(free, HIP, speed=speed)
    scale = np.max(np.abs(reference.A), axis=1, keepdims=True)
    assert np.all(np.abs(numeric - reference.A) <= 10 * error + bound + 1e-13 * scale)


def test_a_steer_law_on_the_riders_lean_is_its_own_closed_loop(free):
    """A law on the steer that reads the rider's lean: the nonlinear closed loop differentiated equals
    ``A + B [P D]`` to the linearizer's accuracy, in both modes."""
    for mode in (CONSTANT_SPEED, CONSTANT_ENERGY):
        numeric, error = numerical_closed_loop(free, STEER, speed=5.0, mode=mode)
        matrix = lateral_state_matrix(free, speed=5.0, mode=mode)
        closed = state_closed_loop(matrix, STEER)
        P, D, _ = STEER.feedback_matrices(matrix.coordinates)
        bound = matrix.A_bound + matrix.B_bound @ np.abs(np.hstack([P, D]))
        scale = np.max(np.abs(closed), axis=1, keepdims=True)
        assert np.all(np.abs(numeric - closed) <= 10 * error + bound + 1e-13 * scale), mode
        assert not np.allclose(closed, matrix.A)  # the law acts


def test_the_hip_law_moves_the_free_rider_as_the_passive_hip(free, passive):
    """Nonlinear runs from the same kicked state: the same equations with the hip torque computed in
    another place, so the histories agree to the integrator's tolerance (rtol 1e-10: 1e-9 of their
    scale, as for the welded bodies in tests/test_bodies.py).  The controller's torque is applied
    work, so its energy balance closes with the damper's and the spring's work counted there."""
    kw = dict(mode=CONSTANT_ENERGY, duration=3.0, speed=5.5, initial={"lean_rate": 0.2, "upper_body": 0.02},
              rtol=1e-10, atol=1e-10)
    controlled = simulate(free, controller=HIP, **kw)
    sprung = simulate(passive, **kw)
    assert controlled.status == sprung.status == "completed"
    for name in ("lean", "steer", "upper_body", "lean_rate", "steer_rate", "upper_body_rate", "yaw", "x", "y"):
        a, b = controlled[name], sprung[name]
        assert a.shape == b.shape
        assert np.max(np.abs(a - b)) <= 1e-9 * max(1.0, float(np.max(np.abs(b)))), name
    assert controlled.max_energy_balance_relative < ENERGY_BALANCE_TOLERANCE
    # the spring's energy is potential energy in one run and applied (negative) work in the other
    assert np.max(np.abs(controlled["applied_work"])) > np.max(np.abs(sprung["applied_work"]))


def test_eig_control_on_the_free_rider_gives_the_passive_riders_eigenvalues_and_stable_range(tmp_path, capsys):
    path = tmp_path / "hip.toml"
    path.write_text(CONTROL_FILE.format(model=FREE.as_posix(), actuator='actuator = "upper_body"',
                                        extra=f"upper_body = {-K9!r}\nupper_body_rate = {-C9!r}"))
    assert main(["eig", "--control", str(path), "--speeds", "0:10:21", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["method"] == "numerical" and out["coordinates"] == ["lean", "steer", "upper_body"]
    assert out["control"]["actuator"] == "upper_body" and out["control"]["upper_body_rate"] == -C9
    reference = numerical_eigenvalues(Bicycle(load_model(PASSIVE)), np.linspace(0.0, 10.0, 21))
    for row, expected in zip(out["eigenvalues"], reference.eigenvalues):
        got = np.array([complex(a, b) for a, b in row])
        # the same matrices to ~1e-12 of their entries (above): eigenvalues to 1e-9 absolute here
        assert np.max(np.min(np.abs(got[:, None] - expected[None, :]), axis=0)) < 1e-9
    # brentq to 1e-12 m/s against numerical_eigen's bisection to 1e-9 m/s
    assert len(out["stable_range"]) == len(reference.stable_range) == 1
    assert np.allclose(out["stable_range"][0], reference.stable_range[0], rtol=0, atol=2e-9)


def test_a_scenario_drives_the_hip_and_the_summary_says_so(tmp_path):
    path = tmp_path / "hip_scenario.toml"
    path.write_text('mode = "constant-speed"\nduration = 0.5\nspeed = 5.5\n'  # (top-level keys before tables)
                    + CONTROL_FILE.format(model=FREE.as_posix(), actuator='actuator = "upper_body"',
                                          extra=f"upper_body = {-K9!r}\nupper_body_rate = {-C9!r}"))
    scenario = load_scenario(path)
    assert scenario.control == HIP
    assert scenario.as_dict()["control"]["actuator"] == "upper_body"
    assert scenario.as_dict()["control"]["extra_gains"] == {"upper_body": {"angle": -K9, "rate": -C9}}


@pytest.mark.parametrize("actuator, extra, key, problem", [
    ('actuator = "hip"', "", "control.actuator = 'hip'", "must be 'steer' or 'upper_body'"),
    ("", "upper_body = 1.0", "control.gains.upper_body_rate", "missing"),
    ("", "elbow = 1.0\nelbow_rate = 0.0", "control.gains.elbow = 1.0", "unknown key; the gains of this model are"),
    ("", 'upper_body = "stiff"\nupper_body_rate = 0.0', "control.gains.upper_body = 'stiff'", "a finite number"),
])
def test_bad_control_of_an_assembled_model_is_refused_naming_file_key_and_value(tmp_path, actuator, extra, key,
                                                                                  problem):
    path = tmp_path / "bad.toml"
    path.write_text('mode = "constant-speed"\nduration = 0.5\nspeed = 5.5\n'
                    + CONTROL_FILE.format(model=FREE.as_posix(), actuator=actuator, extra=extra))
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert str(path) in message and key in message and problem in message, message


def test_a_control_file_for_another_model_is_refused_on_the_model_it_is_used_on(tmp_path, capsys):
    """A control file read without its model takes any joint name; used on a model that lacks it, the
    command refuses it (exit 2), naming the file, key and value."""
    path = tmp_path / "hip.toml"
    path.write_text(CONTROL_FILE.format(model=FREE.as_posix(), actuator='actuator = "upper_body"',
                                        extra="upper_body = -1.0\nupper_body_rate = 0.0"))
    assert main(["eig", "meijaard2007_benchmark", "--control", str(path)]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and "control.gains.upper_body = -1.0" in err and "no lateral coordinate" in err


def test_a_controller_may_return_a_joint_torque_by_name(free):
    def hip(t, state):
        return {"upper_body_torque": -K9 * state["upper_body"] - C9 * state["upper_body_rate"]}

    kw = dict(mode=CONSTANT_SPEED, duration=0.5, speed=5.5, initial={"upper_body": 0.02}, rtol=1e-10, atol=1e-10)
    by_name, by_law = simulate(free, controller=hip, **kw), simulate(free, controller=HIP, **kw)
    assert np.max(np.abs(by_name["upper_body"] - by_law["upper_body"])) <= 1e-9 * 0.02

    def wrong(t, state):
        return {"elbow_torque": 1.0}

    with pytest.raises(Exception, match="may return lean_torque, steer_torque and upper_body_torque"):
        simulate(free, controller=wrong, **kw)
    with pytest.raises(ControllerError):
        from bicycle_mb.model.control import controller_torques
        state = free.state()
        controller_torques(lambda t, s: {"upper_body_torque": float("nan")}, 0.0, state.q, state.qdot, 0.0, 0.0,
                           free.parameters.layout)


def test_the_hip_laws_torque_is_in_its_own_columns(free):
    """The controller's hip torque is the law evaluated on the row's own state, -K9 q9 - C9 q9' (two
    products and a sum: to a few ulps of the terms), in ``control_upper_body_torque`` and, with no
    scenario torque at the hip, in ``upper_body_torque``; the steer columns stay zero."""
    run = simulate(free, controller=HIP, mode=CONSTANT_ENERGY, duration=1.0, speed=5.5,
                   initial={"lean_rate": 0.2, "upper_body": 0.02})
    assert run.status == "completed"
    law = -K9 * run["upper_body"] - C9 * run["upper_body_rate"]
    scale = K9 * np.abs(run["upper_body"]) + C9 * np.abs(run["upper_body_rate"])
    assert np.all(np.abs(run["control_upper_body_torque"] - law) <= 4 * np.finfo(float).eps * scale)
    assert np.array_equal(run["upper_body_torque"], run["control_upper_body_torque"])
    assert np.max(np.abs(law)) > 1.0  # the law does act
    assert not np.any(run["steer_torque"]) and not np.any(run["control_steer_torque"])


#: The steer law of STEER and the hip law of HIP as rows of one gain matrix, in a scenario's [control].
MATRIX_FILE = """model = "{model}"
mode = "constant-energy"
duration = 2.0
speed = 5.5
[initial]
lean_rate = 0.2
upper_body = 0.02
[integrator]
rtol = 1e-10
atol = 1e-10
[control]
kind = "pd"
{top}[control.gains]
lean = 20.0
lean_rate = 5.0
steer = -3.0
steer_rate = -1.0
upper_body = 15.0
upper_body_rate = 2.0
{rows}"""
HIP_ROW = f"""[control.joint_gains.upper_body]
lean = 0.0
lean_rate = 0.0
steer = 0.0
steer_rate = 0.0
upper_body = {-K9!r}
upper_body_rate = {-C9!r}
"""


def test_a_gain_matrix_drives_steer_and_hip_at_once(tmp_path, capsys):
    """Two rows, the steer law STEER and the hip law HIP, on the free rider: the hip row is the passive
    hip's spring and damper, so the free rider under both is the passive rider under the steer row alone:
    the same closed-loop state matrix (A + B [P D], P and D with both rows filled: the eigenvalues to
    1e-9 as above) and the same nonlinear motion (rtol 1e-10: 1e-9 of its scale), each row's torque in
    its own column."""
    from bicycle_mb.model.control import PDLaws
    from bicycle_mb.motion.simulate import run_scenario

    matrix = tmp_path / "matrix.toml"
    matrix.write_text(MATRIX_FILE.format(model=FREE.as_posix(), top="", rows=HIP_ROW))
    steer_only = tmp_path / "steer_only.toml"
    steer_only.write_text(MATRIX_FILE.format(model=PASSIVE.as_posix(), top="", rows=""))
    both = load_scenario(matrix)
    assert isinstance(both.control, PDLaws) and both.control.laws == (STEER, HIP)
    P, D, _ = both.control.feedback_matrices(("lean", "steer", "upper_body"))
    assert P.tolist() == [[0.0, 0.0, 0.0], [20.0, -3.0, 15.0], [0.0, 0.0, -K9]]
    assert D.tolist() == [[0.0, 0.0, 0.0], [5.0, -1.0, 2.0], [0.0, 0.0, -C9]]
    assert both.as_dict()["control"]["joint_laws"]["upper_body"]["extra_gains"] == {
        "upper_body": {"angle": -K9, "rate": -C9}}
    for path in (matrix, steer_only):
        assert main(["eig", "--control", str(path), "--speeds", "3:7:5", "--json"]) == 0
    closed, reference = (json.loads(part) for part in capsys.readouterr().out.strip().split("\n"))
    assert closed["control"]["joint_laws"]["upper_body"]["upper_body"] == -K9
    for row, expected in zip(closed["eigenvalues"], reference["eigenvalues"]):
        got, want = (np.array([complex(a, b) for a, b in r]) for r in (row, expected))
        assert np.max(np.min(np.abs(got[:, None] - want[None, :]), axis=0)) < 1e-9
    a, b = run_scenario(both), run_scenario(load_scenario(steer_only))
    assert a.status == b.status == "completed"
    for name in ("lean", "steer", "upper_body", "lean_rate", "steer_rate", "upper_body_rate"):
        assert np.max(np.abs(a[name] - b[name])) <= 1e-9 * max(1.0, float(np.max(np.abs(b[name])))), name
    assert np.max(np.abs(a["control_steer_torque"] - b["control_steer_torque"])) <= 1e-8
    hip = -K9 * a["upper_body"] - C9 * a["upper_body_rate"]  # each row's law on the row's state, to ulps
    scale = K9 * np.abs(a["upper_body"]) + C9 * np.abs(a["upper_body_rate"])
    assert np.all(np.abs(a["control_upper_body_torque"] - hip) <= 4 * np.finfo(float).eps * scale)
    assert not np.any(b["control_upper_body_torque"])


@pytest.mark.parametrize("top, rows, key, problem", [
    ("", "[control.joint_gains.elbow]\nlean = 0.0\n", "control.joint_gains.elbow", "unknown joint"),
    ("", HIP_ROW.replace(f"upper_body_rate = {-C9!r}\n", ""), "control.joint_gains.upper_body.upper_body_rate",
     "missing"),
    ("", HIP_ROW.replace("lean = 0.0", 'lean = "none"', 1), "control.joint_gains.upper_body.lean = 'none'",
     "a finite number"),
    ("joint_gains = 3\n", "", "control.joint_gains = 3", "must be a table"),
    ('actuator = "upper_body"\n', HIP_ROW, "control.joint_gains.upper_body", "control.actuator already"),
])
def test_bad_gain_rows_are_refused_naming_file_key_and_value(tmp_path, top, rows, key, problem):
    path = tmp_path / "bad.toml"
    path.write_text(MATRIX_FILE.format(model=FREE.as_posix(), top=top, rows=rows))
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert str(path) in message and key in message and problem in message, message


@pytest.mark.parametrize("top, rows, key", [
    ("", HIP_ROW.replace("[control.joint_gains.upper_body]", "[control.joint_gains.lean]"), "control.joint_gains.lean"),
    ('actuator = "lean"\n', "", "control.actuator"),
])
def test_a_closed_loop_on_a_coordinate_that_is_not_a_joint_is_refused(tmp_path, capsys, top, rows, key):
    """A control file read without its model takes any name; closed on a model, a law must drive the
    steer or one of its lateral joints (the lean is no joint: no torque acts on it by itself)."""
    path = tmp_path / "not_a_joint.toml"
    path.write_text(MATRIX_FILE.format(model=FREE.as_posix(), top=top, rows=rows))
    assert main(["eig", str(FREE), "--control", str(path), "--speeds", "3:7:5"]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and key in err, err
    with pytest.raises(ScenarioError, match=key):  # as simulate does, reading it with its model
        load_scenario(path)
