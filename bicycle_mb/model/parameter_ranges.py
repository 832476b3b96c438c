"""The valid and the plausible range of each bicycle parameter, and the inertia checks.

A value outside its *valid* range is refused (:class:`~bicycle_mb.errors.ParameterError`
naming the file, the key, the value and the range): there the mathematics or the numerics
break.  A value inside it but outside its *plausible* range is computed with, and a warning
(:class:`~bicycle_mb.errors.ParameterWarning`) says so.

Valid ranges, SI units, and why:

* Every value is a finite double; a nonzero value must be a normal double (magnitude at least
  2.2e-308): subnormal numbers carry fewer than 53 significant bits.
* Lengths ``w, c, rR, rF, xB, zB, xH, zH`` (and ``xG, zG, xS, zS``): magnitude at most
  :data:`MAX_LENGTH` = 100 m.  The nonlinear model accepts a solved pitch when the front
  contact lies within ``PITCH_TOLERANCE`` = 1e-13 m of the ground, an absolute tolerance.  The
  contact height is a sum of a few lengths, so its round-off is a few units of eps * L for a
  bicycle of size L (measured: up to 0.6 eps L over random lean and steer); the tolerance is
  then met up to L = 1e-13 m / (4 eps) = 113 m, rounded down to 100 m.  At a wheel base of
  1 km the pitch solve fails for some lean and steer angles.
* ``w, rR, rF`` are divisors (``c/w``, ``IRyy/rR``, ``IFyy/rF``): at least
  :data:`MIN_DIVISOR` = 1e-30 m, so that those quotients stay finite.
* Masses 0 to :data:`MAX_MAGNITUDE` = 1e30 kg, the total mass at least :data:`MIN_DIVISOR`
  (it divides the mass centre sums).  Moments of inertia 0 to 1e30 kg m^2, products of inertia
  -1e30 to 1e30 kg m^2, gravity 0 to 1e30 m/s^2.  The Appendix A coefficients are sums of
  products of at most seven such factors (``mu**2 ITzz = (c/w)**2 cos(lam)**2 m x**2`` is the
  deepest), and the eigenvalue problem divides by ``M``, whose condition number is at most
  1/eps (:func:`bicycle_mb.model.parameters.validate` checks it).  With every factor within 1e+-30
  and lengths within 100 m, each factor is below 1e32 in magnitude (``c/w`` at most
  100/1e-30), so no intermediate exceeds 1e(7 * 32 + 16) = 1e240, far below the overflow
  threshold 1.8e308, and no coefficient, state-matrix entry, eigenvalue or
  JSON output is infinite.  A seeded sweep over the ends of the ranges checks this
  (``tests/test_parameter_ranges.py``).
* Steer axis tilt ``lam`` in the open interval (-pi/2, pi/2): at +-pi/2 the steer axis is
  horizontal and cos(lam) = 0, so steering no longer turns the front wheel's heading
  (Appendix A's ``mu``, ``K2`` and the steer coupling of ``C1`` vanish); beyond, the axis points
  the other way and the steer angle's sign flips.
* Each body's inertia tensor positive semi-definite (to 1e-12 of its largest entry).

The triangle inequality of the principal moments (each at most the sum of the other two),
which any real mass distribution obeys, is *not* required: measured inertias can break it by
more than their uncertainty (BicycleParameters' Browser, Yellow and Yellowrev do), and the
equations of motion need only a positive semi-definite tensor.  A violation is a warning that
states the margin and, where the file gives uncertainties, how many standard deviations of
the margin it amounts to (linear propagation, the uncertainties taken as independent).

Plausible ranges are those of human-powered bicycles, widened generously: wheel radii 0.05 to
1.5 m, wheel base 0.3 to 3 m, trail -1 to 1 m, mass-centre coordinates within 5 m of the rear
contact, wheel masses up to 50 kg, the front frame up to 100 kg, the rear frame with rider up
to 500 kg, gravity up to 25 m/s^2 (Jupiter's is 24.8).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError

__all__ = ["MAX_LENGTH", "MAX_MAGNITUDE", "MIN_DIVISOR", "ValidRange", "VALID", "PLAUSIBLE", "as_double",
           "check_range", "plausibility_warnings", "check_inertia", "triangle_warnings", "INERTIA_RTOL"]

#: Largest magnitude of a length (m): the nonlinear model's absolute front-contact tolerance.
MAX_LENGTH = 100.0
#: Largest magnitude of a mass (kg), inertia (kg m^2) or gravity (m/s^2).
MAX_MAGNITUDE = 1e30
#: Smallest wheel base and wheel radius (m) and total mass (kg): they are divisors.
MIN_DIVISOR = 1e-30
_TINY = sys.float_info.min

#: Relative tolerance on the inertia checks, so that exactly planar bodies (Iyy = 2 Ixx, an
#: equality in the triangle inequality) and exact zeros pass despite decimal round-off.
INERTIA_RTOL = 1e-12


@dataclass(frozen=True)
class ValidRange:
    """An interval of a parameter's values, closed unless ``open_low``/``open_high``."""

    low: float
    high: float
    unit: str
    open_low: bool = False
    open_high: bool = False
    low_text: str | None = None
    high_text: str | None = None

    def __contains__(self, x: float) -> bool:
        above = x > self.low if self.open_low else x >= self.low
        below = x < self.high if self.open_high else x <= self.high
        return above and below

    def __str__(self) -> str:
        low = self.low_text or f"{self.low:g}"
        high = self.high_text or f"{self.high:g}"
        return f"{'(' if self.open_low else '['}{low}, {high}{')' if self.open_high else ']'} {self.unit}"


