"""Integration of the constrained motion (bicycle_mb.motion.simulate): conservation, constraints, symmetry,
the linear limit, stop events and the failure paths, and the results written for each."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

from bicycle_mb import benchmark_coefficients
from bicycle_mb.model.conventions import COORDINATE_NAMES, RATE_NAMES
from bicycle_mb.model.dynamics import MODES, Bicycle, Loads
from bicycle_mb.errors import ConfigurationError
from bicycle_mb.figures.trajectory import draw_run_figures
from bicycle_mb.motion.output import SUMMARY_FILE, TRAJECTORY_FILE, read_trajectory_csv, write_results
from bicycle_mb.motion import simulate as sim
from bicycle_mb.motion.simulate import COLUMNS, DEFAULTS, METHODS, LoadSchedule, SteerTorquePulse, simulate

MODELS = Path(__file__).resolve().parent.parent / "models"
BENCHMARK_TOML = MODELS / "meijaard2007_benchmark.toml"

#: The constraints hold to round-off by construction; the issue asks for 1e-10 or better.
CONSTRAINT_TOL = 1e-10


@pytest.fixture(scope="module")
def bike() -> Bicycle:
    return Bicycle.from_file(BENCHMARK_TOML)


@pytest.fixture(scope="module")
def transients(bike):
    """The paper's nonlinear transient (4.6 m/s, lean rate 0.5 rad/s, 5 s) in both modes, defaults."""
    return {mode: simulate(bike, mode=mode, duration=5.0, speed=4.6, initial={"lean_rate": 0.5}) for mode in MODES}


# ------------------------------------------------------------------------------------------------
# Conservation and constraints


def test_defaults_are_the_documented_ones():
    assert DEFAULTS == {"method": "LSODA", "rtol": 1e-10, "atol": 1e-12, "max_step": math.inf,
                        "sample_interval": 0.01, "fall_lean": 1.3962634015954636}


def test_constant_energy_run_conserves_total_energy(transients):
    r = transients["constant-energy"]
    assert r.status == "completed" and r.success and r.t_end == 5.0
    assert np.all(r["applied_power"] == 0.0)
    # Issue 4: 1e-9 relative over the 5 s transient at rtol 1e-10 (measured ~3e-12, the dense
    # output's interpolation error at the samples; 5e-13 at the end).
    assert r.max_energy_deviation_relative < 1e-9
    assert abs(r.energy_drift_relative) < 1e-9
    assert r.energy_warning is None


def test_constraints_hold_throughout_both_modes(transients):
    for mode, r in transients.items():
        assert r.max_holonomic_residual < CONSTRAINT_TOL, mode
        assert r.max_nonholonomic_residual < CONSTRAINT_TOL, mode
        assert np.all(r["holonomic_residual"] <= CONSTRAINT_TOL) and np.all(r["nonholonomic_residual"] <= CONSTRAINT_TOL)
        summary = r.summary()
        assert summary["max_holonomic_residual"] == r.max_holonomic_residual
        assert summary["max_nonholonomic_residual"] == r.max_nonholonomic_residual


def test_constant_speed_holds_the_rear_wheel_rate_exactly(transients, bike):
    r = transients["constant-speed"]
    rate = -4.6 / bike.parameters.rR
    # The prescribed rate is set, not integrated: exactly equal at every sample.
    assert np.all(r["rear_wheel_rate"] == rate)
    # The forward speed of the rear contact is -rR (pitch rate + wheel rate): 4.6 m/s up to the small
    # pitch rate of the leaning bicycle.
    np.testing.assert_allclose(r["speed"], -bike.parameters.rR * (r["pitch_rate"] + rate), rtol=1e-15, atol=0)
    assert np.max(np.abs(r["speed"] - 4.6)) < 5e-3
    # Energy changes by the drive work: the balance E - E(0) - W closes to the accuracy of the
    # Simpson quadrature of the drive power over 0.01 s samples (measured 1.3e-8 at the end).
    assert abs(r.energy_drift_relative) > 1e-3
    assert np.any(r["drive_torque"] != 0.0)
    assert r.max_energy_balance_relative < 1e-7  # measured 1.3e-8: the quadrature error, with a factor 8
    assert r.energy_warning is None


