"""Frames, signs, units and coordinate names: the one place that states them.

Everything else in the package refers to coordinates by the names defined here.

Conventions (those of Meijaard, Papadopoulos, Ruina & Schwab 2007)
-----------------------------------------------------------------
* Inertial axes: origin at the rear-wheel contact point in the upright reference configuration,
  ``x`` forward, ``y`` to the right, ``z`` down.  Gravity acts along ``+z``.
* SI units throughout: metres, kilograms, seconds, radians, newtons, newton metres.
* ``x``, ``y``: position of the rear contact point on the ground (m).
* ``yaw``: heading of the rear frame, right-handed about the downward ``z`` axis (positive = turning right).
* ``lean``: roll of the rear frame about the (horizontal) heading axis, positive to the right.
* ``pitch``: rotation of the rear frame about its lateral axis, zero in the upright reference
  configuration; it is not free: the front contact condition fixes it (holonomic constraint).
* ``rear_wheel``: rotation of the rear wheel relative to the rear frame about the rear axle
  (right-handed about ``y``).  Forward rolling gives a negative rate; the forward speed in the
  upright reference is ``v = -rR * d(rear_wheel)/dt``.
* ``steer``: rotation of the front frame relative to the rear frame, right-handed about the
  downward steer axis (positive = steer to the right).  The steer axis is tilted back from the
  vertical by ``lam``.
* ``front_wheel``: rotation of the front wheel relative to the front frame about the front axle.
* Rotation sequence of the rear frame: yaw (about ``z``), then lean (about the yawed ``x``), then
  pitch (about the leaned ``y``).  Trail ``c`` is positive when the front contact is behind the
  point where the steer axis meets the ground.
* Contact forces are those of the ground on each wheel, in ground axes (``x``, ``y``, ``z``; z down),
  so a wheel pressing on the ground has a negative ``z`` component; *normal force* means ``-F_z``.
* Extra coordinates: a model may add bodies on revolute joints (:mod:`bicycle_mb.model.bodies`); each
  adds one coordinate after the eight above, named after its body, its angle right-handed about the
  joint's axis and zero in the reference configuration, and its rate is an independent speed.  A
  model's whole coordinate list is its :class:`Layout`; the module constants below are the plain
  Whipple bicycle's.
* Linearized equations about upright straight running at speed ``v``:
  ``M q'' + v C1 q' + (g K0 + v**2 K2) q = f`` with ``q = [lean, steer]`` and
  ``f = [lean torque, steer torque]``.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "Coordinate",
    "Layout",
    "WHIPPLE_LAYOUT",
    "COORDINATES",
    "COORDINATE_NAMES",
    "INDEX",
    "N_COORDINATES",
    "RATE_NAMES",
    "INDEPENDENT_SPEEDS",
    "DEPENDENT_COORDINATES",
    "LINEAR_COORDINATES",
    "LOAD_NAMES",
    "describe_configuration",
]


@dataclass(frozen=True)
class Coordinate:
    """A generalized coordinate: its name, unit and description."""

    name: str
    unit: str
    description: str

    @property
    def rate_name(self) -> str:
        """Name of the coordinate's time derivative, ``<name>_rate``."""
        return f"{self.name}_rate"

    @property
    def rate_unit(self) -> str:
        """Unit of the coordinate's time derivative."""
        return f"{self.unit}/s"


#: The eight generalized coordinates, in the order of the Pinocchio configuration vector.
COORDINATES: tuple[Coordinate, ...] = (
    Coordinate("x", "m", "rear contact point, forward ground coordinate"),
    Coordinate("y", "m", "rear contact point, rightward ground coordinate"),
    Coordinate("yaw", "rad", "heading of the rear frame, right-handed about the downward z axis"),
    Coordinate("lean", "rad", "roll of the rear frame about its heading axis, positive to the right"),
    Coordinate("pitch", "rad", "rear frame pitch about its lateral axis, zero in the upright reference"),
    Coordinate("rear_wheel", "rad", "rear wheel rotation relative to the rear frame (forward rolling negative)"),
    Coordinate("steer", "rad", "front frame relative to rear frame about the downward steer axis, positive right"),
    Coordinate("front_wheel", "rad", "front wheel rotation relative to the front frame (forward rolling negative)"),
)

