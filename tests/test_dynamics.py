"""Tests of the constrained dynamics (:mod:`bicycle_mb.model.dynamics`) and of ``bicycle-mb evaluate``.

References, each independent of the code under test: the static normal loads and the Appendix A mass
matrix of Meijaard et al. (2007); the energy of the unconstrained Pinocchio tree, differentiated
numerically (power balance); the momentum balance of the whole bicycle from Pinocchio's centroidal
dynamics; the mirror symmetry of the bicycle and the invariance of flat ground under translation and
rotation.  States are large-angle, drawn from seeded generators.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from bicycle_mb import benchmark_coefficients
from bicycle_mb.model.contact import CONSTRAINT_ROWS, constraint_matrix, wheel_contact
from bicycle_mb.model.conventions import COORDINATE_NAMES, INDEX, N_COORDINATES
from bicycle_mb.model.dynamics import CONSTANT_ENERGY, CONSTANT_SPEED, MODES, Bicycle, Loads

MODELS = Path(__file__).resolve().parent.parent / "models"
BENCHMARK = MODELS / "meijaard2007_benchmark.toml"
ALL_MODELS = ("meijaard2007_benchmark.toml", "meijaard2007_simplified.toml", "CrescendoBenchmark.txt")
EPS = float(np.finfo(float).eps)


@pytest.fixture(scope="module")
def bike() -> Bicycle:
    return Bicycle.from_file(BENCHMARK)


def random_state_values(rng: np.random.Generator) -> dict:
    """Independent coordinates and speeds of a large-angle state moving forward at 2-8 m/s."""
    return dict(
        x=rng.uniform(-5.0, 5.0), y=rng.uniform(-5.0, 5.0), yaw=rng.uniform(-math.pi, math.pi),
        lean=rng.uniform(-1.2, 1.2), steer=rng.uniform(-1.5, 1.5),
        rear_wheel=rng.uniform(-math.pi, math.pi), front_wheel=rng.uniform(-math.pi, math.pi),
        lean_rate=rng.normal(), steer_rate=rng.normal(), rear_wheel_rate=-rng.uniform(2.0, 8.0) / 0.3,
    )


def random_loads(rng: np.random.Generator, mode: str) -> Loads:
    """Lean, steer and (in constant-energy mode) drive torques and aerodynamic drag."""
    return Loads(lean_torque=10 * rng.normal(), steer_torque=5 * rng.normal(),
                 drive_torque=5 * rng.normal() if mode == CONSTANT_ENERGY else 0.0,
                 drag_area=0.5, air_density=1.225)


def full_mass_matrix(bike: Bicycle, q: np.ndarray) -> np.ndarray:
    M = pin.crba(bike.model, bike.model.createData(), q)
    return np.triu(M) + np.triu(M, 1).T


# ----------------------------------------------------------------------------------------------
# Static loads and the linearized mass matrix

def test_upright_static_normal_loads(bike):
    result = bike.evaluate(bike.state())
    # Published to 12 decimals (half a unit: 5e-13 N).  Measured errors 6e-13 N (rear) and 3e-13 N (front),
    # a few ulp of loads ~5e2 N.  An absolute 1e-10 N (relative ~2e-13, the same for both loads, which are
    # of one size) allows for round-off on another BLAS while a 1e-12 relative physics error would fail.
    assert abs(result.normal_force("rear") - 612.836470588236) < 1e-10
    assert abs(result.normal_force("front") - 309.303529411765) < 1e-10
    p = bike.parameters
    assert result.normal_force("rear") + result.normal_force("front") == pytest.approx(
        p.total_mass * p.g, rel=1e-14)
    # At rest there is no friction: horizontal forces at round-off (~1e-16 of the loads).
    for wheel in ("rear", "front"):
        np.testing.assert_allclose(result.contact_forces[wheel][:2], 0.0, atol=1e-12)
    np.testing.assert_allclose(result.qddot, 0.0, atol=1e-12)


@pytest.mark.parametrize("model_file", ALL_MODELS)
def test_reduced_mass_matrix_matches_appendix_a(model_file):
    bike = Bicycle.from_file(MODELS / model_file)
    state = bike.state()
    M_ref = benchmark_coefficients(bike.parameters).M
    # T maps (lean rate, steer rate), rear wheel rate 0, to all eight coordinate rates.
    T = np.column_stack([bike.dependent_rates(state.q, 1.0, 0.0, 0.0), bike.dependent_rates(state.q, 0.0, 1.0, 0.0)])
    M_full = full_mass_matrix(bike, state.q)
    M_reduced = T.T @ M_full @ T
    # Both sides are sums of a few products of O(1) data: round-off of a few ulp per entry (measured
    # <= 1.4e-15 relative).  1e-13 relative, entry by entry, catches any misplaced inertia.
    np.testing.assert_allclose(M_reduced, M_ref, rtol=1e-13, atol=0)
    # Lateral and longitudinal motions are decoupled in the upright reference (mirror symmetry).
    rolling = bike.dependent_rates(state.q, 0.0, 0.0, 1.0)
    np.testing.assert_allclose(T.T @ M_full @ rolling, 0.0, atol=1e-14 * np.max(np.abs(M_full)))

    # Equivalently, the response of the accelerations to unit lean and steer torques at rest is M^-1.
    at_rest = bike.evaluate(state)
    columns = []
    for loads in (Loads(lean_torque=1.0), Loads(steer_torque=1.0)):
        acc = bike.evaluate(state, loads).accelerations
        columns.append([acc["lean"] - at_rest.accelerations["lean"], acc["steer"] - at_rest.accelerations["steer"]])
    M_from_response = np.linalg.inv(np.array(columns).T)
    # One KKT solve and one 2x2 inverse more: measured <= 1.7e-15 relative.
    np.testing.assert_allclose(M_from_response, M_ref, rtol=1e-13, atol=0)


# ----------------------------------------------------------------------------------------------
# Power balance, momentum balance

def tree_energy(bike: Bicycle, data: pin.Data, q: np.ndarray, v: np.ndarray) -> float:
    """Kinetic plus potential energy of the unconstrained tree, from Pinocchio (J)."""
    return pin.computeKineticEnergy(bike.model, data, q, v) + pin.computePotentialEnergy(bike.model, data, q)


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("loaded", [True, False])
def test_power_balance(bike, mode, seed, loaded):
    rng = np.random.default_rng(1000 + seed)
    state = bike.state(**random_state_values(rng))
    loads = random_loads(rng, mode) if loaded else Loads()
    result = bike.evaluate(state, loads, mode)
    data = bike.model.createData()
    energy_now = tree_energy(bike, data, state.q, state.qdot)
    # The evaluation's energies are those of the tree (same Pinocchio algorithms): round-off only.
    assert result.total_energy == pytest.approx(energy_now, rel=1e-14)

    def energy(t):
        return tree_energy(bike, data, state.q + t * state.qdot, state.qdot + t * result.qddot)

    # dE/dt along (qdot, qddot): central differences at h and h/2 and one Richardson step, error O(h^4).
    # At h = 1e-4 the truncation is ~1e-9 W (the error at h = 1e-3 is <= 2e-5 W and falls as h^4) and
    # round-off ~eps E / h ~ 1e-8 W for E ~ 5e3 J.  Measured residuals <= 6e-8 W; tolerance 50 eps E / h, 2e-7 to
    # 1e-6 W here, against applied powers of 5e1-1.5e4 W: a wrong force or a working constraint fails.
    h = 1e-4
    coarse = (energy(h) - energy(-h)) / (2 * h)
    fine = (energy(h / 2) - energy(-h / 2)) / h
    dE_dt = (4 * fine - coarse) / 3
    tol = 50 * EPS * abs(energy_now) / h
    assert abs(dE_dt - result.applied_power) < tol, (dE_dt, result.applied_power, tol)
    if loaded:
        assert abs(result.applied_power) > 1.0
    elif mode == CONSTANT_ENERGY:
        assert result.applied_power == 0.0
    # Constraints hold to round-off at the evaluated state.
    assert result.holonomic_residual < 1e-13 and result.nonholonomic_residual < 1e-12


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("seed", range(4))
def test_accelerations_keep_rolling_constraints(bike, mode, seed):
    """Along q(t) = q + t qdot + t^2/2 qddot the contact-point velocities A(q(t)) q'(t) (their vertical front
    component is the rate of the front height) stay zero to first order in t: the accelerations respect the
    constraints.  This is what the velocity-product terms are for; the power and momentum balances below hold
    whatever the multipliers."""
    rng = np.random.default_rng(1500 + seed)
    state = bike.state(**random_state_values(rng))
    result = bike.evaluate(state, random_loads(rng, mode), mode)
    q, qdot, qddot = state.q, state.qdot, result.qddot
    model, data = bike.model, bike.model.createData()

    def rows(t):
        pin.computeJointJacobians(model, data, q + t * qdot + 0.5 * t * t * qddot)
        return constraint_matrix(bike.tree, data)[0] @ (qdot + t * qddot)

    # Richardson-extrapolated central differences, error O(h^4) in the dimensionless step h |qdot|; rates reach
    # ~60 rad/s here, so the step is scaled by the fastest one.  Measured over these states: <= 4e-10 m/s^2
    # (1e-8 at a 3 times larger step, falling as h^4), against contact-point accelerations that would be
    # 1e1-1e2 m/s^2 without the velocity-product terms.  Tolerance 1e-8 m/s^2.
    h = 3e-3 / np.max(np.abs(qdot))
    rate = (4 * (rows(h / 2) - rows(-h / 2)) / h - (rows(h) - rows(-h)) / (2 * h)) / 3
    pin.computeJointJacobians(model, data, q)
    assert np.max(np.abs(constraint_matrix(bike.tree, data)[0] @ qddot)) > 1.0  # = |zeta|: it matters here
    np.testing.assert_allclose(rate, 0.0, rtol=0, atol=1e-8)
    if mode == CONSTANT_SPEED:
        assert result.accelerations["rear_wheel"] == 0.0


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("seed", range(4))
def test_dalembert_principle(bike, mode, seed):
    """Inverse dynamics of the tree at the computed accelerations (Pinocchio's RNEA), minus the applied
    generalized forces, does no work on any virtual velocity the constraints allow."""
    rng = np.random.default_rng(1700 + seed)
    state = bike.state(**random_state_values(rng))
    loads = random_loads(rng, mode)
    result = bike.evaluate(state, loads, mode)
    q, qdot = state.q, state.qdot
    model, data = bike.model, bike.model.createData()
    residual = pin.rnea(model, data, q, qdot, result.qddot).copy()
    residual[INDEX["lean"]] -= loads.lean_torque
    residual[INDEX["steer"]] -= loads.steer_torque
    residual[INDEX["rear_wheel"]] -= result.drive_torque
    pin.computeJointJacobians(model, data, q)
    residual -= drag_generalized_force(bike, data, qdot, loads)
    scale = np.max(np.abs(pin.rnea(model, data, q, qdot, np.zeros(N_COORDINATES))))
    for _ in range(4):
        speeds = rng.normal(size=3)
        if mode == CONSTANT_SPEED:
            speeds[2] = 0.0  # the rear wheel rate is prescribed: no virtual rotation of it
        virtual = bike.dependent_rates(q, *speeds)
        # Generalized forces up to ~1e3 N or N m: round-off ~1e-13 of the scale; 1e-10 catches any error.
        assert abs(virtual @ residual) < 1e-10 * scale * np.max(np.abs(virtual))


def drag_generalized_force(bike: Bicycle, data: pin.Data, qdot: np.ndarray, loads: Loads) -> np.ndarray:
    """Generalized force of the drag at the rear frame's mass centre.  Needs joint Jacobians on ``data``."""
    _, drag, J = drag_at_rear_frame_com(bike, data, qdot, loads)
    return J.T @ drag


def drag_at_rear_frame_com(bike: Bicycle, data: pin.Data, qdot: np.ndarray, loads: Loads):
    """(point, drag force -1/2 rho CdA |u| u, point Jacobian) at the rear frame's mass centre, ground axes."""
    jid = bike.tree.joint_ids["pitch"]
    placement = data.oMi[jid]
    point = placement.act(bike.tree.rear_frame_com)
    J6 = pin.getJointJacobian(bike.model, data, jid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    J = J6[:3] + np.cross(J6[3:].T, point - placement.translation).T  # v = v_o + omega x (p - o)
    u = J @ qdot
    return point, -0.5 * loads.air_density * loads.drag_area * np.linalg.norm(u) * u, J


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("seed", range(4))
def test_contact_forces_balance_momentum(bike, mode, seed):
    """The ground forces, gravity, drag and lean torque account for the rate of change of the bicycle's
    linear momentum and of its angular momentum about the mass centre (Pinocchio's centroidal dynamics).
    The rear normal force is not a multiplier: this checks it, and the moment balance checks all forces."""
    rng = np.random.default_rng(2000 + seed)
    state = bike.state(**random_state_values(rng))
    loads = random_loads(rng, mode)
    result = bike.evaluate(state, loads, mode)
    q, qdot = state.q, state.qdot
    model, data = bike.model, bike.model.createData()
    dh = pin.computeCentroidalMomentumTimeVariation(model, data, q, qdot, result.qddot)
    com = data.com[0].copy()
    pin.computeJointJacobians(model, data, q)
    force = bike.parameters.total_mass * np.array([0.0, 0.0, bike.parameters.g])
    moment = np.zeros(3)
    for wheel in ("rear", "front"):
        point = wheel_contact(bike.tree, data, wheel).point
        F = result.contact_forces[wheel]
        force += F
        moment += np.cross(point - com, F)
    drag_point, drag, _ = drag_at_rear_frame_com(bike, data, qdot, loads)
    force += drag
    moment += np.cross(drag_point - com, drag)
    # The lean torque acts on the rear frame about the heading axis (the yawed x axis), reacting on the ground.
    yaw = state.coordinate("yaw")
    moment += loads.lean_torque * np.array([math.cos(yaw), math.sin(yaw), 0.0])
    # Forces ~1e3 N, momentum rates computed from accelerations ~1e1: round-off ~1e-12 of the scale.
    scale = bike.parameters.total_mass * bike.parameters.g
    np.testing.assert_allclose(dh.linear, force, rtol=0, atol=1e-10 * scale)
    np.testing.assert_allclose(dh.angular, moment, rtol=0, atol=1e-10 * scale)


# ----------------------------------------------------------------------------------------------
# Symmetries

_MIRRORED = ("y", "yaw", "lean", "steer")  # coordinates (and rates) negated by the mirror y -> -y


def mirror(values: dict) -> dict:
    out = dict(values)
    for name in ("y", "yaw", "lean", "steer", "lean_rate", "steer_rate"):
        out[name] = -out[name]
    return out


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("seed", range(4))
def test_mirror_symmetry(bike, mode, seed):
    rng = np.random.default_rng(3000 + seed)
    values = random_state_values(rng)
    loads = random_loads(rng, mode)
    mirrored_loads = Loads(lean_torque=-loads.lean_torque, steer_torque=-loads.steer_torque,
                           drive_torque=loads.drive_torque, drag_area=loads.drag_area, air_density=loads.air_density)
    state, mirrored_state = bike.state(**values), bike.state(**mirror(values))
    result = bike.evaluate(state, loads, mode)
    mirrored = bike.evaluate(mirrored_state, mirrored_loads, mode)
    sign = np.array([-1.0 if n in _MIRRORED else 1.0 for n in COORDINATE_NAMES])
    # Coordinates and rates mirror to round-off (pitch and dependent rates are solved separately).
    np.testing.assert_allclose(mirrored_state.q, sign * state.q, rtol=0, atol=1e-13)
    np.testing.assert_allclose(mirrored_state.qdot, sign * state.qdot, rtol=0, atol=1e-11)
    # Accelerations up to ~1e3 rad/s^2 at the extreme states, forces ~1e3 N: round-off ~1e-13 relative;
    # 1e-10 relative to the largest entry.
    acc_scale = np.max(np.abs(result.qddot))
    np.testing.assert_allclose(mirrored.qddot, sign * result.qddot, rtol=0, atol=1e-10 * acc_scale)
    force_scale = max(np.max(np.abs(f)) for f in result.contact_forces.values())
    for wheel in ("rear", "front"):
        np.testing.assert_allclose(mirrored.contact_forces[wheel],
                                   np.array([1.0, -1.0, 1.0]) * result.contact_forces[wheel],
                                   rtol=0, atol=1e-10 * force_scale)
    assert mirrored.drive_torque == pytest.approx(result.drive_torque, rel=1e-10, abs=1e-10 * force_scale)
    # The state is far from symmetric itself, so the check is not vacuous.
    assert np.max(np.abs(result.qddot[[INDEX["lean"], INDEX["steer"]]])) > 1e-3


def _rotation_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("seed", range(4))
def test_invariance_under_yaw_and_ground_position(bike, mode, seed):
    rng = np.random.default_rng(4000 + seed)
    values = random_state_values(rng)
    loads = random_loads(rng, mode)
    reference = dict(values, x=0.0, y=0.0, yaw=0.0)
    moved = bike.evaluate(bike.state(**values), loads, mode)
    base = bike.evaluate(bike.state(**reference), loads, mode)
    yaw = values["yaw"]
    back = _rotation_z(-yaw)
    ix, iy = INDEX["x"], INDEX["y"]
    acc_scale = np.max(np.abs(base.qddot))
    # Round-off: rotating and translating the inputs perturbs them by ~eps * 5 m; 1e-10 of the scale.
    tol = 1e-10 * acc_scale
    np.testing.assert_allclose(back @ moved.qddot[[ix, iy]], base.qddot[[ix, iy]], rtol=0, atol=tol)
    others = [i for i in range(N_COORDINATES) if i not in (ix, iy)]
    np.testing.assert_allclose(moved.qddot[others], base.qddot[others], rtol=0, atol=tol)
    force_scale = max(np.max(np.abs(f)) for f in base.contact_forces.values())
    for wheel in ("rear", "front"):
        assert moved.normal_force(wheel) == pytest.approx(base.normal_force(wheel), abs=1e-10 * force_scale)
        np.testing.assert_allclose(back @ moved.contact_forces[wheel][:2], base.contact_forces[wheel][:2],
                                   rtol=0, atol=1e-10 * force_scale)
    assert moved.kinetic_energy == pytest.approx(base.kinetic_energy, rel=1e-12)
    assert moved.potential_energy == pytest.approx(base.potential_energy, rel=1e-12)


# ----------------------------------------------------------------------------------------------
# Constant-speed mode

@pytest.mark.parametrize("seed", range(5))
def test_constant_speed_drive_torque(bike, seed):
    rng = np.random.default_rng(5000 + seed)
    state = bike.state(**random_state_values(rng))
    loads = random_loads(rng, CONSTANT_SPEED)
    prescribed = bike.evaluate(state, loads, CONSTANT_SPEED)
    # The prescribed-rate row of the KKT system has a single unit entry: the solve returns exactly 0.
    assert prescribed.accelerations["rear_wheel"] == 0.0
    assert prescribed.drive_torque != 0.0
    driven = bike.evaluate(state, Loads(lean_torque=loads.lean_torque, steer_torque=loads.steer_torque,
                                        drive_torque=prescribed.drive_torque, drag_area=loads.drag_area,
                                        air_density=loads.air_density), CONSTANT_ENERGY)
    # The drive torque (up to ~1e3 N m) is a multiplier known to ~1e-13 relative; the resulting rear wheel
    # acceleration is then round-off, ~1e-12 of the other accelerations.
    acc_scale = np.max(np.abs(prescribed.qddot))
    assert abs(driven.accelerations["rear_wheel"]) < 1e-10 * acc_scale
    # With the same drive torque both modes are the same motion.
    np.testing.assert_allclose(driven.qddot, prescribed.qddot, rtol=0, atol=1e-10 * acc_scale)
    for wheel in ("rear", "front"):
        np.testing.assert_allclose(driven.contact_forces[wheel], prescribed.contact_forces[wheel], rtol=0,
                                   atol=1e-10 * np.max(np.abs(prescribed.contact_forces[wheel])))
    assert driven.applied_power == pytest.approx(prescribed.applied_power, rel=1e-10)


def test_constant_speed_mode_refuses_drive_torque(bike):
    with pytest.raises(ValueError, match="drive torque"):
        bike.evaluate(bike.state(rear_wheel_rate=-10.0), Loads(drive_torque=1.0), CONSTANT_SPEED)


def test_as_dict_is_keyed_by_name(bike):
    result = bike.evaluate(bike.state(lean=0.2, steer=0.1, rear_wheel_rate=-15.0), Loads(steer_torque=1.0))
    d = result.as_dict()
    for key in ("coordinates", "rates", "accelerations"):
        assert list(d[key]) == list(COORDINATE_NAMES)
    assert set(d["contact_forces"]) == {"rear", "front"}
    assert d["contact_forces"]["front"][2] == pytest.approx(-result.normal_force("front"), rel=1e-15)
    assert set(d["energy"]) == {"kinetic", "potential"} and set(d["residuals"]) == {"holonomic", "nonholonomic"}
    json.dumps(d)  # plain floats only
    assert len(CONSTRAINT_ROWS) == 5


# ----------------------------------------------------------------------------------------------
# The evaluate command

def run_evaluate(argv: list[str], capsys) -> tuple[int, str, str]:
    """Run ``bicycle-mb evaluate ARGV`` in-process through the real entry point; (status, stdout, stderr)."""
    from bicycle_mb.cli import main

    status = main(["evaluate", *argv])
    out, err = capsys.readouterr()
    return status, out, err


CLI_STATE = dict(lean=0.4, steer=-0.3, yaw=0.7, lean_rate=0.5, steer_rate=-0.8, rear_wheel_rate=-16.0)


def cli_arguments(values: dict, **extra) -> list[str]:
    argv = [str(BENCHMARK)]
    for k, v in {**values, **extra}.items():
        argv.append(f"--{k.replace('_', '-')}={v!r}" if isinstance(v, float) else f"--{k.replace('_', '-')}={v}")
    return argv


@pytest.mark.parametrize("mode", MODES)
def test_evaluate_json_matches_evaluation(bike, capsys, mode):
    argv = cli_arguments(CLI_STATE, lean_torque=2.0, steer_torque=-1.5, mode=mode) + ["--json"]
    status, out, err = run_evaluate(argv, capsys)
    assert status == 0, err
    d = json.loads(out)
    expected = bike.evaluate(bike.state(**CLI_STATE), Loads(lean_torque=2.0, steer_torque=-1.5), mode)
    for key in ("coordinates", "rates", "accelerations"):
        assert list(d[key]) == list(COORDINATE_NAMES)
    # Same computation, and JSON round-trips doubles exactly: equality to the last bit.
    assert d["coordinates"] == expected.state.coordinates
    assert d["rates"] == expected.state.rates
    assert d["accelerations"] == expected.accelerations
    assert d["contact_forces"] == {w: [float(x) for x in f] for w, f in expected.contact_forces.items()}
    assert d["energy"] == {"kinetic": expected.kinetic_energy, "potential": expected.potential_energy}
    assert set(d["residuals"]) == {"holonomic", "nonholonomic"}
    assert d["residuals"]["holonomic"] < 1e-13 and d["residuals"]["nonholonomic"] < 1e-12
    assert d["mode"] == mode and d["drive_torque"] == expected.drive_torque
    assert d["coordinates"]["lean"] == 0.4 and d["coordinates"]["yaw"] == 0.7
    if mode == CONSTANT_SPEED:
        assert d["accelerations"]["rear_wheel"] == 0.0 and d["drive_torque"] != 0.0


def test_evaluate_upright_at_rest_json(capsys):
    status, out, err = run_evaluate(cli_arguments(dict(lean=0.0, steer=0.0, lean_rate=0.0, steer_rate=0.0,
                                                       rear_wheel_rate=0.0)) + ["--json"], capsys)
    assert status == 0, err
    forces = json.loads(out)["contact_forces"]
    # As test_upright_static_normal_loads (1e-10 N, well above the ~1e-12 N round-off).
    assert abs(-forces["rear"][2] - 612.836470588236) < 1e-10
    assert abs(-forces["front"][2] - 309.303529411765) < 1e-10


def test_evaluate_table_names_coordinates(capsys):
    status, out, err = run_evaluate(cli_arguments(CLI_STATE), capsys)
    assert status == 0, err
    for name in COORDINATE_NAMES:
        assert any(line.split()[:1] == [name] for line in out.splitlines()), name
    for word in ("rear", "front", "drive torque", "kinetic energy", "potential energy", "holonomic residual",
                 "nonholonomic residual", "rad/s^2", "N m"):
        assert word in out


@pytest.mark.parametrize("overrides, words", [
    (dict(lean=1.6), ["lean = 1.6 rad", "90 degrees"]),
    (dict(lean=-1.5707963267948966), ["lean = -1.5707963267948966 rad", "90 degrees"]),
    (dict(lean=1.4, steer=2.0), ["front wheel cannot touch the ground", "lean = 1.4 rad", "steer = 2.0 rad"]),
    (dict(lean="nan"), ["lean = nan", "finite"]),
    (dict(steer_torque="inf"), ["steer torque = inf", "finite"]),
])
def test_evaluate_bad_input_exits_2_with_message(capsys, overrides, words):
    status, out, err = run_evaluate(cli_arguments({**CLI_STATE, **overrides}), capsys)
    assert status == 2
    assert out == ""
    assert "Traceback" not in err and err.count("\n") == 1, err
    for word in words:
        assert word in err, (word, err)


def test_evaluate_missing_model_exits_2(capsys, tmp_path):
    status, out, err = run_evaluate([str(tmp_path / "nope.toml")] + cli_arguments(CLI_STATE)[1:], capsys)
    assert status == 2 and "nope.toml" in err and "not found" in err and "Traceback" not in err


def test_evaluate_modes_are_those_of_the_dynamics():
    from bicycle_mb.cli import evaluate as evaluate_cli

    assert evaluate_cli.MODES == MODES and evaluate_cli.CONSTANT_ENERGY == CONSTANT_ENERGY


def test_evaluate_command_line_script():
    """The installed ``bicycle-mb`` script, in a fresh interpreter: exit status 2 and a one-line message, no
    traceback; and a good state's JSON."""
    script = Path(sys.executable).with_name("bicycle-mb")
    if not script.exists():
        # CI installs the package into the interpreter that runs the tests: there the script must exist.
        if os.environ.get("CI"):
            pytest.fail(f"no installed bicycle-mb script next to {sys.executable} in CI")
        pytest.skip(f"no installed bicycle-mb script next to {sys.executable}")
    state = ["--steer", "0.05", "--lean-rate", "0", "--steer-rate", "0", "--rear-wheel-rate", "-15"]
    bad = subprocess.run([str(script), "evaluate", str(BENCHMARK), "--lean", "1.6", *state],
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2
    assert bad.stdout == ""
    assert bad.stderr == "bicycle-mb: error: lean = 1.6 rad is at or past 90 degrees: the bicycle lies on the ground\n"
    good = subprocess.run([str(script), "evaluate", str(BENCHMARK), "--lean", "0.1", *state, "--json"],
                          capture_output=True, text=True, timeout=60)
    assert good.returncode == 0, good.stderr
    assert set(json.loads(good.stdout)) >= {"coordinates", "rates", "accelerations", "contact_forces", "energy",
                                            "residuals"}


def random_loaded_ode_state(bike: Bicycle, mode: str, rng: np.random.Generator):
    """A ReducedODE with random lean and steer torques and drag, and a random large-angle state."""
    from bicycle_mb.model.reduced_ode import ReducedODE

    rate = rng.uniform(-30.0, -3.0)
    loads = Loads(lean_torque=rng.normal(), steer_torque=rng.normal(), drag_area=0.5, air_density=1.2)
    state = bike.state(lean=rng.uniform(-1.0, 1.0), steer=rng.uniform(-1.2, 1.2), yaw=rng.uniform(-3, 3),
                       x=rng.normal(), y=rng.normal(), lean_rate=rng.normal(), steer_rate=rng.normal(),
                       rear_wheel_rate=rate)
    return ReducedODE(bike, mode, loads=loads, rear_wheel_rate=rate), state, loads


@pytest.mark.parametrize("mode", MODES)
def test_reduced_ode_matches_kkt_evaluation(mode):
    """The integrated right-hand side (null-space form) and Bicycle.evaluate (full KKT system with
    multipliers) solve the same equations: at random large-angle states with loads and drag their
    accelerations agree to round-off (1e-10 relative to accelerations of order 1-100 rad/s^2)."""
    bike = Bicycle.from_file(BENCHMARK)
    rng = np.random.default_rng(2024)
    for _ in range(8):
        ode, state, loads = random_loaded_ode_state(bike, mode, rng)
        ydot = ode(0.0, ode.y_from_state(state))
        ev = bike.evaluate(state, loads, mode)
        for name in ode.coordinates:
            assert ydot[ode.index[name]] == pytest.approx(state.rate(name), rel=1e-12, abs=1e-12)
        for name in ode.speeds:
            expected = ev.accelerations[name]
            assert ydot[ode.index[f"{name}_rate"]] == pytest.approx(expected, rel=1e-10, abs=1e-10)


@pytest.mark.parametrize("mode", MODES)
def test_reduced_ode_evaluation_matches_kkt_evaluation(mode):
    """The simulations sample outputs through ReducedODE.evaluate (multipliers recovered from the
    reduced equations); it must give what Bicycle.evaluate's KKT solve gives: forces to 1e-9 N of
    loads of ~100-1000 N, energies and powers to 1e-10 relative, the same residuals' order."""
    bike = Bicycle.from_file(BENCHMARK)
    rng = np.random.default_rng(77)
    for _ in range(6):
        ode, state, loads = random_loaded_ode_state(bike, mode, rng)
        fast = ode.evaluate(0.0, ode.y_from_state(state))
        ref = bike.evaluate(state, loads, mode)
        np.testing.assert_allclose(fast.state.q, ref.state.q, rtol=0, atol=1e-14)
        np.testing.assert_allclose(fast.qddot, ref.qddot, rtol=1e-10, atol=1e-10)
        for wheel in ("rear", "front"):
            np.testing.assert_allclose(fast.contact_forces[wheel], ref.contact_forces[wheel], rtol=0, atol=1e-9)
            np.testing.assert_allclose(fast.contact_points[wheel], ref.contact_points[wheel], rtol=0, atol=1e-14)
        assert fast.drive_torque == pytest.approx(ref.drive_torque, rel=1e-10, abs=1e-10)
        assert fast.kinetic_energy == pytest.approx(ref.kinetic_energy, rel=1e-12)
        assert fast.potential_energy == pytest.approx(ref.potential_energy, rel=1e-12)
        assert fast.applied_power == pytest.approx(ref.applied_power, rel=1e-10, abs=1e-10)
        assert fast.holonomic_residual < 1e-13 and fast.nonholonomic_residual < 1e-12


def test_evaluate_cli_reads_negative_values_in_exponent_notation(capsys):
    """Issue 3 writes the command as `--rear-wheel-rate R`: a negative rate such as -1.5e1 rad/s must be
    read as that value, not as an option (Python 3.11's argparse alone would refuse it)."""
    from bicycle_mb.cli import main

    assert main(["evaluate", str(BENCHMARK), "--lean", "-1e-1", "--steer", "5e-2", "--lean-rate", "0.3",
                 "--steer-rate", "-2e-1", "--rear-wheel-rate", "-1.5e1", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["coordinates"]["lean"] == -0.1 and data["rates"]["steer"] == -0.2
    assert data["rates"]["rear_wheel"] == -15.0


@pytest.mark.parametrize("mode", MODES)
def test_far_from_the_origin_nothing_changes(mode):
    """The ground is uniform: 1 km away (a long coast-down's distance) the right-hand side, the
    evaluation's forces and the dependent rates are those at the origin, to the last few ulps
    (accelerations 1e-12 absolute; contact points shifted by exactly the offset to 1e-12 m)."""
    bike = Bicycle.from_file(BENCHMARK)
    rng = np.random.default_rng(11)
    ode, state, loads = random_loaded_ode_state(bike, mode, rng)
    far_q = state.q.copy()
    far_q[INDEX["x"]] += 1000.0
    far_q[INDEX["y"]] -= 700.0
    far = bike.state(**{n: far_q[INDEX[n]] for n in ("x", "y", "yaw", "lean", "steer", "rear_wheel", "front_wheel")},
                     lean_rate=state.rate("lean"), steer_rate=state.rate("steer"),
                     rear_wheel_rate=state.rate("rear_wheel"))
    np.testing.assert_allclose(far.qdot, state.qdot, rtol=0, atol=1e-12)
    y_near, y_far = ode.y_from_state(state), ode.y_from_state(far)
    np.testing.assert_allclose(ode(0.0, y_far), ode(0.0, y_near), rtol=0, atol=1e-12)
    for a, b in ((ode.evaluate(0.0, y_far), ode.evaluate(0.0, y_near)), (bike.evaluate(far, loads, mode),
                                                                          bike.evaluate(state, loads, mode))):
        for wheel in ("rear", "front"):
            np.testing.assert_allclose(a.contact_forces[wheel], b.contact_forces[wheel], rtol=0, atol=1e-10)
            np.testing.assert_allclose(a.contact_points[wheel] - b.contact_points[wheel], [1000.0, -700.0, 0.0],
                                       rtol=0, atol=1e-12)
