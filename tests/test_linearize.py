"""The finite-difference linearizer against the analytic Appendix A coefficients, and its error bound."""

import warnings
from pathlib import Path

import numpy as np
import pytest

import bicycle_mb.linear.linearize as linearize_module
from bicycle_mb import LinearCoefficients, benchmark_coefficients
from bicycle_mb.linear.bound_check import bound_ratios, extended_coefficients
from bicycle_mb.linear.linearize import MATRIX_NAMES, central_difference, linearize
from bicycle_mb.model.dynamics import MODES, Bicycle
from bicycle_mb.model.parameters import load_model
from bicycle_mb.model.random_bicycles import random_parameters
from bicycle_mb.model.reduced_ode import ReducedODE
from bicycle_mb.verification.verify import relative_errors

MODELS = Path(__file__).resolve().parent.parent / "models"
# Every shipped bicycle: the two benchmarks and the measured BicycleParameters bicycles.


def _appendix_a_models() -> list[str]:
    """The shipped files Appendix A describes (not the leaning riders, whose hip adds a coordinate:
    tests/test_rider_lean.py checks those against BicycleParameters)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return [name for name in sorted(p.name for p in MODELS.iterdir() if p.suffix in (".toml", ".txt"))
                if load_model(MODELS / name).is_whipple]


MODEL_FILES = _appendix_a_models()

# Issue target: every nonzero coefficient to 1e-13 relative, zero ones below 1e-13 of their matrix's
# largest entry.  Measured worst: 3.8e-15 (benchmark), 1.6e-14 (simplified), 2e-15 to 4.5e-15 (the
# measured bicycles).
TARGET = 1e-13


@pytest.fixture(scope="module", params=MODEL_FILES)
def bike(request):
    return Bicycle.from_file(MODELS / request.param)


@pytest.mark.parametrize("mode", MODES)
def test_coefficients_match_appendix_a(bike, mode):
    lin = linearize(bike, speed=5.0, mode=mode)
    ref = benchmark_coefficients(bike.parameters)
    for name in MATRIX_NAMES:
        err = relative_errors(getattr(lin.coefficients, name), getattr(ref, name))
        assert err.max() <= TARGET, (name, err)


@pytest.mark.parametrize("mode", MODES)
def test_error_bound_holds_and_meets_the_target(bike, mode):
    """Every entry's error against Appendix A (in extended precision, so that the reference's own
    rounding, bound_check.reference_rounding, is ~1e-17 relative) is within its bound, and the bound
    itself certifies the issue's target: below 1e-13 of the matrix's largest entry."""
    lin = linearize(bike, speed=5.0, mode=mode)
    ref = extended_coefficients(bike.parameters)
    for name in MATRIX_NAMES:
        assert np.all(bound_ratios(lin.coefficients, lin.error_estimate, ref, name) <= 1.0), name
        scale = float(np.max(np.abs(getattr(benchmark_coefficients(bike.parameters), name))))
        assert lin.error_estimate[name].max() <= TARGET * scale, (name, lin.error_estimate[name])


# Random valid bicycles for the bound: 40 seeded perturbations of Table 1 (spread 0.3), both modes,
# each at its own asked speed (log-uniform 1e-3 .. 20 m/s; every fourth at 0).  The longer sweep
# (scripts/linearizer_bound_sweep.py) runs 200 bicycles at 5 speeds.
RANDOM_BICYCLES = 40


@pytest.fixture(scope="module")
def random_linearizations():
    rng = np.random.default_rng(20240611)
    out = []
    for i in range(RANDOM_BICYCLES):
        params = random_parameters(rng, name=f"random_{i}")
        speed = 0.0 if i % 4 == 0 else float(10 ** rng.uniform(-3, np.log10(20)))
        bike = Bicycle(params)
        ref = extended_coefficients(params)
        out.extend((linearize(bike, speed=speed, mode=mode), ref) for mode in MODES)
    return out


def test_error_bound_holds_on_random_bicycles(random_linearizations):
    """The bound holds on every entry of every random bicycle, and is informative: the median ratio
    of error to bound is above 1e-3.  (The bound's parts, derived in bicycle_mb.linear.linearize and
    bicycle_mb.linear.finite_difference, are each a few times the typical error: the noise term about 8
    standard deviations, the triangle inequalities of the propagation and the model-evaluation term
    a few times more, so the median ratio is of order 1e-2; below 1e-3 one of them would have grown
    tenfold and the bound would say little.)"""
    ratios = []
    for lin, ref in random_linearizations:
        for name in MATRIX_NAMES:
            r = bound_ratios(lin.coefficients, lin.error_estimate, ref, name)
            assert np.all(r <= 1.0), (lin.model, lin.mode, name, r)
            ratios.extend(r.ravel())
    assert np.median(ratios) > 1e-3


def test_speed_check_passes_on_random_bicycles(random_linearizations):
    """At each asked speed the state matrix linearized there agrees with the one assembled from
    M, C1, K0, K2 within the sum of their bounds, and with the analytic one within its own bound plus
    the rounding of the analytic state matrix formed in double precision (16 eps of each row's
    largest entry: a 2x2 inverse and a 2x2 product)."""
    eps = np.finfo(float).eps
    for lin, ref in random_linearizations:
        check = lin.speed_check
        assert check.passed, (lin.model, lin.mode, check.speed, check.ratio)
        analytic = LinearCoefficients(**{n: np.asarray(getattr(ref, n), dtype=float) for n in MATRIX_NAMES},
                                      g=float(ref.g)).state_matrix(check.speed)
        rounding = 16 * eps * np.max(np.abs(analytic), axis=1, keepdims=True)
        assert np.all(np.abs(check.state_matrix - analytic) <= check.bound + rounding), (lin.model, check.speed)


def test_coefficients_do_not_depend_on_the_asked_speed():
    """C1 and K2 are extracted at the reference speed whatever speed is asked (issue 11): at 1 mm/s
    they are as accurate as at 5 m/s (before, K2 lost digits as 1/v^2: 1.8e-10 of its largest entry at 1 mm/s on this bicycle)."""
    bike = Bicycle.from_file(MODELS / "meijaard2007_benchmark.toml")
    ref = benchmark_coefficients(bike.parameters)
    for v in (0.0, 1e-3, 0.1, 5.0, 50.0):
        lin = linearize(bike, speed=v)
        assert lin.reference_speed == pytest.approx(2 * np.sqrt(9.81 * 1.02), rel=1e-15)
        assert lin.speed_check.passed, (v, lin.speed_check.ratio)
        for name in MATRIX_NAMES:
            assert relative_errors(getattr(lin.coefficients, name), getattr(ref, name)).max() <= TARGET, (v, name)


class _SpeedCubedODE(ReducedODE):
    """A deliberately broken model: an extra steer acceleration of 1e-6 v^3 lean (1/s^2 per rad, v in
    m/s), which the linear form M q'' + v C1 q' + (g K0 + v^2 K2) q = f cannot hold."""

    def __call__(self, t, y):
        ydot = super().__call__(t, y)
        v = -self.rear_wheel_rate * self.bicycle.parameters.rR
        ydot[self.index["steer_rate"]] += 1e-6 * v**3 * y[self.index["lean"]]
        return ydot


