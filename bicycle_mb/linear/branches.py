"""Eigenvalue branches along speed: which eigenvalue continues which, and what each is called.

The eigenvalues of the lean-steer equations are the roots of the quartic
``p(s, v) = det(M s**2 + v C1 s + g K0 + v**2 K2)``, whose leading coefficient ``det M`` does not
depend on the speed v (m/s).  They are therefore continuous functions of v: four *branches*.
Sorting the eigenvalues of each speed by value does not follow them (on the Fisher bicycle at
0.4 m/s such a sort calls the stable complex pair the weave and the two unstable real roots
capsize and castering).  This module follows them.

Following
---------
The speeds are sorted.  Between neighbouring speeds, the eigenvalues at one are matched to those
at the other by the permutation of least total squared distance (all 24 are tried, for every
interval at once; for more eigenvalues than six, the Hungarian method).  The match is accepted when each eigenvalue moved by at most
:data:`MATCH_FRACTION` of its distance to every other eigenvalue, at either end, its *partner*
excepted (below); otherwise the interval is halved and each half matched, up to
:data:`MAX_BISECTIONS` times.  Speeds may so come in any order and with any spacing: a coarse
grid is refined where it must be, and the branches at a speed do not depend on the other speeds
asked for.

Where two real eigenvalues meet and become a complex pair (at a double root, such as the weave's
at the double-root speed v_d), or a pair splits into two real ones, continuity cannot tell which
of the two is which: both choices are continuous.  Such partners (at each end of an interval each
the other's nearest eigenvalue, and both real or complex conjugates) are resolved by one
convention: the larger real one continues as the one with positive imaginary part.  So two real
partners keep their order and two conjugate ones their half-planes, whatever the sampling.

Names
-----
A branch is named by what it is at high speed, where the modes are distinct: exactly one complex
pair, the weave, and two real eigenvalues of which the more negative is also the larger in size,
castering, and the other, nearer zero, capsize.  The naming speed is the first of
:data:`NAMING_SPEEDS` at which the modes are distinct; the branches are followed there from the
requested speeds (beyond the requested range if need be), so that a name never depends on the
range asked for.  The branches are numbered as their names are ordered in :data:`MODE_NAMES`:
0 the weave eigenvalue with positive imaginary part at the naming speed, 1 the other, 2 capsize,
3 castering.

A name is withheld (``None``, JSON ``null``) rather than guessed:

* at every speed, if the modes are distinct at none of the naming speeds (the branches are then
  numbered in the order of :func:`label_eigenvalues` at the first naming speed);
* at a speed where a branch and a branch of another name are a complex pair: such an oscillation
  (the capsize and castering branches of the Crescendo, Fisher and Pista bicycles below about
  2.5 m/s, alone or beside the complex weave) is neither capsize nor castering.

Below such a pair its two real branches keep their names by the convention above: the larger one,
nearer zero on those bicycles, is capsize, as in Table 3 of the paper's supplement at v = 0.
"""

from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass

import numpy as np

__all__ = [
    "MATCH_FRACTION",
    "MAX_BISECTIONS",
    "MAX_ENUMERATED",
    "MAX_REFINED",
    "MODE_NAMES",
    "NAMING_SPEEDS",
    "Branches",
    "follow_branches",
    "label_eigenvalues",
    "modes_distinct",
    "whipple_names",
]

#: Name of each branch, in branch order.
MODE_NAMES: tuple[str, str, str, str] = ("weave", "weave", "capsize", "castering")

#: Speeds (m/s) tried in turn for naming the branches: 10 m/s is the top of the paper's figure 3.
NAMING_SPEEDS: tuple[float, ...] = (10.0, 20.0, 40.0, 80.0, 160.0)

#: A match between neighbouring speeds is accepted when each eigenvalue moved by at most this
#: fraction of its distance to every other eigenvalue (its partner excepted) at either end.  Below
#: one half the match is the only one in which every eigenvalue moved least; a quarter leaves room
#: for branches that curve between the samples.
MATCH_FRACTION = 0.25

#: At most this many halvings of an interval whose match is not accepted (the last interval is
#: then 2**-40 of the first); beyond them the least-distance match is kept.
MAX_BISECTIONS = 40
#: At most this many intervals are halved at one level.  Near a branch event only one half of a
#: halved interval stays unaccepted, so their number stays that of the events; on a degenerate
#: spectrum (every match failing at every level, as with inertias of 1e28 kg m^2) both halves would
#: be, doubling the intervals at each of the 40 levels until the memory runs out.  Past the budget the
#: least-distance match is kept, as past MAX_BISECTIONS.
MAX_REFINED = 4096



