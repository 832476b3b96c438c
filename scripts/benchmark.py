"""Performance harness: what one simulation, linearization and eigenvalue sweep cost on this machine.

Reads the embedded benchmark bicycle and the shipped transient scenario
(``scenarios/transient_4p6_constant_energy.toml``, with plots switched off in a temporary copy);
writes nothing but a temporary output folder, removed afterwards.  Prints the median and spread
(min-max) over repeated runs of:

* ``rhs``: one right-hand-side evaluation of the integrated system, each mode (s);
* ``transient``: the 5 s transient at 4.6 m/s with lean rate 0.5 rad/s, rtol 1e-10, atol 1e-12, the
  default integrator (LSODA) and output every 0.01 s (501 sampled rows with forces, energies and
  residuals), each mode (wall time s; evaluations, steps, final residuals and energy drift
  alongside, and the same run without the output samples and with DOP853 for comparison);
* ``linearize``: one full finite-difference linearization, each mode (s);
* ``eig_sweep_1000``: analytic eigenvalues at 1000 speeds (s);
* ``verify``: one :func:`bicycle_mb.verify` of the embedded benchmark bicycle in a process that has
  loaded the compiled kernels (s), and ``verify_process``: a whole ``python -m bicycle_mb verify
  --json`` process from a cold start with the kernels in the cache (issue 11's target: 5 s);
* ``simulate_process``: a whole ``python -m bicycle_mb simulate`` process on the transient
  scenario, from a cold start (s), with the compiled kernels in numba's on-disk cache; with
  ``--empty-cache`` also once with an empty cache (``simulate_process_empty_cache``: what the first
  run after installing costs).

    python scripts/benchmark.py [--json] [--repeat N] [--empty-cache]

With ``--json`` it prints one object whose values are medians in seconds (``rhs``, ``transient``
and ``linearize`` each with ``constant_energy`` and ``constant_speed``), plus ``spread`` (min, max
per item), ``transient_details``, ``targets`` (the issue's targets, s, and whether each is met) and
``machine``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np

from bicycle_mb import benchmark_coefficients
from bicycle_mb.model.dynamics import MODES, Bicycle
from bicycle_mb.model.reduced_ode import ReducedODE
from bicycle_mb.linear.eigen import eigenvalues
from bicycle_mb.linear.linearize import linearize
from bicycle_mb.model.parameters import benchmark_parameters
from bicycle_mb.motion.simulate import simulate

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "scenarios" / "transient_4p6_constant_energy.toml"
SPEED, LEAN_RATE, DURATION = 4.6, 0.5, 5.0


def _key(mode: str) -> str:
    return mode.replace("-", "_")


def _stats(samples: list[float]) -> tuple[float, list[float]]:
    return statistics.median(samples), [min(samples), max(samples)]


def time_rhs(bike: Bicycle, mode: str, repeat: int, n: int = 2000) -> list[float]:
    rate = -SPEED / bike.parameters.rR
    ode = ReducedODE(bike, mode, rear_wheel_rate=rate)
    # A generic state: leaned, steered, turning, so every term is exercised.
    y = ode.y_from_state(bike.state(lean=0.1, steer=0.05, lean_rate=0.5, steer_rate=0.2, rear_wheel_rate=rate))
    ode(0.0, y)
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(n):
            ode(0.0, y)
        out.append((time.perf_counter() - t0) / n)
    return out


def _run_transient(bike: Bicycle, mode: str, repeat: int, **settings):
    """``repeat`` timed runs after one untimed one (which loads the compiled kernels)."""
    out, last = [], None
    for _ in range(repeat + 1):
        t0 = time.perf_counter()
        last = simulate(bike, mode=mode, duration=DURATION, speed=SPEED, initial={"lean_rate": LEAN_RATE},
                        rtol=1e-10, atol=1e-12, **settings)
        out.append(time.perf_counter() - t0)
    return out[1:], last


def time_transient(bike: Bicycle, mode: str, repeat: int):
    out, last = _run_transient(bike, mode, repeat)
    s = last.summary()
    details = {k: s[k] for k in ("status", "method", "n_rhs", "n_steps", "n_samples", "max_holonomic_residual",
                                 "max_nonholonomic_residual", "energy_drift_relative")}
    bare, run = _run_transient(bike, mode, repeat, sample_interval=DURATION)
    details["without_samples_s"] = statistics.median(bare)
    dop, run = _run_transient(bike, mode, repeat, method="DOP853")
    details["dop853_s"], details["dop853_n_rhs"] = statistics.median(dop), run.n_rhs
    return out, details


def time_linearize(bike: Bicycle, mode: str, repeat: int) -> list[float]:
    linearize(bike, speed=5.0, mode=mode)  # untimed: loads the compiled kernels
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        linearize(bike, speed=5.0, mode=mode)
        out.append(time.perf_counter() - t0)
    return out


def time_eig_sweep(repeat: int) -> list[float]:
    coeffs = benchmark_coefficients(benchmark_parameters())
    speeds = np.linspace(0.0, 10.0, 1000)
    eigenvalues(coeffs, speeds, characteristic=False)
    out = []
    for _ in range(max(repeat, 20)):
        t0 = time.perf_counter()
        eigenvalues(coeffs, speeds, characteristic=False)
        out.append(time.perf_counter() - t0)
    return out


def time_simulate_process(repeat: int, empty_cache: bool = False) -> list[float]:
    """A whole ``bicycle-mb simulate`` process on the transient scenario with plots off.  The shipped
    scenario is copied with its model path made absolute and ``[output] plots = false``.  With
    ``empty_cache`` each process gets a new empty numba cache folder (``NUMBA_CACHE_DIR``), so it
    compiles the kernels first."""
    data = tomllib.loads(SCENARIO.read_text())
    model = (SCENARIO.parent / data["model"]).resolve()
    lines = [f"model = {json.dumps(model.as_posix())}"]
    lines += [f"{k} = {json.dumps(v)}" for k, v in data.items() if not isinstance(v, dict) and k != "model"]
    for table, values in data.items():
        if isinstance(values, dict) and table != "output":
            lines.append(f"[{table}]")
            lines += [f"{k} = {json.dumps(v)}" for k, v in values.items()]
    output = {**data.get("output", {}), "plots": False}
    lines.append("[output]")
    lines += [f"{k} = {json.dumps(v)}" for k, v in output.items()]
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        scenario = Path(tmp) / SCENARIO.name
        scenario.write_text("\n".join(lines) + "\n")
        for i in range(repeat):
            env = dict(os.environ)
            if empty_cache:
                env["NUMBA_CACHE_DIR"] = str(Path(tmp) / f"numba-cache-{i}")
            t0 = time.perf_counter()
            proc = subprocess.run([sys.executable, "-m", "bicycle_mb", "simulate", str(scenario), "--out",
                                   str(Path(tmp) / f"out{i}"), "--json"], capture_output=True, text=True, env=env)
            out.append(time.perf_counter() - t0)
            if proc.returncode != 0:
                raise SystemExit(f"simulate process failed: {proc.stderr}")
    return out


def time_verify(bike: Bicycle, repeat: int) -> list[float]:
    """One whole verification in this process, after an untimed one (which loads the kernels)."""
    from bicycle_mb.verification.verify import verify

    verify(bike)
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        report = verify(bike)
        out.append(time.perf_counter() - t0)
        if not report.passed:
            raise SystemExit(f"verify failed: {[c.name for c in report.failed]}")
    return out


def time_verify_process(repeat: int) -> list[float]:
    """A whole ``python -m bicycle_mb verify --json`` process on the embedded benchmark bicycle, with
    the compiled kernels in numba's cache (one untimed process first makes sure they are)."""
    out = []
    for i in range(repeat + 1):
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, "-m", "bicycle_mb", "verify", "--json"], capture_output=True,
                              text=True, cwd=ROOT)
        if i:
            out.append(time.perf_counter() - t0)
        if proc.returncode != 0:
            raise SystemExit(f"verify process failed: {proc.stderr}")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", action="store_true", help="print one JSON object of medians (s)")
    ap.add_argument("--repeat", type=int, default=7, help="repetitions per item (default 7)")
    ap.add_argument("--empty-cache", action="store_true",
                    help="also time one simulate process that compiles the kernels into an empty cache")
    args = ap.parse_args(argv)
    bike = Bicycle(benchmark_parameters())
    say = (lambda *a: None) if args.json else (lambda *a: print(*a, file=sys.stderr, flush=True))

    result: dict = {"rhs": {}, "transient": {}, "linearize": {}, "spread": {}, "transient_details": {}}
    for mode in MODES:
        k = _key(mode)
        say(f"rhs {mode}")
        result["rhs"][k], result["spread"][f"rhs.{k}"] = _stats(time_rhs(bike, mode, args.repeat))
        say(f"transient {mode}")
        samples, details = time_transient(bike, mode, args.repeat)
        result["transient"][k], result["spread"][f"transient.{k}"] = _stats(samples)
        result["transient_details"][k] = details
        say(f"linearize {mode}")
        result["linearize"][k], result["spread"][f"linearize.{k}"] = _stats(time_linearize(bike, mode, args.repeat))
    say("eigenvalue sweep")
    result["eig_sweep_1000"], result["spread"]["eig_sweep_1000"] = _stats(time_eig_sweep(args.repeat))
    say("verify")
    result["verify"], result["spread"]["verify"] = _stats(time_verify(bike, max(1, args.repeat // 2)))
    say("verify process")
    result["verify_process"], result["spread"]["verify_process"] = _stats(time_verify_process(max(1, args.repeat // 2)))
    say("simulate process")
    result["simulate_process"], result["spread"]["simulate_process"] = _stats(time_simulate_process(args.repeat))
    if args.empty_cache:
        say("simulate process, empty kernel cache")
        result["simulate_process_empty_cache"] = statistics.median(time_simulate_process(1, empty_cache=True))
    result["targets"] = _targets(result)
    result["machine"] = {"python": platform.python_version(), "processor": platform.machine(),
                         "cpus": os.cpu_count()}
    if args.json:
        print(json.dumps(result, indent=1))
        return 0
    print(f"{'item':<34} {'median':>12} {'min':>12} {'max':>12}")
    rows = [(f"rhs {m}", result["rhs"][_key(m)], f"rhs.{_key(m)}") for m in MODES]
    rows += [(f"transient {m}", result["transient"][_key(m)], f"transient.{_key(m)}") for m in MODES]
    rows += [(f"linearize {m}", result["linearize"][_key(m)], f"linearize.{_key(m)}") for m in MODES]
    rows += [("eig sweep, 1000 speeds", result["eig_sweep_1000"], "eig_sweep_1000"),
             ("verify, in process", result["verify"], "verify"),
             ("verify process", result["verify_process"], "verify_process"),
             ("simulate process", result["simulate_process"], "simulate_process")]
    for label, median, key in rows:
        lo, hi = result["spread"][key]
        print(f"{label:<34} {_fmt(median):>12} {_fmt(lo):>12} {_fmt(hi):>12}")
    if "simulate_process_empty_cache" in result:
        print(f"{'simulate process, empty kernel cache':<34} {_fmt(result['simulate_process_empty_cache']):>12}")
    for mode in MODES:
        d = result["transient_details"][_key(mode)]
        print(f"transient {mode}: {d['status']}, {d['method']}, {d['n_rhs']} evaluations, {d['n_steps']} steps, "
              f"{d['n_samples']} samples, residuals {d['max_holonomic_residual']:.1e} m / "
              f"{d['max_nonholonomic_residual']:.1e} m/s, energy drift {d['energy_drift_relative']:.1e}; "
              f"{_fmt(d['without_samples_s'])} without the samples, {_fmt(d['dop853_s'])} with DOP853 "
              f"({d['dop853_n_rhs']} evaluations)")
    print("targets: " + ", ".join(f"{k} {'met' if v['met'] else 'MISSED'}" for k, v in result["targets"].items()))
    return 0


#: The issues' targets on this machine (s): right-hand side, transient, linearization (each mode),
#: 1000-speed eigen sweep, whole simulate process (issue 6); whole verify process (issue 11).
TARGETS = {"rhs": 25e-6, "transient": 30e-3, "linearize": 50e-3, "eig_sweep_1000": 10e-3, "simulate_process": 1.5,
           "verify_process": 5.0}


def _targets(result: dict) -> dict:
    out = {}
    for item, limit in TARGETS.items():
        value = result[item]
        worst = max(value.values()) if isinstance(value, dict) else value
        out[item] = {"target_s": limit, "worst_median_s": worst, "met": worst <= limit}
    return out


def _fmt(seconds: float) -> str:
    if seconds >= 1.0:
        return f"{seconds:.2f} s"
    return f"{seconds * 1e6:.1f} us" if seconds < 1e-3 else f"{seconds * 1e3:.2f} ms"


if __name__ == "__main__":
    raise SystemExit(main())
