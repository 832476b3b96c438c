"""Loads that act at points and over time, torque records, feedback control inside the right-hand side,
the closed-loop linearization, and the applied work integrated with the motion (issue 14)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.linalg import expm

from bicycle_mb import benchmark_coefficients
from bicycle_mb.cli import main
from bicycle_mb.errors import ConfigurationError, ScenarioError
from bicycle_mb.linear.closed_loop import closed_loop_eigenvalues, closed_loop_state_matrix, numerical_closed_loop
from bicycle_mb.model.control import PDController
from bicycle_mb.model.conventions import INDEX
from bicycle_mb.model.dynamics import CONSTANT_ENERGY, CONSTANT_SPEED, MODES, Bicycle, Loads, PointForce
from bicycle_mb.model.tree import BODY_JOINTS
from bicycle_mb.motion.output import read_trajectory_csv
from bicycle_mb.motion.result import ENERGY_BALANCE_TOLERANCE, LOAD_COLUMNS
from bicycle_mb.motion.scenario import load_scenario
from bicycle_mb.motion.schedule import ForcePulse, LoadSchedule, TorqueSeries
from bicycle_mb.motion.simulate import run_scenario, simulate

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"
EPS = np.finfo(float).eps


@pytest.fixture(scope="module")
def bike() -> Bicycle:
    return Bicycle.from_file(None)


def _skew(p):
    return np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])


# ------------------------------------------------------------------------------------------------
# A force at a point, in generalized forces


@pytest.mark.parametrize("body", list(BODY_JOINTS))
def test_a_point_force_is_the_jacobian_transpose_of_that_point(bike, body):
    """tau = J_p^T F with J_p from Pinocchio's own joint Jacobian in LOCAL_WORLD_ALIGNED axes (the joint
    origin's velocity and the angular velocity in ground axes), shifted to the point: v_p = v_o - (p - o) x w.
    An independent route to the velocity of the point; agreement to round-off (1e-12 of |F| |p|)."""
    rng = np.random.default_rng(7)
    state = bike.state(lean=0.3, steer=-0.4, yaw=0.7, lean_rate=0.2, steer_rate=-0.5, rear_wheel_rate=-12.0)
    q = state.q.copy()
    q[INDEX["x"]] = q[INDEX["y"]] = 0.0
    model, data = bike.model, bike.data
    pin.computeJointJacobians(model, data, q)
    joint = bike.tree.joint_ids[BODY_JOINTS[body]]
    local = rng.normal(size=3) * 0.5
    force = rng.normal(size=3) * 100.0
    tau, external = bike.generalized_loads(q, state.qdot, Loads(forces=(PointForce(body, local, force),)))
    J = pin.getJointJacobian(model, data, joint, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    p = data.oMi[joint].act(local)
    o = data.oMi[joint].translation
    Jp = J[:3] - _skew(p - o) @ J[3:]
    expected = Jp.T @ force
    assert np.max(np.abs(tau - expected)) <= 1e-12 * np.linalg.norm(force) * max(1.0, np.linalg.norm(p))
    assert np.array_equal(external, force)


def test_a_force_at_the_rear_wheel_contact_does_no_work(bike):
    """The rear wheel's material point at the contact has zero velocity (no slip), so a force there, along
    the ground normal or any other way, has zero power: to round-off, |F| |v_wheel| eps."""
    for s in ({"lean": 0.0}, {"lean": 0.4, "steer": 0.3, "lean_rate": 0.5, "steer_rate": -0.2}):
        state = bike.state(**s, rear_wheel_rate=-15.0)
        contact = bike.evaluate(state).contact_points["rear"]
        q = state.q.copy()
        ground = np.array([q[INDEX["x"]], q[INDEX["y"]], 0.0])
        q[INDEX["x"]] = q[INDEX["y"]] = 0.0
        pin.forwardKinematics(bike.model, bike.data, q)
        local = bike.data.oMi[bike.tree.joint_ids["rear_wheel"]].actInv(contact - ground)
        for direction in ((0.0, 0.0, -1.0), (0.3, 0.9, 0.1)):
            loads = Loads(forces=(PointForce("rear_wheel", local, 200.0 * np.array(direction)),))
            power = bike.evaluate(state, loads).applied_power
            assert abs(power) <= 200.0 * 15.0 * bike.parameters.rR * 1e-12


def test_a_lateral_push_on_the_rear_frame_in_the_independent_speeds(bike):
    """Upright, straight: a lateral force F at height h, a distance x ahead of the rear contact, has the
    generalized forces of that point's partial velocities: lean F h (the point moves sideways h per unit
    lean rate) and steer F x c cos(lam) / w (a steer rate yaws the frame at c cos(lam) / w per unit, from
    the trail).  Exact upright; to round-off."""
    p = bike.parameters
    F, h, x = 80.0, 0.9, 0.4
    point = bike.body_point("rear_frame", [x, 0.0, -h])
    state = bike.state(rear_wheel_rate=-5.0 / p.rR)
    q = state.q.copy()
    pin.computeJointJacobians(bike.model, bike.data, q)
    tau, _ = bike.generalized_loads(q, state.qdot, Loads(forces=(PointForce("rear_frame", point, (0, F, 0)),)))
    # the rate map q' = T u at this configuration, by the no-slip conditions, columns per independent speed
    T = np.column_stack([bike.dependent_rates(q, *u) for u in np.eye(3)])
    reduced = T.T @ tau
    assert reduced[0] == pytest.approx(F * h, rel=1e-13)
    assert reduced[1] == pytest.approx(F * x * p.c * math.cos(p.lam) / p.w, rel=1e-12)
    assert abs(reduced[2]) <= 1e-12 * F * h


def test_body_point_mass_centre_and_reference_points(bike):
    lever = bike.body_point("front_frame", "mass_centre")
    pin.forwardKinematics(bike.model, bike.data, np.zeros(8))
    world = bike.data.oMi[bike.tree.joint_ids["steer"]].act(lever)
    p = bike.parameters
    assert world == pytest.approx([p.xH, 0.0, p.zH], abs=1e-14)  # Table 1's mass centre of H
    assert bike.body_point("rear_wheel", [0.0, 0.0, -p.rR]) == pytest.approx([0, 0, 0], abs=1e-15)
    with pytest.raises(ValueError, match="unknown body"):
        bike.body_point("saddle", [0, 0, 0])
    with pytest.raises(ValueError, match="mass_centre"):
        bike.body_point("rear_frame", "centre")


# ------------------------------------------------------------------------------------------------
# Energy balance with every kind of load


def _loads(bike, kind):
    push = ForcePulse("rear_frame", tuple(bike.body_point("rear_frame", "mass_centre")), (0.2, 1.0, -0.3), 120.0,
                      0.3, 0.25, "half-sine")
    if kind == "force (rectangle)":
        return LoadSchedule(forces=(ForcePulse("front_frame", tuple(bike.body_point("front_frame", [0.9, 0.1, -0.8])),
                                               (0.0, -1.0, 0.0), 4.0, 0.2, 0.3),)), None
    if kind == "force (half-sine)":
        return LoadSchedule(forces=(push,)), None
    if kind == "torque series":
        return LoadSchedule(series=(TorqueSeries("steer_torque", (0.0, 0.4, 0.8, 1.5), (0.0, 1.0, -0.5, 0.0)),
                                    TorqueSeries("lean_torque", (0.0, 1.0), (0.0, 2.0)))), None
    if kind == "controller":
        return LoadSchedule(forces=(push,)), PDController(lean=80, lean_rate=18, steer=-18, steer_rate=-2,
                                                          saturation=3.0)
    if kind == "python controller":
        return Loads(), (lambda t, s: {"steer_torque": -2.0 * s["steer_rate"], "lean_torque": -5.0 * s["lean"]})
    return Loads(drag_area=0.5), None  # drag


KINDS = ["force (rectangle)", "force (half-sine)", "torque series", "controller", "python controller", "drag"]


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("kind", KINDS)
def test_energy_balance_with_every_load(bike, kind, mode):
    """E(t) - E(0) = W(t) with W integrated with the motion: both carry only the integration error, so the
    balance holds to the run's own threshold (ENERGY_BALANCE_TOLERANCE = 1e-7, derived in result.py) at
    every sample, with samples 0.1 s apart (the quadrature of sampled power could not: its error is
    ~dt^4 |P''''|).  And W is the integral of the power: Simpson's rule over 1 ms samples of the same run
    agrees with it to its quadrature error (below 1e-6 J here)."""
    loads, controller = _loads(bike, kind)
    run = simulate(bike, mode=mode, duration=2.0, speed=4.0, initial={"lean_rate": 0.3}, loads=loads,
                   controller=controller, sample_interval=0.1)
    assert run.status == "completed", run.message
    assert run.energy_warning is None
    assert run.max_energy_balance_relative < ENERGY_BALANCE_TOLERANCE
    work = run["applied_work"]
    assert work[0] == 0.0 and np.any(work != 0.0)
    fine = simulate(bike, mode=mode, duration=2.0, speed=4.0, initial={"lean_rate": 0.3}, loads=loads,
                    controller=controller, sample_interval=0.001)
    from scipy.integrate import cumulative_simpson

    # the power jumps at the windows' ends: integrate piecewise between the samples that bound them
    quadrature = cumulative_simpson(fine["applied_power"], x=fine.t, initial=0.0)
    assert abs(quadrature[-1] - fine["applied_work"][-1]) < 1e-3 * max(1.0, np.max(np.abs(fine["applied_work"])))


def test_load_columns_record_what_was_applied(bike):
    pd = PDController(lean=80, lean_rate=18, steer=-18, steer_rate=-2)
    series = TorqueSeries("steer_torque", (0.0, 1.0), (0.0, 1.0))
    push = ForcePulse("rear_frame", (0.0, 0.0, 0.0), (0.0, 1.0, 0.0), 50.0, 0.5, 0.5)
    run = simulate(bike, mode=CONSTANT_SPEED, duration=1.5, speed=2.0, loads=LoadSchedule(series=(series,),
                   forces=(push,)), controller=pd, sample_interval=0.05)
    assert run.status == "completed", run.message
    t = run.t
    # the window is start <= t < end; a sample at a breakpoint ends the segment before it, so its row holds
    # the loads just before the breakpoint (the state is continuous there; the loads are not)
    on = (t > 0.5) & (t <= 1.0)
    assert np.array_equal(run["applied_force_y"], np.where(on, 50.0, 0.0))
    assert np.all(run["applied_force_x"] == 0.0) and np.all(run["applied_force_z"] == 0.0)
    law = (80 * run["lean"] + 18 * run["lean_rate"] - 18 * run["steer"] - 2 * run["steer_rate"])
    assert np.max(np.abs(run["control_steer_torque"] - law)) <= 1e-12 * np.max(np.abs(law))
    assert run["steer_torque"] == pytest.approx(np.minimum(t, 1.0) + run["control_steer_torque"], abs=1e-12)
    assert set(LOAD_COLUMNS) <= set(run.columns)


# ------------------------------------------------------------------------------------------------
# The closed loop


def test_numerical_closed_loop_equals_the_analytic_closed_loop(bike):
    """Finite differences of the nonlinear closed loop against M, C1, K0, K2 closed by the gains: to the
    linearizer's accuracy (the open-loop coefficients agree to ~1e-14; verify's threshold is 1e-13 of each
    row's scale), in both modes."""
    law = PDController(lean=80, lean_rate=18, steer=-18, steer_rate=-2, reference_lean=0.0)
    coeffs = benchmark_coefficients(bike.parameters)
    for mode in MODES:
        for v in (2.0, 5.0):
            numeric, error = numerical_closed_loop(bike, law, speed=v, mode=mode)
            analytic = closed_loop_state_matrix(coeffs, law, v)
            scale = np.max(np.abs(analytic), axis=1, keepdims=True)
            assert np.all(np.abs(numeric - analytic) <= 1e-13 * scale), (mode, v, numeric - analytic)
            assert np.all(np.abs(numeric - analytic) <= 10 * error + 1e-13 * scale)


def test_closed_loop_gains_enter_as_stiffness_and_damping():
    """With zero gains the closed loop is the open loop; a steer-rate gain only changes the damping."""
    from bicycle_mb.model.parameters import benchmark_parameters

    coeffs = benchmark_coefficients(benchmark_parameters())
    assert np.array_equal(closed_loop_state_matrix(coeffs, PDController(), 3.0), coeffs.state_matrix(3.0))
    A = closed_loop_state_matrix(coeffs, PDController(steer_rate=-2.0), 3.0)
    A0 = coeffs.state_matrix(3.0)
    assert np.array_equal(A[2:, :2], A0[2:, :2])
    assert A[2:, 2:] == pytest.approx(A0[2:, 2:] + np.linalg.inv(coeffs.M) @ np.array([[0, 0], [0, -2.0]]), abs=1e-14)


def _fit_order(eps, values):
    return float(np.polyfit(np.log(eps), np.log(values), 1)[0])


def test_closed_loop_small_perturbations_follow_the_linear_solution_to_second_order(bike):
    """Nonlinear PD-controlled runs at 2 m/s (below the weave speed: open-loop unstable) from lean-rate
    perturbations eps, scaled by eps, against exp(A t) of the analytic closed loop: the difference is the
    nonlinear terms' O(eps^2) (cubic terms by the mirror symmetry, relative O(eps^2)), so it falls as
    eps^2: fitted order 2 within 0.1."""
    law = PDController(lean=80, lean_rate=18, steer=-18, steer_rate=-2)
    A = closed_loop_state_matrix(benchmark_coefficients(bike.parameters), law, 2.0)
    eps = np.array([1e-2, 3e-3, 1e-3])
    times = np.linspace(0.0, 3.0, 31)
    diffs = []
    for e in eps:
        run = simulate(bike, mode=CONSTANT_SPEED, duration=3.0, speed=2.0, initial={"lean_rate": e}, controller=law,
                       sample_interval=0.1)
        history = np.column_stack([run[n] for n in ("lean", "steer", "lean_rate", "steer_rate")]) / e
        linear = np.array([expm(A * t) @ np.array([0, 0, 1.0, 0]) for t in times])
        diffs.append(float(np.max(np.abs(history - linear))))
    order = _fit_order(eps, np.array(diffs))
    assert abs(order - 2.0) < 0.1, (diffs, order)


# ------------------------------------------------------------------------------------------------
# Shipped scenarios


def test_a_lateral_push_is_recovered_above_the_weave_speed_and_not_below():
    at5 = run_scenario(load_scenario(SCENARIOS / "lateral_push_5p0.toml"))
    # After the push (over by 0.7 s) the slowest mode at 5 m/s, capsize with real part -0.3229 1/s
    # (bicycle-mb eig), decays by exp(-0.3229 * 9.3) = 0.05 by t = 10 s; 0.1 allows for the mode mixture.
    assert at5.status == "completed" and abs(at5.final["lean"]) < 0.1 * np.max(np.abs(at5["lean"]))
    at3 = run_scenario(load_scenario(SCENARIOS / "lateral_push_3p0.toml"))
    assert at3.status == "fell", at3.message


def test_the_pd_controller_keeps_the_bicycle_up_at_2_m_s_through_the_push():
    scenario = load_scenario(SCENARIOS / "pd_control_2p0_push.toml")
    controlled = run_scenario(scenario)
    assert controlled.status == "completed", controlled.message
    assert np.max(np.abs(controlled["lean"])) < 0.1 and abs(controlled.final["lean"]) < 1e-6
    from dataclasses import replace

    uncontrolled = run_scenario(replace(scenario, control=None))
    assert uncontrolled.status != "completed"  # falls (or the handlebar whips round first)
    assert coeffs_unstable_at(scenario, 2.0)


def coeffs_unstable_at(scenario, v):
    eig = closed_loop_eigenvalues(benchmark_coefficients(scenario.parameters), PDController(), [v])
    return bool(eig.real.max() > 0)


def test_the_steer_torque_record_is_played_back_by_linear_interpolation(tmp_path):
    scenario = load_scenario(SCENARIOS / "steer_torque_record.toml")
    run = run_scenario(scenario)
    assert run.status == "completed", run.message
    record = np.loadtxt(SCENARIOS / "steer_torque_record.csv", delimiter=",", skiprows=1)
    expected = np.interp(run.t, record[:, 0], record[:, 1])
    assert np.max(np.abs(run["steer_torque"] - expected)) <= 1e-12
    assert run.max_energy_balance_relative < ENERGY_BALANCE_TOLERANCE


def test_simulate_command_writes_the_load_columns(tmp_path, capsys):
    code = main(["simulate", str(SCENARIOS / "pd_control_2p0_push.toml"), "--out", str(tmp_path), "--json"])
    out = capsys.readouterr().out
    assert code == 0 and json.loads(out)["status"] == "completed"
    columns = read_trajectory_csv(tmp_path / "trajectory.csv")
    assert set(LOAD_COLUMNS) <= set(columns) and np.max(columns["applied_force_y"]) == 100.0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["scenario"]["control"]["lean"] == 80.0 and summary["scenario"]["loads"]["force"][0]["body"] == \
        "rear_frame"


# ------------------------------------------------------------------------------------------------
# The commands with --control


def test_eig_and_linearize_take_a_control_file(capsys):
    control = str(SCENARIOS / "pd_control_2p0_push.toml")
    assert main(["eig", "--control", control, "--speeds", "1:3:3", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    from bicycle_mb.model.parameters import benchmark_parameters
    from bicycle_mb.motion.scenario_loads import load_control

    expected = closed_loop_eigenvalues(benchmark_coefficients(benchmark_parameters()), load_control(control),
                                       [1.0, 2.0, 3.0])
    assert np.array(data["eigenvalues"])[..., 0] == pytest.approx(expected.real, abs=1e-12)
    assert data["stable_range"] and data["stable_range"][0][0] < 2.0 < data["stable_range"][0][1]
    assert main(["linearize", "--control", control, "--speed", "2", "--json"]) == 0
    lin = json.loads(capsys.readouterr().out)
    assert lin["max_difference"] <= 1e-13 * np.max(np.abs(lin["analytic"]))


# ------------------------------------------------------------------------------------------------
# Bad input


def _scenario(tmp_path, body: str) -> Path:
    path = tmp_path / "s.toml"
    path.write_text('model = "' + str(ROOT / "models" / "meijaard2007_benchmark.toml") + '"\n'
                    'mode = "constant-speed"\nduration = 1.0\nspeed = 4.0\n' + body)
    return path


FORCE = '[[loads.force]]\nbody = "rear_frame"\npoint = [0, 0, -1]\ndirection = [0, 1, 0]\nmagnitude = 10\nstart = 0\nduration = 0.1\n'


@pytest.mark.parametrize("body, key, problem", [
    (FORCE.replace('"rear_frame"', '"saddle"'), "loads.force[0].body", "unknown body"),
    (FORCE.replace("point = [0, 0, -1]", 'point = "top"'), "loads.force[0].point", "mass_centre"),
    (FORCE.replace("point = [0, 0, -1]", "point = [0, 0]"), "loads.force[0].point", "three numbers"),
    (FORCE.replace("direction = [0, 1, 0]", "direction = [0, 0, 0]"), "loads.force[0].direction", "not be zero"),
    (FORCE.replace("duration = 0.1", "duration = -0.1"), "loads.force[0].duration", "positive"),
    (FORCE.replace("start = 0", "start = -1"), "loads.force[0].start", ">= 0"),
    (FORCE.replace("magnitude = 10", "magnitude = nan"), "loads.force[0].magnitude", "finite"),
    (FORCE + "colour = 1\n", "loads.force[0].colour", "unknown key"),
    (FORCE.replace("shape", "x") + 'shape = "square"\n', "loads.force[0].shape", "unknown shape"),
    ('[control]\nkind = "lqr"\n[control.gains]\nlean = 1\n', "control.kind", "pd"),
    ('[control]\nkind = "pd"\n[control.gains]\nlean = 1\nlean_rate = 0\nsteer = 0\n', "control.gains.steer_rate",
     "missing"),
    ('[control]\nkind = "pd"\n[control.gains]\nlean = "80"\nlean_rate = 0\nsteer = 0\nsteer_rate = 0\n',
     "control.gains.lean", "must be a number, not str"),
    ('[control]\nkind = "pd"\n', "control.gains", "missing"),
    ('[control]\nkind = "pd"\n[control.gains]\nlean = inf\nlean_rate = 0\nsteer = 0\nsteer_rate = 0\n',
     "control.gains.lean", "finite"),
    ('[control]\nkind = "pd"\nsaturation = 0\n[control.gains]\nlean = 1\nlean_rate = 0\nsteer = 0\nsteer_rate = 0\n',
     "control.saturation", "positive"),
    ('[control]\nkind = "pd"\n[control.gains]\nyaw = 1\n', "control.gains.yaw", "unknown key"),
], ids=["body", "point word", "point length", "zero direction", "negative duration", "negative start", "nan",
        "unknown key", "shape", "control kind", "missing gain", "string gain", "no gains", "gain inf", "saturation",
        "unknown gain"])
def test_bad_loads_and_control_are_refused_naming_file_key_and_value(tmp_path, body, key, problem):
    path = _scenario(tmp_path, body)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert message.startswith(str(path)) and key in message and problem in message, message


@pytest.mark.parametrize("csv, problem", [
    (None, "not found"),
    ("", "empty"),
    ("t,steer_torque\n", "no samples"),
    ("t,torque\n0,1\n", "no column 'steer_torque'"),
    ("t,steer_torque\n0,1\n0.5,2\n0.5,3\n", "increase strictly"),
    ("t,steer_torque\n0,1\n0.5,x\n", "line 3"),
    ("t,steer_torque\n0,1\n0.5,inf\n", "not finite"),
], ids=["missing", "empty", "header only", "no column", "unsorted", "not a number", "inf"])
def test_bad_torque_series_are_refused(tmp_path, csv, problem):
    if csv is not None:
        (tmp_path / "record.csv").write_text(csv)
    path = _scenario(tmp_path, '[loads.steer_torque_series]\nfile = "record.csv"\n')
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert str(info.value).startswith(str(path)) and "record.csv" in str(info.value) and problem in str(info.value)


def test_a_controller_returning_nan_is_refused_before_integrating(bike):
    with pytest.raises(ConfigurationError, match="controller .* must be finite"):
        simulate(bike, mode=CONSTANT_ENERGY, duration=1.0, speed=4.0, controller=lambda t, s: {"steer_torque": math.nan})
    with pytest.raises(ConfigurationError, match="may return lean_torque and steer_torque"):
        simulate(bike, mode=CONSTANT_ENERGY, duration=1.0, speed=4.0, controller=lambda t, s: {"drive_torque": 1.0})


def test_a_controller_failing_mid_run_stops_it_failed_with_what_was_computed(bike, tmp_path):
    def flaky(t, state):
        if t > 0.42:
            raise RuntimeError("sensor lost")
        return {"steer_torque": 0.0}

    run = simulate(bike, mode=CONSTANT_ENERGY, duration=2.0, speed=4.6, initial={"lean_rate": 0.5}, controller=flaky)
    assert run.status == "failed" and "sensor lost" in run.message and "RuntimeError" in run.message
    assert 0.3 < run.t_end <= 0.43 and len(run.t) > 30


def test_eig_control_closes_the_loop_on_the_control_files_own_model(tmp_path, capsys):
    """A scenario used as a control file brings its bicycle: without MODEL, eig --control uses the model
    the file names; with a different MODEL, MODEL is used and a warning says so."""
    path = tmp_path / "fisher.toml"
    path.write_text(f'model = "{ROOT / "models" / "FisherBenchmark.txt"}"\nmode = "constant-speed"\nduration = 1.0\n'
                    'speed = 2.0\n[control]\nkind = "pd"\n[control.gains]\nlean = 80\nlean_rate = 18\nsteer = -18\n'
                    'steer_rate = -2\n')
    assert main(["eig", "--control", str(path), "--speeds", "2:2:1", "--json"]) == 0
    out, err = capsys.readouterr()
    assert json.loads(out)["model"] == "Fisher" and err == ""
    assert main(["eig", "meijaard2007_benchmark", "--control", str(path), "--speeds", "2:2:1", "--json"]) == 0
    out, err = capsys.readouterr()
    assert json.loads(out)["model"] == "meijaard2007_benchmark" and "names model" in err and "warning" in err
