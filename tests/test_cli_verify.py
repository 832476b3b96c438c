"""The `linearize` and `verify` commands, run as a user runs them.

CI runs `bicycle-mb verify` on both shipped benchmark files through these tests.
"""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from bicycle_mb.cli import main

ROOT = Path(__file__).resolve().parent.parent
BENCHMARK_FILES = ["models/meijaard2007_benchmark.toml", "models/meijaard2007_simplified.toml"]


def run(*args):
    return subprocess.run([sys.executable, "-m", "bicycle_mb", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=600)


@pytest.mark.parametrize("model", BENCHMARK_FILES)
def test_verify_passes_on_shipped_benchmarks(model):
    proc = run("verify", model, "--json")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    data = json.loads(proc.stdout)
    assert data["passed"] is True
    by_name = {c["name"]: c for c in data["checks"]}
    # Issue 5: every coefficient to 13 digits or more, both modes and against each other.
    for name in ("linearization_constant_energy", "linearization_constant_speed", "modes"):
        assert by_name[name]["digits"] >= 13, by_name[name]
    # The small-deviation differences fall as the perturbation squared (fitted order within 0.2 of 2).
    for name in ("small_deviation_modes", "small_deviation_linear"):
        assert abs(by_name[name]["details"]["order"] - 2.0) < 0.2
    # Basu-Mandal et al.'s Table 1 applies to the benchmark bicycle only; elsewhere it is reported as
    # not applicable (passed null), never as a pass.
    ref = by_name["nonlinear_reference"]
    if "simplified" in model:
        assert ref["passed"] is None and ref["details"]["applicable"] is False and ref["worst"] is None
        assert data["not_applicable"] == ["nonlinear_reference"]
    else:
        assert ref["passed"] is True and data["not_applicable"] == []
    for name in ("paths_agree", "energy_large_motion", "constraints_large_motion", "outputs"):
        assert by_name[name]["passed"] is True and by_name[name]["worst"] <= by_name[name]["threshold"]


def test_verify_default_is_embedded_benchmark_with_table_and_report(tmp_path):
    proc = run("verify", "--report", str(tmp_path / "report"))
    assert proc.returncode == 0, proc.stderr
    assert "PASSED" in proc.stdout and "threshold" in proc.stdout and "paths_agree" in proc.stdout
    assert "meijaard2007_benchmark" in proc.stdout
    assert (tmp_path / "report" / "report.md").is_file()


def test_verify_bad_model_is_a_clear_error(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text((ROOT / "models/meijaard2007_benchmark.toml").read_text().replace("mB = 85.0", "mB = -85.0"))
    proc = run("verify", str(bad))
    assert proc.returncode == 2
    assert "bad.toml" in proc.stderr and "mB" in proc.stderr and "-85.0" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_linearize_json(capsys):
    assert main(["linearize", str(ROOT / BENCHMARK_FILES[0]), "--json", "--mode", "constant-energy"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data) >= {"model", "mode", "M", "C1", "K0", "K2", "error_estimate"}
    assert data["mode"] == "constant-energy"
    # Published M[0][0] = 80.81722 (reference); the linearization reproduces it to ~1e-15 relative.
    assert data["M"][0][0] == pytest.approx(80.81722, rel=1e-13)
    assert len(data["error_estimate"]["K2"]) == 2 and len(data["error_estimate"]["K2"][0]) == 2


def test_linearize_rejects_bad_speed(capsys):
    assert main(["linearize", str(ROOT / BENCHMARK_FILES[0]), "--speed", "-1"]) == 2
    assert "--speed" in capsys.readouterr().err


def test_linearize_at_zero_speed_reports_its_check(capsys):
    """v = 0 is a valid reference motion: C1 and K2 come from the reference speed, and the state
    matrix at rest (its damping block zero) is checked against the assembled one."""
    assert main(["linearize", str(ROOT / BENCHMARK_FILES[0]), "--speed", "0", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["speed"] == 0.0 and data["speed_check"]["passed"]
    assert data["reference_speed"] == pytest.approx(2 * (9.81 * 1.02) ** 0.5, rel=1e-15)
    assert main(["linearize", str(ROOT / BENCHMARK_FILES[0]), "--speed", "0.001"]) == 0
    out = capsys.readouterr().out
    assert "extracted at v_r = 6.32652 m/s" in out and "(consistent)" in out


@pytest.mark.parametrize("speed", ["nan", "inf"])
def test_linearize_rejects_non_finite_speed(capsys, speed):
    assert main(["linearize", str(ROOT / BENCHMARK_FILES[0]), "--speed", speed]) == 2
    err = capsys.readouterr().err
    assert "--speed" in err and "Traceback" not in err
