"""``trajectory.csv`` written while a run goes (issue 16: a long run does not hold its table in memory).

The rows go to a temporary file in the output folder and become ``trajectory.csv`` by one rename
when the run's results are written (:func:`bicycle_mb.motion.output.write_results`), with the same
format and guarantees as a file written whole (:mod:`bicycle_mb.motion.output`).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from ..errors import OutputError
from . import output as _output  # its helpers, looked up at each use (the soak's faults replace the flush)
from .output import TEMP_PREFIX, TRAJECTORY_FILE

from .result import COLUMNS

__all__ = ["TrajectoryStream"]


class TrajectoryStream:
    """``trajectory.csv`` written while a run goes, so that a long run does not hold its table in
    memory: pass it as ``rows`` to :func:`bicycle_mb.motion.simulate.simulate` (it is called with each
    block of rows, columns in the order of ``columns``: :data:`~bicycle_mb.motion.result.COLUMNS`, or
    :func:`~bicycle_mb.motion.result.columns_of` a model with extra coordinates) and then to
    :func:`~bicycle_mb.motion.output.write_results`, which renames it into place.

    The rows go to a temporary file in the output folder (:data:`TEMP_PREFIX`), never to
    ``trajectory.csv`` itself: the file appears whole, by one rename, when the run's results are
    written (also for a run that failed or was interrupted, which end normally with their rows so
    far), and not at all if the run raises; a killed process leaves only the temporary file, which the
    next :class:`~bicycle_mb.motion.output.FolderLock` removes.  Use as a context manager: leaving it without :meth:`commit`
    removes the temporary file.

    Raises OutputError naming ``trajectory.csv`` when the temporary file cannot be created or written.
    """

    def __init__(self, folder, columns: tuple[str, ...] = COLUMNS):
        self.path = Path(folder) / TRAJECTORY_FILE
        try:
            fd, self._tmp = tempfile.mkstemp(dir=self.path.parent, prefix=f"{TEMP_PREFIX}{os.getpid()}-",
                                             suffix="-" + TRAJECTORY_FILE)
        except OSError as exc:
            raise OutputError(self.path, exc.strerror or str(exc)) from None
        self._file = os.fdopen(fd, "wb")
        self.n_rows = 0
        self._guard(lambda: (hasattr(os, "fchmod") and os.fchmod(self._file.fileno(), _output._default_mode()),
                             self._file.write(_output.csv_header(columns))))

    def _guard(self, action):
        try:
            return action()
        except OSError as exc:
            self.discard()
            raise OutputError(self.path, exc.strerror or str(exc)) from None

    def __call__(self, rows: np.ndarray) -> None:
        """Append ``rows`` (shape (k, len(columns)))."""
        if self._file is None:
            raise ValueError(f"{self.path}: the stream is closed")
        self._guard(lambda: _output._csv_rows(self._file, rows))
        self.n_rows += len(rows)

    def commit(self) -> int:
        """Flush the rows to disk and rename the file onto ``trajectory.csv``; returns its size (bytes)."""
        def finish():
            _output._flush_to_disk(self._file)
            size = self._file.tell()
            self._file.close()
            self._file = None
            os.replace(self._tmp, self.path)
            return size
        return self._guard(finish)

    def discard(self) -> None:
        """Close and remove the temporary file (nothing happens to ``trajectory.csv``)."""
        if self._file is not None:
            try:
                self._file.close()
            except OSError:
                pass
            self._file = None
            _output._remove_quietly(self._tmp)

    def __enter__(self) -> "TrajectoryStream":
        return self

    def __exit__(self, *exc) -> None:
        self.discard()
