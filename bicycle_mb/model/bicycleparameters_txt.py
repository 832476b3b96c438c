"""BicycleParameters' ``<Name>Benchmark.txt`` parameter files.

One ``name = value`` per line; blank lines and lines starting with ``#`` are skipped.  A value is
a number in one of the forms the ``uncertainties`` package prints for a finite value (its
``str``, ``repr`` and float format types ``e``, ``f``, ``g``), which is how BicycleParameters
writes its files:

* ``9.1`` (no uncertainty), ``9.1+/-0.2``, ``9.10+/-0.20``, ``-0.0778+/-0.00114``,
  ``1e-05+/-1e-07``, ``9.1+/-0`` (a zero uncertainty);
* with a common exponent: ``(9.1+/-0.2)e+00``, ``(1.240+/-0.030)e+08``.

Spaces are allowed around ``+/-`` and inside the parentheses.  Anything else is refused, naming
the line, the key and the text: digit separators (``9_1``), a second or a dangling ``+/-``,
``nan``, ``inf``, a negative or non-finite uncertainty, non-ASCII digits, and the forms the
package prints only when asked for them (``9.10(20)``, ``9.10±0.20``, LaTeX).  A number too
large for a double (``1e400``), or one whose nonzero digits underflow to zero, is refused too.

The Whipple model's symbols are read as in :mod:`bicycle_mb.model.parameters`.  Two kinds of extra
symbols that BicycleParameters writes are accepted:

* those the model implies (``IRzz``, ``IFzz``, ``yB``, ``yH``, ``yG``, ``yS``), when they say what
  it implies (symmetric wheels, a laterally symmetric frame);
* the handlebar and fork split (``mG, xG, zG, IGxx, IGxz, IGyy, IGzz`` and the same with ``S``),
  when the two parts combined, mass, mass centre and inertia about the combined mass centre
  (parallel axis theorem), equal the front frame's ``mH, xH, zH, IHxx, IHxz, IHyy, IHzz`` given
  in the file, to the precision the file prints them with (see :func:`check_split`).  The
  ``H`` values are then used.
"""

from __future__ import annotations

import math
import re
import sys
from dataclasses import dataclass

from ..errors import ParameterError
from .parameter_ranges import check_range

__all__ = ["Reading", "parse_number", "parse_bicycleparameters_txt", "check_split", "SPLIT_KEYS"]

_EPS = sys.float_info.epsilon

_MANTISSA = r"(?:[0-9]+\.?[0-9]*|\.[0-9]+)"
_EXPONENT = r"[eE][+-]?[0-9]+"
_PLAIN = re.compile(rf"(?P<n>[+-]?{_MANTISSA}(?:{_EXPONENT})?)(?:\s*\+/-\s*(?P<s>{_MANTISSA}(?:{_EXPONENT})?))?",
                    re.ASCII)
_FACTORED = re.compile(rf"\(\s*(?P<n>[+-]?{_MANTISSA})\s*\+/-\s*(?P<s>{_MANTISSA})\s*\)(?P<e>{_EXPONENT})", re.ASCII)
_KEY = re.compile(r"[A-Za-z][A-Za-z0-9_]*", re.ASCII)


@dataclass(frozen=True)
class Reading:
    """A number as read from a file.

    Attributes
    ----------
    value : float
        The nominal value.
    std : float or None
        The uncertainty (one standard deviation, as the ``uncertainties`` package prints it),
        None where the file gives none.
    half_unit : float
        Half a unit in the last printed digit of the nominal value: the most that rounding to
        the printed digits can have changed it.
    """

    value: float
    std: float | None
    half_unit: float


def _half_unit(mantissa: str, exponent: int) -> float:
    decimals = len(mantissa.partition(".")[2])
    return float(f"0.5e{exponent - decimals}")  # the nearest double to the decimal; inf past the range


def _to_float(text: str, what: str) -> float:
    value = float(text)
    if math.isinf(value):
        raise ValueError(f"the {what} {text} is too large for a double (largest {sys.float_info.max:.4g})")
    if value == 0.0 and any(ch in "123456789" for ch in text.lower().partition("e")[0]):
        raise ValueError(f"the {what} {text} is too small for a double: it underflows to 0")
    return value


