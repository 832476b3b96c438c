"""The first compile: fewer compiled functions, and the helper process that compiles part of the stages
on the second core (:mod:`bicycle_mb.model.kernels.compile_helper`).

The helper only changes where a kernel is compiled, never what: each test that runs it compares the
numbers against those of this process's kernels exactly (the same machine code from the same source
and types, so bit for bit).  The processes that compile into an empty cache take 5-10 s each.
"""

from __future__ import annotations

import json
import math
import os
import pickle
import subprocess
import sys
import time
from pathlib import Path

import numba
import numpy as np
import pytest

from bicycle_mb.model import kernels
from bicycle_mb.model.dynamics import CONSTANT_ENERGY, CONSTANT_SPEED, Bicycle
from bicycle_mb.model.kernels import compile_helper, jit
from bicycle_mb.model.reduced_ode import ReducedODE
from bicycle_mb.motion.simulate import simulate

ROOT = Path(__file__).resolve().parent.parent
BENCHMARK = ROOT / "models" / "meijaard2007_benchmark.toml"
POSIX_LOCKS = pytest.mark.skipif(compile_helper.fcntl is None, reason="the helper needs POSIX file locks")
TWO_CORES = pytest.mark.skipif(not compile_helper._enabled(), reason="no helper here (one core, or disabled)")

#: A short run in each mode, as a process prints it: every sampled column, as exact decimal strings.
RUN = """
import json, sys, warnings
{setup}
from bicycle_mb.model.dynamics import Bicycle
from bicycle_mb.motion.simulate import simulate
from bicycle_mb.model.kernels import compile_helper
bike = Bicycle.from_file({model!r})
out = {{}}
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    for mode in ("constant-energy", "constant-speed"):
        r = simulate(bike, mode=mode, duration=0.5, speed=4.6, initial={{"lean_rate": 0.5}})
        out[mode] = {{k: [repr(float(x)) for x in v] for k, v in r.columns.items()}}
helper = compile_helper._helper
out["helper_pid"] = None if helper is None else helper.pid
out["notices"] = sum(type(w.message).__name__ == "CompileNotice" for w in caught)
print(json.dumps(out))
"""


def _reference_run() -> dict:
    """The same run in this process (its kernels compiled or loaded as usual)."""
    bike = Bicycle.from_file(BENCHMARK)
    out = {}
    for mode in (CONSTANT_ENERGY, CONSTANT_SPEED):
        r = simulate(bike, mode=mode, duration=0.5, speed=4.6, initial={"lean_rate": 0.5})
        out[mode] = {k: [repr(float(x)) for x in v] for k, v in r.columns.items()}
    return out


def _run_process(cache: Path, setup: str = "", **env) -> dict:
    """:data:`RUN` in a new process with the numba cache folder ``cache``."""
    proc = subprocess.run([sys.executable, "-c", RUN.format(setup=setup, model=str(BENCHMARK))], cwd=ROOT,
                          capture_output=True, text=True, timeout=300,
                          env={**os.environ, "PYTHONPATH": str(ROOT), "NUMBA_CACHE_DIR": str(cache), **env})
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _gone(pid: int) -> bool:
    """Whether process ``pid`` has ended (no longer exists, or a zombie about to be reaped)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[0]
    except OSError:
        return True
    return state in ("Z", "X")


SIGNATURES = """
import json, sys
import numba
from bicycle_mb.model.dynamics import Bicycle
from bicycle_mb.model.reduced_ode import ReducedODE
from bicycle_mb.motion.simulate import simulate
from bicycle_mb.model.kernels import compile_helper
bike = Bicycle.from_file({model!r})
missing = []
for mode in ("constant-energy", "constant-speed"):
    simulate(bike, mode=mode, duration=0.5, speed=4.6, initial={{"lean_rate": 0.5}})
    ode = ReducedODE(bike, mode)
    ode.constraint_check(ode.y_from_state(bike.state(lean=0.1, rear_wheel_rate=-10.0)))
    for module, name, argtypes in compile_helper.helper_requests(numba.typeof(ode._ws)):
        dispatcher = getattr(__import__(module, fromlist=[name]), name)
        if tuple(argtypes) not in dispatcher.signatures:
            missing.append(f"{{name}}: {{argtypes}} not in {{dispatcher.signatures}}")
