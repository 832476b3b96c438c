"""The scenario tables of time-varying loads and feedback: ``[[loads.force]]``,
``[loads.steer_torque_series]`` / ``[loads.lean_torque_series]`` and ``[control]``.

Format (SI units; an unknown key is an error naming file, key and value)::

    [[loads.force]]                 # any number of them
    body = "rear_frame"             # rear_frame, front_frame, rear_wheel or front_wheel
    point = [0.3, 0.0, -0.9]        # m, ground axes at the reference configuration (upright, zero
                                    # steer, rear contact at the origin), carried with the body;
                                    # or "mass_centre" (the body's)
    direction = [0.0, 1.0, 0.0]     # ground axes (x forward, y right, z down); normalized; not zero
    magnitude = 100.0               # N
    start = 0.5                     # s, >= 0
    duration = 0.1                  # s, > 0
    shape = "half-sine"             # or "rectangle" (default)

    [loads.joint_torques]           # an assembled model's joints: constant torques (N m) by joint
    upper_body = 1.5

    [loads.upper_body_torque_pulse] # a joint's rectangular pulse, added on start <= t < start + duration
    magnitude = 5.0                 # N m
    start = 0.5                     # s
    duration = 0.2                  # s

    [loads.steer_torque_series]     # and/or [loads.lean_torque_series], [loads.<joint>_torque_series]
    file = "steer_torque_record.csv"  # CSV, relative to the scenario file: columns t (s) and
                                      # steer_torque (or lean_torque, <joint>_torque), N m; t strictly increasing;
                                      # linear between samples, held at the first and last value

    [control]                       # torque feedback inside the right-hand side
    kind = "pd"
    reference_lean = 0.0            # rad (optional)
    saturation = 20.0               # N m (optional; none by default)
    actuator = "steer"              # optional: "steer" (default) or a revolute body (its joint torque)
    [control.gains]                 # T = lean (lean - reference_lean) + lean_rate lean' + steer steer
    lean = 80.0                     #     + steer_rate steer'  (N m/rad, N m s/rad; no hidden sign)
    lean_rate = 18.0
    steer = -18.0
    steer_rate = -2.0
    # upper_body = 0.0              # an assembled model's extra coordinate and its rate, both or
    # upper_body_rate = 0.0         # neither: + upper_body angle + upper_body_rate angle'
    # [control.joint_gains.upper_body]  # optional: one more law, the torque at this joint, from the
    # lean = 0.0 ...                    # same keys (reference_lean, saturation shared; each torque
                                        # saturated on its own): a gain matrix to several torques

The forces and torques are added to the constant ``[loads]``; their power goes into the energy
balance (the work is integrated with the motion).
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

from ..errors import ScenarioError
from ..model.control import STEER, PDController, PDLaws
from ..model.conventions import COORDINATE_NAMES, Layout
from ..textfile import parse_toml, read_text

__all__ = ["ForceSpec", "SeriesSpec", "FORCE_KEYS", "SERIES_KEYS", "CONTROL_KEYS", "GAIN_KEYS", "BODIES",
           "PULSE_KEYS", "parse_forces", "parse_series", "parse_control", "parse_joint_loads", "joint_load_keys",
           "read_series", "load_control", "load_control_file"]

BODIES = ("rear_frame", "front_frame", "rear_wheel", "front_wheel")
FORCE_KEYS = ("body", "point", "direction", "magnitude", "start", "duration", "shape")
SERIES_KEYS = ("file",)
CONTROL_KEYS = ("kind", "gains", "reference_lean", "saturation", "actuator", "joint_gains")
GAIN_KEYS = ("lean", "lean_rate", "steer", "steer_rate")
_SHAPES = ("rectangle", "half-sine")
#: The keys of a torque pulse table.
PULSE_KEYS = ("magnitude", "start", "duration")


@dataclass(frozen=True)
class ForceSpec:
    """A ``[[loads.force]]`` entry, validated; ``point`` is three floats (m, ground axes at the
    reference configuration) or ``"mass_centre"``."""

    body: str
    point: tuple | str
    direction: tuple
    magnitude: float
    start: float
    duration: float
    shape: str

    def as_dict(self) -> dict:
        return {"body": self.body, "point": self.point if isinstance(self.point, str) else list(self.point),
                "direction": list(self.direction), "magnitude": self.magnitude, "start": self.start,
                "duration": self.duration, "shape": self.shape}


@dataclass(frozen=True)
class SeriesSpec:
    """A torque series table, validated, with its samples read."""

    load: str
    file: Path
    times: tuple
    values: tuple

    def as_dict(self) -> dict:
        return {"file": str(self.file), "samples": len(self.times), "t_first": self.times[0],
                "t_last": self.times[-1]}


def _fail(path, key, value, problem) -> ScenarioError:
    shown = f" = {value!r}" if value is not None else ""
    return ScenarioError(f"{path}: {key}{shown}: {problem}")


def _number(path, key, value, *, check=lambda v: True, what="a finite number") -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _fail(path, key, value, f"must be a number, not {type(value).__name__}: {what}")
    try:
        number = float(value)
    except OverflowError:
        raise _fail(path, key, value, f"must be {what}") from None
    if not (math.isfinite(number) and check(number)):
        raise _fail(path, key, value, f"must be {what}")
    return number


def _vector(path, key, value) -> tuple:
    if not (isinstance(value, list) and len(value) == 3):
        raise _fail(path, key, value, "must be a list of three numbers [x, y, z]")
    return tuple(_number(path, f"{key}[{i}]", v) for i, v in enumerate(value))


def _keys(path, table, name, allowed) -> None:
    if not isinstance(table, dict):
        raise _fail(path, name, table, f"must be a table ([{name}])")
    for k, v in table.items():
        if k not in allowed:
            raise _fail(path, f"{name}.{k}", v, f"unknown key; [{name}] takes {', '.join(allowed)}")


def parse_forces(path: Path, value) -> tuple[ForceSpec, ...]:
    """The ``[[loads.force]]`` array of tables."""
    if not (isinstance(value, list) and all(isinstance(v, dict) for v in value)):
        raise _fail(path, "loads.force", value, "must be an array of tables ([[loads.force]])")
    out = []
    for i, table in enumerate(value):
        name = f"loads.force[{i}]"
        _keys(path, table, name, FORCE_KEYS)
        for k in ("body", "point", "direction", "magnitude", "start", "duration"):
            if k not in table:
                raise _fail(path, f"{name}.{k}", None, "missing (required)")
        body = table["body"]
        if body not in BODIES:
            raise _fail(path, f"{name}.body", body, f"unknown body; the bodies are {', '.join(BODIES)}")
        point = table["point"]
        if isinstance(point, str):
            if point != "mass_centre":
                raise _fail(path, f"{name}.point", point, 'must be [x, y, z] (m) or "mass_centre"')
        else:
            point = _vector(path, f"{name}.point", point)
        direction = _vector(path, f"{name}.direction", table["direction"])
        if not math.hypot(*direction) > 0:
            raise _fail(path, f"{name}.direction", table["direction"], "must not be zero")
        shape = table.get("shape", "rectangle")
        if shape not in _SHAPES:
            raise _fail(path, f"{name}.shape", shape, f"unknown shape; choose {' or '.join(_SHAPES)}")
        out.append(ForceSpec(
            body=body, point=point, direction=direction,
            magnitude=_number(path, f"{name}.magnitude", table["magnitude"], what="a finite force in N"),
            start=_number(path, f"{name}.start", table["start"], check=lambda v: v >= 0, what="a finite time >= 0 in s"),
            duration=_number(path, f"{name}.duration", table["duration"], check=lambda v: v > 0,
                             what="a positive, finite time in s"),
            shape=shape))
    return tuple(out)


def read_series(path: Path, key: str, file: Path, column: str) -> tuple[tuple, tuple]:
    """Times and values of a torque record: a CSV with a header naming ``t`` and ``column``."""
    where = f"{key}.file = {str(file)!r}"
    try:
        text = read_text(file, error=ScenarioError, what="torque series file")
    except ScenarioError as exc:
        raise ScenarioError(f"{path}: {where}: {exc}") from None
    rows = list(csv.reader(io.StringIO(text)))
    rows = [r for r in rows if r and any(c.strip() for c in r)]
    if not rows:
        raise ScenarioError(f"{path}: {where}: the file is empty; it needs a header row with t and {column}")
    header = [c.strip() for c in rows[0]]
    for name in ("t", column):
        if name not in header:
            raise ScenarioError(f"{path}: {where}: no column {name!r} in the header {header!r}")
    it, iv = header.index("t"), header.index(column)
    times, values = [], []
    for lineno, row in enumerate(rows[1:], start=2):
        try:
            t, v = float(row[it]), float(row[iv])
        except (IndexError, ValueError):
            raise ScenarioError(f"{path}: {where}: line {lineno}: {row!r} has no number in column t or "
                                f"{column}") from None
        if not (math.isfinite(t) and math.isfinite(v)):
            raise ScenarioError(f"{path}: {where}: line {lineno}: t = {t!r}, {column} = {v!r}: not finite")
        if times and not t > times[-1]:
            raise ScenarioError(f"{path}: {where}: line {lineno}: t = {t!r} s does not increase (previous "
                                f"{times[-1]!r} s): the times must increase strictly")
        times.append(t)
        values.append(v)
    if not times:
        raise ScenarioError(f"{path}: {where}: the file has a header but no samples")
    return tuple(times), tuple(values)


def parse_series(path: Path, table, load: str) -> SeriesSpec:
    """A ``[loads.<load>_series]`` table; reads its file."""
    name = f"loads.{load}_series"
    _keys(path, table, name, SERIES_KEYS)
    file = table.get("file")
    if not isinstance(file, str) or not file:
        raise _fail(path, f"{name}.file", file, "missing or not a file name (a CSV relative to the scenario)")
    resolved = Path(file) if Path(file).is_absolute() else (Path(path).parent / file)
    times, values = read_series(path, name, resolved, load)
    return SeriesSpec(load=load, file=resolved, times=times, values=values)


def joint_load_keys(layout: Layout) -> tuple[str, ...]:
    """The ``[loads]`` keys of an assembled model's joints (none for the Whipple bicycle)."""
    if not layout.extra:
        return ()
    return ("joint_torques",) + tuple(f"{n}_torque_{kind}" for n in layout.extra for kind in ("pulse", "series"))


