"""Valid and plausible parameter ranges: refusals name file, key, value and range; implausible
values warn and run; inside the valid ranges nothing overflows."""

from __future__ import annotations

import json
import math
import sys
import warnings
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from bicycle_mb import ParameterError, benchmark_coefficients, load_model
from bicycle_mb.errors import ParameterWarning
from bicycle_mb.model.parameter_ranges import MAX_LENGTH, MAX_MAGNITUDE, MIN_DIVISOR, PLAUSIBLE, VALID, check_range
from bicycle_mb.model.parameters import benchmark_parameters, validate

MODELS = Path(__file__).resolve().parent.parent / "models"
BENCHMARK_TOML = MODELS / "meijaard2007_benchmark.toml"
TINY = sys.float_info.min


def write_toml(tmp_path: Path, changes: dict[str, str]) -> Path:
    """The benchmark file with some values replaced by TOML text."""
    values = {k: repr(v) for k, v in benchmark_parameters().as_dict().items()} | changes
    path = tmp_path / "bike.toml"
    path.write_text("[parameters]\n" + "".join(f"{k} = {v}\n" for k, v in values.items()))
    return path


def refusal(path: Path) -> ParameterError:
    with pytest.raises(ParameterError) as info:
        load_model(path)
    assert str(info.value).startswith(f"{path}: ")
    return info.value


# ---------------------------------------------------------------------------------------------
# Representability: what the fuzz of issue 12 found


REPRESENTABILITY = {
    "TOML integer 10**400": ("mB", "1" + "0" * 400, "is too large for a double"),
    "TOML float 1e400 (read as inf)": ("IBxx", "1e400", "is not finite"),
    "subnormal 5e-324": ("rR", "5e-324", "is a subnormal double"),
    "subnormal inertia": ("IBxz", "1e-310", "is a subnormal double"),
    "nan": ("zB", "nan", "is not finite"),
    "-inf": ("xH", "-inf", "is not finite"),
}


@pytest.mark.parametrize("case", list(REPRESENTABILITY), ids=list(REPRESENTABILITY))
def test_unrepresentable_values_are_refused(tmp_path, case):
    key, text, expected = REPRESENTABILITY[case]
    error = refusal(write_toml(tmp_path, {key: text}))
    assert error.key == key and expected in str(error) and f"parameter {key} = " in str(error)


# Just outside each valid range: (key, TOML text, the range as printed).
OUTSIDE = {
    "w = 1e-300 (divides)": ("w", "1e-300", "[1e-30, 100] m"),
    "rR just below 1e-30": ("rR", "9.999999999999999e-31", "[1e-30, 100] m"),
    "rF above 100 m": ("rF", "100.00000000000001", "[1e-30, 100] m"),
    "geometry near 1e300": ("xB", "1e300", "[-100, 100] m"),
    "geometry near -1e300": ("zH", "-1e300", "[-100, 100] m"),
    "trail past 100 m": ("c", "-100.00000000000001", "[-100, 100] m"),
    "mass past 1e30": ("mB", "1.0000000000000002e30", "[0, 1e+30] kg"),
    "inertia past 1e30": ("IRyy", "1e31", "[0, 1e+30] kg m^2"),
    "product of inertia past -1e30": ("IHxz", "-1e31", "[-1e+30, 1e+30] kg m^2"),
    "gravity past 1e30": ("g", "1e31", "(0, 1e+30] m/s^2"),
    "negative moment": ("IByy", "-1e-3", "[0, 1e+30] kg m^2"),
    "steer axis horizontal": ("lam", "1.5707963267948966", "(-pi/2, pi/2) rad"),
}


@pytest.mark.parametrize("case", list(OUTSIDE), ids=list(OUTSIDE))
def test_outside_the_valid_range_is_refused(tmp_path, case):
    key, text, shown = OUTSIDE[case]
    error = refusal(write_toml(tmp_path, {key: text}))
    assert error.key == key and error.value == float(text)
    assert f"parameter {key} = {float(text)!r} " in str(error) and f"outside its valid range {shown}" in str(error)