def test_initial_speed_sets_the_rear_wheel_rate_in_both_modes(transients, bike):
    for r in transients.values():
        assert r["rear_wheel_rate"][0] == -4.6 / bike.parameters.rR
        assert r["speed"][0] == pytest.approx(4.6, rel=1e-14)


def test_samples_are_on_the_grid_and_end_at_the_end(transients):
    r = transients["constant-energy"]
    assert len(r.t) == 501
    np.testing.assert_allclose(r.t, 0.01 * np.arange(501), rtol=0, atol=1e-12)
    assert set(r.columns) == set(COLUMNS)
    assert set(r.final) == set(COORDINATE_NAMES + RATE_NAMES)
    assert r.final["lean"] == r["lean"][-1]


def test_the_transient_settles_into_a_turn(transients):
    # Self-stable at 4.6 m/s: the weave has decayed by t = 5 s and the bicycle turns gently right.
    for r in transients.values():
        assert abs(r.final["lean"]) < 0.02 and abs(r.final["lean_rate"]) < 0.1
        assert r.final["yaw"] > 0.1 and r.final["yaw_rate"] > 0.0


def test_initial_conditions_are_made_consistent(bike):
    r = simulate(bike, mode="constant-energy", duration=0.05, speed=5.0,
                 initial={"lean": 0.3, "steer": 0.4, "yaw": 0.2, "lean_rate": 0.1, "steer_rate": -0.2})
    assert r["pitch"][0] != 0.0  # solved from the front contact condition
    assert r["holonomic_residual"][0] < 1e-15 and r["nonholonomic_residual"][0] < 1e-14
    assert (r["lean"][0], r["steer"][0], r["yaw"][0]) == (0.3, 0.4, 0.2)


def test_a_run_refuses_to_start_when_the_initial_state_is_singular(bike):
    # At lean 0 the dependent-rate block of the rolling constraints is singular at steer ~ 1.6017 rad.
    with pytest.raises(ConfigurationError, match="cannot make the initial conditions consistent"):
        simulate(bike, mode="constant-energy", duration=1.0, speed=4.0, initial={"steer": 1.6016818678263307})


def test_a_run_refuses_to_start_next_to_a_singular_configuration(bike):
    with pytest.raises(ConfigurationError, match="too close to a singular configuration"):
        simulate(bike, mode="constant-energy", duration=1.0, speed=4.0, initial={"steer": 1.60168})


def test_bad_settings_are_refused(bike):
    base = dict(mode="constant-energy", duration=1.0, speed=4.0)
    for change, word in ((dict(method="Euler"), "method"), (dict(mode="free"), "mode"), (dict(rtol=0.0), "rtol"),
                         (dict(atol=-1.0), "atol"), (dict(duration=-1.0), "duration"),
                         (dict(max_step=0.0), "max_step"), (dict(sample_interval=0.0), "sample_interval"),
                         (dict(fall_lean=2.0), "fall_lean"), (dict(initial={"pitch": 0.1}), "pitch"),
                         (dict(initial={"lean": 1.5}), "fall_lean")):
        with pytest.raises(ValueError, match=word):
            simulate(bike, **{**base, **change})


@pytest.mark.parametrize("method", list(METHODS))
def test_every_solve_ivp_method_is_selectable(bike, method):
    r = simulate(bike, mode="constant-energy", duration=0.2, speed=4.6, initial={"lean_rate": 0.5}, method=method)
    assert r.status == "completed" and r.method == method
    assert r.max_holonomic_residual < CONSTRAINT_TOL and r.max_nonholonomic_residual < CONSTRAINT_TOL
    # All agree with DOP853 at the default tolerances (to a few times rtol over this short run;
    # the implicit methods' error estimates are looser, hence 1e-7).
    ref = simulate(bike, mode="constant-energy", duration=0.2, speed=4.6, initial={"lean_rate": 0.5})
    assert abs(r.final["lean"] - ref.final["lean"]) < 1e-7


