"""Eigenvalues of the linearized lean-steer equations, mode labels and characteristic speeds.

The linearized equations ``M q'' + v C1 q' + (g K0 + v**2 K2) q = 0`` (see
:mod:`bicycle_mb.linear.analytic`) have the characteristic polynomial

``p(s, v) = det(M s**2 + v C1 s + g K0 + v**2 K2) = sum_ij P[i, j] s**i v**j``,

a quartic in the eigenvalue ``s`` (1/s) whose coefficients are polynomials in the speed ``v``
(m/s).  :func:`characteristic_polynomial` builds ``P`` exactly from the matrix entries.  The
characteristic speeds of Meijaard et al. (2007) are zeros of polynomials derived from ``P``:

* capsize speed ``v_c``: ``p(0, v) = det(g K0 + v**2 K2) = 0``, a polynomial in ``v**2``,
  solved in closed form;
* weave speed ``v_w``: a pair of roots ``s = +-i w`` (``w > 0``), where the Hurwitz determinant
  ``a3 a2 a1 - a4 a1**2 - a0 a3**2`` of the quartic ``a4 s**4 + ... + a0`` changes sign;
  bracketed from a sweep of speeds (whose eigenvalues are computed only where the sweep can see a
  change, :mod:`bicycle_mb.linear.sweep`) and solved to full precision by
  :func:`bicycle_mb.linear.roots.refine_root` (bisection with false-position steps; scipy's brentq would
  do, but scipy.optimize alone takes longer to import than the light commands may take in all);
* double-root speed ``v_d``: ``p = dp/ds = 0``, solved by two-dimensional Newton iteration
  in ``(s, v)`` from the sweep's estimate.

Nothing here is specific to a bicycle's numbers: everything follows from ``M, C1, K0, K2, g``.

Branches and mode labels
------------------------
The four eigenvalues are continuous functions of v: :mod:`bicycle_mb.linear.branches` follows them along
speed and names each branch by what it is at high speed (weave: the complex pair; capsize: the
real root nearer zero; castering: the large negative one), withholding a name (``None``) where it
does not apply.  Results list the eigenvalues by branch, in the order of :data:`MODE_NAMES`.  On
the benchmark bicycles this is Table 3 of the paper's supplement: at ``v = 0`` its capsize and
castering eigenvalues are the negative roots ``-3.32`` and ``-5.70``, the positive two being the
(real) weave branches, which meet at the double-root speed v_d.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.polynomial import polynomial as npoly

from .analytic import LinearCoefficients
from .roots import refine_root as _refine
from ..errors import ParameterError
from .branches import MODE_NAMES, Branches, follow_branches, label_eigenvalues
from .horner import derivative_polynomials as _derivative_polynomials
from .horner import p_and_derivatives as _p_and_derivatives
from .horner import polyval as _polyval
from .sweep import COARSE_STEP, sparse_sweep

__all__ = [
    "MODE_NAMES",
    "CharacteristicSpeeds",
    "EigenResult",
    "characteristic_polynomial",
    "characteristic_speeds",
    "eigenvalues",
    "label_eigenvalues",
]

#: Default number of speeds of the sweep that brackets the characteristic speeds.
DEFAULT_SEARCH_POINTS = 1001

_EPS = np.finfo(float).eps


@dataclass(frozen=True)
class CharacteristicSpeeds:
    """Characteristic speeds of the linearized bicycle within a searched range of speeds.

    A speed that does not occur in the searched range is ``None`` (JSON ``null``).

    Attributes
    ----------
    weave_speed : float or None
        Lowest speed (m/s) in the range at which the complex weave pair crosses the imaginary
        axis (its real part changes sign).
    weave_frequency : float or None
        Imaginary part ``w`` (rad/s) of the weave pair ``+-i w`` at ``weave_speed``.
    capsize_speed : float or None
        Lowest speed (m/s) in the range at which the capsize eigenvalue crosses zero.
    double_root_speed : float or None
        Lowest speed (m/s) in the range at which two real roots merge into the complex weave
        pair.
    double_root : float or None
        The double root (1/s) at ``double_root_speed``.
    stable_range : list of [float, float]
        Speed intervals [start, stop] (m/s) in which every eigenvalue has a negative real part
        (self-stable).  An interval that reaches an end of the searched range is cut there.
    search_range : tuple of float
        The range (m/s) that was searched, ``(v_min, v_max)``.
    """

    weave_speed: float | None
    weave_frequency: float | None
    capsize_speed: float | None
    double_root_speed: float | None
    double_root: float | None
    stable_range: list[list[float]] = field(default_factory=list)
    search_range: tuple[float, float] = (0.0, 0.0)

    def as_dict(self) -> dict:
        """Plain-Python dict (floats, ``None``, lists) for JSON."""
        return {
            "weave_speed": self.weave_speed,
            "weave_frequency": self.weave_frequency,
            "capsize_speed": self.capsize_speed,
            "double_root_speed": self.double_root_speed,
            "double_root": self.double_root,
            "stable_range": [list(interval) for interval in self.stable_range],
            "search_range": list(self.search_range),
        }


@dataclass(frozen=True)
class EigenResult:
    """Eigenvalues of the linearized bicycle over a set of speeds, by branch.

    Attributes
    ----------
    speeds : ndarray, shape (n,)
        Forward speeds v (m/s), as given.
    eigenvalues : ndarray, shape (n, 4), complex
        Eigenvalues (1/s) per speed; column b is branch b, a continuous function of v (see
        :mod:`bicycle_mb.linear.branches`), named ``names[b]``.
    modes : ndarray, shape (n, 4), object
        Name of each eigenvalue ('weave', 'capsize', 'castering'), or ``None`` where its branch's
        name does not apply at that speed (it is in a complex pair with a branch of another name)
        or the branches could not be named.
    characteristic : CharacteristicSpeeds or None
        Characteristic speeds searched over ``[max(0, min(speeds)), max(speeds)]``, or ``None``
        if they were not requested.
    names : tuple of 4 str or None
        Name of each branch: :data:`MODE_NAMES`, or four ``None`` if the modes are distinct at no
        naming speed.
    naming_speed : float or None
        Speed (m/s) at which the branches were named, ``None`` if they were not.
    """

    speeds: np.ndarray
    eigenvalues: np.ndarray
    modes: np.ndarray
    characteristic: CharacteristicSpeeds | None = None
    names: tuple = MODE_NAMES
    naming_speed: float | None = None

    @property
    def branches(self) -> np.ndarray:
        """Branch number (0-3) of each eigenvalue, shape (n, 4): the columns are the branches."""
        return np.broadcast_to(np.arange(4), self.eigenvalues.shape)

    def mode(self, name: str) -> np.ndarray:
        """Eigenvalues of the branches named ``name``, shape (n, 2) for 'weave' and (n,) for the
        others, including the speeds at which the name does not apply (see ``modes``)."""
        if name not in MODE_NAMES:
            raise ValueError(f"unknown mode {name!r}; the modes are weave, capsize, castering")
        columns = [i for i, label in enumerate(self.names) if label == name]
        if not columns:
            raise ValueError(f"no branch is named {name!r}: the modes of this bicycle are not distinct at any "
                             f"naming speed (see bicycle_mb.linear.branches)")
        values = self.eigenvalues[:, columns]
        return values if len(columns) > 1 else values[:, 0]

    @property
    def stable(self) -> np.ndarray:
        """Boolean mask, shape (n,): all real parts negative at that speed."""
        return np.all(self.eigenvalues.real < 0, axis=1)

    def as_dict(self) -> dict:
        """Plain-Python dict for JSON: ``speeds``, ``eigenvalues`` (per speed, a list of
        ``[re, im]`` pairs, by branch), ``modes`` (names or ``None``), ``branches`` (the branch
        number of each eigenvalue), ``naming_speed`` and, if computed, the characteristic speeds."""
        out = {
            "speeds": [float(v) for v in self.speeds],
            "eigenvalues": [[[float(z.real), float(z.imag)] for z in row] for row in self.eigenvalues],
            "modes": [[None if m is None else str(m) for m in row] for row in self.modes],
            "branches": [[int(b) for b in row] for row in self.branches],
            "naming_speed": None if self.naming_speed is None else float(self.naming_speed),
        }
        if self.characteristic is not None:
            out.update(self.characteristic.as_dict())
        return out


# --------------------------------------------------------------------------------------------
# Characteristic polynomial


def _entry_polynomial(coeffs: LinearCoefficients, i: int, j: int) -> np.ndarray:
    """Entry (i, j) of ``M s^2 + v C1 s + g K0 + v^2 K2`` as coefficients E[a, b] of s^a v^b."""
    E = np.zeros((3, 3))
    E[2, 0] = coeffs.M[i, j]
    E[1, 1] = coeffs.C1[i, j]
    E[0, 0] = coeffs.g * coeffs.K0[i, j]
    E[0, 2] = coeffs.K2[i, j]
    return E


def _multiply_2d(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    out = np.zeros((A.shape[0] + B.shape[0] - 1, A.shape[1] + B.shape[1] - 1))
    for a in range(A.shape[0]):
        for b in range(A.shape[1]):
            if A[a, b] != 0.0:
                out[a:a + B.shape[0], b:b + B.shape[1]] += A[a, b] * B
    return out


def characteristic_polynomial(coeffs: LinearCoefficients) -> np.ndarray:
    """Coefficients of ``p(s, v) = det(M s^2 + v C1 s + g K0 + v^2 K2)``.

    Returns
    -------
    ndarray, shape (5, 5)
        ``P[i, j]`` multiplies ``s**i v**j`` (s in 1/s, v in m/s).  Built exactly from the
        matrix entries (each coefficient is a sum of products of two entries); ``P[i, j]`` is
        zero whenever ``i + j`` is odd.
    """
    E = {(i, j): _entry_polynomial(coeffs, i, j) for i in range(2) for j in range(2)}
    return _multiply_2d(E[0, 0], E[1, 1]) - _multiply_2d(E[0, 1], E[1, 0])


def _quartic_coefficients(P: np.ndarray) -> list[np.ndarray]:
    """``[a0, a1, a2, a3, a4]``, each a polynomial in v (increasing powers)."""
    return [P[i] for i in range(5)]


def _hurwitz_polynomial(P: np.ndarray) -> np.ndarray:
    """``a3 a2 a1 - a4 a1^2 - a0 a3^2`` as a polynomial in v (increasing powers).

    It vanishes where two roots of the quartic sum to zero: a pair ``+-i w`` (with
    ``a1 / a3 = w^2 > 0``) or a real pair ``+-r``.
    """
    a0, a1, a2, a3, a4 = _quartic_coefficients(P)
    mul = npoly.polymul
    return npoly.polysub(npoly.polysub(mul(mul(a3, a2), a1), mul(a4, mul(a1, a1))), mul(a0, mul(a3, a3)))


# --------------------------------------------------------------------------------------------
# Eigenvalues and labels


def _check_mass_matrix(coeffs: LinearCoefficients) -> None:
    """Raise ParameterError unless M is finite and invertible (the state matrix needs M^-1)."""
    matrices = (coeffs.M, coeffs.C1, coeffs.K0, coeffs.K2)
    if not all(np.all(np.isfinite(A)) for A in matrices) or not np.isfinite(coeffs.g):
        raise ParameterError("the linearized coefficients are not finite")
    if np.linalg.cond(coeffs.M) * _EPS >= 1.0:
        raise ParameterError(f"the mass matrix M = {coeffs.M.tolist()} kg m^2 of the linearized equations is "
                             f"singular: the model has no inertia in lean or in steer (e.g. a massless front "
                             f"assembly with zero trail), so it has no eigenvalues", key="M", value=coeffs.M.tolist())


def _follow(coeffs: LinearCoefficients, speeds: np.ndarray):
    """:func:`bicycle_mb.linear.branches.follow_branches` on the state matrices, all speeds at once."""
    return follow_branches(lambda v: np.linalg.eigvals(coeffs.state_matrix(np.asarray(v, dtype=float))), speeds)


def eigenvalues(coeffs: LinearCoefficients, speeds, *, characteristic: bool = True,
                search_points: int = DEFAULT_SEARCH_POINTS) -> EigenResult:
    """Eigenvalues by branch and mode labels at many speeds, in one batched eigenvalue computation
    (and a few more where the branches must be followed between the speeds or to the naming speed).

    Parameters
    ----------
    coeffs : LinearCoefficients
        The linearized equations.
    speeds : float or array_like, shape (n,)
        Forward speeds v (m/s), finite, in any order.
    characteristic : bool
        Also search the characteristic speeds over ``[max(0, min(speeds)), max(speeds)]``
        (see :func:`characteristic_speeds`); a few milliseconds.
    search_points : int
        Number of speeds of that search's sweep.

    Returns
    -------
    EigenResult

    Raises
    ------
    ParameterError
        If the mass matrix M is singular (no eigenvalue problem to solve).
    """
    _check_mass_matrix(coeffs)
    speeds = np.atleast_1d(np.asarray(speeds, dtype=float))
    if speeds.ndim != 1 or speeds.size == 0 or not np.all(np.isfinite(speeds)):
        raise ValueError("speeds must be a non-empty 1-D array of finite speeds (m/s)")
    found = followed = None
    if characteristic:  # the speeds are followed with the search's sweep, in one batch
        found, followed = _characteristic(coeffs, float(max(0.0, speeds.min())), float(speeds.max()),
                                          search_points, COARSE_STEP, speeds)
    if followed is None:
        followed = _follow(coeffs, speeds)
    return EigenResult(speeds=speeds, eigenvalues=followed.eigenvalues, modes=followed.modes, characteristic=found,
                       names=followed.names, naming_speed=followed.naming_speed)


# --------------------------------------------------------------------------------------------
# Characteristic speeds


def _capsize_candidates(P: np.ndarray, v_min: float, v_max: float) -> list[float]:
    """Speeds in [v_min, v_max], v >= 0, where ``det(g K0 + v^2 K2) = 0``, increasing.

    ``p(0, v) = d0 + d1 u + d2 u^2`` with ``u = v^2``; the roots are taken from the closed-form
    solution, in the cancellation-free form of the quadratic formula.
    """
    d0, d1, d2 = P[0, 0], P[0, 2], P[0, 4]
    roots: list[float] = []
    if d2 != 0.0:
        disc = d1 * d1 - 4.0 * d2 * d0
        if disc >= 0.0:
            q = -0.5 * (d1 + np.copysign(np.sqrt(disc), d1))
            roots = [q / d2] + ([d0 / q] if q != 0.0 else [])
    elif d1 != 0.0:
        roots = [-d0 / d1]
    speeds = sorted(float(np.sqrt(u)) for u in roots if u >= 0.0)
    return [v for v in speeds if v_min <= v <= v_max]


def _weave_crossings(P: np.ndarray, speeds: np.ndarray, weave: np.ndarray, weave_pair: np.ndarray,
                     hurwitz: list) -> list[tuple[float, float]]:
    """(speed, w) where the complex weave pair crosses the imaginary axis, increasing speed.

    ``weave`` (n,) is the weave branch with positive imaginary part, ``weave_pair`` (n,) whether
    the two weave branches are a complex pair there.  Brackets are sweep intervals in which the
    weave's real part changes sign while it is a complex pair at both ends; each is refined on
    the Hurwitz determinant, whose coefficients in v are ``hurwitz`` (:func:`_hurwitz_polynomial`).
    """
    a1, a3 = P[1].tolist(), P[3].tolist()
    negative = weave.real < 0.0
    crossings = []
    for i in np.flatnonzero((negative[:-1] != negative[1:]) & weave_pair[:-1] & weave_pair[1:]):
        v = _refine(lambda x: _polyval(hurwitz, x), float(speeds[i]), float(speeds[i + 1]))
        if v is None:
            continue
        a3_at_v = _polyval(a3, v)  # zero at v = 0 (a3 is odd in v), where a pair +-i w is no crossing
        if a3_at_v != 0.0 and (w2 := _polyval(a1, v) / a3_at_v) > 0.0:
            crossings.append((v, float(np.sqrt(w2))))
    return crossings


def _double_root(P: np.ndarray, coeffs: LinearCoefficients, v_lo: float, v_hi: float,
                 s_guess: float) -> tuple[float, float] | None:
    """Solve ``p = dp/ds = 0`` for (v, s) with v in [v_lo, v_hi] by Newton iteration.

    The Jacobian ``[[p_s, p_v], [p_ss, p_sv]]`` is regular at a simple double root
    (``p_s = 0`` there and ``p_v p_ss != 0``), so Newton converges quadratically.  If it
    leaves the bracket, the bracket is first narrowed by bisection on whether the weave pair
    is complex, then Newton is tried again.  The weave pair at a speed is the two eigenvalues
    nearest ``s_guess``: in the bracket they are apart from the other two (the branches were
    followed on the sweep with that separation).
    """
    def weave_pair(v):
        at = np.linalg.eigvals(coeffs.state_matrix(v))
        return at[np.argsort(np.abs(at - s_guess))[:2]]

    def newton(s, v):
        # Near the solution the steps fall to the rounding noise of p (a few ulps) and may
        # then alternate between neighbouring doubles: stop once they are that small, after
        # a few more steps, and keep the iterate with the smallest residual.
        best, best_residual, settled = None, np.inf, 0
        for _ in range(60):
            p, ps, pss, pv, psv = _p_and_derivatives(polynomials, s, v)
            residual = abs(p) + abs(ps)
            if residual < best_residual:
                best, best_residual = (v, s), residual
            det = ps * psv - pv * pss
            if det == 0.0 or not np.isfinite(det):
                break
            ds = -(psv * p - pv * ps) / det
            dv = -(-pss * p + ps * ps) / det
            s, v = s + ds, v + dv
            if abs(ds) <= 64 * _EPS * abs(s) and abs(dv) <= 64 * _EPS * abs(v):
                settled += 1
                if settled == 4:
                    return best
        return None

    polynomials = _derivative_polynomials(P)
    s_guess = float(s_guess)
    width = v_hi - v_lo
    found = newton(s_guess, 0.5 * (v_lo + v_hi))
    if found is not None and v_lo - 1e-9 * width <= found[0] <= v_hi + 1e-9 * width:
        return float(found[0]), float(found[1])
    lo, hi = v_lo, v_hi
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if np.any(weave_pair(mid).imag != 0.0):
            hi = mid
        else:
            lo = mid
    found = newton(float(weave_pair(hi)[0].real), 0.5 * (lo + hi))
    if found is not None and v_lo <= found[0] <= v_hi:
        return float(found[0]), float(found[1])
    return None


def _stable_intervals(P: np.ndarray, coeffs: LinearCoefficients, speeds: np.ndarray, eigs: np.ndarray,
                      capsize_roots: list[float], weave_roots: list[float], hurwitz: list) -> list[list[float]]:
    """Intervals of speeds with all real parts negative, ends refined by root finding."""
    max_real = eigs.real.max(axis=1)
    stable = max_real < 0.0
    if not stable.any():
        return []
    a0 = P[0].tolist()

    def boundary(i: int) -> float:
        lo, hi = float(speeds[i]), float(speeds[i + 1])
        j = i if not stable[i] else i + 1  # the unstable sample: which eigenvalue is to blame
        col = int(np.argmax(eigs[j].real))
        crossing_is_real = eigs[i, col].imag == 0.0 and eigs[i + 1, col].imag == 0.0
        # Prefer the values already found, so that the range ends equal v_c, v_w exactly.
        known = capsize_roots if crossing_is_real else weave_roots
        inside = [v for v in known if lo <= v <= hi]
        if len(inside) == 1:
            return inside[0]
        f = (lambda x: _polyval(a0, x)) if crossing_is_real else (lambda x: _polyval(hurwitz, x))
        v = _refine(f, lo, hi)
        if v is None:  # fall back on the largest real part itself (continuous in v)
            v = _refine(lambda x: float(np.linalg.eigvals(coeffs.state_matrix(x)).real.max()), lo, hi)
        return v if v is not None else 0.5 * (lo + hi)

    intervals = []
    start = float(speeds[0]) if stable[0] else None
    for i in np.flatnonzero(stable[:-1] != stable[1:]):
        v = boundary(int(i))
        if stable[i + 1]:
            start = v
        else:
            intervals.append([start, v])
            start = None
    if start is not None:
        intervals.append([start, float(speeds[-1])])
    return intervals


def characteristic_speeds(coeffs: LinearCoefficients, v_min: float = 0.0, v_max: float = 10.0,
                          n: int = DEFAULT_SEARCH_POINTS, *, coarse_step: int = COARSE_STEP) -> CharacteristicSpeeds:
    """Weave, capsize and double-root speeds and the self-stable range, in [v_min, v_max].

    A sweep of ``n`` equally spaced speeds brackets each event; each is then solved to full
    double precision from the characteristic polynomial (see the module docstring).  Speeds
    are searched for ``v >= 0`` only.  A speed that does not occur in the searched range is
    ``None``; so are all of them if the range is empty.  Events closer together than the
    sweep's spacing ``(v_max - v_min) / (n - 1)`` can be missed: increase ``n``.  The weave and
    capsize events are those of the branches so named (:mod:`bicycle_mb.linear.branches`): on a
    bicycle whose branches cannot be named the weave, capsize and double-root speeds are ``None``.

    Parameters
    ----------
    coeffs : LinearCoefficients
    v_min, v_max : float
        Searched speed range (m/s).
    n : int
        Number of speeds in the sweep (>= 2).
    coarse_step : int
        The eigenvalues are computed at every ``coarse_step``-th sweep speed and at every sweep speed
        where something may change (:mod:`bicycle_mb.linear.sweep`); 1 computes them at every sweep
        speed (the dense sweep, the same result, slower).

    Returns
    -------
    CharacteristicSpeeds

    Raises
    ------
    ParameterError
        If the mass matrix M is singular.
    """
    _check_mass_matrix(coeffs)
    return _characteristic(coeffs, v_min, v_max, n, coarse_step, np.empty(0))[0]


def _characteristic(coeffs: LinearCoefficients, v_min: float, v_max: float, n: int, coarse_step: int,
                    also: np.ndarray) -> tuple[CharacteristicSpeeds, Branches | None]:
    """:func:`characteristic_speeds`, and the branches at the speeds ``also`` (m/s, shape (k,)) followed
    with its sweep (None if the range is empty: there is no sweep)."""
    v_min = max(0.0, float(v_min))
    v_max = float(v_max)
    if not v_max > v_min:
        return CharacteristicSpeeds(None, None, None, None, None, [], (v_min, max(v_min, v_max))), None
    speeds = np.linspace(v_min, v_max, max(int(n), 2))
    P = characteristic_polynomial(coeffs)
    candidates = _capsize_candidates(P, v_min, v_max)
    eigs, modes, extra = sparse_sweep(lambda v: _follow(coeffs, v), P, speeds,
                                      np.concatenate([candidates, also]), step=coarse_step)
    at_candidates = extra.eigenvalues[:len(candidates)]
    named = extra.names == MODE_NAMES  # otherwise no speed is the weave's or capsize's

    # Capsize: roots of det(g K0 + v^2 K2) at which the capsize eigenvalue is the zero one.
    capsize = MODE_NAMES.index("capsize")
    capsize_roots = [v for v, at in zip(candidates, at_candidates)
                     if named and int(np.argmin(np.abs(at))) == capsize]
    capsize_speed = capsize_roots[0] if capsize_roots else None

    # Where the two weave branches are a complex pair (the weave's name applies to both).
    weave_pair = (modes[:, 0] == "weave") & (eigs[:, 0].imag != 0.0) if named else np.zeros(speeds.size, bool)
    hurwitz = _hurwitz_polynomial(P).tolist()  # coefficients in v, for both root findings below
    crossings = _weave_crossings(P, speeds, eigs[:, 0], weave_pair, hurwitz)
    weave_speed, weave_frequency = crossings[0] if crossings else (None, None)

    double_root_speed = double_root = None
    births = np.flatnonzero(~weave_pair[:-1] & weave_pair[1:] & np.all(eigs[:-1, :2].imag == 0.0, axis=1))
    if births.size:
        i = int(births[0])
        # Mean of the two real weave branches before, real part of the pair after.
        s_guess = 0.25 * (eigs[i, 0].real + eigs[i, 1].real) + 0.5 * eigs[i + 1, 0].real
        found = _double_root(P, coeffs, float(speeds[i]), float(speeds[i + 1]), float(s_guess))
        if found is not None:
            double_root_speed, double_root = found

    stable_range = _stable_intervals(P, coeffs, speeds, eigs, capsize_roots, [v for v, _ in crossings], hurwitz)
    k = len(candidates)
    at_also = Branches(speeds=also, eigenvalues=extra.eigenvalues[k:], names=extra.names, modes=extra.modes[k:],
                       naming_speed=extra.naming_speed)
    return CharacteristicSpeeds(
        weave_speed=weave_speed,
        weave_frequency=weave_frequency,
        capsize_speed=capsize_speed,
        double_root_speed=double_root_speed,
        double_root=double_root,
        stable_range=stable_range,
        search_range=(v_min, v_max),
    ), at_also
