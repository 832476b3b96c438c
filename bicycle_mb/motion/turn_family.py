"""Families of steady turns along lean, by pseudo-arclength continuation (as AUTO and MatCont do).

Unknowns ``x = (lean, steer, p / P_SCALE)``, ``p`` the steer torque (N m) at a given speed or the
speed (m/s) hands-free; equations: the lean and steer accelerations of
:class:`bicycle_mb.motion.steady_turn.TurnEquations` zero (two equations, so the solutions form
curves).  Each branch is followed from a known point by steps of arclength ``ds`` in the scaled
``x``: a predictor along the tangent (the null vector of the 2 x 3 Jacobian, by finite differences),
then Newton on the equations plus ``t . (x - x_predicted) = 0``; ``ds`` grows after easy corrections and
is halved after failed ones.  Lean is just one of the unknowns, so a branch is followed through
folds (where it turns back in lean); a fold is where the tangent's lean component changes sign, and is
located by Brent's method on that component along the step.

Where branches start:

* given speed: upright straight running, ``(0, 0, 0)``, a regular point of the equations;
* hands-free: each bifurcation from straight running, the speeds where ``det(dF/d(lean, steer))`` at
  the upright state vanishes (the nonlinear model's ``det(g K0 + v^2 K2) = 0``; on the benchmark the
  capsize speed), started at a lean of ``+-SEED_LEAN`` from steer/lean equal to the null vector there.
  Straight running at zero lean solves the hands-free equations at every speed, so the two halves of
  such a branch are followed from their seeds away from zero and towards it, stopping as they reach
  it; the bifurcation point itself is the branch's turn at lean 0;
* any other branch: every turn that the search of :func:`bicycle_mb.motion.steady_turn.solve_at_lean`
  finds at :data:`COARSE_LEANS` leans across the range and that no branch followed so far passes
  through.

Branches are followed while the lean stays within the requested range (plus a margin), ``|steer| <
pi/2``, and hands-free ``0 < v <= 30`` m/s.  A branch that leaves the lean range and comes back into it
between the coarse leans is not found.  The turns are the branches' points at the requested leans
(Newton at fixed lean from the step that crosses it), each with its linearization; a change of
stability between neighbouring turns of a branch is located by Brent's method on the leading real
part along the branch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from ..errors import ConfigurationError
from ..linear.linearize import central_difference
from ..model.dynamics import MODES, Bicycle
from .steady_turn import (ACCEPT_RESIDUAL, MAX_SPEED, STEER_LIMIT, STEER_POINTS, SteadyTurnError, TurnEquations,
                          check_hold, check_lean, check_speed, make_turn, solve_at_lean, steer_samples)
from .turn_joints import JointTurnEquations, solve_joint_turns
from .turn_linearization import linearize_turn

__all__ = ["TurnFamily", "turn_family", "bifurcations", "P_SCALE", "COARSE_LEANS", "SEED_LEAN"]

#: Scale of the third unknown in the arclength (N m or m/s per unit of lean in rad).
P_SCALE = 10.0
#: Leans searched for branches that pass through no starting point (on an assembled model, whose
#: single-lean search costs some 2-4 s a lean, fewer).
COARSE_LEANS, COARSE_LEANS_JOINTS = 9, 5
#: Lean (rad) at which a hands-free branch is started from its bifurcation.
SEED_LEAN = 0.01
_DS0, _DS_MIN, _DS_MAX = 0.01, 1e-6, 0.05
_MAX_STEPS = 4000
_PAD = 0.05  # rad beyond the requested lean range that a branch is followed
_TOL = 1e-11  # rad/s^2: corrector convergence


@dataclass
class TurnFamily:
    """Steady turns along lean.

    Attributes
    ----------
    speed : float or None
        The given speed (m/s); None for hands-free turns.
    leans : ndarray
        The requested leans (rad).
    turns : list of SteadyTurn
        The branches' turns at the requested leans, by branch and then along it.
    branches : list of int
        Branch number of each turn.
    arclength : list of float
        Position of each turn along its branch (scaled arclength).
    folds : list of dict
        ``branch``, ``lean``, ``steer``, ``speed``, ``steer_torque`` where a branch turns back in lean.
    stability_changes : list of dict
        ``branch``, ``mode`` and the same keys, where a verdict changes between neighbouring turns.
    ends : list of str
        Why each traced piece of a branch stopped.
    """

    speed: float | None
    leans: np.ndarray
    turns: list = field(default_factory=list)
    branches: list = field(default_factory=list)
    arclength: list = field(default_factory=list)
    folds: list = field(default_factory=list)
    stability_changes: list = field(default_factory=list)
    ends: list = field(default_factory=list)

    def as_dict(self) -> dict:
        turns = []
        for turn, branch in zip(self.turns, self.branches):
            record = turn.as_dict()
            record["branch"] = branch
            turns.append(record)
        return {"speed": self.speed, "hands_free": self.speed is None, "turns": turns, "folds": self.folds,
                "stability_changes": self.stability_changes}


class _Continuation:
    """The equations in scaled unknowns and the predictor-corrector."""

    def __init__(self, bicycle: Bicycle, speed: float | None, lo: float, hi: float, hold: dict | None = None):
        self.bicycle = bicycle
        #: An assembled model's joints: their angles are unknowns after steer, their accelerations equations;
        #: a joint held at a given angle has its torque (/ P_SCALE) as the unknown instead.
        self.joints = bicycle.parameters.layout.extra
        self.hold = dict(hold or {})
        self.held = np.array([n in self.hold for n in self.joints], dtype=bool)
        self._held_angles = np.array([self.hold.get(n, 0.0) for n in self.joints], dtype=float)
        self.eq = JointTurnEquations(bicycle) if self.joints else TurnEquations(bicycle)
        self.n = 3 + len(self.joints)
        self.speed = speed
        self.hands_free = speed is None
        self.lo, self.hi = lo - _PAD, hi + _PAD

    def physical(self, x) -> tuple[float, float, float, float]:
        """``(lean, steer, speed, torque)`` of ``x``."""
        p = float(x[-1]) * P_SCALE
        return (float(x[0]), float(x[1]), p, 0.0) if self.hands_free else (float(x[0]), float(x[1]), self.speed, p)

    def pack(self, lean, steer, angles, p, joint_torques=()) -> np.ndarray:
        """The unknowns ``(lean, steer, per joint its angle or, held, its torque / P_SCALE, p / P_SCALE)``."""
        torques = np.zeros(len(self.joints)) if not len(joint_torques) else np.asarray(joint_torques, dtype=float)
        joints = np.where(self.held, torques / P_SCALE, np.asarray(angles, dtype=float)) if self.joints else ()
        return np.array([lean, steer, *joints, p / P_SCALE], dtype=float)

    def _joints(self, x) -> tuple[np.ndarray, np.ndarray]:
        """The joints' angles (rad) and torques (N m) at ``x``."""
        z = np.asarray(x[2:-1], dtype=float)
        return np.where(self.held, self._held_angles, z), np.where(self.held, z * P_SCALE, 0.0)

    def extra(self, x) -> dict:
        """The joints' angles at ``x`` (rad, by name; empty for the Whipple bicycle)."""
        return {n: float(a) for n, a in zip(self.joints, self._joints(x)[0])}

    def joint_torques(self, x) -> dict:
        """The held joints' torques at ``x`` (N m, by name)."""
        return {n: float(t) for n, t, h in zip(self.joints, self._joints(x)[1], self.held) if h}

    def F(self, x) -> np.ndarray:
        if not self.joints:
            return self.eq.accelerations(*self.physical(x))[:2]
        lean, steer, speed, torque = self.physical(x)
        angles, torques = self._joints(x)
        return self.eq.lateral(lean, steer, angles, speed, torque, torques)

    def J(self, x) -> np.ndarray:
        h = 1e-6
        cols = []
        for k in range(self.n):
            dx = np.zeros(self.n)
            dx[k] = h
            cols.append((self.F(x + dx) - self.F(x - dx)) / (2 * h))
        return np.column_stack(cols)

    @staticmethod
    def tangent(J, orient) -> np.ndarray:
        """The unit null vector of ``J`` (n - 1, n) on the side of ``orient``."""
        t = np.cross(J[0], J[1]) if J.shape == (2, 3) else np.linalg.svd(J)[2][-1]
        t /= np.linalg.norm(t)
        return t if t @ orient >= 0 else -t

    def turns_at(self, lean: float) -> list:
        """Every turn the single-lean search finds at ``lean``, as unknowns ``x``."""
        if self.joints:
            # (the upright branch of joint angles only: the scans that follow far branches cost twice
            # as much again, and the branches they find reach other coarse leans too)
            found = solve_joint_turns(self.eq, lean, self.speed, steer_samples(lean, STEER_POINTS), ACCEPT_RESIDUAL,
                                      MAX_SPEED, hold=self.hold, scans=(0,))
            return [self.pack(lean, s, angles, v if self.hands_free else t, tau) for s, angles, v, t, tau in found]
        return [self.pack(lean, s, (), v if self.hands_free else t)
                for s, v, t in solve_at_lean(self.eq, lean, self.speed)]

    def correct(self, pred, t):
        """Newton on ``F(x) = 0, t.(x - pred) = 0`` from ``pred``; None if it fails."""
        x = pred.copy()
        for _ in range(10):
            F = self.F(x)
            A = np.vstack([self.J(x), t])
            dx = np.linalg.solve(A, -np.append(F, t @ (x - pred)))
            x = x + dx
            if np.max(np.abs(dx)) < 1e-12 or (np.max(np.abs(F)) < _TOL and np.max(np.abs(dx)) < 1e-9):
                return x
        return None

    def at_lean(self, lean, guess):
        """Newton on (steer, p) at a fixed lean from ``guess`` (3,); None if it fails."""
        x = np.array([lean, *guess[1:]], dtype=float)
        best, best_r = None, math.inf
        for _ in range(12):
            try:
                F = self.F(x)
                r = float(np.max(np.abs(F)))
                if r < best_r:
                    best, best_r = x.copy(), r
                elif r < 1e-12:
                    break
                dx = np.linalg.solve(self.J(x)[:, 1:], -F)
            except (ConfigurationError, np.linalg.LinAlgError):
                break
            x[1:] += dx
        return best if best_r < 1e-9 else None

    def inside(self, x) -> str | None:
        """None while ``x`` is in the followed range, else why not."""
        lean, steer, speed, _ = self.physical(x)
        if not self.lo <= lean <= self.hi:
            return "left the lean range"
        if abs(lean) >= math.pi / 2 - 1e-3:
            return "lean reached 90 degrees"
        if abs(steer) >= STEER_LIMIT:
            return "steer reached 90 degrees"
        if self.hands_free and not 0 < speed <= MAX_SPEED:
            return "speed left 0 < v <= 30 m/s"
        if any(not abs(a) < math.pi / 2 for a in self._joints(x)[0]):
            return "a joint reached 90 degrees"
        return None


