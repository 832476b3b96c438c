"""Tests of the rolling-contact layer (:mod:`bicycle_mb.model.contact`) against finite differences.

Every check compares an analytic quantity of contact.py with a finite difference of something
computed independently of it: positions of material points from Pinocchio's placements, the wheel
height function, the constraint rows evaluated along a curve.  States are large-angle (lean up to
+-1.2 rad, steer up to +-1.5 rad, arbitrary yaw and ground position) with the pitch solved, drawn
from seeded generators.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from bicycle_mb.model.contact import (
    CONSTRAINT_ROWS,
    constraint_matrix,
    holonomic_residuals,
    solve_pitch,
    velocity_product_terms,
    wheel_contact,
)
from bicycle_mb.model.conventions import INDEX, N_COORDINATES
from bicycle_mb.model.dynamics import Bicycle
from bicycle_mb.errors import ConfigurationError

MODELS = Path(__file__).resolve().parent.parent / "models"
BENCHMARK = MODELS / "meijaard2007_benchmark.toml"
ALL_MODELS = ("meijaard2007_benchmark.toml", "meijaard2007_simplified.toml", "CrescendoBenchmark.txt")


@pytest.fixture(scope="module")
def bike() -> Bicycle:
    return Bicycle.from_file(BENCHMARK)


def random_configuration(bike: Bicycle, rng: np.random.Generator) -> np.ndarray:
    """A large-angle configuration with the pitch solved (front wheel on the ground)."""
    q = np.zeros(N_COORDINATES)
    q[INDEX["x"]], q[INDEX["y"]] = rng.uniform(-5.0, 5.0, size=2)
    q[INDEX["yaw"]] = rng.uniform(-math.pi, math.pi)
    q[INDEX["lean"]] = rng.uniform(-1.2, 1.2)
    q[INDEX["steer"]] = rng.uniform(-1.5, 1.5)
    q[INDEX["rear_wheel"]], q[INDEX["front_wheel"]] = rng.uniform(-math.pi, math.pi, size=2)
    return bike.solve_configuration(q)


def derivative(f, h: float):
    """``f'(0)`` by central differences with one Richardson step: ``(4 D(h/2) - D(h)) / 3``, error O(h^4)."""
    coarse = (f(h) - f(-h)) / (2 * h)
    fine = (f(h / 2) - f(-h / 2)) / h
    return (4 * fine - coarse) / 3


def material_point_velocity_fd(bike: Bicycle, q: np.ndarray, wheel: str, u: np.ndarray, h: float) -> np.ndarray:
    """Velocity of the wheel's material point at the contact for rates ``u``, by differentiating that
    (body-fixed) point's position along ``q + t u``: uses only Pinocchio placements."""
    model, data = bike.model, bike.model.createData()
    jid = bike.tree.wheel_joint(wheel)
    pin.computeJointJacobians(model, data, q)
    local = data.oMi[jid].actInv(wheel_contact(bike.tree, data, wheel).point)

    def position(t):
        pin.forwardKinematics(model, data, q + t * u)
        return data.oMi[jid].act(local)

    return derivative(position, h)


# Richardson-extrapolated central differences at h = 1e-3 of positions ~1 m along rates ~1: truncation
# O(h^4) ~ 1e-12 and round-off ~ eps |p| / h ~ 1e-13.  Measured over 20 seeded states: Jacobian rows agree
# to 2e-12 m/s, the velocity-product terms to 1.4e-11 m/s^2 (they fall as h^4: 1.5e-7 at h = 1e-2,
# 1.3e-9 at 3e-3).  1e-9 leaves a margin of 70 while any wrong or missing term (of size ~0.1) fails.
FD_STEP = 1e-3
FD_TOL = 1e-9


@pytest.mark.parametrize("seed", range(6))
def test_contact_jacobians_match_material_point_velocity(bike, seed):
    rng = np.random.default_rng(seed)
    q = random_configuration(bike, rng)
    data = bike.model.createData()
    pin.computeJointJacobians(bike.model, data, q)
    A, contacts = constraint_matrix(bike.tree, data)
    assert A.shape == (len(CONSTRAINT_ROWS), N_COORDINATES)
    for _ in range(3):
        u = rng.normal(size=N_COORDINATES)  # arbitrary rates: the Jacobian holds off the constraint manifold too
        fd = {w: material_point_velocity_fd(bike, q, w, u, FD_STEP) for w in ("rear", "front")}
        for w in ("rear", "front"):
            np.testing.assert_allclose(contacts[w].jacobian @ u, fd[w], rtol=0, atol=FD_TOL)
        np.testing.assert_allclose(A @ u, np.concatenate([fd["rear"][:2], fd["front"]]), rtol=0, atol=FD_TOL)


