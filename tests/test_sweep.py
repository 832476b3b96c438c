"""The sparse characteristic-speed sweep against the dense one (bicycle_mb/linear/sweep.py).

The sparse sweep claims the dense sweep's result bit for bit: the same characteristic speeds, and at every
sweep speed the same reading of the followed eigenvalues (realness, signs, names), from which the brackets
come.  Both are computed here, on every shipped bicycle, on seeded random bicycles, on the trail x head
angle grid of the linear study benchmark (zero trail included) and on zero gravity (``a0`` vanishes
identically, so nothing may be skipped), and compared with ``==``: no tolerance, as the claim is identity.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from numpy.polynomial import polynomial as npoly

from bicycle_mb import benchmark_coefficients, load_model
from bicycle_mb.linear import horner
from bicycle_mb.linear.eigen import _follow, characteristic_polynomial, characteristic_speeds, eigenvalues
from bicycle_mb.linear.sweep import _pattern, discriminant, settled_intervals, sparse_sweep
from bicycle_mb.model.random_bicycles import random_parameters

MODELS = Path(__file__).resolve().parent.parent / "models"
SHIPPED = sorted(p.name for p in MODELS.iterdir() if p.suffix in (".toml", ".txt"))
#: (v_min, v_max, n): the default search, a study's range, and one beyond the naming speed.
RANGES = [(0.0, 10.0, 1001), (0.5, 8.0, 401), (0.0, 25.0, 2001)]


def _bicycles():
    rng = np.random.default_rng(20261216)
    bikes = [random_parameters(rng, spread=0.3) for _ in range(20)]
    bikes += [random_parameters(rng, spread=0.6) for _ in range(20)]
    base = load_model(MODELS / "meijaard2007_benchmark.toml")
    bikes += [base.replace(c=c, lam=lam) for c in (0.0, 0.02, 0.08, 0.2) for lam in (0.1, 0.3, 0.45, 0.6)]
    return bikes


def _sweeps(coeffs, v_min, v_max, n):
    """(sparse, dense) outputs of :func:`sparse_sweep` with the capsize candidates' stand-in speeds."""
    speeds = np.linspace(v_min, v_max, n)
    P = characteristic_polynomial(coeffs)
    extra = np.array([0.5 * (v_min + v_max)])
    follow = lambda v: _follow(coeffs, v)  # noqa: E731
    return sparse_sweep(follow, P, speeds, extra), sparse_sweep(follow, P, speeds, extra, step=1)


def _assert_same_reading(sparse, dense):
    eigs, modes, at_extra = sparse
    np.testing.assert_array_equal(_pattern(eigs, modes), _pattern(dense[0], dense[1]))
    assert at_extra.names == dense[2].names and at_extra.naming_speed == dense[2].naming_speed
    np.testing.assert_array_equal(at_extra.eigenvalues, dense[2].eigenvalues)
    assert at_extra.modes.tolist() == dense[2].modes.tolist()
    # Where the reading changes between neighbours, both ends are the dense sweep's eigenvalues themselves.
    pattern = _pattern(dense[0], dense[1])
    change = np.flatnonzero(np.any(pattern[1:] != pattern[:-1], axis=1))
    for i in change:
        np.testing.assert_array_equal(eigs[i:i + 2], dense[0][i:i + 2])


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_bicycles_sparse_equals_dense(name):
    # Appendix A of each shipped bicycle, a leaning rider's joint locked (its rigid-rider bicycle).
    coeffs = benchmark_coefficients(load_model(MODELS / name).frozen)
    for v_min, v_max, n in RANGES:
        sparse = characteristic_speeds(coeffs, v_min, v_max, n)
        assert sparse == characteristic_speeds(coeffs, v_min, v_max, n, coarse_step=1)
        _assert_same_reading(*_sweeps(coeffs, v_min, v_max, n))
    result = eigenvalues(coeffs, np.linspace(0.0, 10.0, 101))
    assert result.characteristic == characteristic_speeds(coeffs, 0.0, 10.0, coarse_step=1)