def _symmetric(limit: float, unit: str) -> ValidRange:
    return ValidRange(-limit, limit, unit)


_LENGTHS = ("c", "xB", "zB", "xH", "zH", "xG", "zG", "xS", "zS")
_DIVISORS = ("w", "rR", "rF")
_MASSES = ("mR", "mB", "mH", "mF", "mG", "mS")
_MOMENTS = tuple(f"I{b}{a}" for b in "RBHFGS" for a in ("xx", "yy", "zz"))
_PRODUCTS = tuple(f"I{b}xz" for b in "BHGS")

#: The valid range of every symbol (the G and S symbols of a split front frame included).
VALID: dict[str, ValidRange] = {
    **{k: _symmetric(MAX_LENGTH, "m") for k in _LENGTHS},
    **{k: ValidRange(MIN_DIVISOR, MAX_LENGTH, "m") for k in _DIVISORS},
    **{k: ValidRange(0.0, MAX_MAGNITUDE, "kg") for k in _MASSES},
    **{k: ValidRange(0.0, MAX_MAGNITUDE, "kg m^2") for k in _MOMENTS},
    **{k: _symmetric(MAX_MAGNITUDE, "kg m^2") for k in _PRODUCTS},
    # g > 0: K0 is the stiffness per unit gravity (Appendix A), and a bicycle without gravity has no
    # lean dynamics to ask about; zero would divide in linearize and verify.
    "g": ValidRange(0.0, MAX_MAGNITUDE, "m/s^2", open_low=True),
    "lam": ValidRange(-math.pi / 2, math.pi / 2, "rad", True, True, "-pi/2", "pi/2"),
}

#: The plausible range of the symbols that have one (a warning outside it).
PLAUSIBLE: dict[str, ValidRange] = {
    "w": ValidRange(0.3, 3.0, "m"), "c": _symmetric(1.0, "m"),
    "rR": ValidRange(0.05, 1.5, "m"), "rF": ValidRange(0.05, 1.5, "m"),
    **{k: _symmetric(5.0, "m") for k in ("xB", "zB", "xH", "zH")},
    "mR": ValidRange(0.0, 50.0, "kg"), "mF": ValidRange(0.0, 50.0, "kg"),
    "mH": ValidRange(0.0, 100.0, "kg"), "mB": ValidRange(0.0, 500.0, "kg"),
    "g": ValidRange(1.0, 25.0, "m/s^2"),
}


