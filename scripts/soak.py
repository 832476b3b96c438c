"""Seeded fuzz of ``bicycle-mb simulate``: bad scenario files, random valid scenarios, signals and disk
faults, each case checked for a clean ending.

Reads nothing but the shipped benchmark model; writes scenario files and output folders under a
temporary folder (removed at the end) and prints one line per class and the failures (``--json``: one
JSON object).  Exit status 0 when every case ended cleanly, 1 otherwise.

    python3 scripts/soak.py [--seed S] [--bad N] [--valid N] [--signals N] [--faults N] [--json]

Classes and what a clean ending is:

* ``bad``: a valid scenario corrupted at random (an encoding, binary bytes, a value out of range or of
  the wrong type, an unknown or missing key, broken TOML, a FIFO, a link to /dev/zero, a folder, a NUL in
  the path, an oversized file): exit 2, one line ``bicycle-mb: error: <file>: ...`` on stderr, nothing on
  stdout, no traceback, no output file.
* ``valid``: random settings inside their ranges: exit status as the run's status says (0 or 1; 2 only
  for an initial state that cannot be made consistent), a whole CSV with as many rows as the summary
  says, the summary listing every file with its size, no lock or temporary file left, within a time
  bound.
* ``signals`` (subprocesses): SIGINT or SIGTERM at a random time from just before the command line's
  start-up (its imports) to well into the run: exit 130, no traceback; if a summary was written its status
  is ``interrupted`` and its CSV whole.
* ``faults``: a random file's write fails with a random errno: exit 74, the message names that file, no
  summary, no temporary file or lock left.

The test suite runs a few hundred cases of this (tests/test_fuzz.py); the README reports a long run.
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import io
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from bicycle_mb.cli import main  # noqa: E402
from bicycle_mb.cli.registry import EXIT_STATUS  # noqa: E402
from bicycle_mb.motion import output  # noqa: E402
from bicycle_mb.motion.output import LOCK_FILE, SUMMARY_FILE, TEMP_PREFIX, read_trajectory_csv  # noqa: E402

BENCHMARK_TOML = ROOT / "models" / "meijaard2007_benchmark.toml"
#: Wall-time bound of one in-process run (s): a valid case taking longer counts as a hang.
TIME_BOUND = 60.0

VALID = f"""model = "{BENCHMARK_TOML}"
mode = "constant-energy"
duration = 0.2
speed = 4.6

[initial]
lean_rate = 0.5