def test_random_bicycles_sparse_equals_dense():
    benchmark = benchmark_coefficients(load_model(MODELS / "meijaard2007_benchmark.toml"))
    # ... and the coefficients' degenerate g = 0 case (no valid model has it, the sweep handles it)
    for coeffs in [benchmark_coefficients(b) for b in _bicycles()] + [replace(benchmark, g=0.0)]:
        for v_min, v_max, n in RANGES[:2]:
            assert characteristic_speeds(coeffs, v_min, v_max, n) == \
                characteristic_speeds(coeffs, v_min, v_max, n, coarse_step=1), coeffs
        _assert_same_reading(*_sweeps(coeffs, 0.0, 10.0, 1001))


def test_the_sparse_sweep_skips_and_refines_where_the_events_are():
    """Not vacuous: on the benchmark most sweep speeds are skipped, and the stretches with v_d, v_w, v_c
    are the ones refined."""
    coeffs = benchmark_coefficients(load_model(MODELS / "meijaard2007_benchmark.toml"))
    speeds = np.linspace(0.0, 10.0, 1001)
    followed = []

    def follow(v):
        followed.append(len(v))
        return _follow(coeffs, v)

    sparse_sweep(follow, characteristic_polynomial(coeffs), speeds, np.array([]))
    assert len(followed) == 1 and followed[0] < 150  # of 1001
    found = characteristic_speeds(coeffs)
    settled = settled_intervals(characteristic_polynomial(coeffs), speeds)
    for v in (found.double_root_speed, found.weave_speed, found.capsize_speed):
        assert not settled[np.searchsorted(speeds, v) - 1], v


def test_zero_gravity_is_swept_densely():
    """With g = 0, a0 = v**4 det K2 = 0 for every v (K2's lean column is zero): nothing is settled."""
    # (g = 0 is no valid model; the coefficients' own degenerate case still is one to handle)
    coeffs = replace(benchmark_coefficients(load_model(MODELS / "meijaard2007_benchmark.toml")), g=0.0)
    assert not settled_intervals(characteristic_polynomial(coeffs), np.linspace(0.0, 10.0, 1001)).any()


def test_discriminant_of_integer_roots_is_exact():
    """Roots -3, 1, 2 and 1 +- 2i (and a4 = 2): every coefficient and ``a4**6 prod (s_i - s_j)**2`` is an
    integer below 2**53, so both are exact in doubles and must agree exactly; a double root gives 0."""
    for roots, a4 in (([-3, 1, 2, 5], 2), ([-3, 1, 1 + 2j, 1 - 2j], 2), ([-3, 1, 1, 4], 1)):
        a = a4 * np.poly(roots)[::-1].real  # increasing powers, integers
        product = a4**6 * np.prod([(roots[i] - roots[j]) ** 2 for i in range(4) for j in range(i + 1, 4)])
        d, scale = discriminant(*a)
        assert d == product.real and scale >= abs(d)
    assert np.sign(discriminant(*(np.poly([-3, 1, 2, 5])[::-1]))[0]) == 1  # four real roots
    assert np.sign(discriminant(*(np.poly([-3, 1, 1 + 2j, 1 - 2j])[::-1].real))[0]) == -1  # two real


def test_horner_is_numpys_polyval_bit_for_bit():
    rng = np.random.default_rng(7)
    for _ in range(200):
        c = rng.normal(size=rng.integers(1, 10)) * 10.0 ** rng.integers(-5, 5)
        c2 = rng.normal(size=(rng.integers(1, 6), rng.integers(1, 6)))
        s, v = rng.normal(scale=5.0, size=2)
        assert horner.polyval(c.tolist(), float(v)) == npoly.polyval(float(v), c)
        assert horner.polyval2d(c2.tolist(), float(s), float(v)) == npoly.polyval2d(float(s), float(v), c2)
