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

Held joints
-----------
A joint may instead be *held* at a given angle by a torque of its own (a rider's hip torque holding
the upper body's lean): its angle is then known and its component of ``f`` is that torque, not zero.
With every joint held the inner solve below has no unknowns.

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

    def loads(self, torque: float = 0.0, joint_torques=()) -> Loads:
        """The steer torque and the joints' torques ``joint_torques`` (N m, one per extra coordinate)."""
        held = tuple((n, float(t)) for n, t in zip(self.extra, joint_torques) if t != 0.0)
        return Loads(steer_torque=float(torque), joint_torques=held)

    def _evaluate(self, lean, steer, angles, speed, loads: Loads) -> np.ndarray:
        self._loads = loads
        y = self._y
        y[self._i_lean], y[self._i_steer], y[self._i_rate] = lean, steer, -speed / self.rR
        y[self._i_extra] = angles
        return self.ode(0.0, y)

    def accelerations(self, lean, steer, angles, speed, torque: float = 0.0, joint_torques=()) -> np.ndarray:
        """Every independent acceleration (rad/s^2) at the state, with the steer torque ``torque`` and
        the joints' ``joint_torques``."""
        return self._evaluate(lean, steer, angles, speed, self.loads(torque, joint_torques))[self._all]

    def lateral(self, lean, steer, angles, speed, torque: float = 0.0, joint_torques=()) -> np.ndarray:
        """The lean, steer and joint accelerations (rad/s^2) at the state, with the steer torque ``torque``
        and the joints' ``joint_torques``."""
        return self._evaluate(lean, steer, angles, speed, self.loads(torque, joint_torques))[self._rows]

    def _response(self, lean, steer, angles, speed) -> tuple[np.ndarray, np.ndarray]:
        """``(a0, W)`` at the state: the lateral accelerations without torques and their response to a
        unit torque on each lateral coordinate."""
        a0 = self._evaluate(lean, steer, angles, speed, Loads())[self._rows]
        W = np.column_stack([self._evaluate(lean, steer, angles, speed, unit)[self._rows] - a0
                             for unit in self._unit])
        return a0, W

    def holding(self, lean, steer, angles, speed) -> np.ndarray:
        """``f = -W^-1 a0``: the lean, steer and joint torques (N m) that hold the state steady."""
        a0, W = self._response(lean, steer, angles, speed)
        return -np.linalg.solve(W, a0)

    def holding_affine(self, lean, steer, angles) -> tuple[np.ndarray, np.ndarray]:
        """``(f0, f1)`` with ``f = f0 + v^2 f1`` (exact: ``a0`` is affine in ``v^2``, ``W`` independent of
        it, so it is formed once, at v = 0)."""
        a00, W = self._response(lean, steer, angles, 0.0)
        a01 = self._evaluate(lean, steer, angles, 1.0, Loads())[self._rows]
        return -np.linalg.solve(W, a00), -np.linalg.solve(W, a01 - a00)


def _inner(eq: JointTurnEquations, lean: float, steer: float, start: np.ndarray, speed: float | None,
           held: np.ndarray | None = None):
    """Joint angles (and ``v^2`` hands-free) holding ``steer`` at ``lean``: ``(angles, p, f)`` with the
    holding torques ``f`` there (``p`` the speed squared), or None where none is found.  The joints
    ``held`` (a mask) keep their angles of ``start``; the others are solved by Newton's method with
    backtracking from ``start``; for one joint, failing that, the root nearest ``start`` among the sign
    changes of its holding torque on :data:`SCAN_POINTS` angles within ``pi/2``."""
    k = len(eq.extra)
    free = np.flatnonzero(~held) if held is not None else np.arange(k)
    n_free = len(free)

    def solve(angles):
        if speed is not None:
            return speed**2, eq.holding(lean, steer, angles, speed)
        f0, f1 = eq.holding_affine(lean, steer, angles)
        if f1[1] == 0.0:
            return math.nan, f0 * math.nan
        p = -f0[1] / f1[1]
        return p, f0 + p * f1

    def joints(f):  # the free joints' holding torques: zero at a turn
        return f[2:][free]

    def converged(p, f):
        return n_free == 0 or np.max(np.abs(joints(f))) <= INNER_TOLERANCE * max(1.0, float(np.max(np.abs(f))))

    def with_free(angles, values):
        out = np.array(angles, dtype=float)
        out[free] = values
        return out

    angles = np.array(start, dtype=float)
    p, f = solve(angles)
    for _ in range(INNER_ITERATIONS):
        if not (math.isfinite(p) and np.all(np.isfinite(f))):
            break
        if converged(p, f):
            return angles, p, f
        J = np.empty((n_free, n_free))
        for j in range(n_free):
            d = np.zeros(k)
            d[free[j]] = INNER_STEP
            J[:, j] = (joints(solve(angles + d)[1]) - joints(solve(angles - d)[1])) / (2 * INNER_STEP)
        try:
            step = np.clip(np.linalg.solve(J, -joints(f)), -0.3, 0.3)
        except np.linalg.LinAlgError:
            break
        for _ in range(8):  # backtrack until the joints' torques fall
            trial = with_free(angles, angles[free] + step)
            if np.all(np.abs(trial) < math.pi / 2):
                pt, ft = solve(trial)
                if np.max(np.abs(joints(ft))) < np.max(np.abs(joints(f))):
                    break
            step = step / 2
        else:
            break
        angles, p, f = trial, pt, ft
    if n_free != 1:
        return None
    j = int(free[0])
    grid = np.linspace(-math.pi / 2, math.pi / 2, SCAN_POINTS)[1:-1]
    values = [solve(with_free(angles, [a]))[1][2 + j] for a in grid]
    brackets = [(grid[i], grid[i + 1]) for i in range(len(grid) - 1) if values[i] * values[i + 1] < 0]
    if not brackets:
        return None
    lo, hi = min(brackets, key=lambda b: abs(0.5 * (b[0] + b[1]) - float(start[j])))
    a = brentq(lambda x: solve(with_free(angles, [x]))[1][2 + j], lo, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps)
    angles = with_free(angles, [a])
    p, f = solve(angles)
    return angles, p, f


def _safe_inner(eq, lean, steer, start, speed, held=None):
    try:
        return _inner(eq, lean, steer, start, speed, held)
    except (ConfigurationError, np.linalg.LinAlgError, ValueError, RuntimeError):  # (brentq meeting a nan)
        return None


def _polish(eq: JointTurnEquations, lean, steer, angles, speed, torque, hands_free, held, joint_torques):
    """Newton steps on steer, the free joints' angles, the torque (or the speed) and the held joints'
    torques against every lateral acceleration, kept while they lower the residual."""
    free, fixed = np.flatnonzero(~held), np.flatnonzero(held)
    k_free = len(free)

    def unpack(x):
        th = np.array(angles, dtype=float)
        th[free] = x[1:1 + k_free]
        tau = np.zeros(len(held))
        tau[fixed] = x[2 + k_free:]
        return x[0], th, x[1 + k_free], tau

    def residual(x):
        s, th, p, tau = unpack(x)
        return eq.lateral(lean, s, th, p, 0.0, tau) if hands_free else eq.lateral(lean, s, th, speed, p, tau)

    x = np.concatenate([[steer], np.asarray(angles, dtype=float)[free], [speed if hands_free else torque],
                        np.asarray(joint_torques, dtype=float)[fixed]])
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
    s, th, p, tau = unpack(x)
    return (float(s), th, float(p), 0.0, tau) if hands_free else (float(s), th, speed, float(p), tau)


def solve_joint_turns(eq: JointTurnEquations, lean: float, speed: float | None, steers: np.ndarray,
                      accept: float, max_speed: float, hold: dict | None = None,
                      scans: tuple = (0, 1, -1)) -> list[tuple]:
    """Every steady turn at ``lean`` found from the steer samples ``steers``: ``(steer, angles, speed,
    torque, joint_torques)``; ``speed`` None for the hands-free problem (``0 < v <= max_speed``).  The
    joints named in ``hold`` are held at those angles (rad) by their torques in ``joint_torques`` (N m;
    zero for the others, which take their steady angles).  ``scans``: which of the scans below to run
    (0 the upright branch, 1 and -1 following the samples up and down)."""
    hands_free = speed is None
    k = len(eq.extra)
    hold = dict(hold or {})
    held = np.array([n in hold for n in eq.extra], dtype=bool)
    base = np.array([float(hold.get(n, 0.0)) for n in eq.extra])

    def scan(follow: int):
        """The lean component at each steer sample, with the joint angles solved from upright (the
        upright branch of joint angles; ``follow`` 0) or from the last sample's solution, the samples
        taken in increasing (``follow`` 1) or decreasing steer (-1): the branch the samples lead to, a
        body hanging far over.  Each start falls back on the other.  The three together are mirror
        symmetric, as the turns are (the samples are); one alone misses turns (a scan that follows a
        body hanging far over passes a turn of the upright branch by)."""
        values, starts = np.full(len(steers), math.nan), [base] * len(steers)
        previous = base
        for i in (range(len(steers) - 1, -1, -1) if follow < 0 else range(len(steers))):
            s = float(steers[i])
            first, second = (previous, base) if follow else (base, previous)
            found = _safe_inner(eq, lean, s, first, speed, held) or _safe_inner(eq, lean, s, second, speed, held)
            if found is not None:
                previous = found[0]
                values[i], starts[i] = found[2][0], found[0]
        return values, starts

    def g(s, start):
        got = _safe_inner(eq, lean, s, start, speed, held)
        if got is None:
            raise ValueError("no joint angles")
        return got[2][0]

    turns = []
    brackets = []
    for follow in scans:
        values, starts = scan(follow)
        for i in range(len(steers) - 1):
            if not values[i] * values[i + 1] < 0:  # (false for a nan on either side)
                continue
            start = starts[i + 1] if follow < 0 else starts[i]  # its end on the side the scan came from
            if not any(j == i and np.max(np.abs(start - other), initial=0.0) < 1e-6 for j, other in brackets):
                brackets.append((i, start))
    for i, start in brackets:
        try:
            s = float(brentq(g, steers[i], steers[i + 1], args=(start,), xtol=1e-15,
                             rtol=4 * np.finfo(float).eps, maxiter=200))
            angles, p, f = _inner(eq, lean, s, start, speed, held)
            if hands_free and not 0 < p <= max_speed**2:
                continue
            v = math.sqrt(p) if hands_free else speed
            sol = _polish(eq, lean, s, angles, v, f[1], hands_free, held, np.where(held, f[2:], 0.0))
            r = eq.accelerations(lean, *sol)
        except (ConfigurationError, ValueError, RuntimeError, TypeError):
            continue
        if not (np.max(np.abs(r)) <= accept and abs(sol[0]) < math.pi / 2):
            continue
        if hands_free and not 0 < sol[2] <= max_speed:
            continue
        if any(abs(sol[0] - t[0]) < 1e-8 for t in turns):  # (found again, polished to ~1e-13)
            continue
        turns.append(sol)
    turns.sort(key=(lambda t: t[2]) if hands_free else (lambda t: abs(t[0])))
    return turns
