"""Parameter studies: study files, linear cases against ``eig``, nonlinear cases against direct runs,
bisection, schedulers (serial, process pool, a real Dask scheduler with two worker processes), persistence,
kill and resume, figures and the command line."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from bicycle_mb import load_model
from bicycle_mb.cli import main
from bicycle_mb.errors import StudyError
from bicycle_mb.studies import load_study, run_study
from bicycle_mb.studies.executors import make_executor
from bicycle_mb.studies.store import read_results_csv

ROOT = Path(__file__).resolve().parent.parent
BENCHMARK = ROOT / "models" / "meijaard2007_benchmark.toml"
SHIPPED = sorted((ROOT / "scenarios" / "studies").glob("*.toml"))
# The exact characteristic speeds of the benchmark (tests/test_eigen.py, meijaard2007.md).
WEAVE_EXACT, CAPSIZE_EXACT = "4.2923825363411039587", "6.0242620153883588899"
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}


def write(tmp_path: Path, text: str, name: str = "study.toml") -> Path:
    path = tmp_path / name
    path.write_text(f'model = "{BENCHMARK.as_posix()}"\n' + text)
    return path


LINEAR = 'kind = "linear"\n[vary]\nc = {from = 0.0, to = 0.16, n = 9}\n[speeds]\nfrom = 0.0\nto = 10.0\nn = 101\n'
NONLINEAR = ('kind = "nonlinear"\n[vary]\nspeed = [3.0, 4.6, 5.5]\n"initial.lean_rate" = [0.2, 0.6]\n'
             '[scenario]\nmode = "constant-energy"\nduration = 1.5\n')


def csv_rows(folder: Path) -> list[dict]:
    return read_results_csv(folder / "results.csv")


# ---------------------------------------------------------------------------------------------
# Study files


BAD_STUDIES = {
    "unknown_key": ('kind = "linear"\nspeedz = 1\n[vary]\nc = [0.1]\n[speeds]\nfrom = 0\nto = 1\nn = 2\n', "speedz"),
    "bad_kind": ('kind = "nonlinar"\n[vary]\nc = [0.1]\n', "kind = 'nonlinar'"),
    "missing_vary": ('kind = "linear"\n[speeds]\nfrom = 0\nto = 1\nn = 2\n', "vary"),
    "bad_range": ('kind = "linear"\n[vary]\nc = {from = 0.0, to = 0.1, n = 0}\n[speeds]\nfrom = 0\nto = 1\nn = 2\n',
                  "vary.c.n = 0"),
    "range_not_number": ('kind = "linear"\n[vary]\nc = {from = "a", to = 0.1, n = 2}\n[speeds]\nfrom = 0\nto = 1\n'
                         'n = 2\n', "vary.c.from = 'a'"),
    "random_with_grid": ('kind = "linear"\n[vary]\nc = [0.1]\n[vary.random]\nsamples = 3\nseed = 1\n'
                         'lam = {low = 0.1, high = 0.2}\n[speeds]\nfrom = 0\nto = 1\nn = 2\n', "vary.c"),
    "random_bounds": ('kind = "linear"\n[vary.random]\nsamples = 3\nseed = 1\nlam = {low = 0.3, high = 0.2}\n'
                      '[speeds]\nfrom = 0\nto = 1\nn = 2\n', "vary.random.lam.high = 0.2"),
    "linear_scenario_key": ('kind = "linear"\n[vary]\nspeed = [1.0]\n[speeds]\nfrom = 0\nto = 1\nn = 2\n',
                            "vary.speed"),
    "speeds_missing": ('kind = "linear"\n[vary]\nc = [0.1]\n', "speeds"),
    "speeds_reversed": ('kind = "linear"\n[vary]\nc = [0.1]\n[speeds]\nfrom = 5\nto = 1\nn = 2\n', "speeds.to = 1"),
    "unknown_scenario_key": (NONLINEAR.replace('"initial.lean_rate"', '"initial.lean_rat"'), "initial.lean_rat"),
    "scenario_value": (NONLINEAR.replace("duration = 1.5", 'duration = "long"'), "duration = 'long'"),
    "varied_value_out_of_range": (NONLINEAR.replace("[0.2, 0.6]", "[0.2, 1e400]"), "lean_rate = inf"),
    # TOML integers beyond the double range (float() raises OverflowError): refused, not a traceback.
    "huge_integer_number": (LINEAR.replace("to = 10.0", "to = 1" + "0" * 400), "speeds.to = 1000"),
    "huge_integer_in_list": (NONLINEAR.replace("[0.2, 0.6]", "[0.2, 1" + "0" * 400 + "]"), "lean_rate = 1000"),
    "scenario_model": (NONLINEAR + 'model = "x.toml"\n', "scenario.model"),
    "bisect_varied": (NONLINEAR + '[bisect]\nkey = "speed"\nlow = 0\nhigh = 1\ntolerance = 0.1\n', "bisect.key"),
    "bisect_bracket": (NONLINEAR + '[bisect]\nkey = "initial.lean"\nlow = 0.1\nhigh = 0.1\ntolerance = 0.1\n',
                       "bisect.high = 0.1"),
    "linear_bisect": (LINEAR + '[bisect]\nkey = "c"\nlow = 0\nhigh = 1\ntolerance = 0.1\n', "bisect"),
}


@pytest.mark.parametrize("text, expected", BAD_STUDIES.values(), ids=BAD_STUDIES.keys())
def test_an_invalid_study_is_refused_naming_file_key_and_value(tmp_path, text, expected):
    path = write(tmp_path, text)
    with pytest.raises(StudyError) as info:
        load_study(path)
    assert str(path) in str(info.value) and expected in str(info.value), str(info.value)


def test_missing_model_and_missing_file(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('model = "nowhere.toml"\n' + LINEAR)
    with pytest.raises(StudyError, match="model = 'nowhere.toml'"):
        load_study(path)
    with pytest.raises(StudyError, match="not found"):
        load_study(tmp_path / "absent.toml")


def test_grid_is_the_product_last_key_fastest(tmp_path):
    study = load_study(write(tmp_path, NONLINEAR))
    assert study.keys == ("speed", "initial.lean_rate") and study.n_cases == 6
    assert study.cases.tolist() == [[3.0, 0.2], [3.0, 0.6], [4.6, 0.2], [4.6, 0.6], [5.5, 0.2], [5.5, 0.6]]


def test_dotted_toml_keys_are_the_same_as_quoted_names(tmp_path):
    quoted = load_study(write(tmp_path, NONLINEAR, "a.toml"))
    dotted = load_study(write(tmp_path, NONLINEAR.replace('"initial.lean_rate"', "initial.lean_rate"), "b.toml"))
    assert dotted.keys == quoted.keys and np.array_equal(dotted.cases, quoted.cases)
    assert dotted.fingerprint() == quoted.fingerprint()


def test_random_cases_are_seeded(tmp_path):
    text = ('kind = "linear"\n[vary.random]\nsamples = 50\nseed = {seed}\nc = {{low = 0.02, high = 0.12}}\n'
            'lam = {{low = 0.2, high = 0.5}}\n[speeds]\nfrom = 0\nto = 10\nn = 11\n')
    a = load_study(write(tmp_path, text.format(seed=7), "a.toml"))
    b = load_study(write(tmp_path, text.format(seed=7), "b.toml"))
    c = load_study(write(tmp_path, text.format(seed=8), "c.toml"))
    assert np.array_equal(a.cases, b.cases) and not np.array_equal(a.cases, c.cases)
    assert a.grid is None and a.cases.shape == (50, 2)
    assert np.all((a.cases[:, 0] >= 0.02) & (a.cases[:, 0] < 0.12) & (a.cases[:, 1] >= 0.2) & (a.cases[:, 1] < 0.5))


# ---------------------------------------------------------------------------------------------
# Linear cases


def test_linear_cases_equal_eig_and_the_base_case_is_the_benchmark(tmp_path, capsys, check_printed):
    study = load_study(write(tmp_path, LINEAR.replace("{from = 0.0, to = 0.16, n = 9}", "[0.08, 0.03, 0.15]")))
    run_study(study, tmp_path / "out", scheduler="serial")
    rows = {int(r["case"]): r for r in csv_rows(tmp_path / "out")}
    with np.load(tmp_path / "out" / "eigenvalues.npz") as data:
        eigs = data["eigenvalues"]
        assert np.array_equal(data["speeds"], np.linspace(0.0, 10.0, 101))
    for case, trail in enumerate((0.08, 0.03, 0.15)):
        model = tmp_path / f"bike{case}.toml"
        model.write_text(BENCHMARK.read_text().replace("c = 0.08", f"c = {trail!r}"))
        assert load_model(model).c == trail
        assert main(["eig", str(model), "--speeds", "0:10:101", "--json"]) == 0
        eig = json.loads(capsys.readouterr().out)
        # Bitwise: the same eigenvalue problems and the same root finding (csv and JSON keep repr digits).
        assert np.array_equal(eigs[case].real, np.array(eig["eigenvalues"])[:, :, 0])
        assert np.array_equal(eigs[case].imag, np.array(eig["eigenvalues"])[:, :, 1])
        for name in ("weave_speed", "capsize_speed", "weave_frequency", "double_root_speed"):
            assert (rows[case][name] or None) == (None if eig[name] is None else repr(eig[name])), name
        assert [float(rows[case]["stable_from"]), float(rows[case]["stable_to"])] == eig["stable_range"][0]
    # The base case, c = 0.08 m, is the benchmark: v_w and v_c to the printed precision (test_eigen.py).
    check_printed(float(rows[0]["weave_speed"]), WEAVE_EXACT, decimals=14, ulps=8, what="v_w")
    check_printed(float(rows[0]["capsize_speed"]), CAPSIZE_EXACT, decimals=14, ulps=16, what="v_c")


def test_an_invalid_parameter_combination_is_a_failed_row(tmp_path):
    study = load_study(write(tmp_path, LINEAR.replace("c = {from = 0.0, to = 0.16, n = 9}", "mB = [85.0, -1.0]")))
    summary = run_study(study, tmp_path / "out", scheduler="serial")
    rows = csv_rows(tmp_path / "out")
    assert [r["status"] for r in rows] == ["completed", "failed"]
    assert "mB = -1.0" in rows[1]["message"] and rows[1]["weave_speed"] == ""
    assert (summary["completed"], summary["failed"], summary["cases"]) == (1, 1, 2)


# ---------------------------------------------------------------------------------------------
# Nonlinear cases and bisection


def test_nonlinear_cases_equal_direct_runs(tmp_path):
    from bicycle_mb.motion.scenario import load_scenario
    from bicycle_mb.motion.simulate import run_scenario

    study = load_study(write(tmp_path, NONLINEAR))
    run_study(study, tmp_path / "out", scheduler="serial")
    rows = csv_rows(tmp_path / "out")
    assert len(rows) == 6
    for row in rows[::3]:
        scenario = tmp_path / f"case{row['case']}.toml"
        scenario.write_text(f'model = "{BENCHMARK.as_posix()}"\nmode = "constant-energy"\nduration = 1.5\n'
                            f'speed = {row["speed"]}\n[initial]\nlean_rate = {row["initial.lean_rate"]}\n')
        result = run_scenario(load_scenario(scenario))
        assert row["status"] == result.status and row["message"] == result.message
        assert float(row["t_end"]) == result.t_end
        assert float(row["max_abs_lean"]) == float(np.max(np.abs(result["lean"])))
        assert float(row["final_speed"]) == float(result["speed"][-1])
        assert float(row["energy_drift_relative"]) == result.energy_drift_relative


def test_bisection_brackets_the_largest_value_that_completes(tmp_path):
    from bicycle_mb.model.dynamics import Bicycle
    from bicycle_mb.motion.simulate import simulate

    text = ('kind = "nonlinear"\n[vary]\nspeed = [3.5]\n[scenario]\nmode = "constant-energy"\nduration = 3.0\n'
            'fall_lean = 0.7853981633974483\n[bisect]\nkey = "initial.lean_rate"\nlow = 0.0\nhigh = 4.0\n'
            'tolerance = 0.1\n')
    run_study(load_study(write(tmp_path, text)), tmp_path / "out", scheduler="serial")
    row = csv_rows(tmp_path / "out")[0]
    lo, hi = float(row["bisect_low"]), float(row["bisect_high"])
    assert 0.0 <= lo < hi <= 4.0 and hi - lo <= 0.1
    # 2 end runs, then halvings of 4.0 until <= 0.1: ceil(log2(40)) = 6.
    assert int(row["bisect_runs"]) == 8 and row["status"] == "completed"
    bike = Bicycle(load_model(BENCHMARK))
    run = lambda rate: simulate(bike, mode="constant-energy", duration=3.0, speed=3.5,  # noqa: E731
                                initial={"lean_rate": rate}, fall_lean=0.7853981633974483).status
    assert run(lo) == "completed" and run(hi) != "completed"


# ---------------------------------------------------------------------------------------------
# Schedulers


def test_processes_equal_serial_whatever_the_workers(tmp_path):
    study = load_study(write(tmp_path, NONLINEAR))
    run_study(study, tmp_path / "serial", scheduler="serial")
    summary = run_study(study, tmp_path / "pool", scheduler="processes", workers=2)
    assert summary["workers"] == 2 and summary["scheduler"] == "processes"
    assert (tmp_path / "serial" / "results.csv").read_bytes() == (tmp_path / "pool" / "results.csv").read_bytes()


def test_a_real_dask_scheduler_with_two_worker_processes_equals_serial(tmp_path):
    pytest.importorskip("dask.distributed")
    study = load_study(write(tmp_path, LINEAR.replace("n = 9}", "n = 40}")))
    run_study(study, tmp_path / "serial", scheduler="serial")
    file = tmp_path / "scheduler.json"
    local = ["--host", "127.0.0.1"]
    # The environment's own dask, through the running interpreter: never a `dask` found on PATH.
    dask = [sys.executable, "-m", "dask"]
    procs = [subprocess.Popen([*dask, "scheduler", "--port", "0", "--no-dashboard", "--scheduler-file", str(file),
                               *local], env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        deadline = time.time() + 60
        while not file.is_file() and time.time() < deadline:
            time.sleep(0.2)
        address = json.loads(file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        for name in ("w1", "w2"):
            procs.append(subprocess.Popen([*dask, "worker", "--scheduler-file", str(file), "--nthreads", "1",
                                           "--no-dashboard", "--name", name, *local], env=ENV,
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        from dask.distributed import Client

        with Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=90)
        summary = run_study(study, tmp_path / "dask", scheduler=address)
        assert summary["workers"] == 2 and summary["scheduler"] == address
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            p.wait(timeout=30)
    assert (tmp_path / "serial" / "results.csv").read_bytes() == (tmp_path / "dask" / "results.csv").read_bytes()
    with np.load(tmp_path / "serial" / "eigenvalues.npz") as a, np.load(tmp_path / "dask" / "eigenvalues.npz") as b:
        assert np.array_equal(a["eigenvalues"], b["eigenvalues"])


def test_dask_local_equals_serial(tmp_path):
    pytest.importorskip("dask.distributed")
    study = load_study(write(tmp_path, LINEAR))
    run_study(study, tmp_path / "serial", scheduler="serial")
    summary = run_study(study, tmp_path / "dask", scheduler="dask-local", workers=2)
    assert summary["workers"] == 2
    assert (tmp_path / "serial" / "results.csv").read_bytes() == (tmp_path / "dask" / "results.csv").read_bytes()


def test_without_dask_the_dask_schedulers_say_what_to_install(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "dask", None)  # import dask -> ImportError
    monkeypatch.setitem(sys.modules, "dask.distributed", None)
    for scheduler in ("dask-local", "tcp://127.0.0.1:1"):
        with pytest.raises(StudyError, match=r"needs dask.distributed.*pip install"):
            with make_executor(scheduler, 2, "linear"):
                pass
    path = write(tmp_path, LINEAR)
    assert main(["study", str(path), "--out", str(tmp_path / "o"), "--scheduler", "dask-local"]) == 2
    assert "pip install" in capsys.readouterr().err
    assert main(["study", str(path), "--out", str(tmp_path / "o"), "--scheduler", "serial", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["cases"] == 9


# ---------------------------------------------------------------------------------------------
# Persistence, kill and resume


def test_resume_reuses_finished_cases_and_refuses_another_study(tmp_path):
    study = load_study(write(tmp_path, LINEAR))
    first = run_study(study, tmp_path / "out", scheduler="serial")
    again = run_study(study, tmp_path / "out", scheduler="serial", resume=True)
    assert first["reused"] == 0 and again["reused"] == 9 and again["cases"] == 9
    other = load_study(write(tmp_path, LINEAR.replace("n = 9", "n = 5"), "other.toml"))
    with pytest.raises(StudyError, match="different study"):
        run_study(other, tmp_path / "out", scheduler="serial", resume=True)


def test_a_killed_study_resumes_without_recomputing_and_ends_as_an_uninterrupted_one(tmp_path):
    text = NONLINEAR.replace("[3.0, 4.6, 5.5]", "[3.0, 3.5, 4.0, 4.6, 5.0, 5.5, 6.0]").replace("1.5", "2.0")
    path = write(tmp_path, text)
    run_study(load_study(path), tmp_path / "whole", scheduler="serial")
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "bicycle_mb", "study", str(path), "--out", str(out), "--scheduler", "serial"]
    proc = subprocess.Popen(cmd, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 120
        while len(list((out / "parts").glob("part-*.npz"))) < 2 and time.time() < deadline:
            time.sleep(0.02)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    parts = {p.name: p.read_bytes() for p in (out / "parts").glob("part-*.npz")}
    assert 2 <= len(parts) and not (out / "study.json").exists()
    # The partial results.csv (written at the first chunk, then every few seconds) is a whole file:
    # case, the 2 varied keys, status, message and the 6 quantities in every row.
    with open(out / "results.csv", newline="") as f:
        partial = list(csv.reader(f))
    assert len(partial) >= 2 and all(len(row) == 11 for row in partial)
    done = {int(r["case"]) for r in load_parts(out)}
    summary = run_study(load_study(path), out, scheduler="serial", resume=True)
    assert summary["reused"] == len(done) and 0 < len(done) < 14
    # The finished parts are untouched and no case was computed twice.
    assert all((out / "parts" / name).read_bytes() == data for name, data in parts.items())
    cases = [int(r["case"]) for r in load_parts(out)]
    assert sorted(cases) == list(range(14))
    final = (out / "results.csv").read_bytes()
    assert final == (tmp_path / "whole" / "results.csv").read_bytes()
    final_rows = list(csv.reader(final.decode().splitlines()))
    assert all(row in final_rows for row in partial)  # what was readable then is part of the final file


def load_parts(folder: Path) -> list[dict]:
    rows = []
    for part in (folder / "parts").glob("part-*.npz"):
        with np.load(part) as data:
            rows.extend(json.loads(str(data["rows"])))
    return rows


# ---------------------------------------------------------------------------------------------
# Figures, command line, shipped studies


def _is_png(path: Path) -> bool:
    return path.is_file() and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_figures_design_map_and_heat_map(tmp_path):
    run_study(load_study(write(tmp_path, LINEAR, "one.toml")), tmp_path / "one", scheduler="serial",
              figures=__import__("bicycle_mb.figures.studies", fromlist=["x"]).draw_study_figures)
    assert _is_png(tmp_path / "one" / "design_map.png")
    two = LINEAR.replace("n = 9}", "n = 4}\nlam = [0.25, 0.31, 0.4]")
    summary = run_study(load_study(write(tmp_path, two, "two.toml")), tmp_path / "two", scheduler="serial",
                        figures=__import__("bicycle_mb.figures.studies", fromlist=["x"]).draw_study_figures)
    assert _is_png(tmp_path / "two" / "heat_map.png") and "heat_map.png" in summary["files"]


def test_cli_json_prints_study_json(tmp_path, capsys):
    path = write(tmp_path, LINEAR)
    assert main(["study", str(path), "--out", str(tmp_path / "o"), "--scheduler", "serial", "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed == json.loads((tmp_path / "o" / "study.json").read_text())
    for key in ("cases", "completed", "failed", "reused", "scheduler", "workers", "wall_time_s", "cases_per_second"):
        assert key in printed
    assert (printed["cases"], printed["failed"], printed["scheduler"]) == (9, 0, "serial")


@pytest.mark.parametrize("argv, expected", [
    (["--scheduler", "slurm"], "--scheduler 'slurm'"),
    (["--workers", "0"], "--workers 0"),
], ids=["unknown_scheduler", "no_workers"])
def test_cli_bad_arguments_exit_2_without_traceback(tmp_path, capsys, argv, expected):
    path = write(tmp_path, LINEAR)
    assert main(["study", str(path), "--out", str(tmp_path / "o"), *argv]) == 2
    err = capsys.readouterr().err
    assert expected in err and "Traceback" not in err


def test_cli_bad_study_exits_2(tmp_path, capsys):
    path = write(tmp_path, LINEAR.replace('"linear"', '"linar"'))
    assert main(["study", str(path)]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and "kind = 'linar'" in err


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_shipped_studies_are_valid(path):
    study = load_study(path)
    assert study.n_cases >= 10 and study.description


def test_benchmark_reports_the_study_targets():
    """The harness's study items run and report issue 15's targets (their verdicts are not asserted)."""
    proc = subprocess.run([sys.executable, str(ROOT / "scripts" / "benchmark.py"), "--only-studies", "--json",
                           "--study-cases", "64", "--study-repeat", "1"],
                          cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert data["study_linear"]["cases"] == 64 and data["study_linear"]["wall_time_s"] > 0
    assert data["study_nonlinear"]["serial"]["cases_per_second"] > 0
    assert set(data["study_targets"]) == {"study_linear", "study_speedup_2_workers", "study_dask_overhead_per_case"}
    for item in data["study_targets"].values():
        assert item["target"] > 0 and item["met"] in (True, False, None)


def test_default_workers_are_the_cores_this_process_may_use(monkeypatch):
    """A container or taskset may allow fewer CPUs than the machine has (os.cpu_count sees the machine):
    the default pool follows the affinity; without an affinity call, the machine's count."""
    from bicycle_mb.studies import executors

    monkeypatch.setattr(executors.os, "sched_getaffinity", lambda pid: {3}, raising=False)
    monkeypatch.setattr(executors.os, "cpu_count", lambda: 64)
    assert executors.usable_cores() == 1
    executor = make_executor("processes", None, "linear")
    assert executor.workers == 1
    monkeypatch.delattr(executors.os, "sched_getaffinity", raising=False)
    assert executors.usable_cores() == 64


