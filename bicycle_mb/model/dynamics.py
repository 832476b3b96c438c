"""Constrained dynamics of the rolling Whipple bicycle.

The equations are those of the tree (:mod:`bicycle_mb.model.tree`) with the rolling constraints of
:mod:`bicycle_mb.model.contact` enforced by Lagrange multipliers::

    M(q) q'' + h(q, q') = tau + A(q)^T lambda,      A(q) q'' + zeta(q, q') = 0

``Bicycle.evaluate`` solves them as one linear (KKT) system for ``q''`` and the multipliers
``lambda``, which are the ground's forces on the wheels (ground axes); ``ReducedODE``, which the
simulations integrate and the linearizer differentiates, solves the same equations in null-space
form (independent speeds only) and recovers the multipliers when asked.  Two modes:

* ``constant-energy``: the rear wheel is free (free coasting; no drive unless a drive torque is applied);
  independent speeds lean, steer and rear-wheel rate.
* ``constant-speed``: the rear-wheel rate relative to the rear frame is prescribed (constant), as the
  SPACAR benchmark model does (``inpute 4 1``); one more constraint row, whose multiplier is the drive
  torque it takes.  Independent speeds lean and steer.

This module is the readable reference path: the data types (:class:`Loads`, :class:`State`,
:class:`Evaluation`, the modes) and :class:`Bicycle` (load a model, make a consistent state by name,
evaluate it by the KKT solve).  The integrated system is :class:`bicycle_mb.model.reduced_ode.ReducedODE`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dgesv

from .contact import (
    constraint_matrix,
    constraint_rows,
    holonomic_residuals,
    point_jacobian,
    solve_pitch,
    velocity_product_terms,
)
from .conventions import COORDINATE_NAMES, DEPENDENT_COORDINATES, INDEX, Layout, WHIPPLE_LAYOUT, describe_configuration
from ..errors import ConfigurationError
from .joint_springs import JointSprings
from .parameters import BicycleParameters, benchmark_parameters, load_model
from .tree import BODY_JOINTS, BicycleTree, build_tree

__all__ = ["MODES", "CONSTANT_ENERGY", "CONSTANT_SPEED", "SINGULAR_RCOND", "NO_LOADS", "NO_FORCE", "Loads", "State",
           "Evaluation", "Bicycle", "PointForce", "check_mode", "describe_configuration", "singular_constraints"]

CONSTANT_ENERGY = "constant-energy"
CONSTANT_SPEED = "constant-speed"
MODES = (CONSTANT_ENERGY, CONSTANT_SPEED)

_I_DEP = np.array([INDEX[n] for n in DEPENDENT_COORDINATES])
_I_X, _I_Y = INDEX["x"], INDEX["y"]
NO_FORCE = np.zeros(3)
NO_FORCE.flags.writeable = False

#: Reciprocal condition number of the dependent-rate block below which the constraint equations
#: count as singular (the front wheel's rolling direction is then unrelated to the rear frame's
#: motion, e.g. the handlebar turned through 90 degrees on a leaned bicycle).
SINGULAR_RCOND = 1e-10


def check_mode(mode: str) -> str:
    if mode not in MODES:
        raise ValueError(f"unknown mode {mode!r}; the modes are {', '.join(MODES)}")
    return mode


@dataclass(frozen=True)
class PointForce:
    """A force applied at a material point of one body.

    body : str
        ``rear_frame``, ``front_frame``, ``rear_wheel`` or ``front_wheel`` (:data:`BODY_JOINTS`).
    point : tuple of 3 floats
        The point in the body's joint frame (m), carried with the body; make it from ground axes at
        the reference configuration with :meth:`Bicycle.body_point`.
    force : tuple of 3 floats
        The force in ground axes (x forward, y right, z down), N.
    """

    body: str
    point: tuple
    force: tuple

    def __post_init__(self):
        if self.body not in BODY_JOINTS:
            raise ValueError(f"unknown body {self.body!r}; the bodies are {', '.join(BODY_JOINTS)}")
        for name in ("point", "force"):
            value = tuple(float(v) for v in getattr(self, name))
            if len(value) != 3 or not all(math.isfinite(v) for v in value):
                raise ValueError(f"{name} = {getattr(self, name)!r} must be three finite numbers")
            object.__setattr__(self, name, value)


@dataclass(frozen=True)
class Loads:
    """Applied loads (SI).

    lean_torque : N m, on the rear frame about its heading axis (generalized force on ``lean``).
    steer_torque : N m, action-reaction pair between rear and front frame about the steer axis.
    drive_torque : N m, action-reaction pair between rear frame and rear wheel about the rear axle
        (constant-energy mode only; in constant-speed mode it is an output).
    drag_area : m^2, aerodynamic C_d A; the drag force ``-1/2 rho C_d A |u| u`` acts at the rear
        frame's mass centre, ``u`` that point's velocity.
    air_density : kg/m^3.
    forces : tuple of PointForce
        Forces at points of the bodies (ground axes, N), mapped to generalized forces through the
        points' velocity Jacobians (Pinocchio's world-frame Jacobians shifted to the point).
    joint_torques : tuple of (str, float)
        Torques at extra bodies' revolute joints, by the joint's coordinate name (N m, an
        action-reaction pair between the body and its parent, right-handed about the joint's axis).
    """

    lean_torque: float = 0.0
    steer_torque: float = 0.0
    drive_torque: float = 0.0
    drag_area: float = 0.0
    air_density: float = 1.225
    forces: tuple = ()
    joint_torques: tuple = ()

    def __post_init__(self):
        torques = tuple(self.joint_torques.items()) if isinstance(self.joint_torques, dict) else self.joint_torques
        checked = []
        for pair in torques:
            name, value = pair
            if not isinstance(name, str) or not math.isfinite(float(value)):
                raise ValueError(f"joint_torques: {pair!r} must be a joint's name and a finite torque (N m)")
            checked.append((name, float(value)))
        object.__setattr__(self, "joint_torques", tuple(checked))

    @property
    def any(self) -> bool:
        """True if any load is applied (drag counts; the air density alone does not)."""
        return bool(self.lean_torque or self.steer_torque or self.drive_torque or self.drag_area or self.forces
                    or any(v for _, v in self.joint_torques))


NO_LOADS = Loads()


@dataclass(frozen=True)
class State:
    """Coordinates and their rates, each an array in the order of the model's
    :class:`~bicycle_mb.model.conventions.Layout` (the Whipple's eight by default); read them by name
    with :meth:`coordinate`, :meth:`rate` or the dicts."""

    q: np.ndarray
    qdot: np.ndarray
    layout: Layout = WHIPPLE_LAYOUT

    def coordinate(self, name: str) -> float:
        return float(self.q[self.layout.index[name]])

    def rate(self, name: str) -> float:
        return float(self.qdot[self.layout.index[name]])

    @property
    def coordinates(self) -> dict[str, float]:
        return {n: float(v) for n, v in zip(self.layout.names, self.q)}

    @property
    def rates(self) -> dict[str, float]:
        return {n: float(v) for n, v in zip(self.layout.names, self.qdot)}


@dataclass(frozen=True)
class Evaluation:
    """Everything the constrained dynamics gives at one state.

    Attributes
    ----------
    state : State
    qddot : ndarray, shape (n,)
        Coordinate accelerations (the model's layout).
    contact_forces : dict
        ``"rear"``, ``"front"``: ground force on the wheel, ndarray shape (3,), ground axes, N.
    drive_torque : float
        Drive torque on the rear wheel (N m): the one applied, or in constant-speed mode the one
        the prescribed rate takes.
    kinetic_energy, potential_energy : float
        J; potential energy zero with all mass on the ground plane.
    holonomic_residual : float
        Largest wheel contact height residual (m).
    nonholonomic_residual : float
        Largest contact-point material velocity component (m/s).
    applied_power : float
        Power of the applied loads, drive torque included (W).
    contact_points : dict
        ``"rear"``, ``"front"``: contact point on the ground, ndarray shape (3,), ground axes, m.
    """

    state: State
    mode: str
    qddot: np.ndarray
    contact_forces: dict
    drive_torque: float
    kinetic_energy: float
    potential_energy: float
    holonomic_residual: float
    nonholonomic_residual: float
    applied_power: float
    contact_points: dict

    @property
    def accelerations(self) -> dict[str, float]:
        return {n: float(v) for n, v in zip(self.state.layout.names, self.qddot)}

    @property
    def total_energy(self) -> float:
        return self.kinetic_energy + self.potential_energy

    def normal_force(self, wheel: str) -> float:
        """Normal load of a wheel on the ground (N, positive when pressing): ``-F_z``."""
        return -float(self.contact_forces[wheel][2])

    def as_dict(self) -> dict:
        """The JSON form: coordinates, rates, accelerations, contact_forces, energy, residuals."""
        return {
            "mode": self.mode,
            "coordinates": self.state.coordinates,
            "rates": self.state.rates,
            "accelerations": self.accelerations,
            "contact_forces": {w: [float(x) for x in f] for w, f in self.contact_forces.items()},
            "drive_torque": self.drive_torque,
            "energy": {"kinetic": self.kinetic_energy, "potential": self.potential_energy},
            "residuals": {"holonomic": self.holonomic_residual, "nonholonomic": self.nonholonomic_residual},
        }


def _full_mass_matrix(M: np.ndarray) -> np.ndarray:
    # Older Pinocchio versions fill only the upper triangle; make it symmetric either way.
    return np.triu(M) + np.triu(M, 1).T


class Bicycle:
    """A Whipple bicycle: the Pinocchio tree of a parameter set plus the rolling constraints.

    The model itself is immutable; each instance owns one Pinocchio ``Data`` workspace, so use one
    instance per thread.

    Examples
    --------
    >>> bike = Bicycle.from_file("models/meijaard2007_benchmark.toml")
    >>> state = bike.state(lean=0.1, steer=0.05, lean_rate=0.3, rear_wheel_rate=-4.6 / 0.3)
    >>> result = bike.evaluate(state, Loads(steer_torque=1.0))
    >>> result.accelerations["lean"], result.normal_force("front")
    """

    def __init__(self, parameters: BicycleParameters):
        self.parameters = parameters
        #: The model's coordinates: the Whipple's eight, then its revolute bodies'.
        self.layout: Layout = parameters.layout
        self.n = self.layout.n
        self._index = self.layout.index
        self._i_ind = np.array([self._index[n] for n in self.layout.independent_speeds])
        #: The revolute joints' springs and dampers.
        self.springs = JointSprings(parameters)
        self.tree: BicycleTree = build_tree(parameters)
        self.model = self.tree.model
        self.data = self.tree.create_data()
        # Older Pinocchio versions fill only the upper triangle of crba's mass matrix: find out once,
        # at a fixed generic configuration, whether it must be completed.
        M = pin.crba(self.model, self.data, np.linspace(0.1, 0.8, self.n))
        #: Whether crba's mass matrix must be completed from its upper triangle.
        self.mass_matrix_upper_only = not np.array_equal(M, M.T)

    @classmethod
    def from_file(cls, path: str | Path | None) -> "Bicycle":
        """The bicycle of a parameter file (.toml or BicycleParameters .txt), or of a shipped model by
        its name (``"FisherBenchmark"``, as on the command line); ``None`` gives the embedded benchmark
        bicycle (Table 1 of Meijaard et al. 2007)."""
        from .shipped import find_model

        return cls(load_model(find_model(path)) if path is not None else benchmark_parameters())

    @property
    def name(self) -> str:
        return self.parameters.name

    # ----------------------------------------------------------------------------------------
    # Consistent states
    def solve_configuration(self, q: np.ndarray) -> np.ndarray:
        """Return a copy of ``q`` with the pitch solved from the front contact condition."""
        q = np.array(q, dtype=float)
        return solve_pitch(self.tree, self.data, q)

    def dependent_rates(self, q: np.ndarray, lean_rate: float, steer_rate: float, rear_wheel_rate: float,
                        **extra_rates: float) -> np.ndarray:
        """All coordinate rates at a configuration ``q`` (pitch already consistent) from the independent
        speeds (the three of the Whipple, then the extra coordinates' by name, zero if not given), by
        solving the no-slip conditions ``A(q) dq/dt = 0``."""
        q = _at_origin(q)
        pin.computeJointJacobians(self.model, self.data, q)
        A = constraint_rows(self.tree, self.data)
        qdot = np.zeros(self.n)
        qdot[self._i_ind] = (lean_rate, steer_rate, rear_wheel_rate,
                             *(extra_rates.get(n, 0.0) for n in self.layout.extra))
        X = _solve_dependent(A.take(self._i_ind, axis=1), A, q)[2]
        qdot[_I_DEP] = -(X @ qdot[self._i_ind])
        return qdot

    def state(self, *, lean: float = 0.0, steer: float = 0.0, yaw: float = 0.0, x: float = 0.0, y: float = 0.0,
              rear_wheel: float = 0.0, front_wheel: float = 0.0, lean_rate: float = 0.0, steer_rate: float = 0.0,
              rear_wheel_rate: float = 0.0, pitch_guess: float = 0.0, **extra: float) -> State:
        """A consistent state from the independent coordinates and speeds, by name (rad, rad/s, m); an
        extra coordinate and its rate by its name and ``<name>_rate`` (zero if not given).

        The pitch is solved from the front contact condition (Newton from ``pitch_guess``), and the
        rates of x, y, yaw, pitch and front_wheel from the no-slip conditions.

        Raises
        ------
        ConfigurationError
            When the front wheel cannot touch the ground, the lean is at or past 90 degrees, or the
            constraint equations are singular there.
        """
        known = set(self.layout.extra) | set(self.layout.rate_names[len(COORDINATE_NAMES):])
        unknown = sorted(set(extra) - known)
        if unknown:
            raise TypeError(f"state() got an unknown coordinate or rate {unknown[0]!r}; the extra ones of this model: "
                            f"{', '.join(sorted(known)) or 'none'}")
        values = dict(x=x, y=y, yaw=yaw, lean=lean, pitch=pitch_guess, rear_wheel=rear_wheel, steer=steer,
                      front_wheel=front_wheel, lean_rate=lean_rate, steer_rate=steer_rate,
                      rear_wheel_rate=rear_wheel_rate, **{n: float(extra.get(n, 0.0)) for n in sorted(known)})
        for k, v in values.items():
            if not math.isfinite(v):
                raise ConfigurationError(f"{k} = {v!r} is not finite")
        q = np.array([values[n] for n in self.layout.names], dtype=float)
        q = self.solve_configuration(q)
        rates = {n: values[f"{n}_rate"] for n in self.layout.extra}
        return State(q=q, qdot=self.dependent_rates(q, lean_rate, steer_rate, rear_wheel_rate, **rates),
                     layout=self.layout)

    # ----------------------------------------------------------------------------------------
    # Dynamics
    def generalized_loads(self, q, qdot, loads: Loads, data: pin.Data | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Generalized applied forces, shape (n,), the revolute joints' springs and dampers included
        (:mod:`bicycle_mb.model.joint_springs`), and the sum of the external forces other than the
        ground's (drag and point forces, ground axes, N; what the vertical momentum balance needs), at
        the state whose placements and ``data.J`` (``computeJointJacobians``) are on ``data`` (by default
        ``self.data``; a :class:`~bicycle_mb.model.reduced_ode.ReducedODE` passes its own).

        A force ``F`` at a material point ``p`` of a body adds ``J_p^T F``, with ``J_p = [I, -skew(p)] J``
        the point's velocity Jacobian over the body's supporting joints, so its power is ``F . v_p``."""
        data = self.data if data is None else data
        tau = np.zeros(self.n)
        if self.springs.any:
            self.springs.add_torques(q, qdot, tau)
        tau[INDEX["lean"]] = loads.lean_torque
        tau[INDEX["steer"]] = loads.steer_torque
        tau[INDEX["rear_wheel"]] = loads.drive_torque
        for name, torque in loads.joint_torques:
            if name not in self.layout.extra:
                raise ValueError(f"a joint torque on {name!r}: this model's revolute joints are "
                                 f"{', '.join(self.layout.extra) or 'none'}")
            tau[self._index[name]] += torque
        external = NO_FORCE
        if loads.drag_area:
            Jc = self._rear_frame_com_jacobian(data)
            u = Jc @ qdot
            external = -0.5 * loads.air_density * loads.drag_area * math.sqrt(float(u @ u)) * u
            tau += Jc.T @ external
        for f in loads.forces:
            joint = BODY_JOINTS[f.body]
            point = data.oMi[self.tree.joint_ids[joint]].act(np.array(f.point))
            force = np.array(f.force)
            tau += point_jacobian(data.J, point, self.tree.support_mask(joint)).T @ force
            external = external + force
        return tau, external

    def body_point(self, body: str, point) -> np.ndarray:
        """A point given in ground axes at the reference configuration (upright, zero steer, rear contact
        at the origin) as coordinates in ``body``'s joint frame (m), or the body's mass centre for
        ``"mass_centre"``: the ``point`` of a :class:`PointForce` carried with that body."""
        if body not in BODY_JOINTS:
            raise ValueError(f"unknown body {body!r}; the bodies are {', '.join(BODY_JOINTS)}")
        joint = self.tree.joint_ids[BODY_JOINTS[body]]
        if isinstance(point, str):
            if point != "mass_centre":
                raise ValueError(f"point = {point!r}: give [x, y, z] (m) or \"mass_centre\"")
            return np.array(self.model.inertias[joint].lever)
        p = np.array([float(v) for v in point])
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError(f"point = {point!r} must be three finite numbers (m)")
        pin.forwardKinematics(self.model, self.data, np.zeros(self.n))
        return self.data.oMi[joint].actInv(p)

    def _rear_frame_com_jacobian(self, data: pin.Data) -> np.ndarray:
        """Velocity Jacobian (3, n) of the rear frame's mass centre (needs ``data.J``)."""
        com = data.oMi[self.tree.joint_ids["pitch"]].act(self.tree.rear_frame_com)
        return point_jacobian(data.J, com, self.tree.support_mask("pitch"))

    def _solve(self, q, qdot, loads: Loads, mode: str):
        """Accelerations and multipliers from the full constrained (KKT) system.

        Returns (qddot, multipliers, A, external, contacts) (``external``: drag and point forces, N); the multipliers are the ground forces of
        :data:`~bicycle_mb.model.contact.CONSTRAINT_ROWS`, then in constant-speed mode the drive torque;
        ``contacts`` the two :class:`~bicycle_mb.model.contact.WheelContact`.
        """
        model, data = self.model, self.data
        pin.computeJointJacobiansTimeVariation(model, data, q, qdot)
        A, contacts = constraint_matrix(self.tree, data)
        zeta = velocity_product_terms(self.tree, data, qdot)
        tau, external = self.generalized_loads(q, qdot, loads)
        pin.crba(model, data, q)
        pin.nonLinearEffects(model, data, q, qdot)
        if mode == CONSTANT_SPEED:
            if loads.drive_torque:
                raise ValueError("a drive torque cannot be applied in constant-speed mode: there it is an output")
            row = np.zeros(self.n)
            row[INDEX["rear_wheel"]] = 1.0
            A = np.vstack([A, row])
            zeta = np.append(zeta, 0.0)
        m, n = A.shape[0], self.n
        K = np.zeros((n + m, n + m))
        M = _full_mass_matrix(data.M) if self.mass_matrix_upper_only else data.M
        K[:n, :n] = M
        K[:n, n:] = -A.T
        K[n:, :n] = A
        rhs = np.concatenate([tau - data.nle, -zeta])
        try:
            sol = np.linalg.solve(K, rhs)
        except np.linalg.LinAlgError:
            raise ConfigurationError(f"the constrained equations of motion are singular at {describe_configuration(q)}") from None
        return sol[:n], sol[n:], A, external, contacts

    def evaluate(self, state: State, loads: Loads = NO_LOADS, mode: str = CONSTANT_ENERGY) -> Evaluation:
        """Accelerations, contact forces, energies and residuals at a consistent state."""
        check_mode(mode)
        q, qdot = _at_origin(state.q), state.qdot
        ground = np.array([state.q[_I_X], state.q[_I_Y], 0.0])
        qddot, lam, A, external, contacts = self._solve(q, qdot, loads, mode)
        data = self.data
        kinetic = float(pin.computeKineticEnergy(self.model, data, q, qdot))
        potential = float(pin.computePotentialEnergy(self.model, data, q)) + self.springs.energy(q)
        residual_h = max(abs(v) for v in holonomic_residuals(self.tree, data).values())
        residual_nh = float(np.max(np.abs(A[:5] @ qdot)))
        front = lam[2:5].copy()
        # The rear normal force is not a multiplier (the tree holds the rear wheel on the ground):
        # it follows from the vertical momentum balance of the whole bicycle.
        pin.centerOfMass(self.model, data, q, qdot, qddot)
        com_acc_z = float(data.acom[0][2])
        rear_z = self.parameters.total_mass * (com_acc_z - self.parameters.g) - front[2] - external[2]
        rear = np.array([lam[0], lam[1], rear_z])
        drive = float(lam[5]) if mode == CONSTANT_SPEED else loads.drive_torque
        # Power of every applied load: tau . q' (drag and point forces through their Jacobians, the
        # joints' dampers; not their springs, whose energy is potential), plus in constant-speed mode the
        # drive torque's (not in tau: there it is a multiplier).
        pin.computeJointJacobians(self.model, data, q)
        tau, _ = self.generalized_loads(q, qdot, loads)
        power = (float(tau @ qdot) - self.springs.spring_power(q, qdot)
                 + (drive * state.rate("rear_wheel") if mode == CONSTANT_SPEED else 0.0))
        return Evaluation(state=state, mode=mode, qddot=qddot, contact_forces={"rear": rear, "front": front},
                          drive_torque=drive, kinetic_energy=kinetic, potential_energy=potential,
                          holonomic_residual=residual_h, nonholonomic_residual=residual_nh,
                          applied_power=power,
                          contact_points={w: c.point + ground for w, c in contacts.items()})


def _at_origin(q: np.ndarray) -> np.ndarray:
    """``q`` with the rear contact moved to the ground origin.

    The ground is flat and uniform, so rates, accelerations, forces and energies do not depend on
    ``x`` and ``y``; computing them there keeps the world-frame Jacobians (taken at the origin)
    free of the cancellation ``v_O + omega x P`` suffers far from it."""
    q = np.array(q, dtype=float)
    q[_I_X] = q[_I_Y] = 0.0
    return q


def _solve_dependent(A_i: np.ndarray, A: np.ndarray, q: np.ndarray):
    """LU factors of the dependent-rate block ``A_d`` of the constraint rows ``A`` and ``X = A_d^-1 A_i``
    (``A_i`` their independent columns; dependent rates are ``-X u``).  Raises ConfigurationError when
    ``A_d`` is singular: the ratio of the smallest to the largest pivot of its LU factorization is
    below :data:`SINGULAR_RCOND`."""
    lu, piv, X, info = dgesv(A.take(_I_DEP, axis=1), A_i)
    pivots = [abs(p) for p in lu.diagonal().tolist()]
    if info != 0 or not min(pivots) > SINGULAR_RCOND * max(pivots):
        raise singular_constraints(q, min(pivots) / max(pivots) if max(pivots) > 0 else 0.0)
    return lu, piv, X


def singular_constraints(q: np.ndarray, ratio: float) -> ConfigurationError:
    """The error for constraint rows at ``q`` whose dependent block has the pivot ratio ``ratio`` (both paths)."""
    return ConfigurationError(
        f"the rolling constraints are singular at {describe_configuration(q)} (pivot ratio {ratio:.2g}): the front "
        f"wheel's rolling direction no longer determines the motion (handlebar turned about 90 degrees "
        f"or more from straight ahead?)")
