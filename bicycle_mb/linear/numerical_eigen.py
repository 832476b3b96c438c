"""Eigenvalues against speed of any assembled model, from its numerical lateral state matrices.

For a plain Whipple bicycle ``eig`` uses Appendix A (:mod:`bicycle_mb.linear.eigen`: the characteristic
quartic, named branches, the weave, capsize and double-root speeds).  A model with lateral extra
coordinates (:mod:`bicycle_mb.model.bodies`) has more eigenvalues than the quartic's and no Appendix A:
its eigenvalues at each speed are those of the lateral state matrix differentiated from the nonlinear
model (:func:`bicycle_mb.linear.state_matrix.lateral_state_matrix`).

Branches and names
------------------
The eigenvalues are followed along speed into continuous branches by
:func:`bicycle_mb.linear.branches.follow_branches`, as the quartic's are, and named by the coordinate
that dominates each mode (:func:`dominant_names`): at a naming speed (10 m/s, else the next of
:data:`~bicycle_mb.linear.branches.NAMING_SPEEDS`) each eigenvalue's eigenvector is read in its
coordinate part (every lateral coordinate is an angle in rad, so the components compare directly), and
the modes are distinct when

* exactly one complex pair is dominated by lean or steer: the **weave**;
* exactly one real eigenvalue is dominated by lean, **capsize**, and exactly one by steer,
  **castering**, the more negative and larger in size of the two (as on the Whipple bicycle);
* every other eigenvalue is dominated by an extra coordinate, and is named after it (a rider's
  ``upper_body`` mode: both eigenvalues of an overdamped hip, or a conjugate pair).

Where they are not distinct at any naming speed the branches are numbered but not named (``null``).
The weave speed (the weave branch's real part crosses zero from above), the capsize speed (the capsize
branch's from below) and the double-root speed (the weave's two real branches meet) are bisected to
:data:`SPEED_TOLERANCE` on the named branches; at each bisection speed the branch's eigenvalue is the
one nearest its value interpolated from the bracket's ends.

From all eigenvalues, named or not: the self-stable speed ranges (every real part negative) and the
speeds at which the largest real part crosses zero, each with the kind of the eigenvalue that crosses (a
complex pair, as the weave does, or a real one, as the capsize does), refined by bisection.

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
from .branches import follow_branches
from .state_matrix import lateral_state_matrix

__all__ = ["NumericalEigen", "numerical_eigenvalues", "dominant_names", "SPEED_TOLERANCE"]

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
        Per speed, by branch: column b is branch b, a continuous function of the speed.
    names : tuple of str or None
        Name of each branch (module docstring), all None if the modes are distinct at no naming speed.
    modes : ndarray, shape (n, 2k), object
        Name of each eigenvalue (its branch's, None where a conjugate pair joins branches of two names).
    naming_speed : float or None
        Speed (m/s) at which the branches were named.
    stable_range : list of (float, float)
        Speed intervals (m/s) in which every real part is negative.
    crossings : list of dict
        ``{"speed": m/s, "kind": "complex pair" | "real", "frequency": rad/s or None, "direction":
        "stabilizing" | "destabilizing"}``: where the largest real part crosses zero, with increasing speed.
    weave_speed, capsize_speed, double_root_speed : float or None
        Where the weave branch's real part crosses zero from above, the capsize branch's from below, and
        the weave's real branches meet (m/s, in the speeds' range; None where there is none or the
        branches are unnamed).
    weave_frequency : float or None
        Imaginary part of the weave eigenvalue at the weave speed (rad/s).
    """

    model: str
    coordinates: tuple
    speeds: np.ndarray
    eigenvalues: np.ndarray
    names: tuple
    modes: np.ndarray
    naming_speed: float | None
    stable_range: list
    crossings: list
    weave_speed: float | None = None
    capsize_speed: float | None = None
    double_root_speed: float | None = None
    weave_frequency: float | None = None

    @property
    def characteristic(self) -> "NumericalEigen":
        """Itself: it carries the characteristic speeds and stable ranges that
        :func:`bicycle_mb.figures.eigenvalues.draw_eigenvalues` reads from an ``EigenResult``'s
        ``characteristic``."""
        return self

    def mode(self, name: str) -> np.ndarray:
        """The eigenvalues (n, number of branches so named) of the branches named ``name``."""
        columns = [b for b, n in enumerate(self.names) if n == name]
        if not columns:
            raise KeyError(f"no branch is named {name!r}; the names are {self.names}")
        return self.eigenvalues[:, columns]

    def as_dict(self) -> dict:
        def opt(x):
            return None if x is None else float(x)

        return {"model": self.model, "method": "numerical", "coordinates": list(self.coordinates),
                "speeds": [float(v) for v in self.speeds],
                "eigenvalues": [[[float(z.real), float(z.imag)] for z in row] for row in self.eigenvalues],
                "modes": [list(row) for row in self.modes], "branches": list(range(len(self.names))),
                "names": list(self.names), "naming_speed": opt(self.naming_speed),
                "weave_speed": opt(self.weave_speed), "capsize_speed": opt(self.capsize_speed),
                "double_root_speed": opt(self.double_root_speed), "weave_frequency": opt(self.weave_frequency),
                "stable_range": [[float(a), float(b)] for a, b in self.stable_range], "crossings": self.crossings}