print(json.dumps(missing))
"""


def test_the_helper_compiles_the_signatures_the_runs_use(tmp_path):
    """What the helper compiles is what the runs call (HELPER_STAGES lists the argument types
    ReducedODE, the stepper and the stages pass, the kernels they call inside included; a change there
    makes the helper's work useless, and this fails).  In a process that compiles everything itself
    (an empty cache, no helper), so that the kernels compiled inside others list their signatures too
    (loaded from the cache they would not)."""
    proc = subprocess.run([sys.executable, "-c", SIGNATURES.format(model=str(BENCHMARK))], cwd=ROOT,
                          capture_output=True, text=True, timeout=600,
                          env={**os.environ, "PYTHONPATH": str(ROOT), "NUMBA_CACHE_DIR": str(tmp_path),
                               compile_helper.ENVIRONMENT: "0"})
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout.strip().splitlines()[-1]) == []


@TWO_CORES
def test_a_first_run_with_the_helper_gives_the_same_numbers_and_leaves_no_process(tmp_path):
    """Into an empty cache, with the helper: the same sampled numbers as this process's kernels, one
    CompileNotice, and the helper process gone when the run's process has ended."""
    out = _run_process(tmp_path / "cache")
    assert out["helper_pid"] is not None
    assert out["notices"] == 1
    reference = _reference_run()
    for mode in (CONSTANT_ENERGY, CONSTANT_SPEED):
        assert out[mode] == reference[mode]
    deadline = time.monotonic() + 10.0
    while not _gone(out["helper_pid"]) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _gone(out["helper_pid"])


@POSIX_LOCKS
def test_what_the_helper_compiled_is_loaded_not_compiled_again(tmp_path):
    """The helper alone into an empty cache, then a run with no helper: the run compiles none of the
    kernels the helper compiled (they load from the cache; their numbers are the same)."""
    cache = tmp_path / "cache"
    ode = ReducedODE(Bicycle.from_file(BENCHMARK), CONSTANT_ENERGY)
    requests = compile_helper.helper_requests(numba.typeof(ode._ws))
    code = (f"import sys; sys.path.insert(0, {str(ROOT)!r}); "
            "from bicycle_mb.model.kernels.compile_helper import helper_main; helper_main()")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), compile_helper.ENVIRONMENT: "0"}
    # (stdin stays open while it works: the helper exits when it closes, as when its starter has ended)
    helper = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    helper.stdin.write(pickle.dumps(requests))
    helper.stdin.flush()
    try:
        assert helper.wait(timeout=300) == 0, helper.stderr.read().decode()
    finally:
        helper.stdin.close()
        helper.stderr.close()
    setup = """
from numba.core import event
compiled = []
class Listener(event.Listener):
    def on_start(self, ev):
        compiled.append(ev.data["dispatcher"].py_func.__name__)
    def on_end(self, ev):
        pass
event.register("numba:compile", Listener())
import atexit
atexit.register(lambda: print(json.dumps({"compiled": compiled})))
"""
    proc = subprocess.run([sys.executable, "-c", RUN.format(setup=setup, model=str(BENCHMARK))], cwd=ROOT,
                          capture_output=True, text=True, timeout=300,
                          env={**env, "PYTHONPATH": str(ROOT)})
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    out, compiled = json.loads(lines[-2]), json.loads(lines[-1])["compiled"]
    assert {"stage_configure", "stage_rates"} <= set(compiled)  # (not the helper's: compiled here)
    assert not {name for _, name, _ in requests} & set(compiled)
    assert "accelerations" not in compiled  # (compiled by the helper inside stage_outputs)
    assert out[CONSTANT_ENERGY] == _reference_run()[CONSTANT_ENERGY]


