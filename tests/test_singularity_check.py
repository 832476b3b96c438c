"""The step-end singularity check at a state no evaluation ended at
(:meth:`bicycle_mb.model.reduced_ode.ReducedODE.constraint_check`): the constraint rows as the rates'
stage computes them, then their singularity (:func:`bicycle_mb.model.kernels.singularity_of_rows`)
without comparing the state with anything, so that it is a function of the configuration alone."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from bicycle_mb.model import kernels
from bicycle_mb.model.dynamics import Bicycle
from bicycle_mb.model.kernels.rates import constraint_rows
from bicycle_mb.model.parameters import benchmark_parameters
from bicycle_mb.model.dynamics import CONSTANT_ENERGY, CONSTANT_SPEED
from bicycle_mb.model.reduced_ode import ReducedODE


@pytest.fixture(scope="module")
def bike():
    return Bicycle(benchmark_parameters())


def _rows_singularity(ode):
    """The check's definition: the rows from Pinocchio's Jacobian at the configuration the check
    solved (``ode.q``) and the contact geometry it left, then ``singularity_of_rows``."""
    w = ode._ws[0]
    data = pin.Data(ode.bicycle.model)
    pin.computeJointJacobians(ode.bicycle.model, data, ode._q.copy())
    A = np.zeros_like(w["A"])
    constraint_rows(np.asfortranarray(data.J), w["geo"], w["rear_mask"], w["front_mask"], A)
    return kernels.singularity_of_rows(A, w["dep"], np.zeros_like(w["Ad"]), np.zeros_like(w["piv2"]),
                                       np.zeros_like(w["work"]))


@pytest.mark.parametrize("mode", [CONSTANT_ENERGY, CONSTANT_SPEED])
@pytest.mark.parametrize("lean, steer", [(0.0, 0.0), (0.3, -0.4), (-1.0, 1.2)])
def test_the_check_is_the_singularity_of_the_rows_at_the_configuration(bike, mode, lean, steer):
    ode = ReducedODE(bike, mode, rear_wheel_rate=-10.0)
    y = ode.y_from_state(bike.state(lean=lean, steer=steer, yaw=0.7, x=3.0, y=-2.0, rear_wheel=1.0,
                                    front_wheel=-2.0, lean_rate=0.4, steer_rate=-0.3, rear_wheel_rate=-10.0))
    _, sign, rcond = ode.constraint_check(y)
    assert (sign, rcond) == _rows_singularity(ode)  # the same arithmetic on the same rows: bit for bit
    assert sign in (-1.0, 1.0) and 0.0 < rcond <= 1.0


@pytest.mark.parametrize("angle", [math.nan, math.inf, -math.inf, 1e300])
def test_the_wheel_angles_do_not_enter_the_check(bike, angle):
    """The wheels' rotations about their axles leave the contact points where they are: any wheel
    angle, even one that is not finite, gives the check of the same state with zero wheel angles."""
    ode = ReducedODE(bike, CONSTANT_ENERGY, rear_wheel_rate=-10.0)
    y = ode.y_from_state(bike.state(lean=0.2, steer=0.5, lean_rate=0.1, rear_wheel_rate=-10.0))
    reference = ode.constraint_check(y.copy())
    for wheel in ("rear_wheel", "front_wheel"):
        odd = y.copy()
        odd[ode.coordinates.index(wheel)] = angle
        pitch, sign, rcond = ode.constraint_check(odd)
        assert math.isfinite(rcond) and sign == reference[1]
        np.testing.assert_allclose([pitch, rcond], [reference[0], reference[2]], rtol=1e-12, atol=0)