def _sorted(ev: np.ndarray) -> np.ndarray:
    return ev[np.lexsort((-ev.imag, -ev.real))]


class _Spectrum:
    """The state matrix and its eigenvalues at a speed, memoized (each differentiated once)."""

    def __init__(self, bicycle: Bicycle, mode: str):
        self.bicycle, self.mode = bicycle, mode
        self.coordinates = bicycle.parameters.lateral_coordinates
        self._matrices: dict[float, np.ndarray] = {}
        self._values: dict[float, np.ndarray] = {}

    def matrix(self, v: float) -> np.ndarray:
        v = float(v)
        if v not in self._matrices:
            self._matrices[v] = lateral_state_matrix(self.bicycle, speed=v, mode=self.mode).A
        return self._matrices[v]

    def values(self, v: float) -> np.ndarray:
        v = float(v)
        if v not in self._values:
            self._values[v] = _sorted(np.linalg.eigvals(self.matrix(v)))
        return self._values[v]

    def batch(self, speeds) -> np.ndarray:
        return np.array([self.values(v) for v in np.atleast_1d(speeds)])


def dominant_names(spectrum: _Spectrum):
    """The naming rule of the module docstring, as ``name_at`` of :func:`follow_branches`."""
    k = len(spectrum.coordinates)
    extra = spectrum.coordinates[2:]

    def name_at(v: float, eigs: np.ndarray):
        w, V = np.linalg.eig(spectrum.matrix(v))
        dominant = []
        for z in eigs:
            j = int(np.argmin(np.abs(w - z)))
            dominant.append(spectrum.coordinates[int(np.argmax(np.abs(V[:k, j])))])
        dominant = np.array(dominant, dtype=object)
        bicycle = np.isin(dominant, ("lean", "steer"))
        complex_ = eigs.imag != 0.0
        weave = np.flatnonzero(bicycle & complex_)
        capsize = np.flatnonzero((dominant == "lean") & ~complex_)
        castering = np.flatnonzero((dominant == "steer") & ~complex_)
        if not (len(weave) == 2 and eigs[weave[0]] == np.conj(eigs[weave[1]]) and len(capsize) == 1
                and len(castering) == 1):
            return None
        c, r = eigs[capsize[0]].real, eigs[castering[0]].real
        if not (r < 0.0 and abs(r) > abs(c)):
            return None
        weave = sorted(weave, key=lambda b: -eigs[b].imag)
        order = [*weave, capsize[0], castering[0]]
        names = ["weave", "weave", "capsize", "castering"]
        for name in extra:
            own = sorted(np.flatnonzero(dominant == name), key=lambda b: (-eigs[b].real, -eigs[b].imag))
            order += own
            names += [name] * len(own)
        if len(order) != len(eigs):
            return None
        return np.array(order), tuple(names)

    return name_at


