"""The end of a ``bicycle-mb`` process: its exit status, without the interpreter's teardown.

After a command has returned, a process that imported numba, LLVM and Pinocchio still spends
0.1-0.15 s (on the 2-core development host) freeing their objects one by one: module dictionaries,
numba's typing and lowering registries, LLVM modules.  None of that teardown is needed by then.
Every output file is already whole and closed: written to a temporary name, then renamed
(:mod:`bicycle_mb.motion.output`, :mod:`bicycle_mb.studies.store`).  So :func:`end_process` does what the teardown does that matters, and
skips the rest:

1. it runs the exit handlers registered with :mod:`atexit`: numba's, :mod:`multiprocessing`'s (which
   end and join the child processes), the :class:`weakref.finalize` objects (temporary folders), and
   a coverage tool's or a profiler's where one is registered;
2. it flushes ``sys.stdout`` and ``sys.stderr`` (a closed pipe on stdout, as in ``| head``, is
   silenced, as :func:`bicycle_mb.cli.main.main` does);
3. it ends the process at once with the exit status (:func:`os._exit`).

It falls back to the normal exit (``sys.exit``) wherever the interpreter may still be needed: a
non-daemon thread other than the main one is alive (the interpreter would wait for it; daemon
threads, such as the compile helper's reaper, it would stop anyway), a tracer or profiler is
installed through :func:`sys.settrace` or :func:`sys.setprofile` (``python -m cProfile``, ``trace``
and debuggers write their results after the program), the interpreter has no
``atexit._run_exitfuncs`` (not CPython), or ``BICYCLE_MB_FAST_EXIT=0`` is set.

Only the process entry points call it (``python -m bicycle_mb`` and the ``bicycle-mb`` script,
through :func:`run`); :func:`bicycle_mb.cli.main.main` itself returns the status, so that it can
run inside another program (the tests).
"""

from __future__ import annotations

import atexit
import os
import sys
import threading
from typing import NoReturn

from .main import main

__all__ = ["end_process", "fast_exit_possible", "run"]

#: The environment variable that turns the fast exit off (``0``); any other value, or none, leaves it on.
FAST_EXIT_ENV = "BICYCLE_MB_FAST_EXIT"


def fast_exit_possible() -> bool:
    """Whether this process can end without the interpreter's teardown (module docstring)."""
    return (os.environ.get(FAST_EXIT_ENV, "1") != "0"
            and callable(getattr(atexit, "_run_exitfuncs", None))
            and _only_daemon_threads()
            and sys.gettrace() is None and sys.getprofile() is None)


def _only_daemon_threads() -> bool:
    """Whether every thread but the main one is a daemon (the interpreter's exit would not wait)."""
    main = threading.main_thread()
    return all(t.daemon for t in threading.enumerate() if t is not main)


def _flush(stream) -> bool:
    """Flush ``stream``; False if it could not be (a closed pipe, a closed or missing stream)."""
    try:
        if stream is not None:
            stream.flush()
        return True
    except (OSError, ValueError):
        return False


def end_process(status: int) -> NoReturn:
    """End the process with exit status ``status`` (0-255), the fast way where it is possible."""
    status = int(status)
    if not fast_exit_possible():
        sys.exit(status)
    atexit._run_exitfuncs()
    if not _only_daemon_threads():  # an exit handler started a thread: let the interpreter wait
        sys.exit(status)
    _flush(sys.stdout)
    _flush(sys.stderr)
    os._exit(status)


def run(argv: list[str] | None = None) -> NoReturn:
    """The process entry point: run the command line (:func:`bicycle_mb.cli.main.main`) and end the
    process with its exit status (:func:`end_process`)."""
    end_process(main(argv))
