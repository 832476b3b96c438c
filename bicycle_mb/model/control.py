"""Feedback on the state inside the right-hand side: the named state a controller reads, and the
linear steer-torque law (PD) of scenarios' ``[control]`` tables.

A controller is any callable ``controller(t, state) -> {"steer_torque": T, "lean_torque": L}`` (N m;
either key may be left out; on an assembled model also ``"<joint>_torque"`` for a revolute body's
joint, ``"upper_body_torque"``).  ``state`` maps names to values at the evaluated state: the eight
coordinates of :mod:`bicycle_mb.model.conventions` (rad, m), an assembled model's extra ones, and their
rates ``<name>_rate`` (rad/s, m/s).  The torques are added to the applied ones (steer torque between the
frames about the steer axis, lean torque on the rear frame about its heading axis, a joint torque on the
body about its joint's axis and its reaction on the parent; signs of the paper: positive to the right,
a joint's by the right-hand rule about its axis).  The integrator sees the closed loop as one smooth
system.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..errors import BicycleError
from .conventions import INDEX, WHIPPLE_LAYOUT, Layout, describe_configuration

__all__ = ["StateView", "PDController", "PDLaws", "ControllerError", "CONTROL_OUTPUTS", "controller_torques", "STEER"]

#: The torques a controller may return (and ``<joint>_torque`` on an assembled model).
CONTROL_OUTPUTS = ("lean_torque", "steer_torque")
#: The default actuator of a :class:`PDController`: the steer torque.
STEER = "steer"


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
    """One torque from the lean and steer, any extra coordinates, and their rates, with no hidden sign::

        u = lean * (lean_angle - reference_lean) + lean_rate * lean_angle' + steer * steer_angle
            + steer_rate * steer_angle' + sum over extra: angle_gain * angle + rate_gain * angle'

    clipped to ``[-saturation, saturation]``, applied by ``actuator``: ``"steer"`` (the steer torque) or
    the name of a revolute body (the torque at its joint: a rider's hip torque).  Gains in N m/rad
    (``lean``, ``steer``, an extra angle's) and N m s/rad (the rates'); ``reference_lean`` in rad;
    ``saturation`` in N m (inf: none).  ``extra`` holds ``(coordinate, angle_gain, rate_gain)`` per extra
    coordinate the law reads (an assembled model's, :mod:`bicycle_mb.model.bodies`).
    """

    lean: float = 0.0
    lean_rate: float = 0.0
    steer: float = 0.0
    steer_rate: float = 0.0
    reference_lean: float = 0.0
    saturation: float = math.inf
    actuator: str = STEER
    extra: tuple = ()

    def __post_init__(self):
        for name in ("lean", "lean_rate", "steer", "steer_rate", "reference_lean"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name} = {getattr(self, name)!r} must be finite")
        if not self.saturation > 0:
            raise ValueError(f"saturation = {self.saturation!r} must be positive (inf for none)")
        if not isinstance(self.actuator, str) or not self.actuator:
            raise ValueError(f"actuator = {self.actuator!r} must be 'steer' or a revolute body's name")
        extra = tuple(tuple(term) for term in self.extra)
        for term in extra:
            if not (len(term) == 3 and isinstance(term[0], str) and all(math.isfinite(g) for g in term[1:])):
                raise ValueError(f"extra: {term!r} must be (coordinate, finite angle gain, finite rate gain)")
        names = [term[0] for term in extra]
        if len(set(names)) != len(names) or {"lean", "steer"} & set(names):
            raise ValueError(f"extra: {names!r}: each extra coordinate at most once, not lean or steer")
        object.__setattr__(self, "extra", tuple((n, float(a), float(r)) for n, a, r in extra))

    @property
    def is_steer_law(self) -> bool:
        """True for the Whipple law: the steer torque from lean and steer alone (what the compiled row
        pass and Appendix A's closed loop take)."""
        return self.actuator == STEER and not self.extra

    def coordinates(self) -> tuple[str, ...]:
        """The coordinates the law reads beyond lean and steer, and its actuator if that is a joint."""
        names = tuple(n for n, _, _ in self.extra)
        return names + ((self.actuator,) if self.actuator != STEER and self.actuator not in names else ())

    def value(self, state: Mapping) -> float:
        """The law's torque (N m) at ``state`` (a mapping by name, :class:`StateView`), saturated."""
        torque = (self.lean * (state["lean"] - self.reference_lean) + self.lean_rate * state["lean_rate"]
                  + self.steer * state["steer"] + self.steer_rate * state["steer_rate"])
        for name, angle_gain, rate_gain in self.extra:
            torque += angle_gain * state[name] + rate_gain * state[f"{name}_rate"]
        return min(max(torque, -self.saturation), self.saturation)

    def __call__(self, t: float, state: Mapping) -> dict:
        key = "steer_torque" if self.actuator == STEER else f"{self.actuator}_torque"
        return {key: self.value(state)}

    def feedback_matrices(self, coordinates: tuple = ("lean", "steer")) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The unsaturated law as ``f = P q + D q' + f0`` on ``q = coordinates`` (default lean and steer;
        an assembled model's lateral coordinates), ``f`` the torques on them (the lean torque, the
        steer torque, the joints' torques): returns ``P`` (N m/rad), ``D`` (N m s/rad), ``f0`` (N m).
        For the linearized equations ``M q'' + v C1 q' + (g K0 + v^2 K2) q = f`` (or ``z' = A z + B f``).
        Raises ValueError if the law reads or drives a coordinate not in ``coordinates``."""
        index = {name: i for i, name in enumerate(coordinates)}
        missing = [n for n in ("lean", "steer") + self.coordinates() if n not in index]
        if missing:
            raise ValueError(f"the control law reads or drives {missing[0]!r}, not one of the lateral coordinates "
                             f"{', '.join(coordinates)}")
        k = len(coordinates)
        row = index["steer" if self.actuator == STEER else self.actuator]
        P, D, f0 = np.zeros((k, k)), np.zeros((k, k)), np.zeros(k)
        P[row, index["lean"]], P[row, index["steer"]] = self.lean, self.steer
        D[row, index["lean"]], D[row, index["steer"]] = self.lean_rate, self.steer_rate
        for name, angle_gain, rate_gain in self.extra:
            P[row, index[name]] += angle_gain
            D[row, index[name]] += rate_gain
        f0[row] = -self.lean * self.reference_lean
        return P, D, f0


@dataclass(frozen=True)
class PDLaws:
    """Several :class:`PDController` laws, each driving its own actuator (the steer torque, a joint's
    torque): the rows of a gain matrix from lean, steer, the extra coordinates and their rates to the
    torques, ``f = P q + D q' + f0``, each row saturated on its own.  A rider balancing with steer and
    hip at once: one law on ``"steer"``, one on ``"upper_body"``."""

    laws: tuple

    def __post_init__(self):
        laws = tuple(self.laws)
        if len(laws) < 2 or not all(isinstance(law, PDController) for law in laws):
            raise ValueError(f"laws: {laws!r} must be two or more PDController laws (one alone is a PDController)")
        actuators = [law.actuator for law in laws]
        if len(set(actuators)) != len(actuators):
            raise ValueError(f"laws: the actuators {actuators!r} must differ (one law per torque)")
        object.__setattr__(self, "laws", laws)

    @property
    def is_steer_law(self) -> bool:
        """False: more than one torque."""
        return False

    @property
    def actuators(self) -> tuple[str, ...]:
        return tuple(law.actuator for law in self.laws)

    def coordinates(self) -> tuple[str, ...]:
        """The coordinates the laws read beyond lean and steer, and the joints they drive."""
        return tuple(dict.fromkeys(n for law in self.laws for n in law.coordinates()))

    def __call__(self, t: float, state: Mapping) -> dict:
        out: dict = {}
        for law in self.laws:
            out.update(law(t, state))
        return out

    def feedback_matrices(self, coordinates: tuple = ("lean", "steer")) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The sum of the laws' :meth:`PDController.feedback_matrices` (each fills its actuator's row)."""
        parts = [law.feedback_matrices(coordinates) for law in self.laws]
        return tuple(sum(p[i] for p in parts) for i in range(3))


_I_LEAN, _I_STEER = INDEX["lean"], INDEX["steer"]


def controller_torques(controller, t: float, q: np.ndarray, qdot: np.ndarray, x: float, y: float,
                       layout: Layout = WHIPPLE_LAYOUT) -> tuple[float, float, tuple]:
    """The lean and steer torques (N m) of ``controller`` at the evaluated state ``q``, ``qdot`` (the rear
    contact at ``x``, ``y``), and its joint torques as ``((index in q, N m), ...)`` (empty for a law on
    the steer).  Raises ControllerError if the controller fails or returns anything but finite torques
    on the model's joints."""
    unknown, joints = (), ()
    if type(controller) is PDController and controller.is_steer_law:  # the scenarios' law, without the mapping
        c = controller
        lean = 0.0
        steer = (c.lean * (q[_I_LEAN] - c.reference_lean) + c.lean_rate * qdot[_I_LEAN] + c.steer * q[_I_STEER]
                 + c.steer_rate * qdot[_I_STEER])
        steer = min(max(steer, -c.saturation), c.saturation)
    else:
        outputs = CONTROL_OUTPUTS + tuple(f"{n}_torque" for n in layout.extra)
        try:
            out = controller(t, StateView(q, qdot, x, y, layout))
            lean = float(out.get("lean_torque", 0.0))
            steer = float(out.get("steer_torque", 0.0))
            unknown = [k for k in out if k not in outputs]
            joints = tuple((layout.index[n], float(out[f"{n}_torque"])) for n in layout.extra if f"{n}_torque" in out)
        except ControllerError:
            raise
        except Exception as exc:  # the user's code: report what it raised, with the time
            raise ControllerError(f"the controller failed at t = {t:.6g} s: {type(exc).__name__}: {exc}") from None
        if unknown:
            raise ControllerError(f"the controller returned {unknown[0]!r}; it may return "
                                  f"{', '.join(outputs[:-1])} and {outputs[-1]} (N m)")
    if not (math.isfinite(lean) and math.isfinite(steer) and all(math.isfinite(v) for _, v in joints)):
        raise ControllerError(f"the controller returned lean_torque = {lean!r}, steer_torque = {steer!r}"
                              + "".join(f", {layout.names[i]}_torque = {v!r}" for i, v in joints)
                              + f" N m at t = {t:.6g} s ({describe_configuration(q)}): torques must be finite")
    return lean, steer, joints
