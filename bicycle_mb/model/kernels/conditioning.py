"""Singularity check of the rolling constraints: sign of ``det A_d`` and its reciprocal condition number."""

from __future__ import annotations

import math

from .jit import kernel
from .linalg import lu, singular_values
from .rates import constraint_rows


@kernel
def singularity(J, geo, rear_mask, front_mask, dep, A, Ad, piv, work):
    """Sign of ``det A_d`` (from its LU factorization) and its reciprocal condition number in the
    2-norm (smallest over largest singular value) at the configuration of ``J`` and ``geo``."""
    constraint_rows(J, geo, rear_mask, front_mask, A)
    return singularity_of_rows(A, dep, Ad, piv, work)


@kernel
def singularity_near(y, iq, i_x, i_y, q, tol, A, dep, Ad, piv, work):
    """:func:`singularity_of_rows` of the rows ``A`` an evaluation computed at the configuration
    ``q``, if the coordinates of the state vector ``y`` (other than x and y, which the evaluations
    move to the origin) are within ``tol`` of it; else (nan, nan)."""
    for i in range(iq.shape[0]):
        j = iq[i]
        if j != i_x and j != i_y and not abs(y[i] - q[j]) <= tol:
            return math.nan, math.nan
    return singularity_of_rows(A, dep, Ad, piv, work)


@kernel
def singularity_of_rows(A, dep, Ad, piv, work):
    """:func:`singularity` from constraint rows ``A`` already computed."""
    m = dep.shape[0]
    for i in range(m):
        for j in range(m):
            Ad[i, j] = A[i, dep[j]]
    B = Ad.copy()
    ratio, sign = lu(Ad, piv)
    if ratio == 0.0:
        return 0.0, 0.0
    for k in range(m):
        if Ad[k, k] < 0.0:
            sign = -sign
    sv = work[:m]
    singular_values(B, sv)
    return sign, sv.min() / sv.max()
