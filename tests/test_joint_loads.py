"""Torques at an assembled model's joints as scenario loads: constant (``[loads.joint_torques]``),
rectangular pulses (``[loads.<joint>_torque_pulse]``) and records (``[loads.<joint>_torque_series]``),
as the steer torque's; a rider's hip torque.

The oracle is the model's own linearization, itself checked against BicycleParameters
(``tests/test_rider_lean.py``: its input matrix's hip column is Moore's ``T9`` column to 1e-13): a small
hip-torque pulse on the passive rider, scaled by its size ``eps``, follows the linear response
``x(t) = int exp(A (t - s)) b u(s) ds`` up to the nonlinear terms, which mirror symmetry makes cubic:
the scaled difference falls as ``eps^2``.  Fitted over eps = 1 and 0.1 N m the order is 2 to within
0.2 (the next term is ``O(eps^4)``; the integration error at rtol 1e-10, some 1e-10 of the response,
stays far below ``C eps^2`` at 0.1 N m, about 1e-7 of it).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

from bicycle_mb.errors import ScenarioError
from bicycle_mb.linear.state_matrix import lateral_state_matrix
from bicycle_mb.model.dynamics import Bicycle
from bicycle_mb.model.parameters import load_model
from bicycle_mb.motion.result import ENERGY_BALANCE_TOLERANCE_LOADED
from bicycle_mb.motion.scenario import load_scenario
from bicycle_mb.motion.simulate import run_scenario

ROOT = Path(__file__).resolve().parent.parent
PASSIVE = ROOT / "models" / "moore2012_browser_jason_rider_lean_passive.toml"
START, WIDTH, DURATION, SPEED = 0.1, 0.2, 2.0, 5.5


def _scenario(tmp_path: Path, loads: str, name: str = "hip.toml", model: Path = PASSIVE) -> Path:
    path = tmp_path / name
    path.write_text(f'model = "{model.as_posix()}"\nmode = "constant-speed"\nduration = {DURATION}\nspeed = {SPEED}\n'
                    + loads)
    return path


def _linear_pulse_response(times: np.ndarray, eps: float) -> np.ndarray:
    """The lateral state's linear response to a hip torque ``eps`` on ``[START, START + WIDTH)``."""
    matrix = lateral_state_matrix(Bicycle(load_model(PASSIVE)), speed=SPEED)
    A, b = matrix.A, matrix.B[:, matrix.coordinates.index("upper_body")]
    n = len(b)
    augmented = np.zeros((n + 1, n + 1))
    augmented[:n, :n], augmented[:n, n] = A, b * eps

    def forced(tau):  # int_0^tau exp(A s) b eps ds
        return expm(augmented * tau)[:n, n]

    end = forced(WIDTH)
    out = []
    for t in times:
        if t <= START:
            out.append(np.zeros(n))
        elif t <= START + WIDTH:
            out.append(forced(t - START))
        else:
            out.append(expm(A * (t - START - WIDTH)) @ end)
    return np.array(out)


def test_a_small_hip_pulse_follows_the_linear_response_to_second_order(tmp_path):
    names = ("lean", "steer", "upper_body", "lean_rate", "steer_rate", "upper_body_rate")
    differences = []
    for eps in (1.0, 0.1):
        path = _scenario(tmp_path, f"[loads.upper_body_torque_pulse]\nmagnitude = {eps!r}\nstart = {START}\n"
                                   f"duration = {WIDTH}\n", name=f"pulse_{eps}.toml")
        run = run_scenario(load_scenario(path))
        assert run.status == "completed"
        assert run.max_energy_balance_relative < ENERGY_BALANCE_TOLERANCE_LOADED
        history = np.column_stack([run[n] for n in names]) / eps
        linear = _linear_pulse_response(run.t, 1.0)
        assert np.max(np.abs(linear)) > 1e-3  # the pulse moves the bicycle (the comparison is not of zeros)
        differences.append(float(np.max(np.abs(history - linear))))
    order = math.log(differences[0] / differences[1]) / math.log(10.0)
    assert abs(order - 2.0) < 0.2, (differences, order)


