"""The characteristic-speed sweep of many bicycles at once, with LAPACK's eigenvalues wherever they decide.

:func:`bicycle_mb.linear.eigen.characteristic_speeds` brackets every event (weave and capsize speeds,
double root, ends of the self-stable range) on a sweep of ``n`` speeds and then solves it from the
characteristic polynomial.  The sweep is ``n`` LAPACK eigenvalue problems (about 3 us each here), which
dominates a study of thousands of bicycles.  :func:`batched_sweep` gets the same sweep for a batch of
bicycles from the closed-form roots of their characteristic quartics, vectorized over bicycles and
speeds, and calls LAPACK only where the outcome depends on the eigenvalues' values:

* the roots of ``p(s, v) = a4 s^4 + ... + a0`` (the eigenvalues, 1/s) by Ferrari's method: the largest
  root of the resolvent cubic splits the depressed quartic into two real quadratics, so a root is exactly
  real or one of a conjugate pair, as LAPACK returns them;
* a speed is *uncertain* when the closed form may disagree with LAPACK on what the sweep reads there: a
  near-double root (a quadratic's discriminant, or two real roots, within ``1e-6`` of the roots' scale),
  the weave's real part or the largest real part within ``1e-6`` of zero, quadratics whose product
  misses the quartic by more than ``1e-10`` relative, or anything not finite;
* at the uncertain speeds, and at both ends of every sweep interval where the weave turns complex, the
  weave's real part changes sign or the stability changes (the speeds whose eigenvalues
  ``characteristic_speeds`` reads by value), the eigenvalues are LAPACK's: the same state matrices and
  :func:`numpy.linalg.eigvals` as the unbatched sweep, so the same numbers.  Substituting may move a flip;
  the substitution repeats until none moves.

Elsewhere only the sign pattern is read, and there the closed form agrees with LAPACK: away from double
roots both are within about ``1e-12`` of the roots' scale of the true eigenvalues, far inside the ``1e-6``
margins.  So the characteristic speeds found from this sweep are those of the unbatched one, bit for bit
(the tests check it on seeded random bicycles; the study's cases are checked against ``bicycle-mb eig``).

The closed form runs in a numba kernel (about 0.1 us per speed, against 3 us for LAPACK's ``geev``),
compiled once and cached on disk like the model's kernels.
"""

from __future__ import annotations

import math

import numpy as np

from .analytic import LinearCoefficients
from .eigen import characteristic_polynomial, label_eigenvalues

__all__ = ["UNCERTAIN_MARGIN", "batched_sweep", "lapack_sweep", "quartic_roots"]

#: Relative margin (of the roots' scale) inside which a sweep speed is recomputed by LAPACK.
UNCERTAIN_MARGIN = 1e-6
#: Largest relative misfit of the closed form's factorization accepted without LAPACK.
_MISFIT_LIMIT = 1e-10


def lapack_sweep(coeffs: LinearCoefficients, speeds: np.ndarray) -> np.ndarray:
    """Labelled eigenvalues, shape (n, 4), from LAPACK on the state matrices: the unbatched sweep."""
    return label_eigenvalues(np.linalg.eigvals(coeffs.state_matrix(np.asarray(speeds, dtype=float))))


def _compile(function):
    """numba's ``njit``, cached on disk where a cache folder is writable (compiled per process if not)."""
    from numba import njit

    try:
        return njit(cache=True)(function)
    except RuntimeError:  # numba: "cannot cache function ...: no locator available"
        return njit(cache=False)(function)


def _cbrt(x):
    return math.copysign(abs(x) ** (1.0 / 3.0), x)


def _largest_cubic_root(A, B, C):
    """Largest real root of ``U^3 + A U^2 + B U + C``: the closed form, then two Newton steps."""
    P = B - A * A / 3.0
    Q = 2.0 * A * A * A / 27.0 - A * B / 3.0 + C
    third = P / 3.0
    disc = 0.25 * Q * Q + third * third * third
    if disc > 0.0:
        h = math.sqrt(disc)
        t = _cbrt(-0.5 * Q + h) + _cbrt(-0.5 * Q - h)
    else:  # three real roots: the trigonometric form, largest branch
        m = math.sqrt(max(-third, 0.0))
        arg = min(max(-0.5 * Q / (m * m * m), -1.0), 1.0) if m > 0.0 else 0.0
        t = 2.0 * m * math.cos(math.acos(arg) / 3.0)
    U = t - A / 3.0
    for _ in range(2):
        f = ((U + A) * U + B) * U + C
        df = (3.0 * U + 2.0 * A) * U + B
        if df != 0.0 and math.isfinite(f / df):
            U -= f / df
    return U


