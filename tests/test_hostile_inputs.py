"""Reliability II (issue 25): the newer commands refuse hostile input as `simulate` does: exit 2, a
message naming the file (or argument), the key and the value, no traceback, nothing written.

Each case here was a traceback or a wrong answer before: TOML nested deeply enough to exhaust the
parser's recursion in scenario, study and control files (the model reader already refused it); a study
file that is a device or a FIFO (read without the one text reader, it would block or read forever);
sweep and turn speeds past any meaningful value (1e300 m/s overflowed ``v^2`` into a LinAlgError); a
model without gravity (inside the old valid range, it divided by zero in ``linearize`` and ``verify``).
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from bicycle_mb.cli import main

ROOT = Path(__file__).resolve().parent.parent
BENCHMARK = ROOT / "models" / "meijaard2007_benchmark.toml"
DEEP = "a = " + "[" * 5000 + "]" * 5000 + "\n"


def _refused(capsys, argv, *needles):
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, (argv, code, err)
    assert "Traceback" not in err
    for needle in needles:
        assert needle in err, (argv, err)
    return err


@pytest.mark.parametrize("command", [
    ["eig"], ["verify"], ["simulate"], ["study"], ["eig", "--control"], ["steady-turn", "--lean", "0.1", "--speed", "5"],
])
def test_toml_nested_too_deeply_is_refused_by_every_reader(tmp_path, capsys, command):
    path = tmp_path / "deep.toml"
    path.write_text(DEEP)
    if command[-1] in ("eig", "verify", "simulate", "study", "--control"):
        argv = command + [str(path)]
    else:
        argv = [command[0], str(path), *command[1:]]
    if command[0] == "simulate":
        argv += ["--out", str(tmp_path / "out")]
    _refused(capsys, argv, str(path), "not valid TOML: nested too deeply")
    assert not (tmp_path / "out").exists()


def test_an_override_nested_too_deeply_is_a_string_refused_as_the_wrong_type(tmp_path, capsys):
    value = "[" * 3000 + "]" * 3000
    _refused(capsys, ["simulate", str(ROOT / "scenarios" / "slow_capsize.toml"), "--set", f"duration={value}",
                      "--out", str(tmp_path / "out")], "duration", "must be a number")


@pytest.mark.parametrize("kind", ["device", "fifo", "folder"])
def test_a_study_file_that_is_not_a_regular_file_is_refused(tmp_path, capsys, kind):
    if kind == "device":
        path = Path("/dev/zero")
        what = "character device"
    elif kind == "fifo":
        path = tmp_path / "study.toml"
        os.mkfifo(path)
        what = "FIFO"
    else:
        path = tmp_path / "study.toml"
        path.mkdir()
        what = "folder"
    _refused(capsys, ["study", str(path), "--out", str(tmp_path / "out")], str(path), what)


@pytest.mark.parametrize("argv, needle", [
    (["eig", "--speeds", "0:1e300:11"], "--speeds: 1e+300 m/s: at most 3e+08 m/s"),
    (["eig", "moore2012_browser_jason_rider_lean", "--speeds", "0:1e300:3"], "--speeds: 1e+300 m/s: at most"),
    (["steady-turn", "--lean", "0.1", "--speed", "1e300"], "speed = 1e+300 m/s: at most 3e+08 m/s"),
    (["steady-turns", "--lean=-0.5:0.5:3", "--speed", "1e300"], "speed = 1e+300 m/s: at most 3e+08 m/s"),
])
def test_speeds_past_the_runs_own_limit_are_refused(capsys, argv, needle):
    """The limit is a run's (``RATE_MAX`` on the rear wheel's spin rate, ``bicycle_mb.motion.limits``)."""
    _refused(capsys, argv, needle, "RATE_MAX")


@pytest.mark.parametrize("command", [["linearize"], ["verify"], ["eig"], ["steady-turn", "--lean", "0.1", "--speed", "5"]])
def test_a_model_without_gravity_is_refused(tmp_path, capsys, command):
    path = tmp_path / "no_gravity.toml"
    path.write_text(BENCHMARK.read_text().replace("g = 9.81", "g = 0.0"))
    _refused(capsys, [command[0], str(path), *command[1:]], str(path), "g = 0.0", "outside its valid range (0, 1e+30]")


def _run_folder(tmp_path: Path) -> Path:
    from bicycle_mb.model.dynamics import Bicycle
    from bicycle_mb.model.parameters import benchmark_parameters
    from bicycle_mb.motion.output import write_results
    from bicycle_mb.motion.simulate import simulate

    run = simulate(Bicycle(benchmark_parameters()), mode="constant-speed", duration=0.2, speed=5.0,
                   initial={"lean_rate": 0.1})
    folder = tmp_path / "run"
    folder.mkdir()
    write_results(run, folder)
    return folder


@pytest.mark.parametrize("content, needle", [
    ("header only", "no samples"),
    ("garbage", "not a trajectory table: the first line is not a header"),
    ("short rows", "not a trajectory table: the header names"),
    ("binary", "not a trajectory table: 'utf-8' codec can't decode"),
    ("folder", "trajectory.csv: not a regular file"),
])
def test_plot_refuses_a_broken_trajectory_naming_what_is_wrong(tmp_path, capsys, content, needle):
    folder = _run_folder(tmp_path)
    csv = folder / "trajectory.csv"
    header = csv.read_text().splitlines()[0]
    if content == "header only":
        csv.write_text(header + "\n")
    elif content == "garbage":
        csv.write_text("garbage,,,\n1,2\n")
    elif content == "short rows":
        csv.write_text(header + "\n1,2,3\n")
    elif content == "binary":
        csv.write_bytes(b"\xff\xfe\x00garbage")
    else:
        csv.unlink()
        csv.mkdir()
    _refused(capsys, ["plot", str(folder)], needle)


def test_animate_and_plot_on_a_regular_file_say_so(tmp_path, capsys):
    path = tmp_path / "notes.txt"
    path.write_text("not a run\n")
    for command in ("plot", "animate"):
        _refused(capsys, [command, str(path)], f"{path}: not a run folder (a file, not a folder)")
    _refused(capsys, ["plot", str(tmp_path / "missing")], "not a run folder (no such folder)")


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")
@pytest.mark.parametrize("argv", [["eig", "--speeds", "4:6:3"], ["models"], ["steady-turn", "--lean", "0.1",
                                                                              "--speed", "5", "--json"],
                                  ["--help"], ["--version"], ["eig", "--help"]])
def test_standard_output_that_cannot_be_written_exits_74(argv):
    """The documented I/O status (EX_IOERR), with the cause, when stdout is a full device."""
    import subprocess
    import sys

    with open("/dev/full", "w") as full:
        proc = subprocess.run([sys.executable, "-m", "bicycle_mb", *argv], stdout=full, stderr=subprocess.PIPE,
                              text=True, timeout=300)
    assert proc.returncode == 74, proc.stderr
    assert "stdout: No space left on device" in proc.stderr and "Traceback" not in proc.stderr


@pytest.mark.parametrize("argv, needle", [
    (["--fps", "1e9"], "at most MAX_FRAMES = 10000 (lower --fps or raise --speedup)"),
    (["--speedup", "1e-9"], "at most MAX_FRAMES = 10000"),
    (["--dpi", "1e6"], "must be between 10 and 600 (dots per inch)"),
])
def test_animate_caps_its_frames_and_resolution(tmp_path, capsys, argv, needle):
    """Frame counts and sizes come from the user: past the caps they are refused before anything is
    drawn (1e9 fps asked numpy for 75 GiB; 1e6 dpi failed inside matplotlib)."""
    folder = _run_folder(tmp_path)
    _refused(capsys, ["animate", str(folder), *argv], needle)
    assert not list(folder.glob("animation*"))


STUDY = ROOT / "scenarios" / "studies" / "trail_design_map.toml"


@pytest.mark.parametrize("address", ["tcp://nonsense", "tcp://127.0.0.1", "tcp://", "tcp://[::1",
                                     "tcp://127.0.0.1:99999", "tcp://127.0.0.1:0"])
def test_a_malformed_scheduler_address_is_refused_before_anything(tmp_path, capsys, address):
    out = tmp_path / "out"
    _refused(capsys, ["study", str(STUDY), "--scheduler", address, "--out", str(out)], repr(address),
             "not a scheduler address tcp://HOST:PORT")
    assert not out.exists()


def test_too_many_workers_and_leans_are_refused(tmp_path, capsys):
    _refused(capsys, ["study", str(STUDY), "--workers", "100000", "--out", str(tmp_path / "o")],
             "--workers 100000: must be 1 to 256")
    _refused(capsys, ["steady-turns", "--lean", "0:0.5:5000", "--speed", "5"], "COUNT must be between 1 and 2001")


def test_a_study_writes_only_into_an_empty_folder_or_its_own(tmp_path, capsys):
    """A user's file, a simulate run or another study's results are neither mixed with nor replaced."""
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "results.csv").write_text("precious\n")
    _refused(capsys, ["study", str(STUDY), "--scheduler", "serial", "--out", str(mine)],
             "holds files that are not a run of this study (results.csv)")
    assert (mine / "results.csv").read_text() == "precious\n"
    run = _run_folder(tmp_path)
    _refused(capsys, ["study", str(STUDY), "--scheduler", "serial", "--out", str(run)], "not a run of this study")
    ours = tmp_path / "ours"
    assert main(["study", str(STUDY), "--scheduler", "serial", "--out", str(ours)]) == 0
    assert main(["study", str(STUDY), "--scheduler", "serial", "--out", str(ours)]) == 0  # a re-run: its own
    other = ROOT / "scenarios" / "studies" / "head_angle_design_map.toml"
    _refused(capsys, ["study", str(other), "--scheduler", "serial", "--out", str(ours)], "holds another study's results")


def test_resume_over_damaged_parts_recomputes_them_to_the_same_results(tmp_path, capsys):
    """Truncated, emptied and garbage part files are named, removed and their cases computed again: the
    resumed results.csv is the uninterrupted one byte for byte."""
    out = tmp_path / "study"
    assert main(["study", str(STUDY), "--scheduler", "serial", "--out", str(out)]) == 0
    expected = (out / "results.csv").read_bytes()
    parts = sorted((out / "parts").glob("part-*.npz"))
    assert len(parts) >= 3
    parts[0].write_bytes(parts[0].read_bytes()[:100])
    parts[1].write_bytes(b"")
    parts[2].write_bytes(os.urandom(300))
    capsys.readouterr()
    assert main(["study", str(STUDY), "--scheduler", "serial", "--out", str(out), "--resume"]) == 0
    text = capsys.readouterr().out
    for part in parts[:3]:
        assert f"the part file {part.name}" in text and "computed again" in text
    assert (out / "results.csv").read_bytes() == expected
    (out / "parts").rename(tmp_path / "moved")
    (out / "parts").write_text("not a folder")
    _refused(capsys, ["study", str(STUDY), "--scheduler", "serial", "--out", str(out), "--resume"],
             "not a run of this study")  # (no parts/ stamp to recognize it by)


@pytest.mark.parametrize("damage, needle", [("reversed", "the sample times must increase"),
                                            ("nan", "column 'lean' = nan in row 5")])
def test_animate_and_plot_refuse_rows_out_of_order_or_not_finite(tmp_path, capsys, damage, needle):
    folder = _run_folder(tmp_path)
    csv = folder / "trajectory.csv"
    lines = csv.read_text().splitlines()
    if damage == "reversed":
        lines[1:6] = lines[1:6][::-1]
    else:
        i = lines[0].split(",").index("lean")
        row = lines[5].split(",")
        row[i] = "nan"
        lines[5] = ",".join(row)
    csv.write_text("\n".join(lines) + "\n")
    for command in ("animate", "plot"):
        _refused(capsys, [command, str(folder)], needle)


@pytest.mark.parametrize("env, argv, expected, needle", [
    ({"MPLBACKEND": "garbage"}, ["draw", "--out", "{tmp}/d.png"], 0, "MPLBACKEND='garbage' is not a matplotlib backend"),
    ({"NUMBA_NUM_THREADS": "0"}, ["steady-turn", "--lean", "0.1", "--speed", "5"], 0,
     "NUMBA_NUM_THREADS='0' is not a positive whole number; ignored"),
    ({"NUMBA_DISABLE_JIT": "1"}, ["linearize"], 2, "NUMBA_DISABLE_JIT='1': the model's kernels are compiled by numba"),
])
def test_environment_variables_that_break_the_libraries_are_handled(tmp_path, env, argv, expected, needle):
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-m", "bicycle_mb", *[a.format(tmp=tmp_path) for a in argv]],
                          env={**os.environ, **env}, capture_output=True, text=True, timeout=300)
    assert proc.returncode == expected, proc.stderr
    assert needle in proc.stderr and "Traceback" not in proc.stderr


def test_eig_of_a_degenerate_spectrum_finishes_within_the_branch_budget(tmp_path, capsys):
    """Inertias of 1e28 kg m^2 (inside the valid range) make every branch match fail at every halving:
    the linking keeps its budget (MAX_REFINED intervals a level, MAX_BISECTIONS levels) instead of
    doubling the intervals to an out-of-memory kill."""
    from bicycle_mb.linear import branches

    path = tmp_path / "heavy.toml"
    text = BENCHMARK.read_text()
    for key in ("IBxx = 9.2", "IByy = 11.0", "IBzz = 2.8"):
        text = text.replace(key, key.split(" = ")[0] + " = 1e28")
    path.write_text(text)
    calls = []
    real = branches._link

    def counting(eig_fn, va, *args, **kwargs):
        calls.append(len(va))
        return real(eig_fn, va, *args, **kwargs)

    branches._link = counting
    try:
        assert main(["eig", str(path), "--speeds", "4:6:3", "--json"]) == 0
    finally:
        branches._link = real
    json_out = capsys.readouterr().out
    assert "NaN" not in json_out and "Infinity" not in json_out
    assert max(calls) <= 2 * branches.MAX_REFINED and len(calls) <= 100 * (branches.MAX_BISECTIONS + 1)
