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
    ("verify", "small_deviation_linear              2.205e-09    8.66", "small_deviation_linear              2.215e-09    8.66"),
    ("eig", "-0.322866429004085", "-0.322866429004095"),  # one unit in the 15th digit
    ("eig", "capsize speed v_c:     none in the searched range", "capsize speed v_c:     5.9 m/s"),
    ("columns", "| `lean_rate` | rad/s |", "| `lean_rate` | deg/s |"),
], ids=["fall-time", "fall-time-push", "verify-digit", "eig-last-digit", "eig-sentence", "columns"])
def test_a_changed_number_is_caught(script, check, old, new):
    text = script.README.read_text()
    assert old in text
    result = script.check_readme([check], text.replace(old, new, 1))
    assert result.problems, f"{old!r} -> {new!r} not caught"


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
