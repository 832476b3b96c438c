"""``simulate --set KEY=VALUE`` (bicycle_mb/motion/overrides.py), the output-folder policy
(bicycle_mb/cli/output_folder.py) and the ``columns`` of summary.json."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from bicycle_mb.cli import main
from bicycle_mb.errors import ScenarioError
from bicycle_mb.motion.output import LOCK_FILE, SUMMARY_FILE, TEMP_PREFIX, read_trajectory_csv
from bicycle_mb.motion.overrides import apply_overrides, parse_override
from bicycle_mb.motion.result import COLUMN_MEANINGS, COLUMN_UNITS, COLUMNS
from bicycle_mb.motion.scenario import load_scenario

ROOT = Path(__file__).resolve().parent.parent
BENCHMARK_TOML = ROOT / "models" / "meijaard2007_benchmark.toml"

BASE = f"""
model = "{BENCHMARK_TOML}"
mode = "constant-energy"
duration = 0.2
speed = 4.6

[initial]
lean_rate = 0.5

[output]
plots = false
"""


def write(tmp_path: Path, text: str = BASE, name: str = "run.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def simulate(capsys, *argv):
    code = main(["simulate", *(str(a) for a in argv)])
    out, err = capsys.readouterr()
    return code, out, err


# ------------------------------------------------------------------------------------------------
# Parsing and applying


@pytest.mark.parametrize("text, key, value", [
    ("speed=5", "speed", 5),
    ("integrator.rtol=1e-8", "integrator.rtol", 1e-8),
    ("output.plots=false", "output.plots", False),
    ("integrator.method=RK45", "integrator.method", "RK45"),            # not TOML: the bare string
    ('integrator.method="RK45"', "integrator.method", "RK45"),
    ("model=../models/x.toml", "model", "../models/x.toml"),
    ("loads.force.0.direction=[0.0, 1.0, 0.0]", "loads.force.0.direction", [0.0, 1.0, 0.0]),
    ("control.gains={lean = 80.0}", "control.gains", {"lean": 80.0}),
    ("speed = 5 ", "speed", 5),
    ("max_step=inf", "max_step", math.inf),
], ids=lambda v: str(v)[:30])
def test_values_are_toml_values(text, key, value):
    o = parse_override(text)
    assert (o.key, o.value, o.text) == (key, value, text)


@pytest.mark.parametrize("text, problem", [
    ("speed", "expected KEY=VALUE"),
    ("=5", "not a dotted scenario key"),
    ("initial..lean=1", "not a dotted scenario key"),
    ("initial.lean rate=1", "not a dotted scenario key"),
    ("speed=", "no value for speed"),
    ("speed=5\nduration = 1", "line break"),
], ids=["no-equals", "no-key", "empty-part", "space-in-key", "no-value", "newline-injection"])
def test_malformed_overrides_are_refused_naming_the_argument(text, problem):
    with pytest.raises(ScenarioError) as info:
        parse_override(text, source="s.toml")
    assert str(info.value).startswith(f"s.toml: --set {text}: ") and problem in str(info.value)


def test_applying_creates_tables_indexes_arrays_and_leaves_the_input_alone():
    data = {"speed": 4.6, "loads": {"force": [{"magnitude": 100.0}]}}
    new = apply_overrides(data, [parse_override(t) for t in
                                 ("speed=5", "loads.steer_torque_pulse.magnitude=1", "loads.force.0.magnitude=50")])
    assert new == {"speed": 5, "loads": {"force": [{"magnitude": 50}], "steer_torque_pulse": {"magnitude": 1}}}
    assert data == {"speed": 4.6, "loads": {"force": [{"magnitude": 100.0}]}}


@pytest.mark.parametrize("texts, problem", [
    (("speed=5", "speed=6"), "speed is also set by --set speed=5"),
    (("speed.x=1",), "speed = 4.6 is a value, not a table"),
    (("loads.force.1.magnitude=1",), "'1' is not an index of the array, which has 1 entry (indices 0 to 0)"),
    (("loads.force.first.magnitude=1",), "'first' is not an index"),
], ids=["twice", "through-a-value", "index-out-of-range", "index-not-a-number"])
def test_applying_refuses_impossible_paths(texts, problem):
    data = {"speed": 4.6, "loads": {"force": [{"magnitude": 100.0}]}}
    with pytest.raises(ScenarioError) as info:
        apply_overrides(data, [parse_override(t) for t in texts], source="s.toml")
    assert problem in str(info.value) and f"--set {texts[-1]}: " in str(info.value)


# ------------------------------------------------------------------------------------------------
# Validated exactly like the file


def _file_with(text: str, table: str, name: str, value: str) -> str:
    """``text`` with ``name = value`` in ``[table]``: replacing the line of that name, else added."""
    lines = text.splitlines()
    current = ""
    for i, line in enumerate(lines):
        if line.startswith("["):
            current = line.strip("[]")
        elif current == table and line.startswith(f"{name} = "):
            lines[i] = f"{name} = {value}"
            return "\n".join(lines) + "\n"
    if not table:
        return f"{name} = {value}\n" + text
    header = f"[{table}]"
    if header in lines:
        lines.insert(lines.index(header) + 1, f"{name} = {value}")
        return "\n".join(lines) + "\n"
    return text + f"\n{header}\n{name} = {value}\n"


@pytest.mark.parametrize("key, value", [
    ("speed", "fast"),
    ("speed", "1e400"),
    ("duration", "-1.0"),
    ("integrator.rtol", "1e-20"),
    ("integrator.method", '"RK46"'),
    ("output.plots", "1"),
    ("output.colour", "true"),
    ("initial.lean", "2.0"),
    ("initial.lean_rate", "[0.3]"),
    ("fall_lean", "2.0"),
    ("sped", "5"),
], ids=lambda v: str(v))
def test_a_bad_override_is_refused_as_the_same_value_in_the_file_is(tmp_path, key, value):
    """The message of ``--set KEY=VALUE`` is the file's message for the same value, with the argument named."""
    table, _, name = key.rpartition(".")
    toml_value = '"fast"' if value == "fast" else value  # a bare word is the string (module docstring)
    in_file = write(tmp_path, _file_with(BASE, table, name, toml_value), "in_file.toml")
    with pytest.raises(ScenarioError) as from_file:
        load_scenario(in_file)
    base = write(tmp_path, BASE, "in_file.toml")  # same path, so the messages name the same file
    with pytest.raises(ScenarioError) as from_set:
        load_scenario(base, overrides=[f"{key}={value}"])
    prefix = f"{base}: "
    assert str(from_set.value) == f"{prefix}--set {key}={value}: {str(from_file.value)[len(prefix):]}"


