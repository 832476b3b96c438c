"""Singularity check of the rolling constraints: sign of ``det A_d`` and its reciprocal condition number."""

from __future__ import annotations

import math

from .jit import kernel
from .linalg import lu, singular_values


@kernel(inline=True)  # (one caller)
def singularity_of_rows(A, dep, Ad, piv, work):
    """Sign of ``det A_d`` (from its LU factorization) and its reciprocal condition number in the
    2-norm (smallest over largest singular value), from constraint rows ``A`` already computed
    (``A_d`` their columns ``dep``, into ``Ad``)."""
    m = dep.shape[0]
    sv = work[:m]
    B = work[m:m + m * m].reshape(m, m)  # (a copy of A_d for the singular values)
    for i in range(m):
        for j in range(m):
            Ad[i, j] = B[i, j] = A[i, dep[j]]
    ratio, sign = lu(Ad, piv)
    if ratio == 0.0:
        return 0.0, 0.0
    for k in range(m):
        if Ad[k, k] < 0.0:
            sign = -sign
    singular_values(B, sv)
    # Smallest over largest by a loop, NaN if any is NaN as with sv.min() / sv.max() (which numba
    # compiles as more functions: 0.5 s of the first run).
    lo = hi = sv[0]
    for k in range(m):
        if math.isnan(sv[k]):
            return sign, math.nan
        lo, hi = min(lo, sv[k]), max(hi, sv[k])
    return sign, lo / hi
