"""Feedback on the state inside the right-hand side: the named state a controller reads, and the
linear steer-torque law (PD) of scenarios' ``[control]`` tables.

A controller is any callable ``controller(t, state) -> {"steer_torque": T, "lean_torque": L}`` (N m;
either key may be left out).  ``state`` maps names to values at the evaluated state: the eight
coordinates of :mod:`bicycle_mb.model.conventions` (rad, m), an assembled model's extra ones, and their
rates ``<name>_rate`` (rad/s, m/s).  The torques are added to the applied ones (steer torque between the frames about the steer
axis, lean torque on the rear frame about its heading axis; signs of the paper: positive to the
right).  The integrator sees the closed loop as one smooth system.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..errors import BicycleError
from .conventions import INDEX, WHIPPLE_LAYOUT, Layout, describe_configuration

__all__ = ["StateView", "PDController", "ControllerError", "CONTROL_OUTPUTS", "controller_torques"]

#: The torques a controller may return.
CONTROL_OUTPUTS = ("lean_torque", "steer_torque")


class ControllerError(BicycleError):
    """A controller failed or returned something that is not a finite torque."""


class StateView(Mapping):
    """Read-only view of an evaluated state by name: coordinates ``q`` and rates ``qdot`` (the order of
    ``layout``, the model's), with the rear contact's ``x``, ``y`` those of the state (the evaluations move
    it to the origin)."""

    __slots__ = ("_q", "_qdot", "_x", "_y", "_index", "_NAMES")

    def __init__(self, q: np.ndarray, qdot: np.ndarray, x: float, y: float, layout: Layout = WHIPPLE_LAYOUT):
        self._q, self._qdot, self._x, self._y = q, qdot, x, y
        self._index = INDEX if layout is WHIPPLE_LAYOUT else layout.index
        self._NAMES = layout.names + layout.rate_names

    def __getitem__(self, name: str) -> float:
        if name.endswith("_rate"):
            return float(self._qdot[self._index[name[:-5]]])
        if name == "x":
            return self._x
        if name == "y":
            return self._y
        return float(self._q[self._index[name]])

    def __iter__(self):
        return iter(self._NAMES)

    def __len__(self) -> int:
        return len(self._NAMES)


@dataclass(frozen=True)
class PDController:
    """Steer torque from the lean and steer and their rates, with no hidden sign::

        T = lean * (lean_angle - reference_lean) + lean_rate * lean_angle' + steer * steer_angle
            + steer_rate * steer_angle'

    clipped to ``[-saturation, saturation]``.  Gains in N m/rad (``lean``, ``steer``) and N m s/rad
    (``lean_rate``, ``steer_rate``); ``reference_lean`` in rad; ``saturation`` in N m (inf: none).
    """

    lean: float = 0.0
    lean_rate: float = 0.0
    steer: float = 0.0
    steer_rate: float = 0.0
    reference_lean: float = 0.0
    saturation: float = math.inf

    def __post_init__(self):
        for name in ("lean", "lean_rate", "steer", "steer_rate", "reference_lean"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name} = {getattr(self, name)!r} must be finite")
        if not self.saturation > 0:
            raise ValueError(f"saturation = {self.saturation!r} must be positive (inf for none)")

    def __call__(self, t: float, state: Mapping) -> dict:
        torque = (self.lean * (state["lean"] - self.reference_lean) + self.lean_rate * state["lean_rate"]
                  + self.steer * state["steer"] + self.steer_rate * state["steer_rate"])
        return {"steer_torque": min(max(torque, -self.saturation), self.saturation)}

    def feedback_matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The unsaturated law as ``f = P q + D q' + f0`` on ``q = [lean, steer]``, ``f = [lean torque,
        steer torque]``: returns ``P`` (N m/rad), ``D`` (N m s/rad), ``f0`` (N m), each for the
        linearized equations ``M q'' + v C1 q' + (g K0 + v^2 K2) q = f``."""
        P = np.array([[0.0, 0.0], [self.lean, self.steer]])
        D = np.array([[0.0, 0.0], [self.lean_rate, self.steer_rate]])
        f0 = np.array([0.0, -self.lean * self.reference_lean])
        return P, D, f0


_I_LEAN, _I_STEER = INDEX["lean"], INDEX["steer"]


def controller_torques(controller, t: float, q: np.ndarray, qdot: np.ndarray, x: float, y: float,
                       layout: Layout = WHIPPLE_LAYOUT) -> tuple[float, float]:
    """The lean and steer torques (N m) of ``controller`` at the evaluated state ``q``, ``qdot`` (the rear
    contact at ``x``, ``y``).  Raises ControllerError if the controller fails or returns anything but
    finite torques."""
    unknown = ()
    if type(controller) is PDController:  # the scenarios' law: the same formula, without the mapping
        c = controller
        lean = 0.0
        steer = (c.lean * (q[_I_LEAN] - c.reference_lean) + c.lean_rate * qdot[_I_LEAN] + c.steer * q[_I_STEER]
                 + c.steer_rate * qdot[_I_STEER])
        steer = min(max(steer, -c.saturation), c.saturation)
    else:
        try:
            out = controller(t, StateView(q, qdot, x, y, layout))
            lean = float(out.get("lean_torque", 0.0))
            steer = float(out.get("steer_torque", 0.0))
            unknown = [k for k in out if k not in CONTROL_OUTPUTS]
        except ControllerError:
            raise
        except Exception as exc:  # the user's code: report what it raised, with the time
            raise ControllerError(f"the controller failed at t = {t:.6g} s: {type(exc).__name__}: {exc}") from None
    if unknown:
        raise ControllerError(f"the controller returned {unknown[0]!r}; it may return "
                              f"{' and '.join(CONTROL_OUTPUTS)} (N m)")
    if not (math.isfinite(lean) and math.isfinite(steer)):
        raise ControllerError(f"the controller returned lean_torque = {lean!r}, steer_torque = {steer!r} N m at "
                              f"t = {t:.6g} s ({describe_configuration(q)}): torques must be finite")
    return lean, steer
