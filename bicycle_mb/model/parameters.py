"""Bicycle parameter sets: the 26 benchmark symbols of Meijaard et al. (2007), Table 1.

Two file formats are read, chosen by extension:

* ``.toml``: this project's format, a ``[meta]`` table (``name``, ``source``, ``description``)
  and a ``[parameters]`` table with exactly the 26 symbols.
* ``.txt``: BicycleParameters' ``<Name>Benchmark.txt`` files, one ``name = value`` or
  ``name = value+/-uncertainty`` per line; the nominal value is taken.  The redundant symbols some of
  them add (``IRzz``, ``IFzz``, ``yB``, ``yH``) are accepted when they agree with the model.

Every parameter set is validated on construction (see :func:`validate`); errors name the file,
the key and the value.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..errors import ParameterError

__all__ = ["PARAMETER_NAMES", "PARAMETER_UNITS", "BicycleParameters", "benchmark_parameters", "load_model", "validate"]

#: The benchmark symbols, spelled as in the paper and BicycleParameters, in Table 1's order.
PARAMETER_UNITS: dict[str, str] = {
    "w": "m", "c": "m", "lam": "rad", "g": "m/s^2",
    "rR": "m", "mR": "kg", "IRxx": "kg m^2", "IRyy": "kg m^2",
    "xB": "m", "zB": "m", "mB": "kg",
    "IBxx": "kg m^2", "IBxz": "kg m^2", "IByy": "kg m^2", "IBzz": "kg m^2",
    "xH": "m", "zH": "m", "mH": "kg",
    "IHxx": "kg m^2", "IHxz": "kg m^2", "IHyy": "kg m^2", "IHzz": "kg m^2",
    "rF": "m", "mF": "kg", "IFxx": "kg m^2", "IFyy": "kg m^2",
}
PARAMETER_NAMES: tuple[str, ...] = tuple(PARAMETER_UNITS)

#: The command line's help text for a model-file argument (every subcommand that reads one uses it).
MODEL_FILE_HELP = ("bicycle parameter file: .toml (this project's format, see models/) or a BicycleParameters "
                   "<Name>Benchmark.txt file; SI units (m, kg, kg m^2, rad, m/s^2)")

#: Relative tolerance on the inertia checks, so that exactly planar bodies (Iyy = 2 Ixx, an
#: equality in the triangle inequality) and exact zeros pass despite decimal round-off.
_INERTIA_RTOL = 1e-12


@dataclass(frozen=True)
class BicycleParameters:
    """A Whipple bicycle: Table 1 of Meijaard et al. (2007), SI units, paper axes (z down).

    Products of inertia are in the paper's x-forward, z-down axes.  The wheels are symmetric
    discs: ``IRzz = IRxx`` and ``IFzz = IFxx``.
    """

    w: float
    c: float
    lam: float
    g: float
    rR: float
    mR: float
    IRxx: float
    IRyy: float
    xB: float
    zB: float
    mB: float
    IBxx: float
    IBxz: float
    IByy: float
    IBzz: float
    xH: float
    zH: float
    mH: float
    IHxx: float
    IHxz: float
    IHyy: float
    IHzz: float
    rF: float
    mF: float
    IFxx: float
    IFyy: float
    name: str = field(default="unnamed", compare=False)
    source: str = field(default="", compare=False)
    description: str = field(default="", compare=False)
    path: str | None = field(default=None, compare=False)

    def __post_init__(self):
        validate(self.as_dict(), source=self.path)

    def as_dict(self) -> dict[str, float]:
        """The 26 parameters as a ``{symbol: value}`` dict, in Table 1's order."""
        return {k: getattr(self, k) for k in PARAMETER_NAMES}

    def replace(self, **changes) -> "BicycleParameters":
        """A copy with some parameters changed (validated again)."""
        return replace(self, **changes)

    # Inertia tensors about each body's mass centre, paper axes, in the reference configuration.
    def inertia_rear_wheel(self) -> np.ndarray:
        return np.diag([self.IRxx, self.IRyy, self.IRxx])

    def inertia_front_wheel(self) -> np.ndarray:
        return np.diag([self.IFxx, self.IFyy, self.IFxx])

    def inertia_rear_frame(self) -> np.ndarray:
        return _planar_symmetric_tensor(self.IBxx, self.IBxz, self.IByy, self.IBzz)

    def inertia_front_frame(self) -> np.ndarray:
        return _planar_symmetric_tensor(self.IHxx, self.IHxz, self.IHyy, self.IHzz)

    @property
    def total_mass(self) -> float:
        return self.mR + self.mB + self.mH + self.mF


def _planar_symmetric_tensor(Ixx, Ixz, Iyy, Izz) -> np.ndarray:
    return np.array([[Ixx, 0.0, Ixz], [0.0, Iyy, 0.0], [Ixz, 0.0, Izz]])