def bifurcations(bicycle: Bicycle, max_speed: float = MAX_SPEED) -> list[tuple[float, float]]:
    """Speeds (m/s, ``0 < v <= max_speed``) where hands-free turns bifurcate from upright straight
    running, with steer/lean along the null vector there: ``[(speed, steer_per_lean), ...]``.

    The Jacobian ``D(v)`` of the lean and steer accelerations with respect to lean and steer at the
    upright state is ``-M^-1 (g K0 + v^2 K2)``, exactly quadratic in ``v`` (``D(v) = D0 + v^2 D2``), so
    with ``D0`` and ``D2`` from central differences of the nonlinear model its determinant is a
    quadratic in ``v^2`` whose positive roots are the bifurcation speeds.  On an assembled model ``D`` is
    on every lateral coordinate (lean, steer, the joints), still ``D0 + v^2 D2``, and the speeds are
    the generalized eigenvalues ``v^2`` of ``(D0, -D2)`` (:func:`_bifurcation_vectors`)."""
    return [(v, float(null[1])) for v, null in _bifurcation_vectors(bicycle, max_speed)]


def _bifurcation_vectors(bicycle: Bicycle, max_speed: float, held=None) -> list[tuple[float, np.ndarray]]:
    """:func:`bifurcations` with the whole null vector there (lean, steer, per joint its angle or, for
    the joints ``held`` (a mask) upright, its torque in N m; lean 1)."""
    if bicycle.parameters.layout.extra:
        return _joint_bifurcations(bicycle, max_speed, held)
    eq = TurnEquations(bicycle)

    def jac(speed):
        cols = []
        for k in range(2):
            def f(h, k=k):
                return eq.accelerations(h if k == 0 else 0.0, h if k == 1 else 0.0, speed)[:2]
            cols.append(central_difference(f, 0.05, 4)[0])
        return np.column_stack(cols)

    D0 = jac(0.0)
    D2 = jac(1.0) - D0
    det = [np.linalg.det(D2), D0[0, 0] * D2[1, 1] + D2[0, 0] * D0[1, 1] - D0[0, 1] * D2[1, 0] - D2[0, 1] * D0[1, 0],
           np.linalg.det(D0)]
    scale = max(abs(c) for c in det)
    det[0] = 0.0 if abs(det[0]) < 1e-12 * scale else det[0]  # det K2 = 0 exactly for the Whipple bicycle
    out = []
    for w in np.roots(det):
        if abs(w.imag) > 1e-12 * abs(w) or not 0 < w.real <= max_speed**2:
            continue
        D = D0 + w.real * D2
        ratio = -D[0, 0] / D[0, 1] if abs(D[0, 1]) >= abs(D[1, 1]) else -D[1, 0] / D[1, 1]
        out.append((math.sqrt(w.real), np.array([1.0, float(ratio)])))
    return sorted(out, key=lambda b: b[0])