def test_a_good_override_gives_the_scenario_of_the_edited_file(tmp_path):
    edited = BASE.replace("speed = 4.6", "speed = 5.0").replace("lean_rate = 0.5", "lean_rate = 0.3") + \
        "\n[integrator]\nrtol = 1e-8\n\n[control]\nkind = \"pd\"\n[control.gains]\nlean = 60.0\nlean_rate = 0.0\n" \
        "steer = 0.0\nsteer_rate = 0.0\n"
    a = load_scenario(write(tmp_path, edited, "a.toml"))
    b = load_scenario(write(tmp_path, BASE, "b.toml"), overrides=[
        "speed=5.0", "initial.lean_rate=0.3", "integrator.rtol=1e-8", 'control={kind = "pd"}', "control.gains.lean=60",
        "control.gains.lean_rate=0", "control.gains.steer=0", "control.gains.steer_rate=0"])
    da, db = a.as_dict(), b.as_dict()
    for d in (da, db):
        del d["scenario"], d["scenario_file"], d["overrides"]
    assert da == db
    assert b.overrides == {"speed": 5.0, "initial.lean_rate": 0.3, "integrator.rtol": 1e-8,
                           "control": {"kind": "pd"}, "control.gains.lean": 60, "control.gains.lean_rate": 0,
                           "control.gains.steer": 0, "control.gains.steer_rate": 0}


def test_an_error_from_the_combination_names_every_override(tmp_path):
    # A pulse table created by --set and missing its start: the error names the override of its table.
    path = write(tmp_path)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path, overrides=["loads.steer_torque_pulse.magnitude=1", "speed=5"])
    assert str(info.value) == (f"{path}: --set loads.steer_torque_pulse.magnitude=1: "
                               "loads.steer_torque_pulse.start: missing (required)")


def test_simulate_with_overrides_runs_them_and_records_them(tmp_path, capsys):
    out = tmp_path / "out"
    code, stdout, err = simulate(capsys, write(tmp_path), "--set", "speed=5", "--set", "initial.lean_rate=0.3",
                                 "--set", "integrator.rtol=1e-8", "--set", "duration=0.1", "--out", out)
    assert code == 0, err
    assert "overrides: speed = 5, initial.lean_rate = 0.3, integrator.rtol = 1e-08, duration = 0.1" in stdout
    summary = json.loads((out / SUMMARY_FILE).read_text())
    assert summary["scenario"]["overrides"] == {"speed": 5, "initial.lean_rate": 0.3, "integrator.rtol": 1e-8,
                                                "duration": 0.1}
    assert summary["scenario"]["speed"] == 5.0 and summary["scenario"]["integrator"]["rtol"] == 1e-8
    rows = read_trajectory_csv(out / "trajectory.csv")
    assert rows["t"][-1] == 0.1 and rows["lean_rate"][0] == 0.3
    assert rows["speed"][0] == pytest.approx(5.0, rel=1e-12)  # upright: the rear contact's speed is v