[output]
plots = false
"""

#: (key, table, bad values as TOML text) for the value corruptions.
BAD_VALUES = [
    ("duration", "", ["0", "-1.0", "1e-300", "1e300", "nan", "inf", "'5 s'", "true", "1" + "0" * 400, "[1]"]),
    ("speed", "", ["1e300", "-1e300", "nan", "inf", "'fast'", "-" + "9" * 330]),
    ("fall_lean", "", ["0", "2.0", "-0.5", "nan", "1.5707963267948966"]),
    ("mode", "", ["'coasting'", "1", "''"]),
    ("lean", "initial", ["2.0", "-1.4", "inf", "nan", "'x'"]),
    ("steer", "initial", ["4.0", "-1e10", "nan"]),
    ("yaw", "initial", ["100.0", "1e300", "nan"]),
    ("lean_rate", "initial", ["1e10", "-1e300", "nan", "inf"]),
    ("steer_rate", "initial", ["1e12", "nan"]),
    ("pitch", "initial", ["0.1"]),
    ("lean_torque", "loads", ["1e300", "-1e20", "nan", "'1 N m'"]),
    ("steer_torque", "loads", ["1e300", "1e18", "-inf"]),
    ("drag_area", "loads", ["-0.5", "1e300", "nan"]),
    ("air_density", "loads", ["-1.0", "inf"]),
    ("wind", "loads", ["3.0"]),
    ("method", "integrator", ["'Euler'", "3", "'lsoda'"]),
    ("rtol", "integrator", ["0.0", "1e-17", "0.5", "-1e-6", "nan", "1e-300"]),
    ("atol", "integrator", ["0.0", "1e-300", "1.0", "-1.0"]),
    ("max_step", "integrator", ["0.0", "-1.0", "1e-300", "1e-12", "nan"]),
    ("sample_interval", "output", ["0", "1e-9", "1e-300", "-0.01", "inf"]),
    ("plots", "output", ["'yes'", "1"]),
    ("colour", "", ["'red'"]),
]


def _with_value(text: str, table: str, key: str, value: str) -> str:
    lines = [line for line in text.splitlines() if not (line.split("=")[0].strip() == key and "=" in line)]
    text = "\n".join(lines) + "\n"
    if not table:
        return f"{key} = {value}\n" + text
    if f"[{table}]" in text:
        return text.replace(f"[{table}]\n", f"[{table}]\n{key} = {value}\n")
    return text + f"\n[{table}]\n{key} = {value}\n"


def bad_case(rng: random.Random, folder: Path, i: int) -> tuple[str, str]:
    """Write one bad scenario; returns (its path as given to the command, the class of corruption)."""
    path = folder / f"bad{i}.toml"
    kind = rng.choice(["value"] * 6 + ["latin-1", "utf-16", "binary", "toml", "missing", "special", "pulse"])
    if kind == "value":
        key, table, values = rng.choice(BAD_VALUES)
        path.write_text(_with_value(VALID, table, key, rng.choice(values)))
        kind = f"value:{table + '.' if table else ''}{key}"
    elif kind == "latin-1":
        path.write_bytes(b"# 28.6\xb0/s\n" + VALID.encode())
    elif kind == "utf-16":
        path.write_bytes(VALID.encode("utf-16"))
    elif kind == "binary":
        path.write_bytes(bytes(rng.randrange(256) for _ in range(rng.randrange(1, 2000))))
    elif kind == "toml":
        text = VALID
        cut = rng.randrange(1, len(text))
        path.write_text(text[:cut] + rng.choice(["= =", "[[", "\"", "[initial", "x = [1,"]) + text[cut:])
    elif kind == "missing":
        key = rng.choice(["model", "mode", "duration", "speed"])
        path.write_text("\n".join(line for line in VALID.splitlines() if not line.startswith(key + " ")))
        kind = f"missing:{key}"
    elif kind == "pulse":
        magnitude, start, length = rng.choice([("1.0", "0.1", "1e-300"), ("1e300", "0.0", "0.1"),
                                               ("1.0", "1e-300", "0.1"), ("nan", "0.1", "0.1"),
                                               ("1.0", "-1.0", "0.1")])
        path.write_text(VALID + f"\n[loads.steer_torque_pulse]\nmagnitude = {magnitude}\nstart = {start}\n"
                                f"duration = {length}\n")
    else:
        special = rng.choice(["fifo", "zero", "folder", "absent", "nul", "oversized", "model"])
        kind = f"special:{special}"
        if special == "fifo":
            os.mkfifo(path)
        elif special == "zero":
            path.symlink_to("/dev/zero")
        elif special == "folder":
            path.mkdir()
        elif special == "nul":
            return str(path) + "\0x", kind
        elif special == "oversized":
            path.write_bytes(b"#" * (1 << 20) + b"\n" + VALID.encode())
        elif special == "model":
            bad_model = folder / f"model{i}.toml"
            bad_model.write_bytes(b"\xff\xfe" + os.urandom(64))
            path.write_text(VALID.replace(str(BENCHMARK_TOML), str(bad_model)))
    return str(path), kind


def valid_case(rng: random.Random, folder: Path, i: int) -> Path:
    """Write one scenario with random settings inside their ranges."""
    u = rng.uniform
    method = rng.choice(["LSODA"] * 4 + ["DOP853", "RK45", "Radau", "BDF", "RK23"])
    rtol = 10 ** u(-11, -5) if method != "RK23" else 10 ** u(-8, -5)
    lines = [f'model = "{BENCHMARK_TOML}"', f'mode = "{rng.choice(["constant-energy", "constant-speed"])}"',
             f"duration = {u(0.02, 1.0)!r}", f"speed = {rng.choice([u(-3, 10), u(0, 8), 0.0])!r}",
             "[initial]", f"lean = {u(-0.3, 0.3)!r}", f"steer = {u(-0.3, 0.3)!r}", f"yaw = {u(-3, 3)!r}",
             f"lean_rate = {u(-2, 2)!r}", f"steer_rate = {u(-3, 3)!r}",
             "[loads]", f"lean_torque = {rng.choice([0.0, u(-20, 20)])!r}",
             f"steer_torque = {rng.choice([0.0, u(-5, 5)])!r}", f"drag_area = {rng.choice([0.0, u(0, 1)])!r}"]
    if rng.random() < 0.3:
        lines += ["[loads.steer_torque_pulse]", f"magnitude = {u(-10, 10)!r}", f"start = {u(0, 0.5)!r}",
                  f"duration = {10 ** u(-4, -1)!r}"]
    atol = max(rtol * 10 ** u(-3, 0), 1e-13)  # (ATOL_MIN is 2.2e-14)
    lines += ["[integrator]", f'method = "{method}"', f"rtol = {rtol!r}", f"atol = {atol!r}"]
    if rng.random() < 0.3:
        lines.append(f"max_step = {10 ** u(-3, 0)!r}")
    lines += ["[output]", f"sample_interval = {10 ** u(-3, -0.5)!r}", "plots = false"]
    path = folder / f"valid{i}.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


class _Hang(BaseException):
    pass


def _call(argv: list[str], bound: float = TIME_BOUND) -> tuple[int, str, str, float]:
    """``main(argv)`` in this process with stdout and stderr captured and a wall-time bound."""
    def alarm(signum, frame):
        raise _Hang()

    previous = signal.signal(signal.SIGALRM, alarm)
    out, err = io.StringIO(), io.StringIO()
    start = time.perf_counter()
    signal.setitimer(signal.ITIMER_REAL, bound)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(argv)
    except _Hang:
        code = -1
    except BaseException as exc:  # a traceback the user would have seen
        code = -2
        err.write(f"Traceback (raised {type(exc).__name__}: {exc})\n")
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    return code, out.getvalue(), err.getvalue(), time.perf_counter() - start


def _whole_output(folder: Path) -> str | None:
    """None when ``folder`` holds one whole run (summary listing every other file with its size, the
    CSV as long as the summary says, no lock or temporary file), else what is wrong."""
    names = sorted(p.name for p in folder.iterdir())
    if any(n.startswith(TEMP_PREFIX) or n == LOCK_FILE for n in names):
        return f"left behind: {names}"
    summary = json.loads((folder / SUMMARY_FILE).read_text())
    if sorted([*summary["files"], SUMMARY_FILE]) != names:
        return f"summary lists {sorted(summary['files'])}, folder holds {names}"
    for name, size in summary["files"].items():
        if (folder / name).stat().st_size != size:
            return f"{name}: {size} bytes in the summary, {(folder / name).stat().st_size} on disk"
    rows = read_trajectory_csv(folder / "trajectory.csv")
    if len(rows["t"]) != summary["n_samples"] or rows["t"][-1] != summary["t_end"]:
        return f"CSV has {len(rows['t'])} rows to t = {rows['t'][-1]}, summary {summary['n_samples']}"
    return None


def run_bad(rng, folder, i) -> str | None:
    path, kind = bad_case(rng, folder, i)
    out = folder / f"out_bad{i}"
    code, stdout, stderr, _ = _call(["simulate", path, "--out", str(out)])
    shown = path.replace("\0", "\\x00")
    if code != 2 or stdout or stderr.count("\n") != 1 or not stderr.startswith("bicycle-mb: error: "):
        return f"bad {kind}: exit {code}, stderr {stderr[:300]!r}"
    if "Traceback" in stderr or (out.exists() and any(out.iterdir())):
        return f"bad {kind}: traceback or output written"
    if "\0" not in path and shown not in stderr:
        return f"bad {kind}: the message does not name the file: {stderr[:300]!r}"
    return None


def run_valid(rng, folder, i) -> str | None:
    path = valid_case(rng, folder, i)
    out = folder / f"out_valid{i}"
    code, stdout, stderr, wall = _call(["simulate", str(path), "--out", str(out), "--json"])
    if code == 2 and "the run cannot start" in stderr and stderr.count("\n") == 1:
        return None  # random initial values the constraints cannot meet: refused before integrating
    if code < 0 or "Traceback" in stderr:
        return f"valid {path.name}: {'hang' if code == -1 else 'traceback'} after {wall:.1f} s: {stderr[-300:]!r}"
    try:
        summary = json.loads(stdout)
    except ValueError:
        return f"valid {path.name}: exit {code}, stdout not one JSON object: {stdout[:200]!r} {stderr[-200:]!r}"
    if EXIT_STATUS.get(summary["status"]) != code or code not in (0, 1):
        return f"valid {path.name}: status {summary['status']} with exit {code}"
    problem = _whole_output(out)
    return f"valid {path.name}: {problem}" if problem else None


def run_fault(rng, folder, i) -> str | None:
    path = valid_case(rng, folder, 10_000 + i)
    out = folder / f"out_fault{i}"
    failing = rng.choice(["trajectory.csv", SUMMARY_FILE])
    err = rng.choice([errno.ENOSPC, errno.EACCES, errno.EIO, errno.EROFS, errno.EDQUOT])
    real = output._flush_to_disk

    def flush(f):
        if os.readlink(f"/proc/self/fd/{f.fileno()}").endswith(failing):
            raise OSError(err, os.strerror(err))
        real(f)

    output._flush_to_disk = flush
    try:
        code, stdout, stderr, _ = _call(["simulate", str(path), "--out", str(out)])
    finally:
        output._flush_to_disk = real
    if code == 2 and "the run cannot start" in stderr:
        return None
    expected = f"bicycle-mb: error: {out / failing}: cannot be written: {os.strerror(err)}\n"
    if code != 74 or stderr.splitlines(keepends=True)[-1:] != [expected] or "Traceback" in stderr:
        return f"fault {failing} {errno.errorcode[err]}: exit {code}, stderr {stderr[-300:]!r}"
    names = sorted(p.name for p in out.iterdir())
    if SUMMARY_FILE in names or any(n.startswith(TEMP_PREFIX) or n == LOCK_FILE for n in names):
        return f"fault {failing}: left {names}"
    return None


SIGNAL_SCENARIO = VALID.replace("duration = 0.2", "duration = 60.0").replace("speed = 4.6", "speed = 7.0") \
    .replace("lean_rate = 0.5", "lean_rate = 0.1\n[integrator]\nmax_step = 2e-4")
_LAUNCH = ("import sys; from bicycle_mb.cli import main; sys.stderr.write('ready\\n'); sys.stderr.flush(); "
           "sys.exit(main(sys.argv[1:]))")


def run_signal(rng, folder, i) -> str | None:
    """A subprocess told SIGINT or SIGTERM at a random time from the command line's first line (before
    its imports of Pinocchio and numba) to a few seconds into the run."""
    path = folder / f"signal{i}.toml"
    path.write_text(SIGNAL_SCENARIO)
    out = folder / f"out_signal{i}"
    signum = rng.choice([signal.SIGINT, signal.SIGTERM])
    # Half during start-up (the imports take about a second), half into the run.  (10 ms at least: the
    # child writes "ready" a few bytecodes before main installs its handlers.)
    delay = rng.uniform(0.01, 1.0) if rng.random() < 0.5 else rng.uniform(1.0, 4.0)
    proc = subprocess.Popen([sys.executable, "-c", _LAUNCH, "simulate", str(path), "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        ready = proc.stderr.readline()
        time.sleep(delay)
        proc.send_signal(signum)
        stdout, stderr = proc.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        proc.kill()
        return f"signal {signum.name} after {delay:.2f} s: hang"
    if ready != "ready\n" or proc.returncode != 130 or "Traceback" in stderr:
        return f"signal {signum.name} after {delay:.2f} s: exit {proc.returncode}, stderr {stderr[-300:]!r}"
    if out.exists() and (out / SUMMARY_FILE).exists():
        summary = json.loads((out / SUMMARY_FILE).read_text())
        if summary["status"] != "interrupted":
            return f"signal after {delay:.2f} s: status {summary['status']}"
        problem = _whole_output(out)
        if problem:
            return f"signal after {delay:.2f} s: {problem}"
    elif out.exists() and any(out.iterdir()):
        return f"signal after {delay:.2f} s: files without a summary: {sorted(p.name for p in out.iterdir())}"
    return None


RUNNERS = {"bad": run_bad, "valid": run_valid, "signals": run_signal, "faults": run_fault}


def soak(seed: int, counts: dict[str, int]) -> dict:
    """Run ``counts[class]`` cases of each class; returns ``{class: {"cases", "failures", "seconds"}}``."""
    report = {}
    with tempfile.TemporaryDirectory(prefix="bicycle-mb-soak-") as tmp:
        for name, count in counts.items():
            rng = random.Random(f"{seed}-{name}")
            folder = Path(tmp) / name
            folder.mkdir()
            start = time.perf_counter()
            failures = [f for f in (RUNNERS[name](rng, folder, i) for i in range(count)) if f]
            report[name] = {"cases": count, "failures": failures, "seconds": time.perf_counter() - start}
    return report


def main_cli(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--bad", type=int, default=2000)
    parser.add_argument("--valid", type=int, default=300)
    parser.add_argument("--signals", type=int, default=40)
    parser.add_argument("--faults", type=int, default=200)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    report = soak(args.seed, {"bad": args.bad, "valid": args.valid, "signals": args.signals, "faults": args.faults})
    if args.json:
        print(json.dumps({"seed": args.seed, **report}))
    else:
        print(f"soak, seed {args.seed}")
        for name, item in report.items():
            print(f"  {name:8s} {item['cases']:6d} cases  {len(item['failures']):4d} failures  "
                  f"{item['seconds']:8.1f} s")
            for failure in item["failures"][:20]:
                print(f"    {failure}")
    return 1 if any(item["failures"] for item in report.values()) else 0


if __name__ == "__main__":
    sys.exit(main_cli())
