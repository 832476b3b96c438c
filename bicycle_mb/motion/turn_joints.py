"""Steady turns of an assembled model: the extra joints at their steady angles.

A model with extra coordinates (:mod:`bicycle_mb.model.bodies`: a rider's upper body on a hinge) turns
steadily when, besides lean, steer and speed, every extra angle ``theta`` is constant with its rate
zero, so that every independent acceleration of :class:`~bicycle_mb.model.reduced_ode.ReducedODE`
vanishes.  :mod:`bicycle_mb.motion.steady_turn` solves the Whipple bicycle's two equations by
eliminating the torque from ``det[a0, b] = 0``; with joints the unknowns are steer, the ``k`` angles
and the torque (or the speed), and the elimination is done on generalized forces instead.

The holding torques
-------------------
At a configuration with the lateral rates zero and the rear-wheel rate ``-v/rR``, the accelerations
are affine in the applied lateral torques ``f`` (lean torque, steer torque, a torque at each joint)::

    a = a0 + W f,    W = the accelerations' response to a unit torque on each lateral coordinate

(``W`` is the lateral block of the inverse reduced mass matrix, symmetric positive definite, and
depends on the configuration alone; the rear-wheel row needs no torque of its own: the power balance
of :mod:`bicycle_mb.motion.steady_turn` makes it vanish with the others).  The torques that hold the
configuration steady are ``f = -W^-1 a0`` (:meth:`JointTurnEquations.holding`), exactly affine in
``v^2`` (``a0`` is, ``W`` does not depend on ``v``).  A steady turn is a configuration held by the steer
torque alone: ``f_lean = 0`` and ``f_theta = 0``, the steer torque ``T = f_steer``; hands-free, also
``f_steer = 0`` (then ``v^2`` solves that component, which is affine in it).

The search
----------
For each steer angle of the Whipple search's samples, Newton's method (finite-difference Jacobian,
warm-started from the neighbouring sample, so that the search follows one branch of joint angles:
the upright one from zero) solves the joints' components for ``theta`` (and ``v^2`` hands-free); the
lean component left, ``g(steer)``, is continuous where that solution is, and its sign changes are
refined by Brent's method.  Each candidate is polished by Newton steps on all unknowns against the
accelerations themselves and kept where they vanish to ``ACCEPT_RESIDUAL`` (a sign change across a
singularity is not a turn).  A joint angle more than ``pi/2`` from upright is not searched (a body
hanging below its hinge is another branch).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from ..errors import ConfigurationError
from ..model.dynamics import CONSTANT_ENERGY, Bicycle, Loads
from ..model.reduced_ode import ReducedODE

__all__ = ["JointTurnEquations", "solve_joint_turns"]

#: Newton iterations of the inner solve and its tolerance on the joints' holding torques (N m).
INNER_ITERATIONS, INNER_TOLERANCE = 30, 1e-12
#: Finite-difference step of the inner Jacobian (rad).
INNER_STEP = 1e-6
#: Joint angles scanned (over ``(-pi/2, pi/2)``) where Newton's method does not find one joint's angle.
SCAN_POINTS = 37


class JointTurnEquations:
    """The holding torques and accelerations of an assembled model at steady-turn states."""

    def __init__(self, bicycle: Bicycle):
        self.bicycle = bicycle
        self.rR = bicycle.parameters.rR
        self.extra = bicycle.parameters.layout.extra
        self._loads = Loads()
        self.ode = ReducedODE(bicycle, CONSTANT_ENERGY, loads=lambda t: self._loads)
        ix = self.ode.index
        self._i_lean, self._i_steer, self._i_rate = ix["lean"], ix["steer"], ix["rear_wheel_rate"]
        self._i_extra = [ix[n] for n in self.extra]
        lateral = ("lean", "steer") + self.extra
        self._rows = np.array([ix[f"{n}_rate"] for n in lateral])
        self._all = np.array([ix[f"{n}_rate"] for n in self.ode.speeds])
        self._unit = ([Loads(lean_torque=1.0), Loads(steer_torque=1.0)]
                      + [Loads(joint_torques=((n, 1.0),)) for n in self.extra])
        self._y = np.zeros(len(self.ode.names))

    def _evaluate(self, lean, steer, angles, speed, loads: Loads) -> np.ndarray:
        self._loads = loads
        y = self._y
        y[self._i_lean], y[self._i_steer], y[self._i_rate] = lean, steer, -speed / self.rR
        y[self._i_extra] = angles
        return self.ode(0.0, y)

    def accelerations(self, lean, steer, angles, speed, torque: float = 0.0) -> np.ndarray:
        """Every independent acceleration (rad/s^2) at the state, with the steer torque ``torque``."""
        return self._evaluate(lean, steer, angles, speed, Loads(steer_torque=float(torque)))[self._all]

    def lateral(self, lean, steer, angles, speed, torque: float = 0.0) -> np.ndarray:
        """The lean, steer and joint accelerations (rad/s^2) at the state, with the steer torque ``torque``."""
        return self._evaluate(lean, steer, angles, speed, Loads(steer_torque=float(torque)))[self._rows]

    def holding(self, lean, steer, angles, speed) -> np.ndarray:
        """``f = -W^-1 a0``: the lean, steer and joint torques (N m) that hold the state steady."""
        a0 = self._evaluate(lean, steer, angles, speed, Loads())[self._rows]
        W = np.column_stack([self._evaluate(lean, steer, angles, speed, unit)[self._rows] - a0
                             for unit in self._unit])
        return -np.linalg.solve(W, a0)

    def holding_affine(self, lean, steer, angles) -> tuple[np.ndarray, np.ndarray]:
        """``(f0, f1)`` with ``f = f0 + v^2 f1`` (exact: ``a0`` is affine in ``v^2``, ``W`` independent of it)."""
        f0 = self.holding(lean, steer, angles, 0.0)
        return f0, self.holding(lean, steer, angles, 1.0) - f0


def _inner(eq: JointTurnEquations, lean: float, steer: float, start: np.ndarray, speed: float | None):
    """Joint angles (and ``v^2`` hands-free) holding ``steer`` at ``lean``: ``(angles, p, f)`` with the
    holding torques ``f`` there (``p`` the speed squared), or None where none is found.  Newton's
    method with backtracking from ``start``; for one joint, failing that, the root nearest ``start``
    among the sign changes of its holding torque on :data:`SCAN_POINTS` angles within ``pi/2``."""
    k = len(eq.extra)

    def solve(angles):
        if speed is not None:
            return speed**2, eq.holding(lean, steer, angles, speed)
        f0, f1 = eq.holding_affine(lean, steer, angles)
        if f1[1] == 0.0:
            return math.nan, f0 * math.nan
        p = -f0[1] / f1[1]
        return p, f0 + p * f1

    def converged(p, f):
        return np.max(np.abs(f[2:])) <= INNER_TOLERANCE * max(1.0, float(np.max(np.abs(f))))

    angles = np.array(start, dtype=float)
    p, f = solve(angles)
    for _ in range(INNER_ITERATIONS):
        if not (math.isfinite(p) and np.all(np.isfinite(f))):
            break
        if converged(p, f):
            return angles, p, f
        J = np.empty((k, k))
        for j in range(k):
            d = np.zeros(k)
            d[j] = INNER_STEP
            J[:, j] = (solve(angles + d)[1][2:] - solve(angles - d)[1][2:]) / (2 * INNER_STEP)
        try:
            step = np.clip(np.linalg.solve(J, -f[2:]), -0.3, 0.3)
        except np.linalg.LinAlgError:
            break
        for _ in range(8):  # backtrack until the joints' torques fall
            trial = angles + step
            if np.all(np.abs(trial) < math.pi / 2):
                pt, ft = solve(trial)
                if np.max(np.abs(ft[2:])) < np.max(np.abs(f[2:])):
                    break
            step = step / 2
        else:
            break
        angles, p, f = trial, pt, ft
    if k != 1:
        return None
    grid = np.linspace(-math.pi / 2, math.pi / 2, SCAN_POINTS)[1:-1]
    values = [solve(np.array([a]))[1][2] for a in grid]
    brackets = [(grid[i], grid[i + 1]) for i in range(len(grid) - 1) if values[i] * values[i + 1] < 0]
    if not brackets:
        return None
    lo, hi = min(brackets, key=lambda b: abs(0.5 * (b[0] + b[1]) - float(start[0])))
    a = brentq(lambda x: solve(np.array([x]))[1][2], lo, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps)
    p, f = solve(np.array([a]))
    return np.array([a]), p, f


def _safe_inner(eq, lean, steer, start, speed):
    try:
        return _inner(eq, lean, steer, start, speed)
    except (ConfigurationError, np.linalg.LinAlgError, ValueError, RuntimeError):  # (brentq meeting a nan)
        return None


def _polish(eq: JointTurnEquations, lean, steer, angles, speed, torque, hands_free):
    """Newton steps on steer, the angles and the torque (or the speed) against every lateral
    acceleration, kept while they lower the residual."""
    k = len(eq.extra)

    def residual(x):
        s, th, p = x[0], x[1:1 + k], x[-1]
        return eq.lateral(lean, s, th, p, 0.0) if hands_free else eq.lateral(lean, s, th, speed, p)

    x = np.concatenate([[steer], angles, [speed if hands_free else torque]])
    r = residual(x)
    for _ in range(4):
        h = 1e-7 * np.maximum(1.0, np.abs(x))
        J = np.column_stack([(residual(x + dx) - residual(x - dx)) / (2 * dx[j]) for j, dx in enumerate(np.diag(h))])
        try:
            step = np.linalg.lstsq(J, -r, rcond=None)[0]
        except np.linalg.LinAlgError:
            break
        trial = x + step
        rt = residual(trial)
        if not np.max(np.abs(rt)) < np.max(np.abs(r)):
            break
        x, r = trial, rt
    steer, angles, p = float(x[0]), x[1:1 + k].copy(), float(x[-1])
    return (steer, angles, p, 0.0) if hands_free else (steer, angles, speed, p)


def solve_joint_turns(eq: JointTurnEquations, lean: float, speed: float | None, steers: np.ndarray,
                      accept: float, max_speed: float) -> list[tuple[float, np.ndarray, float, float]]:
    """Every steady turn at ``lean`` found from the steer samples ``steers``: ``(steer, angles, speed,
    torque)``; ``speed`` None for the hands-free problem (``0 < v <= max_speed``)."""
    hands_free = speed is None
    k = len(eq.extra)
    values, starts = np.full(len(steers), math.nan), [np.zeros(k)] * len(steers)
    previous = np.zeros(k)
    for i, s in enumerate(steers):
        found = _safe_inner(eq, lean, float(s), previous, speed) or _safe_inner(eq, lean, float(s), np.zeros(k), speed)
        if found is not None:
            previous = found[0]
            values[i], starts[i] = found[2][0], found[0]

    def g(s, start):
        got = _safe_inner(eq, lean, s, start, speed)
        if got is None:
            raise ValueError("no joint angles")
        return got[2][0]

    turns = []
    for i in range(len(steers) - 1):
        if not values[i] * values[i + 1] < 0:  # (false for a nan on either side)
            continue
        try:
            s = float(brentq(g, steers[i], steers[i + 1], args=(starts[i],), xtol=1e-15,
                             rtol=4 * np.finfo(float).eps, maxiter=200))
            angles, p, f = _inner(eq, lean, s, starts[i], speed)
            if hands_free and not 0 < p <= max_speed**2:
                continue
            v = math.sqrt(p) if hands_free else speed
            sol = _polish(eq, lean, s, angles, v, f[1], hands_free)
            r = eq.accelerations(lean, sol[0], sol[1], sol[2], sol[3])
        except (ConfigurationError, ValueError, RuntimeError, TypeError):
            continue
        if not (np.max(np.abs(r)) <= accept and abs(sol[0]) < math.pi / 2):
            continue
        if hands_free and not 0 < sol[2] <= max_speed:
            continue
        if any(abs(sol[0] - t[0]) < 1e-9 for t in turns):
            continue
        turns.append(sol)
    turns.sort(key=(lambda t: t[2]) if hands_free else (lambda t: abs(t[0])))
    return turns
