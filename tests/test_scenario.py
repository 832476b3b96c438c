"""Scenario files (bicycle_mb.motion.scenario) and the ``simulate`` command: validation up front, every error
naming file, key and value; the shipped scenarios; what a run writes."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import pytest

from bicycle_mb.model import dynamics
from bicycle_mb.motion import simulate
from bicycle_mb.cli import main
from bicycle_mb.errors import ScenarioError
from bicycle_mb.motion.output import read_trajectory_csv
from bicycle_mb.motion.scenario import DEFAULTS, KEYS, METHODS, MODES, load_scenario
from bicycle_mb.cli.simulate import ProgressBar

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = sorted((ROOT / "scenarios").glob("*.toml"))
BENCHMARK_TOML = ROOT / "models" / "meijaard2007_benchmark.toml"

SHORT = f"""
model = "{BENCHMARK_TOML}"
description = "short test run"
mode = "constant-energy"
duration = 0.3
speed = 4.6

[initial]
lean_rate = 0.5
"""


def write(tmp_path: Path, text: str, name: str = "scenario.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def run(capsys, *argv) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


# ------------------------------------------------------------------------------------------------
# Parsing


def test_spelled_out_names_agree_with_the_modules():
    assert MODES == dynamics.MODES
    assert METHODS == tuple(simulate.METHODS)
    for key in ("method", "rtol", "atol", "max_step", "sample_interval", "fall_lean"):
        assert DEFAULTS[key] == simulate.DEFAULTS[key], key


def test_the_shipped_scenarios(tmp_path):
    names = {p.stem for p in SCENARIOS}
    # The list: the paper's transient in both modes, the three IFToMM maneuvers, a low-speed
    # weave that falls, a slow capsize, a coast-down with drag.
    for required in ("transient_4p6_constant_speed", "transient_4p6_constant_energy",
                     "iftomm_uncontrolled_bicycle_4p0", "iftomm_uncontrolled_bicycle_4p6",
                     "iftomm_uncontrolled_bicycle_8p0", "low_speed_weave_fall", "slow_capsize", "coast_down_drag"):
        assert required in names, required
    for path in SCENARIOS:
        s = load_scenario(path)
        assert s.description and s.model.is_file(), path
    cs = load_scenario(ROOT / "scenarios" / "transient_4p6_constant_speed.toml")
    assert (cs.mode, cs.speed, cs.duration, cs.initial["lean_rate"]) == ("constant-speed", 4.6, 5.0, 0.5)
    ifto = {p: load_scenario(ROOT / "scenarios" / f"iftomm_uncontrolled_bicycle_{p}.toml") for p in ("4p0", "4p6", "8p0")}
    assert [(s.speed, s.initial["lean_rate"], s.duration) for s in ifto.values()] == [
        (4.0, 0.05, 5.0), (4.6, 0.5, 5.0), (8.0, 0.05, 5.0)]
    coast = load_scenario(ROOT / "scenarios" / "coast_down_drag.toml")
    assert coast.speed == 6.0 and coast.drag_area > 0


def test_defaults(tmp_path):
    s = load_scenario(write(tmp_path, SHORT))
    assert (s.method, s.rtol, s.atol, s.max_step) == ("LSODA", 1e-10, 1e-12, math.inf)
    assert (s.sample_interval, s.plots) == (0.01, True)
    assert s.fall_lean == 1.3962634015954636  # 80 degrees, in rad like every angle
    assert s.initial == {"lean": 0.0, "steer": 0.0, "yaw": 0.0, "lean_rate": 0.5, "steer_rate": 0.0}
    assert s.pulse is None and s.loads() == dynamics.Loads()
    assert s.name == "scenario"


def test_every_key(tmp_path):
    text = SHORT.replace("[initial]", 'fall_lean = 1.0\n[initial]\nlean = 0.1\nsteer = 0.02\nyaw = 0.3\nsteer_rate = 0.1') + """
[loads]
lean_torque = 0.5
steer_torque = -0.25
drag_area = 0.5
air_density = 1.2

[loads.steer_torque_pulse]
magnitude = 2.0
start = 0.1
duration = 0.05

[integrator]
method = "RK45"
rtol = 1e-8
atol = 1e-10
max_step = 0.01