def test_a_study_names_its_model_as_a_scenario_does(tmp_path):
    """A bare shipped model name in a study file is that model (as in a scenario file and on the
    command line); a path is read from the study file's folder."""
    from bicycle_mb.model.shipped import find_model

    path = tmp_path / "named.toml"
    path.write_text('model = "meijaard2007_benchmark"\n' + LINEAR)
    study = load_study(path)
    assert study.model == find_model("meijaard2007_benchmark").resolve()
    (tmp_path / "nul.toml").write_text('model = "a\\u0000b.toml"\n' + LINEAR)
    with pytest.raises(StudyError, match="NUL"):
        load_study(tmp_path / "nul.toml")


# ---------------------------------------------------------------------------------------------
# Studies of assembled models: any body's number by its dotted name

RIDER = ('\n[[bodies]]\nname = "rider"\nattached_to = "rear_frame"\njoint = "fixed"\nmass = {rider_mass!r}\n'
         'mass_centre = [0.25, 0.0, -1.15]\ninertia = {{ xx = 3.1, yy = 2.9, zz = 1.2, xz = 0.4 }}\n')
UPPER_BODY = ('\n[[bodies]]\nname = "upper_body"\nattached_to = "rider"\njoint = "revolute"\naxis = [1.0, 0.0, 0.0]\n'
              'point = [0.3, 0.0, -0.85]\nstiffness = {stiffness!r}\ndamping = 20.0\nmass = 30.0\n'
              'mass_centre = [0.3, 0.0, -1.2]\ninertia = {{ xx = 1.5, yy = 1.2, zz = 0.8, xz = 0.3 }}\n')


