"""Eigenvalue branches: followed continuously along speed and named by their high-speed modes.

Continuity is proved, not eyeballed: ``check_branches`` (conftest) shows with Rouche's theorem that
each step between neighbouring speeds stays on its branch, the bound on the step coming from the
v-derivatives of det(M s^2 + v C1 s + g K0 + v^2 K2) and the spacing.  The old rule (sort each speed
by value) fails that proof on the Crescendo, Fisher and Pista bicycles.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bicycle_mb import ParameterError, benchmark_coefficients, load_model
from bicycle_mb.linear.branches import MODE_NAMES, NAMING_SPEEDS, follow_branches, modes_distinct
from bicycle_mb.linear.eigen import characteristic_polynomial, eigenvalues

MODELS = Path(__file__).resolve().parent.parent / "models"
SHIPPED = ["meijaard2007_benchmark.toml", "meijaard2007_simplified.toml", "CrescendoBenchmark.txt",
           "FisherBenchmark.txt", "PistaBenchmark.txt", "SilverBenchmark.txt"]
#: The issue's spacing: 0.01 m/s over 0-10 m/s.
SPEEDS = np.linspace(0.0, 10.0, 1001)
#: np.linalg.eigvals is backward stable: values of one matrix from two calls agree to a few ulps of
#: the spectral radius (see EIG_RELATIVE_ROUNDOFF in test_eigen.py); a branch taken for another
#: differs by the distance between two eigenvalues, orders of magnitude more.
ROUNDOFF = 4e-15


def coefficients(name):
    return benchmark_coefficients(load_model(MODELS / name))


def assert_high_speed_labels(result, k):
    """At speed index k the modes are distinct and named as the issue says."""
    z, modes = result.eigenvalues[k], list(result.modes[k])
    assert modes == list(MODE_NAMES), modes
    assert z[0].imag > 0.0 and z[1] == np.conj(z[0]), z  # weave: the oscillatory pair
    assert z[2].imag == 0.0 and z[3].imag == 0.0, z
    assert abs(z[2].real) < abs(z[3].real), z  # capsize: the real root nearest zero
    assert z[3].real < 0.0, z  # castering: the large negative real root


def random_bicycles(base, count, spread, seed):
    """``count`` valid bicycles, each parameter but g scaled by 1 + spread * U(-1, 1) (seeded)."""
    rng = np.random.default_rng(seed)
    bikes = []
    while len(bikes) < count:
        values = {k: v * (1.0 + spread * rng.uniform(-1.0, 1.0)) for k, v in base.as_dict().items() if k != "g"}
        try:
            bikes.append(base.replace(**values))
        except ParameterError:  # e.g. an inertia that breaks the triangle inequality: draw again
            continue
    return bikes


# ---------------------------------------------------------------------------------------------
# The criterion: continuity at 0.01 m/s over 0-10 m/s, labels at high speed


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_bicycles_branches_are_continuous(name, check_branches):
    result = check_branches(coefficients(name), SPEEDS)
    two_pairs = np.all(result.eigenvalues.imag != 0.0, axis=1)
    # The hard case: both pairs complex at low speed on three of them.
    assert two_pairs.any() == (name in ("CrescendoBenchmark.txt", "FisherBenchmark.txt", "PistaBenchmark.txt"))
    assert result.naming_speed == NAMING_SPEEDS[0]
    assert_high_speed_labels(result, -1)
    np.testing.assert_array_equal(result.branches, np.broadcast_to(np.arange(4), (SPEEDS.size, 4)))


@pytest.mark.parametrize("name", ["CrescendoBenchmark.txt", "FisherBenchmark.txt", "PistaBenchmark.txt"])
def test_sorting_by_value_fails_the_proof(name, branch_steps):
    """The proof is not vacuous: the old per-speed sort jumps between branches on these three."""
    from bicycle_mb.linear.branches import label_eigenvalues

    coeffs = coefficients(name)
    sorted_by_value = label_eigenvalues(np.linalg.eigvals(coeffs.state_matrix(SPEEDS)))
    ok, proved, _ = branch_steps(characteristic_polynomial(coeffs), SPEEDS, sorted_by_value)
    assert np.any(proved & ~ok)


@pytest.mark.parametrize("base", SHIPPED)
def test_random_bicycles_branches_are_continuous(base, check_branches):
    # Perturbations of each shipped bicycle (30 %) and, further afield, of the benchmark (60 %).
    bikes = random_bicycles(load_model(MODELS / base), 3, 0.3, seed=sum(map(ord, base)))
    if base == SHIPPED[0]:
        bikes += random_bicycles(load_model(MODELS / base), 6, 0.6, seed=20070101)
    for bike in bikes:
        coeffs = benchmark_coefficients(bike)
        result = check_branches(coeffs, SPEEDS)
        assert result.naming_speed is not None
        at = eigenvalues(coeffs, [result.naming_speed], characteristic=False)
        assert_high_speed_labels(at, 0)
        # Where two complex pairs exist at once, the one that is not the weave has no name.
        two_pairs = np.all(result.eigenvalues.imag != 0.0, axis=1)
        assert all(m is None for row in result.modes[two_pairs] for m in row[2:])


def test_fisher_at_0_4_mps():
    """The issue's example: the unstable real roots are the weave branches, the stable complex pair is
    one of the capsize and castering branches and has no name."""
    result = eigenvalues(coefficients("FisherBenchmark.txt"), [0.0, 0.4, 10.0], characteristic=False)
    z = result.eigenvalues[1]
    assert np.all(z[:2].imag == 0.0) and np.all(z[:2].real > 0.0)
    assert list(result.modes[1]) == ["weave", "weave", None, None]
    assert z[2] == np.conj(z[3]) and z[2].real < 0.0
    # At rest, +-a, +-b: the negative roots are capsize (the larger) and castering, as in Table 3.
    rest = result.eigenvalues[0]
    assert list(result.modes[0]) == list(MODE_NAMES)
    assert rest[2].real > rest[3].real and rest[3].real < 0.0
    d = result.as_dict()
    assert d["modes"][1] == ["weave", "weave", None, None] and d["branches"][1] == [0, 1, 2, 3]


# ---------------------------------------------------------------------------------------------
# Any order, any spacing, any sign


@pytest.mark.parametrize("name", ["FisherBenchmark.txt", "meijaard2007_benchmark.toml"])
def test_branches_do_not_depend_on_the_other_speeds(name):
    coeffs = coefficients(name)
    speeds = np.array([7.3, 0.4, 2.0, 0.4, 10.0, 0.0, 0.2205, 5.5, 2.6, 0.735, 25.0, 0.05])
    together = eigenvalues(coeffs, speeds, characteristic=False)
    for v, row, modes in zip(speeds, together.eigenvalues, together.modes):
        alone = eigenvalues(coeffs, [v], characteristic=False)
        np.testing.assert_allclose(row, alone.eigenvalues[0], rtol=0, atol=ROUNDOFF * np.max(np.abs(row)))
        assert list(modes) == list(alone.modes[0])
    coarse = eigenvalues(coeffs, SPEEDS[::200], characteristic=False)  # 2 m/s apart: refined inside
    fine = eigenvalues(coeffs, SPEEDS, characteristic=False)
    np.testing.assert_allclose(coarse.eigenvalues, fine.eigenvalues[::200], rtol=0,
                               atol=ROUNDOFF * np.max(np.abs(fine.eigenvalues)))


def test_negative_speeds(check_branches):
    coeffs = coefficients("FisherBenchmark.txt")
    speeds = np.linspace(-10.0, 10.0, 2001)
    result = check_branches(coeffs, speeds)
    # p(s, v) has only terms s^i v^j with i + j even, so the eigenvalues at -v are those at v negated,
    # and by continuity through v = 0 branch b at -v is branch sigma(b) at v negated, where
    # lambda_b(0) = -lambda_sigma(b)(0).  Tolerance: an O(eps) backward error moves an eigenvalue by
    # O(eps) times the spectral radius, near a double root by O(sqrt(eps)) of it.
    rest = result.eigenvalues[1000]
    sigma = np.argmin(np.abs(rest[:, None] + rest[None, :]), axis=1)
    assert sorted(sigma) == [0, 1, 2, 3]
    backwards, forwards = result.eigenvalues[:1000][::-1], result.eigenvalues[1001:]
    np.testing.assert_allclose(-backwards[:, sigma], forwards, rtol=0,
                               atol=2 * np.sqrt(ROUNDOFF) * np.max(np.abs(forwards)))


# ---------------------------------------------------------------------------------------------
# The rules, on eigenvalues made up to isolate them


def _stack(*columns):
    return np.stack(np.broadcast_arrays(*columns), axis=-1).astype(complex)


def test_crossing_real_parts_of_two_pairs_are_followed():
    """Two complex pairs whose real parts cross at v = 1 (their imaginary parts stay 1 and 3): a sort
    by value swaps them there; the branches do not.  No speed has distinct modes: no names."""
    def eig_fn(v):
        a, b = -1.0 + v, 1.0 - v
        return _stack(a + 1j, a - 1j, b + 3j, b - 3j)

    speeds = np.linspace(0.0, 2.0, 201)
    followed = follow_branches(eig_fn, speeds)
    magnitudes = np.abs(followed.eigenvalues.imag)
    assert np.all(magnitudes == magnitudes[0])
    np.testing.assert_allclose(followed.eigenvalues[:, magnitudes[0] == 1.0].real.mean(axis=1), -1.0 + speeds)
    assert followed.names == (None,) * 4 and followed.naming_speed is None
    assert all(m is None for m in followed.modes.ravel())


def test_double_root_convention():
    """A pair real below v = 1 and complex above: the larger real root continues as the one with
    positive imaginary part; named at 10 m/s, where the pair is the only complex one."""
    def eig_fn(v):
        w = np.sqrt(np.asarray(v, dtype=complex) - 1.0)  # imaginary below 1, real above
        return _stack(0.1, -20.0 - v, -3.0 + 1j * w, -3.0 - 1j * w)

    speeds = np.array([0.0, 0.5, 0.99, 1.0, 1.01, 3.0, 10.0])
    followed = follow_branches(eig_fn, speeds)
    assert followed.names == MODE_NAMES and followed.naming_speed == 10.0
    weave = followed.eigenvalues[:, 0]
    below, above = speeds < 1.0, speeds > 1.0
    np.testing.assert_allclose(weave[below], -3.0 + np.sqrt(1.0 - speeds[below]), rtol=1e-15)
    assert np.all(weave[above].imag > 0.0)
    np.testing.assert_array_equal(followed.eigenvalues[:, 2], 0.1)
    assert modes_distinct(followed.eigenvalues[-1])


def test_unnamed_branches():
    def eig_fn(v):  # four real roots at every speed: no weave anywhere
        return _stack(1.0 + v, 0.5, -1.0, -2.0 - v)

    followed = follow_branches(eig_fn, [0.0, 1.0])
    assert followed.names == (None,) * 4
    from bicycle_mb.linear.eigen import EigenResult

    result = EigenResult(speeds=followed.speeds, eigenvalues=followed.eigenvalues, modes=followed.modes,
                         names=followed.names)
    with pytest.raises(ValueError, match="no branch is named 'weave'"):
        result.mode("weave")
    assert result.as_dict()["modes"] == [[None] * 4] * 2


def test_figure_draws_branches_in_speed_order():
    """``eig --plot`` with speeds in any order: each branch's line runs in increasing speed."""
    import matplotlib.pyplot as plt

    from bicycle_mb.figures.eigenvalues import draw_eigenvalues

    coeffs = coefficients("PistaBenchmark.txt")
    speeds = np.random.default_rng(11).permutation(SPEEDS)
    result = eigenvalues(coeffs, speeds)
    fig, ax = plt.subplots()
    try:
        lines = draw_eigenvalues(ax, result)
    finally:
        plt.close(fig)
    in_order = eigenvalues(coeffs, SPEEDS, characteristic=False).eigenvalues
    for b, line in enumerate(lines["real"]):
        np.testing.assert_array_equal(line.get_xdata(), SPEEDS)
        np.testing.assert_allclose(line.get_ydata(), in_order[:, b].real, rtol=0,
                                   atol=ROUNDOFF * np.max(np.abs(in_order)))
    assert set(lines["speeds"]) == {"v_d", "v_w", "v_c"}
