"""Scenario files: one simulation run described in TOML, parsed and validated before anything runs.

Format (SI units, angles in rad; every key but ``model``, ``mode``, ``duration`` and ``speed`` optional;
an unknown key is an error)::

    model = "../models/meijaard2007_benchmark.toml"   # bicycle parameter file, relative to this file
    description = "..."                               # free text
    mode = "constant-energy"                          # or "constant-speed"
    duration = 5.0                                    # s
    speed = 4.6                                       # initial forward speed, m/s (see below)
    fall_lean = 1.3962634015954636                    # |lean| (rad) that counts as a fall; default 80 deg

    [initial]                                         # rad and rad/s; missing means 0
    lean = 0.0
    steer = 0.0
    yaw = 0.0
    lean_rate = 0.5
    steer_rate = 0.0
    # upper_body = 0.1                                # an assembled model's extra coordinate (its body's
    # upper_body_rate = 0.0                           # name) and its rate; missing means 0

    [initial.steady_turn]                             # optional: start on a steady turn (see below)
    lean = 0.3                                        # rad
    hands_free = false                                # true: the speed is the turn's

    [loads]
    lean_torque = 0.0                                 # constant, N m, on the rear frame about its heading
    steer_torque = 0.0                                # constant, N m, between rear and front frame
    drag_area = 0.0                                   # aerodynamic Cd A, m^2 (0: no drag); the force
    air_density = 1.225                               # -1/2 rho CdA |u| u acts at the rear frame's mass
                                                      # centre, u its velocity; kg/m^3
    [loads.steer_torque_pulse]                        # optional: added on start <= t < start + duration
    magnitude = 1.0                                   # N m
    start = 0.5                                       # s
    duration = 0.1                                    # s

    [integrator]
    method = "LSODA"                                  # RK23, RK45, DOP853, Radau, BDF or LSODA
    rtol = 1e-10
    atol = 1e-12
    max_step = inf                                    # s

    [output]
    sample_interval = 0.01                            # s
    plots = true

``speed`` sets the initial rear-wheel rotation rate relative to the rear frame to ``-speed / rR``, in
both modes (SPACAR's ``ed 4 1``); in constant-speed mode that rate is then held for the whole run.

``[initial.steady_turn]`` starts the run on a steady turn (:mod:`bicycle_mb.motion.turn_start`): the
initial lean, steer and speed are the turn's, and its steer torque acts for the whole run unless
``[loads]`` gives ``steer_torque``.  ``[initial]`` may then not give ``lean`` or ``steer``; its ``yaw``,
``lean_rate`` and ``steer_rate`` are added to the turn's (zero) values.  With ``hands_free = true``
``speed`` is optional: given, it picks the hands-free turn nearest to it (and the run starts at the
turn's own speed); without it there must be exactly one hands-free turn at that lean.  On an assembled
model the joints start at their steady angles; a joint whose angle ``[initial]`` gives (``upper_body =
0.1``) is held there by its own torque instead (:func:`bicycle_mb.motion.steady_turn.steady_turns`'
``hold``), which then acts for the whole run, as the steer torque does.  A constant torque at a joint
(``[loads.joint_torques]``) is refused beside a turn start: the turn is solved with the joints' torques
zero or holding.

Every error is a :class:`~bicycle_mb.errors.ScenarioError` whose message names the scenario file, the
key and the value.  Every value has a valid range, derived from what the integrator and floating point
can resolve (:mod:`bicycle_mb.motion.limits`, whose docstring gives each range and why); a value out of
range is refused with the range.  Implausible but computable values (a 50 m/s coast, a parachute's
drag area) are kept in :attr:`Scenario.warnings`, which the command line prints on stderr.

``bicycle-mb simulate --set KEY=VALUE`` changes a key for one run (:mod:`bicycle_mb.motion.overrides`):
:func:`load_scenario` applies it to the parsed file and validates the result here, as for a file.

The file must be a regular file of at most :data:`MAX_SCENARIO_BYTES`, in UTF-8 (a byte-order mark is
allowed); anything else (a FIFO, a device, a latin-1 comment) is refused naming the file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from ..errors import ParameterError, ScenarioError
from ..model.control import PDController, PDLaws
from ..textfile import parse_toml, read_text
from ..model.parameters import BicycleParameters, load_model
from ..model.shipped import model_in_file
from .overrides import Override, apply_overrides, attribute_error, parse_override
from .scenario_loads import joint_load_keys, parse_control, parse_forces, parse_joint_loads, parse_series
from .limits import SettingError, check_run

__all__ = ["Scenario", "load_scenario", "scenario_from_dict", "KEYS", "MODES", "METHODS", "DEFAULTS",
           "MAX_SCENARIO_BYTES"]

#: Largest scenario file read (bytes): the longest sensible scenario is a few kB.
MAX_SCENARIO_BYTES = 1 << 20

#: The modes and integration methods, spelled out so that parsing a scenario does not import the
#: dynamics (Pinocchio); tests check they agree with :mod:`bicycle_mb.model.dynamics` and
#: :mod:`bicycle_mb.motion.simulate`.
MODES = ("constant-energy", "constant-speed")
METHODS = ("RK23", "RK45", "DOP853", "Radau", "BDF", "LSODA")

#: Defaults of the optional settings (see :data:`bicycle_mb.motion.simulate.DEFAULTS`).
DEFAULTS: dict[str, Any] = {
    "description": "",
    "fall_lean": math.radians(80.0),
    "method": "LSODA",
    "rtol": 1e-10,
    "atol": 1e-12,
    "max_step": math.inf,
    "sample_interval": 0.01,
    "plots": True,
    "lean_torque": 0.0,
    "steer_torque": 0.0,
    "drag_area": 0.0,
    "air_density": 1.225,
}

#: Allowed keys, by table ("" for the top level).
KEYS: dict[str, tuple[str, ...]] = {
    "": ("model", "description", "mode", "duration", "speed", "fall_lean", "initial", "loads", "integrator",
         "output", "control"),
    "initial": ("lean", "steer", "yaw", "lean_rate", "steer_rate", "steady_turn"),
    "initial.steady_turn": ("lean", "hands_free"),
    "loads": ("lean_torque", "steer_torque", "drag_area", "air_density", "steer_torque_pulse", "force",
              "steer_torque_series", "lean_torque_series"),
    "loads.steer_torque_pulse": ("magnitude", "start", "duration"),
    "integrator": ("method", "rtol", "atol", "max_step"),
    "output": ("sample_interval", "plots"),
}
_REQUIRED = ("model", "mode", "duration", "speed")



def _law_dict(law: PDController) -> dict:
    out = {k: getattr(law, k) for k in ("lean", "lean_rate", "steer", "steer_rate", "reference_lean", "saturation")}
    if not law.is_steer_law:
        out["actuator"] = law.actuator
        out["extra_gains"] = {n: {"angle": a, "rate": r} for n, a, r in law.extra}
    return out


def control_dict(control: PDController | PDLaws) -> dict:
    """The ``control`` entry of a summary: the law's gains (its actuator and extra gains where it is not
    the Whipple steer law); for :class:`~bicycle_mb.model.control.PDLaws` the first law's, with the
    others under ``joint_laws`` by the joint they drive."""
    if isinstance(control, PDLaws):
        first, *rest = control.laws
        return {"kind": "pd", **_law_dict(first), "joint_laws": {law.actuator: _law_dict(law) for law in rest}}
    return {"kind": "pd", **_law_dict(control)}

@dataclass(frozen=True)
class Scenario:
    """A validated scenario.  ``path`` is the scenario file, ``model`` the resolved parameter file.

    ``pulse`` is ``None`` or ``(magnitude N m, start s, duration s)``.  ``overrides`` holds the
    ``--set`` arguments applied to the file (:mod:`bicycle_mb.motion.overrides`), ``{dotted key:
    value}`` in the order given.
    """

    path: Path
    model: Path
    parameters: BicycleParameters
    description: str
    mode: str
    duration: float
    speed: float
    fall_lean: float
    initial: dict[str, float]
    lean_torque: float
    steer_torque: float
    drag_area: float
    air_density: float
    pulse: tuple[float, float, float] | None
    method: str
    rtol: float
    atol: float
    max_step: float
    sample_interval: float
    plots: bool
    forces: tuple = ()
    series: tuple = ()
    #: An assembled model's joint torques: constants ``((joint, N m), ...)`` and rectangular pulses
    #: ``((joint, magnitude N m, start s, duration s), ...)`` (their series are in ``series``).
    joint_torques: tuple = ()
    joint_pulses: tuple = ()
    control: PDController | PDLaws | None = None
    warnings: tuple[str, ...] = ()
    _bicycle: Any = field(default=None, init=False, repr=False, compare=False)
    #: ``[initial.steady_turn]``: None, or ``{"lean": rad, "hands_free": bool, "steer_torque_given": bool}``.
    steady_turn: dict | None = None
    overrides: dict = field(default_factory=dict)

    @property
    def name(self) -> str:
        """The scenario file's stem (names the default output folder)."""
        return self.path.stem

    def bicycle(self):
        """The :class:`bicycle_mb.model.dynamics.Bicycle` of the model (built once)."""
        if self._bicycle is None:
            from ..model.dynamics import Bicycle

            object.__setattr__(self, "_bicycle", Bicycle(self.parameters))
        return self._bicycle

    def loads(self):
        """The applied loads: :class:`~bicycle_mb.model.dynamics.Loads`, or a
        :class:`~bicycle_mb.motion.schedule.LoadSchedule` when there is a steer-torque pulse, a force or
        a torque series (their points turned into the bodies' frames by the model's kinematics)."""
        from ..model.dynamics import Loads
        from .schedule import ForcePulse, JointTorquePulse, LoadSchedule, SteerTorquePulse, TorqueSeries

        base = Loads(lean_torque=self.lean_torque, steer_torque=self.steer_torque, drag_area=self.drag_area,
                     air_density=self.air_density, joint_torques=self.joint_torques)
        if self.pulse is None and not self.forces and not self.series and not self.joint_pulses:
            return base
        bike = self.bicycle()
        forces = tuple(ForcePulse(body=f.body, point=tuple(bike.body_point(f.body, f.point)), direction=f.direction,
                                  magnitude=f.magnitude, start=f.start, duration=f.duration, shape=f.shape)
                       for f in self.forces)
        series = tuple(TorqueSeries(s.load, s.times, s.values) for s in self.series)
        return LoadSchedule(base=base, pulse=None if self.pulse is None else SteerTorquePulse(*self.pulse),
                            forces=forces, series=series,
                            joint_pulses=tuple(JointTorquePulse(*p) for p in self.joint_pulses))

    def controller(self):
        """The ``[control]`` law (a :class:`~bicycle_mb.model.control.PDController`), or None."""
        return self.control

    def as_dict(self) -> dict:
        """The settings, for the run summary."""
        return {
            "scenario": str(self.path), "scenario_file": str(self.path.resolve()),
            "overrides": dict(self.overrides), "model": str(self.model), "model_name": self.parameters.name,
            "description": self.description, "mode": self.mode, "duration": self.duration, "speed": self.speed,
            "fall_lean": self.fall_lean, "initial": dict(self.initial), "steady_turn": self.steady_turn,
            "loads": {"lean_torque": self.lean_torque, "steer_torque": self.steer_torque,
                      "drag_area": self.drag_area, "air_density": self.air_density,
                      "steer_torque_pulse": (None if self.pulse is None else
                                             dict(zip(("magnitude", "start", "duration"), self.pulse))),
                      "force": [f.as_dict() for f in self.forces],
                      **{f"{s.load}_series": s.as_dict() for s in self.series},
                      **({"joint_torques": dict(self.joint_torques)} if self.joint_torques else {}),
                      **{f"{j}_torque_pulse": dict(zip(("magnitude", "start", "duration"), rest))
                         for j, *rest in self.joint_pulses}},
            "control": None if self.control is None else control_dict(self.control),
            "integrator": {"method": self.method, "rtol": self.rtol, "atol": self.atol, "max_step": self.max_step},
            "output": {"sample_interval": self.sample_interval, "plots": self.plots},
        }