def _ids(n: int) -> np.ndarray:
    return np.arange(n)


@dataclass(frozen=True)
class Branches:
    """The eigenvalue branches at a set of speeds (four for the lean-steer quartic).

    Attributes
    ----------
    speeds : ndarray, shape (n,)
        The speeds v (m/s), as given (any order, repeats allowed).
    eigenvalues : ndarray, shape (n, k), complex
        Eigenvalues (1/s); column b is branch b, a continuous function of v.
    names : tuple of k str or None
        Name of each branch (:data:`MODE_NAMES` for the quartic), or k ``None`` if no naming speed
        has distinct modes.
    modes : ndarray, shape (n, k), object
        Name of each eigenvalue at each speed: the branch's name, or ``None`` where it does not
        apply (see the module docstring).
    naming_speed : float or None
        The speed (m/s) at which the branches were named, ``None`` if they were not.
    """

    speeds: np.ndarray
    eigenvalues: np.ndarray
    names: tuple
    modes: np.ndarray
    naming_speed: float | None


def label_eigenvalues(eigs: np.ndarray) -> np.ndarray:
    """Sort the eigenvalues of each speed by value: complex ones first, then by decreasing real
    part, then by decreasing imaginary part.

    This is the order of :data:`MODE_NAMES` wherever the modes are distinct; elsewhere it is only
    an order (the branches come from :func:`follow_branches`).

    Parameters
    ----------
    eigs : ndarray, shape (..., 4), complex
        Eigenvalues (1/s) of the lean-steer state matrix, any order.

    Returns
    -------
    ndarray, shape (..., 4), complex
        The same eigenvalues, sorted.
    """
    eigs = np.asarray(eigs, dtype=complex)
    return np.take_along_axis(eigs, _label_order(eigs), axis=-1)


def _label_order(eigs: np.ndarray) -> np.ndarray:
    is_real = (eigs.imag == 0.0).astype(int)
    return np.lexsort((-eigs.imag, -eigs.real, is_real), axis=-1)  # the last key is the primary one


def modes_distinct(eigs: np.ndarray) -> bool:
    """Whether four eigenvalues (1/s, any order) have distinct modes: one complex pair and two
    real ones, the more negative of which is the larger in size."""
    z = label_eigenvalues(eigs)
    return bool(z[0].imag > 0.0 and z[1] == np.conj(z[0]) and z[2].imag == 0.0 and z[3].imag == 0.0
                and z[3].real < 0.0 and abs(z[3].real) > abs(z[2].real))


# The matching works on eigenvalues stored by column, shape (k, m) for m intervals, so that the
# long axis is the inner one.