# ------------------------------------------------------------------------------------------------
# Symmetry and the linear limit


def test_mirror_symmetry(bike):
    right = simulate(bike, mode="constant-energy", duration=2.0, speed=4.6, initial={"lean_rate": 0.5, "steer": 0.05})
    left = simulate(bike, mode="constant-energy", duration=2.0, speed=4.6, initial={"lean_rate": -0.5, "steer": -0.05})
    assert len(right.t) == len(left.t)
    # Mirroring in the x-z plane negates y, yaw, lean, steer and their rates and leaves the rest.
    # The error norms the step-size control sees are mirror-invariant, so the two runs take the same
    # steps: the mirror image holds to round-off (1e-10 allows for its growth over 2 s).
    for name in ("y", "yaw", "lean", "steer"):
        np.testing.assert_allclose(left[name], -right[name], rtol=0, atol=1e-10, err_msg=name)
        np.testing.assert_allclose(left[name + "_rate"], -right[name + "_rate"], rtol=0, atol=1e-10)
    for name in ("x", "pitch", "rear_wheel", "front_wheel", "speed", "total_energy", "front_normal_force"):
        np.testing.assert_allclose(left[name], right[name], rtol=1e-12, atol=1e-10, err_msg=name)


@pytest.mark.parametrize("mode", MODES)
def test_small_perturbations_approach_the_linear_solution(bike, mode):
    """Lean of nonlinear runs with lean-rate kicks eps, scaled by eps, against the Appendix A linear
    equations (state matrix exponential) for the same initial condition at 4.6 m/s.

    The motion is odd in eps (mirror symmetry), so the first nonlinear term is O(eps^3) and the scaled
    error is O(eps^2): it falls 100x per 10x.  (The speed change of constant-energy runs is O(eps^2)
    too and enters the lean at O(eps^3).)  Measured ratios 99.7 and 100.1; [90, 110] leaves room for
    the O(eps^4) term and for the integration error (~1e-9 scaled at eps = 1e-3, 1 % of the error).
    """
    A = benchmark_coefficients(bike.parameters).state_matrix(4.6)
    errors = []
    for eps in (1e-1, 1e-2, 1e-3):
        r = simulate(bike, mode=mode, duration=2.0, speed=4.6, initial={"lean_rate": eps}, sample_interval=0.05)
        linear = np.array([(expm(A * t) @ np.array([0.0, 0.0, 1.0, 0.0]))[0] for t in r.t])
        errors.append(np.max(np.abs(r["lean"] / eps - linear)))
    # The scaled error is C eps^2 with C = 0.16 (constant energy) or 0.096 (constant speed), measured at
    # eps = 0.1 (1.6e-3, 9.6e-4): at eps = 1e-3 that is 1.6e-7 or 9.6e-8; allow a factor 2.
    assert errors[-1] < 3.2e-7
    for coarse, fine in zip(errors, errors[1:]):
        assert 90 < coarse / fine < 110, errors


# ------------------------------------------------------------------------------------------------
# Loads


def test_a_short_steer_torque_pulse_is_not_stepped_over(bike):
    """A 10 ms pulse, far shorter than the ~60 ms steps, is resolved because the solver restarts at
    its edges: the run agrees with one forced to take 1 ms steps."""
    loads = LoadSchedule(base=Loads(), pulse=SteerTorquePulse(magnitude=5.0, start=0.3, duration=0.01))
    assert loads.breakpoints == (0.3, 0.31)
    assert loads(0.3).steer_torque == 5.0 and loads(0.31).steer_torque == 0.0 and loads(0.2999).steer_torque == 0.0
    r = simulate(bike, mode="constant-energy", duration=0.6, speed=5.0, loads=loads)
    fine = simulate(bike, mode="constant-energy", duration=0.6, speed=5.0, loads=loads, max_step=1e-3)
    assert abs(r.final["steer"]) > 1e-4  # the pulse did something
    assert abs(r.final["steer"] - fine.final["steer"]) < 1e-9
    assert abs(r.final["lean"] - fine.final["lean"]) < 1e-9