def _check_inertia(tensor: np.ndarray, body: str, keys: str, values: dict, source):
    scale = max(float(np.max(np.abs(tensor))), 1e-300)
    eig = np.linalg.eigvalsh(tensor)
    shown = ", ".join(f"{k} = {values[k]!r}" for k in keys.split())
    if eig[0] < -_INERTIA_RTOL * scale:
        raise ParameterError(
            f"inertia tensor of {body} is not positive semi-definite ({shown}; principal moments "
            f"{', '.join(f'{e:.6g}' for e in eig)})", source=source, key=keys.split()[0], value=values[keys.split()[0]])
    for i in range(3):
        others = eig[(i + 1) % 3] + eig[(i + 2) % 3]
        if eig[i] > others + _INERTIA_RTOL * scale:
            raise ParameterError(
                f"inertia tensor of {body} breaks the triangle inequality ({shown}; principal moment "
                f"{eig[i]:.6g} exceeds the sum of the other two, {others:.6g})",
                source=source, key=keys.split()[0], value=values[keys.split()[0]])


def validate(values: dict, source: str | None = None) -> None:
    """Check a ``{symbol: value}`` mapping; raise :class:`ParameterError` naming key and value.

    Checks: exactly the 26 keys; finite real numbers; masses >= 0; wheel radii and wheel base
    > 0; ``g`` >= 0; steer axis tilt in (-pi/2, pi/2); each body's inertia tensor positive
    semi-definite and obeying the triangle inequality.  Zero masses and inertias are valid.
    """
    missing = [k for k in PARAMETER_NAMES if k not in values]
    if missing:
        raise ParameterError(f"missing parameter(s): {', '.join(missing)}", source=source, key=missing[0])
    unknown = [k for k in values if k not in PARAMETER_UNITS]
    if unknown:
        raise ParameterError(
            f"unknown parameter {unknown[0]!r} (value {values[unknown[0]]!r}); the parameters are "
            f"{', '.join(PARAMETER_NAMES)}", source=source, key=unknown[0], value=values[unknown[0]])
    for k in PARAMETER_NAMES:
        v = values[k]
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
            raise ParameterError(f"parameter {k} = {v!r} is not a number", source=source, key=k, value=v)
        if not math.isfinite(v):
            raise ParameterError(f"parameter {k} = {v!r} is not finite", source=source, key=k, value=v)
    for k in ("mR", "mB", "mH", "mF"):
        if values[k] < 0:
            raise ParameterError(f"mass {k} = {values[k]!r} kg is negative", source=source, key=k, value=values[k])
    if values["mR"] + values["mB"] + values["mH"] + values["mF"] <= 0:
        raise ParameterError("total mass mR + mB + mH + mF is zero; the bicycle needs mass", source=source,
                             key="mB", value=values["mB"])
    for k, what in (("rR", "rear wheel radius"), ("rF", "front wheel radius"), ("w", "wheel base")):
        if values[k] <= 0:
            raise ParameterError(f"{what} {k} = {values[k]!r} m must be positive", source=source, key=k,
                                 value=values[k])
    if values["g"] < 0:
        raise ParameterError(f"gravity g = {values['g']!r} m/s^2 is negative", source=source, key="g",
                             value=values["g"])
    if not -math.pi / 2 < values["lam"] < math.pi / 2:
        raise ParameterError(f"steer axis tilt lam = {values['lam']!r} rad is outside (-pi/2, pi/2)",
                             source=source, key="lam", value=values["lam"])
    v = values
    _check_inertia(np.diag([v["IRxx"], v["IRyy"], v["IRxx"]]), "the rear wheel R", "IRxx IRyy", v, source)
    _check_inertia(np.diag([v["IFxx"], v["IFyy"], v["IFxx"]]), "the front wheel F", "IFxx IFyy", v, source)
    _check_inertia(_planar_symmetric_tensor(v["IBxx"], v["IBxz"], v["IByy"], v["IBzz"]),
                   "the rear frame B", "IBxx IBxz IByy IBzz", v, source)
    _check_inertia(_planar_symmetric_tensor(v["IHxx"], v["IHxz"], v["IHyy"], v["IHzz"]),
                   "the front frame H", "IHxx IHxz IHyy IHzz", v, source)


