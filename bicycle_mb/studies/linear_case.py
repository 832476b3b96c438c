"""Linear cases: the eigenvalues against speed and the characteristic speeds of one bicycle per case.

A case's bicycle is the study's model with the case's symbols replaced (:meth:`BicycleParameters.replace`,
which validates the set again); its Appendix A coefficients give the labelled eigenvalues at the study's
speeds and the characteristic speeds searched over ``[max(0, min(speeds)), max(speeds)]`` with the default
sweep, in the one call ``bicycle-mb eig`` makes (:func:`bicycle_mb.linear.eigen.eigenvalues`).  If it
fails, the eigenvalues and the characteristic speeds (:func:`bicycle_mb.linear.eigen.characteristic_speeds`)
are tried apart, so that the message says which.

So each case equals ``bicycle-mb eig MODEL --speeds FROM:TO:N`` for its bicycle.  An invalid parameter set
or a singular mass matrix is a failed case with the error's message.
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from ..linear.analytic import benchmark_coefficients
from ..linear.eigen import DEFAULT_SEARCH_POINTS, characteristic_speeds, eigenvalues
from ..model.parameters import BicycleParameters
from .records import COMPLETED, FAILED, CaseRecord

__all__ = ["LINEAR_QUANTITIES", "LinearChunk", "run_linear_chunk", "warm_up_linear"]

#: A linear case's quantities, in the order of ``results.csv`` (m/s, except the frequency in rad/s).
LINEAR_QUANTITIES = ("weave_speed", "weave_frequency", "capsize_speed", "double_root_speed", "stable_from",
                     "stable_to", "n_stable_ranges")


_ERRORS = (ParameterError, ValueError, ArithmeticError, np.linalg.LinAlgError)


class LinearChunk:
    """A chunk of linear cases: the base bicycle, the speeds, and ``(case, {symbol: value})`` pairs."""

    def __init__(self, parameters: BicycleParameters, speeds: np.ndarray, cases: list[tuple[int, dict]]):
        self.parameters = parameters
        self.speeds = np.asarray(speeds, dtype=float)
        self.cases = cases


def _quantities(found) -> dict:
    stable = found.stable_range
    return {"weave_speed": found.weave_speed, "weave_frequency": found.weave_frequency,
            "capsize_speed": found.capsize_speed, "double_root_speed": found.double_root_speed,
            "stable_from": stable[0][0] if stable else None, "stable_to": stable[0][1] if stable else None,
            "n_stable_ranges": len(stable)}


def run_linear_chunk(chunk: LinearChunk) -> list[CaseRecord]:
    """Every case of the chunk: a pure function of the base bicycle, the speeds and the case's values.

    Returns
    -------
    list of CaseRecord
        In the chunk's order; each with its eigenvalues, shape (len(speeds), 4) complex (NaN if failed).
    """
    speeds = chunk.speeds
    v_min, v_max = max(0.0, float(speeds.min())), float(speeds.max())
    records: list[CaseRecord] = []
    for case, values in chunk.cases:
        try:
            coeffs = benchmark_coefficients(chunk.parameters.with_values(values))
        except _ERRORS as exc:
            records.append(_failed(case, values, str(exc), len(speeds)))
            continue
        try:  # one call, as bicycle-mb eig makes it (the speeds followed with the search's sweep)
            result = eigenvalues(coeffs, speeds, search_points=DEFAULT_SEARCH_POINTS)
            records.append(CaseRecord(case, values, COMPLETED, "", _quantities(result.characteristic),
                                      result.eigenvalues))
            continue
        except _ERRORS:
            pass  # which of the two parts failed, and why: each on its own
        try:
            eigs = eigenvalues(coeffs, speeds, characteristic=False).eigenvalues
        except _ERRORS as exc:
            records.append(_failed(case, values, str(exc), len(speeds)))
            continue
        try:
            found = characteristic_speeds(coeffs, v_min, v_max, DEFAULT_SEARCH_POINTS)
        except _ERRORS as exc:
            records.append(CaseRecord(case, values, FAILED, f"characteristic speeds: {exc}",
                                      dict.fromkeys(LINEAR_QUANTITIES), eigs))
            continue
        records.append(CaseRecord(case, values, COMPLETED, "", _quantities(found), eigs))
    return records


def _failed(case: int, values: dict, message: str, n_speeds: int) -> CaseRecord:
    nan = np.full((n_speeds, 4), np.nan + 1j * np.nan)
    return CaseRecord(case, values, FAILED, message, dict.fromkeys(LINEAR_QUANTITIES), nan)


def warm_up_linear() -> None:
    """Run one small case in this process, so that the first chunk pays no import or set-up cost."""
    from ..model.parameters import benchmark_parameters

    run_linear_chunk(LinearChunk(benchmark_parameters(), np.linspace(0.0, 10.0, 3), [(0, {})]))