@pytest.mark.parametrize("seed", range(6))
def test_holonomic_row_is_gradient_of_front_height(bike, seed):
    rng = np.random.default_rng(100 + seed)
    q = random_configuration(bike, rng)
    model, data = bike.model, bike.model.createData()

    def height(qq):
        pin.forwardKinematics(model, data, qq)
        return holonomic_residuals(bike.tree, data)["front"]

    grad = np.empty(N_COORDINATES)
    for i in range(N_COORDINATES):
        e = np.zeros(N_COORDINATES)
        e[i] = 1.0
        grad[i] = derivative(lambda t: height(q + t * e), FD_STEP)
    pin.computeJointJacobians(model, data, q)
    A, _ = constraint_matrix(bike.tree, data)
    row = A[CONSTRAINT_ROWS.index("front_z")]
    # Same error budget as FD_TOL (height ~1 m, unit steps in one coordinate).
    np.testing.assert_allclose(row, grad, rtol=0, atol=FD_TOL)
    # The pitch derivative is what Newton divides by: it must be far from zero here.
    assert abs(row[INDEX["pitch"]]) > 0.1


@pytest.mark.parametrize("seed", range(6))
def test_rear_vertical_velocity_vanishes_identically(bike, seed):
    rng = np.random.default_rng(200 + seed)
    q = random_configuration(bike, rng)
    q[INDEX["pitch"]] = rng.uniform(-1.0, 1.0)  # the rear constraint holds at any pitch, consistent or not
    data = bike.model.createData()
    pin.computeJointJacobians(bike.model, data, q)
    rear = wheel_contact(bike.tree, data, "rear")
    # Analytically zero; each entry is a sum of products of O(1) terms, so round-off ~1e-16.
    np.testing.assert_allclose(rear.jacobian[2], 0.0, rtol=0, atol=1e-14)
    assert abs(rear.height) < 1e-15
    # And the contact point is the tree's (x, y) on the ground.
    np.testing.assert_allclose(rear.point, [q[INDEX["x"]], q[INDEX["y"]], 0.0], rtol=0, atol=1e-14)


@pytest.mark.parametrize("seed", range(6))
def test_velocity_product_terms_are_time_derivative_of_constraint_rows(bike, seed):
    rng = np.random.default_rng(300 + seed)
    q0 = random_configuration(bike, rng)
    q1 = rng.normal(size=N_COORDINATES)
    q2 = rng.normal(size=N_COORDINATES)
    model, data = bike.model, bike.model.createData()

    def rows(t):
        pin.computeJointJacobians(model, data, q0 + t * q1 + 0.5 * t * t * q2)
        A, _ = constraint_matrix(bike.tree, data)
        return A @ (q1 + t * q2)

    fd = derivative(rows, FD_STEP)
    pin.computeJointJacobiansTimeVariation(model, data, q0, q1)
    A, _ = constraint_matrix(bike.tree, data)
    analytic = A @ q2 + velocity_product_terms(bike.tree, data, q1)
    # Error budget as for FD_TOL; zeta itself is of order 1 m/s^2 here, so a wrong term cannot hide.
    assert np.max(np.abs(velocity_product_terms(bike.tree, data, q1))) > 0.1
    np.testing.assert_allclose(analytic, fd, rtol=0, atol=FD_TOL)


def test_velocity_product_difference_error_falls_as_h4(bike):
    """The finite-difference error against the analytic zeta shrinks as h^4 (Richardson-extrapolated central
    differences) until round-off: the analytic value is the limit, not merely close to it."""
    rng = np.random.default_rng(350)
    q0 = random_configuration(bike, rng)
    q1, q2 = rng.normal(size=N_COORDINATES), rng.normal(size=N_COORDINATES)
    model, data = bike.model, bike.model.createData()

    def rows(t):
        pin.computeJointJacobians(model, data, q0 + t * q1 + 0.5 * t * t * q2)
        return constraint_matrix(bike.tree, data)[0] @ (q1 + t * q2)

    pin.computeJointJacobiansTimeVariation(model, data, q0, q1)
    analytic = constraint_matrix(bike.tree, data)[0] @ q2 + velocity_product_terms(bike.tree, data, q1)
    errors = [np.max(np.abs(derivative(rows, h) - analytic)) for h in (4e-2, 2e-2)]
    # Halving h divides an O(h^4) error by 16; between 10 and 25 allows for the next-order term.
    assert 10 < errors[0] / errors[1] < 25, errors


