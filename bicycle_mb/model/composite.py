"""Composite quantities of a parameter set (Meijaard et al. 2007, Appendix A): the whole bicycle's and
the front assembly's mass, mass centre and inertia, the steer-axis quantities, and from them the mass
matrix M of the linearized lean-steer equations.

They are properties of the parameter set alone, so they live in the model layer: parameter validation
needs M (it must be positive definite), and :func:`bicycle_mb.linear.analytic.benchmark_coefficients`
builds C1, K0 and K2 from the same quantities.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

__all__ = ["composite_quantities"]


def composite_quantities(p) -> SimpleNamespace:
    """Appendix A's composite quantities of ``p`` (any object with the 26 symbols as attributes).

    Returns a namespace with ``s, k`` (sin and cos of lam), ``mT, xT, zT, ITxx, ITxz, ITzz`` (whole
    bicycle), ``mA, xA, zA, IAxx, IAxz, IAzz, uA, IAll, IAlx, IAlz`` (front assembly), ``mu, SR, SF, ST,
    SA`` and ``M`` (ndarray, shape (2, 2), kg m^2)."""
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
    return SimpleNamespace(s=s, k=k, mT=mT, xT=xT, zT=zT, ITxx=ITxx, ITxz=ITxz, ITzz=ITzz, mA=mA, xA=xA, zA=zA,
                           IAxx=IAxx, IAxz=IAxz, IAzz=IAzz, uA=uA, IAll=IAll, IAlx=IAlx, IAlz=IAlz, mu=mu, SR=SR,
                           SF=SF, ST=ST, SA=SA, M=M)