def assembled_model(path: Path, rider_mass: float = 40.0, stiffness: float | None = 800.0) -> Path:
    """The benchmark with a welded rider and (unless ``stiffness`` is None) a sprung upper body on it, as
    a model file written out with the given values (the study's oracle: no with_values involved)."""
    text = BENCHMARK.read_text() + RIDER.format(rider_mass=rider_mass)
    if stiffness is not None:
        text += UPPER_BODY.format(stiffness=stiffness)
    path.write_text(text)
    return path


def test_a_nonlinear_study_varies_a_bodys_keys_as_model_files_would(tmp_path):
    """Each case of a study varying the upper body's stiffness and the rider's mass is the run of a
    model file with those values written in it, to the bit (the same equations, the same steps)."""
    from bicycle_mb.motion.scenario import load_scenario
    from bicycle_mb.motion.simulate import run_scenario

    model = assembled_model(tmp_path / "rider.toml")
    study_path = tmp_path / "stiffness.toml"
    study_path.write_text(f'model = "{model.as_posix()}"\nkind = "nonlinear"\n[vary]\n'
                          '"bodies.upper_body.stiffness" = [400.0, 1600.0]\nbodies.rider.mass = [30.0, 50.0]\n'
                          '[scenario]\nmode = "constant-energy"\nduration = 0.6\nspeed = 5.0\n'
                          '[scenario.initial]\nlean_rate = 0.4\nupper_body = 0.05\n')
    study = load_study(study_path)
    assert study.model_keys() == ("bodies.upper_body.stiffness", "bodies.rider.mass")
    run_study(study, tmp_path / "out", scheduler="serial")
    rows = csv_rows(tmp_path / "out")
    assert [r["status"] for r in rows] == ["completed"] * 4
    for row in rows:
        stiffness, mass = float(row["bodies.upper_body.stiffness"]), float(row["bodies.rider.mass"])
        case_model = assembled_model(tmp_path / f"case{row['case']}.toml", rider_mass=mass, stiffness=stiffness)
        scenario = tmp_path / f"case{row['case']}_scenario.toml"
        scenario.write_text(f'model = "{case_model.as_posix()}"\nmode = "constant-energy"\nduration = 0.6\n'
                            'speed = 5.0\n[initial]\nlean_rate = 0.4\nupper_body = 0.05\n')
        result = run_scenario(load_scenario(scenario))
        assert float(row["max_abs_lean"]) == float(np.max(np.abs(result["lean"])))
        assert float(row["energy_drift_relative"]) == result.energy_drift_relative
    # the stiffness changes the motion (the case is not the base model run four times)
    assert len({row["max_abs_lean"] for row in rows}) == 4