@TWO_CORES
def test_a_helper_that_dies_or_cannot_start_leaves_the_run_working(tmp_path):
    """A helper killed as soon as it has started (mid-compile, holding a lock), and one that cannot be
    started: the run compiles what it needs itself, with the same numbers."""
    killed = """
import os, signal
from numba.core import event
class Killer(event.Listener):
    def on_start(self, ev):
        helper = compile_helper._helper
        if helper is not None and helper.poll() is None and ev.data["dispatcher"].py_func.__name__ == "pitch_solve":
            import time; time.sleep(1.0)  # (the helper is compiling by now, and holds its locks)
            os.kill(helper.pid, signal.SIGKILL)
    def on_end(self, ev):
        pass
event.register("numba:compile", Killer())
"""
    reference = _reference_run()
    out = _run_process(tmp_path / "killed", setup=killed)
    assert out["helper_pid"] is not None and out[CONSTANT_ENERGY] == reference[CONSTANT_ENERGY]
    no_python = "import sys; sys.executable = '/nonexistent/python'"
    out = _run_process(tmp_path / "no_python", setup=no_python)
    assert out["helper_pid"] is None and out[CONSTANT_SPEED] == reference[CONSTANT_SPEED]


EARLY = """
import json, sys, time
from bicycle_mb.model.kernels import compile_helper
helper = compile_helper._helper
print(json.dumps({"pid": None if helper is None else helper.pid}))
"""