def test_drag_slows_the_bicycle_and_the_energy_balance_closes(bike):
    r = simulate(bike, mode="constant-energy", duration=2.0, speed=6.0, loads=Loads(drag_area=0.6))
    assert r["speed"][-1] < r["speed"][0] - 0.1
    assert np.all(r["applied_power"][1:] < 0.0)
    # E(t) - E(0) equals the (negative) drag work to the Simpson quadrature's accuracy.
    assert r.applied_work < 0.0
    assert r.max_energy_balance_relative < 1e-9
    assert r.energy_warning is None


def test_callable_loads(bike):
    r = simulate(bike, mode="constant-speed", duration=0.5, speed=4.0,
                 loads=lambda t: Loads(lean_torque=1.0 if t < 0.25 else 0.0))
    assert r.status == "completed" and r.final["lean"] > 0.0


# ------------------------------------------------------------------------------------------------
# Stop events and failures, and what is written


def test_the_fall_event_stops_the_run_and_writes_the_partial_results(bike, tmp_path):
    fall = math.radians(45.0)
    r = simulate(bike, mode="constant-energy", duration=10.0, speed=2.8, initial={"lean_rate": 0.02}, fall_lean=fall)
    assert r.status == "fell" and r.success
    assert 2.5 < r.t_end < 3.5
    assert f"t = {r.t_end:.6g} s" in r.message and "fell" in r.message
    assert abs(r.final["lean"]) == pytest.approx(fall, abs=1e-9)  # located on the dense output
    assert np.all(np.abs(r["lean"][:-1]) < fall)
    summary = write_results(r, tmp_path)
    assert summary["status"] == "fell"
    on_disk = json.loads((tmp_path / SUMMARY_FILE).read_text())
    assert on_disk["status"] == "fell" and on_disk["t_end"] == r.t_end
    columns = read_trajectory_csv(tmp_path / TRAJECTORY_FILE)
    assert list(columns) == list(COLUMNS)
    assert columns["t"][-1] == r.t_end and len(columns["t"]) == len(r.t)


def test_an_exception_in_the_right_hand_side_fails_the_run_with_partial_results(bike, tmp_path):
    def loads(t):
        if t > 0.3:
            raise ConfigurationError("injected configuration failure")
        return Loads()

    r = simulate(bike, mode="constant-energy", duration=1.0, speed=4.6, initial={"lean_rate": 0.5}, loads=loads)
    assert r.status == "failed" and not r.success
    assert "injected configuration failure" in r.message and "t = 0.3" in r.message
    assert 0.29 < r.t_end <= 0.3
    assert len(r.t) >= 30 and r.max_nonholonomic_residual < CONSTRAINT_TOL
    write_results(r, tmp_path, figures=draw_run_figures)
    assert json.loads((tmp_path / SUMMARY_FILE).read_text())["status"] == "failed"
    assert read_trajectory_csv(tmp_path / TRAJECTORY_FILE)["t"][-1] == r.t_end
    assert (tmp_path / "lean_steer.png").stat().st_size > 0


def test_a_singular_configuration_is_detected_and_named(bike):
    # Handlebar turning through ~92 degrees, where the dependent-rate block of the rolling constraints
    # is singular: the step that crosses it is detected by the sign change of its determinant, and the
    # run stops at the last state before it (before the energy error such a step brings).
    r = simulate(bike, mode="constant-energy", duration=1.0, speed=4.0, initial={"steer": 1.5, "steer_rate": 2.0})
    assert r.status == "singular" and r.success  # a physical ending, like a fall
    assert "singular" in r.message and "steer" in r.message
    assert r.t_end < 0.01
    assert r.max_energy_balance_relative < 1e-7
    assert r.max_nonholonomic_residual < CONSTRAINT_TOL


