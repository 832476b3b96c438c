"""Constrained dynamics of the rolling Whipple bicycle.

The equations are those of the tree (:mod:`bicycle_mb.tree`) with the rolling constraints of
:mod:`bicycle_mb.contact` enforced by Lagrange multipliers::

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

Entry points: :class:`Bicycle` (load a model, make a consistent state by name, evaluate it) and
:class:`ReducedODE` (the first-order system that the simulations integrate and the linearizer
differentiates).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dgesv

from . import kernels
from .contact import (
    PITCH_TOLERANCE,
    constraint_matrix,
    constraint_rows,
    holonomic_residuals,
    point_jacobian,
    solve_pitch,
    velocity_product_terms,
)
from .conventions import COORDINATE_NAMES, INDEPENDENT_SPEEDS, INDEX, N_COORDINATES
from .errors import ConfigurationError
from .parameters import BicycleParameters, benchmark_parameters, load_model
from .tree import BODY_JOINTS, BicycleTree, build_tree

__all__ = ["MODES", "CONSTANT_ENERGY", "CONSTANT_SPEED", "Loads", "State", "Evaluation", "Bicycle", "ReducedODE"]

CONSTANT_ENERGY = "constant-energy"
CONSTANT_SPEED = "constant-speed"
MODES = (CONSTANT_ENERGY, CONSTANT_SPEED)

_DEPENDENT = tuple(n for n in COORDINATE_NAMES if n not in INDEPENDENT_SPEEDS)
_I_DEP = np.array([INDEX[n] for n in _DEPENDENT])
_I_IND = np.array([INDEX[n] for n in INDEPENDENT_SPEEDS])
_I_PITCH = INDEX["pitch"]
_I_X, _I_Y, _I_YAW, _I_LEAN = INDEX["x"], INDEX["y"], INDEX["yaw"], INDEX["lean"]
_I_REAR_WHEEL = INDEX["rear_wheel"]
_NO_FORCE = np.zeros(3)
_NO_FORCE.flags.writeable = False

#: Reciprocal condition number of the dependent-rate block below which the constraint equations
#: count as singular (the front wheel's rolling direction is then unrelated to the rear frame's
#: motion, e.g. the handlebar turned through 90 degrees on a leaned bicycle).
SINGULAR_RCOND = 1e-10


def check_mode(mode: str) -> str:
    if mode not in MODES:
        raise ValueError(f"unknown mode {mode!r}; the modes are {', '.join(MODES)}")
    return mode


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
    """

    lean_torque: float = 0.0
    steer_torque: float = 0.0
    drive_torque: float = 0.0
    drag_area: float = 0.0
    air_density: float = 1.225


NO_LOADS = Loads()


@dataclass(frozen=True)
class State:
    """Coordinates and their rates, each an array in the order of
    :data:`bicycle_mb.conventions.COORDINATE_NAMES`; read them by name with :meth:`coordinate`,
    :meth:`rate` or the dicts."""

    q: np.ndarray
    qdot: np.ndarray

    def coordinate(self, name: str) -> float:
        return float(self.q[INDEX[name]])

    def rate(self, name: str) -> float:
        return float(self.qdot[INDEX[name]])

    @property
    def coordinates(self) -> dict[str, float]:
        return {n: float(v) for n, v in zip(COORDINATE_NAMES, self.q)}

    @property
    def rates(self) -> dict[str, float]:
        return {n: float(v) for n, v in zip(COORDINATE_NAMES, self.qdot)}