def as_double(key: str, value, source: str | None = None) -> float:
    """``value`` as a float, refused unless a real number that is a finite, zero or normal double."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ParameterError(f"parameter {key} = {value!r} is not a number", source=source, key=key, value=value)
    try:
        x = float(value)
    except OverflowError:
        raise ParameterError(f"parameter {key} = {value!r} is too large for a double (largest "
                             f"{sys.float_info.max:.4g})", source=source, key=key, value=value) from None
    if not math.isfinite(x):
        raise ParameterError(f"parameter {key} = {value!r} is not finite", source=source, key=key, value=value)
    if x != 0.0 and abs(x) < _TINY:
        raise ParameterError(f"parameter {key} = {value!r} is a subnormal double (nonzero magnitude below "
                             f"{_TINY:.4g}); it is not held to full precision", source=source, key=key, value=value)
    return x


def check_range(key: str, value: float, source: str | None = None) -> None:
    """Refuse ``value`` outside ``VALID[key]``, naming key, value and range."""
    valid = VALID[key]
    if value not in valid:
        raise ParameterError(f"parameter {key} = {value!r} {valid.unit} is outside its valid range {valid}",
                             source=source, key=key, value=value)


def plausibility_warnings(values: dict[str, float]) -> list[str]:
    """Messages for the values outside their plausible range (computed with all the same)."""
    messages = []
    for key, plausible in PLAUSIBLE.items():
        if key in values and values[key] not in plausible:
            messages.append(f"parameter {key} = {values[key]!r} {plausible.unit} is implausible for a bicycle "
                            f"(plausible range {plausible}); computing with it anyway")
    return messages


def planar_tensor(xx: float, xz: float, yy: float, zz: float) -> np.ndarray:
    """The inertia tensor of a laterally symmetric body, shape (3, 3), paper axes: ``xy = yz = 0``, and
    ``xz`` the tensor's own entry (as the paper's ``IBxz``)."""
    return np.array([[xx, 0.0, xz], [0.0, yy, 0.0], [xz, 0.0, zz]])


def _tensor(v: dict, body: str) -> tuple[np.ndarray, tuple[str, ...]]:
    if body in "RF":
        x, y = v[f"I{body}xx"], v[f"I{body}yy"]
        return np.diag([x, y, x]), (f"I{body}xx", f"I{body}yy")
    keys = tuple(f"I{body}{a}" for a in ("xx", "xz", "yy", "zz"))
    return planar_tensor(*(v[k] for k in keys)), keys


BODIES = {"R": "the rear wheel R", "B": "the rear frame B", "H": "the front frame H", "F": "the front wheel F"}


def check_inertia(v: dict, body: str, source: str | None = None) -> None:
    """Refuse an inertia tensor of ``body`` (R, B, H, F) that is not positive semi-definite."""
    tensor, keys = _tensor(v, body)
    scale = max(float(np.max(np.abs(tensor))), _TINY)
    eig = np.linalg.eigvalsh(tensor)
    if eig[0] < -INERTIA_RTOL * scale:
        shown = ", ".join(f"{k} = {v[k]!r}" for k in keys)
        raise ParameterError(
            f"inertia tensor of {BODIES[body]} is not positive semi-definite ({shown}; principal moments "
            f"{', '.join(f'{e:.6g}' for e in eig)} kg m^2)", source=source, key=keys[0], value=v[keys[0]])


def _margins(v: dict, body: str) -> list[tuple[float, dict[str, float], str]]:
    """The triangle-inequality margins of ``body`` that can be negative, each with its gradient
    with respect to the symbols and a description.  A margin is the sum of two principal
    moments minus the third."""
    if body in "RF":
        xx, yy = v[f"I{body}xx"], v[f"I{body}yy"]
        # diag(xx, yy, xx): yy <= 2 xx; xx <= xx + yy holds whenever yy >= 0.
        return [(2 * xx - yy, {f"I{body}xx": 2.0, f"I{body}yy": -1.0},
                 f"I{body}yy = {yy!r} exceeds 2 I{body}xx = {2 * xx!r}")]
    xx, xz, yy, zz = (v[f"I{body}{a}"] for a in ("xx", "xz", "yy", "zz"))
    # In-plane principal moments p+- = (xx + zz)/2 +- D/2 with D = sqrt((xx - zz)^2 + 4 xz^2).
    d = math.hypot(xx - zz, 2 * xz)
    out = [(xx + zz - yy, {f"I{body}xx": 1.0, f"I{body}zz": 1.0, f"I{body}yy": -1.0},
            f"I{body}yy = {yy!r} exceeds I{body}xx + I{body}zz = {xx + zz!r}")]
    gradient = {f"I{body}yy": 1.0}
    if d > 0:
        gradient.update({f"I{body}xx": -(xx - zz) / d, f"I{body}zz": (xx - zz) / d, f"I{body}xz": -4 * xz / d})
    out.append((yy - d, gradient, f"the larger in-plane principal moment {(xx + zz + d) / 2:.6g} exceeds the "
                                  f"smaller one plus I{body}yy, {(xx + zz - d) / 2 + yy:.6g}"))
    return out


def triangle_warnings(v: dict, body: str, uncertainties: dict[str, float] | None = None) -> list[str]:
    """Messages for ``body``'s principal moments breaking the triangle inequality, each with the
    margin and, when ``uncertainties`` covers the symbols involved, its standard deviation."""
    tensor, _ = _tensor(v, body)
    scale = max(float(np.max(np.abs(tensor))), _TINY)
    messages = []
    for margin, gradient, what in _margins(v, body):
        if margin >= -INERTIA_RTOL * scale:
            continue
        text = (f"inertia of {BODIES[body]} breaks the triangle inequality of the principal moments: {what}, "
                f"by {-margin:.4g} kg m^2")
        given = uncertainties or {}
        if all(k in given for k in gradient):
            sigma = math.sqrt(sum((g * given[k]) ** 2 for k, g in gradient.items()))
            if sigma > 0:
                ratio = -margin / sigma
                verdict = "within" if ratio <= 1.0 else "outside"
                text += (f"; the file's uncertainties of {', '.join(gradient)} give this margin a standard deviation "
                         f"of {sigma:.3g} kg m^2 (taken as independent), so the violation is {ratio:.3g} standard "
                         f"deviations, {verdict} the uncertainties")
            else:
                text += "; the file gives these values zero uncertainty"
        else:
            text += "; the file gives no uncertainties for these values"
        messages.append(text + "; computing with it anyway")
    return messages
