"""Random valid bicycles: seeded perturbations of a parameter set (by default Table 1).

For checks that must hold on every bicycle, not only the benchmark (the linearizer's error bound,
for one): each draw is a :class:`~bicycle_mb.model.parameters.BicycleParameters` that passes
:func:`~bicycle_mb.model.parameters.validate`, built from a ``numpy.random.Generator`` so that the same seed
gives the same bicycles.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ParameterError
from .parameters import BicycleParameters, benchmark_parameters

__all__ = ["random_parameters"]

#: Parameters scaled by a log-uniform factor: lengths (signed ones keep their sign), masses, gravity.
_SCALED = ("w", "c", "g", "rR", "mR", "xB", "zB", "mB", "xH", "zH", "mH", "rF", "mF")
#: Draws before giving up.  The inertias are valid by construction (see :func:`_draw`), so a redraw is
#: only a guard against rounding at the triangle inequality's edge.
_MAX_DRAWS = 100


def random_parameters(rng: np.random.Generator, *, spread: float = 0.3, base: BicycleParameters | None = None,
                      name: str = "random") -> BicycleParameters:
    """A random valid bicycle near ``base``.

    Each length, mass and ``g`` is multiplied by ``exp(spread * U(-1, 1))`` (signs kept); the steer
    axis tilt moves by ``spread / 2 * U(-1, 1)`` rad.  The inertias are perturbed through each body's
    second moments of mass ``S = (tr I / 2) 1 - I`` (``S_yy`` its lateral spread, ``S_xx``, ``S_zz``
    in the plane), which are positive semi-definite exactly when ``I`` is positive semi-definite and
    obeys the triangle inequality: their principal values are scaled like the masses and, for the
    frames, their principal axes turned about y by ``spread * U(-1, 1)`` rad; ``I = tr(S) 1 - S`` is
    then valid by construction (a wheel stays a symmetric disc: its two in-plane moments are scaled
    together).

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of the draws (seed it).
    spread : float
        Size of the perturbation (0: ``base`` itself), at most 1.
    base : BicycleParameters, optional
        The bicycle perturbed; default Table 1 of Meijaard et al. (2007).
    name : str
        Name of the returned parameter set.

    Returns
    -------
    BicycleParameters
    """
    if not 0.0 <= spread <= 1.0:
        raise ValueError(f"spread = {spread!r} must be in [0, 1]")
    base = base or benchmark_parameters()
    b = base.as_dict()
    for _ in range(_MAX_DRAWS):
        values = _draw(rng, b, spread)
        try:
            return BicycleParameters(**values, name=name, source=f"random_parameters(spread={spread:g})",
                                     description=f"random perturbation of {base.name}")
        except ParameterError:
            continue
    raise ParameterError(f"no valid bicycle in {_MAX_DRAWS} draws at spread {spread!r} around {base.name}")


def _draw(rng: np.random.Generator, b: dict, spread: float) -> dict:
    """One draw of the 26 parameters around ``b`` (valid up to rounding)."""
    def factor():
        return math.exp(spread * rng.uniform(-1.0, 1.0))

    values = dict(b)
    for key in _SCALED:
        values[key] = b[key] * factor()
    values["lam"] = b["lam"] + 0.5 * spread * rng.uniform(-1.0, 1.0)
    for body in ("B", "H"):
        I = np.array([[b[f"I{body}xx"], 0.0, b[f"I{body}xz"]], [0.0, b[f"I{body}yy"], 0.0],
                      [b[f"I{body}xz"], 0.0, b[f"I{body}zz"]]])
        S = 0.5 * np.trace(I) * np.eye(3) - I
        moments, axes = np.linalg.eigh(S[np.ix_([0, 2], [0, 2])])
        turn = spread * rng.uniform(-1.0, 1.0)
        c, s = math.cos(turn), math.sin(turn)
        axes = np.array([[c, -s], [s, c]]) @ axes
        S[np.ix_([0, 2], [0, 2])] = axes @ np.diag(np.maximum(moments, 0.0) * [factor(), factor()]) @ axes.T
        S[1, 1] = max(S[1, 1], 0.0) * factor()
        I = np.trace(S) * np.eye(3) - S
        values.update({f"I{body}xx": float(I[0, 0]), f"I{body}xz": float(I[0, 2]), f"I{body}zz": float(I[2, 2]),
                       f"I{body}yy": float(I[1, 1])})
    for wheel in ("R", "F"):
        radial = 0.5 * b[f"I{wheel}yy"] * factor()  # S_xx = S_zz
        lateral = max(b[f"I{wheel}xx"] - 0.5 * b[f"I{wheel}yy"], 0.0) * factor()  # S_yy
        values[f"I{wheel}xx"], values[f"I{wheel}yy"] = radial + lateral, 2.0 * radial
    return values
