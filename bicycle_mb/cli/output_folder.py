"""Which output folders ``simulate`` writes into: an empty one, or one holding an earlier run of the same
scenario; anything else only with ``--overwrite``.

*An earlier run of this scenario* is a folder whose ``summary.json`` is one this package wrote (a JSON
object listing the run's ``files``, :func:`bicycle_mb.motion.output.previous_run_files`) and whose
scenario file is this run's scenario file: the same file on disk, compared by its absolute path with
links resolved (``scenario.scenario_file`` in the summary; a summary written before that field existed
gives ``scenario.scenario``, read relative to the current folder when it is relative).  The same
file with other ``--set`` overrides, or edited since, is the same scenario: a re-run replaces its
earlier run, as the default folder ``./out/<scenario stem>`` expects.

:func:`check_output_folder` accepts

* a folder that is empty, or holds only what this package removes itself (its lock file and the
  temporary files of a killed process);
* a folder holding an earlier run of this scenario (other files beside it are kept);

and refuses any other folder with a :class:`~bicycle_mb.errors.ScenarioError` (exit 2) that says what
is in it and how to proceed, unless ``overwrite`` is given.  Either way the writer
(:func:`bicycle_mb.motion.output.write_results`) removes the files the earlier run's summary lists
before writing, and only those: files no run of this package wrote are never deleted, though a file of
the same name as one of this run's (``trajectory.csv``, a figure) is replaced.

Called holding the folder's lock, so that what it looked at is what the run writes into.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from ..errors import ScenarioError
from ..motion.output import LOCK_FILE, SUMMARY_FILE, TEMP_PREFIX, previous_run_files

__all__ = ["earlier_run_scenario", "check_output_folder"]

_SHOWN = 8


def _contents(folder: Path) -> list[str]:
    try:
        names = sorted(os.listdir(folder))
    except OSError:
        return []
    return [n for n in names if n != LOCK_FILE and not n.startswith(TEMP_PREFIX)]


def earlier_run_scenario(folder) -> Path | None:
    """The absolute scenario file of the earlier run in ``folder``, or None when the folder holds no
    summary of this package's (or one that names no scenario, as a run from Python writes)."""
    folder = Path(folder)
    if not previous_run_files(folder):
        return None
    try:
        summary = json.loads((folder / SUMMARY_FILE).read_bytes().decode("utf-8"))
    except (OSError, ValueError):
        return None
    scenario = summary.get("scenario") if isinstance(summary, dict) else None
    if not isinstance(scenario, dict):
        return None
    path = scenario.get("scenario_file", scenario.get("scenario"))
    if not isinstance(path, str) or not path or "\0" in path:
        return None
    try:
        return Path(path).resolve()
    except (OSError, RuntimeError):
        return None


def _listing(names: list[str]) -> str:
    shown = ", ".join(names[:_SHOWN])
    return shown + (f" and {len(names) - _SHOWN} more" if len(names) > _SHOWN else "")


def check_output_folder(folder, scenario_path, *, overwrite: bool = False) -> None:
    """Refuse ``folder`` unless it is empty, holds an earlier run of ``scenario_path`` or ``overwrite``
    is given (module docstring).

    Raises
    ------
    ScenarioError
        Naming the scenario, the folder, what is in it and the two ways on (another ``--out``, or
        ``--overwrite``).
    """
    folder = Path(folder)
    names = _contents(folder)
    if not names or overwrite:
        return
    this = Path(scenario_path).resolve()
    earlier = earlier_run_scenario(folder)
    if earlier is not None and earlier == this:
        return
    run_files = [n for n in previous_run_files(folder) if n in names]
    others = [n for n in names if n not in run_files]
    parts = []
    if run_files:
        whose = f"of another scenario, {earlier}" if earlier is not None else "written from Python (no scenario file)"
        parts.append(f"an earlier run {whose} ({_listing(run_files)})")
    if others:
        parts.append(f"{len(others)} other {'entry' if len(others) == 1 else 'entries'} ({_listing(others)})")
    raise ScenarioError(
        f"{scenario_path}: output folder --out = {str(folder)!r} is not empty and holds no earlier run of this "
        f"scenario: it holds {' and '.join(parts)}. Choose another --out, or pass --overwrite to write there anyway "
        f"(an earlier run's files are removed first; other files are kept unless named like this run's)")
