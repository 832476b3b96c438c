"""Rates stage: the contact constraint rows and the dependent rates from the independent speeds."""

from __future__ import annotations

from .geometry import GEO_BLOCK, GEO_POINT
from .jit import kernel
from .linalg import lu, lu_solve


@kernel(inline=True)  # (one caller)
def constraint_rows(J, geo, rear_mask, front_mask, A):
    """``A`` (5, 8), rows rear x, rear y, front x, y, z: the material contact-point velocity
    ``v_O + omega x P`` per unit rate, ``[I, -skew(P)] J``, on each wheel's supporting joints."""
    n = J.shape[1]
    for w in range(2):
        k = w * GEO_BLOCK
        Px, Py, Pz = geo[k + GEO_POINT], geo[k + GEO_POINT + 1], geo[k + GEO_POINT + 2]
        row = 0 if w == 0 else 2
        mask = rear_mask if w == 0 else front_mask
        for j in range(n):
            if mask[j] == 0.0:
                A[row, j] = A[row + 1, j] = 0.0
                if w == 1:
                    A[4, j] = 0.0
                continue
            wx, wy, wz = J[3, j], J[4, j], J[5, j]
            A[row, j] = J[0, j] + Pz * wy - Py * wz
            A[row + 1, j] = J[1, j] + Px * wz - Pz * wx
            if w == 1:
                A[4, j] = J[2, j] + Py * wx - Px * wy

@kernel
def dependent_rates(J, geo, rear_mask, front_mask, dep, ind, u, A, LU, piv, X, qdot, work):
    """Constraint rows ``A``, the LU factors of their dependent block ``A_d`` (columns ``dep``),
    ``X = A_d^-1 A_i`` (columns ``ind``) and the rates ``q'``: independent entries ``u``, dependent
    ``-X u``.  Returns (pivot ratio of ``A_d``, sign of ``det A_d``); a zero pivot ratio means
    ``A_d`` is singular and ``X``, ``q'`` are not set."""
    constraint_rows(J, geo, rear_mask, front_mask, A)
    m, ni = dep.shape[0], ind.shape[0]
    for i in range(m):
        for j in range(m):
            LU[i, j] = A[i, dep[j]]
    ratio, sign = lu(LU, piv)
    if ratio == 0.0:
        return 0.0, 0.0
    det_sign = sign
    for k in range(m):
        if LU[k, k] < 0.0:
            det_sign = -det_sign
    col = work[:m]
    x = work[m:2 * m]
    for c in range(ni):
        for i in range(m):
            col[i] = A[i, ind[c]]
        lu_solve(LU, piv, col, x)
        for i in range(m):
            X[i, c] = x[i]
    for c in range(ni):
        qdot[ind[c]] = u[c]
    for i in range(m):
        s = 0.0
        for c in range(ni):
            s += X[i, c] * u[c]
        qdot[dep[i]] = -s
    return ratio, det_sign
