"""Small dense linear algebra for the kernels: LU with partial pivoting and its solves, and singular
values by one-sided Jacobi (checked against LAPACK by the tests)."""

from __future__ import annotations

import math

from .jit import kernel


@kernel
def lu(Ad, piv):
    """LU factorization with partial pivoting, in place (``Ad = P L U``).  Returns the ratio of the
    smallest to the largest pivot magnitude (0 if a pivot is exactly zero) and the permutation's sign."""
    n = Ad.shape[0]
    sign = 1.0
    for i in range(n):
        piv[i] = i
    for k in range(n):
        p = k
        best = abs(Ad[k, k])
        for i in range(k + 1, n):
            if abs(Ad[i, k]) > best:
                best = abs(Ad[i, k])
                p = i
        if p != k:
            sign = -sign
            for j in range(n):
                Ad[k, j], Ad[p, j] = Ad[p, j], Ad[k, j]
            piv[k], piv[p] = piv[p], piv[k]
        if Ad[k, k] == 0.0:
            return 0.0, sign
        inv = 1.0 / Ad[k, k]
        for i in range(k + 1, n):
            Ad[i, k] *= inv
            f = Ad[i, k]
            if f != 0.0:
                for j in range(k + 1, n):
                    Ad[i, j] -= f * Ad[k, j]
    lo, hi = abs(Ad[0, 0]), abs(Ad[0, 0])
    for k in range(1, n):
        a = abs(Ad[k, k])
        lo, hi = min(lo, a), max(hi, a)
    return lo / hi, sign


@kernel
def lu_solve(LU, piv, b, x):
    """Solve ``Ad x = b`` from :func:`lu`'s factors (``x`` may not alias ``b``)."""
    n = LU.shape[0]
    for i in range(n):
        x[i] = b[piv[i]]
    for i in range(n):
        s = x[i]
        for j in range(i):
            s -= LU[i, j] * x[j]
        x[i] = s
    for i in range(n - 1, -1, -1):
        s = x[i]
        for j in range(i + 1, n):
            s -= LU[i, j] * x[j]
        x[i] = s / LU[i, i]


@kernel(inline=True)  # (one caller)
def lu_solve_transposed(LU, piv, b, x, work):
    """Solve ``Ad^T x = b`` from :func:`lu`'s factors: ``U^T L^T (P^T x) = b``."""
    n = LU.shape[0]
    for i in range(n):
        s = b[i]
        for j in range(i):
            s -= LU[j, i] * work[j]
        work[i] = s / LU[i, i]
    for i in range(n - 1, -1, -1):
        s = work[i]
        for j in range(i + 1, n):
            s -= LU[j, i] * work[j]
        work[i] = s
    for i in range(n):
        x[piv[i]] = work[i]

@kernel(inline=True)  # (one caller)
def singular_values(B, sv):
    """Singular values of the square ``B`` (overwritten) into ``sv``, by one-sided Jacobi rotations
    (Hestenes): orthogonalize the columns pairwise until every pair's cosine is below round-off; the
    singular values are then the column norms, each to high relative accuracy."""
    m = B.shape[1]
    for _ in range(60):
        worst = 0.0
        for i in range(m - 1):
            for j in range(i + 1, m):
                alpha = beta = gamma = 0.0
                for k in range(B.shape[0]):
                    alpha += B[k, i] * B[k, i]
                    beta += B[k, j] * B[k, j]
                    gamma += B[k, i] * B[k, j]
                if gamma == 0.0 or alpha == 0.0 or beta == 0.0:
                    continue
                worst = max(worst, abs(gamma) / math.sqrt(alpha * beta))
                zeta = (beta - alpha) / (2.0 * gamma)
                tan = (1.0 if zeta >= 0.0 else -1.0) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
                cos = 1.0 / math.sqrt(1.0 + tan * tan)
                sin = cos * tan
                for k in range(B.shape[0]):
                    bi, bj = B[k, i], B[k, j]
                    B[k, i] = cos * bi - sin * bj
                    B[k, j] = sin * bi + cos * bj
        if worst <= 1e-15:
            break
    for i in range(m):
        acc = 0.0
        for k in range(B.shape[0]):
            acc += B[k, i] * B[k, i]
        sv[i] = math.sqrt(acc)