def test_a_slow_fall_into_the_singular_configuration(bike):
    # At 3 m/s the weave grows, and the falling bicycle's handlebar snaps round to ~92 degrees at
    # ~37 degrees of lean: status singular, named, not a traceback; energy still balanced up to there.
    r = simulate(bike, mode="constant-energy", duration=3.0, speed=3.0, initial={"lean_rate": 0.2})
    assert r.status == "singular" and "singular" in r.message
    assert abs(r.final["steer"]) > 1.5 and abs(r.final["lean"]) < math.radians(80)
    assert r.max_energy_balance_relative < 1e-8


def test_an_integrator_failure_gives_status_failed_with_the_solvers_message(bike, monkeypatch, tmp_path):
    class FailingRK45(METHODS["RK45"]):
        def _step_impl(self):
            if self.t > 0.2:
                return False, "injected solver failure"
            return super()._step_impl()

    monkeypatch.setitem(sim.METHODS, "RK45", FailingRK45)
    r = simulate(bike, mode="constant-speed", duration=1.0, speed=4.6, initial={"lean_rate": 0.5}, method="RK45")
    assert r.status == "failed" and "injected solver failure" in r.message
    assert 0.2 < r.t_end < 0.3
    write_results(r, tmp_path)
    assert json.loads((tmp_path / SUMMARY_FILE).read_text())["message"] == r.message


def test_progress_is_reported(bike):
    seen = []
    simulate(bike, mode="constant-energy", duration=0.5, speed=4.6, progress=lambda t, d: seen.append((t, d)))
    assert seen and seen[-1] == (0.5, 0.5)
    assert all(a[0] < b[0] for a, b in zip(seen, seen[1:]))


def test_summary_fields(transients):
    s = transients["constant-speed"].summary()
    for key in ("status", "message", "t_end", "final", "max_holonomic_residual", "max_nonholonomic_residual",
                "energy_drift_relative", "n_rhs", "wall_time_s"):
        assert key in s, key
    assert s["n_rhs"] > 0 and s["wall_time_s"] > 0
    json.dumps(s, allow_nan=True)


def test_negative_normal_force_is_named_in_the_message(bike):
    """A violent steer (5 rad/s kick and 20 N m at 6 m/s) unloads the front wheel within 0.1 s: the
    ground would have to pull on it.  The model's contact is bilateral, so the run goes on, but the
    message must say from when the motion is not physical."""
    r = simulate(bike, mode="constant-speed", duration=0.2, speed=6.0, initial={"steer_rate": 5.0},
                 loads=Loads(steer_torque=20.0))
    lift = r.first_negative_normal_force
    assert lift is not None and lift["wheel"] == "front" and lift["force"] < 0.0
    assert "lift off" in r.message and f"t = {lift['t']:.6g} s" in r.message
    # The wheel is loaded at the start: the lift-off comes later, so the samples before it are not
    # vacuous, and the first row's front normal force is the reference path's at the initial state
    # (both paths agree to verify's paths_agree threshold, 100 kappa eps of the force scale with kappa
    # below 400 at upright states: 1e-11 of the weight).
    assert lift["t"] > 0.0 and np.count_nonzero(r.t < lift["t"]) >= 2
    assert np.all(r["front_normal_force"][r.t < lift["t"]] > 0.0)
    initial = bike.state(steer_rate=5.0, rear_wheel_rate=-6.0 / bike.parameters.rR)
    expected = bike.evaluate(initial, Loads(steer_torque=20.0), "constant-speed").normal_force("front")
    weight = bike.parameters.total_mass * bike.parameters.g
    assert expected > 0.0
    assert r["front_normal_force"][0] == pytest.approx(expected, abs=1e-11 * weight)