@dataclass(frozen=True)
class Evaluation:
    """Everything the constrained dynamics gives at one state.

    Attributes
    ----------
    state : State
    qddot : ndarray, shape (8,)
        Coordinate accelerations.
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
        return {n: float(v) for n, v in zip(COORDINATE_NAMES, self.qddot)}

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
        self.tree: BicycleTree = build_tree(parameters)
        self.model = self.tree.model
        self.data = self.tree.create_data()
        # Older Pinocchio versions fill only the upper triangle of crba's mass matrix: find out once,
        # at a fixed generic configuration, whether it must be completed.
        M = pin.crba(self.model, self.data, np.linspace(0.1, 0.8, N_COORDINATES))
        #: Whether crba's mass matrix must be completed from its upper triangle.
        self.mass_matrix_upper_only = not np.array_equal(M, M.T)

    @classmethod
    def from_file(cls, path: str | Path | None) -> "Bicycle":
        """The bicycle of a parameter file (.toml or BicycleParameters .txt); ``None`` gives the
        embedded benchmark bicycle (Table 1 of Meijaard et al. 2007)."""
        return cls(load_model(path) if path is not None else benchmark_parameters())

    @property
    def name(self) -> str:
        return self.parameters.name

    # ----------------------------------------------------------------------------------------
    # Consistent states
    def solve_configuration(self, q: np.ndarray) -> np.ndarray:
        """Return a copy of ``q`` with the pitch solved from the front contact condition."""
        q = np.array(q, dtype=float)
        return solve_pitch(self.tree, self.data, q)

    def dependent_rates(self, q: np.ndarray, lean_rate: float, steer_rate: float, rear_wheel_rate: float) -> np.ndarray:
        """All coordinate rates at a configuration ``q`` (pitch already consistent) from the three
        independent speeds, by solving the no-slip conditions ``A(q) dq/dt = 0``."""
        q = _at_origin(q)
        pin.computeJointJacobians(self.model, self.data, q)
        A = constraint_rows(self.tree, self.data)
        qdot = np.zeros(N_COORDINATES)
        qdot[_I_IND] = (lean_rate, steer_rate, rear_wheel_rate)
        X = _solve_dependent(A, q)[2]
        qdot[_I_DEP] = -(X @ qdot[_I_IND])
        return qdot

    def state(self, *, lean: float = 0.0, steer: float = 0.0, yaw: float = 0.0, x: float = 0.0, y: float = 0.0,
              rear_wheel: float = 0.0, front_wheel: float = 0.0, lean_rate: float = 0.0, steer_rate: float = 0.0,
              rear_wheel_rate: float = 0.0, pitch_guess: float = 0.0) -> State:
        """A consistent state from the independent coordinates and speeds, by name (rad, rad/s, m).

        The pitch is solved from the front contact condition (Newton from ``pitch_guess``), and the
        rates of x, y, yaw, pitch and front_wheel from the no-slip conditions.

        Raises
        ------
        ConfigurationError
            When the front wheel cannot touch the ground, the lean is at or past 90 degrees, or the
            constraint equations are singular there.
        """
        values = dict(x=x, y=y, yaw=yaw, lean=lean, pitch=pitch_guess, rear_wheel=rear_wheel, steer=steer,
                      front_wheel=front_wheel, lean_rate=lean_rate, steer_rate=steer_rate,
                      rear_wheel_rate=rear_wheel_rate)
        for k, v in values.items():
            if not math.isfinite(v):
                raise ConfigurationError(f"{k} = {v!r} is not finite")
        q = np.array([values[n] for n in COORDINATE_NAMES], dtype=float)
        q = self.solve_configuration(q)
        return State(q=q, qdot=self.dependent_rates(q, lean_rate, steer_rate, rear_wheel_rate))

    # ----------------------------------------------------------------------------------------
    # Dynamics
    def generalized_loads(self, q, qdot, loads: Loads) -> tuple[np.ndarray, np.ndarray]:
        """Generalized applied forces, shape (8,), and the drag force (ground axes, N), at the state
        whose placements and ``data.J`` (``computeJointJacobians``) are on ``self.data``."""
        tau = np.zeros(N_COORDINATES)
        tau[INDEX["lean"]] = loads.lean_torque
        tau[INDEX["steer"]] = loads.steer_torque
        tau[INDEX["rear_wheel"]] = loads.drive_torque
        drag = _NO_FORCE
        if loads.drag_area:
            Jc = self._rear_frame_com_jacobian()
            u = Jc @ qdot
            drag = -0.5 * loads.air_density * loads.drag_area * math.sqrt(float(u @ u)) * u
            tau += Jc.T @ drag
        return tau, drag

    def _rear_frame_com_jacobian(self) -> np.ndarray:
        """Velocity Jacobian (3, 8) of the rear frame's mass centre (needs ``data.J``)."""
        com = self.data.oMi[self.tree.joint_ids["pitch"]].act(self.tree.rear_frame_com)
        return point_jacobian(self.data.J, com, self.tree.support_mask("pitch"))

    def _solve(self, q, qdot, loads: Loads, mode: str):
        """Accelerations and multipliers from the full constrained (KKT) system.

        Returns (qddot, multipliers, A, drag, contacts); the multipliers are the ground forces of
        :data:`~bicycle_mb.contact.CONSTRAINT_ROWS`, then in constant-speed mode the drive torque;
        ``contacts`` the two :class:`~bicycle_mb.contact.WheelContact`.
        """
        model, data = self.model, self.data
        pin.computeJointJacobiansTimeVariation(model, data, q, qdot)
        A, contacts = constraint_matrix(self.tree, data)
        zeta = velocity_product_terms(self.tree, data, qdot)
        tau, drag = self.generalized_loads(q, qdot, loads)
        pin.crba(model, data, q)
        pin.nonLinearEffects(model, data, q, qdot)
        if mode == CONSTANT_SPEED:
            if loads.drive_torque:
                raise ValueError("a drive torque cannot be applied in constant-speed mode: there it is an output")
            row = np.zeros(N_COORDINATES)
            row[INDEX["rear_wheel"]] = 1.0
            A = np.vstack([A, row])
            zeta = np.append(zeta, 0.0)
        m = A.shape[0]
        K = np.zeros((N_COORDINATES + m, N_COORDINATES + m))
        M = _full_mass_matrix(data.M) if self.mass_matrix_upper_only else data.M
        K[:N_COORDINATES, :N_COORDINATES] = M
        K[:N_COORDINATES, N_COORDINATES:] = -A.T
        K[N_COORDINATES:, :N_COORDINATES] = A
        rhs = np.concatenate([tau - data.nle, -zeta])
        try:
            sol = np.linalg.solve(K, rhs)
        except np.linalg.LinAlgError:
            raise ConfigurationError(f"the constrained equations of motion are singular at {_describe(q)}") from None
        return sol[:N_COORDINATES], sol[N_COORDINATES:], A, drag, contacts

    def evaluate(self, state: State, loads: Loads = NO_LOADS, mode: str = CONSTANT_ENERGY) -> Evaluation:
        """Accelerations, contact forces, energies and residuals at a consistent state."""
        check_mode(mode)
        q, qdot = _at_origin(state.q), state.qdot
        ground = np.array([state.q[_I_X], state.q[_I_Y], 0.0])
        qddot, lam, A, drag, contacts = self._solve(q, qdot, loads, mode)
        data = self.data
        kinetic = float(pin.computeKineticEnergy(self.model, data, q, qdot))
        potential = float(pin.computePotentialEnergy(self.model, data, q))
        residual_h = max(abs(v) for v in holonomic_residuals(self.tree, data).values())
        residual_nh = float(np.max(np.abs(A[:5] @ qdot)))
        front = lam[2:5].copy()
        # The rear normal force is not a multiplier (the tree holds the rear wheel on the ground):
        # it follows from the vertical momentum balance of the whole bicycle.
        pin.centerOfMass(self.model, data, q, qdot, qddot)
        com_acc_z = float(data.acom[0][2])
        rear_z = self.parameters.total_mass * (com_acc_z - self.parameters.g) - front[2] - drag[2]
        rear = np.array([lam[0], lam[1], rear_z])
        drive = float(lam[5]) if mode == CONSTANT_SPEED else loads.drive_torque
        u_drag = 0.0
        power = (loads.lean_torque * state.rate("lean") + loads.steer_torque * state.rate("steer")
                 + drive * state.rate("rear_wheel"))
        if loads.drag_area:
            pin.computeJointJacobians(self.model, data, q)
            u_drag = float(drag @ (self._rear_frame_com_jacobian() @ qdot))
        return Evaluation(state=state, mode=mode, qddot=qddot, contact_forces={"rear": rear, "front": front},
                          drive_torque=drive, kinetic_energy=kinetic, potential_energy=potential,
                          holonomic_residual=residual_h, nonholonomic_residual=residual_nh,
                          applied_power=power + u_drag,
                          contact_points={w: c.point + ground for w, c in contacts.items()})