[output]
sample_interval = 0.02
plots = false
"""
    s = load_scenario(write(tmp_path, text))
    assert s.fall_lean == 1.0 and s.initial["yaw"] == 0.3 and s.initial["steer_rate"] == 0.1
    assert (s.method, s.rtol, s.atol, s.max_step, s.sample_interval, s.plots) == ("RK45", 1e-8, 1e-10, 0.01, 0.02, False)
    loads = s.loads()
    assert loads.breakpoints == (0.1, 0.15000000000000002)
    assert loads(0.12).steer_torque == 1.75 and loads(0.2).steer_torque == -0.25
    assert loads(0.0).drag_area == 0.5 and loads(0.0).air_density == 1.2 and loads(0.0).lean_torque == 0.5
    r = simulate.run_scenario(s)
    assert r.status == "completed" and r.method == "RK45"


@pytest.mark.parametrize("edit, key, value", [
    (lambda t: t + "\ncolour = 'red'\n", "colour", "'red'"),
    (lambda t: t.replace("lean_rate = 0.5", "lean_rate = 0.5\npitch = 0.1"), "initial.pitch", "0.1"),
    (lambda t: t + "\n[loads]\nwind = 3.0\n", "loads.wind", "3.0"),
    (lambda t: t + "\n[integrator]\nmethod = 'Euler'\n", "integrator.method", "'Euler'"),
    (lambda t: t + "\n[integrator]\nrtol = 0.0\n", "integrator.rtol", "0.0"),
    (lambda t: t + "\n[integrator]\natol = -1e-12\n", "integrator.atol", "-1e-12"),
    (lambda t: t + "\n[integrator]\nmax_step = -1.0\n", "integrator.max_step", "-1.0"),
    (lambda t: t + "\n[output]\nplots = 'yes'\n", "output.plots", "'yes'"),
    (lambda t: t + "\n[output]\nsample_interval = 0\n", "output.sample_interval", "0.0"),
    (lambda t: t.replace("duration = 0.3", "duration = -5.0"), "duration", "-5.0"),
    (lambda t: t.replace("duration = 0.3", "duration = '5 s'"), "duration", "'5 s'"),
    (lambda t: t.replace("speed = 4.6", "speed = nan"), "speed", "nan"),
    (lambda t: t.replace('"constant-energy"', '"coasting"'), "mode", "'coasting'"),
    (lambda t: t.replace("lean_rate = 0.5", "lean_rate = true"), "initial.lean_rate", "True"),
    (lambda t: t.replace("speed = 4.6", "speed = 4.6\nfall_lean = 80.0"), "fall_lean", "80.0"),
    (lambda t: t.replace("lean_rate = 0.5", "lean = 1.5"), "initial.lean", "1.5"),
    (lambda t: t + "\n[loads.steer_torque_pulse]\nmagnitude = 1.0\nstart = 0.1\n", "loads.steer_torque_pulse.duration", None),
    (lambda t: t + "\n[loads]\ndrag_area = -0.5\n", "loads.drag_area", "-0.5"),
])
def test_bad_keys_name_file_key_and_value(tmp_path, edit, key, value):
    path = write(tmp_path, edit(SHORT))
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert str(path) in message and key in message, message
    if value is not None:
        assert value in message, message


def test_missing_required_keys(tmp_path):
    for key in ("mode", "duration", "speed", "model"):
        text = "\n".join(line for line in SHORT.splitlines() if not line.startswith(key + " "))
        with pytest.raises(ScenarioError, match=f"{key}: missing"):
            load_scenario(write(tmp_path, text))


def test_missing_model_and_bad_toml(tmp_path):
    path = write(tmp_path, SHORT.replace(str(BENCHMARK_TOML), "no_such_bike.toml"))
    with pytest.raises(ScenarioError, match="model = 'no_such_bike.toml': model file not found") as info:
        load_scenario(path)
    assert str(tmp_path / "no_such_bike.toml") in str(info.value)  # relative to the scenario file
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(write(tmp_path, "mode = "))
    with pytest.raises(ScenarioError, match="scenario file not found"):
        load_scenario(tmp_path / "absent.toml")


def test_model_path_is_relative_to_the_scenario_file(tmp_path):
    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "bike.toml").write_text(BENCHMARK_TOML.read_text())
    (tmp_path / "runs").mkdir()
    s = load_scenario(write(tmp_path / "runs", SHORT.replace(str(BENCHMARK_TOML), "../models/bike.toml")))
    assert s.model == (tmp_path / "models" / "bike.toml").resolve()


def test_keys_table_covers_the_documented_format():
    assert set(KEYS[""]) == {"model", "description", "mode", "duration", "speed", "fall_lean", "initial", "loads",
                             "integrator", "output", "control"}
    assert KEYS["initial"] == ("lean", "steer", "yaw", "lean_rate", "steer_rate", "steady_turn")
    assert KEYS["initial.steady_turn"] == ("lean", "hands_free")


# ------------------------------------------------------------------------------------------------
# The simulate command


def test_simulate_command_writes_everything(tmp_path, capsys):
    out = tmp_path / "out"
    code, stdout, stderr = run(capsys, "simulate", write(tmp_path, SHORT), "--out", out, "--json")
    assert code == 0
    summary = json.loads(stdout)  # stdout is exactly one JSON object
    for key in ("status", "message", "t_end", "final", "max_holonomic_residual", "max_nonholonomic_residual",
                "energy_drift_relative", "n_rhs", "wall_time_s"):
        assert key in summary, key
    assert summary["status"] == "completed" and summary["t_end"] == 0.3
    assert summary["max_holonomic_residual"] < 1e-10 and summary["max_nonholonomic_residual"] < 1e-10
    assert json.loads((out / "summary.json").read_text())["status"] == "completed"
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    coordinates = ["x", "y", "yaw", "lean", "pitch", "rear_wheel", "steer", "front_wheel"]
    assert header[:17] == ["t"] + coordinates + [c + "_rate" for c in coordinates]
    assert header[17:] == ["speed", "kinetic_energy", "potential_energy", "total_energy", "holonomic_residual",
                           "nonholonomic_residual", "rear_normal_force", "front_normal_force", "drive_torque",
                           "applied_power", "front_contact_x", "front_contact_y", "rear_ground_force_x",
                           "rear_ground_force_y", "front_ground_force_x", "front_ground_force_y",
                           "front_ground_force_z", "lean_torque", "steer_torque",
                           "control_lean_torque", "control_steer_torque", "applied_force_x", "applied_force_y",
                           "applied_force_z", "applied_work"]
    columns = read_trajectory_csv(out / "trajectory.csv")
    assert len(columns["t"]) == 31 and columns["t"][-1] == 0.3
    assert columns["lean_rate"][0] == 0.5  # round-trip precision
    for png in ("lean_steer.png", "speed.png", "energy.png", "ground_tracks.png"):
        assert (out / png).stat().st_size > 1000, png
    # The other files with their sizes (the summary, written last, lists them).
    assert set(summary["files"]) == {"trajectory.csv", "lean_steer.png", "speed.png", "energy.png",
                                     "ground_tracks.png", "pitch_yaw.png", "contact_forces.png"}
    for name, size in summary["files"].items():
        assert (out / name).stat().st_size == size, name


def test_simulate_command_default_folder_and_text_output(tmp_path, capsys, monkeypatch):
    scenario = write(tmp_path, SHORT.replace("[initial]", "[output]\nplots = false\n[initial]"), "short_run.toml")
    elsewhere = tmp_path / "cwd"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    code, stdout, _ = run(capsys, "simulate", scenario)
    assert code == 0
    assert "status: completed" in stdout and "max residuals" in stdout
    assert (elsewhere / "out" / "short_run" / "trajectory.csv").is_file()
    assert not (elsewhere / "out" / "short_run" / "lean_steer.png").exists()


def test_simulate_command_fell_and_singular(tmp_path, capsys):
    fell = SHORT.replace("duration = 0.3", "duration = 5.0").replace("speed = 4.6", "speed = 2.8\nfall_lean = 0.5")
    code, stdout, _ = run(capsys, "simulate", write(tmp_path, fell, "fell.toml"), "--out", tmp_path / "fell", "--json")
    assert code == 0 and json.loads(stdout)["status"] == "fell"
    singular = SHORT.replace("speed = 4.6", "speed = 4.0").replace("lean_rate = 0.5", "steer = 1.5\nsteer_rate = 2.0")
    code, stdout, _ = run(capsys, "simulate", write(tmp_path, singular, "singular.toml"), "--out",
                          tmp_path / "singular", "--json")
    summary = json.loads(stdout)
    # The singular handlebar configuration is a physical ending: exit 0, as for a fall.
    assert code == 0 and summary["status"] == "singular" and summary["success"]
    assert "singular" in summary["message"] and "steer" in summary["message"]
    assert json.loads((tmp_path / "singular" / "summary.json").read_text())["status"] == "singular"
    assert (tmp_path / "singular" / "trajectory.csv").is_file()


def test_bad_input_fails_at_once_with_exit_status_2(tmp_path, capsys):
    # A bad key, a missing model, an unwritable output folder, inconsistent initial conditions: each
    # reported in one line naming the file, before any integration (no output written).
    cases = [
        (SHORT + "\ncolour = 1\n", None, "colour"),
        (SHORT.replace(str(BENCHMARK_TOML), "missing.toml"), None, "model file not found"),
        (SHORT, "file-in-the-way/sub", "output folder"),
        (SHORT.replace("lean_rate = 0.5", "steer = 1.6016818678263307"), None, "cannot start"),
    ]
    (tmp_path / "file-in-the-way").write_text("")
    for i, (text, out, expected) in enumerate(cases):
        scenario = write(tmp_path, text, f"bad{i}.toml")
        folder = tmp_path / (out or f"out{i}")
        code, stdout, stderr = run(capsys, "simulate", scenario, "--out", folder)
        assert code == 2, (expected, stderr)
        assert stdout == "" and expected in stderr and str(scenario) in stderr, stderr
        assert "Traceback" not in stderr
        assert not (folder / "trajectory.csv").exists()


@pytest.mark.skipif(os.geteuid() == 0, reason="root can write anywhere")
def test_unwritable_output_folder(tmp_path, capsys):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        code, _, stderr = run(capsys, "simulate", write(tmp_path, SHORT), "--out", locked / "run")
    finally:
        locked.chmod(0o700)
    assert code == 74 and "cannot be written" in stderr  # an I/O error, not bad input


class _Stream:
    def __init__(self, tty):
        self.text, self.tty = "", tty

    def write(self, s):
        self.text += s

    def flush(self):
        pass

    def isatty(self):
        return self.tty


def test_progress_bar_waits_then_draws():
    quiet = _Stream(tty=True)
    bar = ProgressBar(quiet, delay=60.0)
    bar(1.0, 5.0)
    bar.close()
    assert quiet.text == ""  # a quick run shows nothing
    tty = _Stream(tty=True)
    bar = ProgressBar(tty, delay=0.0)
    bar(2.5, 5.0)
    bar.close()
    assert "50.0%" in tty.text and tty.text.startswith("\r") and tty.text.endswith("\n")
    log = _Stream(tty=False)
    bar = ProgressBar(log, delay=0.0)
    for t in (0.5, 0.6, 1.0, 5.0):
        bar(t, 5.0)
    assert log.text.count("\n") == 3 and "\r" not in log.text  # one line per 10 %


# ------------------------------------------------------------------------------------------------
# Reading the file: UTF-8 regular files of bounded size only


def test_a_utf8_file_with_a_byte_order_mark_and_a_degree_sign_is_read(tmp_path):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf# lean rate of 0.5 rad/s (28.6\xc2\xb0/s)\n" + SHORT.encode())
    assert load_scenario(path).initial["lean_rate"] == 0.5


@pytest.mark.parametrize("content, expected", [
    (b"# 28.6\xb0/s in latin-1\n" + SHORT.encode(), "not UTF-8 text"),
    (SHORT.encode("utf-16"), "encoded as UTF-16"),
    (bytes(range(256)) * 4, "not UTF-8 text"),
    (b"# " + b"x" * (1 << 20) + b"\n" + SHORT.encode(), "more than the 1048576 bytes"),
], ids=["latin-1", "utf-16", "binary", "oversized"])
def test_undecodable_or_oversized_files_are_refused_naming_the_file(tmp_path, capsys, content, expected):
    path = tmp_path / "bad.toml"
    path.write_bytes(content)
    code, out, err = run(capsys, "simulate", path, "--out", tmp_path / "out")
    assert code == 2 and out == "" and err.count("\n") == 1
    assert f"{path}: " in err and expected in err and "Traceback" not in err


def test_non_regular_files_are_refused_without_reading_them(tmp_path, capsys):
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    zero = tmp_path / "zero.toml"
    zero.symlink_to("/dev/zero")
    for path, kind in ((fifo, "a FIFO"), (zero, "a character device"), (tmp_path, "a folder")):
        code, _, err = run(capsys, "simulate", path, "--out", tmp_path / "out")
        assert code == 2 and str(path) in err and kind in err, err


def test_a_nul_in_a_path_is_refused(tmp_path, capsys):
    code, _, err = run(capsys, "simulate", str(tmp_path / "a\0b.toml"))
    assert code == 2 and "NUL" in err and "Traceback" not in err
    path = write(tmp_path, SHORT.replace(str(BENCHMARK_TOML), str(BENCHMARK_TOML) + "\\u0000"))
    with pytest.raises(ScenarioError, match="model = .*NUL"):
        load_scenario(path)
