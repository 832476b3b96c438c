"""Eigenvalues, mode labels and characteristic speeds against Meijaard et al. (2007).

Reference numbers: /work/shared/reference/meijaard2007.md (full benchmark) and Table 3 of the
paper's electronic supplement (simplified benchmark).  Unless a comment says otherwise the
tolerance is the printed precision: half a unit in the last printed digit plus 4 ulps (see
``conftest.printed_tolerance``), i.e. the computed value rounds to the printed one up to
the round-off of the double-precision input.

Where a quantity is ill-conditioned the measured error is stated.  The condition numbers
quoted are ``sum_ij |d ln(x) / d ln(A_ij)|`` over the nonzero entries of M, C1, K0, K2
(measured by perturbing each entry): the Appendix A entries carry 1 to 4 ulps of round-off
(checked against a 60-digit evaluation), which that factor amplifies.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from bicycle_mb import benchmark_coefficients, load_model

from bicycle_mb.linear.eigen import (
    MODE_NAMES,
    characteristic_polynomial,
    characteristic_speeds,
    eigenvalues,
    label_eigenvalues,
)

# ---------------------------------------------------------------------------------------------
# Published numbers (strings, as printed, so that their precision is known)

# Full benchmark (reference, "Published full-benchmark values").
BENCH_V0 = ("5.53094371765393", "3.13164324790656", "-3.13164324790656", "-5.53094371765393")
BENCH_V5_WEAVE = ("-0.77534188219585", "4.46486771378823")
BENCH_V5_CAPSIZE = "-0.32286642900409"
BENCH_V5_CASTERING = "-14.07838969279820"
BENCH_WEAVE_FREQ = "3.43503384866144"
BENCH_DOUBLE_ROOT_SPEED = "0.68428307889246"
BENCH_DOUBLE_ROOT = "3.78290405129320"
# Printed 4.29238253634111 and 6.02426201538837 have last digits one unit off; the exact values:
BENCH_WEAVE_SPEED_EXACT = "4.2923825363411039587"
BENCH_CAPSIZE_SPEED_EXACT = "6.0242620153883588899"

# Simplified benchmark, supplement Table 3 (a).
SIMPL_V0 = ("5.69546161307360", "3.32133435495567", "-3.32133435495567", "-5.69546161307360")
SIMPL_DOUBLE_ROOT_SPEED = "0.80427946274101"
SIMPL_DOUBLE_ROOT = "4.04347868307060"
SIMPL_WEAVE_SPEED = "5.40581165173811"
SIMPL_WEAVE_FREQ = "7.74641182530159"
SIMPL_CAPSIZE_SPEED_EXACT = "5.7069918046850753"  # printed 5.70699180468507, not correctly rounded

# Table 3 (b): v, Re(weave), Im(weave); (c): v, capsize, castering.
TABLE3_WEAVE = [
    (1, "3.91560515900803", "0.67663621638160"),
    (2, "3.14597162695220", "1.94797186661421"),
    (3, "2.09662756653566", "3.14456809468327"),
    (4, "0.91080901194421", "4.88120212454849"),
    (5, "0.19864867811317", "6.93639345263719"),
    (6, "-0.24568386615555", "8.90312536068331"),
    (7, "-0.58920348385170", "10.79093046429357"),
    (8, "-0.88387562487100", "12.62896610958714"),
    (9, "-1.15051526311826", "14.43448287111677"),
    (10, "-1.39931395218476", "16.21764836854884"),
]
TABLE3_REAL = [
    (0, "-3.32133435495567", "-5.69546161307360"),
    (1, "-3.33957139904272", "-6.57767486589417"),
    (2, "-3.12285719482905", "-7.34115795291698"),
    (3, "-2.19600378540669", "-8.25535918842708"),
    (4, "-0.78729074753525", "-9.37847106403638"),
    (5, "-0.16193623335619", "-10.66554085747420"),
    (6, "0.03938025544546", "-12.06422820465915"),
    (7, "0.11416868534141", "-13.53801334608371"),
    (8, "0.14303119391390", "-15.06356751953839"),
    (9, "0.15263234110921", "-16.62592533715989"),
    (10, "0.15349410606482", "-18.21522567090333"),
]

# ---------------------------------------------------------------------------------------------
# Published digits that are not correctly rounded.
#
# A 60-digit Decimal evaluation of Appendix A and of the roots of det(M s^2 + v C1 s + g K0 +
# v^2 K2) (lam = pi/10, g = 9.81; it reproduces the reference's exact v_w and v_c to all 20
# digits) shows that these printed eigenvalues differ from the exact ones by more than half a
# unit in their last (14th) decimal.  Values: printed minus exact, in units of the last printed
# digit, rounded away from zero to 0.1.  They widen the tolerance of that entry by as much;
# they are measurements of the published numbers, not reference values.
PRINTED_ERROR_UNITS = {
    # full benchmark, v = 5 (the reference calls these correctly rounded; they are not)
    ("benchmark", 5, "weave re"): -0.9,
    ("benchmark", 5, "castering"): +4.8,
    # simplified benchmark, Table 3
    ("simplified", "v_w", "weave im"): -2.4,
    ("simplified", 1, "weave re"): -1.1,
    ("simplified", 1, "weave im"): +3.0,
    ("simplified", 4, "weave im"): -0.9,
    ("simplified", 5, "weave re"): -1.7,
    ("simplified", 5, "weave im"): -1.3,
    ("simplified", 6, "weave re"): +2.1,
    ("simplified", 6, "weave im"): -1.3,
    ("simplified", 7, "weave re"): +1.1,
    ("simplified", 7, "weave im"): +1.7,
    ("simplified", 8, "weave re"): +0.6,
    ("simplified", 9, "weave re"): +1.0,
    ("simplified", 10, "weave re"): +1.7,
    ("simplified", 10, "weave im"): +2.8,
    ("simplified", 2, "castering"): -1.1,
    ("simplified", 3, "castering"): -2.7,
    ("simplified", 4, "castering"): +2.2,
    ("simplified", 5, "castering"): +2.2,
    ("simplified", 6, "castering"): +1.2,
    ("simplified", 7, "castering"): -6.5,
    ("simplified", 8, "castering"): -3.7,
    ("simplified", 9, "castering"): +5.4,
    ("simplified", 10, "castering"): +0.9,
}

# Our eigenvalues come from np.linalg.eigvals of the double-precision state matrix, a
# backward-stable algorithm: the error is a small multiple of eps times the size of the
# spectrum.  Against the 60-digit values the measured error is at most 2.6e-15 times the
# spectral radius at that speed (castering at v = 4 of the simplified benchmark, 2.5e-14
# absolute); 4e-15 times the spectral radius bounds it with margin.
EIG_RELATIVE_ROUNDOFF = 4e-15



def eig_extra(model: str, speed, part: str, eigs_at_speed: np.ndarray) -> float:
    """Widening (absolute) of the printed tolerance of one published eigenvalue: our
    round-off bound plus the measured error of the printed value, if any (see above)."""
    spectral_radius = float(np.max(np.abs(eigs_at_speed)))
    units = abs(PRINTED_ERROR_UNITS.get((model, speed, part), 0.0))
    return EIG_RELATIVE_ROUNDOFF * spectral_radius + units * 1e-14


# ---------------------------------------------------------------------------------------------
# Full benchmark


def test_benchmark_eigenvalues_at_rest(benchmark_coeffs, check_printed):
    eigs = eigenvalues(benchmark_coeffs, 0.0, characteristic=False).eigenvalues[0]
    # At v = 0 the equations are M q'' + g K0 q = 0: the roots are real and come in +- pairs.
    assert np.all(eigs.imag == 0.0)
    for z, printed, mode in zip(eigs, BENCH_V0, MODE_NAMES):
        check_printed(z.real, printed, extra=eig_extra("benchmark", 0, mode, eigs), what=f"v=0 {mode}")


def test_benchmark_eigenvalues_at_5(benchmark_coeffs, check_printed):
    eigs = eigenvalues(benchmark_coeffs, 5.0, characteristic=False).eigenvalues[0]
    weave, capsize, castering = eigs[0], eigs[2], eigs[3]
    assert eigs[1] == np.conj(weave)
    check_printed(weave.real, BENCH_V5_WEAVE[0], extra=eig_extra("benchmark", 5, "weave re", eigs), what="weave re")
    check_printed(weave.imag, BENCH_V5_WEAVE[1], extra=eig_extra("benchmark", 5, "weave im", eigs), what="weave im")
    check_printed(capsize.real, BENCH_V5_CAPSIZE, extra=eig_extra("benchmark", 5, "capsize", eigs), what="capsize")
    check_printed(castering.real, BENCH_V5_CASTERING, extra=eig_extra("benchmark", 5, "castering", eigs),
                  what="castering")
    assert capsize.imag == 0.0 and castering.imag == 0.0


def test_benchmark_characteristic_speeds(benchmark_coeffs, check_printed):
    found = characteristic_speeds(benchmark_coeffs, 0.0, 10.0)
    # v_w: against the exact value, at the printed precision (14 decimals).  Measured: 5 ulps
    # below the exact value (the Appendix A entries carry 1-4 ulps; condition number 9.6).
    check_printed(found.weave_speed, BENCH_WEAVE_SPEED_EXACT, decimals=14, ulps=8, what="v_w")
    # The frequency there is correctly rounded in print; ours is 5 ulps from exact (condition 23).
    check_printed(found.weave_frequency, BENCH_WEAVE_FREQ, ulps=8, what="weave frequency at v_w")
    # v_c: the root of det(g K0 + v^2 K2) cancels 214.9 against 199.1 (condition number 26 with
    # respect to the matrix entries): measured 12 ulps below the exact value, whereas the
    # exact root of the double-precision matrices is within 1 ulp of ours.  So 16 ulps.
    check_printed(found.capsize_speed, BENCH_CAPSIZE_SPEED_EXACT, decimals=14, ulps=16, what="v_c")
    # v_d and its root: a regular 2x2 system (condition 10 and 1.5); measured 7 and 2 ulps.
    check_printed(found.double_root_speed, BENCH_DOUBLE_ROOT_SPEED, ulps=8, what="v_d")
    check_printed(found.double_root, BENCH_DOUBLE_ROOT, ulps=8, what="double root")
    # Self-stable exactly between v_w and v_c (the same computed values, not re-rounded ones).
    assert found.stable_range == [[found.weave_speed, found.capsize_speed]]


# ---------------------------------------------------------------------------------------------
# Simplified benchmark, supplement Table 3


@pytest.fixture(scope="module")
def table3(simplified):
    return eigenvalues(simplified, np.arange(11.0))


def test_simplified_eigenvalues_at_rest(table3, check_printed):
    eigs = table3.eigenvalues[0]
    assert np.all(eigs.imag == 0.0)
    for z, printed, mode in zip(eigs, SIMPL_V0, MODE_NAMES):
        check_printed(z.real, printed, extra=eig_extra("simplified", 0, mode, eigs), what=f"v=0 {mode}")


@pytest.mark.parametrize("speed, re, im", TABLE3_WEAVE)
def test_table3_weave(table3, check_printed, speed, re, im):
    eigs = table3.eigenvalues[speed]
    assert list(table3.modes[speed]) == list(MODE_NAMES)
    assert eigs[1] == np.conj(eigs[0]) and eigs[0].imag > 0
    check_printed(eigs[0].real, re, extra=eig_extra("simplified", speed, "weave re", eigs), what=f"v={speed} re")
    check_printed(eigs[0].imag, im, extra=eig_extra("simplified", speed, "weave im", eigs), what=f"v={speed} im")


@pytest.mark.parametrize("speed, capsize, castering", TABLE3_REAL)
def test_table3_capsize_castering(table3, check_printed, speed, capsize, castering):
    eigs = table3.eigenvalues[speed]
    assert eigs[2].imag == 0.0 and eigs[3].imag == 0.0
    check_printed(eigs[2].real, capsize, extra=eig_extra("simplified", speed, "capsize", eigs),
                  what=f"v={speed} capsize")
    check_printed(eigs[3].real, castering, extra=eig_extra("simplified", speed, "castering", eigs),
                  what=f"v={speed} castering")


def test_table3_characteristic_speeds(table3, check_printed):
    found = table3.characteristic
    assert found.search_range == (0.0, 10.0)
    # Measured 7 ulps below the exact value (condition number 28).
    check_printed(found.weave_speed, SIMPL_WEAVE_SPEED, ulps=8, what="v_w")
    # Printed 2.4 units low (see PRINTED_ERROR_UNITS); ours is 11 ulps below exact (condition 40).
    check_printed(found.weave_frequency, SIMPL_WEAVE_FREQ, ulps=16,
                  extra=abs(PRINTED_ERROR_UNITS["simplified", "v_w", "weave im"]) * 1e-14, what="weave frequency")
    # As for the full benchmark's v_c (condition 24): measured 11 ulps below the exact value.
    check_printed(found.capsize_speed, SIMPL_CAPSIZE_SPEED_EXACT, decimals=14, ulps=16, what="v_c")
    # Regular 2x2 system (condition 11 and 1.5): measured 7 and 1 ulps from the exact values.
    check_printed(found.double_root_speed, SIMPL_DOUBLE_ROOT_SPEED, ulps=8, what="v_d")
    check_printed(found.double_root, SIMPL_DOUBLE_ROOT, ulps=8, what="double root")
    assert found.stable_range == [[found.weave_speed, found.capsize_speed]]


# ---------------------------------------------------------------------------------------------
# Consistency of the characteristic speeds with the eigenvalues there


@pytest.mark.parametrize("model", ["benchmark_coeffs", "simplified"])
def test_eigenvalues_at_characteristic_speeds(model, request):
    coeffs = request.getfixturevalue(model)
    found = characteristic_speeds(coeffs)
    at = eigenvalues(coeffs, [found.weave_speed, found.capsize_speed, found.double_root_speed],
                     characteristic=False).eigenvalues
    scale = np.max(np.abs(at), axis=1)
    # A root of the computed polynomial is a root of the state matrix to the eigensolver's
    # round-off: EIG_RELATIVE_ROUNDOFF times the spectral radius.
    assert abs(at[0, 0].real) < EIG_RELATIVE_ROUNDOFF * scale[0]
    assert at[0, 0].imag == pytest.approx(found.weave_frequency, abs=EIG_RELATIVE_ROUNDOFF * scale[0])
    assert abs(at[1, 2]) < EIG_RELATIVE_ROUNDOFF * scale[1]
    # At a double root the eigensolver's round-off eps splits the pair by ~sqrt(eps) = 1.5e-8 relative
    # (measured 1.1e-8 benchmark, 2.4e-8 simplified); 1e-7 allows a factor 4 on the worse one.
    assert abs(at[2, 0] - at[2, 1]) < 1e-7 * scale[2]
    assert at[2, 0].real == pytest.approx(found.double_root, rel=1e-7)


@pytest.mark.parametrize("name", ["meijaard2007_benchmark.toml", "meijaard2007_simplified.toml",
                                  "CrescendoBenchmark.txt", "FisherBenchmark.txt", "PistaBenchmark.txt",
                                  "SilverBenchmark.txt"])
def test_double_root_speed_is_the_weaves(name):
    """v_d is where the two weave branches meet (on Crescendo, Fisher and Pista the capsize and
    castering branches meet first, at a lower speed: that is not v_d)."""
    from bicycle_mb import benchmark_coefficients, load_model

    coeffs = benchmark_coefficients(load_model(Path(__file__).resolve().parent.parent / "models" / name))
    found = characteristic_speeds(coeffs)
    # Near v_d the weave pair is s_d +- c sqrt(v - v_d): a relative 1e-6 away it is split by ~1e-3 c,
    # far more than the sqrt(eps) ~ 1e-8 by which round-off splits it at v_d itself (test above).
    delta = 1e-6 * found.double_root_speed
    result = eigenvalues(coeffs, [found.double_root_speed - delta, found.double_root_speed + delta],
                         characteristic=False)
    below, above = result.eigenvalues[:, :2]
    assert np.all(below.imag == 0.0) and above[0] == np.conj(above[1]) and above[0].imag > 0.0
    assert list(result.modes[1, :2]) == ["weave", "weave"]
    # And it is near the double root: p ~ p_ss (s - s_d)^2 / 2 + p_v (v - v_d), so |s - s_d| ~
    # sqrt(2 |p_v / p_ss| delta), up to relative terms of order sqrt(delta) (a factor 2 covers them).
    P = characteristic_polynomial(coeffs)
    p_v = np.polynomial.polynomial.polyval2d(found.double_root, found.double_root_speed,
                                             np.polynomial.polynomial.polyder(P, axis=1))
    p_ss = np.polynomial.polynomial.polyval2d(found.double_root, found.double_root_speed,
                                              np.polynomial.polynomial.polyder(P, 2, axis=0))
    reach = np.sqrt(2.0 * abs(p_v / p_ss) * delta)
    assert np.all(np.abs(result.eigenvalues[:, :2] - found.double_root) < 2.0 * reach)
    assert type(found.double_root) is float and type(found.double_root_speed) is float


def test_characteristic_speeds_do_not_depend_on_sweep_resolution(benchmark_coeffs):
    coarse = characteristic_speeds(benchmark_coeffs, 0.0, 10.0, n=21)
    fine = characteristic_speeds(benchmark_coeffs, 0.0, 10.0, n=5001)
    assert coarse.capsize_speed == fine.capsize_speed  # closed form: the sweep only selects it
    # brentq and Newton stop within a few ulps of the root of the computed function.
    for name in ("weave_speed", "weave_frequency", "double_root_speed", "double_root"):
        assert getattr(coarse, name) == pytest.approx(getattr(fine, name), rel=8 * np.finfo(float).eps), name


def test_speeds_outside_the_searched_range_are_none(benchmark_coeffs):
    low = characteristic_speeds(benchmark_coeffs, 0.0, 3.0)
    assert low.weave_speed is None and low.weave_frequency is None and low.capsize_speed is None
    assert low.double_root_speed is not None and low.stable_range == []
    high = characteristic_speeds(benchmark_coeffs, 1.0, 10.0)
    assert high.double_root_speed is None and high.double_root is None
    # A stable interval reaching an end of the searched range is cut there.
    full = characteristic_speeds(benchmark_coeffs, 0.0, 10.0)
    assert characteristic_speeds(benchmark_coeffs, 5.0, 10.0).stable_range == [[5.0, full.capsize_speed]]
    assert characteristic_speeds(benchmark_coeffs, 4.5, 5.5).stable_range == [[4.5, 5.5]]
    empty = characteristic_speeds(benchmark_coeffs, 3.0, 3.0)
    assert empty.as_dict() == {"weave_speed": None, "weave_frequency": None, "capsize_speed": None,
                               "double_root_speed": None, "double_root": None, "stable_range": [],
                               "search_range": [3.0, 3.0]}


def test_zero_gravity_has_no_capsize_speed(benchmark_parameters):
    from bicycle_mb import benchmark_coefficients
    from dataclasses import replace

    # (g = 0 is no valid model; the coefficients' own degenerate case still is one to handle)
    coeffs = replace(benchmark_coefficients(benchmark_parameters), g=0.0)
    found = characteristic_speeds(coeffs)  # det(g K0 + v^2 K2) vanishes identically: no crossing
    assert found.capsize_speed is None


# ---------------------------------------------------------------------------------------------
# Labels, layout, polynomial, speed


def test_sort_by_value():
    # all real: decreasing (the branches, not this sort, decide the names: see test_branches.py)
    assert label_eigenvalues(np.array([-1.0, 3.0, -5.0, 2.0])).tolist() == [3, 2, -1, -5]
    # one complex pair first (positive imaginary part first), then the real ones
    assert label_eigenvalues(np.array([-5, 1 - 2j, -1, 1 + 2j])).tolist() == [1 + 2j, 1 - 2j, -1, -5]
    # two pairs: the larger real part first
    assert label_eigenvalues(np.array([-3 + 1j, 1 - 2j, -3 - 1j, 1 + 2j])).tolist() == [1 + 2j, 1 - 2j, -3 + 1j,
                                                                                          -3 - 1j]
    # batched
    batch = label_eigenvalues(np.array([[-1.0, 3.0, -5.0, 2.0], [-5, 1 - 2j, -1, 1 + 2j]]))
    assert batch.shape == (2, 4) and batch[1, 0] == 1 + 2j


def test_result_layout(benchmark_coeffs):
    speeds = np.linspace(0.0, 10.0, 7)
    result = eigenvalues(benchmark_coeffs, speeds)
    assert result.eigenvalues.shape == (7, 4) and result.eigenvalues.dtype == complex
    assert result.modes.shape == (7, 4) and all(list(row) == list(MODE_NAMES) for row in result.modes)
    assert result.mode("weave").shape == (7, 2) and result.mode("capsize").shape == (7,)
    np.testing.assert_array_equal(result.stable, np.all(result.eigenvalues.real < 0, axis=1))
    with pytest.raises(ValueError, match="unknown mode"):
        result.mode("wobble")
    np.testing.assert_array_equal(result.branches, np.broadcast_to(np.arange(4), (7, 4)))
    assert result.names == MODE_NAMES and result.naming_speed == 10.0
    d = result.as_dict()
    assert set(d) >= {"speeds", "eigenvalues", "modes", "branches", "naming_speed", "weave_speed", "capsize_speed",
                      "double_root_speed", "stable_range"}
    assert d["branches"] == [[0, 1, 2, 3]] * 7 and d["naming_speed"] == 10.0
    assert d["eigenvalues"][3][0] == [result.eigenvalues[3, 0].real, result.eigenvalues[3, 0].imag]


def test_batched_equals_one_at_a_time(benchmark_coeffs):
    speeds = np.linspace(0.0, 10.0, 23)
    batched = eigenvalues(benchmark_coeffs, speeds, characteristic=False).eigenvalues
    single = np.array([eigenvalues(benchmark_coeffs, v, characteristic=False).eigenvalues[0] for v in speeds])
    # Same matrices, same LAPACK routine: agreement to round-off (in practice bit for bit).
    np.testing.assert_allclose(batched, single, rtol=0, atol=1e-13)


def test_characteristic_polynomial_is_the_determinant(benchmark_coeffs):
    P = characteristic_polynomial(benchmark_coeffs)
    assert np.all(P[(np.add.outer(np.arange(5), np.arange(5)) % 2) == 1] == 0.0)
    rng = np.random.default_rng(20070901)
    for s, v in zip(rng.normal(size=5) + 1j * rng.normal(size=5), rng.uniform(0, 10, size=5)):
        A = benchmark_coeffs.M * s**2 + v * benchmark_coeffs.C1 * s + benchmark_coeffs.g * benchmark_coeffs.K0 + v**2 * benchmark_coeffs.K2
        p = sum(P[i, j] * s**i * v**j for i in range(5) for j in range(5))
        # Two evaluations of the same sums of products: agreement to round-off of the terms.
        assert p == pytest.approx(np.linalg.det(A), rel=1e-12, abs=1e-9)


def test_singular_mass_matrix_is_a_parameter_error(simplified_parameters):
    from bicycle_mb import ParameterError, benchmark_coefficients
    from types import SimpleNamespace

    # Massless front assembly and zero trail: nothing resists steer accelerations.  Such a
    # parameter set is refused on construction; eigen checks again for coefficients made
    # without it (here from the bare values).
    changes = dict(c=0.0, mF=0.0, IFxx=0.0, IFyy=0.0)
    with pytest.raises(ParameterError, match="mass matrix M .* is not positive definite"):
        simplified_parameters.replace(**changes)
    coeffs = benchmark_coefficients(SimpleNamespace(**(simplified_parameters.as_dict() | changes)))
    with pytest.raises(ParameterError, match="mass matrix M .* is singular"):
        eigenvalues(coeffs, [0.0, 1.0])
    with pytest.raises(ParameterError, match="singular"):
        characteristic_speeds(coeffs)


def test_characteristic_speeds_are_brentq_roots_to_full_precision():
    """The weave and capsize speeds are refined without scipy.optimize (issue 17: the light commands'
    start-up): on every shipped bicycle they are the roots scipy's brentq finds at rtol = 4 eps, to
    that tolerance, whatever the bracket (two sweeps of different spacing give the same double)."""
    from scipy.optimize import brentq

    from bicycle_mb.linear import eigen

    calls = []
    real = eigen._refine

    def both(f, a, b):
        mine = real(f, a, b)
        fa, fb = f(a), f(b)
        if mine is not None and fa != 0.0 and fb != 0.0:
            calls.append((mine, brentq(f, a, b, xtol=np.finfo(float).tiny, rtol=4 * np.finfo(float).eps)))
        return mine

    eigen._refine = both
    try:
        for path in sorted(p for p in (Path(__file__).resolve().parent.parent / "models").iterdir()
                           if p.suffix in (".toml", ".txt")):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                coeffs = benchmark_coefficients(load_model(path).frozen)  # a leaning rider's hip locked
            wide, narrow = characteristic_speeds(coeffs, 0.0, 10.0), characteristic_speeds(coeffs, 0.0, 10.0, n=37)
            assert (wide.weave_speed, wide.capsize_speed) == (narrow.weave_speed, narrow.capsize_speed), path.name
    finally:
        eigen._refine = real
    assert len(calls) >= 16
    for mine, ref in calls:
        assert abs(mine - ref) <= 4 * np.finfo(float).eps * abs(ref)
