"""Nonlinear cases: one run of a scenario per case, or a bisection on whole runs.

A case's scenario is the study's ``[scenario]`` table with the case's scenario keys set (dotted names),
validated by :func:`bicycle_mb.motion.scenario.scenario_from_dict` (the scenario files' own parser, so
every key it knows can be varied) and run by :func:`bicycle_mb.motion.simulate.run_scenario`.  Varied
model keys (symbols and the extra bodies' ``bodies.<name>.<key>``) replace the study's parameters
(:meth:`~bicycle_mb.model.parameters.BicycleParameters.with_values`, validated again).  Statuses are the run's own, passed
through; a case that cannot start (invalid values, inconsistent initial conditions) is ``failed``.

Bisection (``[bisect] key, low, high, tolerance``): the largest value of ``key`` in [low, high] for which
the run ends ``completed`` (the bicycle did not fall, nor did the run fail), assuming that a run that
completes at some value also completes below it.  It runs ``low`` and ``high`` first, then halves the
bracket until it is no wider than ``tolerance``.  ``bisect_low`` is the largest value found to complete
(None if even ``low`` does not), ``bisect_high`` the smallest found not to (None if ``high`` completes),
``bisect_runs`` the number of runs; the other quantities are those of the run at ``bisect_low`` (or at
``low`` if that did not complete).
"""

from __future__ import annotations

import numpy as np

from ..errors import BicycleError
from ..model.parameters import BicycleParameters
from ..motion.scenario import scenario_from_dict
from .records import COMPLETED, FAILED, CaseRecord
from .spec import Bisect, is_model_key, set_dotted

__all__ = ["NONLINEAR_QUANTITIES", "BISECT_QUANTITIES", "NonlinearChunk", "run_nonlinear_chunk",
           "warm_up_nonlinear"]

#: A run's quantities, in the order of ``results.csv``: s, rad, rad, m/s, 1, m.
NONLINEAR_QUANTITIES = ("t_end", "max_abs_lean", "max_abs_steer", "final_speed", "energy_drift_relative",
                        "max_holonomic_residual")
#: With ``[bisect]``: the bracket found (the bisected key's unit) and the number of runs.
BISECT_QUANTITIES = ("bisect_low", "bisect_high", "bisect_runs")


class NonlinearChunk:
    """A chunk of nonlinear cases: the study's parameters, scenario table (with ``model``), source name
    for messages, optional bisection, and ``(case, {key: value})`` pairs."""

    def __init__(self, parameters: BicycleParameters, scenario: dict, source: str, bisect: Bisect | None,
                 cases: list[tuple[int, dict]]):
        self.parameters = parameters
        self.scenario = scenario
        self.source = source
        self.bisect = bisect
        self.cases = cases


def _run(chunk: NonlinearChunk, values: dict) -> tuple[str, str, dict, bool]:
    """One run with ``values`` set: (status, message, quantities, success)."""
    from ..motion.simulate import run_scenario

    model_values = {k: v for k, v in values.items() if is_model_key(k)}
    data = chunk.scenario
    for key, value in values.items():
        if not is_model_key(key):
            data = set_dotted(data, key, value)
    empty = dict.fromkeys(NONLINEAR_QUANTITIES)
    try:
        parameters = chunk.parameters.with_values(model_values) if model_values else chunk.parameters
        scenario = scenario_from_dict(data, source=chunk.source, parameters=parameters)
        result = run_scenario(scenario)
    except (BicycleError, ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
        return FAILED, f"the run cannot start: {exc}", empty, False
    if not len(result.t):
        return result.status, result.message, empty, bool(result.success)
    quantities = {
        "t_end": result.t_end,
        "max_abs_lean": float(np.max(np.abs(result["lean"]))),
        "max_abs_steer": float(np.max(np.abs(result["steer"]))),
        "final_speed": float(result["speed"][-1]),
        "energy_drift_relative": result.energy_drift_relative,
        "max_holonomic_residual": result.max_holonomic_residual,
    }
    return result.status, result.message, quantities, bool(result.success)


def _bisect(chunk: NonlinearChunk, values: dict) -> tuple[str, str, dict, bool]:
    b = chunk.bisect
    runs = 0

    def run(x):
        nonlocal runs
        runs += 1
        return _run(chunk, {**values, b.key: x})

    lo_run = run(b.low)
    if lo_run[0] != COMPLETED:
        status, message, quantities, success = lo_run
        extra = {"bisect_low": None, "bisect_high": b.low, "bisect_runs": runs}
        return status, f"{message}; {b.key} = {b.low!r} (bisect.low) already does not complete", \
            {**quantities, **extra}, success
    hi_run = run(b.high)
    if hi_run[0] == COMPLETED:
        status, message, quantities, success = hi_run
        return status, f"{message}; {b.key} = {b.high!r} (bisect.high) still completes", \
            {**quantities, "bisect_low": b.high, "bisect_high": None, "bisect_runs": runs}, success
    lo, hi, best = b.low, b.high, lo_run
    while hi - lo > b.tolerance:
        mid = 0.5 * (lo + hi)
        if not lo < mid < hi:  # a tolerance below the values' round-off: the bracket cannot shrink
            break
        outcome = run(mid)
        if outcome[0] == COMPLETED:
            lo, best = mid, outcome
        else:
            hi = mid
    status, message, quantities, success = best
    return status, message, {**quantities, "bisect_low": lo, "bisect_high": hi, "bisect_runs": runs}, success


def run_nonlinear_chunk(chunk: NonlinearChunk) -> list[CaseRecord]:
    """Every case of the chunk, each a pure function of the study and its values."""
    records = []
    for case, values in chunk.cases:
        status, message, quantities, success = (_bisect if chunk.bisect is not None else _run)(chunk, values)
        records.append(CaseRecord(case, values, status, message, quantities, None, success))
    return records


def warm_up_nonlinear() -> None:
    """Import the dynamics and load the compiled kernels (numba's cache) in this process, once."""
    from ..model.dynamics import Bicycle
    from ..model.parameters import benchmark_parameters
    from ..motion.simulate import simulate

    simulate(Bicycle(benchmark_parameters()), mode="constant-energy", duration=0.01, speed=4.6,
             initial={"lean_rate": 0.1}, sample_interval=0.01)