def test_a_constant_a_pulse_and_a_record_of_the_same_torque_give_the_same_run(tmp_path):
    """The three forms add into the same joint torque: a record holding 2 N m from t = 0.5 s with a ramp
    of 1 ms before it, a pulse of 2 N m on [0.5, 2.0) and the constant 0 give runs that agree to the
    ramp's effect, about 2 N m * 0.5 ms of impulse: 1e-3 relative of the response."""
    (tmp_path / "hip.csv").write_text("t,upper_body_torque\n0,0\n0.4995,0\n0.5005,2\n")
    record = run_scenario(load_scenario(_scenario(
        tmp_path, '[loads.upper_body_torque_series]\nfile = "hip.csv"\n', "record.toml")))
    pulse = run_scenario(load_scenario(_scenario(
        tmp_path, f"[loads.upper_body_torque_pulse]\nmagnitude = 2.0\nstart = 0.5\nduration = {DURATION - 0.5}\n",
        "pulse.toml")))
    both = run_scenario(load_scenario(_scenario(
        tmp_path, "[loads.joint_torques]\nupper_body = 2.0\n[loads.upper_body_torque_pulse]\nmagnitude = -2.0\n"
                  "start = 0.0\nduration = 0.5\n", "both.toml")))
    scale = float(np.max(np.abs(pulse["upper_body"])))
    assert scale > 1e-3
    for other in (record, both):
        assert np.max(np.abs(other["upper_body"] - pulse["upper_body"])) <= 2e-3 * scale
    assert np.max(np.abs(both["upper_body"] - pulse["upper_body"])) <= 1e-8 * scale  # the same torque exactly


@pytest.mark.parametrize("loads, key, problem", [
    ("[loads.joint_torques]\nelbow = 1.0\n", "loads.joint_torques.elbow = 1.0", "unknown key"),
    ("[loads.joint_torques]\nupper_body = \"strong\"\n", "loads.joint_torques.upper_body = 'strong'", "must be a number"),
    ("[loads.upper_body_torque_pulse]\nmagnitude = 1.0\nstart = 0.1\n", "loads.upper_body_torque_pulse.duration",
     "missing"),
    ("[loads.upper_body_torque_pulse]\nmagnitude = 1.0\nstart = -1.0\nduration = 0.1\n",
     "loads.upper_body_torque_pulse.start = -1.0", "must be 0 <= start"),
    ("[loads.joint_torques]\nupper_body = 1e300\n", "loads.joint_torques.upper_body = 1e+300", "RATE_MAX"),
    ("[loads.upper_body_torque_series]\nfile = \"missing.csv\"\n", "loads.upper_body_torque_series.file", "not found"),
])
def test_bad_joint_loads_are_refused_naming_file_key_and_value(tmp_path, loads, key, problem):
    path = _scenario(tmp_path, loads)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert str(path) in message and key in message and problem in message, message


def test_a_whipple_bicycle_has_no_joint_loads(tmp_path):
    path = _scenario(tmp_path, "[loads.joint_torques]\nupper_body = 1.0\n",
                     model=ROOT / "models" / "meijaard2007_benchmark.toml")
    with pytest.raises(ScenarioError, match="loads.joint_torques = .*unknown key"):
        load_scenario(path)


def test_the_joint_torque_loads_are_in_their_own_column(tmp_path):
    """``upper_body_torque`` is the scenario's hip torque at each sample: the constant plus the pulse on
    its window (the columns sit after steer_torque and control_steer_torque, as columns_of says)."""
    from bicycle_mb.motion.result import columns_of

    path = _scenario(tmp_path, "[loads.joint_torques]\nupper_body = 2.0\n[loads.upper_body_torque_pulse]\n"
                               f"magnitude = -1.5\nstart = {START}\nduration = {WIDTH}\n")
    scenario = load_scenario(path)
    run = run_scenario(scenario)
    assert run.status == "completed"
    columns = columns_of(scenario.parameters.layout)
    assert tuple(run.columns) == columns
    assert columns.index("upper_body_torque") == columns.index("steer_torque") + 1
    assert columns.index("control_upper_body_torque") == columns.index("control_steer_torque") + 1
    t, hip = run["t"], run["upper_body_torque"]
    inside = (t > START + 1e-9) & (t < START + WIDTH - 1e-9)
    outside = (t < START - 1e-9) | (t > START + WIDTH + 1e-9)
    assert np.all(hip[inside] == 0.5) and np.all(hip[outside] == 2.0) and inside.any() and outside.any()
    assert not np.any(run["control_upper_body_torque"]) and not np.any(run["steer_torque"])