def _quartic_kernel(a, roots, uncertain, margin, misfit_limit):
    """Rows of ``a`` (m, 5) -> ``roots`` (m, 4) and ``uncertain`` (m,), in place (see quartic_roots)."""
    for i in range(a.shape[0]):
        b, c, d, e = a[i, 3] / a[i, 4], a[i, 2] / a[i, 4], a[i, 1] / a[i, 4], a[i, 0] / a[i, 4]
        b2 = b * b
        # The depressed quartic y^4 + p y^2 + q y + r, s = y - b/4.
        p = c - 3.0 * b2 / 8.0
        q = d - b * c / 2.0 + b2 * b / 8.0
        r = e - b * d / 4.0 + b2 * c / 16.0 - 3.0 * b2 * b2 / 256.0
        U = max(_largest_cubic_root(2.0 * p, p * p - 4.0 * r, -q * q), 0.0)
        u = math.sqrt(U)
        # = (y^2 + u y + alpha)(y^2 - u y + beta): alpha + beta = p + U, u (beta - alpha) = q, alpha beta = r.
        if U <= 1e-8 * (1.0 + abs(p)):
            difference = math.copysign(math.sqrt(max((p + U) * (p + U) - 4.0 * r, 0.0)), q)
        else:
            difference = q / u
        alpha, beta = 0.5 * (p + U - difference), 0.5 * (p + U + difference)
        size = 1.0 + abs(p) + abs(q) + abs(r) + U + abs(alpha) + abs(beta)
        misfit = (abs(alpha + beta - U - p) + abs(u * (beta - alpha) - q) + abs(alpha * beta - r)) / size
        near_double = False
        for k in range(2):
            Bq, Cq = (u, alpha) if k == 0 else (-u, beta)
            D = Bq * Bq - 4.0 * Cq
            near_double = near_double or abs(D) <= margin * max(Bq * Bq + 4.0 * abs(Cq), 1e-300)
            h = math.sqrt(abs(D))
            if D >= 0.0:  # two real roots, in the cancellation-free form
                qq = -0.5 * (Bq + math.copysign(h, Bq))
                roots[i, 2 * k] = qq - b / 4.0
                roots[i, 2 * k + 1] = (Cq / qq if qq != 0.0 else 0.0) - b / 4.0
            else:  # a conjugate pair, positive imaginary part first
                roots[i, 2 * k] = complex(-0.5 * Bq - b / 4.0, 0.5 * h)
                roots[i, 2 * k + 1] = complex(-0.5 * Bq - b / 4.0, -0.5 * h)
        scale, finite, close = 1.0, True, False
        for k in range(4):
            finite = finite and math.isfinite(roots[i, k].real) and math.isfinite(roots[i, k].imag)
            scale = max(scale, 1.0 + abs(roots[i, k]))
        for k in range(4):  # two real roots close together (from different quadratics)
            for j in range(k + 1, 4):
                if roots[i, k].imag == 0.0 and roots[i, j].imag == 0.0:
                    close = close or abs(roots[i, k].real - roots[i, j].real) <= margin * scale
        # Label as label_eigenvalues does (complex first, then decreasing real, then decreasing imaginary
        # part), by insertion sort, then check the signs the sweep is read for.
        for k in range(1, 4):
            z = roots[i, k]
            j = k - 1
            while j >= 0 and _before(z, roots[i, j]):
                roots[i, j + 1] = roots[i, j]
                j -= 1
            roots[i, j + 1] = z
        largest = max(roots[i, 0].real, roots[i, 1].real, roots[i, 2].real, roots[i, 3].real)
        near_zero = abs(roots[i, 0].real) <= margin * scale or abs(largest) <= margin * scale
        uncertain[i] = near_double or close or near_zero or not misfit <= misfit_limit or not finite