@pytest.mark.parametrize("seed", range(10))
def test_pitch_solve_residual(bike, seed):
    rng = np.random.default_rng(400 + seed)
    q = random_configuration(bike, rng)
    data = bike.model.createData()
    pin.forwardKinematics(bike.model, data, q)
    residuals = holonomic_residuals(bike.tree, data)
    # solve_pitch iterates to round-off: heights of ~1 m are then known to a few ulp (~1e-16 m).
    assert abs(residuals["front"]) < 1e-13
    assert abs(residuals["rear"]) < 1e-13
    assert abs(q[INDEX["pitch"]]) < math.pi / 2


def test_pitch_solve_warm_start_gives_same_pitch(bike):
    rng = np.random.default_rng(7)
    q = random_configuration(bike, rng)
    q_again = q.copy()
    q_again[INDEX["pitch"]] += 0.05
    solve_pitch(bike.tree, bike.model.createData(), q_again)
    # Newton converges to the same root; round-off ~1e-16 rad, well inside 1e-12.
    assert abs(q_again[INDEX["pitch"]] - q[INDEX["pitch"]]) < 1e-12


def test_front_wheel_cannot_touch_ground_raises(bike):
    # At lean 1.4 rad, steer 2.0 rad the front wheel reaches below the ground at every pitch in
    # (-90, 90) degrees (its height residual stays between about 0.15 and 0.43 m): no contact exists.
    with pytest.raises(ConfigurationError) as excinfo:
        bike.state(lean=1.4, steer=2.0)
    message = str(excinfo.value)
    assert "front wheel cannot touch the ground" in message
    assert "lean = 1.4 rad" in message and "steer = 2.0 rad" in message


@pytest.mark.parametrize("lean", [math.pi / 2, 1.6, -1.6, -math.pi])
def test_lean_at_or_past_90_degrees_raises(bike, lean):
    with pytest.raises(ConfigurationError) as excinfo:
        bike.state(lean=lean)
    message = str(excinfo.value)
    assert f"lean = {lean!r} rad" in message and "90 degrees" in message


@pytest.mark.parametrize("model_file", ALL_MODELS)
def test_upright_reference_is_consistent(model_file):
    bike = Bicycle.from_file(MODELS / model_file)
    state = bike.state()
    # The upright reference satisfies the front contact with zero pitch by construction of the tree.
    assert state.coordinate("pitch") == pytest.approx(0.0, abs=1e-15)
    data = bike.model.createData()
    pin.computeJointJacobians(bike.model, data, state.q)
    contacts = {w: wheel_contact(bike.tree, data, w) for w in ("rear", "front")}
    p = bike.parameters
    np.testing.assert_allclose(contacts["rear"].point, [0.0, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(contacts["front"].point, [p.w, 0.0, 0.0], atol=1e-15)


@pytest.mark.parametrize("seed", range(5))
def test_rear_wheel_closed_form_matches_placements(bike, seed):
    """The hot path takes the rear wheel's geometry from x, y, yaw and lean in closed form; it must be
    Pinocchio's placement of the rear wheel joint to round-off (~1e-16 m for O(1) m positions)."""
    from bicycle_mb.model.contact import wheel_geometries

    rng = np.random.default_rng(600 + seed)
    q = random_configuration(bike, rng)
    data = bike.model.createData()
    pin.forwardKinematics(bike.model, data, q)
    closed, placed = wheel_geometries(bike.tree, data, q)[0], wheel_geometries(bike.tree, data)[0]
    for attr in ("c", "a", "d", "P"):
        np.testing.assert_allclose(getattr(closed, attr), getattr(placed, attr), rtol=0, atol=1e-14)


def test_pitch_solve_refuses_the_unphysical_root(bike):
    """From a far guess (2 rad nose-up) Newton lands on the other root of the front contact condition,
    the frame turned over backwards about the rear axle, where pitching further lifts the front wheel
    less, not more (positive slope): it must be refused, not returned."""
    q = np.zeros(N_COORDINATES)
    q[INDEX["pitch"]] = 2.0
    with pytest.raises(ConfigurationError, match="unphysical root"):
        solve_pitch(bike.tree, bike.model.createData(), q)
    # From the upright reference's guess the physical root: pitch 0 to round-off.
    q[INDEX["pitch"]] = 0.0
    solve_pitch(bike.tree, bike.model.createData(), q)
    assert abs(q[INDEX["pitch"]]) < 1e-15