def test_speed_check_catches_a_model_not_of_the_linear_form(monkeypatch):
    """The v^3 term is absorbed into K2 at the reference speed v_r = 6.3 m/s, so at 1 m/s the direct
    and assembled state matrices differ by 1e-6 |v^3 - v^2 v_r| = 5.3e-6 1/s^2.  The tolerance is the
    sum of their bounds: a few 1e-12 of the entries (~10 1/s^2; the assembled one carries the
    coefficients' bounds through |M^-1|, g K0 and v^2 K2), about 5e-11 1/s^2.  The ratio, about 1e5,
    is far above 1 (asserted: above 1e4) and the check fails.  At v = 0 the term vanishes: it passes."""
    monkeypatch.setattr(linearize_module, "ReducedODE", _SpeedCubedODE)
    bike = Bicycle.from_file(MODELS / "meijaard2007_benchmark.toml")
    broken = linearize(bike, speed=1.0)
    assert not broken.speed_check.passed and broken.speed_check.ratio > 1e4
    assert linearize(bike, speed=0.0).speed_check.passed


def test_zero_speed_checks_that_the_damping_vanishes():
    """At v = 0 the asked state matrix's rate block is v C1 = 0: its entries are within their bounds
    of zero."""
    bike = Bicycle.from_file(MODELS / "meijaard2007_benchmark.toml")
    check = linearize(bike, speed=0.0).speed_check
    assert check.passed
    assert np.all(np.abs(check.state_matrix[2:4, 2:4]) <= check.bound[2:4, 2:4])