def _at_origin(q: np.ndarray) -> np.ndarray:
    """``q`` with the rear contact moved to the ground origin.

    The ground is flat and uniform, so rates, accelerations, forces and energies do not depend on
    ``x`` and ``y``; computing them there keeps the world-frame Jacobians (taken at the origin)
    free of the cancellation ``v_O + omega x P`` suffers far from it."""
    q = np.array(q, dtype=float)
    q[_I_X] = q[_I_Y] = 0.0
    return q


def _describe(q: np.ndarray) -> str:
    return ", ".join(f"{n} = {q[INDEX[n]]:.6g} rad" for n in ("lean", "pitch", "steer"))


def _solve_dependent(A: np.ndarray, q: np.ndarray):
    """LU factors of the dependent-rate block ``A_d`` and ``X = A_d^-1 A_i`` (dependent rates are
    ``-X u``).  Raises ConfigurationError when ``A_d`` is singular: the ratio of the smallest to
    the largest pivot of its LU factorization is below :data:`SINGULAR_RCOND`."""
    lu, piv, X, info = dgesv(A.take(_I_DEP, axis=1), A.take(_I_IND, axis=1))
    pivots = [abs(p) for p in lu.diagonal().tolist()]
    if info != 0 or not min(pivots) > SINGULAR_RCOND * max(pivots):
        rcond = min(pivots) / max(pivots) if max(pivots) > 0 else 0.0
        raise ConfigurationError(
            f"the rolling constraints are singular at {_describe(q)} (pivot ratio {rcond:.2g}): the front "
            f"wheel's rolling direction no longer determines the motion (handlebar turned about 90 degrees "
            f"or more from straight ahead?)")
    return lu, piv, X


