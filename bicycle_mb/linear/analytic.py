"""The analytic linearized equations of Meijaard et al. (2007), Appendix A.

``M q'' + v C1 q' + (g K0 + v**2 K2) q = f``, ``q = [lean, steer]``, ``f = [lean torque, steer torque]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model.parameters import BicycleParameters

__all__ = ["LinearCoefficients", "benchmark_coefficients"]


@dataclass(frozen=True)
class LinearCoefficients:
    """The four 2x2 coefficient matrices of the linearized lean-steer equations.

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
        """First-order state matrix for ``[lean, steer, lean_rate, steer_rate]``, shape ``(..., 4, 4)``."""
        speed = np.asarray(speed, dtype=float)
        Minv = np.linalg.inv(self.M)
        A = np.zeros(speed.shape + (4, 4))
        A[..., 0:2, 2:4] = np.eye(2)
        A[..., 2:4, 0:2] = -Minv @ self.stiffness(speed)
        A[..., 2:4, 2:4] = -Minv @ self.damping(speed)
        return A


def benchmark_coefficients(p: BicycleParameters) -> LinearCoefficients:
    """M, C1, K0, K2 from the Appendix A formulas of Meijaard et al. (2007)."""
    s, k = math.sin(p.lam), math.cos(p.lam)
    mT = p.mR + p.mB + p.mH + p.mF
    xT = (p.xB * p.mB + p.xH * p.mH + p.w * p.mF) / mT
    zT = (-p.rR * p.mR + p.zB * p.mB + p.zH * p.mH - p.rF * p.mF) / mT
    IRzz, IFzz = p.IRxx, p.IFxx
    ITxx = p.IRxx + p.IBxx + p.IHxx + p.IFxx + p.mR * p.rR**2 + p.mB * p.zB**2 + p.mH * p.zH**2 + p.mF * p.rF**2
    ITxz = p.IBxz + p.IHxz - p.mB * p.xB * p.zB - p.mH * p.xH * p.zH + p.mF * p.w * p.rF
    ITzz = IRzz + p.IBzz + p.IHzz + IFzz + p.mB * p.xB**2 + p.mH * p.xH**2 + p.mF * p.w**2
    mA = p.mH + p.mF
    # With a massless front assembly its mass centre is immaterial (every use is weighted by mA).
    xA = (p.xH * p.mH + p.w * p.mF) / mA if mA > 0 else 0.0
    zA = (p.zH * p.mH - p.rF * p.mF) / mA if mA > 0 else 0.0
    IAxx = p.IHxx + p.IFxx + p.mH * (p.zH - zA) ** 2 + p.mF * (p.rF + zA) ** 2
    IAxz = p.IHxz - p.mH * (p.xH - xA) * (p.zH - zA) + p.mF * (p.w - xA) * (p.rF + zA)
    IAzz = p.IHzz + IFzz + p.mH * (p.xH - xA) ** 2 + p.mF * (p.w - xA) ** 2
    uA = (xA - p.w - p.c) * k - zA * s
    IAll = mA * uA**2 + IAxx * s**2 + 2 * IAxz * s * k + IAzz * k**2
    IAlx = -mA * uA * zA + IAxx * s + IAxz * k
    IAlz = mA * uA * xA + IAxz * s + IAzz * k
    mu = p.c / p.w * k
    SR = p.IRyy / p.rR
    SF = p.IFyy / p.rF
    ST = SR + SF
    SA = mA * uA + mu * mT * xT

    M = np.array([[ITxx, IAlx + mu * ITxz],
                  [IAlx + mu * ITxz, IAll + 2 * mu * IAlz + mu**2 * ITzz]])
    K0 = np.array([[mT * zT, -SA],
                   [-SA, -SA * s]])
    K2 = np.array([[0.0, (ST - mT * zT) * k / p.w],
                   [0.0, (SA + SF * s) * k / p.w]])
    C1 = np.array([[0.0, mu * ST + SF * k + ITxz * k / p.w - mu * mT * zT],
                   [-(mu * ST + SF * k), IAlz * k / p.w + mu * (SA + ITzz * k / p.w)]])
    return LinearCoefficients(M=M, C1=C1, K0=K0, K2=K2, g=p.g)
