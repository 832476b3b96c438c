"""The scripts in scripts/ run as scripts/README.md says and write what it says (no timing assertions:
performance targets live in the benchmark's output, not in tests)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def run_script(name, *args):
    return subprocess.run([sys.executable, str(ROOT / "scripts" / name), *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=600)


@pytest.mark.parametrize("script", ["eigenvalues_vs_speed.py", "nonlinear_transient.py"])
def test_figure_scripts_write_their_png(script, tmp_path):
    out = tmp_path / "figure.png"
    proc = run_script(script, "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert out.stat().st_size > 20_000  # a real figure, not an empty canvas
    assert f"wrote {out}" in proc.stdout


def test_transient_script_reports_both_modes(tmp_path):
    proc = run_script("nonlinear_transient.py", "--out", str(tmp_path / "t.png"), "--duration", "1")
    assert proc.returncode == 0, proc.stderr
    for mode in ("constant-energy", "constant-speed"):
        assert f"{mode}: completed" in proc.stdout


def test_benchmark_json_has_the_issue_keys():
    proc = run_script("benchmark.py", "--json", "--repeat", "1")
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    for key in ("rhs", "transient", "linearize"):
        assert set(data[key]) == {"constant_energy", "constant_speed"}
        assert all(v > 0 for v in data[key].values())
    assert data["eig_sweep_1000"] > 0 and data["simulate_process"] > 0
    # The benchmark's transient holds the constraints like every run (issue 6: speed never costs accuracy).
    for details in data["transient_details"].values():
        assert details["status"] == "completed"
        assert details["max_holonomic_residual"] < 1e-10 and details["max_nonholonomic_residual"] < 1e-10
    assert abs(data["transient_details"]["constant_energy"]["energy_drift_relative"]) < 1e-9
    # Each of issue 6's targets is reported with its value and verdict (the verdict is not asserted:
    # performance lives in the benchmark, not in tests).
    assert set(data["targets"]) == {"rhs", "transient", "linearize", "eig_sweep_1000", "simulate_process",
                                    "verify_process"}
    # verify in a process that has loaded the kernels is part of the whole verify process.
    assert 0 < data["verify"] < data["verify_process"]
    for item in data["targets"].values():
        assert item["target_s"] > 0 and item["worst_median_s"] > 0 and isinstance(item["met"], bool)