def _joint_bifurcations(bicycle: Bicycle, max_speed: float, held=None) -> list[tuple[float, np.ndarray]]:
    from scipy.linalg import eigvals

    eq = JointTurnEquations(bicycle)
    k = 2 + len(eq.extra)
    held = np.zeros(k - 2, dtype=bool) if held is None else np.asarray(held, dtype=bool)

    def jac(speed):  # the lateral accelerations on lean, steer and the joint angles (held: torques), at upright
        cols = []
        for j in range(k):
            def f(h, j=j):
                x = np.zeros(k)
                x[j] = h
                z = x[2:]
                return eq.lateral(x[0], x[1], np.where(held, 0.0, z), speed, 0.0, np.where(held, z, 0.0))
            cols.append(central_difference(f, 0.05, 4)[0])
        return np.column_stack(cols)

    D0 = jac(0.0)
    D2 = jac(1.0) - D0
    out = []
    for w in eigvals(D0, -D2):
        if not np.isfinite(w) or abs(w.imag) > 1e-12 * abs(w) or not 0 < w.real <= max_speed**2:
            continue
        null = np.linalg.svd(D0 + w.real * D2)[2][-1]
        if abs(null[0]) < 1e-9 * np.max(np.abs(null)):
            continue  # the joints alone buckle there: no branch of leaning turns starts from it
        out.append((math.sqrt(w.real), null / null[0]))
    return sorted(out, key=lambda b: b[0])


