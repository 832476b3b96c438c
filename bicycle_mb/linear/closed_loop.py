"""The linearized equations closed by a linear steer-torque law, analytic and numerical.

With the law ``f = P q + D q' + f0`` (:meth:`bicycle_mb.model.control.PDController.feedback_matrices`,
``q = [lean, steer]``, ``f = [lean torque, steer torque]``) the linearized equations
``M q'' + v C1 q' + (g K0 + v^2 K2) q = f`` become::

    M q'' + (v C1 - D) q' + (g K0 + v^2 K2 - P) q = f0

:func:`closed_loop_state_matrix` is their first-order state matrix for ``[lean, steer, lean_rate,
steer_rate]``; :func:`numerical_closed_loop` differentiates the nonlinear closed loop (the
:class:`~bicycle_mb.model.reduced_ode.ReducedODE` with the controller inside its right-hand side)
about upright straight running by central differences with Richardson extrapolation, the linearizer's
own scheme, so the two can be compared entry by entry.
"""

from __future__ import annotations

import numpy as np

from ..model.conventions import LINEAR_COORDINATES
from ..model.dynamics import CONSTANT_SPEED, check_mode
from ..model.reduced_ode import ReducedODE
from .analytic import LinearCoefficients
from .linearize import central_difference

__all__ = ["closed_loop_state_matrix", "closed_loop_eigenvalues", "numerical_closed_loop", "STATE_NAMES"]

#: Order of the closed-loop state: the lean and steer angles, then their rates.
STATE_NAMES = (*LINEAR_COORDINATES, *(f"{n}_rate" for n in LINEAR_COORDINATES))


def closed_loop_state_matrix(coeffs: LinearCoefficients, controller, speed) -> np.ndarray:
    """State matrix (..., 4, 4) of the linearized equations closed by ``controller`` (any object with
    ``feedback_matrices() -> (P, D, f0)``) at ``speed`` (m/s, a float or an array)."""
    P, D, _ = controller.feedback_matrices()
    speed = np.asarray(speed, dtype=float)
    Minv = np.linalg.inv(coeffs.M)
    A = np.zeros(speed.shape + (4, 4))
    A[..., 0:2, 2:4] = np.eye(2)
    A[..., 2:4, 0:2] = -Minv @ (coeffs.stiffness(speed) - P)
    A[..., 2:4, 2:4] = -Minv @ (coeffs.damping(speed) - D)
    return A


def closed_loop_eigenvalues(coeffs: LinearCoefficients, controller, speeds) -> np.ndarray:
    """Eigenvalues (1/s) of the closed loop at each speed, shape (len(speeds), 4), each row sorted by
    real part then imaginary part (no mode labels: a controller mixes the open-loop modes)."""
    eigs = np.linalg.eigvals(closed_loop_state_matrix(coeffs, controller, np.atleast_1d(speeds)))
    order = np.lexsort((eigs.imag, eigs.real), axis=-1)
    return np.take_along_axis(eigs, order, axis=-1)


def numerical_closed_loop(bicycle, controller, *, speed: float, mode: str = CONSTANT_SPEED, step: float = 0.05,
                          levels: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """The closed loop's state matrix (4, 4) by finite differences of the nonlinear model about upright
    straight running at ``speed`` (m/s), and an error estimate of each entry (the change over the
    last extrapolation level).  In constant-energy mode the rear-wheel rate is a state too; the
    lean-steer block is returned, which is decoupled from it upright by the mirror symmetry."""
    check_mode(mode)
    rear_rate = -speed / bicycle.parameters.rR
    ode = ReducedODE(bicycle, mode, rear_wheel_rate=rear_rate, controller=controller)
    y0 = ode.y_from_state(bicycle.state(rear_wheel_rate=rear_rate))
    rows = [ode.index[f"{n}_rate"] for n in LINEAR_COORDINATES]
    columns = [ode.index[n] for n in STATE_NAMES]
    A = np.zeros((4, 4))
    err = np.zeros((4, 4))
    A[0:2, 2:4] = np.eye(2)

    def accelerations(k: int, h: float) -> np.ndarray:
        y = y0.copy()
        y[columns[k]] += h
        ode.pitch_guess = 0.0
        return ode(0.0, y)[rows]

    for k in range(4):
        value, estimate = central_difference(lambda h, k=k: accelerations(k, h), step, levels)
        A[2:4, k] = value
        err[2:4, k] = estimate
    return A, err
