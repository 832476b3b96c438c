"""One finished case: its values, status, message and quantities (and, for a linear case, its eigenvalues).

Statuses are strings and are passed through as the simulation reports them (``completed``, ``fell``,
``failed`` ...); a linear case is ``completed`` or ``failed``.  A case *failed* when its ``success`` is
false: for a run, :attr:`bicycle_mb.motion.result.SimulationResult.success`; a case that could not start
or whose parameters are invalid has status ``failed``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["COMPLETED", "FAILED", "CaseRecord"]

COMPLETED, FAILED = "completed", "failed"


def _plain(value):
    """JSON-safe: floats (non-finite as None), ints, strings, None."""
    if isinstance(value, (np.floating, np.integer)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


@dataclass
class CaseRecord:
    """A finished case.

    Attributes
    ----------
    case : int
        Its index in the study (row of :attr:`bicycle_mb.studies.spec.Study.cases`).
    values : dict of str -> float
        The varied keys' values.
    status, message : str
    quantities : dict of str -> float, int or None
        The kind's quantities (None where there is none, e.g. no capsize speed in the range).
    eigenvalues : ndarray, shape (n_speeds, 4), complex, or None
        Linear cases: the labelled eigenvalues (1/s) at the study's speeds.
    success : bool or None
        Whether the case succeeded; None means ``status != "failed"``.
    """

    case: int
    values: dict
    status: str
    message: str
    quantities: dict = field(default_factory=dict)
    eigenvalues: np.ndarray | None = None
    success: bool | None = None

    @property
    def ok(self) -> bool:
        return self.status != FAILED if self.success is None else bool(self.success)

    def as_row(self) -> dict:
        """The JSON-safe row (without the eigenvalues)."""
        return {"case": int(self.case), "values": {k: _plain(v) for k, v in self.values.items()},
                "status": self.status, "message": self.message, "success": self.ok,
                "quantities": {k: _plain(v) for k, v in self.quantities.items()}}

    @classmethod
    def from_row(cls, row: dict, eigenvalues: np.ndarray | None = None) -> "CaseRecord":
        return cls(case=int(row["case"]), values=dict(row["values"]), status=row["status"], message=row["message"],
                   quantities=dict(row["quantities"]), eigenvalues=eigenvalues, success=bool(row["success"]))