def parse_joint_loads(path: Path, t_loads: dict, layout: Layout) -> tuple[tuple, tuple, tuple]:
    """``(constants, pulses, series)`` of the joints' loads in ``[loads]``: ``((joint, N m), ...)`` from
    ``[loads.joint_torques]``, ``((joint, magnitude N m, start s, duration s), ...)`` from each
    ``[loads.<joint>_torque_pulse]``, and the :class:`SeriesSpec` of each ``[loads.<joint>_torque_series]``."""
    constants = ()
    if "joint_torques" in t_loads:
        table = t_loads["joint_torques"]
        if not isinstance(table, dict):
            raise _fail(path, "loads.joint_torques", table, "must be a table of torques (N m) by joint")
        _keys(path, table, "loads.joint_torques", layout.extra)
        constants = tuple((n, _number(path, f"loads.joint_torques.{n}", table[n], what="finite (N m)"))
                          for n in layout.extra if n in table)
    pulses = []
    for n in layout.extra:
        name = f"loads.{n}_torque_pulse"
        if f"{n}_torque_pulse" not in t_loads:
            continue
        table = t_loads[f"{n}_torque_pulse"]
        if not isinstance(table, dict):
            raise _fail(path, name, table, f"must be a table ([{name}]) of {', '.join(PULSE_KEYS)}")
        _keys(path, table, name, PULSE_KEYS)
        missing = [k for k in PULSE_KEYS if k not in table]
        if missing:
            raise _fail(path, f"{name}.{missing[0]}", None, "missing (required)")
        pulses.append((n, *(_number(path, f"{name}.{k}", table[k],
                                    what="finite (N m)" if k == "magnitude" else "a finite time in s")
                            for k in PULSE_KEYS)))
    series = tuple(parse_series(path, t_loads[f"{n}_torque_series"], f"{n}_torque")
                   for n in layout.extra if f"{n}_torque_series" in t_loads)
    return constants, tuple(pulses), series


