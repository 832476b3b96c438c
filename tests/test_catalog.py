"""Shipped models and scenarios by name (``bicycle-mb models``, ``scenarios``, MODEL optional, scenario
names) and the package data that carries them into a regular (non-editable) install."""

from __future__ import annotations

import json
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

from bicycle_mb import benchmark_coefficients, load_model
from bicycle_mb.cli import main
from bicycle_mb.model.parameters import benchmark_parameters
from bicycle_mb.model.shipped import find_model, find_scenario, shipped_models, shipped_scenarios

ROOT = Path(__file__).resolve().parent.parent


def run(capsys, *argv) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_shipped_lists_are_the_repository_folders():
    assert shipped_models() == {p.stem: p for p in sorted((ROOT / "models").iterdir()) if p.suffix in (".toml", ".txt")}
    assert shipped_scenarios() == {p.stem: p for p in sorted((ROOT / "scenarios").glob("*.toml"))}


@pytest.mark.parametrize("text, expected", [
    ("meijaard2007_simplified", "models/meijaard2007_simplified.toml"),
    ("meijaard2007_simplified.toml", "models/meijaard2007_simplified.toml"),
    ("FisherBenchmark", "models/FisherBenchmark.txt"),
    ("models/FisherBenchmark.txt", "models/FisherBenchmark.txt"),
], ids=["name", "name.toml", "txt name", "path"])
def test_find_model(text, expected, monkeypatch):
    monkeypatch.chdir(ROOT)
    assert find_model(text).resolve() == (ROOT / expected).resolve()


def test_unknown_names_stay_as_given_so_the_reader_reports_them(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert find_model("no_such_bicycle") == Path("no_such_bicycle")
    assert find_model("sub/meijaard2007_simplified") == Path("sub/meijaard2007_simplified")  # a folder: a path
    assert find_scenario("no_such_scenario.toml") == Path("no_such_scenario.toml")


def test_a_file_in_the_working_folder_wins_over_a_shipped_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "meijaard2007_simplified.toml").write_text("")
    assert find_model("meijaard2007_simplified.toml") == Path("meijaard2007_simplified.toml")


def test_models_command_lists_embedded_and_shipped(capsys):
    code, out, err = run(capsys, "models", "--json")
    data = json.loads(out)
    names = [m["name"] for m in data["models"]]
    assert code == 0 and err == ""
    assert names[0] == "meijaard2007_benchmark (embedded)" and names[1:] == list(shipped_models())
    assert not any(m["description"].startswith("does not load") for m in data["models"])
    code, out, _ = run(capsys, "models")
    assert code == 0 and all(name in out for name in names)


def test_scenarios_command_lists_every_shipped_scenario_with_its_description(capsys):
    code, out, _ = run(capsys, "scenarios", "--json")
    data = json.loads(out)["scenarios"]
    assert code == 0 and [s["name"] for s in data] == list(shipped_scenarios())
    for s in data:
        assert s["description"] == tomllib.loads(Path(s["path"]).read_text()).get("description", "")


@pytest.mark.parametrize("command", ["analytic", "eig"])
def test_model_is_optional_and_defaults_to_the_embedded_benchmark(capsys, command):
    code, out, _ = run(capsys, command, "--json")
    assert code == 0 and json.loads(out)["model"] == benchmark_parameters().name
    code, named, _ = run(capsys, command, "meijaard2007_benchmark", "--json")
    assert code == 0 and json.loads(named)[("M" if command == "analytic" else "eigenvalues")] == \
        json.loads(out)[("M" if command == "analytic" else "eigenvalues")]


def test_analytic_by_shipped_name_equals_by_path(capsys):
    code, out, _ = run(capsys, "analytic", "meijaard2007_simplified", "--json")
    expected = benchmark_coefficients(load_model(ROOT / "models" / "meijaard2007_simplified.toml"))
    assert code == 0 and json.loads(out)["K2"] == expected.K2.tolist()


def test_evaluate_and_linearize_default_to_the_embedded_benchmark(capsys):
    code, out, _ = run(capsys, "evaluate", "--lean", "0", "--steer", "0", "--lean-rate", "0", "--steer-rate", "0",
                       "--rear-wheel-rate", "-15", "--json")
    assert code == 0 and json.loads(out)["mode"] == "constant-energy"
    code, out, _ = run(capsys, "linearize", "--json")
    assert code == 0 and json.loads(out)["model"] == benchmark_parameters().name


def test_simulate_takes_a_shipped_scenario_name(capsys, tmp_path):
    code, out, err = run(capsys, "simulate", "steer_torque_pulse", "--out", str(tmp_path / "run"), "--json")
    assert code == 0, err
    summary = json.loads(out)
    assert summary["status"] == "completed" and (tmp_path / "run" / "summary.json").is_file()


def test_an_unknown_scenario_name_is_a_clear_error(capsys):
    code, out, err = run(capsys, "simulate", "no_such_scenario")
    assert code == 2 and out == "" and err.startswith("bicycle-mb: error: ") and "no_such_scenario" in err


def test_pyproject_packages_every_subpackage_and_maps_the_data_folders():
    """A regular install must carry every subpackage and the shipped files: setuptools only ships the
    packages listed, so a new subpackage missing from the list would be absent from a wheel."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(config["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "bicycle_mb").rglob("__init__.py")}
    assert found <= listed, sorted(found - listed)
    for package, folder in config["package-dir"].items():
        assert package in listed and (ROOT / folder).is_dir(), (package, folder)


def test_a_regular_install_carries_models_and_scenarios(tmp_path):
    """Build the wheel (pip, build isolation) and use it from a folder outside the repository: the
    shipped names resolve and a shipped scenario finds its model by its relative path."""
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", str(ROOT), "-w", str(tmp_path)],
                           capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stderr
    wheel = next(tmp_path.glob("bicycle_mb-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    assert "bicycle_mb/_data/models/meijaard2007_benchmark.toml" in names
    assert any(n.endswith("licenses/LICENSE") for n in names)
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    code = ("from bicycle_mb.model.shipped import shipped_models, shipped_scenarios, models_folder;"
            "from bicycle_mb.motion.scenario import load_scenario;"
            "s = load_scenario(shipped_scenarios()['steer_torque_pulse']);"
            "print(models_folder(), len(shipped_models()), s.parameters.name)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd=tmp_path,
                         env={"PYTHONPATH": str(site), "PATH": "/usr/bin:/bin"})
    assert out.returncode == 0, out.stderr
    folder, count, model = out.stdout.split()
    assert Path(folder) == site / "bicycle_mb" / "_data" / "models"
    assert int(count) == len(shipped_models()) and model == "meijaard2007_benchmark"
