"""The finite-difference linearizer against the analytic Appendix A coefficients."""

from pathlib import Path

import numpy as np
import pytest

from bicycle_mb import benchmark_coefficients
from bicycle_mb.model.dynamics import MODES, Bicycle
from bicycle_mb.linear.linearize import MATRIX_NAMES, central_difference, linearize
from bicycle_mb.verification.verify import relative_errors

MODELS = Path(__file__).resolve().parent.parent / "models"
# Every shipped bicycle: the two benchmarks and the measured BicycleParameters bicycles.
MODEL_FILES = sorted(p.name for p in MODELS.iterdir() if p.suffix in (".toml", ".txt"))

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
def test_error_estimate_is_small_and_nonzero(bike, mode):
    lin = linearize(bike, speed=5.0, mode=mode)
    ref = benchmark_coefficients(bike.parameters)
    for name in MATRIX_NAMES:
        est = lin.error_estimate[name]
        scale = np.max(np.abs(getattr(ref, name)))
        # An estimate of an error at the 1e-14 level: positive (round-off is never zero), and below the
        # target where the coefficients meet it.
        assert np.all(est > 0) and est.max() <= TARGET * scale, (name, est)


def test_speed_independence():
    """C1, K0 and K2 do not depend on the speed of the reference motion (nor on the rear-wheel
    radius relation used to set it): linearizations at 2 and 7 m/s agree to the target."""
    bike = Bicycle.from_file(MODELS / "meijaard2007_benchmark.toml")
    ref = benchmark_coefficients(bike.parameters)  # only for the scale of each entry (zeros: matrix max)
    a = linearize(bike, speed=2.0).coefficients
    b = linearize(bike, speed=7.0).coefficients
    for name in MATRIX_NAMES:
        assert relative_errors(getattr(a, name), getattr(b, name), getattr(ref, name)).max() <= TARGET


def test_plain_central_difference_converges_as_step_squared():
    """Without Richardson extrapolation the error falls by 4 per halving of the step: order 2.

    Steps 0.1 down to 0.0125 rad: the truncation error (~1e-2 .. 1e-4 relative) is far above
    round-off (~1e-14), so the observed order is clean; accept 1.9 to 2.1.
    """
    bike = Bicycle.from_file(MODELS / "meijaard2007_benchmark.toml")
    ref = benchmark_coefficients(bike.parameters)
    steps = [0.1, 0.05, 0.025, 0.0125]
    errors = []
    for h in steps:
        lin = linearize(bike, speed=5.0, step=h, levels=0)
        errors.append(max(np.max(np.abs(getattr(lin.coefficients, n) - getattr(ref, n))) for n in ("K0", "K2", "C1")))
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
    # The estimate is the last level's correction: here it removed the h^4 term, so it bounds the error.
    assert err[0] >= abs(est[0] - 3.0)


def test_linearize_rejects_zero_speed():
    bike = Bicycle.from_file(MODELS / "meijaard2007_benchmark.toml")
    with pytest.raises(ValueError, match="speed"):
        linearize(bike, speed=0.0)
