"""Loads that change in time: constant loads plus a rectangular steer-torque pulse, rectangular pulses
of the torques at an assembled model's joints, forces at points of the bodies over time windows, and
torque records played back (the steer and lean torques', a joint's).

A loads object with a ``breakpoints`` attribute (such as :class:`LoadSchedule`) makes a run restart its
solver at each breakpoint, so that no step straddles a jump or a kink.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..model.dynamics import Loads, PointForce

__all__ = ["SteerTorquePulse", "JointTorquePulse", "ForcePulse", "TorqueSeries", "LoadSchedule", "FORCE_SHAPES",
           "SERIES_LOADS", "MAX_SERIES_BREAKPOINTS"]

#: Time shapes of a :class:`ForcePulse`.
FORCE_SHAPES = ("rectangle", "half-sine")
#: The loads a :class:`TorqueSeries` can play back, besides ``<joint>_torque`` (the torque at an
#: assembled model's joint, :class:`~bicycle_mb.model.dynamics.Loads`' ``joint_torques``).
SERIES_LOADS = ("steer_torque", "lean_torque")
#: A series with more samples than this does not restart the solver at each of them (its kinks are
#: then left to the step-size control).
MAX_SERIES_BREAKPOINTS = 10_000


class _Window:
    """A load acting on ``start <= t < start + duration`` (s): its ``end``."""

    @property
    def end(self) -> float:
        return self.start + self.duration


@dataclass(frozen=True)
class SteerTorquePulse(_Window):
    """A rectangular steer-torque pulse: ``magnitude`` (N m) on ``start <= t < start + duration`` (s)."""

    magnitude: float
    start: float
    duration: float


@dataclass(frozen=True)
class JointTorquePulse(_Window):
    """A rectangular pulse of the torque at a joint (an assembled model's revolute body, by name):
    ``magnitude`` (N m) on ``start <= t < start + duration`` (s)."""

    joint: str
    magnitude: float
    start: float
    duration: float


@dataclass(frozen=True)
class ForcePulse(_Window):
    """A force at a material point of a body over a time window.

    body : str
        ``rear_frame``, ``front_frame``, ``rear_wheel`` or ``front_wheel``.
    point : tuple of 3 floats
        The point in the body's joint frame (m), carried with the body (see
        :meth:`bicycle_mb.model.dynamics.Bicycle.body_point`).
    direction : tuple of 3 floats
        Unit vector in ground axes (x forward, y right, z down).
    magnitude : float
        N; the force is ``magnitude * shape(t) * direction``.
    start, duration : float
        s; the force acts on ``start <= t < start + duration``.
    shape : str
        ``rectangle`` (constant over the window) or ``half-sine`` (``sin(pi (t - start) / duration)``).
    """

    body: str
    point: tuple
    direction: tuple
    magnitude: float
    start: float
    duration: float
    shape: str = "rectangle"

    def __post_init__(self):
        if self.shape not in FORCE_SHAPES:
            raise ValueError(f"shape = {self.shape!r}; the shapes are {', '.join(FORCE_SHAPES)}")
        d = np.array(self.direction, dtype=float)
        norm = float(np.linalg.norm(d))
        if d.shape != (3,) or not (math.isfinite(norm) and norm > 0):
            raise ValueError(f"direction = {self.direction!r} must be a non-zero finite 3-vector")
        object.__setattr__(self, "direction", tuple((d / norm).tolist()))
        if not (self.duration > 0 and math.isfinite(self.duration) and self.start >= 0 and math.isfinite(self.start)
                and math.isfinite(self.magnitude)):
            raise ValueError(f"start = {self.start!r} s, duration = {self.duration!r} s, magnitude = "
                             f"{self.magnitude!r} N: start >= 0, duration > 0 and magnitude finite")

    def force_at(self, t: float) -> PointForce | None:
        """The :class:`PointForce` acting at ``t``, or None outside the window."""
        if not self.start <= t < self.end:
            return None
        factor = 1.0 if self.shape == "rectangle" else math.sin(math.pi * (t - self.start) / self.duration)
        f = self.magnitude * factor
        return PointForce(self.body, self.point, tuple(f * c for c in self.direction))


@dataclass(frozen=True)
class TorqueSeries:
    """A torque record played back: linear interpolation between the samples ``(t, value)``, held at
    the first value before the first time and at the last value after the last.

    load : str
        ``steer_torque``, ``lean_torque`` or ``<joint>_torque`` (N m), added to the constant one.
    times, values : tuple of float
        Strictly increasing times (s) and the torques (N m) there.
    """

    load: str
    times: tuple
    values: tuple
    _t: np.ndarray = field(init=False, repr=False, compare=False)
    _v: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        if self.load not in SERIES_LOADS and not (self.load.endswith("_torque") and len(self.load) > 7):
            raise ValueError(f"load = {self.load!r}; a series plays back {', '.join(SERIES_LOADS)} or "
                             f"<joint>_torque")
        t = np.array(self.times, dtype=float)
        v = np.array(self.values, dtype=float)
        if t.ndim != 1 or t.shape != v.shape or len(t) == 0:
            raise ValueError("a torque series needs as many values as times, at least one")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
            raise ValueError("a torque series must hold finite times and values")
        if np.any(np.diff(t) <= 0):
            k = int(np.argmax(np.diff(t) <= 0))
            raise ValueError(f"the times must increase strictly: t = {t[k]!r} s is followed by {t[k + 1]!r} s")
        object.__setattr__(self, "_t", t)
        object.__setattr__(self, "_v", v)

    def __call__(self, t: float) -> float:
        return float(np.interp(t, self._t, self._v))

    @property
    def breakpoints(self) -> tuple[float, ...]:
        return tuple(self._t.tolist()) if len(self._t) <= MAX_SERIES_BREAKPOINTS else ()


@dataclass(frozen=True)
class LoadSchedule:
    """Constant loads plus an optional steer-torque pulse, joint-torque pulses, forces over windows and
    torque series; callable ``t -> Loads``.

    ``breakpoints`` lists the times where the loads jump or kink, where a run restarts its solver.
    """

    base: Loads = Loads()
    pulse: SteerTorquePulse | None = None
    forces: tuple = ()
    series: tuple = ()
    joint_pulses: tuple = ()

    def __post_init__(self):
        on = None
        if self.pulse is not None:
            on = replace(self.base, steer_torque=self.base.steer_torque + self.pulse.magnitude)
        object.__setattr__(self, "_on", on)
        points = []
        for item in (self.pulse, *self.forces, *self.joint_pulses):
            if item is not None:
                points += [item.start, item.end]
        for s in self.series:
            points += list(s.breakpoints)
        object.__setattr__(self, "_breakpoints", tuple(sorted(set(points))))

    @property
    def breakpoints(self) -> tuple[float, ...]:
        return self._breakpoints

    def __call__(self, t: float) -> Loads:
        p = self.pulse
        loads = self._on if (p is not None and p.start <= t < p.end) else self.base
        joints = {}
        if self.series:
            extra = {"steer_torque": 0.0, "lean_torque": 0.0}
            for s in self.series:
                if s.load in extra:
                    extra[s.load] += s(t)
                else:
                    joints[s.load[:-7]] = joints.get(s.load[:-7], 0.0) + s(t)
            loads = replace(loads, steer_torque=loads.steer_torque + extra["steer_torque"],
                            lean_torque=loads.lean_torque + extra["lean_torque"])
        for pulse in self.joint_pulses:
            if pulse.start <= t < pulse.end:
                joints[pulse.joint] = joints.get(pulse.joint, 0.0) + pulse.magnitude
        if joints:
            total = dict(loads.joint_torques)
            for name, torque in joints.items():
                total[name] = total.get(name, 0.0) + torque
            loads = replace(loads, joint_torques=tuple(total.items()))
        if self.forces:
            active = tuple(f for f in (pulse.force_at(t) for pulse in self.forces) if f is not None)
            if active:
                loads = replace(loads, forces=loads.forces + active)
        return loads
