"""Central differences with Richardson extrapolation and an error bound that includes round-off.

The derivative at 0 of ``f: float -> ndarray`` is extrapolated from the central differences
``D_k = (f(h_k) - f(-h_k)) / (2 h_k)``, ``h_k = h / 2**k``, ``k = 0..L``, which for a smooth ``f``
behave as ``D_k = f'(0) + a_2 h_k^2 + a_4 h_k^4 + ...``.  The Richardson table
``T[k][j] = T[k][j-1] + (T[k][j-1] - T[k-1][j-1]) / (4**j - 1)`` removes the ``h^2j`` terms level by
level; the result is ``T[L][L]``, a fixed linear combination ``sum_k w_k D_k`` of the differences
(:func:`richardson_weights`).

Error bound (per component), derived
-----------------------------------
The computed ``f`` is the exact one plus noise: ``f~(x) = f(x) + n(x)``.  Then

    T[L][L] - f'(0) = t_L + sum_k w_k (n(h_k) - n(-h_k)) / (2 h_k)

with ``t_L`` the truncation error of ``T[L][L]``.

*Truncation.*  In the asymptotic regime the error of ``T[L][L-1]`` is ``c h_L^2L`` and that of
``T[L][L]`` is smaller by a factor of order ``(h_L / R)^2`` (``R`` the distance to the nearest
singularity of ``f``, about a radian here), so ``|t_L| <= |T[L][L] - T[L][L-1]|``, the last correction
(the classical Richardson estimate, which is the error of the *previous* level and so a bound on
this one).  The correction is itself computed from noisy differences; its noise, with the weights
``w'_k`` of ``T[L][L] - T[L][L-1]``, is bounded below like the value's.  For ``L = 0`` there is no
previous level: the half step gives ``D(h) - f' ~ (4/3) (D(h) - D(h/2))`` (asymptotically exact, so
doubled for a margin).

*Round-off.*  ``n`` is measured, not assumed: at each ``h_k`` the function is evaluated on a stencil
``h_k + j delta``, ``j = 0..m`` (``m = 8``, as in Moré & Wild 2011, "Estimating computational noise"),
with ``delta = h_k 2**-20``, so small that the smooth part of ``f`` is linear to far below round-off
over the stencil (its third differences are ``delta^3 f''' ~ 1e-18 h_k^3 |f'''|``), yet wide enough
that every intermediate rounding differs.  Third differences then hold only noise, and for
independent noise of standard deviation ``sigma`` the mean of their squares is ``20 sigma^2``
(``gamma_3 = (3!)^2 / 6! = 1/20``).  Six samples a level scatter too much to bound with, so the
levels are pooled: ``sigma_k = c h_k^p`` is fitted per component (``p`` from the slope of
``log sigma_k`` on ``log h_k``, ``c^2`` the mean of ``sigma_k^2 / h_k^2p``; the model's noise is close to
``p = 1``, white noise is ``p = 0``), and each level takes the larger of its own and the fitted value,
and at least half an ulp of ``f(h_k)``.  With ``|n| <= kappa sigma`` at each evaluation (the noise of
``f(-h_k)`` taken as that of ``f(h_k)``, which is measured: for the mirror-symmetric bicycle the
computed ``f(-h)`` is ``-f(h)`` to the bit), the round-off of the result is at most ``kappa sum_k |w_k| sigma_k / h_k``.

``kappa = 6``: for normally distributed noise of known ``sigma``, ``P(|n| > 5 sigma) = 6e-7``, and the
combination ``sum w_k n_k`` has standard deviation ``sqrt(sum w_k^2 sigma_k^2) <= sum |w_k| sigma_k``;
the extra unit covers the scatter of the estimated ``sigma`` (about 25 samples pooled, 15-20%).  On
20000 draws of white noise (the hardest case: the finest level dominates) the largest ratio of
error to bound was 0.86 with 4 levels.

The bound is therefore ``|T[L][L] - T[L][L-1]| + kappa sum_k (|w_k| + |w'_k|) sigma_k / h_k``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Derivative", "richardson_derivative", "richardson_weights", "checked_settings", "NOISE_FACTOR", "NOISE_POINTS"]

_EPS = np.finfo(float).eps
#: Bound on |noise| in units of its estimated standard deviation (``kappa`` above).
NOISE_FACTOR = 6.0
#: Extra evaluations per step for the noise estimate (stencil of NOISE_POINTS + 1 points).
NOISE_POINTS = 8
#: Stencil spacing relative to the step: 2**-20 (exact in binary).
_NOISE_SPACING = 2.0**-20
#: ``gamma_3 = (3!)^2 / 6!``: mean square third difference of unit white noise is 1 / gamma_3.
_GAMMA3 = 1.0 / 20.0


@dataclass(frozen=True)
class Derivative:
    """A derivative with its error bound and the parts of that bound.

    Attributes
    ----------
    value : ndarray
        The extrapolated derivative (shape of ``f``'s output).
    bound : ndarray
        Bound on ``|value - f'(0)|``: ``truncation + roundoff``.
    truncation : ndarray
        The truncation part (last Richardson correction, see the module docstring).
    roundoff : ndarray
        The round-off part, from the measured noise of ``f``.
    noise : ndarray, shape (max(levels, 1) + 1, n)
        Estimated noise (standard deviation) of ``f`` at each step ``h_k``, before pooling.
    n_evaluations : int
        Calls of ``f``.
    """

    value: np.ndarray
    bound: np.ndarray
    truncation: np.ndarray
    roundoff: np.ndarray
    noise: np.ndarray
    n_evaluations: int


@functools.lru_cache(maxsize=16)
def richardson_weights(levels: int) -> tuple[np.ndarray, np.ndarray]:
    """Weights ``w`` with ``T[L][L] = sum_k w_k D_k`` and ``w'`` with ``T[L][L] - T[L][L-1] = sum_k w'_k D_k``.

    For ``levels = 0``, ``w = [1]`` and ``w'`` holds the weights of the doubled half-step estimate
    ``(8/3) (D_0 - D_1)`` over ``D_0, D_1``.
    """
    if levels == 0:
        w, w_corr = np.array([1.0]), np.array([8.0 / 3.0, -8.0 / 3.0])
        w.flags.writeable = w_corr.flags.writeable = False
        return w, w_corr
    n = levels + 1
    table = [[np.eye(n)[k]] for k in range(n)]
    for k in range(1, n):
        for j in range(1, k + 1):
            table[k].append(table[k][j - 1] + (table[k][j - 1] - table[k - 1][j - 1]) / (4**j - 1))
    w, w_corr = table[-1][-1], table[-1][-1] - table[-1][-2]
    w.flags.writeable = w_corr.flags.writeable = False  # cached: shared by every call
    return w, w_corr


def _noise(f, x: float, fx: np.ndarray, points: int) -> np.ndarray:
    """Standard deviation of the noise of ``f`` near ``x`` (per component), from the third differences
    of ``f`` on ``x + j delta``, ``j = 0..points`` (``fx = f(x)`` given)."""
    delta = abs(x) * _NOISE_SPACING if x != 0 else _NOISE_SPACING
    values = np.array([fx] + [f(x + j * delta) for j in range(1, points + 1)])
    third = values[3:] - 3 * values[2:-1] + 3 * values[1:-2] - values[:-3]
    return np.sqrt(_GAMMA3 * np.mean(third**2, axis=0))


def _power_law(steps: np.ndarray, sigmas: np.ndarray) -> np.ndarray:
    """The per-level noise estimates ``sigmas`` (shape (levels, n)) pooled through a power law
    ``sigma_k = c h_k^p`` per component: ``p`` the least-squares slope of ``log sigma`` on ``log h``,
    ``c`` from the mean of ``sigma_k^2 / h_k^2p`` (so that the pooled variance is unbiased).  Components
    with a zero estimate at some level are returned unpooled."""
    sigmas = np.asarray(sigmas, dtype=float)
    if steps.size < 2:
        return sigmas
    fit = np.all(sigmas > 0, axis=0)
    x = np.log(steps) - np.mean(np.log(steps))
    with np.errstate(divide="ignore"):
        y = np.log(np.where(fit, sigmas, 1.0))
    p = (x @ (y - y.mean(axis=0))) / (x @ x)
    power = steps[:, None] ** p
    c = np.sqrt(np.mean(sigmas**2 / power**2, axis=0))
    return np.where(fit, c * power, sigmas)


def richardson_derivative(f, h: float, levels: int, *, noise_points: int = NOISE_POINTS,
                          noise_factor: float = NOISE_FACTOR) -> Derivative:
    """Derivative at 0 of ``f: float -> ndarray`` with an error bound (see the module docstring).

    Parameters
    ----------
    f : callable
        ``f(x) -> ndarray`` of a fixed shape (n,); evaluated at ``+-h / 2**k`` and near ``h / 2**k``.
    h : float
        First step (> 0), in the unit of ``x``.
    levels : int
        Richardson levels ``L >= 0`` (steps ``h .. h / 2**L``; ``L = 0`` also evaluates ``h / 2`` for
        the truncation estimate).
    noise_points : int
        Extra evaluations per step for the noise estimate (>= 4; 0 disables it and leaves only the
        half-ulp floor, for functions known to be exact).
    noise_factor : float
        ``kappa``: the bound on the noise in units of its estimated standard deviation.

    Returns
    -------
    Derivative
    """
    if not h > 0:
        raise ValueError(f"step h = {h!r} must be positive")
    if levels < 0:
        raise ValueError(f"levels = {levels!r} must be non-negative")
    if noise_points and noise_points < 4:
        raise ValueError(f"noise_points = {noise_points!r}: third differences need at least 4 extra points")
    rows = levels + 1 if levels > 0 else 2
    steps = h / 2.0 ** np.arange(rows)
    diffs, sigmas, n_eval = [], [], 0
    for hk in steps:
        fp, fm = np.asarray(f(hk), dtype=float), np.asarray(f(-hk), dtype=float)
        n_eval += 2
        diffs.append((fp - fm) / (2 * hk))
        sigma = 0.5 * _EPS * np.maximum(np.abs(fp), np.abs(fm))  # half an ulp of the output
        if noise_points:
            sigma = np.maximum(sigma, _noise(f, hk, fp, noise_points))
            n_eval += noise_points
        sigmas.append(sigma)
    diffs, sigmas = np.array(diffs), np.array(sigmas)
    rates = np.maximum(sigmas, _power_law(steps, sigmas)) / steps[:, None]
    w, w_corr = richardson_weights(levels)
    value = w @ diffs[: w.size]
    truncation = np.abs(w_corr @ diffs)
    roundoff = noise_factor * (np.abs(w) @ rates[: w.size] + np.abs(w_corr) @ rates)
    return Derivative(value=value, bound=truncation + roundoff, truncation=truncation, roundoff=roundoff,
                      noise=sigmas, n_evaluations=n_eval)


def checked_settings(speed, step: float, levels: int) -> float:
    """The speed (m/s) of a linearization about upright straight running, as a float, with its
    difference ``step`` and Richardson ``levels`` checked (ValueError for a negative or non-finite
    speed, a non-positive step or negative levels)."""
    speed = float(speed)
    if not (math.isfinite(speed) and speed >= 0):
        raise ValueError(f"speed = {speed!r} m/s: the reference motion needs a finite speed >= 0")
    if not (math.isfinite(step) and step > 0) or levels < 0:
        raise ValueError(f"step = {step!r} must be positive and levels = {levels!r} non-negative")
    return speed