@pytest.mark.parametrize("argument, shown", [
    ("speed=fast", "--set speed=fast: speed = 'fast': must be a number"),
    ("integrator.rtol=1e-20", "--set integrator.rtol=1e-20: integrator.rtol = 1e-20: must be"),
    ("initial.lean_rate", "argument --set: expected KEY=VALUE, got 'initial.lean_rate': write --set "
                          "initial.lean_rate=VALUE"),
    ("control.gains.lean=80", "--set control.gains.lean=80: control.kind: missing or unknown"),
], ids=["type", "range", "syntax", "incomplete-table"])
def test_simulate_refuses_a_bad_override_with_exit_2_before_running(tmp_path, capsys, argument, shown):
    out = tmp_path / "out"
    code, stdout, err = simulate(capsys, write(tmp_path), "--set", argument, "--out", out)
    assert code == 2 and stdout == ""
    assert "bicycle-mb" in err and "error: " in err and shown in err and "Traceback" not in err
    assert not out.exists()


# ------------------------------------------------------------------------------------------------
# Output folders


def test_a_folder_of_other_files_is_refused_unless_overwrite(tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    code, _, err = simulate(capsys, write(tmp_path), "--out", out)
    assert code == 2
    assert f"output folder --out = {str(out)!r} is not empty and holds no earlier run of this scenario" in err
    assert "1 other entry (notes.txt)" in err and "--overwrite" in err and "another --out" in err
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]  # nothing written, the lock removed
    code, _, _ = simulate(capsys, write(tmp_path), "--out", out, "--overwrite")
    assert code == 0
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt", SUMMARY_FILE, "trajectory.csv"]
    assert (out / "notes.txt").read_text() == "mine"
    # Now it holds a run of this scenario: accepted without --overwrite, notes kept.
    assert simulate(capsys, write(tmp_path), "--out", out)[0] == 0
    assert (out / "notes.txt").read_text() == "mine"


def test_another_scenarios_run_is_refused_and_overwrite_removes_its_stale_files(tmp_path, capsys):
    out = tmp_path / "out"
    first = write(tmp_path, BASE.replace("plots = false", "plots = true"), "first.toml")
    assert simulate(capsys, first, "--out", out)[0] == 0
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert pngs  # the first run drew its figures
    second = write(tmp_path, BASE, "second.toml")
    code, _, err = simulate(capsys, second, "--out", out)
    assert code == 2
    assert f"an earlier run of another scenario, {first.resolve()} (" in err and "trajectory.csv" in err
    assert simulate(capsys, second, "--out", out, "--overwrite")[0] == 0
    assert sorted(p.name for p in out.iterdir()) == [SUMMARY_FILE, "trajectory.csv"]  # no stale figure
    assert json.loads((out / SUMMARY_FILE).read_text())["scenario"]["scenario_file"] == str(second.resolve())


def test_the_same_scenario_under_another_spelling_is_the_same(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "sub").mkdir()
    path = write(tmp_path / "sub")
    out = tmp_path / "out"
    assert simulate(capsys, path, "--out", out)[0] == 0
    assert simulate(capsys, "sub/../sub/run.toml", "--out", out, "--set", "speed=4")[0] == 0  # overrides too


def test_a_lock_or_temporary_leftovers_do_not_count_as_content(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / LOCK_FILE).write_text("")
    (out / f"{TEMP_PREFIX}123-trajectory.csv").write_text("half")
    assert simulate(capsys, write(tmp_path), "--out", out)[0] == 0
    assert sorted(p.name for p in out.iterdir()) == [SUMMARY_FILE, "trajectory.csv"]


def test_a_summary_that_is_not_ours_is_other_content(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / SUMMARY_FILE).write_text('{"hello": 1}')
    code, _, err = simulate(capsys, write(tmp_path), "--out", out)
    assert code == 2 and "1 other entry (summary.json)" in err


# ------------------------------------------------------------------------------------------------
# Columns


def test_the_summary_gives_every_columns_unit_and_meaning(tmp_path, capsys):
    out = tmp_path / "out"
    assert simulate(capsys, write(tmp_path), "--out", out)[0] == 0
    summary = json.loads((out / SUMMARY_FILE).read_text())
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert list(summary["columns"]) == header == list(COLUMNS)
    for name, entry in summary["columns"].items():
        assert entry == {"unit": COLUMN_UNITS[name], "meaning": COLUMN_MEANINGS[name]}
        assert entry["meaning"] and "\n" not in entry["meaning"] and "|" not in entry["meaning"], name
    assert summary["columns"]["lean_rate"]["unit"] == "rad/s" and summary["columns"]["applied_work"]["unit"] == "J"
