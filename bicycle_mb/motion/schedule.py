"""Loads that change in time: constant loads plus a rectangular steer-torque pulse.

A loads object with a ``breakpoints`` attribute (such as :class:`LoadSchedule`) makes a run restart its
solver at each breakpoint, so that no step straddles a jump.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..model.dynamics import Loads

__all__ = ["SteerTorquePulse", "LoadSchedule"]


@dataclass(frozen=True)
class SteerTorquePulse:
    """A rectangular steer-torque pulse: ``magnitude`` (N m) on ``start <= t < start + duration`` (s)."""

    magnitude: float
    start: float
    duration: float

    @property
    def end(self) -> float:
        return self.start + self.duration


@dataclass(frozen=True)
class LoadSchedule:
    """Constant loads plus an optional steer-torque pulse; callable ``t -> Loads``.

    ``breakpoints`` lists the times where the loads jump, where a run restarts its solver.
    """

    base: Loads = Loads()
    pulse: SteerTorquePulse | None = None

    def __post_init__(self):
        on = None
        if self.pulse is not None:
            on = Loads(lean_torque=self.base.lean_torque,
                       steer_torque=self.base.steer_torque + self.pulse.magnitude,
                       drive_torque=self.base.drive_torque, drag_area=self.base.drag_area,
                       air_density=self.base.air_density)
        object.__setattr__(self, "_on", on)

    @property
    def breakpoints(self) -> tuple[float, ...]:
        return () if self.pulse is None else (self.pulse.start, self.pulse.end)

    def __call__(self, t: float) -> Loads:
        p = self.pulse
        if p is not None and p.start <= t < p.end:
            return self._on
        return self.base