COORDINATE_NAMES: tuple[str, ...] = tuple(c.name for c in COORDINATES)
RATE_NAMES: tuple[str, ...] = tuple(c.rate_name for c in COORDINATES)
N_COORDINATES = len(COORDINATES)

#: Position of each coordinate in the configuration vector (only modules that define array
#: layouts use this; everything else goes through names).
INDEX: dict[str, int] = {name: i for i, name in enumerate(COORDINATE_NAMES)}

#: Coordinates whose rates are the independent speeds of the rolling bicycle (three degrees
#: of freedom in velocity); all other rates follow from the no-slip constraints.
INDEPENDENT_SPEEDS: tuple[str, ...] = ("lean", "steer", "rear_wheel")
#: The other five, whose rates the constraints determine (in configuration-vector order).
DEPENDENT_COORDINATES: tuple[str, ...] = tuple(n for n in COORDINATE_NAMES if n not in INDEPENDENT_SPEEDS)

#: The two coordinates of the linearized lateral equations, in the paper's order.
LINEAR_COORDINATES: tuple[str, ...] = ("lean", "steer")

#: Applied loads, with the coordinate each acts on as a generalized force.
#: lean torque: external torque on the rear frame about its heading axis;
#: steer torque: action-reaction pair between rear and front frame about the steer axis;
#: drive torque: action-reaction pair between rear frame and rear wheel about the rear axle.
LOAD_NAMES: dict[str, str] = {
    "lean_torque": "lean",
    "steer_torque": "steer",
    "drive_torque": "rear_wheel",
}


@dataclass(frozen=True)
class Layout:
    """The coordinates of one model: the Whipple bicycle's eight (:data:`COORDINATE_NAMES`), then one per
    extra body on a revolute joint (``extra``), in the multibody tree's depth-first order: those the front
    frame carries, then those the rear frame carries, each followed by the joints it carries
    (:func:`bicycle_mb.model.bodies.revolute_names`).

    Every array of coordinates or rates of that model has this order; modules that define array
    layouts read positions from :attr:`index`, everything else goes through names."""

    extra: tuple[str, ...] = ()

    @property
    def names(self) -> tuple[str, ...]:
        return COORDINATE_NAMES + self.extra

    @property
    def rate_names(self) -> tuple[str, ...]:
        return tuple(f"{n}_rate" for n in self.names)

    @property
    def n(self) -> int:
        return N_COORDINATES + len(self.extra)

    @property
    def index(self) -> dict[str, int]:
        return {name: i for i, name in enumerate(self.names)}

    @property
    def independent_speeds(self) -> tuple[str, ...]:
        """The Whipple's three independent speeds, then the extra coordinates' (no contact constrains them)."""
        return INDEPENDENT_SPEEDS + self.extra

    @property
    def dependent(self) -> tuple[str, ...]:
        return DEPENDENT_COORDINATES

    def integrated_speeds(self, constant_speed: bool) -> tuple[str, ...]:
        """The independent speeds a reduced ODE integrates: all of them, or in constant-speed mode all but
        the rear wheel's (prescribed), which is then held last (so the first ones are the integrated ones)."""
        if not constant_speed:
            return self.independent_speeds
        return tuple(n for n in self.independent_speeds if n != "rear_wheel")

    def held_speeds(self, constant_speed: bool) -> tuple[str, ...]:
        """:meth:`integrated_speeds`, then the held rear-wheel speed in constant-speed mode: the order of
        the independent speeds in the kernels' workspace."""
        speeds = self.integrated_speeds(constant_speed)
        return speeds + (("rear_wheel",) if constant_speed else ())


#: The plain Whipple bicycle's layout.
WHIPPLE_LAYOUT = Layout()


def describe_configuration(q) -> str:
    """The lean, pitch and steer of a configuration ``q`` (any layout: they are among the first eight),
    for messages."""
    return ", ".join(f"{n} = {q[INDEX[n]]:.6g} rad" for n in ("lean", "pitch", "steer"))
