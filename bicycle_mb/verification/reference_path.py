"""The reference path as a first-order system: :class:`ReferenceODE` has the state layout of
:class:`bicycle_mb.model.reduced_ode.ReducedODE` but evaluates it by the readable reference
(:mod:`bicycle_mb.model.contact` and the KKT solve of :meth:`Bicycle.evaluate`), so that a run of
the integrated system can be repeated on the reference path and compared.

It is about 20 times slower than ``ReducedODE`` (Python, ~0.25 ms per evaluation), which is why the
simulations never use it; the verification runs it once per mode.  Each call also counts against
:data:`MAX_EVALUATIONS` (see :class:`CountedODE`).
"""

from __future__ import annotations

import numpy as np

from ..model.conventions import INDEPENDENT_SPEEDS
from ..model.dynamics import NO_LOADS, Bicycle, State

__all__ = ["ReferenceODE", "CountedODE", "MAX_EVALUATIONS", "EvaluationBudgetExceeded"]

#: Largest number of right-hand-side evaluations one verification run may take.  The correct model
#: takes fewer than 5000 per run (a 3 s run at rtol 1e-12 with DOP853 takes ~1400); a broken one
#: can drive the step size to nothing, and the verification must end (at 10-250 us per evaluation,
#: this budget is 1-25 s) with a failed check rather than hang.
MAX_EVALUATIONS = 100_000


class EvaluationBudgetExceeded(RuntimeError):
    """A run took more than :data:`MAX_EVALUATIONS` evaluations."""


class CountedODE:
    """``fun(t, y)`` that raises :class:`EvaluationBudgetExceeded` after ``budget`` calls."""

    def __init__(self, fun, budget: int = MAX_EVALUATIONS):
        self.fun, self.budget, self.calls = fun, budget, 0

    def __call__(self, t, y):
        self.calls += 1
        if self.calls > self.budget:
            raise EvaluationBudgetExceeded(f"the run took more than {self.budget} right-hand-side evaluations "
                                           f"(stopped at t = {t:.6g} s)")
        return self.fun(t, y)


class ReferenceODE:
    """The state derivative of ``ReducedODE(bicycle, mode, loads, rear_wheel_rate)``'s layout from
    the reference path: the pitch by :meth:`Bicycle.solve_configuration` (Newton, warm-started from
    the last pitch), the dependent rates by :meth:`Bicycle.dependent_rates`, the accelerations by
    :meth:`Bicycle.evaluate`.

    Parameters
    ----------
    layout : ReducedODE
        The integrated system whose state layout (``coordinates``, ``speeds``) this one shares.
    pitch_guess : float
        Start of the first pitch iteration (rad).
    """

    def __init__(self, bicycle: Bicycle, layout, loads=NO_LOADS, rear_wheel_rate: float = 0.0,
                 pitch_guess: float = 0.0):
        self.bicycle, self.mode, self.loads = bicycle, layout.mode, loads
        self.rear_wheel_rate = rear_wheel_rate
        self._index = bicycle.layout.index
        self._iq = np.array([self._index[n] for n in layout.coordinates])
        self._speeds = tuple(layout.speeds)
        self._iu = np.array([self._index[n] for n in layout.speeds])
        self._nq = len(layout.coordinates)
        self.pitch = pitch_guess

    def state(self, y: np.ndarray) -> State:
        """The consistent state of ``y`` by the reference path."""
        q = np.zeros(len(self._index))
        q[self._iq] = y[:self._nq]
        q[self._index["pitch"]] = self.pitch
        q = self.bicycle.solve_configuration(q)
        self.pitch = float(q[self._index["pitch"]])
        speeds = dict(zip(INDEPENDENT_SPEEDS, (0.0, 0.0, self.rear_wheel_rate)))  # the rear wheel's held
        speeds.update(zip(self._speeds, y[self._nq:].tolist()))
        qdot = self.bicycle.dependent_rates(q, speeds.pop("lean"), speeds.pop("steer"), speeds.pop("rear_wheel"),
                                            **{n: speeds[n] for n in self.bicycle.layout.extra})
        return State(q=q, qdot=qdot, layout=self.bicycle.layout)

    def __call__(self, t: float, y: np.ndarray) -> np.ndarray:
        state = self.state(y)
        loads = self.loads(t) if callable(self.loads) else self.loads
        ev = self.bicycle.evaluate(state, loads, self.mode)
        ydot = np.empty(self._nq + len(self._iu))
        ydot[:self._nq] = state.qdot[self._iq]
        ydot[self._nq:] = ev.qddot[self._iu]
        return ydot

