"""The ``study`` subcommand: run a parameter study on one core, a process pool or a Dask cluster.

``bicycle-mb study STUDY [--out DIR] [--scheduler serial|processes|dask-local|tcp://HOST:PORT]
[--workers N] [--resume] [--json]`` validates the study file (and its model and scenario) and the output
folder before anything runs, then runs the cases with progress and an ETA on stderr, and writes
``results.csv``, ``eigenvalues.npz`` (linear), the figures and ``study.json`` into DIR (default
``./out/<study stem>``).  ``--json`` prints ``study.json`` as one JSON object on stdout.

Exit status: 0 when the study ran to the end (failed cases are rows of the results, counted in
``failed``), 2 for bad input (reported by :func:`bicycle_mb.cli.main`), 130 when interrupted (the
finished cases are kept; run again with ``--resume``).
"""

from __future__ import annotations

import argparse
import json
import sys

from .progress import StreamProgress

__all__ = ["add_parser", "run", "StudyProgress"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "study", help="run a parameter study (design map, basin) serially, on a process pool or on Dask",
        description="Run every case of a study file (TOML; see scenarios/studies/ and bicycle_mb.studies.spec): "
                    "linear cases give the weave and capsize speeds (m/s), the self-stable range (m/s) and the "
                    "eigenvalues (1/s) at the study's speeds; nonlinear cases give each run's status, t_end (s), "
                    "max_abs_lean and max_abs_steer (rad), final_speed (m/s), energy_drift_relative and "
                    "max_holonomic_residual (m), and with [bisect] the largest value of a key for which the run "
                    "completes.  Writes results.csv, eigenvalues.npz (linear), PNG figures and study.json.  "
                    "Finished cases are persisted as they complete; --resume reuses them.")
    p.add_argument("study", metavar="STUDY", help="study file (.toml), or the name of a shipped study in scenarios/studies")
    p.add_argument("--out", metavar="DIR", help="output folder (default ./out/<study file stem>, created if missing)")
    p.add_argument("--scheduler", default="processes", metavar="SCHEDULER",
                   help="serial (this process), processes (a local process pool, the default), dask-local (a "
                        "dask.distributed LocalCluster) or tcp://HOST:PORT (a running Dask scheduler)")
    p.add_argument("--workers", type=int, metavar="N",
                   help="worker processes for processes and dask-local (default: the number of cores)")
    p.add_argument("--resume", action="store_true",
                   help="reuse the cases an earlier run of the same study finished in DIR (counted as reused)")
    p.add_argument("--json", action="store_true",
                   help="print study.json as one JSON object: cases, completed, failed, reused, scheduler, "
                        "workers, wall_time_s (s), cases_per_second, statuses and files")
    p.set_defaults(run=run)
    return p


class StudyProgress(StreamProgress):
    """Cases done, rate and ETA on a stream: one redrawn line on a terminal, else a line every 10 % or 10 s."""

    def __init__(self, stream=None):
        super().__init__(stream)
        self.first = None
        self.last_line = -1.0
        self.last_decile = -1

    def __call__(self, done: int, total: int, elapsed: float) -> None:
        if self.first is None:
            self.first = (done, elapsed)
        new, spent = done - self.first[0], elapsed - self.first[1]
        rate = new / spent if spent > 0 and new > 0 else None
        eta = f"ETA {(total - done) / rate:.0f} s" if rate else "ETA unknown"
        fraction = done / total if total else 1.0
        line = (f"study: {done}/{total} cases ({100 * fraction:.0f}%), {elapsed:.1f} s, "
                + (f"{rate:.3g} cases/s, " if rate else "") + eta)
        decile = int(10 * fraction)
        if self.tty:
            if elapsed - self.last_line < 0.2 and done < total:
                return
            self.stream.write("\r" + line.ljust(78))
        else:
            if decile == self.last_decile and elapsed - self.last_line < 10.0 and done < total:
                return
            self.stream.write(line + "\n")
        self.last_line, self.last_decile, self.shown = elapsed, decile, True
        self.stream.flush()


def run(args) -> int:
    """Run the study; returns 0, or 130 when interrupted.

    Raises
    ------
    StudyError, ScenarioError
        Bad study file, model, scenario, scheduler or output folder, all before any case runs.
    """
    from pathlib import Path

    from ..figures.studies import draw_study_figures
    from ..motion.output import prepare_output_folder
    from ..model.shipped import find_study
    from ..studies import load_study, run_study

    from ..studies.executors import check_address
    from ..studies.store import check_study_folder

    study = load_study(find_study(args.study))
    if args.scheduler.startswith("tcp://"):
        check_address(args.scheduler)  # before any folder is made
    folder = Path(args.out) if args.out else Path.cwd() / "out" / study.name
    check_study_folder(folder, study.fingerprint())
    prepare_output_folder(folder, scenario_path=study.path)
    progress = StudyProgress(sys.stderr)
    try:
        summary = run_study(study, folder, scheduler=args.scheduler, workers=args.workers, resume=args.resume,
                            progress=progress, figures=draw_study_figures)
    except KeyboardInterrupt:
        progress.close()
        print(f"study: interrupted; the finished cases are kept in {folder}: run again with --resume",
              file=sys.stderr)
        return 130
    progress.close()
    if args.json:
        print(json.dumps(summary, allow_nan=False))
        return 0
    print(f"study: {study.path}" + (f" ({study.description})" if study.description else ""))
    print(f"{summary['kind']}, model {summary['model']}, varied: {', '.join(summary['varied'])}"
          + (f"; bisection on {summary['bisect']}" if summary["bisect"] else ""))
    print(f"{summary['cases']} cases: {summary['completed']} completed, {summary['failed']} failed, "
          f"{summary['reused']} reused; statuses {summary['statuses']}")
    for damaged in summary.get("damaged_parts", []):
        print(f"--resume: the part file {damaged} was damaged: removed, its cases computed again")
    rate = summary["cases_per_second"]
    print(f"scheduler {summary['scheduler']} with {summary['workers']} worker(s): {summary['wall_time_s']:.2f} s"
          + (f", {rate:.4g} cases/s" if rate else ""))
    print(f"written to {folder}: {', '.join(summary['files'])}")
    return 0

