"""Writing a run's results into its output folder, so that a reader never sees half a file.

* ``trajectory.csv``: a header row of column names (:data:`bicycle_mb.motion.result.COLUMNS`: ``t``, the eight
  coordinates, their rates ``<coordinate>_rate``, ``speed``, the energies, the constraint residuals, the
  normal forces, ``drive_torque``, ``applied_power``, ``front_contact_x``, ``front_contact_y``), then one
  row per sample, every value with round-trip precision.  Units: :data:`~bicycle_mb.motion.result.COLUMN_UNITS`.
* ``summary.json``: :meth:`bicycle_mb.motion.result.SimulationResult.summary` plus the scenario's settings and
  ``files``, the other files of this run with their sizes in bytes.  Non-finite numbers (``max_step =
  inf``) are written as strings.
* figures, when the caller passes a function that draws them (the command line passes
  :func:`bicycle_mb.figures.trajectory.draw_run_figures`; this layer draws nothing itself).

A run may also stream its rows into a temporary ``trajectory.csv`` while it goes
(:class:`bicycle_mb.motion.stream.TrajectoryStream`, what the command line does), which
:func:`write_results` then renames into place like any other file.

Whatever a run computed is written, whether it completed, fell, reached the singular configuration,
failed or was interrupted.  How (:func:`write_results`):

1. The files of an earlier run in the folder are removed first: those its ``summary.json`` lists
   (:func:`previous_run_files`), and nothing else, the summary itself last.  (A folder holding other
   files is left as it is: refusing it is the caller's choice, see :func:`previous_run_files`.)
2. Every file is written to a temporary name in the same folder (:data:`TEMP_PREFIX`), flushed to disk
   and renamed onto its name (``os.replace``, atomic on one file system); figures are drawn into a
   temporary folder inside the output folder and renamed out of it the same way.
3. ``summary.json`` is written last: a folder with a summary holds the whole of the run it lists.

A file that cannot be written (disk full, permission) raises :class:`~bicycle_mb.errors.OutputError`
naming it; its temporary file is removed.  :class:`FolderLock` keeps a second process out of a folder
in use.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import socket
import stat
import tempfile
import time
from pathlib import Path

import numpy as np

from ..errors import OutputError, ScenarioError
from .result import COLUMNS

try:  # POSIX: advisory locks the kernel drops when their process dies
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None

__all__ = ["TRAJECTORY_FILE", "SUMMARY_FILE", "LOCK_FILE", "TEMP_PREFIX", "default_output_folder",
           "prepare_output_folder", "write_trajectory_csv", "write_summary_json", "write_results",
           "read_trajectory_csv", "build_summary", "jsonable", "previous_run_files", "remove_previous_run",
           "FolderLock"]

TRAJECTORY_FILE = "trajectory.csv"
SUMMARY_FILE = "summary.json"
#: The lock file of a folder in use (see :class:`FolderLock`).
LOCK_FILE = ".bicycle-mb.lock"
#: Prefix of the temporary files and folders a write goes through.
TEMP_PREFIX = ".bicycle-mb-tmp-"
#: A ``summary.json`` larger than this is not one this package wrote (bytes).
_MAX_SUMMARY_BYTES = 16 << 20
_CSV_CHUNK_ROWS = 4096


def default_output_folder(scenario_path) -> Path:
    """``./out/<scenario stem>`` under the current working directory."""
    return Path.cwd() / "out" / Path(scenario_path).stem


def prepare_output_folder(folder, *, scenario_path=None) -> Path:
    """Create ``folder`` (and parents) and check that files can be written in it.

    Raises
    ------
    ScenarioError
        ``folder`` exists and is not a folder (bad input), naming the scenario file (if given).
    OutputError
        The folder cannot be created or written to (permission, disk full), naming it and the reason.
    """
    folder = Path(folder)
    where = f"{scenario_path}: " if scenario_path is not None else ""
    if folder.exists() and not folder.is_dir() or any(p.exists() and not p.is_dir() for p in folder.parents):
        raise ScenarioError(f"{where}output folder --out = {str(folder)!r}: exists and is not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=folder, prefix=TEMP_PREFIX + "write-test-", delete=True):
            pass
    except FileExistsError:
        raise ScenarioError(f"{where}output folder --out = {str(folder)!r}: exists and is not a folder") from None
    except OSError as exc:
        raise OutputError(folder, f"the output folder cannot be written ({exc.strerror or exc})") from None
    if not folder.is_dir():
        raise ScenarioError(f"{where}output folder --out = {str(folder)!r}: not a folder")
    return folder


# -------------------------------------------------------------------------------------------------
# Whole files


def _flush_to_disk(f) -> None:
    """Flush a file's buffers and ask the OS to put its bytes on disk (the installers' write)."""
    f.flush()
    os.fsync(f.fileno())


def _remove_quietly(path) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass


def _default_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def _write_atomic(path: Path, write) -> int:
    """Write ``path`` whole or not at all: ``write(f)`` fills a temporary file in the same folder,
    which is flushed to disk and renamed onto ``path``.  Returns the size in bytes.

    Raises OutputError naming ``path`` on any OSError (the temporary file is removed)."""
    path = Path(path)
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f"{TEMP_PREFIX}{os.getpid()}-", suffix="-" + path.name)
    except OSError as exc:
        raise OutputError(path, exc.strerror or str(exc)) from None
    try:
        with os.fdopen(fd, "wb") as f:
            if hasattr(os, "fchmod"):
                os.fchmod(f.fileno(), _default_mode())  # mkstemp's 0600 -> what open() would give
            write(f)
            _flush_to_disk(f)
            size = f.tell()
        os.replace(tmp, path)
    except OSError as exc:
        _remove_quietly(tmp)
        raise OutputError(path, exc.strerror or str(exc)) from None
    except BaseException:
        _remove_quietly(tmp)
        raise
    return size


def csv_header(columns=COLUMNS) -> bytes:
    """The header line of ``trajectory.csv`` for ``columns`` (:func:`~bicycle_mb.motion.result.columns_of`)."""
    return (",".join(columns) + "\n").encode()


def _csv_rows(f, data: np.ndarray) -> None:
    """Rows of ``data`` (columns in :data:`COLUMNS` order) as CSV lines, round-trip precision."""
    for i in range(0, len(data), _CSV_CHUNK_ROWS):
        rows = data[i: i + _CSV_CHUNK_ROWS].tolist()
        f.write("".join(",".join(repr(v) for v in row) + "\n" for row in rows).encode())


def _csv_writer(result):
    columns = tuple(result.columns)
    data = (np.column_stack([result.columns[name] for name in columns]) if len(result.t)
            else np.zeros((0, len(columns))))

    def write(f):
        f.write(csv_header(columns))
        _csv_rows(f, data)

    return write


def write_trajectory_csv(result, path) -> Path:
    """The sampled columns of a :class:`~bicycle_mb.motion.result.SimulationResult` as CSV (written
    whole or not at all)."""
    path = Path(path)
    _write_atomic(path, _csv_writer(result))
    return path


def read_trajectory_csv(path) -> dict[str, np.ndarray]:
    """Read a ``trajectory.csv`` back: ``{column name: array}`` (empty arrays for a header without rows).

    Raises ValueError, saying what is wrong, for a header that is not a row of column names or rows
    that are not numbers, one per column; UnicodeDecodeError for bytes that are not text."""
    import warnings

    path = Path(path)
    with path.open(encoding="utf-8") as f:
        header = [c.strip() for c in f.readline().strip().split(",")]
    if not header or not all(header) or len(set(header)) != len(header):
        raise ValueError(f"the first line is not a header of distinct column names: {','.join(header)[:80]!r}")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # (numpy's "input contained no data")
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if data.size == 0:
        return {name: np.empty(0) for name in header}
    if data.shape[1] != len(header):
        raise ValueError(f"the header names {len(header)} columns, the rows hold {data.shape[1]}")
    return {name: data[:, i] for i, name in enumerate(header)}


def jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, np.integer)):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return repr(obj)  # "inf", "-inf", "nan"
    if isinstance(obj, Path):
        return str(obj)
    return obj


def write_summary_json(summary: dict, path) -> Path:
    """``summary`` as JSON (written whole or not at all)."""
    path = Path(path)
    text = json.dumps(jsonable(summary), indent=2, allow_nan=False) + "\n"
    _write_atomic(path, lambda f: f.write(text.encode()))
    return path


def build_summary(result, scenario=None) -> dict:
    """The run's summary with the scenario's settings (``summary.json`` without the file names)."""
    summary = result.summary()
    if scenario is not None:
        summary["scenario"] = scenario.as_dict()
    return summary


# -------------------------------------------------------------------------------------------------
# An earlier run in the folder


def _plain_name(name) -> bool:
    return (isinstance(name, str) and name not in ("", ".", "..") and "\0" not in name
            and os.path.basename(name) == name and "/" not in name and "\\" not in name
            and not name.startswith(TEMP_PREFIX) and name != LOCK_FILE)


def previous_run_files(folder) -> list[str]:
    """The files of an earlier run in ``folder``: the names its ``summary.json`` lists (plain file
    names only, never a path), with ``summary.json`` last; empty when there is no readable summary
    written by this package.  (Anything else in the folder is not the earlier run's: a caller that
    wants to refuse a folder holding other files compares this with the folder's listing.)"""
    path = Path(folder) / SUMMARY_FILE
    try:
        info = path.lstat()
        if not stat.S_ISREG(info.st_mode) or info.st_size > _MAX_SUMMARY_BYTES:
            return []
        summary = json.loads(path.read_bytes().decode("utf-8"))
    except (OSError, ValueError):  # missing, unreadable, not UTF-8 or not JSON: not a summary of ours
        return []
    files = summary.get("files") if isinstance(summary, dict) else None
    if isinstance(files, dict):
        names = list(files)
    elif isinstance(files, list):  # the earlier format: a list of names
        names = files
    else:
        return []
    names = [n for n in names if _plain_name(n) and n != SUMMARY_FILE]
    return list(dict.fromkeys(names)) + [SUMMARY_FILE]


def remove_previous_run(folder) -> list[str]:
    """Remove the files of an earlier run (:func:`previous_run_files`) that are there, the summary
    last, so that a half-removed run is still marked as incomplete.  Only regular files and links are
    removed, never a folder.  Returns the names removed; OutputError names a file that cannot be."""
    folder = Path(folder)
    removed = []
    for name in previous_run_files(folder):
        path = folder / name
        try:
            mode = path.lstat().st_mode
        except FileNotFoundError:
            continue
        except OSError as exc:
            raise OutputError(path, f"an earlier run's file cannot be removed ({exc.strerror or exc})") from None
        if not (stat.S_ISREG(mode) or stat.S_ISLNK(mode)):
            continue
        try:
            os.unlink(path)
        except FileNotFoundError:
            continue
        except OSError as exc:
            raise OutputError(path, f"an earlier run's file cannot be removed ({exc.strerror or exc})") from None
        removed.append(name)
    return removed


def _remove_leftovers(folder: Path) -> None:
    """Remove temporary files and folders that a killed process left (called holding the lock)."""
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return
    for entry in entries:
        if entry.name.startswith(TEMP_PREFIX):
            if entry.is_dir(follow_symlinks=False):
                shutil.rmtree(entry.path, ignore_errors=True)
            else:
                _remove_quietly(entry.path)


# -------------------------------------------------------------------------------------------------
# The run's folder


def _draw_figures(figures, result, folder: Path, scenario) -> dict[str, int]:
    """Draw into a temporary folder inside ``folder``, then rename each figure into ``folder``."""
    try:
        staging = Path(tempfile.mkdtemp(dir=folder, prefix=f"{TEMP_PREFIX}{os.getpid()}-figures-"))
    except OSError as exc:
        raise OutputError(folder, f"no temporary folder for the figures ({exc.strerror or exc})") from None
    sizes = {}
    try:
        try:
            drawn = [Path(p) for p in figures(result, staging, scenario)]
        except OSError as exc:
            name = Path(exc.filename).name if getattr(exc, "filename", None) else "a figure"
            raise OutputError(folder / name, exc.strerror or str(exc)) from None
        for p in drawn:
            target = folder / p.name
            try:
                with open(p, "rb+") as f:
                    os.fsync(f.fileno())
                sizes[p.name] = p.stat().st_size
                os.replace(p, target)
            except OSError as exc:
                raise OutputError(target, exc.strerror or str(exc)) from None
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return sizes


def _sync_folder(folder: Path) -> None:
    """Put the folder's renames on disk (POSIX; a no-op where a folder cannot be opened)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_results(result, folder, *, scenario=None, figures=None, trajectory=None) -> dict:
    """Remove an earlier run's files, then write ``trajectory.csv``, the figures (if ``figures`` is
    given) and, last, ``summary.json`` into ``folder``, each whole or not at all (module docstring).

    Parameters
    ----------
    result : SimulationResult
    folder : path
    scenario : Scenario, optional
        Its settings go into the summary.
    figures : callable (result, folder, scenario) -> list of Path, optional
        Draws the run's figures into the folder it is given and returns their paths (e.g.
        :func:`bicycle_mb.figures.trajectory.draw_run_figures`); not called for a run with no samples.
    trajectory : bicycle_mb.motion.stream.TrajectoryStream, optional
        The rows of a run that streamed them (``result`` then holds a thinned table): renamed into
        place instead of writing ``result``'s columns.

    Returns
    -------
    dict
        The summary written, with ``files``: ``{name: size in bytes}`` of the other files written.

    Raises
    ------
    OutputError
        A file that cannot be written or an earlier run's file that cannot be removed, named.
    """
    folder = Path(folder)
    remove_previous_run(folder)
    if trajectory is not None:
        files = {TRAJECTORY_FILE: trajectory.commit()}
    else:
        files = {TRAJECTORY_FILE: _write_atomic(folder / TRAJECTORY_FILE, _csv_writer(result))}
    if figures is not None and len(result.t) > 0:
        files.update(_draw_figures(figures, result, folder, scenario))
    summary = build_summary(result, scenario)
    summary["output_folder"] = os.fspath(folder)
    summary["files"] = files
    write_summary_json(summary, folder / SUMMARY_FILE)
    _sync_folder(folder)
    return summary


# -------------------------------------------------------------------------------------------------
# One process per folder


class FolderLock:
    """The lock of an output folder, held for a whole run: a second process on the same folder is
    refused, naming the first (pid, start time, host).

    The lock is :data:`LOCK_FILE` in the folder, holding its owner as JSON.  On POSIX it is held with
    ``flock``, which the kernel drops when the owner dies, so the lock file of a killed process
    (``kill -9``, a crash) is stale and simply taken over; the file's identity is checked after
    locking, so a lock released and removed while another process was opening it is not shared.
    Where there is no ``flock`` (Windows) the file is created exclusively, and a stale one must be
    removed by hand (the message says so).  Acquiring also removes what a killed process left under
    :data:`TEMP_PREFIX`.

    Use as a context manager: ``with FolderLock(folder): ...``.
    """

    def __init__(self, folder, *, scenario_path=None):
        self.folder = Path(folder)
        self.path = self.folder / LOCK_FILE
        self.scenario_path = scenario_path
        self._fd = None

    def __enter__(self) -> "FolderLock":
        self.acquire()
        return self

    def __exit__(self, *exc) -> None:
        self.release()

    def _owner(self) -> bytes:
        started = time.strftime("%Y-%m-%d %H:%M:%S %z", time.localtime())
        return (json.dumps({"pid": os.getpid(), "started": started, "host": socket.gethostname()}) + "\n").encode()

    def _refuse(self, text: bytes):
        try:
            owner = json.loads(text.decode("utf-8"))
            who = f"pid {int(owner['pid'])}, started {owner['started']}, on {owner['host']}"
        except (ValueError, KeyError, TypeError):
            who = "an unknown process"
        where = f"{self.scenario_path}: " if self.scenario_path is not None else ""
        stale = "" if fcntl is not None else f"; if it is no longer running, remove {self.path}"
        return ScenarioError(f"{where}output folder --out = {str(self.folder)!r} is in use by another bicycle-mb "
                             f"process ({who}){stale}: wait for it to finish or choose another --out")

    def acquire(self) -> None:
        """Take the lock.  ScenarioError (naming the owner) when another process holds it;
        OutputError when the lock file cannot be written."""
        if fcntl is None:  # pragma: no cover - Windows
            return self._acquire_exclusive()
        for _ in range(100):
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as exc:
                raise OutputError(self.path, exc.strerror or str(exc)) from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                text = os.pread(fd, 4096, 0)
                os.close(fd)
                raise self._refuse(text) from None
            except OSError as exc:
                os.close(fd)
                raise OutputError(self.path, f"cannot be locked ({exc.strerror or exc})") from None
            try:
                same = os.path.samestat(os.stat(self.path), os.fstat(fd))
            except FileNotFoundError:
                same = False
            if not same:  # released and removed by its owner between our open and flock: again
                os.close(fd)
                continue
            try:
                os.ftruncate(fd, 0)
                os.pwrite(fd, self._owner(), 0)
            except OSError as exc:
                os.close(fd)
                raise OutputError(self.path, exc.strerror or str(exc)) from None
            self._fd = fd
            _remove_leftovers(self.folder)
            return
        raise OutputError(self.path, "the lock file keeps being replaced")  # pragma: no cover

    def _acquire_exclusive(self) -> None:  # pragma: no cover - Windows
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o644)
        except FileExistsError:
            try:
                text = self.path.read_bytes()[:4096]
            except OSError:
                text = b""
            raise self._refuse(text) from None
        except OSError as exc:
            raise OutputError(self.path, exc.strerror or str(exc)) from None
        os.write(fd, self._owner())
        self._fd = fd
        _remove_leftovers(self.folder)

    def release(self) -> None:
        """Remove the lock file and release the lock (the file first, while still holding it)."""
        if self._fd is None:
            return
        _remove_quietly(self.path)
        os.close(self._fd)
        self._fd = None
