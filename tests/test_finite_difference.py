"""Richardson-extrapolated central differences and their error bound, on functions whose derivative
and noise are known exactly."""

import numpy as np
import pytest

from bicycle_mb.linear.finite_difference import NOISE_POINTS, richardson_derivative, richardson_weights


@pytest.mark.parametrize("levels", [0, 1, 2, 4, 6])
def test_weights_reproduce_the_table(levels):
    """The weights are those of the extrapolation: they sum to 1 (a constant difference is returned
    unchanged), and the correction's weights sum to 0; and they give the table's result for an exactly
    known sequence of differences D_k = 1 + h_k^2 + h_k^4 (its extrapolation removes L even terms)."""
    w, w_corr = richardson_weights(levels)
    assert w.sum() == pytest.approx(1.0, abs=1e-14)
    assert w_corr.sum() == pytest.approx(0.0, abs=1e-13)
    h = 0.5 / 2.0 ** np.arange(max(levels, 1) + 1)
    D = 1 + h**2 + h**4
    if levels >= 2:  # both terms removed: exactly the derivative 1, up to a few ulps
        assert w @ D[: w.size] == pytest.approx(1.0, abs=1e-14)


class _Noisy:
    """``sin(x)`` plus white noise of standard deviation ``sigma`` (seeded; one draw per call)."""

    def __init__(self, sigma, seed):
        self.sigma, self.rng = sigma, np.random.default_rng(seed)

    def __call__(self, x):
        return np.array([np.sin(x) + self.sigma * self.rng.standard_normal()])


def test_noise_estimate_recovers_a_known_noise_level():
    """With noise of known sigma, the mean square of the per-level estimates over the 5 levels is
    sigma^2 to within the scatter of a chi-square with about 20 degrees of freedom (5 levels of 6
    overlapping third differences): outside [0.3, 2.5] sigma^2 with probability below 1e-3."""
    sigma = 1e-9  # far above round-off, far below sin's third differences on the stencil (1e-25)
    d = richardson_derivative(_Noisy(sigma, seed=1), 0.1, 4)
    estimate = np.sqrt(np.mean(d.noise**2))
    assert 0.3 * sigma**2 <= estimate**2 <= 2.5 * sigma**2, estimate / sigma
    assert d.n_evaluations == 5 * (2 + NOISE_POINTS)


@pytest.mark.parametrize("levels", [0, 2, 4])
def test_bound_covers_noise_dominated_errors(levels):
    """sin'(0) = 1 with white noise 1e-9: at every seed the extrapolated value is within the bound.
    The bound is kappa = 6 estimated standard deviations of the noise carried through the weights
    (failure probability below 6e-7 per draw for Gaussian noise with a known sigma, see
    bicycle_mb.linear.finite_difference; the estimate of sigma adds to it), so 200 seeds fail with
    probability well below 1e-3.  It is not vacuous either: for 2 and 4 levels it is
    kappa sum(|w| + |w'|) / sqrt(sum w^2) = 8.5 and 7.8 standard deviations of the error, so the median
    error is about 0.67 / 8 = 0.08 of it; a median below 1e-3 would mean the bound had grown a
    hundredfold.  (With 0 levels the step's truncation, 4e-4, dominates.)"""
    ratios = []
    for seed in range(200):
        d = richardson_derivative(_Noisy(1e-9, seed), 0.05, levels)
        ratios.append(abs(d.value[0] - 1.0) / d.bound[0])
    assert max(ratios) <= 1.0
    assert np.median(ratios) > 1e-3


@pytest.mark.parametrize("levels,h", [(0, 0.1), (0, 0.4), (1, 0.4), (2, 0.8), (3, 1.0)])
def test_bound_covers_truncation_dominated_errors(levels, h):
    """Large steps, few levels: the truncation term dominates and must bound the error of
    f(x) = sin(3x) exp(x^2) (odd, derivative 3 at 0, Taylor terms of every odd order)."""
    def f(x):
        return np.array([np.sin(3 * x) * np.exp(x * x)])

    d = richardson_derivative(f, h, levels)
    err = abs(d.value[0] - 3.0)
    assert err > 1e-8  # truncation-dominated indeed (round-off is ~1e-15)
    assert err <= d.bound[0]
    assert d.bound[0] <= 1e3 * err  # and informative: within three orders of the true error


def test_exact_function_gets_the_rounding_floor():
    """An exactly linear f = 2x, no noise: the bound is the floor, half an ulp of f(h_k) = 2 h_k, i.e. a
    rate of eps per unit step, carried through the weights (sum |w_k| + |w'_k| = 2.01 for 3 levels)
    times kappa = 6: 12 eps, plus the rounded last correction (an ulp of 2, at most 2 eps, as the
    truncation term); and it covers the extrapolation's own rounding of the value."""
    eps = np.finfo(float).eps
    d = richardson_derivative(lambda x: np.array([2.0 * x]), 0.5, 3)
    assert abs(d.value[0] - 2.0) <= d.bound[0] <= 14.1 * eps


@pytest.mark.parametrize("kwargs", [dict(h=0.0, levels=2), dict(h=-1.0, levels=2), dict(h=0.1, levels=-1),
                                    dict(h=0.1, levels=2, noise_points=3)],
                         ids=["zero-step", "negative-step", "negative-levels", "too-few-noise-points"])
def test_bad_arguments(kwargs):
    with pytest.raises(ValueError):
        richardson_derivative(lambda x: np.array([x]), **kwargs)