def _squared_distances(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """``|X[i, r] - Y[j, r]|**2``, shape (k, k, m), in real arithmetic."""
    re = X.real[:, None, :] - Y.real[None, :, :]
    im = X.imag[:, None, :] - Y.imag[None, :, :]
    return re * re + im * im


def _partners(Z: np.ndarray):
    """Squared distances ``d[i, j, r] = |Z[i, r] - Z[j, r]|**2`` (infinite for i = j), each
    eigenvalue's nearest other one, and whether the two are partners: each the other's nearest,
    and both real or complex conjugates."""
    ids = _ids(Z.shape[0])
    d = _squared_distances(Z, Z)
    d[ids, ids] = np.inf
    nearest = np.argmin(d, axis=1)
    mutual = np.take_along_axis(nearest, nearest, axis=0) == ids[:, None]
    other = np.take_along_axis(Z, nearest, axis=0)
    real = Z.imag == 0.0
    both_real = real & (other.imag == 0.0)
    conjugate = ~real & (other.real == Z.real) & (other.imag == -Z.imag)
    return d, nearest, mutual & (both_real | conjugate)


def _upper(Z: np.ndarray, partner: np.ndarray) -> np.ndarray:
    """Whether each eigenvalue is the upper one of its partner pair: positive imaginary part, or
    the larger real one; of two equal real ones (a double root sampled exactly) the first."""
    other = np.take_along_axis(Z.real, partner, axis=0)
    larger = (Z.real > other) | ((Z.real == other) & (_ids(Z.shape[0])[:, None] < partner))
    return np.where(Z.imag != 0.0, Z.imag > 0.0, larger)


#: Up to this many eigenvalues every permutation is tried, for all intervals at once (720 for six); beyond
#: it the Hungarian method of :func:`scipy.optimize.linear_sum_assignment` runs per interval (the same
#: least total, exact; scipy.optimize is then loaded, which the quartic's commands never need).
MAX_ENUMERATED = 6


@functools.cache
def _permutation_tables(k: int) -> tuple[np.ndarray, np.ndarray]:
    """Every permutation of k (p, k), and ``select[k i + j, p] = 1`` where permutation p sends i to j."""
    perms = np.array(list(itertools.permutations(range(k))))
    select = np.zeros((k * k, len(perms)))
    select[k * np.arange(k) + perms, np.arange(len(perms))[:, None]] = 1.0
    return perms, select


def _least_distance_permutations(costs: np.ndarray) -> np.ndarray:
    """For each interval r, the permutation ``perm[:, r]`` minimizing ``sum_i costs[i, perm[i, r], r]``."""
    k, _, m = costs.shape
    if k <= MAX_ENUMERATED:
        perms, select = _permutation_tables(k)
        return perms.T[:, np.argmin(select.T @ costs.reshape(k * k, m), axis=0)]
    from scipy.optimize import linear_sum_assignment

    perm = np.empty((k, m), dtype=int)
    for r in range(m):
        perm[:, r] = linear_sum_assignment(costs[:, :, r])[1]
    return perm


def _match(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Match the eigenvalues at m intervals' starts ``A`` to those at their ends ``B`` (both (k, m)).

    Returns ``perm`` (k, m), eigenvalue ``A[i, r]`` continuing as ``B[perm[i, r], r]``, and
    ``accepted`` (m,).  The match is the permutation of least total squared distance
    (:func:`_least_distance_permutations`).
    """
    ids = _ids(A.shape[0])
    perm = _least_distance_permutations(_squared_distances(A, B))
    end = np.take_along_axis(B, perm, axis=0)
    d_start, nearest, partners_start = _partners(A)
    d_end, nearest_end, partners_end = _partners(end)
    partners = partners_start & partners_end & (nearest == nearest_end)
    # The convention for partners: larger real <-> positive imaginary part (both ends alike).
    key_start, key_end = _upper(A, nearest), _upper(end, nearest)
    i, r = np.nonzero(partners & (ids[:, None] < nearest) & (key_start != key_end))
    if i.size:
        j = nearest[i, r]
        perm[i, r], perm[j, r] = perm[j, r], perm[i, r]
        end = np.take_along_axis(B, perm, axis=0)
    # Separation from every other eigenvalue, the partner excepted, at both ends (squared).
    i, r = np.nonzero(partners)
    d_start[i, nearest[i, r], r] = np.inf
    d_end[i, nearest[i, r], r] = np.inf
    separation = np.minimum(d_start.min(axis=1), d_end.min(axis=1))
    moved = (end.real - A.real) ** 2 + (end.imag - A.imag) ** 2
    return perm, np.all(moved <= MATCH_FRACTION**2 * separation, axis=0)


def _link(eig_fn, va: np.ndarray, vb: np.ndarray, A: np.ndarray, B: np.ndarray, depth: int = 0) -> np.ndarray:
    """Permutations (k, m) continuing the eigenvalues ``A`` (k, m) at speeds ``va`` (m,) into ``B``
    at ``vb``, halving the intervals whose match is not accepted (see the module docstring)."""
    perm, accepted = _match(A, B)
    if depth >= MAX_BISECTIONS:
        return perm
    mid = 0.5 * (va + vb)
    bad = np.flatnonzero(~accepted & (mid != va) & (mid != vb))
    if 0 < bad.size <= MAX_REFINED:
        k = bad.size
        values = eig_fn(mid[bad])
        halves = _link(eig_fn, np.concatenate([va[bad], mid[bad]]), np.concatenate([mid[bad], vb[bad]]),
                       np.concatenate([A[:, bad], values], axis=1), np.concatenate([values, B[:, bad]], axis=1),
                       depth + 1)
        perm[:, bad] = np.take_along_axis(halves[:, k:], halves[:, :k], axis=0)
    return perm


def _link_neighbours(eig_fn, speeds: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Permutations (k, n - 1) continuing the eigenvalues (k, n) at each of n increasing speeds into
    those at the next.

    Most neighbours need no reordering (the eigenvalues are sorted alike at both): that match is
    tested first, with each speed's distances computed once, and kept where it is accepted and no
    eigenvalue turns from real to complex or back; :func:`_link` matches the others.
    """
    d, nearest, partner = _partners(values)
    nearest_two = np.partition(d, 1, axis=1)
    partners = partner[:, :-1] & partner[:, 1:] & (nearest[:, :-1] == nearest[:, 1:])
    separation = np.minimum(np.where(partners, nearest_two[:, 1, :-1], nearest_two[:, 0, :-1]),
                            np.where(partners, nearest_two[:, 1, 1:], nearest_two[:, 0, 1:]))
    step = np.diff(values, axis=1)
    moved = step.real**2 + step.imag**2
    perms = np.broadcast_to(_ids(values.shape[0])[:, None], moved.shape).copy()
    real = values.imag == 0.0
    same = np.all(moved <= MATCH_FRACTION**2 * separation, axis=0) & np.all(real[:, :-1] == real[:, 1:], axis=0)
    others = np.flatnonzero(~same)
    if others.size:
        perms[:, others] = _link(eig_fn, speeds[others], speeds[others + 1], values[:, others], values[:, others + 1])
    return perms


def _chain(perms: np.ndarray) -> np.ndarray:
    """Position of each branch at each of m speeds, shape (m, k), from the permutations (k, m - 1)
    between neighbours (branch b starts at position b).  Only the few non-identity steps loop."""
    ids = _ids(perms.shape[0])
    index = np.empty((perms.shape[1] + 1, perms.shape[0]), dtype=int)
    current, start = ids, 0
    for k in np.flatnonzero(np.any(perms != ids[:, None], axis=0)):
        index[start:k + 1] = current
        current = perms[current, k]
        start = k + 1
    index[start:] = current
    return index


def _modes(values: np.ndarray, names: tuple) -> np.ndarray:
    """Each eigenvalue's name, ``None`` where it and its conjugate belong to branches of two names."""
    modes = np.tile(np.array(names, dtype=object), (len(values), 1))
    if names[0] is None:
        return modes
    mixed = np.zeros(values.shape, dtype=bool)
    for b, c in itertools.combinations(range(values.shape[1]), 2):
        if names[b] != names[c]:  # a conjugate pair is exact in LAPACK's output
            pair = (values[:, b].imag != 0.0) & (values[:, b] == np.conj(values[:, c]))
            mixed[:, b] |= pair
            mixed[:, c] |= pair
    modes[mixed] = None
    return modes


def whipple_names(speed: float, eigs: np.ndarray):
    """The naming rule of the lean-steer quartic (module docstring): ``(order, names)`` with the
    branches at ``speed`` in the order of :data:`MODE_NAMES` if the four eigenvalues ``eigs`` have
    distinct modes there, else None."""
    if not modes_distinct(eigs):
        return None
    return _label_order(eigs), MODE_NAMES


def follow_branches(eig_fn, speeds, name_at=whipple_names) -> Branches:
    """Follow and name the eigenvalue branches (see the module docstring).

    Parameters
    ----------
    eig_fn : callable
        ``eig_fn(v)`` for speeds ``v`` (m/s), shape (m,), returns the eigenvalues (1/s), shape
        (m, k), in any order; called with batches of speeds.
    speeds : array_like, shape (n,)
        Finite speeds v (m/s), any order.
    name_at : callable, optional
        ``name_at(v, eigs)``: the branches' order and names at a naming speed ``v`` from its
        eigenvalues ``eigs`` (k,) as followed there, ``(order, names)`` (the branch at position
        ``order[b]`` becomes branch b, named ``names[b]``), or None where the modes are not distinct
        at ``v``.  Default :func:`whipple_names`, the quartic's rule.

    Returns
    -------
    Branches
    """
    speeds = np.asarray(speeds, dtype=float)
    first = NAMING_SPEEDS[0]
    grid, inverse = np.unique(np.append(speeds, first), return_inverse=True)

    def by_column(v):  # sorted eigenvalues, shape (k, m)
        return np.ascontiguousarray(label_eigenvalues(eig_fn(np.asarray(v, dtype=float))).T)

    values = by_column(grid)
    k = values.shape[0]
    index = _chain(_link_neighbours(by_column, grid, values))
    tracked = np.take_along_axis(values.T, index, axis=1)
    at_first = tracked[inverse[-1]]
    naming_speed, named = None, None
    for v_name in NAMING_SPEEDS:
        if v_name == first:
            at = at_first
        else:  # followed from the first naming speed
            there = by_column([v_name])
            at = there[_link(by_column, np.array([first]), np.array([v_name]), at_first[:, None], there)[:, 0], 0]
        named = name_at(v_name, at)
        if named is not None:
            naming_speed = v_name
            break
    if named is None:
        order, names = _label_order(at_first), (None,) * k
    else:
        order, names = named
    tracked = tracked[:, order][inverse[:-1]]
    return Branches(speeds=speeds, eigenvalues=tracked, names=tuple(names), modes=_modes(tracked, tuple(names)),
                    naming_speed=naming_speed)
