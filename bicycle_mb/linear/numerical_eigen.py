"""Eigenvalues against speed of any assembled model, from its numerical lateral state matrices.

For a plain Whipple bicycle ``eig`` uses Appendix A (:mod:`bicycle_mb.linear.eigen`: the characteristic
quartic, named branches, the weave, capsize and double-root speeds).  A model with lateral extra
coordinates (:mod:`bicycle_mb.model.bodies`) has more eigenvalues than the quartic's and no Appendix A:
its eigenvalues at each speed are those of the lateral state matrix differentiated from the nonlinear
model (:func:`bicycle_mb.linear.state_matrix.lateral_state_matrix`), listed by decreasing real part.
From all of them: the self-stable speed ranges (every real part negative) and the speeds at which the
largest real part crosses zero, each with the kind of the eigenvalue that crosses (a complex pair, as
the weave does, or a real one, as the capsize does), refined by bisection on the numerical matrix to
:data:`SPEED_TOLERANCE`.

The eigenvalues carry the state matrix's error bound: a first-order perturbation bound of each would be
``|A_bound| kappa``; the matrices' bounds are about 1e-12 of their entries, so the eigenvalues (and the
crossing speeds, through the real part's slope) are good to about 1e-10 relative where they are not
defective.  The JSON says ``"method": "numerical"``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model.dynamics import CONSTANT_SPEED, Bicycle
from .state_matrix import lateral_state_matrix

__all__ = ["NumericalEigen", "numerical_eigenvalues", "SPEED_TOLERANCE"]

#: Width (m/s) to which a crossing speed is bisected.
SPEED_TOLERANCE = 1e-9


@dataclass(frozen=True)
class NumericalEigen:
    """Eigenvalues of a model's lateral state matrix over speeds.

    Attributes
    ----------
    model : str
    coordinates : tuple of str
        The lateral coordinates (the state is these and their rates).
    speeds : ndarray, shape (n,)
    eigenvalues : ndarray, shape (n, 2k), complex
        Per speed, by decreasing real part (then decreasing imaginary part).
    stable_range : list of (float, float)
        Speed intervals (m/s) in which every real part is negative.
    crossings : list of dict
        ``{"speed": m/s, "kind": "complex pair" | "real", "frequency": rad/s or None, "direction":
        "stabilizing" | "destabilizing"}``: where the largest real part crosses zero, with increasing speed.
    """

    model: str
    coordinates: tuple
    speeds: np.ndarray
    eigenvalues: np.ndarray
    stable_range: list
    crossings: list

    def as_dict(self) -> dict:
        return {"model": self.model, "method": "numerical", "coordinates": list(self.coordinates),
                "speeds": [float(v) for v in self.speeds],
                "eigenvalues": [[[float(z.real), float(z.imag)] for z in row] for row in self.eigenvalues],
                "stable_range": [[float(a), float(b)] for a, b in self.stable_range], "crossings": self.crossings}


def _sorted(ev: np.ndarray) -> np.ndarray:
    return ev[np.lexsort((-ev.imag, -ev.real))]


def numerical_eigenvalues(bicycle: Bicycle, speeds, *, mode: str = CONSTANT_SPEED) -> NumericalEigen:
    """The eigenvalues of ``bicycle``'s lateral state matrix at each of ``speeds`` (m/s, >= 0), and the
    stable ranges and crossings between the lowest and highest speed (module docstring)."""
    speeds = np.asarray(speeds, dtype=float)
    if speeds.ndim != 1 or not len(speeds) or not np.all(np.isfinite(speeds)) or np.any(speeds < 0):
        raise ValueError(f"speeds must be finite and >= 0 (m/s), not {speeds!r}")

    def eig(v: float) -> np.ndarray:
        return _sorted(lateral_state_matrix(bicycle, speed=float(v), mode=mode).eigenvalues())

    values = np.array([eig(v) for v in speeds])
    grid = np.unique(speeds)
    top = {float(v): values[list(speeds).index(v)][0] for v in grid}

    def largest(v: float) -> complex:
        return top[v] if v in top else eig(v)[0]

    crossings, edges = [], []
    for a, b in zip(grid[:-1], grid[1:]):
        ra, rb = largest(float(a)).real, largest(float(b)).real
        if (ra < 0) == (rb < 0):
            continue
        lo, hi = float(a), float(b)
        while hi - lo > SPEED_TOLERANCE:
            mid = 0.5 * (lo + hi)
            if (largest(mid).real < 0) == (ra < 0):
                lo = mid
            else:
                hi = mid
        at = 0.5 * (lo + hi)
        z = largest(at)
        crossings.append({"speed": at, "kind": "complex pair" if abs(z.imag) > 0 else "real",
                          "frequency": abs(float(z.imag)) if z.imag else None,
                          "direction": "stabilizing" if ra >= 0 else "destabilizing"})
        edges.append(at)
    stable, start = [], (float(grid[0]) if largest(float(grid[0])).real < 0 else None)
    for c, at in zip(crossings, edges):
        if c["direction"] == "stabilizing":
            start = at
        elif start is not None:
            stable.append((start, at))
            start = None
    if start is not None:
        stable.append((start, float(grid[-1])))
    return NumericalEigen(model=bicycle.name, coordinates=bicycle.parameters.lateral_coordinates, speeds=speeds,
                          eigenvalues=values, stable_range=stable, crossings=crossings)
