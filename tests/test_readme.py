"""The numbers the README quotes are what the programs print now (scripts/readme_numbers.py), and the
check can fail: a README with one number changed by more than its printing explains is caught."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def script():
    spec = importlib.util.spec_from_file_location("readme_numbers", ROOT / "scripts" / "readme_numbers.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("check", ["columns", "verify", "verify-models", "eig", "falls"])
def test_the_readme_quotes_what_the_programs_print(script, check):
    result = script.check_readme([check])
    assert result.compared > 0
    assert result.problems == []


def test_the_tolerance_is_half_a_unit_in_the_last_printed_digit(script):
    assert script.tolerance("45.7") == pytest.approx(0.05, rel=1e-12)
    assert script.tolerance("3.681e-12") == pytest.approx(0.5e-15, rel=1e-12)
    assert script.tolerance("1.0e-13") == pytest.approx(0.5e-14, rel=1e-12)
    assert script.tolerance("6") == pytest.approx(0.5, rel=1e-12)


@pytest.mark.parametrize("check, old, new", [
    ("falls", "`slow_capsize`: 7 m/s; it falls at 45.7 s.", "`slow_capsize`: 7 m/s; it falls at 47 s."),
    ("falls", "it falls at 2.3 s", "it falls at 2.4 s"),
    # an exact figure changed in its last printed digit
    ("verify", "small_deviation_modes: scaled differences by perturbation (0.001: 3.67e-08",
     "small_deviation_modes: scaled differences by perturbation (0.001: 3.68e-08"),
    ("verify", "small_deviation_linear                 < 2e-8   > 7.7    2.6e-03",
     "small_deviation_linear                 < 2e-8   > 7.7    2.7e-03"),
    # a round-off bound the program exceeds (its value is about 2e-15 to 3e-15: a bound of 1e-15 is wrong)
    ("verify", "linearization_constant_energy         < 5e-15  > 14.3", "linearization_constant_energy         < 1e-15  > 14.3"),
    ("verify", "linearization_constant_energy         < 5e-15  > 14.3", "linearization_constant_energy         < 5e-15  > 15.0"),
    # a round-off figure quoted as an exact number: refused, whatever its value
    ("verify", "linearization_constant_energy         < 5e-15", "linearization_constant_energy       2.089e-15"),
    # an exact figure quoted as a bound: refused
    ("verify", "small_deviation_linear                 < 2e-8   > 7.7    2.6e-03",
     "small_deviation_linear                 < 2e-8   > 7.7   < 3e-03"),
    ("verify-models", "The worst coefficient errors are < 1e-14", "The worst coefficient errors are < 1e-15"),
    ("verify-models", "the small-deviation runs agree to > 6.5 digits", "the small-deviation runs agree to > 7.5 digits"),
    # eigenvalues and speeds: a change in the 12th digit, some 100 times the derived round-off allowance
    # (about 1e-13 to 5e-13 here), is caught; the 15th digit is round-off and not held
    ("eig", "-0.322866429004085", "-0.322866429104085"),
    ("eig", "4.2923825363410995 m/s (weave", "4.2923825364410995 m/s (weave"),
    ("eig", "capsize speed v_c:     none in the searched range", "capsize speed v_c:     5.9 m/s"),
    ("columns", "| `lean_rate` | rad/s |", "| `lean_rate` | deg/s |"),
], ids=["fall-time", "fall-time-push", "verify-exact-digit", "verify-threshold", "verify-bound-exceeded",
        "verify-digits-bound", "verify-round-off-quoted-exactly", "verify-exact-quoted-as-bound",
        "verify-models-bound", "verify-models-digits", "eig-12th-digit", "eig-weave-speed", "eig-sentence", "columns"])
def test_a_changed_number_is_caught(script, check, old, new):
    text = script.README.read_text()
    assert old in text
    result = script.check_readme([check], text.replace(old, new, 1))
    assert result.problems, f"{old!r} -> {new!r} not caught"


def test_the_round_off_allowances_are_derived_and_small(script):
    """The eigenvalues' allowance is LAPACK's first-order bound (eps ||A|| kappa, times the factor for
    forming A): positive, far below the 1e-11 a wrong 12th digit makes, and at least the round-off of
    the eigensolver itself, which the two triangular forms of the same matrix show (A and its transpose
    have the same eigenvalues; LAPACK's answers for them differ by round-off only)."""
    import numpy as np

    from bicycle_mb.linear.analytic import benchmark_coefficients
    from bicycle_mb.model.parameters import benchmark_parameters

    coeffs = benchmark_coefficients(benchmark_parameters())
    for v in (0.5, 4.0, 5.0, 6.0, 9.0):
        values, allowances = script.eigenvalue_allowances(coeffs, v)
        assert np.all(allowances > 0) and np.all(allowances < 1e-11)
        transposed = np.linalg.eigvals(coeffs.state_matrix(v).T)
        for z, a in zip(values, allowances):
            assert np.min(np.abs(transposed - z)) <= a
    dv, dim = script.speed_allowance(coeffs, 4.2923825363410995, 3.435033848661434j)
    assert 0 < dv < 1e-11 and 0 < dim < 1e-11


def test_a_scenario_comment_that_drifted_is_caught(script, tmp_path, monkeypatch):
    """The scenario files' "falls at T s" comments are checked too (the slow_capsize comment once said ~47 s)."""
    from bicycle_mb.model import shipped

    original = shipped.shipped_scenarios()["slow_capsize"]
    copy = tmp_path / "slow_capsize.toml"
    copy.write_text(original.read_text().replace("falls at 45.7 s", "falls at 47.0 s").replace(
        '"../models/meijaard2007_benchmark.toml"', f'"{ROOT / "models" / "meijaard2007_benchmark.toml"}"'))
    assert "falls at 47.0 s" in copy.read_text()
    monkeypatch.setattr(shipped, "shipped_scenarios", lambda: {"slow_capsize": copy})
    result = script.check_readme(["falls"], "")
    assert any("slow_capsize.toml comment: falls at: quoted 47.0," in p for p in result.problems)