def _read_toml(path: Path) -> tuple[dict, dict]:
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"not valid TOML: {exc}", source=str(path)) from None
    unknown_tables = [k for k in data if k not in ("meta", "parameters")]
    if unknown_tables:
        raise ParameterError(f"unknown key {unknown_tables[0]!r}; a model file has tables [meta] and "
                             f"[parameters]", source=str(path), key=unknown_tables[0])
    if "parameters" not in data or not isinstance(data["parameters"], dict):
        raise ParameterError("missing [parameters] table", source=str(path), key="parameters")
    meta = data.get("meta", {})
    if not isinstance(meta, dict):
        raise ParameterError(f"[meta] must be a table, not {meta!r}", source=str(path), key="meta", value=meta)
    bad_meta = [k for k in meta if k not in ("name", "source", "description")]
    if bad_meta:
        raise ParameterError(f"unknown key meta.{bad_meta[0]} (value {meta[bad_meta[0]]!r}); [meta] takes "
                             f"name, source, description", source=str(path), key=bad_meta[0],
                             value=meta[bad_meta[0]])
    for k, val in meta.items():
        if not isinstance(val, str):
            raise ParameterError(f"meta.{k} = {val!r} must be a string", source=str(path), key=k, value=val)
    return meta, dict(data["parameters"])


def _read_bicycleparameters_txt(path: Path) -> tuple[dict, dict]:
    values: dict = {}
    for lineno, raw in enumerate(path.read_text().splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        if "=" not in line:
            raise ParameterError(f"line {lineno}: expected 'name = value', got {raw!r}", source=str(path))
        key, _, text = (part.strip() for part in line.partition("="))
        nominal = text.split("+/-")[0].strip()
        try:
            value = float(nominal)
        except ValueError:
            raise ParameterError(f"line {lineno}: parameter {key} = {text!r} is not a number", source=str(path),
                                 key=key, value=text) from None
        if key in values:
            raise ParameterError(f"line {lineno}: parameter {key} given twice (again as {text!r})",
                                 source=str(path), key=key, value=text)
        values[key] = value
    _drop_implied(values, str(path))
    name = path.name.removesuffix(".txt").removesuffix("Benchmark") or path.stem
    meta = {"name": name, "source": "BicycleParameters benchmark parameter file",
            "description": f"read from {path.name}"}
    return meta, values


#: Symbols some BicycleParameters files add that the Whipple model implies: the wheels' third moments
#: (symmetric discs) and the lateral mass-centre positions (lateral symmetry).  They are accepted
#: when they say what the model assumes, and refused otherwise.
_IMPLIED = {"IRzz": "IRxx", "IFzz": "IFxx", "yB": 0.0, "yH": 0.0}


def _drop_implied(values: dict, source: str) -> None:
    for key, implied in _IMPLIED.items():
        if key not in values:
            continue
        value = values.pop(key)
        expected = values.get(implied, math.nan) if isinstance(implied, str) else implied
        if not abs(value - expected) <= 1e-12 * max(1.0, abs(expected)):
            what = f"{implied} = {expected!r}" if isinstance(implied, str) else f"{expected!r}"
            raise ParameterError(f"parameter {key} = {value!r} must equal {what}: the Whipple model has symmetric "
                                 f"wheels and a laterally symmetric frame", source=source, key=key, value=value)


def load_model(path: str | Path) -> BicycleParameters:
    """Load and validate a bicycle parameter file (``.toml`` or BicycleParameters ``.txt``).

    Raises
    ------
    ParameterError
        If the file is missing, of unknown format, or any parameter is invalid; the message
        names the file, the key and the value.
    """
    path = Path(path)
    if not path.is_file():
        raise ParameterError("model file not found", source=str(path))
    suffix = path.suffix.lower()
    if suffix == ".toml":
        meta, values = _read_toml(path)
    elif suffix == ".txt":
        meta, values = _read_bicycleparameters_txt(path)
    else:
        raise ParameterError(f"unknown model file format {path.suffix!r}; use .toml or a BicycleParameters "
                             f"<Name>Benchmark.txt file", source=str(path))
    validate(values, source=str(path))
    kwargs = {k: float(values[k]) for k in PARAMETER_NAMES}
    return BicycleParameters(**kwargs, name=meta.get("name", path.stem), source=meta.get("source", ""),
                             description=meta.get("description", ""), path=str(path))



def benchmark_parameters() -> BicycleParameters:
    """The embedded benchmark bicycle: Table 1 of Meijaard et al. (2007), exactly.

    ``models/meijaard2007_benchmark.toml`` holds the same numbers (a test keeps the two identical).
    """
    table1 = dict(w=1.02, c=0.08, lam=math.pi / 10, g=9.81, rR=0.3, mR=2.0, IRxx=0.0603, IRyy=0.12,
                  xB=0.3, zB=-0.9, mB=85.0, IBxx=9.2, IBxz=2.4, IByy=11.0, IBzz=2.8,
                  xH=0.9, zH=-0.7, mH=4.0, IHxx=0.05892, IHxz=-0.00756, IHyy=0.06, IHzz=0.00708,
                  rF=0.35, mF=3.0, IFxx=0.1405, IFyy=0.28)
    return BicycleParameters(**table1, name="meijaard2007_benchmark",
                             source="Meijaard, Papadopoulos, Ruina & Schwab (2007), Table 1, doi:10.1098/rspa.2007.1857",
                             description="embedded benchmark bicycle")
