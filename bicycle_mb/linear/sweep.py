"""The characteristic-speed sweep with the eigenvalues computed only where the sweep can see a change.

:func:`bicycle_mb.linear.eigen.characteristic_speeds` brackets its events on a sweep of ``n`` speeds (1001
by default): it reads, at each sweep speed, only whether each followed branch is real and the sign of its
real part, and its mode name; the events are then solved from the characteristic polynomial.  So between
two sweep speeds at which nothing of that kind changes, the eigenvalues in between are not needed.

The sweep is cut into *stretches* of :data:`COARSE_STEP` intervals.  A stretch in which something may
change is cut into :data:`REFINEMENT` shorter ones, and so on down to single intervals, where:

* one of the polynomials whose zeros are the changes, evaluated (cheaply, by Horner) at every sweep speed
  of the stretch, changes sign or comes within :data:`NEAR_ZERO` of zero (relative to a bound on its
  round-off): the quartic's coefficients ``a0 .. a3`` (``a0 = p(0, v)`` vanishes where a real eigenvalue
  crosses zero; with ``a4 = det M`` the Routh-Hurwitz conditions ``a0 .. a3 > 0``, ``H > 0`` decide
  stability), the Hurwitz determinant ``H = a3 a2 a1 - a4 a1**2 - a0 a3**2`` (``a4**3`` times the product
  of the pairwise sums of the eigenvalues, Orlando's formula: it changes sign where a complex pair crosses
  the imaginary axis) and the discriminant ``D`` of the quartic in s (zero at a double root, where two real
  eigenvalues become a complex pair or the reverse).

The eigenvalues (LAPACK, followed by :func:`bicycle_mb.linear.branches.follow_branches` as for the dense
sweep) are then computed at the ends of all stretches; a stretch whose two ends differ in what is read of
them (realness, the sign of a real or imaginary part, a mode name) is computed at every sweep speed too.

A stretch left whole is *quiet*: at each of its sweep speeds the polynomials keep their signs, so no
eigenvalue crosses the imaginary axis and no double root occurs there, and its ends agree; its sweep
speeds are given the eigenvalues of its first end (all that is read of them is the same).  A change the
dense sweep sees and this one does not needs, within one stretch, two such events between two
neighbouring sweep speeds, undone by two more before the stretch ends (the dense sweep resolves neither
pair).  Every sweep interval across which anything changes is computed at both ends exactly as in the
dense sweep, so the brackets, and hence the characteristic speeds, are the dense sweep's bit for bit (the
branches at a speed do not depend on the other speeds followed, :mod:`bicycle_mb.linear.branches`;
tests/test_sweep.py compares the two on the shipped and on seeded random bicycles).
"""

from __future__ import annotations

import numpy as np

from .branches import Branches

__all__ = ["COARSE_STEP", "NEAR_ZERO", "REFINEMENT", "discriminant", "settled_intervals", "sparse_sweep"]

#: Sweep intervals per stretch at the coarsest level: 1001 speeds give 25 stretches of 0.4 m/s over
#: 0-10 m/s.
COARSE_STEP = 40

#: A stretch that fails the polynomial test is cut into this many (then those, down to single intervals).
REFINEMENT = 4

#: A polynomial value within this fraction of the sum of its terms' magnitudes counts as zero.  The
#: values are computed to a few ulps of that sum (products and sums of doubles), and the coefficients of
#: ``P`` carry the round-off of the Appendix A entries (a few ulps, amplified by cancellation in the 2x2
#: determinant): 1e-9 leaves six orders of magnitude to both, and only costs a dense stretch when it is
#: crossed needlessly.
NEAR_ZERO = 1e-9


def discriminant(a0, a1, a2, a3, a4):
    """Discriminant of ``a4 s**4 + a3 s**3 + a2 s**2 + a1 s + a0`` and a bound on its round-off.

    ``D = a4**6 prod_{i<j} (s_i - s_j)**2``: negative with exactly two real roots, positive with four or
    none, zero at a multiple root.  Computed as ``27 D = 4 D0**3 - D1**2`` from the invariants
    ``D0 = a2**2 - 3 a3 a1 + 12 a4 a0`` and ``D1 = 2 a2**3 - 9 a3 a2 a1 + 27 a3**2 a0 + 27 a4 a1**2 -
    72 a4 a2 a0``; the scale returned is the first-order sensitivity of ``D`` to the sums of magnitudes of
    the terms of ``D0`` and ``D1`` plus the magnitude of its own two terms, so a value below a few ulps
    of it may have either sign.  Arrays of any (common) shape.
    """
    t0 = (a2 * a2, 3.0 * a3 * a1, 12.0 * a4 * a0)
    t1 = (2.0 * a2 * t0[0], 9.0 * a3 * a2 * a1, 27.0 * a3 * a3 * a0, 27.0 * a4 * a1 * a1, 72.0 * a4 * a2 * a0)
    d0 = t0[0] - t0[1] + t0[2]
    d1 = t1[0] - t1[1] + t1[2] + t1[3] - t1[4]
    s0 = np.abs(t0[0]) + np.abs(t0[1]) + np.abs(t0[2])
    s1 = sum(np.abs(t) for t in t1)
    cube = 4.0 * d0 * d0 * d0
    return (cube - d1 * d1) / 27.0, (12.0 * d0 * d0 * s0 + 2.0 * np.abs(d1) * s1 + np.abs(cube) + d1 * d1) / 27.0


