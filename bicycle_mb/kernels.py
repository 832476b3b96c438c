"""Compiled kernels of the right-hand side: the glue between Pinocchio's calls, in numba.

Why compiled: profiling the right-hand side (``scripts/benchmark.py``, README "Performance") showed
Pinocchio's own work at about 4 us per evaluation and the Python glue around it (contact geometry,
constraint rows, the dependent rates, the velocity-product terms, the reduced mass matrix, each a
handful of operations on 3-vectors and 8x8 matrices) at about 45 us: interpreter and small-array
overhead, not arithmetic.  These kernels do the same arithmetic in machine code on preallocated
buffers.  They are the fast path of :class:`bicycle_mb.dynamics.ReducedODE`; the readable reference
of the same equations is :mod:`bicycle_mb.contact` with :meth:`bicycle_mb.dynamics.Bicycle.evaluate`
(a KKT solve), and the tests check that both agree to round-off at generic states.

Each evaluation at ``(lean, steer, yaw, ...)`` and independent speeds ``u`` runs::

    stage_configure     chain_placement(q at the pitch guess), pitch_solve
                                                      -> pitch, both contact geometries
    pin.computeJointJacobians(q)                      -> J (world frame, at the origin)
    stage_rates         dependent_rates               -> A, LU of A_d, X = A_d^-1 A_i, q'
    pin.crba(q), pin.nonLinearEffects(q, q')          -> M, h
    stage_accelerations accelerations                 -> zeta, s, u'

and an output row adds ``stage_outputs`` (multipliers, energies, mass centre, residuals).  The
``stage_*`` functions are the entry points from Python; each takes the workspace of
:func:`make_workspace`.

Conventions: paper axes (x forward, y right, z down), the rear contact at the origin (the motion does
not depend on x and y); coordinate indices those of :mod:`bicycle_mb.conventions`, held in the
workspace by name, never assumed.  Formulas: :mod:`bicycle_mb.contact` (geometry, rows, zeta) and
:class:`bicycle_mb.dynamics.ReducedODE` (null-space form).

Geometry buffer ``geo`` (float64, :data:`GEO_SIZE`), one block of :data:`GEO_BLOCK` per wheel
(rear at 0, front at ``GEO_BLOCK``): centre (3), unit axle (3), unit contact direction ``d`` (3),
contact point (3), ``horizontal = |e_z - a_z a|``, height residual, radius.

The kernels are compiled on first use and cached on disk next to this file (numba's ``cache=True``):
the first run after installing compiles them (8-17 s on the development machine); later processes
load the cache (about 0.3 s, mostly numba's own start-up).
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numba import njit

from .contact import CONSTRAINT_ROWS
from .conventions import N_COORDINATES

__all__ = [
    # the workspace and the entry points from Python
    "make_workspace", "stage_configure", "stage_rates", "stage_accelerations", "stage_outputs",
    "stage_singularity", "stage_singularity_near", "nordsieck",
    # the building blocks (also called by the tests)
    "load_state", "chain_placement", "pitch_solve", "dependent_rates", "accelerations", "multipliers",
    "mass_centre_z", "sample_outputs", "singularity", "singularity_near", "singularity_of_rows",
    # layouts and codes
    "GEO_BLOCK", "GEO_SIZE", "GEO_HEIGHT", "JOINT_KINDS", "OUTPUT_QUANTITIES", "N_OUTPUTS", "QUANTITIES_AT",
    "MULTIPLIERS_AT",
    "PITCH_OK", "PITCH_NO_CONVERGENCE", "PITCH_UNPHYSICAL", "PITCH_FLAT", "PITCH_LEAN",
]

GEO_BLOCK = 15
GEO_SIZE = 2 * GEO_BLOCK
_C, _A, _D, _P, _HOR, _HEIGHT, _R = 0, 3, 6, 9, 12, 13, 14
#: Offset of the height residual in a wheel's block of ``geo``.
GEO_HEIGHT = _HEIGHT

#: Status codes of :func:`pitch_solve`.
PITCH_OK, PITCH_NO_CONVERGENCE, PITCH_UNPHYSICAL, PITCH_FLAT, PITCH_LEAN = 0, 1, 2, 3, 4

#: Newton on the pitch stops once its step is below this (rad); as in :mod:`bicycle_mb.contact`.
_NEWTON_STEP_DONE = 1e-9
_FLAT_AXLE = 1e-9


def _kernel(function):
    """Compile ``function`` with numba, cached on disk (next to this file, or in the user's cache
    folder where the package folder is read-only); where no cache folder is writable at all, it is
    compiled anew in each process instead of failing."""
    try:
        return njit(cache=True)(function)
    except RuntimeError:  # numba: "cannot cache function ...: no locator available"
        return njit(cache=False)(function)


@_kernel
def _set_geometry(geo, k, cx, cy, cz, ax, ay, az, r):
    """Contact geometry of one wheel into ``geo[k:k + GEO_BLOCK]`` (see :class:`contact._Geometry`).
    Returns False if the wheel lies flat (axle vertical)."""
    horizontal = math.sqrt(max(0.0, 1.0 - az * az))
    if horizontal < _FLAT_AXLE:
        return False
    dx, dy, dz = -az * ax / horizontal, -az * ay / horizontal, horizontal
    geo[k + 0], geo[k + 1], geo[k + 2] = cx, cy, cz
    geo[k + 3], geo[k + 4], geo[k + 5] = ax, ay, az
    geo[k + 6], geo[k + 7], geo[k + 8] = dx, dy, dz
    geo[k + 9], geo[k + 10], geo[k + 11] = cx + r * dx, cy + r * dy, cz + r * dz
    geo[k + _HOR] = horizontal
    geo[k + _HEIGHT] = cz + r * horizontal
    geo[k + _R] = r
    return True


@_kernel
def load_state(y, iq, i_x, i_y, i_pitch, pitch_guess, q, nu, u):
    """Coordinates ``q`` from the state vector ``y`` (its first ``len(iq)`` entries are the
    coordinates ``iq``), the rear contact moved to the origin and the pitch set to the guess; the
    first ``nu`` independent speeds ``u`` from the entries after them."""
    nq = iq.shape[0]
    for i in range(nq):
        q[iq[i]] = y[i]
    q[i_x] = 0.0
    q[i_y] = 0.0
    q[i_pitch] = pitch_guess
    for c in range(nu):
        u[c] = y[nq + c]


#: Joint kinds of :func:`chain_placement` (Pinocchio's one-degree-of-freedom joints).
JOINT_KINDS = {"JointModelPX": 0, "JointModelPY": 1, "JointModelPZ": 2,
               "JointModelRX": 3, "JointModelRY": 4, "JointModelRZ": 5}


@_kernel
def chain_placement(q, chain, placements, kinds, H, work):
    """Placement (4x4, world) of the body at the end of ``chain`` at configuration ``q``: the
    product over the chain's joints, from the root, of the joint's placement in its parent
    (``placements[k]``, Pinocchio's ``model.jointPlacements``) and its motion by ``q`` (a translation
    or a rotation about the joint frame's axis, ``kinds[k]`` of :data:`JOINT_KINDS`).  The same
    composition as Pinocchio's forward kinematics, for one body."""
    for i in range(4):
        for j in range(4):
            H[i, j] = 1.0 if i == j else 0.0
    G = work[:16].reshape(4, 4)
    P = work[16:32].reshape(4, 4)
    for n in range(chain.shape[0]):
        v = q[chain[n]]
        kind = kinds[n]
        for i in range(4):
            for j in range(4):
                G[i, j] = 1.0 if i == j else 0.0
        if kind < 3:
            G[kind, 3] = v
        else:
            c, s = math.cos(v), math.sin(v)
            a, b = (1, 2) if kind == 3 else ((2, 0) if kind == 4 else (0, 1))
            G[a, a], G[a, b], G[b, a], G[b, b] = c, -s, s, c
        # H <- H * placements[n] * G
        for i in range(4):
            for j in range(4):
                acc = 0.0
                for m in range(4):
                    acc += H[i, m] * placements[n, m, j]
                P[i, j] = acc
        for i in range(4):
            for j in range(4):
                acc = 0.0
                for m in range(4):
                    acc += P[i, m] * G[m, j]
                H[i, j] = acc


@_kernel
def pitch_solve(q, H, i_yaw, i_lean, i_pitch, rR, rF, geo, max_iter):
    """Solve the front contact condition for the pitch, in place on ``q``; fill ``geo``.

    ``H`` is the front wheel joint's placement (4x4, origin = wheel centre, y axis = axle) computed
    at ``q`` with its current pitch ``p0``, the guess.  Pitching turns the front wheel about the rear
    axle ``e`` through the rear wheel centre ``o`` (neither moves with the pitch), so at ``p0 + delta``
    the centre and axle are Rodrigues rotations of those of ``H``: exact for any ``delta``, and the
    Newton iteration on the height residual ``c_z + rF sqrt(1 - a_z^2)`` needs no further kinematics.
    The rear geometry is the closed form of :func:`bicycle_mb.contact._rear_axle` (x = y = 0).

    Returns (status, slope): :data:`PITCH_OK` or the reason it failed, and d(height)/d(pitch) at the
    root (negative on the physical branch).
    """
    if not abs(q[i_lean]) < 0.5 * math.pi:
        return PITCH_LEAN, 0.0
    sy, cy = math.sin(q[i_yaw]), math.cos(q[i_yaw])
    sl, cl = math.sin(q[i_lean]), math.cos(q[i_lean])
    ex, ey, ez = -sy * cl, cy * cl, sl
    ox, oy, oz = -rR * sy * sl, rR * cy * sl, -rR * cl
    if not _set_geometry(geo, 0, ox, oy, oz, ex, ey, ez, rR):
        return PITCH_FLAT, 0.0
    vx, vy, vz = H[0, 3] - ox, H[1, 3] - oy, H[2, 3] - oz
    ax0, ay0, az0 = H[0, 1], H[1, 1], H[2, 1]
    ev = ex * vx + ey * vy + ez * vz
    ea = ex * ax0 + ey * ay0 + ez * az0
    exv_z = ex * vy - ey * vx
    exa_z = ex * ay0 - ey * ax0
    delta, slope = 0.0, 0.0
    converged = False
    for _ in range(max_iter):
        cd, sd = math.cos(delta), math.sin(delta)
        cz = oz + vz * cd + exv_z * sd + ez * ev * (1.0 - cd)
        az = az0 * cd + exa_z * sd + ez * ea * (1.0 - cd)
        horizontal = math.sqrt(max(0.0, 1.0 - az * az))
        if horizontal < _FLAT_AXLE:
            return PITCH_FLAT, 0.0
        height = cz + rF * horizontal
        dcz = -vz * sd + exv_z * cd + ez * ev * sd
        daz = -az0 * sd + exa_z * cd + ez * ea * sd
        slope = dcz - rF * az * daz / horizontal
        if slope == 0.0 or not math.isfinite(height):
            break
        step = height / slope
        delta -= step
        if abs(step) <= _NEWTON_STEP_DONE:
            converged = True
            break
    if not converged:
        return PITCH_NO_CONVERGENCE, slope
    q[i_pitch] += delta
    # Front centre and axle at the root (Rodrigues: R v = v cos + (e x v) sin + e (e.v)(1 - cos)).
    cd, sd = math.cos(delta), math.sin(delta)
    k = 1.0 - cd
    cx = ox + vx * cd + (ey * vz - ez * vy) * sd + ex * ev * k
    cy_ = oy + vy * cd + (ez * vx - ex * vz) * sd + ey * ev * k
    cz = oz + vz * cd + exv_z * sd + ez * ev * k
    ax = ax0 * cd + (ey * az0 - ez * ay0) * sd + ex * ea * k
    ay = ay0 * cd + (ez * ax0 - ex * az0) * sd + ey * ea * k
    az = az0 * cd + exa_z * sd + ez * ea * k
    if not _set_geometry(geo, GEO_BLOCK, cx, cy_, cz, ax, ay, az, rF):
        return PITCH_FLAT, slope
    if slope > 0.0 or not abs(q[i_pitch]) < 0.5 * math.pi:
        return PITCH_UNPHYSICAL, slope
    return PITCH_OK, slope


@_kernel
def _constraint_rows(J, geo, rear_mask, front_mask, A):
    """``A`` (5, 8), rows rear x, rear y, front x, y, z: the material contact-point velocity
    ``v_O + omega x P`` per unit rate, ``[I, -skew(P)] J``, on each wheel's supporting joints."""
    n = J.shape[1]
    for w in range(2):
        k = w * GEO_BLOCK
        Px, Py, Pz = geo[k + _P], geo[k + _P + 1], geo[k + _P + 2]
        row = 0 if w == 0 else 2
        mask = rear_mask if w == 0 else front_mask
        for j in range(n):
            if mask[j] == 0.0:
                A[row, j] = A[row + 1, j] = 0.0
                if w == 1:
                    A[4, j] = 0.0
                continue
            wx, wy, wz = J[3, j], J[4, j], J[5, j]
            A[row, j] = J[0, j] + Pz * wy - Py * wz
            A[row + 1, j] = J[1, j] + Px * wz - Pz * wx
            if w == 1:
                A[4, j] = J[2, j] + Py * wx - Px * wy


@_kernel
def _lu(Ad, piv):
    """LU factorization with partial pivoting, in place (``Ad = P L U``).  Returns the ratio of the
    smallest to the largest pivot magnitude (0 if a pivot is exactly zero) and the permutation's sign."""
    n = Ad.shape[0]
    sign = 1.0
    for i in range(n):
        piv[i] = i
    for k in range(n):
        p = k
        best = abs(Ad[k, k])
        for i in range(k + 1, n):
            if abs(Ad[i, k]) > best:
                best = abs(Ad[i, k])
                p = i
        if p != k:
            sign = -sign
            for j in range(n):
                Ad[k, j], Ad[p, j] = Ad[p, j], Ad[k, j]
            piv[k], piv[p] = piv[p], piv[k]
        if Ad[k, k] == 0.0:
            return 0.0, sign
        inv = 1.0 / Ad[k, k]
        for i in range(k + 1, n):
            Ad[i, k] *= inv
            f = Ad[i, k]
            if f != 0.0:
                for j in range(k + 1, n):
                    Ad[i, j] -= f * Ad[k, j]
    lo, hi = abs(Ad[0, 0]), abs(Ad[0, 0])
    for k in range(1, n):
        a = abs(Ad[k, k])
        lo, hi = min(lo, a), max(hi, a)
    return lo / hi, sign


@_kernel
def _lu_solve(LU, piv, b, x):
    """Solve ``Ad x = b`` from :func:`_lu`'s factors (``x`` may not alias ``b``)."""
    n = LU.shape[0]
    for i in range(n):
        x[i] = b[piv[i]]
    for i in range(n):
        s = x[i]
        for j in range(i):
            s -= LU[i, j] * x[j]
        x[i] = s
    for i in range(n - 1, -1, -1):
        s = x[i]
        for j in range(i + 1, n):
            s -= LU[i, j] * x[j]
        x[i] = s / LU[i, i]


@_kernel
def _lu_solve_transposed(LU, piv, b, x, work):
    """Solve ``Ad^T x = b`` from :func:`_lu`'s factors: ``U^T L^T (P^T x) = b``."""
    n = LU.shape[0]
    for i in range(n):
        s = b[i]
        for j in range(i):
            s -= LU[j, i] * work[j]
        work[i] = s / LU[i, i]
    for i in range(n - 1, -1, -1):
        s = work[i]
        for j in range(i + 1, n):
            s -= LU[j, i] * work[j]
        work[i] = s
    for i in range(n):
        x[piv[i]] = work[i]


@_kernel
def dependent_rates(J, geo, rear_mask, front_mask, dep, ind, u, A, LU, piv, X, qdot, work):
    """Constraint rows ``A``, the LU factors of their dependent block ``A_d`` (columns ``dep``),
    ``X = A_d^-1 A_i`` (columns ``ind``) and the rates ``q'``: independent entries ``u``, dependent
    ``-X u``.  Returns (pivot ratio of ``A_d``, sign of ``det A_d``); a zero pivot ratio means
    ``A_d`` is singular and ``X``, ``q'`` are not set."""
    _constraint_rows(J, geo, rear_mask, front_mask, A)
    m, ni = dep.shape[0], ind.shape[0]
    for i in range(m):
        for j in range(m):
            LU[i, j] = A[i, dep[j]]
    ratio, sign = _lu(LU, piv)
    if ratio == 0.0:
        return 0.0, 0.0
    det_sign = sign
    for k in range(m):
        if LU[k, k] < 0.0:
            det_sign = -det_sign
    col = work[:m]
    x = work[m:2 * m]
    for c in range(ni):
        for i in range(m):
            col[i] = A[i, ind[c]]
        _lu_solve(LU, piv, col, x)
        for i in range(m):
            X[i, c] = x[i]
    for c in range(ni):
        qdot[ind[c]] = u[c]
    for i in range(m):
        s = 0.0
        for c in range(ni):
            s += X[i, c] * u[c]
        qdot[dep[i]] = -s
    return ratio, det_sign


@_kernel
def _chain_terms(J, qdot, chain, out, k):
    """World spatial velocity ``V = J q'`` of the body at the end of ``chain`` (its supporting joints
    from the root) and ``dJ/dt q'``, into ``out[k:k + 12]``.  Column ``j`` of the world-frame Jacobian
    is the joint's axis, carried by the body before it, so ``dJ_j/dt = V_before(j) x J_j`` (motion
    cross product ``(v, w) x (v', w') = (w x v' + v x w', w x w')``) and
    ``dJ/dt q' = sum_j (V_before(j) x J_j) q'_j``."""
    vx = vy = vz = wx = wy = wz = 0.0
    bx = by = bz = ax = ay = az = 0.0
    for n in range(chain.shape[0]):
        j = chain[n]
        r = qdot[j]
        sx, sy, sz, tx, ty, tz = J[0, j], J[1, j], J[2, j], J[3, j], J[4, j], J[5, j]
        # (V x S) r with V = (v, w), S = (s, t): (w x s + v x t, w x t)
        bx += (wy * sz - wz * sy + vy * tz - vz * ty) * r
        by += (wz * sx - wx * sz + vz * tx - vx * tz) * r
        bz += (wx * sy - wy * sx + vx * ty - vy * tx) * r
        ax += (wy * tz - wz * ty) * r
        ay += (wz * tx - wx * tz) * r
        az += (wx * ty - wy * tx) * r
        vx += sx * r
        vy += sy * r
        vz += sz * r
        wx += tx * r
        wy += ty * r
        wz += tz * r
    out[k + 0], out[k + 1], out[k + 2], out[k + 3], out[k + 4], out[k + 5] = vx, vy, vz, wx, wy, wz
    out[k + 6], out[k + 7], out[k + 8], out[k + 9], out[k + 10], out[k + 11] = bx, by, bz, ax, ay, az


@_kernel
def _wheel_zeta(geo, k, t, i, zeta, first_row, rows):
    """Velocity-product terms of one wheel (formula of :func:`bicycle_mb.contact._wheel_zeta`) from
    its ``V`` and ``dJ/dt q'`` at ``t[i:i + 12]``; rows ``first_row .. first_row + rows - 1``."""
    vx, vy, vz, wx, wy, wz = t[i], t[i + 1], t[i + 2], t[i + 3], t[i + 4], t[i + 5]
    bx, by, bz, alx, aly, alz = t[i + 6], t[i + 7], t[i + 8], t[i + 9], t[i + 10], t[i + 11]
    cx, cy, cz = geo[k + _C], geo[k + _C + 1], geo[k + _C + 2]
    ax, ay, az = geo[k + _A], geo[k + _A + 1], geo[k + _A + 2]
    dx, dy, dz = geo[k + _D], geo[k + _D + 1], geo[k + _D + 2]
    Px, Py, Pz = geo[k + _P], geo[k + _P + 1], geo[k + _P + 2]
    vcx, vcy, vcz = vx + wy * cz - wz * cy, vy + wz * cx - wx * cz, vz + wx * cy - wy * cx
    adx, ady, adz = wy * az - wz * ay, wz * ax - wx * az, wx * ay - wy * ax
    nx, ny, nz = -adz * ax - az * adx, -adz * ay - az * ady, -adz * az - az * adz
    dn = dx * nx + dy * ny + dz * nz
    r_h = geo[k + _R] / geo[k + _HOR]
    Pdx, Pdy, Pdz = vcx + r_h * (nx - dx * dn), vcy + r_h * (ny - dy * dn), vcz + r_h * (nz - dz * dn)
    zeta[first_row] = bx + aly * Pz - alz * Py + wy * Pdz - wz * Pdy
    zeta[first_row + 1] = by + alz * Px - alx * Pz + wz * Pdx - wx * Pdz
    if rows == 3:
        zeta[first_row + 2] = bz + alx * Py - aly * Px + wx * Pdy - wy * Pdx


@_kernel
def accelerations(J, M, h, tau, qdot, geo, rear_chain, front_chain, dep, ind, nu, LU, piv, X,
                  zeta, s, udot, qddot, work, iq, ydot):
    """Independent accelerations ``u'`` (first ``nu`` independent speeds; the others' rates held)
    from the null-space form ``T^T M T u' = T^T (tau - h - M s)``, with ``T`` the rate map (``T_ind =
    I``, ``T_dep = -X``) and ``s`` the particular acceleration (``A s = -zeta``, ``s_ind = 0``).
    Also fills ``zeta`` (5), ``s``, ``qddot = T u' + s`` (8) and the state derivative ``ydot``: the
    rates of the coordinates ``iq``, then ``u'``.  Uses the upper triangle of ``M``.  Returns False
    if the reduced mass matrix is singular."""
    n = M.shape[0]
    m = dep.shape[0]
    t = work[:24]
    _chain_terms(J, qdot, rear_chain, t, 0)
    _chain_terms(J, qdot, front_chain, t, 12)
    _wheel_zeta(geo, 0, t, 0, zeta, 0, 2)
    _wheel_zeta(geo, GEO_BLOCK, t, 12, zeta, 2, 3)
    x = work[24:24 + m]
    for i in range(m):
        work[40 + i] = -zeta[i]
    _lu_solve(LU, piv, work[40:40 + m], x)
    for j in range(n):
        s[j] = 0.0
    for i in range(m):
        s[dep[i]] = x[i]
    # T (n, nu) and the force f = tau - h - M s
    T = np.zeros((n, nu))
    for c in range(nu):
        T[ind[c], c] = 1.0
        for i in range(m):
            T[dep[i], c] = -X[i, c]
    f = np.empty(n)
    MT = np.empty((n, nu))
    for i in range(n):
        acc = tau[i] - h[i]
        for j in range(n):
            Mij = M[i, j] if i <= j else M[j, i]
            acc -= Mij * s[j]
        f[i] = acc
        for c in range(nu):
            a = 0.0
            for j in range(n):
                Mij = M[i, j] if i <= j else M[j, i]
                a += Mij * T[j, c]
            MT[i, c] = a
    R = np.empty((nu, nu))
    g = np.empty(nu)
    for a in range(nu):
        acc = 0.0
        for i in range(n):
            acc += T[i, a] * f[i]
        g[a] = acc
        for b in range(nu):
            acc = 0.0
            for i in range(n):
                acc += T[i, a] * MT[i, b]
            R[a, b] = acc
    # Cholesky of the (symmetric positive definite) reduced mass matrix
    for a in range(nu):
        for b in range(a + 1):
            acc = R[a, b]
            for k in range(b):
                acc -= R[a, k] * R[b, k]
            if a == b:
                if not acc > 0.0:
                    return False
                R[a, a] = math.sqrt(acc)
            else:
                R[a, b] = acc / R[b, b]
    for a in range(nu):
        acc = g[a]
        for k in range(a):
            acc -= R[a, k] * udot[k]
        udot[a] = acc / R[a, a]
    for a in range(nu - 1, -1, -1):
        acc = udot[a]
        for k in range(a + 1, nu):
            acc -= R[k, a] * udot[k]
        udot[a] = acc / R[a, a]
    for i in range(n):
        acc = s[i]
        for c in range(nu):
            acc += T[i, c] * udot[c]
        qddot[i] = acc
    nq = iq.shape[0]
    for i in range(nq):
        ydot[i] = qdot[iq[i]]
    for c in range(nu):
        ydot[nq + c] = udot[c]
    return True


@_kernel
def multipliers(M, h, tau, qddot, dep, LU, piv, A, i_rear_wheel, lam, residual, work):
    """Ground forces (multipliers of the five contact rows) from the dependent rows of
    ``M q'' + h - tau = A^T lambda``: ``lambda = A_d^-T (M q'' + h - tau)_dep``.  Fills ``residual``
    (``M q'' + h - tau``, 8) and ``lam`` (5); returns what is left in the rear-wheel row, the drive
    torque the prescribed rate takes in constant-speed mode (zero to round-off otherwise)."""
    n = M.shape[0]
    m = dep.shape[0]
    for i in range(n):
        acc = h[i] - tau[i]
        for j in range(n):
            acc += (M[i, j] if i <= j else M[j, i]) * qddot[j]
        residual[i] = acc
    b = work[:m]
    for i in range(m):
        b[i] = residual[dep[i]]
    _lu_solve_transposed(LU, piv, b, lam, work[m:2 * m])
    drive = residual[i_rear_wheel]
    for i in range(m):
        drive -= A[i, i_rear_wheel] * lam[i]
    return drive


@_kernel
def _singular_values(B, sv):
    """Singular values of the square ``B`` (overwritten) into ``sv``, by one-sided Jacobi rotations
    (Hestenes): orthogonalize the columns pairwise until every pair's cosine is below round-off; the
    singular values are then the column norms, each to high relative accuracy."""
    m = B.shape[1]
    for _ in range(60):
        worst = 0.0
        for i in range(m - 1):
            for j in range(i + 1, m):
                alpha = beta = gamma = 0.0
                for k in range(B.shape[0]):
                    alpha += B[k, i] * B[k, i]
                    beta += B[k, j] * B[k, j]
                    gamma += B[k, i] * B[k, j]
                if gamma == 0.0 or alpha == 0.0 or beta == 0.0:
                    continue
                worst = max(worst, abs(gamma) / math.sqrt(alpha * beta))
                zeta = (beta - alpha) / (2.0 * gamma)
                tan = (1.0 if zeta >= 0.0 else -1.0) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
                cos = 1.0 / math.sqrt(1.0 + tan * tan)
                sin = cos * tan
                for k in range(B.shape[0]):
                    bi, bj = B[k, i], B[k, j]
                    B[k, i] = cos * bi - sin * bj
                    B[k, j] = sin * bi + cos * bj
        if worst <= 1e-15:
            break
    for i in range(m):
        acc = 0.0
        for k in range(B.shape[0]):
            acc += B[k, i] * B[k, i]
        sv[i] = math.sqrt(acc)


@_kernel
def singularity(J, geo, rear_mask, front_mask, dep, A, Ad, piv, work):
    """Sign of ``det A_d`` (from its LU factorization) and its reciprocal condition number in the
    2-norm (smallest over largest singular value) at the configuration of ``J`` and ``geo``."""
    _constraint_rows(J, geo, rear_mask, front_mask, A)
    return singularity_of_rows(A, dep, Ad, piv, work)


@_kernel
def singularity_near(y, iq, i_x, i_y, q, tol, A, dep, Ad, piv, work):
    """:func:`singularity_of_rows` of the rows ``A`` an evaluation computed at the configuration
    ``q``, if the coordinates of the state vector ``y`` (other than x and y, which the evaluations
    move to the origin) are within ``tol`` of it; else (nan, nan)."""
    for i in range(iq.shape[0]):
        j = iq[i]
        if j != i_x and j != i_y and not abs(y[i] - q[j]) <= tol:
            return math.nan, math.nan
    return singularity_of_rows(A, dep, Ad, piv, work)


@_kernel
def singularity_of_rows(A, dep, Ad, piv, work):
    """:func:`singularity` from constraint rows ``A`` already computed."""
    m = dep.shape[0]
    for i in range(m):
        for j in range(m):
            Ad[i, j] = A[i, dep[j]]
    B = Ad.copy()
    ratio, sign = _lu(Ad, piv)
    if ratio == 0.0:
        return 0.0, 0.0
    for k in range(m):
        if Ad[k, k] < 0.0:
            sign = -sign
    sv = work[:m]
    _singular_values(B, sv)
    return sign, sv.min() / sv.max()

@_kernel
def mass_centre_z(q, qdot, qddot, J, chains, lengths, placements, kinds, masses, levers, work):
    """Height ``z`` of the whole bicycle's mass centre and its acceleration, from the bodies'
    placements (:func:`chain_placement` along each body's supporting ``chains[b, :lengths[b]]``) and
    the world-frame Jacobian ``J``: a body point ``p`` accelerates as ``a_O + alpha x p + omega x
    (v_O + omega x p)``, with ``(v_O, omega) = J q'`` and ``(a_O, alpha) = J q'' + dJ/dt q'`` of the
    body's joints (as in :func:`_chain_terms`).  The same quantities as Pinocchio's ``centerOfMass``
    with accelerations, without its kinematics pass."""
    H = work[32:48].reshape(4, 4)
    t = work[48:60]
    total = z = az = 0.0
    for b in range(masses.shape[0]):
        chain = chains[b, :lengths[b]]
        chain_placement(q, chain, placements[b, :lengths[b]], kinds[b, :lengths[b]], H, work)
        lx, ly, lz = levers[b, 0], levers[b, 1], levers[b, 2]
        px = H[0, 0] * lx + H[0, 1] * ly + H[0, 2] * lz + H[0, 3]
        py = H[1, 0] * lx + H[1, 1] * ly + H[1, 2] * lz + H[1, 3]
        pz = H[2, 0] * lx + H[2, 1] * ly + H[2, 2] * lz + H[2, 3]
        _chain_terms(J, qdot, chain, t, 0)
        vx, vy, wx, wy, wz = t[0], t[1], t[3], t[4], t[5]
        az_, alx, aly = t[8], t[9], t[10]  # (z of a_O, x and y of alpha: all the z component needs)
        for n in range(chain.shape[0]):
            j = chain[n]
            r = qddot[j]
            az_ += J[2, j] * r
            alx += J[3, j] * r
            aly += J[4, j] * r
        # velocity of p, then the z component of a_O + alpha x p + omega x v_p
        vpx = vx + wy * pz - wz * py
        vpy = vy + wz * px - wx * pz
        apz = az_ + alx * py - aly * px + wx * vpy - wy * vpx
        m = masses[b]
        total += m
        z += m * pz
        az += m * apz
    return z / total, az / total


#: The quantities :func:`sample_outputs` writes after the coordinates and their rates, in order.
OUTPUT_QUANTITIES = ("speed", "kinetic_energy", "potential_energy", "total_energy", "holonomic_residual",
                     "nonholonomic_residual", "rear_normal_force", "front_normal_force", "drive_torque",
                     "applied_power", "front_contact_x", "front_contact_y")
#: Layout of :func:`sample_outputs`' row: the coordinates, their rates, the quantities (from
#: ``QUANTITIES_AT``), the multipliers of the contact rows (from ``MULTIPLIERS_AT``); ``N_OUTPUTS`` long.
QUANTITIES_AT = 2 * N_COORDINATES
MULTIPLIERS_AT = QUANTITIES_AT + len(OUTPUT_QUANTITIES)
N_OUTPUTS = MULTIPLIERS_AT + len(CONSTRAINT_ROWS)


@_kernel
def _placement_height(H, r):
    """Height residual ``c_z + r sqrt(1 - a_z^2)`` of a wheel from its joint placement (4x4)."""
    az = H[2, 1]
    return H[2, 3] + r * math.sqrt(max(0.0, 1.0 - az * az))


@_kernel
def sample_outputs(M, h, tau, q, qdot, qddot, dep, LU, piv, A, i_x, i_y, i_pitch, i_rear_wheel, constant_speed,
                   applied_drive, Hr, Hf, rR, rF, mass, g, x0, y0, com_z, acom_z, drag_z, geo, out, work):
    """One output row at an evaluated state (after :func:`accelerations`), into ``out``
    (:data:`N_OUTPUTS`): the coordinates (``q`` with the rear contact at ``(x0, y0)``, the x and y of
    the state), their rates, :data:`OUTPUT_QUANTITIES`, then the multipliers of the five contact rows
    (ground forces, N).

    ``rR``, ``rF`` are the wheel radii, ``mass`` the total mass.  Speed: ``-rR (pitch' + rear_wheel')``, the rear
    contact's along the ground.  Energies: ``T = q'^T M q' / 2``, ``V = -m g z_com`` (zero with all
    mass on the ground plane).  The holonomic residual is measured on Pinocchio's wheel placements
    ``Hr``, ``Hf``, independently of ``geo``.  The rear normal force follows from the vertical
    momentum balance of the whole bicycle, ``m (a_com,z - g) = F_rear,z + F_front,z + F_drag,z`` (the
    tree holds the rear wheel on the ground, so it is not a multiplier); normal forces are positive
    when pressing (``-F_z``).  Power: ``tau . q'``, plus the drive torque's in constant-speed mode.
    """
    n = M.shape[0]
    lam = out[MULTIPLIERS_AT:MULTIPLIERS_AT + 5]
    drive = multipliers(M, h, tau, qddot, dep, LU, piv, A, i_rear_wheel, lam, work[:n], work[n:n + 16])
    if not constant_speed:
        drive = applied_drive
    kinetic = 0.0
    power = 0.0
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += (M[i, j] if i <= j else M[j, i]) * qdot[j]
        kinetic += qdot[i] * acc
        power += tau[i] * qdot[i]
        out[i] = q[i]
        out[n + i] = qdot[i]
    out[i_x] = x0
    out[i_y] = y0
    if constant_speed:
        power += drive * qdot[i_rear_wheel]
    worst = 0.0
    for i in range(A.shape[0]):
        acc = 0.0
        for j in range(n):
            acc += A[i, j] * qdot[j]
        worst = max(worst, abs(acc))
    k = 2 * n
    out[k] = -rR * (qdot[i_pitch] + qdot[i_rear_wheel])
    out[k + 1] = 0.5 * kinetic
    out[k + 2] = -mass * g * com_z
    out[k + 3] = out[k + 1] + out[k + 2]
    out[k + 4] = max(abs(_placement_height(Hr, rR)), abs(_placement_height(Hf, rF)))
    out[k + 5] = worst
    out[k + 6] = -(mass * (acom_z - g) - lam[4] - drag_z)
    out[k + 7] = -lam[4]
    out[k + 8] = drive
    out[k + 9] = power
    out[k + 10] = geo[GEO_BLOCK + _P] + x0
    out[k + 11] = geo[GEO_BLOCK + _P + 1] + y0


# ------------------------------------------------------------------------------------------------
# The workspace and the stage entry points called from Python
#
# Every call from Python into a compiled function pays for checking the type of each argument
# (about 40 ns per array): the stages below take one workspace record holding every buffer and index
# array by name, so each costs a few arguments instead of twenty.

@functools.cache
def _workspace_dtype(n: int, m: int, ni: int, nq: int, n_rear: int, n_front: int, n_bodies: int) -> np.dtype:
    """The workspace's structured dtype, one object per set of sizes: numba's dispatcher recognizes
    a dtype it has seen by identity (0.4 us a call); an equal but new dtype object would take its
    slow path on every call (2.3 us, measured)."""
    ints = [("iq", nq), ("dep", m), ("ind", ni), ("rear_chain", n_rear), ("front_chain", n_front),
            ("front_kinds", n_front), ("piv", m), ("piv2", m), ("body_lengths", n_bodies)]
    scalars_i = ["i_x", "i_y", "i_yaw", "i_lean", "i_pitch", "i_rear_wheel", "nu"]
    scalars_f = ["rR", "rF", "mass", "g", "pitch", "x0", "y0"]
    buffers = [("front_placements", (n_front, 4, 4)), ("H", (4, 4)),
               ("rear_mask", (n,)), ("front_mask", (n,)), ("q", (n,)), ("qdot", (n,)), ("qddot", (n,)),
               ("s", (n,)), ("u", (ni,)), ("udot", (ni,)), ("geo", (GEO_SIZE,)), ("A", (m, n)), ("LU", (m, m)),
               ("Ad", (m, m)), ("X", (m, ni)), ("zeta", (m,)), ("work", (64,))]
    ints2 = [("body_chains", (n_bodies, n)), ("body_kinds", (n_bodies, n))]
    floats2 = [("body_placements", (n_bodies, n, 4, 4)), ("body_masses", (n_bodies,)), ("body_levers", (n_bodies, 3))]
    return np.dtype([(k, np.int64, (size,)) for k, size in ints] + [(k, np.int64, shape) for k, shape in ints2]
                    + [(k, np.float64, shape) for k, shape in floats2] + [(k, np.int64) for k in scalars_i]
                    + [(k, np.float64) for k in scalars_f] + [(k, np.float64, shape) for k, shape in buffers])


def make_workspace(*, iq, dep, ind, rear_chain, front_chain, front_placements, front_kinds, rear_mask, front_mask,
                   bodies, i_x, i_y, i_yaw, i_lean, i_pitch, i_rear_wheel, nu, rR, rF, mass, g) -> np.ndarray:
    """A one-element structured array: the workspace of one :class:`bicycle_mb.dynamics.ReducedODE`.

    Fields: the index arrays (``iq`` the integrated coordinates in state order, ``dep``/``ind`` the
    dependent/independent coordinates, the wheels' supporting ``*_chain`` and ``*_mask``, the front
    wheel chain's joint placements and kinds for :func:`chain_placement`, and ``bodies``: per body
    its chain, joint placements and kinds, mass and mass centre in its joint frame), the
    coordinate indices ``i_*``, ``nu`` independent speeds integrated, the constants (radii, total
    mass, g), the pitch warm start ``pitch``, the rear contact ``x0``, ``y0`` of the state being
    evaluated, and the buffers ``q``, ``qdot``, ``qddot``, ``s``, ``u``, ``udot``, ``geo``, ``A``,
    ``LU``, ``piv``, ``X``, ``zeta`` and scratch.  Read them from Python as ``ws[name][0]`` (views).
    """
    ints = [("iq", iq), ("dep", dep), ("ind", ind), ("rear_chain", rear_chain), ("front_chain", front_chain),
            ("front_kinds", front_kinds)]
    scalars_i = [("i_x", i_x), ("i_y", i_y), ("i_yaw", i_yaw), ("i_lean", i_lean), ("i_pitch", i_pitch),
                 ("i_rear_wheel", i_rear_wheel), ("nu", nu)]
    scalars_f = [("rR", rR), ("rF", rF), ("mass", mass), ("g", g), ("pitch", 0.0), ("x0", 0.0), ("y0", 0.0)]
    ws = np.zeros(1, dtype=_workspace_dtype(len(rear_mask), len(dep), len(ind), len(iq), len(rear_chain),
                                            len(front_chain), len(bodies)))
    for k, v in ints:
        ws[k][0] = v
    for k, v in scalars_i + scalars_f:
        ws[k] = v
    ws["rear_mask"][0], ws["front_mask"][0] = rear_mask, front_mask
    ws["front_placements"][0] = front_placements
    for b, (chain, placements, kinds, body_mass, lever) in enumerate(bodies):
        ws["body_lengths"][0][b] = len(chain)
        ws["body_chains"][0][b, :len(chain)] = chain
        ws["body_kinds"][0][b, :len(chain)] = kinds
        ws["body_placements"][0][b, :len(chain)] = placements
        ws["body_masses"][0][b] = body_mass
        ws["body_levers"][0][b] = lever
    return ws


@_kernel
def stage_configure(ws, y):
    """The configuration of ``y`` in the workspace: :func:`load_state` (pitch at its warm start, rear
    contact at the origin, its x and y kept in ``x0``, ``y0``), then :func:`pitch_solve` from the
    front wheel placement at the guess by :func:`chain_placement`; the solved pitch becomes the next
    warm start.  Returns the status of the pitch solve."""
    w = ws[0]
    load_state(y, w.iq, w.i_x, w.i_y, w.i_pitch, w.pitch, w.q, w.nu, w.u)
    for i in range(w.iq.shape[0]):
        if w.iq[i] == w.i_x:
            w.x0 = y[i]
        elif w.iq[i] == w.i_y:
            w.y0 = y[i]
    chain_placement(w.q, w.front_chain, w.front_placements, w.front_kinds, w.H, w.work)
    status, _ = pitch_solve(w.q, w.H, w.i_yaw, w.i_lean, w.i_pitch, w.rR, w.rF, w.geo, 40)
    if status == PITCH_OK:
        w.pitch = w.q[w.i_pitch]
        # The front geometry anew at the solved pitch, so that it is a function of the configuration
        # alone, not of the Newton path from the guess (the rotation by delta rounds differently).
        H = w.H
        chain_placement(w.q, w.front_chain, w.front_placements, w.front_kinds, H, w.work)
        if not _set_geometry(w.geo, GEO_BLOCK, H[0, 3], H[1, 3], H[2, 3], H[0, 1], H[1, 1], H[2, 1], w.rF):
            return PITCH_FLAT
    return status


@_kernel
def stage_rates(ws, J):
    """:func:`dependent_rates` on the workspace.  Returns (pivot ratio, sign of ``det A_d``)."""
    w = ws[0]
    return dependent_rates(J, w.geo, w.rear_mask, w.front_mask, w.dep, w.ind, w.u, w.A, w.LU, w.piv, w.X, w.qdot,
                           w.work)


@_kernel
def stage_accelerations(ws, J, M, h, tau, ydot):
    """:func:`accelerations` on the workspace; the state derivative into ``ydot``."""
    w = ws[0]
    return accelerations(J, M, h, tau, w.qdot, w.geo, w.rear_chain, w.front_chain, w.dep, w.ind, w.nu, w.LU, w.piv,
                         w.X, w.zeta, w.s, w.udot, w.qddot, w.work, w.iq, ydot)


@_kernel
def stage_outputs(ws, J, M, h, tau, Hr, Hf, drag_z, constant_speed, applied_drive, out):
    """:func:`sample_outputs` on the workspace, the rear contact at the state's ``x0``, ``y0``, with
    the mass centre from :func:`mass_centre_z`."""
    w = ws[0]
    com_z, acom_z = mass_centre_z(w.q, w.qdot, w.qddot, J, w.body_chains, w.body_lengths, w.body_placements,
                                  w.body_kinds, w.body_masses, w.body_levers, w.work)
    sample_outputs(M, h, tau, w.q, w.qdot, w.qddot, w.dep, w.LU, w.piv, w.A, w.i_x, w.i_y, w.i_pitch, w.i_rear_wheel,
                   constant_speed, applied_drive, Hr, Hf, w.rR, w.rF, w.mass, w.g, w.x0, w.y0, com_z, acom_z, drag_z,
                   w.geo, out, w.work[:40])


@_kernel
def stage_singularity(ws, J):
    """:func:`singularity` at the workspace's configuration (after :func:`stage_configure` and the
    Jacobian)."""
    w = ws[0]
    return singularity(J, w.geo, w.rear_mask, w.front_mask, w.dep, w.A, w.Ad, w.piv2, w.work)


@_kernel
def stage_singularity_near(ws, y, tol):
    """:func:`singularity_near` of the last evaluation's rows."""
    w = ws[0]
    return singularity_near(y, w.iq, w.i_x, w.i_y, w.q, tol, w.A, w.dep, w.Ad, w.piv2, w.work)


@_kernel
def nordsieck(yh, x, out):
    """``out = sum_j yh[:, j] x^j`` (Horner): a Nordsieck-history interpolant, such as LSODA's dense
    output, at the scaled time ``x = (t - t_n) / h``."""
    n, k = yh.shape
    for i in range(n):
        acc = yh[i, k - 1]
        for j in range(k - 2, -1, -1):
            acc = acc * x + yh[i, j]
        out[i] = acc
