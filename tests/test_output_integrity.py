"""A run's output folder (bicycle_mb.motion.output): whole files only, the summary last listing the run's
files with their sizes, an earlier run's files removed (only those its summary lists), I/O errors naming
the file with exit status 74, and one process per folder."""

from __future__ import annotations

import errno
import json
import os
import resource
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from bicycle_mb.cli import main
from bicycle_mb.cli.registry import EXIT_IO
from bicycle_mb.errors import OutputError
from bicycle_mb.motion import output
from bicycle_mb.motion.output import LOCK_FILE, SUMMARY_FILE, TEMP_PREFIX, FolderLock, read_trajectory_csv

ROOT = Path(__file__).resolve().parent.parent
BENCHMARK_TOML = ROOT / "models" / "meijaard2007_benchmark.toml"

SHORT = f"""
model = "{BENCHMARK_TOML}"
mode = "constant-energy"
duration = 0.3
speed = 4.6

[initial]
lean_rate = 0.5
"""
NO_PLOTS = SHORT + "\n[output]\nplots = false\n"


def scenario(tmp_path: Path, text: str = NO_PLOTS, name: str = "run.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def simulate(capsys, *argv) -> tuple[int, str, str]:
    code = main(["simulate", *(str(a) for a in argv)])
    out, err = capsys.readouterr()
    return code, out, err


def leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith(TEMP_PREFIX) or p.name == LOCK_FILE)


def test_the_summary_is_last_and_lists_the_files_with_their_sizes(tmp_path, capsys):
    out = tmp_path / "out"
    code, _, _ = simulate(capsys, scenario(tmp_path, SHORT), "--out", out)
    assert code == 0
    summary = json.loads((out / SUMMARY_FILE).read_text())
    names = set(summary["files"])
    assert names == {"trajectory.csv", "lean_steer.png", "speed.png", "energy.png", "ground_tracks.png", "pitch_yaw.png",
                     "contact_forces.png"}
    assert {p.name for p in out.iterdir()} == names | {SUMMARY_FILE}  # no lock, no temporary file left
    last = (out / SUMMARY_FILE).stat().st_mtime_ns
    for name, size in summary["files"].items():
        info = (out / name).stat()
        assert info.st_size == size and info.st_mtime_ns <= last, name
    rows = read_trajectory_csv(out / "trajectory.csv")
    assert len(rows["t"]) == summary["n_samples"] and rows["t"][-1] == summary["t_end"]


def test_an_earlier_runs_files_are_removed_and_nothing_else(tmp_path, capsys):
    out = tmp_path / "out"
    assert simulate(capsys, scenario(tmp_path, SHORT), "--out", out)[0] == 0
    (out / "notes.txt").write_text("mine")
    victim = tmp_path / "victim.txt"
    victim.write_text("outside")
    earlier = json.loads((out / SUMMARY_FILE).read_text())
    # An earlier summary naming a file outside the folder, the lock or a sub-folder: never followed.
    earlier["files"].update({"../victim.txt": 7, str(victim): 7, LOCK_FILE: 1, "sub": 1})
    (out / "sub").mkdir()
    (out / SUMMARY_FILE).write_text(json.dumps(earlier))
    assert simulate(capsys, scenario(tmp_path), "--out", out)[0] == 0  # without plots this time
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt", "sub", SUMMARY_FILE, "trajectory.csv"]
    assert victim.read_text() == "outside"
    assert set(json.loads((out / SUMMARY_FILE).read_text())["files"]) == {"trajectory.csv"}


def test_an_earlier_summary_in_the_list_format_is_recognized(tmp_path):
    (tmp_path / "old.png").write_text("x")
    (tmp_path / SUMMARY_FILE).write_text(json.dumps({"files": ["old.png", "summary.json"]}))
    assert output.previous_run_files(tmp_path) == ["old.png", SUMMARY_FILE]
    assert output.remove_previous_run(tmp_path) == ["old.png", SUMMARY_FILE]
    assert list(tmp_path.iterdir()) == []
    (tmp_path / SUMMARY_FILE).write_bytes(b"\xff not json")
    assert output.previous_run_files(tmp_path) == []


def _fail_on(name: str, err: int, monkeypatch):
    """Make flushing the temporary file of ``name`` fail with ``err`` (found through /proc: the temporary
    name ends with the final one)."""
    real = output._flush_to_disk

    def flush(f):
        if os.readlink(f"/proc/self/fd/{f.fileno()}").endswith(name):
            raise OSError(err, os.strerror(err))
        real(f)

    monkeypatch.setattr(output, "_flush_to_disk", flush)