def _parse(leans) -> np.ndarray:
    leans = np.atleast_1d(np.asarray(leans, dtype=float))
    if leans.ndim != 1 or leans.size == 0:
        raise SteadyTurnError("leans must be a non-empty sequence of angles (rad)")
    for lean in leans:
        check_lean(lean)
    return np.sort(leans)


def turn_family(bicycle: Bicycle, leans, *, speed: float | None = None, hands_free: bool = False,
                linearize: bool = True, hold: dict | None = None) -> TurnFamily:
    """The steady turns at ``leans`` on every branch found, by continuation along lean.

    Parameters
    ----------
    bicycle : Bicycle
    leans : array_like
        Leans (rad, ``|lean| < pi/2``) at which turns are reported.
    speed : float, optional
        Given speed (m/s, > 0): branches of the torque that holds a turn.
    hands_free : bool
        Steer torque zero: branches of the speed.
    linearize : bool
        Linearize each turn in both modes and locate stability changes.
    hold : dict, optional
        An assembled model's joints held at given angles (rad, by name) by torques of their own, which
        the turns report (as :func:`bicycle_mb.motion.steady_turn.steady_turns`' ``hold``).  With a joint
        held away from upright straight running is no turn, and the branches start from the coarse
        single-lean searches alone.

    Returns
    -------
    TurnFamily
    """
    leans = _parse(leans)
    if hands_free == (speed is not None):
        raise SteadyTurnError("give either a speed or hands_free=True")
    if speed is not None:
        speed = check_speed(speed, bicycle)
    lo, hi = float(leans[0]), float(leans[-1])
    hold = check_hold(bicycle, hold)
    cont = _Continuation(bicycle, None if hands_free else float(speed), lo, hi, hold)
    # Straight running is a turn (of every speed, hands-free) only with the held joints held upright.
    straight = not any(hold.values())
    family = TurnFamily(speed=None if hands_free else float(speed), leans=leans)
    tracer = _Tracer(cont, leans, family)
    count = COARSE_LEANS_JOINTS if bicycle.parameters.layout.extra else COARSE_LEANS
    coarse = np.linspace(lo, hi, count) if hi > lo else np.array([lo])
    tracer.extra = [c for c in coarse if not (hands_free and abs(c) < 2 * SEED_LEAN)]

    if hands_free and straight:
        for v_b, null in _bifurcation_vectors(bicycle, MAX_SPEED, cont.held):
            branch = tracer.new_branch()
            x_b = cont.pack(0.0, 0.0, np.zeros(cont.n - 3), v_b)
            if 0.0 in leans:
                tracer.hit(branch, 0.0, x_b, requested=True)
            for sign in (1.0, -1.0):
                lean0 = sign * SEED_LEAN
                if not cont.lo <= lean0 <= cont.hi:
                    continue
                x0 = cont.at_lean(lean0, cont.pack(lean0, null[1] * lean0, null[2:] * lean0, v_b, null[2:] * lean0))
                if x0 is not None:
                    tracer.trace_both(branch, x0, sign * float(np.linalg.norm(x0 - x_b)), stop_at_zero=True)
    elif not hands_free and straight and (lo <= 0.0 <= hi or cont.lo <= 0.0 <= cont.hi):
        tracer.trace_both(tracer.new_branch(), np.zeros(cont.n), 0.0)
    for lean in tracer.extra:
        for x0 in cont.turns_at(float(lean)):
            if not tracer.known(x0):
                tracer.trace_both(tracer.new_branch(), x0, 0.0)
    tracer.finish(linearize)
    return family


