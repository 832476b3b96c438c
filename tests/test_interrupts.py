"""SIGINT and SIGTERM (bicycle_mb.cli.interrupts): during a run the run stops at the next step and what was
computed is written whole with status interrupted, summary last, exit 130; during start-up the process
exits 130 quietly, also when a library turned the interrupt into its own exception."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bicycle_mb.cli import SUBCOMMANDS, Subcommand, main
from bicycle_mb.cli.interrupts import INTERRUPTS, Interrupted
from bicycle_mb.motion.output import LOCK_FILE, SUMMARY_FILE, TEMP_PREFIX, read_trajectory_csv

ROOT = Path(__file__).resolve().parent.parent
BENCHMARK_TOML = ROOT / "models" / "meijaard2007_benchmark.toml"

#: A run of a minute of motion in 3e5 steps (max_step), so tens of seconds of wall time: long enough to
#: be interrupted mid-way.
LONG = f"""
model = "{BENCHMARK_TOML}"
mode = "constant-energy"
duration = 60.0
speed = 7.0

[initial]
lean_rate = 0.1

[integrator]
max_step = 2e-4

[output]
plots = false
"""


def _start(tmp_path: Path) -> tuple[subprocess.Popen, Path]:
    path = tmp_path / "long.toml"
    path.write_text(LONG)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "bicycle_mb", "simulate", str(path), "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    return proc, out


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_during_the_run_writes_what_was_computed(tmp_path, signum):
    proc, out = _start(tmp_path)
    try:
        # The progress bar's first line (after 1 s of running) says the integration is under way.
        line = proc.stderr.readline()
        assert line.startswith("simulate: "), line
        proc.send_signal(signum)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    name = signal.Signals(signum).name
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and f"status: interrupted: interrupted by {name}" in stdout
    summary = json.loads((out / SUMMARY_FILE).read_text())
    assert summary["status"] == "interrupted" and not summary["success"]
    assert 0 < summary["t_end"] < 60.0 and f"t = {summary['t_end']:.6g} s" in summary["message"]
    rows = read_trajectory_csv(out / "trajectory.csv")  # whole: every row parses, the last is t_end
    assert len(rows["t"]) == summary["n_samples"] and rows["t"][-1] == summary["t_end"]
    assert (out / "trajectory.csv").stat().st_size == summary["files"]["trajectory.csv"]
    assert (out / "trajectory.csv").stat().st_mtime_ns <= (out / SUMMARY_FILE).stat().st_mtime_ns
    assert sorted(p.name for p in out.iterdir()) == [SUMMARY_FILE, "trajectory.csv"]  # no lock, no temp file


def _command(monkeypatch, run):
    monkeypatch.setitem(SUBCOMMANDS, "probe", Subcommand("probe", "test", lambda p: None, run))


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_during_start_up_exits_130_quietly(capsys, monkeypatch, signum):
    def starting(args):
        os.kill(os.getpid(), signum)  # as if it came while importing Pinocchio and numba
        time.sleep(5)
        raise AssertionError("the signal did not stop the start-up")

    _command(monkeypatch, starting)
    before = signal.getsignal(signum)
    assert main(["probe"]) == 130
    assert capsys.readouterr() == ("", "")
    assert signal.getsignal(signum) is before  # main restores the handlers it found


def test_an_interrupt_turned_into_another_exception_still_exits_130(capsys, monkeypatch):
    """numba's import once surfaced Ctrl-C as a RuntimeError (exit 1, 'integration failed')."""
    def importing(args):
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(5)
        except Interrupted as exc:
            raise RuntimeError("numba: initialization failed") from exc
        raise AssertionError("no signal")

    _command(monkeypatch, importing)
    assert main(["probe"]) == 130
    assert capsys.readouterr() == ("", "")


def test_other_errors_are_not_taken_for_interrupts(monkeypatch):
    def broken(args):
        raise RuntimeError("a real bug")

    _command(monkeypatch, broken)
    with pytest.raises(RuntimeError, match="a real bug"):
        main(["probe"])


def test_deferred_signals_only_set_the_flag(monkeypatch):
    seen = {}

    def running(args):
        with INTERRUPTS.deferred():
            os.kill(os.getpid(), signal.SIGTERM)
            seen["flag"] = INTERRUPTS.requested()  # still running: the flag is set, nothing raised
        return 0

    _command(monkeypatch, running)
    assert main(["probe"]) == 0 and seen["flag"] == "SIGTERM"


def test_an_interrupted_run_in_process(tmp_path, capsys, monkeypatch):
    """The stepper asks should_stop before every step: a signal after a few steps ends the run there."""
    from bicycle_mb.motion import stepper

    path = tmp_path / "long.toml"
    path.write_text(LONG.replace("max_step = 2e-4", "max_step = inf"))
    real = stepper.Stepper._accept
    count = {"n": 0}

    def accept(self, *args):
        count["n"] += 1
        if count["n"] == 50:
            os.kill(os.getpid(), signal.SIGINT)
        return real(self, *args)

    monkeypatch.setattr(stepper.Stepper, "_accept", accept)
    out = tmp_path / "out"
    assert main(["simulate", str(path), "--out", str(out), "--json"]) == 130
    summary = json.loads(capsys.readouterr().out)
    assert summary["status"] == "interrupted" and summary["n_steps"] == 49
    assert not any(p.name.startswith(TEMP_PREFIX) or p.name == LOCK_FILE for p in out.iterdir())