def test_total_mass_must_reach_the_divisor_bound(tmp_path):
    # Every mass at the smallest normal double: a positive total of 9e-308 kg, below 1e-30 kg.
    tiny = repr(TINY)
    error = refusal(write_toml(tmp_path, {"mR": tiny, "mB": tiny, "mH": tiny, "mF": tiny}))
    assert "total mass mR + mB + mH + mF = " in str(error) and "is below 1e-30 kg" in str(error)


@pytest.mark.parametrize("key", sorted(VALID))
def test_range_ends(key):
    """The closed ends of each range are inside it, the next double beyond each end outside;
    an open end is outside, the next double inside."""
    valid = VALID[key]
    for end, is_open, outward in ((valid.low, valid.open_low, -math.inf), (valid.high, valid.open_high, math.inf)):
        beyond, inward = math.nextafter(end, outward), math.nextafter(end, -outward)
        if is_open:
            assert end not in valid and inward in valid, (key, end)
        else:
            assert end in valid and beyond not in valid, (key, end)
        with pytest.raises(ParameterError, match=f"parameter {key} = .* is outside its valid range"):
            check_range(key, end if is_open else beyond)
        check_range(key, inward if is_open else end)


def test_every_parameter_has_a_valid_range():
    assert set(benchmark_parameters().as_dict()) <= set(VALID)


# ---------------------------------------------------------------------------------------------
# Implausible but computable: a warning on stderr, and the numbers are computed.

IMPLAUSIBLE = {
    "1000 kg rider": ("mB", 1000.0, "[0, 500] kg"),
    "10 m wheel": ("rR", 10.0, "[0.05, 1.5] m"),
    "5 m wheel base": ("w", 5.0, "[0.3, 3] m"),
    "heavy front wheel": ("mF", 80.0, "[0, 50] kg"),
    "mass centre 8 m up": ("zB", -8.0, "[-5, 5] m"),
    "gravity of 30": ("g", 30.0, "[1, 25] m/s^2"),
    "gravity of 0.5": ("g", 0.5, "[1, 25] m/s^2"),
}


@pytest.mark.parametrize("case", list(IMPLAUSIBLE), ids=list(IMPLAUSIBLE))
def test_implausible_values_warn_and_compute(tmp_path, case):
    key, value, shown = IMPLAUSIBLE[case]
    path = write_toml(tmp_path, {key: repr(value)})
    with pytest.warns(ParameterWarning) as record:
        p = load_model(path)
    (message,) = [str(w.message) for w in record]
    assert message == (f"{path}: parameter {key} = {value!r} {PLAUSIBLE[key].unit} is implausible for a bicycle "
                       f"(plausible range {shown}); computing with it anyway")
    assert getattr(p, key) == value
    coeffs = benchmark_coefficients(p)
    assert all(np.all(np.isfinite(getattr(coeffs, m))) for m in ("M", "C1", "K0", "K2"))


def test_plausible_ranges_lie_inside_the_valid_ones():
    for key, plausible in PLAUSIBLE.items():
        assert plausible.low in VALID[key] and plausible.high in VALID[key], key


# ---------------------------------------------------------------------------------------------
# Inside the valid ranges nothing overflows (the claim of parameter_ranges' docstring).


def _draw(rng, low, high, zero=True):
    """A magnitude in [low, high]: an end, zero, or log-uniform between the ends."""
    pick = rng.integers(0, 5)
    if pick == 0 and zero:
        return 0.0
    if pick == 1:
        return high
    if pick == 2:
        return low
    return float(10.0 ** rng.uniform(math.log10(low), math.log10(high)))


def _normal(x):
    return 0.0 if abs(x) < TINY else float(x)