def _chain_joints(tree: BicycleTree, joint: str) -> list[int]:
    """Pinocchio indices of the joints supporting ``joint``'s body, from the root down."""
    return [j for j in tree.model.supports[tree.joint_ids[joint]] if j > 0]


def _chain(tree: BicycleTree, joint: str) -> np.ndarray:
    """Coordinate indices of the joints supporting ``joint``'s body, from the root down."""
    return np.array([tree.model.joints[j].idx_v for j in _chain_joints(tree, joint)], dtype=np.int64)


def _chain_placements(tree: BicycleTree, joint: str) -> np.ndarray:
    """Each supporting joint's placement in its parent (4x4), from the root down."""
    return np.array([tree.model.jointPlacements[j].homogeneous for j in _chain_joints(tree, joint)])


def _chain_kinds(tree: BicycleTree, joint: str) -> np.ndarray:
    """Each supporting joint's kind (:data:`bicycle_mb.kernels.JOINT_KINDS`), from the root down."""
    try:
        return np.array([kernels.JOINT_KINDS[tree.model.joints[j].shortname()] for j in _chain_joints(tree, joint)],
                        dtype=np.int64)
    except KeyError as exc:
        raise ValueError(f"the kernels handle one-degree-of-freedom prismatic and revolute joints, not {exc}") from None