def parse_number(text: str) -> Reading:
    """Read one value in the forms listed in the module docstring.

    Raises
    ------
    ValueError
        With the reason, if ``text`` is in none of those forms or not representable.
    """
    text = text.strip()
    factored = _FACTORED.fullmatch(text)
    if factored is not None:
        exponent = factored["e"]
        power = int(exponent[1:])
        nominal_text, std_text = factored["n"] + exponent, factored["s"] + exponent
        half = _half_unit(factored["n"].lstrip("+-"), power)
    else:
        plain = _PLAIN.fullmatch(text)
        if plain is None:
            raise ValueError("not a number in a form the uncertainties package prints (such as 9.1, "
                             "9.1+/-0.2 or (9.1+/-0.2)e+00)")
        nominal_text, std_text = plain["n"], plain["s"]
        mantissa, _, exponent = nominal_text.lstrip("+-").lower().partition("e")
        half = _half_unit(mantissa, int(exponent) if exponent else 0)
    value = _to_float(nominal_text, "value")
    std = None if std_text is None else _to_float(std_text, "uncertainty")
    return Reading(value, std, half)


#: The handlebar (G) and fork (S) symbols of a split front frame, and the front frame's (H)
#: symbols they combine into, in the same order.
SPLIT_KEYS = {part: tuple(f"{s[0]}{part}{s[1:]}" for s in ("m", "x", "z", "Ixx", "Ixz", "Iyy", "Izz"))
              for part in ("G", "S", "H")}

#: Symbols the Whipple model implies: the wheels' third moments (symmetric discs) and the lateral
#: mass-centre positions (lateral symmetry).  Accepted when they say what the model assumes.
_IMPLIED = {"IRzz": "IRxx", "IFzz": "IFxx", "yB": 0.0, "yH": 0.0, "yG": 0.0, "yS": 0.0}


def _combine(v: dict[str, float]) -> dict[str, float]:
    """The front frame H from the handlebar G and fork S: total mass, mass centre, and inertia
    about the mass centre by the parallel axis theorem (lateral offsets zero)."""
    m = {p: v["m" + p] for p in "GS"}
    mH = m["G"] + m["S"]
    if mH > 0:
        xH = (m["G"] * v["xG"] + m["S"] * v["xS"]) / mH
        zH = (m["G"] * v["zG"] + m["S"] * v["zS"]) / mH
    else:  # both parts massless: the combined mass centre is immaterial, take the file's
        xH, zH = v["xH"], v["zH"]
    out = {"mH": mH, "xH": xH, "zH": zH, "IHxx": 0.0, "IHxz": 0.0, "IHyy": 0.0, "IHzz": 0.0}
    for p in "GS":
        dx, dz = v["x" + p] - xH, v["z" + p] - zH
        # J_H = J_p + m (|d|^2 E - d d^T) with d = (dx, 0, dz); the xz entry is the tensor's.
        out["IHxx"] += v[f"I{p}xx"] + m[p] * dz * dz
        out["IHyy"] += v[f"I{p}yy"] + m[p] * (dx * dx + dz * dz)
        out["IHzz"] += v[f"I{p}zz"] + m[p] * dx * dx
        out["IHxz"] += v[f"I{p}xz"] - m[p] * dx * dz
    return out


def check_split(readings: dict[str, Reading], source: str | None = None) -> None:
    """Refuse a handlebar/fork split whose combination differs from the front frame given.

    Each combined quantity q is compared with the file's H value.  The tolerance is the most
    that the file's rounding can explain: half a unit in the last printed digit of the H value,
    plus, for each G and S input i, the change in q when i moves by its own half unit (the
    worst case, all roundings adding up), plus a few units of double round-off of each input
    and of the combination.  The files' uncertainties play no part: the combination is exact
    arithmetic on the printed numbers.

    Raises
    ------
    ParameterError
        Naming the first H symbol that disagrees, the file's value, the combined value, their
        difference and the tolerance.
    """
    inputs = SPLIT_KEYS["G"] + SPLIT_KEYS["S"]
    values = {k: readings[k].value for k in inputs + SPLIT_KEYS["H"]}
    combined = _combine(values)
    spread = dict.fromkeys(SPLIT_KEYS["H"], 0.0)
    for k in inputs:
        nudged = dict(values)
        nudged[k] += readings[k].half_unit + 4 * _EPS * abs(values[k])
        for h, q in _combine(nudged).items():
            spread[h] += abs(q - combined[h])
    for h in SPLIT_KEYS["H"]:
        given, q = values[h], combined[h]
        tolerance = spread[h] + readings[h].half_unit + 4 * _EPS * abs(given) + 16 * _EPS * abs(q)
        if not abs(q - given) <= tolerance:
            g, s = SPLIT_KEYS["G"][SPLIT_KEYS["H"].index(h)], SPLIT_KEYS["S"][SPLIT_KEYS["H"].index(h)]
            raise ParameterError(
                f"parameter {h} = {given!r} does not match the handlebar {g} and fork {s} it should combine: "
                f"combined {h} = {q!r}, a difference of {q - given:.3g}, more than the {tolerance:.3g} the file's "
                f"printed precision allows", source=source, key=h, value=given)


