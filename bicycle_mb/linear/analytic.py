"""The analytic linearized equations of Meijaard et al. (2007), Appendix A.

``M q'' + v C1 q' + (g K0 + v**2 K2) q = f``, ``q = [lean, steer]``, ``f = [lean torque, steer torque]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.composite import composite_quantities
from ..model.parameters import BicycleParameters

__all__ = ["LinearCoefficients", "benchmark_coefficients", "AppendixNotApplicable"]


@dataclass(frozen=True)
class LinearCoefficients:
    """The four 2x2 coefficient matrices of the linearized lean-steer equations (k x k for a model with
    lateral extra coordinates, which follow lean and steer: :mod:`bicycle_mb.linear.linearize`).

    Attributes
    ----------
    M, C1, K0, K2 : ndarray, shape (2, 2)
        Mass matrix (kg m^2), velocity-damping matrix per unit speed (kg m), gravity stiffness
        per unit g (kg m) and speed stiffness per unit v^2 (kg).  Rows and columns in the order
        lean, steer.
    g : float
        Gravity (m/s^2) the stiffness ``g K0`` is to be formed with.
    """

    M: np.ndarray
    C1: np.ndarray
    K0: np.ndarray
    K2: np.ndarray
    g: float

    def as_dict(self) -> dict[str, list[list[float]]]:
        """``{"M": [[..], [..]], ...}`` with plain floats (for JSON)."""
        return {name: [[float(x) for x in row] for row in getattr(self, name)] for name in ("M", "C1", "K0", "K2")}

    def stiffness(self, speed):
        """``g K0 + v**2 K2``; ``speed`` a float or an array (result shape ``(..., 2, 2)``)."""
        v = np.asarray(speed, dtype=float)[..., None, None]
        return self.g * self.K0 + v**2 * self.K2

    def damping(self, speed):
        """``v C1``; ``speed`` a float or an array (result shape ``(..., 2, 2)``)."""
        v = np.asarray(speed, dtype=float)[..., None, None]
        return v * self.C1

    def state_matrix(self, speed) -> np.ndarray:
        """First-order state matrix for ``[lean, steer, lean_rate, steer_rate]``, shape ``(..., 4, 4)`` (for
        ``k`` coordinates, those and their rates: ``(..., 2k, 2k)``)."""
        speed = np.asarray(speed, dtype=float)
        Minv = np.linalg.inv(self.M)
        k = self.M.shape[0]
        A = np.zeros(speed.shape + (2 * k, 2 * k))
        A[..., :k, k:] = np.eye(k)
        A[..., k:, :k] = -Minv @ self.stiffness(speed)
        A[..., k:, k:] = -Minv @ self.damping(speed)
        return A


class AppendixNotApplicable(ValueError):
    """Appendix A asked of a model it does not describe (one with extra coordinates)."""


def benchmark_coefficients(p: BicycleParameters) -> LinearCoefficients:
    """M, C1, K0, K2 from the Appendix A formulas of Meijaard et al. (2007) (the composite quantities
    and M from :func:`bicycle_mb.model.composite.composite_quantities`), of the Whipple bicycle ``p`` is
    in the paper's sense (welded extra bodies folded into their frames: ``p.whipple``)."""
    if not getattr(p, "is_whipple", True):
        raise AppendixNotApplicable(f"{p.name}: Appendix A describes the Whipple bicycle; this model has extra "
                                    f"coordinates ({', '.join(p.layout.extra)}): linearize it numerically")
    p = getattr(p, "whipple", p)  # (any object with the 26 symbols is accepted, as before)
    q = composite_quantities(p)
    s, k, mT, zT, ST, SA, SF, mu = q.s, q.k, q.mT, q.zT, q.ST, q.SA, q.SF, q.mu
    K0 = np.array([[mT * zT, -SA],
                   [-SA, -SA * s]])
    K2 = np.array([[0.0, (ST - mT * zT) * k / p.w],
                   [0.0, (SA + SF * s) * k / p.w]])
    C1 = np.array([[0.0, mu * ST + SF * k + q.ITxz * k / p.w - mu * mT * zT],
                   [-(mu * ST + SF * k), q.IAlz * k / p.w + mu * (SA + q.ITzz * k / p.w)]])
    return LinearCoefficients(M=q.M, C1=C1, K0=K0, K2=K2, g=p.g)