@TWO_CORES
def test_the_helper_starts_at_import_only_where_the_first_stage_is_not_cached(tmp_path):
    """With an empty cache the helper is started when the kernels are imported (before any compile),
    and a process that then compiles nothing leaves no helper behind; with the first stage cached,
    none is started."""
    proc = subprocess.run([sys.executable, "-c", EARLY], cwd=ROOT, capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": str(ROOT), "NUMBA_CACHE_DIR": str(tmp_path / "empty")})
    assert proc.returncode == 0, proc.stderr
    pid = json.loads(proc.stdout.strip().splitlines()[-1])["pid"]
    assert pid is not None
    deadline = time.monotonic() + 10.0
    while not _gone(pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _gone(pid)
    # This process's cache holds the first stage once an evaluation has run (the process below uses
    # the same cache: the same environment).
    ode = ReducedODE(Bicycle.from_file(BENCHMARK), CONSTANT_ENERGY)
    ode(0.0, ode.y_from_state(ode.bicycle.state(lean=0.1, rear_wheel_rate=-10.0)))
    proc = subprocess.run([sys.executable, "-c", EARLY], cwd=ROOT, capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout.strip().splitlines()[-1])["pid"] is None


def test_own_first_is_compiled_here_after_the_first_stage_outside_any_other_compile(monkeypatch):
    """What the run's process takes from the helper's list right after its first stage
    (OWN_FIRST): those requests, in the list's order, taken off the list, once; nothing while this
    process is inside another kernel's compile (it holds a lock), until it is not."""
    requests = [("m", name, ()) for name in ("stage_accelerations", *compile_helper.OWN_FIRST, "stage_rows")]
    compiled = []
    monkeypatch.setattr(compile_helper, "_pending", list(requests))
    monkeypatch.setattr(compile_helper, "_own_first", list(compile_helper.OWN_FIRST))
    monkeypatch.setattr(compile_helper, "_compile_request", lambda *r: compiled.append(r[1]) or True)
    monkeypatch.setattr(compile_helper, "_holds_any", lambda: True)
    compile_helper._compile_own_first()
    assert compiled == [] and compile_helper._own_first == list(compile_helper.OWN_FIRST)
    monkeypatch.setattr(compile_helper, "_holds_any", lambda: False)
    compile_helper._compile_own_first()
    assert compiled == list(compile_helper.OWN_FIRST)
    assert compile_helper._pending == [requests[0], requests[-1]] and compile_helper._own_first == []
    compile_helper._compile_own_first()
    assert compiled == list(compile_helper.OWN_FIRST)
    assert set(compile_helper.OWN_FIRST) <= {name for _, name, _ in compile_helper.HELPER_STAGES}


@POSIX_LOCKS
def test_a_lock_held_elsewhere_is_waited_for_then_given_up(tmp_path, monkeypatch):
    """A kernel's lock held by another process: taking it waits, and after LOCK_TIMEOUT gives up (the
    kernel is then compiled regardless); once the other process has let go it is taken at once."""
    path = tmp_path / "kernel.compile-lock"
    holder = subprocess.Popen([sys.executable, "-c", (
        "import fcntl, sys, time; f = open(sys.argv[1], 'w'); fcntl.flock(f, fcntl.LOCK_EX); "
        "print('held', flush=True); sys.stdin.read()"), str(path)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
        text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        monkeypatch.setattr(compile_helper, "LOCK_TIMEOUT", 0.3)
        t0 = time.monotonic()
        assert compile_helper._acquire("test.kernel", str(path)) is False
        assert time.monotonic() - t0 >= 0.3
    finally:
        holder.stdin.close()
        holder.wait(timeout=10)
    assert compile_helper._acquire("test.kernel", str(path)) is True
    assert compile_helper._acquire("test.kernel", str(path)) is True  # (this process's again: a count)
    compile_helper._release("test.kernel")
    compile_helper._release("test.kernel")
    assert "test.kernel" not in compile_helper._held


STEAL = """
import fcntl, json, os, threading, time
from bicycle_mb.model import kernels
from bicycle_mb.model.kernels import compile_helper
from numba.core import types
c1 = types.Array(types.float64, 1, "C")
c2 = types.Array(types.float64, 2, "C")
wanted = kernels.stage_outputs._cache
other = open(wanted._lock_path, "w")  # (another open file: another holder, as another process)
fcntl.flock(other, fcntl.LOCK_EX)
compile_helper._pending[:] = [("bicycle_mb.model.kernels.outputs", "nordsieck", (c2, types.float64, c1))]
t0 = time.monotonic()  # before the timer starts: the lock is let go at least 2.0 s after t0
threading.Timer(2.0, other.close).start()
got = compile_helper._acquire(wanted._key, wanted._lock_path)
waited = time.monotonic() - t0
compile_helper._release(wanted._key)
print(json.dumps({"got": got, "waited": waited, "stolen": [str(s) for s in kernels.nordsieck.signatures],
                  "pending": len(compile_helper._pending), "held": len(compile_helper._held)}))
"""


@POSIX_LOCKS
def test_a_wait_for_a_lock_compiles_what_the_helper_has_not_got_to(tmp_path):
    """While it waits for a kernel another process holds, a process that holds no lock compiles the
    helper's requests nobody has taken (here nordsieck, into an empty cache), then takes the lock."""
    proc = subprocess.run([sys.executable, "-c", STEAL], cwd=ROOT, capture_output=True, text=True, timeout=300,
                          env={**os.environ, "PYTHONPATH": str(ROOT), "NUMBA_CACHE_DIR": str(tmp_path)})
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["got"] is True and out["waited"] >= 2.0
    assert out["stolen"] == ["(Array(float64, 2, 'C', False, aligned=True), float64, "
                             "Array(float64, 1, 'C', False, aligned=True))"]
    assert out["pending"] == 0 and out["held"] == 0


def test_every_kernel_has_the_shared_cache():
    """numba's dispatcher keeps its cache as ``_cache`` (private: the helper relies on it)."""
    for name in ("stage_configure", "stage_outputs", "stage_rows", "lsoda_sample", "mass_centre_z",
                 "singularity_of_rows"):
        cache = getattr(kernels, name)._cache
        assert isinstance(cache, compile_helper.SharedCache)
        assert callable(cache.load_overload) and callable(cache.save_overload)


def test_kernels_have_no_c_callable_wrapper():
    """jit.OPTIONS drops numba's C-callable wrapper where this numba has the option (it does): the
    kernels are compiled with it, and a function compiled with it has no such wrapper in its code."""
    assert jit.OPTIONS == {"no_cfunc_wrapper": True}
    for dispatcher in (kernels.stage_configure, kernels.stage_outputs, kernels.lsoda_sample, kernels.multipliers):
        assert dispatcher.targetoptions["no_cfunc_wrapper"] is True
    for options, wrapped in (({}, True), (jit.OPTIONS, False)):
        function = numba.njit(**options)(lambda x: x + 1.0)
        function(1.0)
        cres = function.overloads[function.signatures[0]]
        assert (cres.fndesc.llvm_cfunc_wrapper_name in cres.library.get_llvm_str()) is wrapped


def test_singularity_of_rows_propagates_nan_as_numpy_min_max_do():
    """The smallest over largest singular value by a loop (no sv.min() / sv.max()): a NaN among the
    rows gives a NaN ratio, as numpy's min and max propagate it."""
    dep = np.array([0, 1, 2, 3, 7], dtype=np.int64)
    A = np.random.default_rng(3).normal(size=(5, 8))
    A[2, dep[3]] = math.nan
    _, rcond = kernels.singularity_of_rows(A, dep, np.zeros((5, 5)), np.zeros(5, dtype=np.int64), np.zeros(64))
    assert math.isnan(rcond)


@pytest.mark.parametrize("value, enabled", [("0", False), ("false", False), (" OFF ", False), ("no", False),
                                            ("1", True), ("yes", True)])
def test_the_environment_switch_reads_the_usual_spellings_of_off(monkeypatch, value, enabled):
    monkeypatch.setattr(compile_helper.os, "sched_getaffinity", lambda pid: {0, 1}, raising=False)
    monkeypatch.setenv(compile_helper.ENVIRONMENT, value)
    assert compile_helper._enabled() is (enabled and compile_helper.fcntl is not None)


def test_a_forked_copy_does_not_use_the_helper_of_the_process_it_was_forked_from(monkeypatch):
    """The helper belongs to the process that started it: in a forked copy (another pid) there is
    none of its own, so that the copy never writes requests into the other's helper."""
    started = object()
    monkeypatch.setattr(compile_helper, "_helper", started)
    monkeypatch.setattr(compile_helper, "_helper_owner", os.getpid())
    assert compile_helper._own_helper() is started
    monkeypatch.setattr(compile_helper, "_helper_owner", os.getpid() + 1)
    assert compile_helper._own_helper() is None


FORKED = """
import os, subprocess, sys, time
from bicycle_mb.model.kernels import compile_helper
# A stand-in helper that says when its stdin reaches end of file.
helper = subprocess.Popen([sys.executable, "-c", "import sys; sys.stdin.buffer.read(); print('eof', flush=True)"],
                          stdin=subprocess.PIPE, stdout=subprocess.PIPE)
compile_helper._helper, compile_helper._helper_owner = helper, os.getpid()
child = os.fork()
if child == 0:  # the copy lives on for 5 s, as a long forked worker would
    time.sleep(5.0)
    os._exit(0)
t0 = time.monotonic()
helper.stdin.close()  # what the starter's end does
helper.stdout.readline()
print(round(time.monotonic() - t0, 2))
os.kill(child, 9)
os.waitpid(child, 0)
"""


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")
def test_a_forked_copy_does_not_keep_the_helper_waiting():
    """The helper's stdin reaches end of file when its starter lets go of it, even while a forked
    copy of the starter lives on (the copy's descriptor is released at the fork)."""
    proc = subprocess.run([sys.executable, "-c", FORKED], cwd=ROOT, capture_output=True, text=True, timeout=60,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert proc.returncode == 0, proc.stderr
    assert float(proc.stdout.strip().splitlines()[-1]) < 2.0  # not the copy's 5 s


def test_a_stage_saved_here_triggers_own_first_and_a_helper_kernel_does_not(tmp_path, monkeypatch):
    """SharedCache.save_overload: after a stage's version is saved (and its lock let go), the
    process compiles OWN_FIRST (while any of it is left); after another kernel's, it does not."""
    saved, triggered = [], []

    class Cache:
        cache_path = str(tmp_path)

        def save_overload(self, sig, data):
            saved.append(sig)

    def stage_example():
        pass

    def helper_example():
        pass

    monkeypatch.setattr(compile_helper, "_own_first", ["sample_outputs"])
    monkeypatch.setattr(compile_helper, "_compile_own_first", lambda: triggered.append(True))
    compile_helper.SharedCache(Cache(), helper_example).save_overload("sig-1", None)
    assert saved == ["sig-1"] and triggered == []
    compile_helper.SharedCache(Cache(), stage_example).save_overload("sig-2", None)
    assert saved == ["sig-1", "sig-2"] and triggered == [True]
    monkeypatch.setattr(compile_helper, "_own_first", [])
    compile_helper.SharedCache(Cache(), stage_example).save_overload("sig-3", None)
    assert triggered == [True]
