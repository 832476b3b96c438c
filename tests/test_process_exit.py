"""The end of a ``bicycle-mb`` process (:mod:`bicycle_mb.cli.process_exit`): the exit status, the exit
handlers and the buffered output kept; the interpreter's teardown skipped, but only where that is
safe.

A small program ends itself through :func:`end_process`, in a process of its own.  It leaves a
witness for each thing that happens at its end: its :mod:`atexit` handler writes a file, an object
held by a module global writes another one when it is freed (which only the interpreter's teardown
does), and it prints a line that nothing flushes on the way (stdout is a pipe, so block-buffered:
the processes run without ``PYTHONUNBUFFERED``, which would flush every line).
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import threading

import pytest

from bicycle_mb.cli import process_exit

PROGRAM = textwrap.dedent("""
    import atexit, sys, threading, time
    from bicycle_mb.cli.process_exit import end_process

    witness, status = sys.argv[1], int(sys.argv[2])

    class FreedAtTeardown:
        def __init__(self, path):
            self.path = path

        def __del__(self, open=open):  # (bound now: the teardown removes the builtins' names)
            with open(self.path, "w") as f:
                f.write("freed")

    HELD = FreedAtTeardown(witness + ".teardown")

    def at_exit():
        with open(witness + ".atexit", "w") as f:
            f.write("ran")

    atexit.register(at_exit)
    if "thread" in sys.argv[3:]:
        def work():
            time.sleep(0.3)
            with open(witness + ".thread", "w") as f:
                f.write("done")
        threading.Thread(target=work).start()
    if "daemon" in sys.argv[3:]:
        threading.Thread(target=time.sleep, args=(60,), daemon=True).start()
    print("a buffered line")
    end_process(status)
""")


def _environment(**extra: str) -> dict[str, str]:
    """This process's environment without PYTHONUNBUFFERED (a buffered stdout is what is tested)."""
    return {**{k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}, **extra}


def _end(tmp_path, status, *extra, env=None, python_args=(), stdout=subprocess.PIPE):
    program = tmp_path / "program.py"
    program.write_text(PROGRAM)
    witness = tmp_path / "witness"
    proc = subprocess.run([sys.executable, *python_args, str(program), str(witness), str(status), *extra],
                          stdout=stdout, stderr=subprocess.PIPE, text=True, timeout=60,
                          env=_environment(**(env or {})))
    seen = {name for name in ("atexit", "teardown", "thread") if (tmp_path / f"witness.{name}").exists()}
    return proc, seen


def test_fast_exit_keeps_status_output_and_exit_handlers_and_skips_the_teardown(tmp_path):
    proc, seen = _end(tmp_path, 3)
    assert proc.returncode == 3, proc.stderr
    assert proc.stdout == "a buffered line\n" and proc.stderr == ""
    assert seen == {"atexit"}  # the handler ran; the object held by a global was never freed


def test_fast_exit_with_a_daemon_thread_alive(tmp_path):
    """A daemon thread does not stop the fast exit (the interpreter would not wait for it either)."""
    proc, seen = _end(tmp_path, 0, "daemon")
    assert proc.returncode == 0 and proc.stdout == "a buffered line\n"
    assert seen == {"atexit"}


def test_turned_off_by_the_environment_the_normal_exit_runs(tmp_path):
    """The witness of the teardown appears only in the normal exit: the check above can fail."""
    proc, seen = _end(tmp_path, 3, env={process_exit.FAST_EXIT_ENV: "0"})
    assert proc.returncode == 3 and proc.stdout == "a buffered line\n"
    assert seen == {"atexit", "teardown"}


def test_a_live_thread_is_waited_for(tmp_path):
    """A non-daemon thread still working at the end: the normal exit, which waits for it."""
    proc, seen = _end(tmp_path, 4, "thread")
    assert proc.returncode == 4 and proc.stdout == "a buffered line\n"
    assert seen == {"atexit", "teardown", "thread"}


def test_a_profiler_still_writes_its_report(tmp_path):
    """``python -m cProfile`` reports after the program: the normal exit lets it."""
    proc, seen = _end(tmp_path, 0, python_args=("-m", "cProfile"))
    assert proc.returncode == 0
    assert proc.stdout.startswith("a buffered line\n") and "function calls" in proc.stdout
    assert "atexit" in seen


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
@pytest.mark.parametrize("status, expected", [(0, 74), (3, 3)])
def test_output_that_cannot_be_written_fails_a_successful_command(tmp_path, status, expected):
    """stdout on a full device: the last of the output cannot be written, so a command that had
    succeeded exits with 74 and says why; a command that had failed keeps its own status."""
    with open("/dev/full", "w") as full:
        proc, seen = _end(tmp_path, status, stdout=full)
    assert proc.returncode == expected
    if status == 0:
        assert proc.stderr == "bicycle-mb: error: stdout: No space left on device\n"
    assert "atexit" in seen


def test_a_closed_pipe_fails_a_successful_command_quietly(tmp_path):
    """stdout a pipe whose reader has gone (``| head``): status 1, as for a closed pipe met during
    the command, and no traceback."""
    program = tmp_path / "program.py"
    program.write_text(PROGRAM)
    proc = subprocess.Popen([sys.executable, str(program), str(tmp_path / "witness"), "0"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, env=_environment())
    proc.stdout.close()  # long before the program's only (buffered) write reaches the pipe
    try:
        assert proc.wait(timeout=60) == 1
        assert proc.stderr.read() == b""
    finally:
        proc.stderr.close()


def test_fast_exit_possible_conditions(monkeypatch):
    monkeypatch.setenv(process_exit.FAST_EXIT_ENV, "0")
    assert not process_exit.fast_exit_possible()
    monkeypatch.delenv(process_exit.FAST_EXIT_ENV)

    release = threading.Event()
    worker = threading.Thread(target=release.wait, args=(30,))
    worker.start()
    try:
        assert not process_exit.fast_exit_possible()
    finally:
        release.set()
        worker.join()

    previous = sys.getprofile()
    sys.setprofile(lambda frame, event, arg: None)
    try:
        assert not process_exit.fast_exit_possible()
    finally:
        sys.setprofile(previous)

    class Monitoring:  # Python 3.12's sys.monitoring, with a profiler registered as tool 2
        @staticmethod
        def get_tool(tool):
            return "profiler" if tool == 2 else None

    monkeypatch.setattr(sys, "monitoring", Monitoring, raising=False)
    assert process_exit._monitoring_tools() and not process_exit.fast_exit_possible()


@pytest.mark.parametrize("argv, status, stream, text", [(["--version"], 0, "stdout", "bicycle-mb "),
                                                        (["no-such-command"], 2, "stderr", "bicycle-mb: error: ")])
def test_the_module_entry_point_exits_with_main_status(argv, status, stream, text):
    proc = subprocess.run([sys.executable, "-m", "bicycle_mb", *argv], capture_output=True, text=True,
                          timeout=60, env=_environment())
    assert proc.returncode == status
    assert text in getattr(proc, stream)