def _parse_gains(path: Path, key: str, gains, extra_names) -> tuple[dict, tuple]:
    """One row of gains (the table at ``key``): the four Whipple gains by name and the extra
    coordinates' ``(name, angle gain, rate gain)``."""
    if gains is None:
        raise _fail(path, key, None, f"missing (required): [{key}] lean, lean_rate, steer, steer_rate")
    if not isinstance(gains, dict):
        raise _fail(path, key, gains, "must be a table of gains")
    extra_keys = [k for k in gains if k not in GAIN_KEYS]
    for k in extra_keys:
        name = k[:-5] if k.endswith("_rate") else k
        if extra_names is not None and name not in extra_names:
            known = ", ".join(GAIN_KEYS + tuple(n + s for n in extra_names for s in ("", "_rate")))
            raise _fail(path, f"{key}.{k}", gains[k], f"unknown key; the gains of this model are {known}")
        if extra_names is None and not (isinstance(name, str) and name.isidentifier()):
            raise _fail(path, f"{key}.{k}", gains[k], "unknown key")
    missing = [k for k in GAIN_KEYS if k not in gains]
    for k in extra_keys:  # an extra coordinate's pair: both or neither
        name = k[:-5] if k.endswith("_rate") else k
        missing += [m for m in (name, f"{name}_rate") if m not in gains and m not in missing]
    if missing:  # no silent zero gain: a forgotten gain is a mistake more often than a choice
        name = missing[0][:-5] if missing[0].endswith("_rate") else missing[0]
        hint = ("" if missing[0] in GAIN_KEYS or extra_names is not None else
                f"; or, if {name!r} is not an extra coordinate of the model, remove it (an unknown key)")
        raise _fail(path, f"{key}.{missing[0]}", None, f"missing: give all of {', '.join(GAIN_KEYS)}, and "
                                                       f"an extra coordinate's angle and rate gains together "
                                                       f"(0 for a term the law does not use){hint}")
    values = {k: _number(path, f"{key}.{k}", gains[k],
                         what="a finite number (a gain in N m/rad or N m s/rad)") for k in gains}
    extra = tuple((n, values[n], values[f"{n}_rate"]) for n in dict.fromkeys(
        k[:-5] if k.endswith("_rate") else k for k in extra_keys))
    return {k: values[k] for k in GAIN_KEYS}, extra