def _drop_implied(readings: dict[str, Reading], source: str) -> None:
    for key, implied in _IMPLIED.items():
        if key not in readings:
            continue
        value = readings.pop(key).value
        expected = readings[implied].value if isinstance(implied, str) and implied in readings else implied
        if isinstance(expected, str):
            continue  # the symbol it repeats is missing: reported as missing
        if not abs(value - expected) <= 1e-12 * max(1.0, abs(expected)):
            what = f"{implied} = {expected!r}" if isinstance(implied, str) else f"{expected!r}"
            raise ParameterError(f"parameter {key} = {value!r} must equal {what}: the Whipple model has symmetric "
                                 f"wheels and a laterally symmetric frame", source=source, key=key, value=value)


def parse_bicycleparameters_txt(text: str, path) -> tuple[dict, dict[str, float], dict[str, float]]:
    """Read the text of a ``<Name>Benchmark.txt`` file, ``path`` (a :class:`pathlib.Path`).

    Returns
    -------
    meta : dict
        ``name`` (the file name without ``Benchmark.txt``), ``source``, ``description``.
    values : dict
        ``{symbol: nominal value}``: the symbols of the file, implied and split ones removed
        (validated by the caller).
    uncertainties : dict
        ``{symbol: standard deviation}`` for the symbols the file gives one for.

    Raises
    ------
    ParameterError
        Naming the file, the line, the key and the text.
    """
    source = str(path)
    readings: dict[str, Reading] = {}
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        if "=" not in line:
            raise ParameterError(f"line {lineno}: expected 'name = value', got {raw!r}", source=source)
        key, _, text = (part.strip() for part in line.partition("="))
        if not _KEY.fullmatch(key):
            raise ParameterError(f"line {lineno}: {key!r} is not a parameter name (letters and digits)",
                                 source=source, key=key, value=text)
        try:
            reading = parse_number(text)
        except ValueError as exc:
            raise ParameterError(f"line {lineno}: parameter {key} = {text!r} is {exc}", source=source,
                                 key=key, value=text) from None
        if key in readings:
            raise ParameterError(f"line {lineno}: parameter {key} given twice (again as {text!r})",
                                 source=source, key=key, value=text)
        readings[key] = reading
    _drop_implied(readings, source)
    split = [k for k in SPLIT_KEYS["G"] + SPLIT_KEYS["S"] if k in readings]
    if split:
        needed = SPLIT_KEYS["G"] + SPLIT_KEYS["S"] + SPLIT_KEYS["H"]
        missing = [k for k in needed if k not in readings]
        if missing:
            raise ParameterError(f"the file splits the front frame into handlebar G and fork S ({split[0]} = "
                                 f"{readings[split[0]].value!r}) but lacks {', '.join(missing)}; a split needs all "
                                 f"of {', '.join(needed)}", source=source, key=missing[0])
        for k in needed:  # the combination's arithmetic needs the valid ranges
            check_range(k, readings[k].value, source)
        check_split(readings, source)
        for k in SPLIT_KEYS["G"] + SPLIT_KEYS["S"]:
            del readings[k]
    values = {k: r.value for k, r in readings.items()}
    uncertainties = {k: r.std for k, r in readings.items() if r.std is not None}
    name = path.name.removesuffix(".txt").removesuffix("Benchmark") or path.stem
    meta = {"name": name, "source": "BicycleParameters benchmark parameter file",
            "description": f"read from {path.name}"}
    return meta, values, uncertainties