def _signs(values: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """Sign of each value, 0 where it is within :data:`NEAR_ZERO` of zero relative to ``scale``."""
    return np.where(np.abs(values) > NEAR_ZERO * scale, np.sign(values), 0.0)


def settled_intervals(P: np.ndarray, speeds: np.ndarray) -> np.ndarray:
    """Whether, across each sweep interval, the polynomials of the test keep their signs clear of zero.

    Parameters
    ----------
    P : ndarray, shape (5, 5)
        The characteristic polynomial (:func:`bicycle_mb.linear.eigen.characteristic_polynomial`).
    speeds : ndarray, shape (n,)
        The sweep (m/s), increasing.

    Returns
    -------
    ndarray of bool, shape (n - 1,)
        Interval i is ``[speeds[i], speeds[i + 1]]``.
    """
    powers = np.cumprod(np.vstack([np.ones_like(speeds)] + [speeds] * (P.shape[1] - 1)), axis=0)  # v**j
    a = P @ powers  # a[i] = sum_j P[i, j] v**j, shape (5, n)
    scale = np.abs(P) @ np.abs(powers)
    terms = (a[3] * a[2] * a[1], a[4] * a[1] * a[1], a[0] * a[3] * a[3])
    hurwitz, hurwitz_scale = terms[0] - terms[1] - terms[2], sum(np.abs(t) for t in terms)
    disc, disc_scale = discriminant(*a)
    signs = np.array([_signs(a[i], scale[i]) for i in range(4)]
                     + [_signs(hurwitz, hurwitz_scale), _signs(disc, disc_scale)])
    point_ok = np.all(signs != 0.0, axis=0)
    return np.all(signs[:, 1:] == signs[:, :-1], axis=0) & point_ok[1:] & point_ok[:-1]


_NAMES = ("weave", "capsize", "castering")


def _pattern(eigs: np.ndarray, modes: np.ndarray) -> np.ndarray:
    """What the sweep reads of followed eigenvalues (k, 4): realness, signs, names; shape (k, 24)."""
    return np.concatenate([eigs.imag == 0.0, eigs.real < 0.0, eigs.imag > 0.0]
                          + [modes == name for name in _NAMES], axis=1)


def _within(ends: np.ndarray, gaps: np.ndarray, step: int) -> list[np.ndarray]:
    """Every ``step``-th sweep index strictly inside the gaps ``ends[k], ends[k + 1]`` for k in gaps."""
    return [np.arange(ends[k] + step, ends[k + 1], step) for k in gaps]


def sparse_sweep(follow, P: np.ndarray, speeds: np.ndarray, extra: np.ndarray, step: int = COARSE_STEP):
    """The followed eigenvalues at a sweep, computed at the stretches that need them (module docstring).

    Parameters
    ----------
    follow : callable
        ``follow(v)`` for speeds v (m/s), shape (m,), returns the
        :class:`~bicycle_mb.linear.branches.Branches` at them.
    P : ndarray, shape (5, 5)
        The characteristic polynomial.
    speeds : ndarray, shape (n,)
        The sweep (m/s), increasing.
    extra : ndarray, shape (k,)
        Further speeds (m/s) followed with the sweep (the capsize candidates).
    step : int
        Sweep intervals per stretch at the coarsest level; 1 computes every sweep speed (the dense sweep).

    Returns
    -------
    eigs : ndarray, shape (n, 4), complex
        Followed eigenvalues (1/s) at the sweep; in a quiet stretch, those of its first end.
    modes : ndarray, shape (n, 4), object
        Their names (as :class:`~bicycle_mb.linear.branches.Branches`), alike.
    at_extra : Branches
        The branches at ``extra`` (with their names and naming speed).
    """
    n = speeds.size
    extra = np.asarray(extra, dtype=float)
    step = max(1, int(step))
    ends = np.unique(np.append(np.arange(0, n, step), n - 1))
    if step > 1:
        # Stretches that fail the polynomial test are cut into quarters, those into quarters, ... to 1.
        unsettled = np.concatenate([[0], np.cumsum(~settled_intervals(P, speeds))])
        while step > 1:
            step = max(1, step // REFINEMENT)
            failing = np.flatnonzero((unsettled[ends[1:]] > unsettled[ends[:-1]]) & (np.diff(ends) > 1))
            ends = np.unique(np.concatenate([ends, *_within(ends, failing, step)]))
    while True:
        followed = follow(np.concatenate([speeds[ends], extra]))
        eigs, modes = followed.eigenvalues[:ends.size], followed.modes[:ends.size]
        pattern = _pattern(eigs, modes)
        differs = np.flatnonzero(np.any(pattern[1:] != pattern[:-1], axis=1) & (np.diff(ends) > 1))
        if not differs.size:
            break
        ends = np.unique(np.concatenate([ends, *_within(ends, differs, 1)]))
    # Each sweep speed takes the row of the last computed speed at or before it.
    row = np.full(n, -1)
    row[ends] = np.arange(ends.size)
    row = np.maximum.accumulate(row)
    m = ends.size
    at_extra = Branches(speeds=extra, eigenvalues=followed.eigenvalues[m:], names=followed.names,
                        modes=followed.modes[m:], naming_speed=followed.naming_speed)
    return eigs[row], modes[row], at_extra