def parse_control(path: Path, table, layout: Layout | None = None) -> PDController | PDLaws:
    """The ``[control]`` table as a :class:`~bicycle_mb.model.control.PDController`, or with
    ``[control.joint_gains.<joint>]`` rows a :class:`~bicycle_mb.model.control.PDLaws` (one more law per
    row, driving that joint; ``reference_lean`` and ``saturation`` shared, each torque saturated on its
    own).  With the model's ``layout``, gains on its extra coordinates and actuators at its joints are
    accepted (and checked to be the model's); without it (a control file read before its model), any such
    name is taken and checked when the law is used on a model."""
    _keys(path, table, "control", CONTROL_KEYS)
    kind = table.get("kind")
    if kind != "pd":
        raise _fail(path, "control.kind", kind, 'missing or unknown; the one kind is "pd"')
    extra_names = None if layout is None else layout.extra
    gains, extra = _parse_gains(path, "control.gains", table.get("gains"), extra_names)
    reference = _number(path, "control.reference_lean", table.get("reference_lean", 0.0),
                        check=lambda v: abs(v) < math.pi / 2, what="a lean angle in rad, |reference_lean| < pi/2")
    saturation = math.inf
    if "saturation" in table:
        saturation = _number(path, "control.saturation", table["saturation"], check=lambda v: v > 0,
                             what="a positive, finite torque in N m")
    actuator = table.get("actuator", STEER)
    choices = None if extra_names is None else (STEER,) + extra_names
    if not isinstance(actuator, str) or (choices is not None and actuator not in choices) or not actuator:
        raise _fail(path, "control.actuator", actuator,
                    f"must be {' or '.join(repr(c) for c in choices)}" if choices is not None
                    else "must be 'steer' or a revolute body's name")
    law = PDController(**gains, reference_lean=reference, saturation=saturation, actuator=actuator, extra=extra)
    rows = table.get("joint_gains")
    if rows is None:
        return law
    if not isinstance(rows, dict) or not rows:
        raise _fail(path, "control.joint_gains", rows, "must be a table of gain tables, one per joint it drives "
                                                       "([control.joint_gains.<joint>])")
    laws = [law]
    for name, row in rows.items():
        key = f"control.joint_gains.{name}"
        if name == actuator:
            raise _fail(path, key, row, f"the joint {name!r} is control.actuator already: one law per torque")
        if ((extra_names is not None and name not in extra_names) or not name.isidentifier()
                or name in COORDINATE_NAMES):
            what = f"one of the model's joints {', '.join(extra_names)}" if extra_names else "a revolute body's name"
            raise _fail(path, key, row, f"unknown joint; must be {what}")
        row_gains, row_extra = _parse_gains(path, key, row, extra_names)
        laws.append(PDController(**row_gains, reference_lean=reference, saturation=saturation, actuator=name,
                                 extra=row_extra))
    return PDLaws(tuple(laws))


def load_control(path) -> PDController | PDLaws:
    """The ``[control]`` table of any TOML file (a scenario or a file holding only that table)."""
    return load_control_file(path)[0]


def load_control_file(path) -> tuple[PDController | PDLaws, Path | None]:
    """The ``[control]`` table of any TOML file and the model the file names (its ``model`` key,
    resolved against the file's folder as a scenario's is), or None if it names none."""

    path = Path(path)
    text = read_text(path, error=ScenarioError, what="control file")
    data = parse_toml(text, path, error=ScenarioError)
    if "control" not in data:
        raise ScenarioError(f"{path}: control: missing: the file has no [control] table")
    model = data.get("model")
    if model is not None and not isinstance(model, str):
        raise _fail(path, "model", model, "must be a model file name (a string)")
    resolved = None if model is None else (Path(model) if Path(model).is_absolute() else path.parent / model)
    return parse_control(path, data["control"]), resolved