class _Tracer:
    """Follows branches, collects their points at the requested (and coarse) leans and their folds."""

    def __init__(self, cont: _Continuation, leans: np.ndarray, family: TurnFamily):
        self.cont, self.leans, self.family = cont, leans, family
        self.extra: list[float] = []
        self.n_branches = 0
        self.hits: list[tuple[int, float, np.ndarray, bool]] = []  # branch, s, x, requested
        self.paths: dict[int, list[tuple[float, np.ndarray, np.ndarray]]] = {}

    def new_branch(self) -> int:
        self.n_branches += 1
        self.paths[self.n_branches - 1] = []
        return self.n_branches - 1

    def hit(self, branch, s, x, requested):
        self.hits.append((branch, s, x, requested))

    def known(self, x) -> bool:
        return any(h[2][0] == x[0] and np.max(np.abs(h[2][1:] - x[1:])) < 1e-6 for h in self.hits)

    def _targets(self, a, b):
        """Requested and coarse leans in ``(a, b]`` (or ``[b, a)``): crossed by a step from a to b."""
        def crossed(t):
            return a < t <= b if a < b else b <= t < a

        out = [(t, True) for t in self.leans if crossed(t)]
        out += [(t, False) for t in self.extra if crossed(t) and not any(t == r for r, _ in out)]
        return out

    def trace_both(self, branch, x0, s0, stop_at_zero=False):
        cont = self.cont
        J0 = cont.J(x0)
        t0 = cont.tangent(J0, np.array([1.0, 1e-6] + [0.0] * (cont.n - 2)))
        for lean in list(self.leans) + self.extra:
            if lean == x0[0]:
                self.hit(branch, s0, x0, lean in self.leans)
                break
        self.paths[branch].append((s0, x0, t0))
        closed = self._trace(branch, x0, t0, s0, +1, stop_at_zero)
        if not closed:
            self._trace(branch, x0, -t0, s0, -1, stop_at_zero)

    def _trace(self, branch, x0, t, s, direction, stop_at_zero) -> bool:
        cont, ds = self.cont, _DS0
        x = x0
        for step in range(_MAX_STEPS):
            x_new = None
            while ds >= _DS_MIN:
                try:
                    x_new = cont.correct(x + ds * t, t)
                    if x_new is not None:
                        t_new = cont.tangent(cont.J(x_new), t)
                        if t_new @ t > 0.9 or ds <= 4 * _DS_MIN:
                            break
                except (ConfigurationError, np.linalg.LinAlgError):
                    pass
                x_new = None
                ds /= 2
            if x_new is None:
                self.family.ends.append(f"branch {branch}: the corrector failed at {cont.physical(x)}")
                return False
            s_new = s + direction * ds
            why = cont.inside(x_new)
            if stop_at_zero and x[0] * x_new[0] <= 0:
                why = "reached the bifurcation from straight running"
            if why is None or why == "left the lean range" or stop_at_zero:
                for lean, requested in self._targets(x[0], x_new[0]):
                    if stop_at_zero and not lean * x[0] > 0:
                        continue
                    guess = x + (x_new - x) * (lean - x[0]) / (x_new[0] - x[0])
                    found = cont.at_lean(lean, guess)
                    if found is not None:
                        self.hit(branch, s + direction * ds * (lean - x[0]) / (x_new[0] - x[0]), found, requested)
                if why is None and t[0] * t_new[0] < 0:
                    self._fold(branch, x, t, s, direction, ds)
            if why is not None:
                self.family.ends.append(f"branch {branch}: {why}")
                return False
            self.paths[branch].append((s_new, x_new, direction * t_new))
            if step > 10 and np.linalg.norm(x_new - x0) < 0.5 * ds:
                self.family.ends.append(f"branch {branch}: closed loop")
                return True
            x, t, s = x_new, t_new, s_new
            if step > 0:
                # relative to the torque's size: where it grows without bound (towards 90 degrees of
                # steer) the branch is followed in a number of steps that grows with its logarithm
                ds = min(ds * 1.5, _DS_MAX * max(1.0, abs(x[-1])))
        self.family.ends.append(f"branch {branch}: step limit")
        return False

    def _point(self, x, t, s_base, direction, s):
        """The branch's point at arclength ``s`` from a path point ``(x, t)`` at ``s_base``."""
        return self.cont.correct(x + direction * (s - s_base) * t, t)

    def _fold(self, branch, x, t, s, direction, ds):
        cont = self.cont

        def lean_slope(sigma):
            y = self._point(x, t, 0.0, 1.0, sigma)
            return cont.tangent(cont.J(y), t)[0]

        try:
            sigma = brentq(lean_slope, 0.0, ds, xtol=1e-12)
            y = self._point(x, t, 0.0, 1.0, sigma)
        except (ValueError, ConfigurationError, np.linalg.LinAlgError, TypeError):
            return
        if y is not None:
            lean, steer, speed, torque = cont.physical(y)
            self.family.folds.append({"branch": branch, "lean": lean, "steer": steer, "speed": speed,
                                      "steer_torque": torque, "arclength": s + direction * sigma})

    def finish(self, linearize: bool):
        cont, fam = self.cont, self.family
        requested = sorted((h for h in self.hits if h[3]), key=lambda h: (h[0], h[1]))
        for branch, s, x, _ in requested:
            lean, steer, speed, torque = cont.physical(x)
            fam.turns.append(make_turn(cont.bicycle, lean, steer, speed, torque, hands_free=cont.hands_free,
                                       linearize=linearize, extra=cont.extra(x),
                                       joint_torques=cont.joint_torques(x)))
            fam.branches.append(branch)
            fam.arclength.append(s)
        fam.folds.sort(key=lambda f: (f["branch"], f["arclength"]))
        if linearize:
            self._stability_changes()

    def _stability_changes(self):
        fam, cont = self.family, self.cont
        for k in range(len(fam.turns) - 1):
            if fam.branches[k] != fam.branches[k + 1]:
                continue
            for mode in MODES:
                a, b = fam.turns[k].linearization[mode], fam.turns[k + 1].linearization[mode]
                if a.stable == b.stable:
                    continue
                branch, s_a, s_b = fam.branches[k], fam.arclength[k], fam.arclength[k + 1]
                path = sorted(self.paths[branch], key=lambda p: p[0])

                def lead(s):
                    base = max((p for p in path if p[0] <= s), key=lambda p: p[0], default=path[0])
                    y = self._point(base[1], base[2], base[0], 1.0, s)
                    lean, steer, speed, torque = cont.physical(y)
                    return linearize_turn(cont.bicycle, lean=lean, steer=steer, speed=speed, steer_torque=torque,
                                          modes=(mode,), extra=cont.extra(y),
                                          joint_torques=cont.joint_torques(y))[mode].leading_real_part

                try:
                    s = brentq(lead, s_a, s_b, xtol=1e-9)
                    base = max((p for p in path if p[0] <= s), key=lambda p: p[0], default=path[0])
                    lean, steer, speed, torque = cont.physical(self._point(base[1], base[2], base[0], 1.0, s))
                except (ValueError, ConfigurationError, np.linalg.LinAlgError, TypeError):
                    continue
                fam.stability_changes.append({"branch": branch, "mode": mode, "lean": lean, "steer": steer,
                                              "speed": speed, "steer_torque": torque, "arclength": s,
                                              "becomes": "stable" if b.stable else "unstable"})