def _before(z, w):
    """Whether ``z`` comes before ``w`` in label_eigenvalues' order."""
    if (z.imag == 0.0) != (w.imag == 0.0):
        return z.imag != 0.0
    if z.real != w.real:
        return z.real > w.real
    return z.imag > w.imag


_cbrt = _compile(_cbrt)
_before = _compile(_before)
_largest_cubic_root = _compile(_largest_cubic_root)
_quartic_kernel = _compile(_quartic_kernel)


def quartic_roots(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Roots of ``a[..., 4] s^4 + ... + a[..., 0]`` and where they are uncertain.

    Parameters
    ----------
    a : ndarray, shape (..., 5)
        Coefficients in increasing powers, ``a[..., 4] != 0``.

    Returns
    -------
    roots : ndarray, shape (..., 4), complex
        Each exactly real or one of a conjugate pair, in the order of
        :func:`~bicycle_mb.linear.eigen.label_eigenvalues`.
    uncertain : ndarray, shape (...), bool
        Near-double roots, the first root's or the largest real part near zero, a factorization that
        misses the quartic by more than ``1e-10`` relative, or non-finite values (see the module
        docstring); the caller recomputes these.
    """
    a = np.ascontiguousarray(a, dtype=float)
    flat = a.reshape(-1, 5)
    roots = np.empty((flat.shape[0], 4), dtype=complex)
    uncertain = np.empty(flat.shape[0], dtype=bool)
    _quartic_kernel(flat, roots, uncertain, UNCERTAIN_MARGIN, _MISFIT_LIMIT)
    return roots.reshape(a.shape[:-1] + (4,)), uncertain.reshape(a.shape[:-1])


def _flips(eigs: np.ndarray) -> np.ndarray:
    """Sweep indices at either end of an interval where what the sweep is read for changes."""
    weave = eigs[:, 0]
    changed = np.zeros(len(eigs) - 1, dtype=bool)
    for pattern in (weave.imag != 0.0, weave.real < 0.0, np.all(eigs.real < 0.0, axis=1)):
        changed |= pattern[:-1] != pattern[1:]
    at = np.flatnonzero(changed)
    return np.union1d(at, at + 1)


def batched_sweep(coeffs: list[LinearCoefficients], speeds: np.ndarray) -> np.ndarray:
    """The labelled sweep eigenvalues of many bicycles, as :func:`lapack_sweep` gives them where they count.

    Parameters
    ----------
    coeffs : list of LinearCoefficients, length k
        The bicycles (their mass matrices invertible).
    speeds : ndarray, shape (n,)
        The sweep's speeds (m/s).

    Returns
    -------
    ndarray, shape (k, n, 4), complex
        Per bicycle, the sweep to pass to :func:`bicycle_mb.linear.eigen.characteristic_speeds`
        (``sweep=``); see the module docstring for which entries are LAPACK's.
    """
    speeds = np.asarray(speeds, dtype=float)
    if not coeffs:
        return np.zeros((0, len(speeds), 4), dtype=complex)
    P = np.stack([characteristic_polynomial(c) for c in coeffs])  # (k, 5, 5): P[k, i, j] s^i v^j
    v2 = speeds * speeds
    powers = np.stack([np.ones_like(speeds), speeds, v2, v2 * speeds, v2 * v2], axis=-1)  # (n, 5)
    a = np.matmul(powers, np.swapaxes(P, 1, 2))  # (k, n, 5): the quartic's coefficients at each speed
    eigs, uncertain = quartic_roots(a)
    exact = np.zeros(eigs.shape[:2], dtype=bool)
    todo = [np.union1d(np.flatnonzero(uncertain[k]), _flips(eigs[k])) for k in range(len(coeffs))]
    while any(t.size for t in todo):
        # One LAPACK call for the whole batch: the same state matrices as the unbatched sweep's.
        matrices = np.concatenate([c.state_matrix(speeds[t]) for c, t in zip(coeffs, todo)])
        values = label_eigenvalues(np.linalg.eigvals(matrices))
        start = 0
        for k, t in enumerate(todo):
            eigs[k, t] = values[start:start + t.size]
            exact[k, t] = True
            start += t.size
        todo = [np.setdiff1d(_flips(eigs[k]), np.flatnonzero(exact[k])) for k in range(len(coeffs))]
    return eigs
