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

Every error is a :class:`~bicycle_mb.errors.ScenarioError` whose message names the scenario file, the
key and the value.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import ParameterError, ScenarioError
from ..model.parameters import BicycleParameters, load_model

__all__ = ["Scenario", "load_scenario", "scenario_from_dict", "KEYS", "MODES", "METHODS", "DEFAULTS"]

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
         "output"),
    "initial": ("lean", "steer", "yaw", "lean_rate", "steer_rate"),
    "loads": ("lean_torque", "steer_torque", "drag_area", "air_density", "steer_torque_pulse"),
    "loads.steer_torque_pulse": ("magnitude", "start", "duration"),
    "integrator": ("method", "rtol", "atol", "max_step"),
    "output": ("sample_interval", "plots"),
}
_REQUIRED = ("model", "mode", "duration", "speed")


@dataclass(frozen=True)
class Scenario:
    """A validated scenario.  ``path`` is the scenario file, ``model`` the resolved parameter file.

    ``pulse`` is ``None`` or ``(magnitude N m, start s, duration s)``.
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
    _bicycle: Any = field(default=None, init=False, repr=False, compare=False)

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
        :class:`~bicycle_mb.motion.simulate.LoadSchedule` when there is a steer-torque pulse."""
        from ..model.dynamics import Loads
        from .simulate import LoadSchedule, SteerTorquePulse

        base = Loads(lean_torque=self.lean_torque, steer_torque=self.steer_torque, drag_area=self.drag_area,
                     air_density=self.air_density)
        if self.pulse is None:
            return base
        return LoadSchedule(base=base, pulse=SteerTorquePulse(*self.pulse))

    def as_dict(self) -> dict:
        """The settings, for the run summary."""
        return {
            "scenario": str(self.path), "model": str(self.model), "model_name": self.parameters.name,
            "description": self.description, "mode": self.mode, "duration": self.duration, "speed": self.speed,
            "fall_lean": self.fall_lean, "initial": dict(self.initial),
            "loads": {"lean_torque": self.lean_torque, "steer_torque": self.steer_torque,
                      "drag_area": self.drag_area, "air_density": self.air_density,
                      "steer_torque_pulse": (None if self.pulse is None else
                                             dict(zip(("magnitude", "start", "duration"), self.pulse)))},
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

    def table(self, data: dict, name: str) -> dict:
        value = data.get(name.rpartition(".")[2], {})
        if not isinstance(value, dict):
            raise self.error(name, value, "must be a table ([" + name + "])")
        allowed = KEYS[name]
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
        value = float(value)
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


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file; loads (and validates) the model it names.

    Raises
    ------
    ScenarioError
        Unreadable or invalid TOML, an unknown key, a missing required key, a value of the wrong type or
        out of range, or a missing or invalid model file; the message names the file, the key and the value.
    """
    path = Path(path)
    r = _Reader(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ScenarioError(f"{path}: scenario file not found") from None
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read the scenario file: {exc.strerror or exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from None
    return scenario_from_dict(data, source=path)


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
    for k in _REQUIRED:
        if k not in data:
            raise r.error(k, _MISSING, "missing (required)")

    # Model first: a scenario naming a missing model fails before anything else is looked at.
    model_value = r.string(data, "model")
    model = (path.parent / model_value).resolve() if not Path(model_value).is_absolute() else Path(model_value)
    if parameters is None:
        if not model.is_file():
            raise r.error("model", model_value, f"model file not found (looked for {model})")
        try:
            parameters = load_model(model)
        except ParameterError as exc:
            raise r.error("model", model_value, f"invalid model file: {exc}") from None

    description = r.string(data, "description", DEFAULTS["description"])
    mode = r.string(data, "mode", choices=MODES)
    duration = r.number(data, "", "duration", check=lambda v: 0 < v < math.inf, what="a positive, finite time in s")
    speed = r.number(data, "", "speed", check=_finite, what="a finite speed in m/s")
    fall_lean = r.number(data, "", "fall_lean", DEFAULTS["fall_lean"], check=lambda v: 0 < v < math.pi / 2,
                         what="an angle in rad, 0 < fall_lean < pi/2")

    t_initial = r.table(data, "initial")
    initial = {k: r.number(t_initial, "initial", k, 0.0, check=_finite,
                           what="finite (rad/s)" if k.endswith("_rate") else "finite (rad)")
               for k in KEYS["initial"]}
    if not abs(initial["lean"]) < fall_lean:
        raise r.error("initial.lean", initial["lean"], f"already beyond fall_lean = {fall_lean!r} rad")

    t_loads = r.table(data, "loads")
    lean_torque = r.number(t_loads, "loads", "lean_torque", DEFAULTS["lean_torque"], check=_finite,
                           what="finite (N m)")
    steer_torque = r.number(t_loads, "loads", "steer_torque", DEFAULTS["steer_torque"], check=_finite,
                            what="finite (N m)")
    drag_area = r.number(t_loads, "loads", "drag_area", DEFAULTS["drag_area"],
                         check=lambda v: 0 <= v < math.inf, what="a finite area >= 0 in m^2")
    air_density = r.number(t_loads, "loads", "air_density", DEFAULTS["air_density"],
                           check=lambda v: 0 <= v < math.inf, what="a finite density >= 0 in kg/m^3")
    pulse = None
    if "steer_torque_pulse" in t_loads:
        t_pulse = r.table(t_loads, "loads.steer_torque_pulse")
        pulse = (
            r.number(t_pulse, "loads.steer_torque_pulse", "magnitude", check=_finite, what="finite (N m)"),
            r.number(t_pulse, "loads.steer_torque_pulse", "start", check=lambda v: 0 <= v < math.inf,
                     what="a finite time >= 0 in s"),
            r.number(t_pulse, "loads.steer_torque_pulse", "duration", check=lambda v: 0 < v < math.inf,
                     what="a positive, finite time in s"),
        )

    t_int = r.table(data, "integrator")
    if "method" in t_int and not isinstance(t_int["method"], str):
        raise r.error("integrator.method", t_int["method"], "must be a string")
    method = t_int.get("method", DEFAULTS["method"])
    if method not in METHODS:
        raise r.error("integrator.method", method, f"unknown integration method; choose one of {', '.join(METHODS)}")
    rtol = r.number(t_int, "integrator", "rtol", DEFAULTS["rtol"], check=lambda v: 0 < v < 1,
                    what="a relative tolerance, 0 < rtol < 1")
    atol = r.number(t_int, "integrator", "atol", DEFAULTS["atol"], check=lambda v: 0 < v < math.inf,
                    what="a positive, finite absolute tolerance")
    max_step = r.number(t_int, "integrator", "max_step", DEFAULTS["max_step"], check=lambda v: v > 0,
                        what="a positive time in s (inf for no limit)")

    t_out = r.table(data, "output")
    sample_interval = r.number(t_out, "output", "sample_interval", DEFAULTS["sample_interval"],
                               check=lambda v: 0 < v < math.inf, what="a positive, finite time in s")
    plots = t_out.get("plots", DEFAULTS["plots"])
    if not isinstance(plots, bool):
        raise r.error("output.plots", plots, "must be true or false")

    return Scenario(path=path, model=model, parameters=parameters, description=description, mode=mode,
                    duration=duration, speed=speed, fall_lean=fall_lean, initial=initial,
                    lean_torque=lean_torque, steer_torque=steer_torque, drag_area=drag_area,
                    air_density=air_density, pulse=pulse, method=method, rtol=rtol, atol=atol,
                    max_step=max_step, sample_interval=sample_interval, plots=plots)
