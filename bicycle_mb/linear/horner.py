"""Horner's rule on Python floats for the characteristic polynomial's root finding.

:func:`bicycle_mb.linear.eigen.characteristic_speeds` evaluates polynomials in v (and in s and v) a few
hundred times per bicycle, one value at a time, inside :func:`scipy.optimize.brentq` and a Newton
iteration.  These functions do it on Python floats, in exactly the order of operations of
:func:`numpy.polynomial.polynomial.polyval` and ``polyval2d`` (so the values, and hence the roots found,
are those of numpy bit for bit), without numpy's per-call overhead.
"""

from __future__ import annotations

import numpy as np
from numpy.polynomial import polynomial as npoly

__all__ = ["derivative_polynomials", "p_and_derivatives", "polyval", "polyval2d"]


def polyval(c, v: float) -> float:
    """``sum_j c[j] v**j`` by Horner's rule on Python floats, in the order of ``numpy.polynomial.polyval``
    (so bit for bit its value); ``c`` a sequence of floats."""
    out = c[-1] + v * 0.0
    for coefficient in c[-2::-1]:
        out = coefficient + out * v
    return out


def derivative_polynomials(P: np.ndarray) -> tuple[list, ...]:
    """``P`` and the coefficients of ``dp/ds, d2p/ds2, dp/dv, d2p/(ds dv)`` (see :func:`p_and_derivatives`),
    as nested lists of floats (rows: powers of s)."""
    Ps = npoly.polyder(P, axis=0)
    polynomials = (P, Ps, npoly.polyder(Ps, axis=0), npoly.polyder(P, axis=1), npoly.polyder(Ps, axis=1))
    return tuple(c.tolist() for c in polynomials)


def polyval2d(rows: list, s: float, v: float) -> float:
    """``sum_ij rows[i][j] s**i v**j``: Horner's rule in s for every power of v, then in v, the order of
    ``numpy.polynomial.polynomial.polyval2d`` (so bit for bit its value)."""
    inner = [x + s * 0.0 for x in rows[-1]]
    for row in rows[-2::-1]:
        inner = [x + y * s for x, y in zip(row, inner)]
    return polyval(inner, v)


def p_and_derivatives(polynomials, s: float, v: float) -> tuple[float, float, float, float, float]:
    """``p, dp/ds, d2p/ds2, dp/dv, d2p/(ds dv)`` at real ``(s, v)``, from :func:`derivative_polynomials`."""
    return tuple(polyval2d(c, s, v) for c in polynomials)