def _bodies(tree: BicycleTree) -> list[tuple]:
    """Per body (joint with mass): its chain, joint placements and kinds, mass and mass centre in
    the joint's frame, for :func:`bicycle_mb.kernels.mass_centre_z`."""
    model = tree.model
    out = []
    for name in BODY_JOINTS.values():
        j = tree.joint_ids[name]
        inertia = model.inertias[j]
        out.append((_chain(tree, name), _chain_placements(tree, name), _chain_kinds(tree, name), float(inertia.mass),
                    np.array(inertia.lever)))
    return out


_FRONT_HEIGHT = kernels.GEO_BLOCK + kernels.GEO_HEIGHT

_PITCH_FAILURES = {
    kernels.PITCH_NO_CONVERGENCE: "the Newton iteration on the pitch did not converge",
    kernels.PITCH_UNPHYSICAL: "the iteration found the unphysical root (frame turned over backwards)",
    kernels.PITCH_FLAT: "a wheel lies flat on the ground (axle vertical)",
}


@dataclass
class ReducedODE:
    """The first-order system in independent variables that is integrated and linearized.

    State vector ``y``: the seven coordinates other than the pitch (:attr:`coordinates`), then the
    independent speeds (:attr:`speeds`): lean, steer and rear-wheel rates in constant-energy mode,
    lean and steer rates in constant-speed mode (the rear-wheel rate is then the fixed
    :attr:`rear_wheel_rate`).  At each evaluation the pitch is solved from the front contact condition
    (Newton, warm-started from the last value) and the dependent rates from the no-slip conditions, so
    every evaluated state satisfies all constraints to round-off: no drift, no stabilization needed.

    The arithmetic between Pinocchio's calls runs in the compiled kernels of
    :mod:`bicycle_mb.kernels` on buffers owned by this object (one instance per thread); the same
    equations as :meth:`Bicycle.evaluate`, which the tests check it against.
    """

    bicycle: Bicycle
    mode: str
    loads: object = NO_LOADS  # a Loads, or a callable t -> Loads
    rear_wheel_rate: float = 0.0
    n_evaluations: int = field(default=0, init=False)

    def __post_init__(self):
        check_mode(self.mode)
        self.coordinates = tuple(n for n in COORDINATE_NAMES if n != "pitch")
        self.speeds = tuple(INDEPENDENT_SPEEDS if self.mode == CONSTANT_ENERGY else INDEPENDENT_SPEEDS[:2])
        self.names = self.coordinates + tuple(f"{n}_rate" for n in self.speeds)
        self.index = {n: i for i, n in enumerate(self.names)}
        self._iq = np.array([INDEX[n] for n in self.coordinates])
        self._nq = len(self.coordinates)
        self._nu = len(self.speeds)
        tree, p = self.bicycle.tree, self.bicycle.parameters
        self._front_joint = tree.wheel_joint("front")
        self._rear_joint = tree.wheel_joint("rear")
        self._iy_x, self._iy_y = self.index["x"], self.index["y"]
        # Pinocchio's results, read through views of the Data arrays (they track every call: eigenpy
        # maps the Eigen members without copying; a test checks it).
        data = self.bicycle.data
        self._J, self._M, self._h = data.J, data.M, data.nle
        # The kernels' workspace (bicycle_mb.kernels.make_workspace) and views of its buffers.
        ws = kernels.make_workspace(
            iq=self._iq, dep=_I_DEP, ind=_I_IND, rear_chain=_chain(tree, "rear_wheel"),
            front_chain=_chain(tree, "front_wheel"), front_placements=_chain_placements(tree, "front_wheel"),
            front_kinds=_chain_kinds(tree, "front_wheel"), bodies=_bodies(tree),
            rear_mask=tree.support_mask("rear_wheel"), front_mask=tree.support_mask("front_wheel"),
            i_x=_I_X, i_y=_I_Y, i_yaw=_I_YAW, i_lean=_I_LEAN,
            i_pitch=_I_PITCH, i_rear_wheel=_I_REAR_WHEEL, nu=self._nu, rR=p.rR, rF=p.rF, mass=p.total_mass, g=p.g)
        self._ws = ws
        self._q, self._qdot, self._qddot = ws["q"][0], ws["qdot"][0], ws["qddot"][0]
        self._geo, self._A = ws["geo"][0], ws["A"][0]
        self._pitch_cell = ws["pitch"]  # (1,) view: the pitch warm start
        ws["u"][0][INDEPENDENT_SPEEDS.index("rear_wheel")] = self.rear_wheel_rate  # held in constant-speed mode
        n = N_COORDINATES
        self._no_tau = np.zeros(n)
        self._ydot = np.zeros(self._nq + self._nu)
        self._y_shape = (self._nq + self._nu,)
        self._tau = self._no_tau
        self._drag = _NO_FORCE
        self._loads = NO_LOADS
        #: Time of the last complete evaluation whose results the buffers hold (nan: none).
        self.last_t = math.nan
        #: Time of the last evaluation that raised ConfigurationError (nan: none).
        self.failed_t = math.nan

    def loads_at(self, t: float) -> Loads:
        return self.loads(t) if callable(self.loads) else self.loads

    def y_from_state(self, state: State) -> np.ndarray:
        return np.concatenate([state.q[self._iq], state.qdot[_I_IND[: self._nu]]])

    @property
    def pitch_guess(self) -> float:
        """Start of the next pitch Newton iteration (rad): the last solved pitch.  Set it to restart
        from a known state, e.g. after a rejected trial step that strayed from the motion's branch."""
        return float(self._pitch_cell[0])

    @pitch_guess.setter
    def pitch_guess(self, value: float) -> None:
        self._pitch_cell[0] = value

    # the pipeline (see bicycle_mb.kernels) ------------------------------------------------------
    def _configure(self, y: np.ndarray) -> None:
        """The configuration of ``y`` with the rear contact at the origin (as in :func:`_at_origin`:
        the motion does not depend on x and y), its pitch solved, placements and ``J`` on ``data``
        and the contact geometry in ``_geo``; the independent speeds of ``y`` in the workspace.
        Raises ConfigurationError where the front wheel cannot touch the ground."""
        bike, ws = self.bicycle, self._ws
        model, data, q = bike.model, bike.data, self._q
        status = kernels.stage_configure(ws, self._checked(y))
        if status != kernels.PITCH_OK:
            if status == kernels.PITCH_LEAN:
                raise ConfigurationError(f"lean = {float(q[_I_LEAN])!r} rad is at or past 90 degrees: the bicycle "
                                         f"lies on the ground")
            raise ConfigurationError(f"the front wheel cannot touch the ground at {_describe(q)}: "
                                     f"{_PITCH_FAILURES[status]}")
        height = self._geo[_FRONT_HEIGHT]
        if not abs(height) <= PITCH_TOLERANCE:
            raise ConfigurationError(f"the front contact residual {height:.3g} m at {_describe(q)} is above "
                                     f"{PITCH_TOLERANCE:g} m after the pitch iteration")
        pin.computeJointJacobians(model, data, q)

    def _checked(self, y: np.ndarray) -> np.ndarray:
        """``y`` as a contiguous float array of this system's length (the kernels index it without
        bounds checks; a contiguous layout also keeps them to one compiled version)."""
        y = np.ascontiguousarray(y, dtype=float)
        if y.shape != self._y_shape:
            raise ValueError(f"the state vector has shape {y.shape}, not {self._y_shape}: {', '.join(self.names)}")
        return y

    def _singular(self, ratio: float) -> ConfigurationError:
        """The error for constraint rows whose dependent block has pivot ratio ``ratio``."""
        return ConfigurationError(
            f"the rolling constraints are singular at {_describe(self._q)} (pivot ratio {ratio:.2g}): the "
            f"front wheel's rolling direction no longer determines the motion (handlebar turned about 90 "
            f"degrees or more from straight ahead?)")

    def _reduced(self, t: float, y: np.ndarray, ydot: np.ndarray | None = None) -> None:
        """The reduced (null-space) form of the constrained equations at ``(t, y)``, into the buffers.

        With ``A_d q'_d + A_i u = 0`` solved as ``q' = T u`` and the particular acceleration ``s``
        (``A s = -zeta``, ``s_i = 0``): ``T^T M T u' = T^T (tau - h - M s)``.  Same equations as
        :meth:`Bicycle.evaluate`'s KKT system (a test checks they agree), without the multipliers.
        The state derivative goes to ``ydot`` (a scratch buffer if not given).
        """
        if ydot is None:
            ydot = self._ydot
        self.last_t = math.nan
        self._configure(y)
        ratio, _ = kernels.stage_rates(self._ws, self._J)  # dependent rates
        if not ratio > SINGULAR_RCOND:
            raise self._singular(ratio)
        bike = self.bicycle
        model, data, q, qdot = bike.model, bike.data, self._q, self._qdot
        loads = self.loads
        if callable(loads):
            loads = loads(t)
        pin.crba(model, data, q)
        pin.nonLinearEffects(model, data, q, qdot)
        if loads is NO_LOADS or not (loads.lean_torque or loads.steer_torque or loads.drive_torque
                                     or loads.drag_area):
            tau, drag = self._no_tau, _NO_FORCE
        else:
            if self.mode == CONSTANT_SPEED and loads.drive_torque:
                raise ValueError("a drive torque cannot be applied in constant-speed mode: there it is an output")
            tau, drag = bike.generalized_loads(q, qdot, loads)
        if not kernels.stage_accelerations(self._ws, self._J, self._M, self._h, tau, ydot):
            raise ConfigurationError(f"the reduced mass matrix is singular at {_describe(q)}")
        self._tau, self._drag, self._loads = tau, drag, loads
        self.last_t = t

    def __call__(self, t: float, y: np.ndarray) -> np.ndarray:
        """Time derivative of ``y`` (see :meth:`_reduced`)."""
        self.n_evaluations += 1
        ydot = np.empty(self._nq + self._nu)
        try:
            self._reduced(t, y, ydot)
        except ConfigurationError:
            self.failed_t = t
            raise
        return ydot

    def constraint_check(self, y: np.ndarray) -> tuple[float, float, float]:
        """Pitch, sign of ``det A_d`` and reciprocal condition number (2-norm) of ``A_d`` at ``y``'s
        configuration, ``A_d`` the dependent-rate block of the constraint rows (what a simulation
        checks at each accepted step for singular configurations).  The pitch iteration starts from
        :attr:`pitch_guess` and leaves it at the solution."""
        self.last_t = math.nan  # the buffers will no longer hold a complete evaluation
        self._configure(y)
        sign, rcond = kernels.stage_singularity(self._ws, self._J)
        return self.pitch_guess, sign, rcond

    def last_constraint_check(self, t: float, y: np.ndarray, tol: float = 1e-8) -> tuple[float, float, float] | None:
        """:meth:`constraint_check` from the last evaluation's constraint rows, if it was at time
        ``t`` and its configuration within ``tol`` (rad, m) of ``y``'s; else None.

        The integrators evaluate the right-hand side at the end of every accepted step (the explicit
        Runge-Kutta methods exactly there, as the step's last stage, which the next step reuses;
        LSODA, BDF and Radau at the last corrector iterate, within the local error tolerance of it),
        so a simulation checks for singular configurations there without another evaluation.  A
        ``tol`` of 1e-8 moves the reciprocal condition number by about that much, far below the 1e-5
        the check acts on.
        """
        if t != self.last_t:
            return None
        sign, rcond = kernels.stage_singularity_near(self._ws, self._checked(y), tol)
        return None if sign != sign else (self.pitch_guess, sign, rcond)

    def outputs(self, t: float, y: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """The output row at an ODE state, the fast path of :meth:`evaluate` that the simulations
        sample through (see :func:`bicycle_mb.kernels.sample_outputs`): the coordinates and their
        rates (coordinate order, SI), :data:`bicycle_mb.kernels.OUTPUT_QUANTITIES`, then the five
        multipliers (ground forces of :data:`~bicycle_mb.contact.CONSTRAINT_ROWS`, N); written to
        ``out`` (contiguous, :data:`~bicycle_mb.kernels.N_OUTPUTS` long) if given.  The accelerations
        are then in :attr:`qddot`.

        The multipliers follow from the dependent rows of ``M q'' + h - tau = A^T lambda``:
        ``lambda = A_d^-T (M q'' + h - tau)_d``; in constant-speed mode the drive torque is what is
        left over in the rear-wheel row.
        """
        if out is None:
            out = np.empty(kernels.N_OUTPUTS)
        elif not (out.dtype == np.float64 and out.ndim == 1 and out.shape[0] >= kernels.N_OUTPUTS
                  and out.flags.c_contiguous and out.flags.writeable):
            raise ValueError(f"out must be a writeable contiguous float64 vector of at least "
                             f"{kernels.N_OUTPUTS} entries")
        self._reduced(t, y)
        oMi = self.bicycle.data.oMi  # computeJointJacobians' placements at this configuration
        kernels.stage_outputs(self._ws, self._J, self._M, self._h, self._tau, oMi[self._rear_joint].homogeneous,
                              oMi[self._front_joint].homogeneous, self._drag[2], self.mode == CONSTANT_SPEED,
                              self._loads.drive_torque, out)
        return out

    @property
    def q(self) -> np.ndarray:
        """Configuration of the last evaluation (rear contact at the origin), a view of a buffer."""
        return self._q

    @property
    def qdot(self) -> np.ndarray:
        """Rates of the last evaluation, a view of a buffer."""
        return self._qdot

    @property
    def qddot(self) -> np.ndarray:
        """Accelerations of the last evaluation, a view of a buffer."""
        return self._qddot

    def evaluate(self, t: float, y: np.ndarray) -> Evaluation:
        """The full :class:`Evaluation` at an ODE state, from the same reduced equations the
        integration uses (:meth:`outputs`; several times cheaper than :meth:`Bicycle.evaluate`).

        The rear normal force comes from the vertical momentum balance, as in
        :meth:`Bicycle.evaluate`; the holonomic residual is measured on Pinocchio's placements,
        independently of the kernels' contact geometry.
        """
        out = self.outputs(t, y)
        n = N_COORDINATES
        v = dict(zip(kernels.OUTPUT_QUANTITIES, out[kernels.QUANTITIES_AT:kernels.MULTIPLIERS_AT].tolist()))
        lam = out[kernels.MULTIPLIERS_AT:]
        ground = np.array([y[self._iy_x], y[self._iy_y], 0.0])
        geo, k = self._geo, kernels.GEO_BLOCK
        return Evaluation(state=State(q=out[:n].copy(), qdot=out[n:2 * n].copy()), mode=self.mode,
                          qddot=self._qddot.copy(),
                          contact_forces={"rear": np.array([lam[0], lam[1], -v["rear_normal_force"]]),
                                          "front": lam[2:5].copy()},
                          drive_torque=v["drive_torque"], kinetic_energy=v["kinetic_energy"],
                          potential_energy=v["potential_energy"], holonomic_residual=v["holonomic_residual"],
                          nonholonomic_residual=v["nonholonomic_residual"], applied_power=v["applied_power"],
                          contact_points={"rear": geo[9:12] + ground, "front": geo[k + 9:k + 12] + ground})