def test_plain_central_difference_converges_as_step_squared():
    """Without Richardson extrapolation the error falls by 4 per halving of the step: order 2.

    Steps 0.1 down to 0.0125 rad: the truncation error (~1e-2 .. 1e-4 relative) is far above
    round-off (~1e-14), so the observed order is clean; accept 1.9 to 2.1.  The bound covers it.
    """
    bike = Bicycle.from_file(MODELS / "meijaard2007_benchmark.toml")
    ref = benchmark_coefficients(bike.parameters)
    steps = [0.1, 0.05, 0.025, 0.0125]
    errors = []
    for h in steps:
        lin = linearize(bike, speed=5.0, step=h, levels=0)
        errors.append(max(np.max(np.abs(getattr(lin.coefficients, n) - getattr(ref, n))) for n in ("K0", "K2", "C1")))
        for name in MATRIX_NAMES:
            assert np.all(np.abs(getattr(lin.coefficients, name) - getattr(ref, name)) <= lin.error_estimate[name])
    orders = np.diff(np.log(errors)) / np.diff(np.log(steps))
    assert np.all((orders > 1.9) & (orders < 2.1)), orders


def test_richardson_reaches_roundoff():
    """With extrapolation the error drops from O(h^2) to round-off: each added level helps until the
    1e-13 target is met (levels 1 .. 4: measured 1e-6, 8e-11, 1e-14, 1e-14)."""
    bike = Bicycle.from_file(MODELS / "meijaard2007_benchmark.toml")
    ref = benchmark_coefficients(bike.parameters)
    worst = []
    for levels in (1, 2, 4):
        lin = linearize(bike, speed=5.0, levels=levels)
        worst.append(max(relative_errors(getattr(lin.coefficients, n), getattr(ref, n)).max() for n in MATRIX_NAMES))
    assert worst[0] > worst[1] > worst[2]
    assert worst[2] <= TARGET


def test_central_difference_exact_for_odd_polynomial():
    # f(h) = 3h + 5h^3 - 2h^5: derivative 3 at 0; 2 levels remove the h^2 and h^4 terms exactly.
    est, err = central_difference(lambda h: np.array([3 * h + 5 * h**3 - 2 * h**5]), 0.5, 2)
    assert abs(est[0] - 3.0) < 1e-13  # a few ulps of 3 after the extrapolation's cancellations
    assert err[0] >= abs(est[0] - 3.0)


@pytest.mark.parametrize("kwargs", [dict(speed=-1.0), dict(speed=float("nan")), dict(speed=float("inf")),
                                    dict(step=0.0), dict(levels=-1)],
                         ids=["negative-speed", "nan-speed", "infinite-speed", "zero-step", "negative-levels"])
def test_linearize_rejects_bad_arguments(kwargs):
    bike = Bicycle.from_file(MODELS / "meijaard2007_benchmark.toml")
    with pytest.raises(ValueError):
        linearize(bike, **kwargs)
