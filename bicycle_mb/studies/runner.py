"""Running a study: cases in chunks on an executor, persisted as they finish, then the result files.

:func:`run_study` is what ``bicycle-mb study`` calls.  It reuses the finished cases of an earlier run of
the same study with ``resume`` (``reused`` counts them), splits the others into chunks, runs them on the
chosen scheduler (:mod:`bicycle_mb.studies.executors`) and persists every chunk as it arrives
(:mod:`bicycle_mb.studies.store`).  ``results.csv`` is refreshed at most every few seconds while the study
runs; at the end come ``results.csv``, ``eigenvalues.npz`` (linear), the figures (drawn by a function the
caller passes, as the figures live in a layer above) and ``study.json`` last.
"""

from __future__ import annotations

import time
from collections import Counter
from pathlib import Path
from typing import Callable

from ..linear.eigen import MODE_NAMES
from .executors import chunk_size, make_executor
from .linear_case import LINEAR_QUANTITIES, LinearChunk
from .nonlinear_case import BISECT_QUANTITIES, NONLINEAR_QUANTITIES, NonlinearChunk
from .spec import Study
from .store import STUDY_FILE, Store

__all__ = ["quantities_of", "run_study", "make_chunks"]

#: Seconds between rewrites of ``results.csv`` while the study runs.
CSV_REFRESH_S = 2.0


def quantities_of(study: Study) -> tuple[str, ...]:
    """The quantity columns of ``results.csv`` for this study."""
    if study.kind == "linear":
        return LINEAR_QUANTITIES
    return NONLINEAR_QUANTITIES + (BISECT_QUANTITIES if study.bisect is not None else ())


def make_chunks(study: Study, cases: list[int], size: int) -> list:
    """The chunks (tasks) for ``cases``, ``size`` cases each, with everything a worker needs."""
    groups = [cases[i:i + size] for i in range(0, len(cases), size)]
    pairs = [[(c, study.case_values(c)) for c in group] for group in groups]
    if study.kind == "linear":
        return [LinearChunk(study.parameters, study.speeds, p) for p in pairs]
    scenario = {**study.scenario, "model": str(study.model)}
    return [NonlinearChunk(study.parameters, scenario, f"{study.path} [scenario]", study.bisect, p) for p in pairs]


def run_study(study: Study, folder, *, scheduler: str = "processes", workers: int | None = None,
              resume: bool = False, progress: Callable[[int, int, float], None] | None = None,
              figures: Callable[[Study, list, Path], list] | None = None) -> dict:
    """Run every unfinished case of ``study`` and write the output folder.

    Parameters
    ----------
    study : Study
    folder : path
        Output folder (created).
    scheduler : str
        ``serial``, ``processes``, ``dask-local`` or ``tcp://HOST:PORT``.
    workers : int, optional
        Worker processes (default: the cores; for an address, the cluster's workers).
    resume : bool
        Reuse the finished cases in ``folder``.
    progress : callable (done, total, elapsed_s) -> None, optional
        Called after each chunk (``done`` counts the reused cases too).
    figures : callable (study, records, folder) -> list of Path, optional
        Draws the study's figures.

    Returns
    -------
    dict
        The summary written to ``study.json``: ``cases``, ``completed`` (cases that succeeded), ``failed``,
        ``reused``, ``scheduler``, ``workers``, ``wall_time_s``, ``cases_per_second`` (cases computed in
        this run per second of wall time), ``statuses`` (count per status), and ``files``.

    Raises
    ------
    StudyError
        An unknown scheduler, an unavailable Dask, or ``resume`` on another study's folder (all before
        any case runs).
    """
    start = time.perf_counter()
    folder = Path(folder)
    quantities = quantities_of(study)
    executor = make_executor(scheduler, workers, study.kind)
    store = Store(folder, study.fingerprint(), study.keys, quantities, resume)
    pending = [c for c in range(study.n_cases) if c not in store.records]
    total = study.n_cases
    last_csv = -float("inf")  # the first chunk writes results.csv at once
    with executor:
        size = chunk_size(study.kind, len(pending), executor.workers)
        if progress is not None:
            progress(len(store.records), total, time.perf_counter() - start)
        for records in executor.run(make_chunks(study, pending, size)):
            store.add(records)
            if progress is not None:
                progress(len(store.records), total, time.perf_counter() - start)
            if time.perf_counter() - last_csv > CSV_REFRESH_S:
                store.write_results_csv()
                last_csv = -float("inf")  # the first chunk writes results.csv at once
    files = [store.write_results_csv().name]
    if study.kind == "linear":
        files.append(store.write_eigenvalues(study.speeds, MODE_NAMES).name)
    records = store.sorted_records()
    if figures is not None:
        files.extend(Path(p).name for p in figures(study, records, folder))
    wall = time.perf_counter() - start
    computed = len(pending)
    succeeded = sum(r.ok for r in records)
    summary = {
        "study": str(study.path), "description": study.description, "kind": study.kind,
        "model": study.parameters.name, "varied": list(study.keys),
        "bisect": None if study.bisect is None else study.bisect.key,
        "cases": len(records), "completed": succeeded, "failed": len(records) - succeeded,
        "reused": store.reused, "damaged_parts": list(store.damaged), "scheduler": executor.name,
        "workers": executor.workers,
        "wall_time_s": wall, "cases_per_second": computed / wall if wall > 0 else None,
        "statuses": dict(sorted(Counter(str(getattr(r.status, "value", r.status)) for r in records).items())),
        "output_folder": str(folder), "files": files + [STUDY_FILE],
    }
    store.write_summary(summary)
    return summary