@pytest.mark.skipif(not os.path.exists("/proc/self/fd"), reason="finds the file through /proc")
@pytest.mark.parametrize("name, err", [("trajectory.csv", errno.ENOSPC), ("summary.json", errno.ENOSPC),
                                       ("trajectory.csv", errno.EACCES)],
                         ids=["csv-full", "summary-full", "csv-denied"])
def test_a_write_error_names_the_file_and_exits_74(tmp_path, capsys, monkeypatch, name, err):
    out = tmp_path / "out"
    _fail_on(name, err, monkeypatch)
    code, stdout, stderr = simulate(capsys, scenario(tmp_path), "--out", out)
    assert code == EXIT_IO == 74 and stdout == ""
    assert stderr == f"bicycle-mb: error: {out / name}: cannot be written: {os.strerror(err)}\n"
    assert leftovers(out) == []  # the temporary file and the lock are gone
    assert not (out / SUMMARY_FILE).exists()  # no summary: the folder does not claim a whole run
    if name == "trajectory.csv":
        assert not (out / name).exists()


def test_a_figure_that_cannot_be_written_is_named(tmp_path, capsys, monkeypatch):
    from bicycle_mb.figures import trajectory

    def full(result, folder, scenario):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(Path(folder) / "lean_steer.png"))

    monkeypatch.setattr(trajectory, "draw_run_figures", full)
    out = tmp_path / "out"
    code, _, stderr = simulate(capsys, scenario(tmp_path, SHORT), "--out", out)
    assert code == 74 and f"{out / 'lean_steer.png'}: cannot be written: No space left on device" in stderr
    assert leftovers(out) == [] and not (out / SUMMARY_FILE).exists()


def test_a_real_write_failure_from_the_kernel(tmp_path):
    """A file-size limit (RLIMIT_FSIZE, no root needed) makes the kernel refuse the CSV's bytes (EFBIG)."""
    out = tmp_path / "out"
    limit = 4096  # the 0.3 s run's CSV has ~20 kB

    def limited():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
    proc = subprocess.run([sys.executable, "-m", "bicycle_mb", "simulate", str(scenario(tmp_path)), "--out", str(out)],
                          capture_output=True, text=True, timeout=120, preexec_fn=limited, cwd=ROOT, env=env)
    assert proc.returncode == 74, proc.stderr
    assert proc.stderr == f"bicycle-mb: error: {out / 'trajectory.csv'}: cannot be written: File too large\n"
    assert sorted(p.name for p in out.iterdir()) == []


def test_an_output_folder_that_cannot_be_created_exits_74(tmp_path, capsys, monkeypatch):
    def denied(self, *args, **kwargs):
        raise PermissionError(errno.EACCES, "Permission denied", str(self))

    monkeypatch.setattr(Path, "mkdir", denied)
    code, _, stderr = simulate(capsys, scenario(tmp_path), "--out", tmp_path / "new")
    assert code == 74 and f"{tmp_path / 'new'}: cannot be written" in stderr and "Permission denied" in stderr


def test_a_second_process_on_the_folder_is_refused_naming_the_first(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    with FolderLock(out):
        code, stdout, stderr = simulate(capsys, scenario(tmp_path), "--out", out)
        owner = json.loads((out / LOCK_FILE).read_text())
    assert code == 2 and stdout == ""
    assert f"is in use by another bicycle-mb process (pid {os.getpid()}, started {owner['started']}" in stderr
    assert list(out.iterdir()) == []  # nothing written, and the lock is gone with its holder


def test_the_stale_lock_of_a_dead_process_is_taken_over(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    pid = int(dead.stdout)
    (out / LOCK_FILE).write_text(json.dumps({"pid": pid, "started": "earlier", "host": "here"}))
    (out / f"{TEMP_PREFIX}{pid}-abc-trajectory.csv").write_text("half a file")  # what a kill -9 leaves
    code, _, _ = simulate(capsys, scenario(tmp_path), "--out", out)
    assert code == 0
    assert sorted(p.name for p in out.iterdir()) == [SUMMARY_FILE, "trajectory.csv"]


def test_a_lock_held_by_another_process(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time; from bicycle_mb.motion.output import FolderLock; "
                               f"lock = FolderLock({str(out)!r}); lock.acquire(); print('held', flush=True); "
                               "sys.stdin.read()"],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(Exception, match=f"pid {holder.pid}, started"):
            FolderLock(out).acquire()
    finally:
        holder.stdin.close()
        holder.wait(timeout=30)
    with FolderLock(out):  # released with its process
        pass
    assert list(out.iterdir()) == []


def test_output_error_is_an_os_error_naming_the_file():
    exc = OutputError("/data/run/trajectory.csv", "No space left on device")
    assert isinstance(exc, OSError) and exc.path == "/data/run/trajectory.csv"
    assert str(exc) == "/data/run/trajectory.csv: cannot be written: No space left on device"