def test_a_linear_study_varies_a_welded_bodys_mass_as_appendix_a_of_the_folded_model(tmp_path, capsys):
    model = assembled_model(tmp_path / "rider.toml", stiffness=None)
    study_path = tmp_path / "mass.toml"
    study_path.write_text(f'model = "{model.as_posix()}"\nkind = "linear"\n[vary]\n"bodies.rider.mass" = [20.0, 60.0]\n'
                          '[speeds]\nfrom = 0.0\nto = 10.0\nn = 21\n')
    run_study(load_study(study_path), tmp_path / "out", scheduler="serial")
    rows = csv_rows(tmp_path / "out")
    for row in rows:
        case_model = assembled_model(tmp_path / f"case{row['case']}.toml", rider_mass=float(row["bodies.rider.mass"]),
                                     stiffness=None)
        assert main(["eig", str(case_model), "--speeds", "0:10:21", "--json"]) == 0
        eig = json.loads(capsys.readouterr().out)
        assert row["weave_speed"] == repr(eig["weave_speed"]) and row["capsize_speed"] == repr(eig["capsize_speed"])
    assert rows[0]["weave_speed"] != rows[1]["weave_speed"]


def test_a_bad_body_key_or_value_is_refused_or_fails_its_case(tmp_path):
    model = assembled_model(tmp_path / "rider.toml")
    scenario = '[scenario]\nmode = "constant-energy"\nduration = 0.2\nspeed = 5.0\n'
    cases = {
        '"bodies.cyclist.mass" = [1.0]': "no such body",  # (not a body of the model)
        '"bodies.rider.stiffness" = [1.0]': "vary.bodies.rider.stiffness = 1.0: not a number of this model",
        '"bodies.upper_body.axis.x" = [1.0]': "vary.bodies.upper_body.axis.x",
    }
    for vary, expected in cases.items():
        path = tmp_path / "bad.toml"
        path.write_text(f'model = "{model.as_posix()}"\nkind = "nonlinear"\n[vary]\n{vary}\n{scenario}')
        with pytest.raises(StudyError) as info:
            load_study(path)
        message = str(info.value)
        assert str(path) in message and (expected in message or "not a number of this model" in message), message
    path = tmp_path / "linear.toml"
    path.write_text(f'model = "{model.as_posix()}"\nkind = "linear"\n[vary]\n"bodies.rider.mass" = [20.0]\n'
                    '[speeds]\nfrom = 0.0\nto = 1.0\nn = 2\n')
    with pytest.raises(StudyError, match="extra coordinates .upper_body.*linear study takes Appendix A"):
        load_study(path)
    # A value the body cannot take is a failed case naming the key and the value, as a bad symbol is.
    path.write_text(f'model = "{model.as_posix()}"\nkind = "nonlinear"\n[vary]\n'
                    f'"bodies.upper_body.damping" = [10.0, -1.0]\n{scenario}')
    run_study(load_study(path), tmp_path / "out", scheduler="serial")
    rows = csv_rows(tmp_path / "out")
    assert [r["status"] for r in rows] == ["completed", "failed"]
    assert "bodies.upper_body.damping = -1.0" in rows[1]["message"], rows[1]["message"]


def test_the_fingerprint_holds_the_bodies_so_resume_cannot_reuse_another_models_results(tmp_path):
    """Two model files at one path that differ only in a body's number give two digests (a resume
    compares them)."""
    text = ('kind = "nonlinear"\n[vary]\nlam = [0.31]\n[scenario]\nmode = "constant-energy"\nduration = 0.2\n'
            'speed = 5.0\n')
    digests = []
    for mass in (40.0, 41.0):
        model = assembled_model(tmp_path / f"rider{mass}.toml", rider_mass=mass, stiffness=None)
        model_copy = tmp_path / "rider.toml"
        model_copy.write_text(model.read_text())
        (tmp_path / "study.toml").write_text(f'model = "{model_copy.as_posix()}"\n' + text)
        digests.append(load_study(tmp_path / "study.toml").fingerprint())
    assert digests[0] != digests[1]