def _bisect(spectrum: _Spectrum, a: float, b: float, za: complex, zb: complex, inside_a) -> float:
    """Bisect ``[a, b]`` to :data:`SPEED_TOLERANCE` on ``inside_a(z)`` (true at ``a``'s end, false at
    ``b``'s) of a branch with values ``za``, ``zb`` at the ends: at each speed its eigenvalue is the one
    nearest the value interpolated linearly from the bracket's ends."""
    while b - a > SPEED_TOLERANCE:
        mid = 0.5 * (a + b)
        z = _nearest(spectrum, mid, za + (zb - za) * (mid - a) / (b - a))
        if inside_a(z):
            a, za = mid, z
        else:
            b, zb = mid, z
    return 0.5 * (a + b)


def _nearest(spectrum: _Spectrum, v: float, guess: complex) -> complex:
    values = spectrum.values(v)
    return values[int(np.argmin(np.abs(values - guess)))]


def _branch_speeds(spectrum: _Spectrum, speeds: np.ndarray, values: np.ndarray, names: tuple) -> dict:
    """The weave, capsize and double-root speeds (the first of each in the range) and the weave frequency."""
    out = {"weave_speed": None, "capsize_speed": None, "double_root_speed": None, "weave_frequency": None}
    if "weave" not in names:
        return out
    order = np.argsort(speeds, kind="stable")
    v, z = speeds[order], values[order]
    weave, capsize = names.index("weave"), names.index("capsize")
    for i in range(len(v) - 1):
        a, b = float(v[i]), float(v[i + 1])
        if a == b:
            continue
        w0, w1 = z[i, weave], z[i + 1, weave]
        if out["weave_speed"] is None and w0.real > 0.0 >= w1.real:
            at = _bisect(spectrum, a, b, w0, w1, lambda x: x.real > 0.0)
            there = _nearest(spectrum, at, w0 + (w1 - w0) * (at - a) / (b - a))
            if there.imag != 0.0:  # the weave oscillation itself crosses, not a real branch of it
                out["weave_speed"], out["weave_frequency"] = at, float(abs(there.imag))
        if out["double_root_speed"] is None and w0.imag == 0.0 and w1.imag != 0.0:
            out["double_root_speed"] = _bisect(spectrum, a, b, w0, w1, lambda x: x.imag == 0.0)
        c0, c1 = z[i, capsize], z[i + 1, capsize]
        if out["capsize_speed"] is None and c0.real < 0.0 <= c1.real:
            at = _bisect(spectrum, a, b, c0, c1, lambda x: x.real < 0.0)
            if _nearest(spectrum, at, c0 + (c1 - c0) * (at - a) / (b - a)).imag == 0.0:
                out["capsize_speed"] = at  # (a real capsize eigenvalue crosses, not a pair it joined)
    return out


def numerical_eigenvalues(bicycle: Bicycle, speeds, *, mode: str = CONSTANT_SPEED) -> NumericalEigen:
    """The eigenvalues of ``bicycle``'s lateral state matrix at each of ``speeds`` (m/s, >= 0), followed
    into named branches, and the stable ranges, crossings and characteristic speeds between the lowest
    and highest speed (module docstring)."""
    speeds = np.asarray(speeds, dtype=float)
    if speeds.ndim != 1 or not len(speeds) or not np.all(np.isfinite(speeds)) or np.any(speeds < 0):
        raise ValueError(f"speeds must be finite and >= 0 (m/s), not {speeds!r}")
    spectrum = _Spectrum(bicycle, mode)
    followed = follow_branches(spectrum.batch, speeds, name_at=dominant_names(spectrum))
    grid = np.unique(speeds)

    def largest(v: float) -> complex:
        return spectrum.values(v)[0]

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
    return NumericalEigen(model=bicycle.name, coordinates=spectrum.coordinates, speeds=speeds,
                          eigenvalues=followed.eigenvalues, names=followed.names, modes=followed.modes,
                          naming_speed=followed.naming_speed, stable_range=stable, crossings=crossings,
                          **_branch_speeds(spectrum, speeds, followed.eigenvalues, followed.names))