def _random_extreme_bicycle(rng) -> dict[str, float]:
    v = {}
    for k in ("c", "xB", "zB", "xH", "zH"):
        v[k] = float(rng.choice([-1.0, 1.0])) * _draw(rng, TINY, MAX_LENGTH)
    for k in ("w", "rR", "rF"):
        v[k] = _draw(rng, MIN_DIVISOR, MAX_LENGTH, zero=False)
    for k in ("mR", "mB", "mH", "mF"):
        v[k] = _draw(rng, TINY, MAX_MAGNITUDE)
    v["g"] = _draw(rng, TINY, MAX_MAGNITUDE, zero=False)  # (g > 0: its range is open at zero)
    v["lam"] = float(rng.choice([math.nextafter(math.pi / 2, 0.0), -math.nextafter(math.pi / 2, 0.0),
                                 rng.uniform(-1.5, 1.5)]))
    for b in "RF":  # a disc: IFyy between 0 and 2 IFxx
        v[f"I{b}xx"] = x = _draw(rng, TINY, MAX_MAGNITUDE / 2)
        v[f"I{b}yy"] = _normal(x * rng.uniform(0.0, 2.0))
    for b in "BH":  # principal moments within one scale, axes turned about y
        moments = _draw(rng, TINY, MAX_MAGNITUDE / 2) * rng.uniform(0.0, 1.0, 3)
        a = rng.uniform(0.0, math.pi)
        turn = np.array([[math.cos(a), 0.0, math.sin(a)], [0.0, 1.0, 0.0], [-math.sin(a), 0.0, math.cos(a)]])
        tensor = turn @ np.diag(moments) @ turn.T
        for name, (i, j) in (("xx", (0, 0)), ("xz", (0, 2)), ("yy", (1, 1)), ("zz", (2, 2))):
            v[f"I{b}{name}"] = _normal(tensor[i, j])
    return v


def test_no_overflow_inside_the_valid_ranges():
    """Seeded bicycles with every value at an end of its valid range, zero, or anywhere between on
    a log scale: each is either refused by a derived check (total mass, an indefinite tensor after
    round-off, M not positive definite) or gives finite coefficients, JSON output and finite
    eigenvalues of the state matrix at 0 to 100 m/s."""
    rng = np.random.default_rng(20240612)
    accepted, derived = 0, ("total mass", "not positive semi-definite", "mass matrix M")
    for _ in range(1000):
        values = _random_extreme_bicycle(rng)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ParameterWarning)
                validate(values)
        except ParameterError as exc:
            assert any(d in str(exc) for d in derived), str(exc)
            continue
        accepted += 1
        coeffs = benchmark_coefficients(SimpleNamespace(**values))
        json.dumps(coeffs.as_dict(), allow_nan=False)  # raises on inf or nan
        A = coeffs.state_matrix(np.array([0.0, 1.0, 10.0, 100.0]))
        assert np.all(np.isfinite(A)) and np.all(np.isfinite(np.linalg.eigvals(A))), values
    assert accepted >= 100  # the sweep reaches the accepted region (272 of these 1000 draws)


def test_nonlinear_model_at_the_length_bound():
    """The benchmark scaled so that its wheel base is MAX_LENGTH (inertias by the square): the
    pitch solve meets its absolute 1e-13 m tolerance at seeded lean and steer angles, as the
    round-off estimate 0.6 eps L = 1.3e-14 m behind the bound says."""
    from bicycle_mb.model.dynamics import Bicycle

    p = benchmark_parameters()
    s = MAX_LENGTH / p.w
    lengths = ("w", "c", "rR", "rF", "xB", "zB", "xH", "zH")
    scaled = {k: (v * s if k in lengths else v * s * s if k.startswith("I") else v) for k, v in p.as_dict().items()}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ParameterWarning)  # a 35 m wheel is implausible
        bike = Bicycle(p.replace(**scaled))
    rng = np.random.default_rng(5)
    for lean, steer in rng.uniform(-1.2, 1.2, (20, 2)):
        state = bike.state(lean=float(lean), steer=float(steer), lean_rate=0.1, rear_wheel_rate=-0.1)
        assert abs(bike.evaluate(state).holonomic_residual) <= 1e-13
