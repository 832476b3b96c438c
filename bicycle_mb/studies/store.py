"""A study's output folder: finished cases persisted as they arrive, and the files written from them.

* ``parts/``: one file per finished chunk, ``part-<first case>-<random>.npz`` with the rows (JSON) and, for a
  linear study, their eigenvalues.  Each is written to a temporary file in the same folder, flushed to
  disk and renamed into place (``os.replace``), so a part is either whole or absent, whenever the process
  is killed.  ``parts/study.sha256`` holds the study's fingerprint, so that ``--resume`` only reuses
  cases of the same study.
* ``results.csv``: one row per finished case, sorted by case: ``case``, the varied keys, ``status``,
  ``message``, the quantities (empty where there is none).  Rewritten (temporary file and rename) as
  cases arrive and at the end, so it is always a complete, readable file.
* ``eigenvalues.npz`` (linear studies): ``case`` (n_cases,), ``speeds`` (n_speeds,) m/s, ``eigenvalues``
  (n_cases, n_speeds, 4) complex 1/s in the column order of ``modes`` (weave, weave, capsize, castering);
  NaN for a failed case.
* ``study.json``: the summary, written last.
"""

from __future__ import annotations

import csv
import io
import json
import os
import uuid
from pathlib import Path

import numpy as np

from ..errors import StudyError
from .records import CaseRecord

__all__ = ["PARTS", "RESULTS_FILE", "EIGENVALUES_FILE", "STUDY_FILE", "Store", "write_atomic", "read_results_csv"]

PARTS = "parts"
RESULTS_FILE = "results.csv"
EIGENVALUES_FILE = "eigenvalues.npz"
STUDY_FILE = "study.json"
_FINGERPRINT = "study.sha256"