class _Reader:
    """Typed access to a scenario's tables, raising ScenarioError that names file, key and value."""

    def __init__(self, path: Path):
        self.path = path

    def error(self, key: str, value, problem: str) -> ScenarioError:
        shown = "" if value is _MISSING else f" = {value!r}"
        return ScenarioError(f"{self.path}: {key}{shown}: {problem}")

    def table(self, data: dict, name: str, extra: tuple[str, ...] = ()) -> dict:
        """``data``'s table ``name`` (empty if absent), its keys those of :data:`KEYS` and ``extra``."""
        value = data.get(name.rpartition(".")[2], {})
        if not isinstance(value, dict):
            raise self.error(name, value, "must be a table ([" + name + "])")
        allowed = KEYS[name] + tuple(extra)
        for k, v in value.items():
            if k not in allowed:
                raise self.error(f"{name}.{k}", v, f"unknown key; [{name}] takes {', '.join(allowed)}")
        return value

    def number(self, table: dict, prefix: str, key: str, default: float | None = None, *,
               check=None, what: str = "") -> float:
        """``table[key]`` as a float; ``default`` None means required."""
        full = f"{prefix}.{key}" if prefix else key
        if key not in table:
            if default is None:
                raise self.error(full, _MISSING, "missing (required)")
            return float(default)
        value = table[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.error(full, value, "must be a number" + (f" ({what})" if what else ""))
        try:
            value = float(value)
        except OverflowError:  # a TOML integer beyond the double range (10**400)
            raise self.error(full, value, "is not representable as a double (magnitude above 1.8e308)") from None
        if math.isnan(value) or (check is not None and not check(value)):
            raise self.error(full, value, f"must be {what}" if what else "is not allowed")
        return value

    def string(self, table: dict, key: str, default=None, *, choices=None) -> str:
        if key not in table:
            if default is None:
                raise self.error(key, _MISSING, "missing (required)")
            return default
        value = table[key]
        if not isinstance(value, str):
            raise self.error(key, value, "must be a string")
        if choices is not None and value not in choices:
            raise self.error(key, value, f"unknown; choose one of {', '.join(choices)}")
        return value


_MISSING = object()


def _finite(v: float) -> bool:
    return math.isfinite(v)


def load_scenario(path: str | Path, *, overrides=()) -> Scenario:
    """Read and validate a scenario file; loads (and validates) the model it names.

    ``overrides`` (``--set`` arguments: strings ``KEY=VALUE`` or
    :class:`~bicycle_mb.motion.overrides.Override`) are applied to the parsed file before it is
    validated, so their values pass the same checks (:mod:`bicycle_mb.motion.overrides`).

    Raises
    ------
    ScenarioError
        Unreadable or invalid TOML, an unknown key, a missing required key, a value of the wrong type or
        out of range, or a missing or invalid model file; the message names the file, the key and the value.
    """
    path = Path(path)
    text = _read_scenario_text(path)
    data = parse_toml(text, path, error=ScenarioError)
    if not overrides:
        return scenario_from_dict(data, source=path)
    parsed = [o if isinstance(o, Override) else parse_override(o, source=path) for o in overrides]
    data = apply_overrides(data, parsed, source=path)
    try:
        scenario = scenario_from_dict(data, source=path)
    except ScenarioError as exc:
        raise attribute_error(exc, parsed, source=path) from None
    return replace(scenario, overrides={o.key: o.value for o in parsed})


def scenario_from_dict(data: dict, *, source: str | Path, parameters: BicycleParameters | None = None) -> Scenario:
    """Validate a scenario given as a dict (a parsed scenario file), exactly as :func:`load_scenario` does.

    Parameters
    ----------
    data : dict
        The scenario's keys and tables, as a TOML file would give them.
    source : str or Path
        Named in every error message, and the folder a relative ``model`` path is resolved against is
        its parent (``source`` is the scenario file for :func:`load_scenario`).
    parameters : BicycleParameters, optional
        The bicycle, already loaded and validated: ``model`` then names it but is not read again.

    Raises
    ------
    ScenarioError
        As :func:`load_scenario`, naming ``source``, the key and the value.
    """
    path = Path(source)
    r = _Reader(path)
    for k, v in data.items():
        if k not in KEYS[""]:
            raise r.error(k, v, f"unknown key; a scenario takes {', '.join(KEYS[''])}")
    steady = _steady_turn_table(r, data)
    for k in _REQUIRED:
        if k not in data and not (k == "speed" and steady is not None and steady["hands_free"]):
            raise r.error(k, _MISSING, "missing (required)")

    # Model first: a scenario naming a missing model fails before anything else is looked at.
    model_value = r.string(data, "model")
    if "\0" in model_value:
        raise r.error("model", model_value, "a path cannot hold a NUL character")
    model = model_in_file(model_value, path.parent)  # (or a shipped model's name)
    if parameters is None:
        if not model.is_file():
            raise r.error("model", model_value, f"model file not found (looked for {model})")
        try:
            parameters = load_model(model)
        except ParameterError as exc:  # (textfile.read_text reports encodings, kinds of file and read errors)
            raise r.error("model", model_value, f"invalid model file: {exc}") from None

    description = r.string(data, "description", DEFAULTS["description"])
    mode = r.string(data, "mode", choices=MODES)
    # Types and finiteness here; every range in check_run below (the one validator simulate uses too).
    duration = r.number(data, "", "duration", check=_finite, what="a finite time in s")
    speed = r.number(data, "", "speed", math.nan if "speed" not in data else None, check=_finite,
                     what="a finite speed in m/s")
    fall_lean = r.number(data, "", "fall_lean", DEFAULTS["fall_lean"], check=_finite, what="an angle in rad")

    # An assembled model's extra coordinates and rates are initial values too (upper_body, upper_body_rate).
    extra = tuple(k for n in parameters.layout.extra for k in (n, f"{n}_rate"))
    t_initial = r.table(data, "initial", extra)
    initial = {k: r.number(t_initial, "initial", k, 0.0, check=_finite,
                           what="finite (rad/s)" if k.endswith("_rate") else "finite (rad)")
               for k in KEYS["initial"] + extra if k != "steady_turn"}
    if steady is not None:
        for k in ("lean", "steer"):
            if k in t_initial:
                raise r.error(f"initial.{k}", t_initial[k], "conflicts with [initial.steady_turn], which sets it")
        steady["steer_torque_given"] = "steer_torque" in data.get("loads", {})
        # a joint's initial angle: held there on the turn by its own torque
        steady["hold"] = {n: initial[n] for n in parameters.layout.extra if n in t_initial}
        given = data.get("loads", {}).get("joint_torques", {})
        for n, value in (given.items() if isinstance(given, dict) else ()):
            raise r.error(f"loads.joint_torques.{n}", value, "conflicts with [initial.steady_turn]: the turn is solved "
                                                             "with the joints' torques zero, or holding the angles "
                                                             "[initial] gives; remove it (or the turn start)")

    t_loads = r.table(data, "loads", joint_load_keys(parameters.layout))
    lean_torque = r.number(t_loads, "loads", "lean_torque", DEFAULTS["lean_torque"], check=_finite,
                           what="finite (N m)")
    steer_torque = r.number(t_loads, "loads", "steer_torque", DEFAULTS["steer_torque"], check=_finite,
                            what="finite (N m)")
    drag_area = r.number(t_loads, "loads", "drag_area", DEFAULTS["drag_area"], check=_finite,
                         what="a finite area in m^2")
    air_density = r.number(t_loads, "loads", "air_density", DEFAULTS["air_density"], check=_finite,
                           what="a finite density in kg/m^3")
    pulse = None
    if "steer_torque_pulse" in t_loads:
        t_pulse = r.table(t_loads, "loads.steer_torque_pulse")
        pulse = tuple(r.number(t_pulse, "loads.steer_torque_pulse", k, check=_finite,
                               what="finite (N m)" if k == "magnitude" else "a finite time in s")
                      for k in KEYS["loads.steer_torque_pulse"])

    forces = parse_forces(path, t_loads["force"]) if "force" in t_loads else ()
    joint_torques, joint_pulses, joint_series = parse_joint_loads(path, t_loads, parameters.layout)
    series = tuple(parse_series(path, t_loads[f"{load}_series"], load)
                   for load in ("steer_torque", "lean_torque") if f"{load}_series" in t_loads) + joint_series
    control = parse_control(path, data["control"], parameters.layout) if "control" in data else None

    t_int = r.table(data, "integrator")
    if "method" in t_int and not isinstance(t_int["method"], str):
        raise r.error("integrator.method", t_int["method"], "must be a string")
    method = t_int.get("method", DEFAULTS["method"])
    if method not in METHODS:
        raise r.error("integrator.method", method, f"unknown integration method; choose one of {', '.join(METHODS)}")
    rtol = r.number(t_int, "integrator", "rtol", DEFAULTS["rtol"], check=_finite, what="a relative tolerance")
    atol = r.number(t_int, "integrator", "atol", DEFAULTS["atol"], check=_finite, what="an absolute tolerance")
    max_step = r.number(t_int, "integrator", "max_step", DEFAULTS["max_step"], check=lambda v: v > 0,
                        what="a positive time in s (inf for no limit)")

    t_out = r.table(data, "output")
    sample_interval = r.number(t_out, "output", "sample_interval", DEFAULTS["sample_interval"], check=_finite,
                               what="a finite time in s")
    plots = t_out.get("plots", DEFAULTS["plots"])
    if not isinstance(plots, bool):
        raise r.error("output.plots", plots, "must be true or false")

    try:
        # (a hands-free steady turn without a speed takes the turn's, checked when the run starts)
        limits = check_run(parameters, duration=duration, speed=0.0 if math.isnan(speed) else speed,
                           initial=initial, fall_lean=fall_lean,
                           lean_torque=lean_torque, steer_torque=steer_torque, pulse=pulse, drag_area=drag_area,
                           air_density=air_density, method=method, rtol=rtol, atol=atol, max_step=max_step,
                           sample_interval=sample_interval, joint_torques=joint_torques, joint_pulses=joint_pulses)
    except SettingError as exc:
        raise r.error(exc.key, exc.value, exc.allowed) from None
    warnings = tuple(f"{path}: {w}" for w in limits.warnings)

    return Scenario(path=path, model=model, parameters=parameters, description=description, mode=mode,
                    duration=duration, speed=speed, fall_lean=fall_lean, initial=initial,
                    lean_torque=lean_torque, steer_torque=steer_torque, drag_area=drag_area,
                    air_density=air_density, pulse=pulse, method=method, rtol=rtol, atol=atol,
                    max_step=max_step, sample_interval=sample_interval, plots=plots, forces=forces, series=series,
                    joint_torques=joint_torques, joint_pulses=joint_pulses, control=control, steady_turn=steady,
                    warnings=warnings)


def _steady_turn_table(r: _Reader, data: dict) -> dict | None:
    """``[initial.steady_turn]`` checked: ``{"lean", "hands_free"}``, or None when absent."""
    initial = data.get("initial", {})
    if not isinstance(initial, dict) or "steady_turn" not in initial:
        return None
    table = r.table(initial, "initial.steady_turn")
    lean = r.number(table, "initial.steady_turn", "lean", check=lambda v: abs(v) < math.pi / 2,
                    what="an angle in rad, |lean| < pi/2")
    hands_free = table.get("hands_free", False)
    if not isinstance(hands_free, bool):
        raise r.error("initial.steady_turn.hands_free", hands_free, "must be true or false")
    return {"lean": lean, "hands_free": hands_free}


def _read_scenario_text(path: Path) -> str:
    """The scenario file's text, read by :func:`bicycle_mb.textfile.read_text` (the reader every input
    file goes through): a regular file of at most :data:`MAX_SCENARIO_BYTES`, UTF-8 (a byte-order mark
    allowed), checked on the open descriptor, so a FIFO or a device (a symlink to /dev/zero) is refused
    without reading from it.

    Raises
    ------
    ScenarioError
        Naming the file: not found, not a regular file, too large, unreadable, not UTF-8.
    """
    return read_text(path, error=ScenarioError, what="scenario file", max_bytes=MAX_SCENARIO_BYTES)
