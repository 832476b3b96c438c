"""The springs and dampers of the extra bodies' revolute joints (:mod:`bicycle_mb.model.bodies`).

A revolute joint with stiffness ``k``, rest angle ``a0`` and damping ``c`` acts on its coordinate
``a`` with the generalized force ``-k (a - a0) - c a'`` (an action-reaction pair between the body and
its parent, so it is internal to the bicycle).  The spring is conservative: its energy
``k (a - a0)^2 / 2`` is part of the potential energy, and its power is not counted as applied power.
The damper is not: its power ``-c a'^2`` is counted with the applied loads' (so the work a run
integrates, and the energy balance, include what it dissipates).  Both paths (the reference
:class:`~bicycle_mb.model.dynamics.Bicycle` and the integrated
:class:`~bicycle_mb.model.reduced_ode.ReducedODE`) take their torques and energy from here.
"""

from __future__ import annotations

import numpy as np

from .parameters import BicycleParameters

__all__ = ["JointSprings"]


class JointSprings:
    """The revolute joints' springs and dampers of one model, by coordinate index."""

    def __init__(self, parameters: BicycleParameters):
        index = parameters.layout.index
        joints = [b for b in parameters.bodies if b.joint == "revolute"]
        self.index = np.array([index[b.name] for b in joints], dtype=np.int64)
        self.stiffness = np.array([b.stiffness for b in joints])
        self.rest_angle = np.array([b.rest_angle for b in joints])
        self.damping = np.array([b.damping for b in joints])
        #: Whether any joint has a spring or a damper (else every torque is zero).
        self.any = bool(np.any(self.stiffness) or np.any(self.damping))

    def spring_torques(self, q: np.ndarray) -> np.ndarray:
        """``-k (a - a0)`` per joint (N m), in the order of :attr:`index`."""
        return -self.stiffness * (q[self.index] - self.rest_angle)

    def damper_torques(self, qdot: np.ndarray) -> np.ndarray:
        """``-c a'`` per joint (N m), in the order of :attr:`index`."""
        return -self.damping * qdot[self.index]

    def add_torques(self, q: np.ndarray, qdot: np.ndarray, tau: np.ndarray) -> None:
        """Add both torques to the generalized forces ``tau`` in place."""
        tau[self.index] += self.spring_torques(q) + self.damper_torques(qdot)

    def energy(self, q: np.ndarray) -> float:
        """The springs' stored energy ``sum k (a - a0)^2 / 2`` (J)."""
        d = q[self.index] - self.rest_angle
        return 0.5 * float(np.dot(self.stiffness * d, d))

    def spring_power(self, q: np.ndarray, qdot: np.ndarray) -> float:
        """The springs' power ``sum -k (a - a0) a'`` (W): minus the rate of their stored energy."""
        return float(np.dot(self.spring_torques(q), qdot[self.index]))