def write_atomic(path: Path, write) -> Path:
    """Write ``path`` through ``write(binary file)`` into a temporary file beside it, flushed and fsynced,
    then renamed onto ``path``: a reader sees the old file or the new one, never half of one."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}.tmp")
    try:
        with open(tmp, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    try:  # make the rename itself durable
        fd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
    except OSError:
        pass
    return path


def _csv_value(value) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)


class Store:
    """The output folder of one study: persisted parts, resume, and the result files.

    Parameters
    ----------
    folder : Path
        Created if missing.
    fingerprint : str
        :meth:`bicycle_mb.studies.spec.Study.fingerprint`.
    keys, quantities : tuple of str
        The varied keys and the quantity columns, in the order of ``results.csv``.
    resume : bool
        Reuse the finished cases in ``folder`` (which must hold the same study); otherwise any earlier
        parts are removed.

    Raises
    ------
    StudyError
        ``resume`` on a folder that holds another study.
    """

    def __init__(self, folder: Path, fingerprint: str, keys: tuple[str, ...], quantities: tuple[str, ...],
                 resume: bool):
        self.folder = Path(folder)
        self.parts = self.folder / PARTS
        self.keys, self.quantities = keys, quantities
        self.records: dict[int, CaseRecord] = {}
        #: Part files a resume found damaged (truncated, not an archive, not this package's): removed,
        #: their cases computed again.
        self.damaged: list[str] = []
        if self.parts.exists() and not self.parts.is_dir():
            raise StudyError(f"{self.parts}: exists and is not a folder (a study keeps its finished cases there): "
                             f"remove it or choose another --out")
        self.parts.mkdir(parents=True, exist_ok=True)
        stamp = self.parts / _FINGERPRINT
        if stamp.exists() and not stamp.is_file():
            raise StudyError(f"{stamp}: exists and is not a file (the study's digest is written there): remove it "
                             f"or choose another --out")
        for leftover in self.parts.glob(".*.tmp"):  # a write the process was killed in
            leftover.unlink(missing_ok=True)
        if resume and stamp.is_file():
            if stamp.read_text().strip() != fingerprint:
                raise StudyError(f"--resume: {self.folder} holds the results of a different study (or of this "
                                 f"file before it was changed); use another --out, or run without --resume")
            for part in sorted(self.parts.glob("part-*.npz")):
                try:
                    records = self._read_part(part)
                except Exception as exc:  # noqa: BLE001 - any damage (zip, npy, JSON, fields): recompute its cases
                    self.damaged.append(f"{part.name} ({type(exc).__name__}: {exc})")
                    part.unlink(missing_ok=True)
                    continue
                for record in records:
                    self.records.setdefault(record.case, record)
        else:
            for part in self.parts.glob("part-*.npz"):
                part.unlink()
            write_atomic(stamp, lambda f: f.write(fingerprint.encode()))
        self.reused = len(self.records)

    @staticmethod
    def _read_part(path: Path) -> list[CaseRecord]:
        with np.load(path, allow_pickle=False) as data:
            rows = json.loads(str(data["rows"]))
            eigenvalues = data["eigenvalues"] if "eigenvalues" in data.files else None
        return [CaseRecord.from_row(row, None if eigenvalues is None else eigenvalues[i]) for i, row in enumerate(rows)]

    def add(self, records: list[CaseRecord]) -> None:
        """Persist a finished chunk (one part file), then remember its cases."""
        if not records:
            return
        arrays = {"rows": np.array(json.dumps([r.as_row() for r in records], allow_nan=False))}
        if records[0].eigenvalues is not None:
            arrays["eigenvalues"] = np.stack([r.eigenvalues for r in records])
        name = f"part-{records[0].case:08d}-{uuid.uuid4().hex[:8]}.npz"
        write_atomic(self.parts / name, lambda f: np.savez(f, **arrays))
        for r in records:
            self.records[r.case] = r

    def sorted_records(self) -> list[CaseRecord]:
        return [self.records[c] for c in sorted(self.records)]

    def write_results_csv(self) -> Path:
        """``results.csv`` from every finished case, sorted by case (atomically replaced)."""
        header = ["case", *self.keys, "status", "message", *self.quantities]
        text = io.StringIO()
        writer = csv.writer(text, lineterminator="\n")
        writer.writerow(header)
        for r in self.sorted_records():
            writer.writerow([r.case, *(_csv_value(r.values[k]) for k in self.keys), r.status, r.message,
                             *(_csv_value(r.quantities.get(q)) for q in self.quantities)])
        return write_atomic(self.folder / RESULTS_FILE, lambda f: f.write(text.getvalue().encode()))

    def write_eigenvalues(self, speeds: np.ndarray, modes: tuple[str, ...]) -> Path:
        records = self.sorted_records()
        eigenvalues = (np.stack([r.eigenvalues for r in records]) if records
                       else np.zeros((0, len(speeds), 4), dtype=complex))
        arrays = {"case": np.array([r.case for r in records], dtype=np.int64), "speeds": np.asarray(speeds),
                  "eigenvalues": eigenvalues, "modes": np.array(modes)}
        return write_atomic(self.folder / EIGENVALUES_FILE, lambda f: np.savez(f, **arrays))

    def write_summary(self, summary: dict) -> Path:
        text = json.dumps(summary, indent=2, allow_nan=False) + "\n"
        return write_atomic(self.folder / STUDY_FILE, lambda f: f.write(text.encode()))


def read_results_csv(path) -> list[dict[str, str]]:
    """``results.csv`` as a list of ``{column: text}`` rows."""
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def check_study_folder(folder: Path, fingerprint: str) -> None:
    """Refuse (StudyError) an output folder that holds anything but a run of this study: a study writes
    into an empty folder, or one whose ``parts/`` stamp is this study's digest (a re-run or a resume;
    the files it does not write are kept); a simulate run's folder, another study's or the user's own
    files are never mixed with or replaced."""
    from ..motion.output import LOCK_FILE, TEMP_PREFIX

    folder = Path(folder)
    if not folder.is_dir():
        return
    contents = sorted(n for n in os.listdir(folder) if n != LOCK_FILE and not n.startswith(TEMP_PREFIX))
    if not contents:
        return
    stamp = folder / PARTS / _FINGERPRINT
    try:
        ours = stamp.is_file() and stamp.read_text().strip() == fingerprint
    except (OSError, UnicodeDecodeError):
        ours = False
    if ours:
        return
    shown = ", ".join(contents[:8]) + (f" and {len(contents) - 8} more" if len(contents) > 8 else "")
    what = "another study's results" if stamp.is_file() else "files that are not a run of this study"
    raise StudyError(f"--out {str(folder)!r} holds {what} ({shown}): choose another --out (an empty or new "
                     f"folder), or remove them")
