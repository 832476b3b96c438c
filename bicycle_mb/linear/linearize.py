"""Numerical linearization of the nonlinear model, SPACAR-style.

The coefficients ``M, C1, K0, K2`` of ``M q'' + v C1 q' + (g K0 + v^2 K2) q = f`` are recovered by
finite differences of the nonlinear constrained equations of motion about upright straight-ahead
running, through exactly the first-order system the simulations integrate
(:class:`bicycle_mb.model.reduced_ode.ReducedODE`): pitch re-solved from the front contact, dependent rates
from the no-slip conditions, accelerations from the constrained (KKT) equations.  The Appendix A
formulas are never used here.

With ``F`` the lean and steer accelerations as functions of ``z = (lean, steer, lean rate, steer rate)``
and of the applied ``f = (lean torque, steer torque)``:

* ``dF/df = M^-1``                          -> ``M``
* ``dF/dz = -M^-1 [g K0 + v^2 K2, v C1]``   -> stiffness and damping at speed ``v``
* at ``v = 0``: stiffness ``g K0``          -> ``K0``; then ``K2`` and ``C1`` from speed ``v``.

Each derivative is a central difference with Richardson extrapolation over halved steps
(``D(h) = F' + a2 h^2 + a4 h^4 + ...``).  Mirror symmetry makes ``F`` odd in ``(z, f)`` about the
upright state, so the central differences have only even error terms and the extrapolation removes
them level by level; a large first step (0.05 rad) keeps round-off small.  The error estimate of
each derivative is the difference between the last two extrapolation levels (plus round-off), and is
propagated to each coefficient.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .analytic import LinearCoefficients
from ..model.conventions import LINEAR_COORDINATES
from ..model.dynamics import CONSTANT_SPEED, Bicycle, Loads, check_mode
from ..model.reduced_ode import ReducedODE

__all__ = ["Linearization", "linearize", "central_difference", "MATRIX_NAMES"]

MATRIX_NAMES = ("M", "C1", "K0", "K2")
_EPS = np.finfo(float).eps
_ROUNDOFF_FACTOR = 8.0


@dataclass(frozen=True)
class Linearization:
    """Numerically recovered coefficients with an error estimate for each entry.

    Attributes
    ----------
    coefficients : LinearCoefficients
    error_estimate : dict
        ``{"M": ndarray (2, 2), ...}``: estimated absolute error of each entry.
    n_evaluations : int
        Right-hand-side evaluations used.
    """

    model: str
    mode: str
    speed: float
    step: float
    levels: int
    coefficients: LinearCoefficients
    error_estimate: dict
    n_evaluations: int

    def as_dict(self) -> dict:
        out = {"model": self.model, "mode": self.mode, "speed": self.speed}
        out.update(self.coefficients.as_dict())
        out["error_estimate"] = {k: [[float(x) for x in row] for row in v] for k, v in self.error_estimate.items()}
        out["step"] = self.step
        out["richardson_levels"] = self.levels
        out["n_evaluations"] = self.n_evaluations
        return out


def central_difference(f, h: float, levels: int) -> tuple[np.ndarray, np.ndarray]:
    """Derivative at 0 of ``f: float -> ndarray`` by central differences with Richardson extrapolation.

    Uses steps ``h, h/2, ..., h/2**levels``; ``levels = 0`` is the plain central difference (error
    O(h^2)).  Returns the estimate and an error estimate: the last level's correction (for
    ``levels = 0``, the difference to the half-step central difference), and at least the round-off
    of the finest difference, ``8 eps (|f(h)| + |f(-h)|) / 2h``; the factor 8 allows for the
    amplification of round-off in the constrained solve (measured: 2-4 on the benchmark).
    """
    table = []
    for k in range(levels + 1):
        hk = h / 2**k
        fp, fm = f(hk), f(-hk)
        row = [(fp - fm) / (2 * hk)]
        for j in range(1, k + 1):
            row.append(row[j - 1] + (row[j - 1] - table[k - 1][j - 1]) / (4**j - 1))
        table.append(row)
        roundoff = _ROUNDOFF_FACTOR * _EPS * (np.abs(fp) + np.abs(fm)) / (2 * hk)
    best = table[-1][-1]
    if levels == 0:
        hk = h / 2
        half = (f(hk) - f(-hk)) / (2 * hk)
        err = np.abs(half - best)
    else:
        err = np.abs(best - table[-1][-2])
    return best, np.maximum(err, roundoff)


class _Jacobians:
    """Derivatives of the lean and steer accelerations of the reduced ODE at the upright state."""

    def __init__(self, bicycle: Bicycle, mode: str, speed: float, step: float, levels: int):
        p = bicycle.parameters
        rate = -speed / p.rR
        self.ode = ReducedODE(bicycle, mode, loads=Loads(), rear_wheel_rate=rate)
        self.y0 = self.ode.y_from_state(bicycle.state(rear_wheel_rate=rate))
        self.out = [self.ode.index[f"{n}_rate"] for n in LINEAR_COORDINATES]
        self.step, self.levels = step, levels

    def _accel(self, y, loads=None):
        if loads is not None:
            self.ode.loads = loads
        try:
            return self.ode(0.0, y)[self.out]
        finally:
            self.ode.loads = Loads()

    def state(self, name: str):
        i = self.ode.index[name]

        def f(h):
            y = self.y0.copy()
            y[i] += h
            return self._accel(y)

        return central_difference(f, self.step, self.levels)

    def load(self, name: str):
        # Accelerations are affine in the loads: any step is exact up to round-off.
        def f(h):
            return self._accel(self.y0, Loads(**{name: h}))

        return central_difference(f, 1.0, 0)

    def matrices(self):
        cols = [self.state(n) for n in LINEAR_COORDINATES]
        Jq = np.column_stack([c[0] for c in cols]); eq = np.column_stack([c[1] for c in cols])
        cols = [self.state(f"{n}_rate") for n in LINEAR_COORDINATES]
        Ju = np.column_stack([c[0] for c in cols]); eu = np.column_stack([c[1] for c in cols])
        cols = [self.load(n) for n in ("lean_torque", "steer_torque")]
        B = np.column_stack([c[0] for c in cols]); eB = np.column_stack([c[1] for c in cols])
        return (Jq, eq), (Ju, eu), (B, eB)


def linearize(bicycle: Bicycle, *, speed: float = 5.0, mode: str = CONSTANT_SPEED, step: float = 0.05,
              levels: int = 4) -> Linearization:
    """Recover ``M, C1, K0, K2`` from the nonlinear model by finite differences.

    Parameters
    ----------
    speed : float
        Forward speed ``v`` of the reference motion (m/s, > 0): rear-wheel rate ``-v / rR``.
    mode : {"constant-speed", "constant-energy"}
        Rear-wheel rate prescribed, or free.
    step : float
        First finite-difference step (rad, rad/s).
    levels : int
        Richardson extrapolation levels (0: plain central differences, error O(step^2)).
    """
    check_mode(mode)
    if not speed > 0:
        raise ValueError(f"speed = {speed!r} m/s: the linearizer needs a positive speed to separate C1 and K2")
    g = bicycle.parameters.g
    if not g > 0:
        raise ValueError(f"g = {g!r}: K0 is the stiffness per unit gravity and needs g > 0")
    moving = _Jacobians(bicycle, mode, speed, step, levels)
    (Jq, eq), (Ju, eu), (B, eB) = moving.matrices()
    still = _Jacobians(bicycle, mode, 0.0, step, levels)
    (Jq0, eq0) = _stack(still, LINEAR_COORDINATES)

    M = np.linalg.inv(B)
    aM = np.abs(M)
    eM = aM @ eB @ aM
    K_v = -M @ Jq
    K_0 = -M @ Jq0
    C_v = -M @ Ju
    eK_v = aM @ eq + eM @ np.abs(Jq)
    eK_0 = aM @ eq0 + eM @ np.abs(Jq0)
    eC_v = aM @ eu + eM @ np.abs(Ju)
    coeffs = LinearCoefficients(M=M, C1=C_v / speed, K0=K_0 / g, K2=(K_v - K_0) / speed**2, g=g)
    errors = {"M": eM, "C1": eC_v / speed, "K0": eK_0 / g, "K2": (eK_v + eK_0) / speed**2}
    n = moving.ode.n_evaluations + still.ode.n_evaluations
    return Linearization(model=bicycle.name, mode=mode, speed=float(speed), step=step, levels=levels,
                         coefficients=coeffs, error_estimate=errors, n_evaluations=n)


def _stack(jac: _Jacobians, names):
    cols = [jac.state(n) for n in names]
    return np.column_stack([c[0] for c in cols]), np.column_stack([c[1] for c in cols])
