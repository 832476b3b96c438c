"""Accelerations stage: the velocity-product terms, the null-space solve for the independent
accelerations, and the contact multipliers (ground forces)."""

from __future__ import annotations

import math

import numpy as np

from .geometry import (GEO_AXLE, GEO_BLOCK, GEO_CENTRE, GEO_DIRECTION, GEO_HORIZONTAL, GEO_POINT,
                       GEO_RADIUS)
from .jit import kernel
from .linalg import lu_solve, lu_solve_transposed


@kernel
def chain_terms(J, qdot, chain, out, k):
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


@kernel
def wheel_zeta(geo, k, t, i, zeta, first_row, rows):
    """Velocity-product terms of one wheel (formula of :func:`bicycle_mb.model.contact._wheel_zeta`) from
    its ``V`` and ``dJ/dt q'`` at ``t[i:i + 12]``; rows ``first_row .. first_row + rows - 1``."""
    vx, vy, vz, wx, wy, wz = t[i], t[i + 1], t[i + 2], t[i + 3], t[i + 4], t[i + 5]
    bx, by, bz, alx, aly, alz = t[i + 6], t[i + 7], t[i + 8], t[i + 9], t[i + 10], t[i + 11]
    cx, cy, cz = geo[k + GEO_CENTRE], geo[k + GEO_CENTRE + 1], geo[k + GEO_CENTRE + 2]
    ax, ay, az = geo[k + GEO_AXLE], geo[k + GEO_AXLE + 1], geo[k + GEO_AXLE + 2]
    dx, dy, dz = geo[k + GEO_DIRECTION], geo[k + GEO_DIRECTION + 1], geo[k + GEO_DIRECTION + 2]
    Px, Py, Pz = geo[k + GEO_POINT], geo[k + GEO_POINT + 1], geo[k + GEO_POINT + 2]
    vcx, vcy, vcz = vx + wy * cz - wz * cy, vy + wz * cx - wx * cz, vz + wx * cy - wy * cx
    adx, ady, adz = wy * az - wz * ay, wz * ax - wx * az, wx * ay - wy * ax
    nx, ny, nz = -adz * ax - az * adx, -adz * ay - az * ady, -adz * az - az * adz
    dn = dx * nx + dy * ny + dz * nz
    r_h = geo[k + GEO_RADIUS] / geo[k + GEO_HORIZONTAL]
    Pdx, Pdy, Pdz = vcx + r_h * (nx - dx * dn), vcy + r_h * (ny - dy * dn), vcz + r_h * (nz - dz * dn)
    zeta[first_row] = bx + aly * Pz - alz * Py + wy * Pdz - wz * Pdy
    zeta[first_row + 1] = by + alz * Px - alx * Pz + wz * Pdx - wx * Pdz
    if rows == 3:
        zeta[first_row + 2] = bz + alx * Py - aly * Px + wx * Pdy - wy * Pdx


@kernel
def accelerations(J, M, h, tau, qdot, geo, rear_chain, front_chain, dep, ind, nu, LU, piv, X,
                  zeta, s, udot, qddot, work, iq, ydot, T, MT, f, R, g, Ms):
    """Independent accelerations ``u'`` (first ``nu`` independent speeds; the others' rates held)
    from the null-space form ``T^T M T u' = T^T (tau - h - M s)``, with ``T`` the rate map (``T_ind =
    I``, ``T_dep = -X``) and ``s`` the particular acceleration (``A s = -zeta``, ``s_ind = 0``).
    Also fills ``zeta`` (5), ``s``, ``qddot = T u' + s`` (8) and the state derivative ``ydot``: the
    rates of the coordinates ``iq``, then ``u'``.  Uses the upper triangle of ``M``.  Scratch (their
    first ``nu`` columns): ``T`` and ``MT = M T`` (n, >= nu), ``f`` (n), ``R`` (>= nu, >= nu, the
    reduced mass matrix and its Cholesky factor), ``g`` (>= nu, the reduced force) and ``Ms`` (n, n, M's
    upper triangle mirrored).  Returns False if the reduced mass matrix is singular."""
    n = M.shape[0]
    m = dep.shape[0]
    t = work[:24]
    # (Offsets as np.int64 and chains sliced: one compiled version of each helper, see jit.py.)
    chain_terms(J, qdot, rear_chain[:], t, np.int64(0))
    chain_terms(J, qdot, front_chain[:], t, np.int64(12))
    wheel_zeta(geo, np.int64(0), t, np.int64(0), zeta, np.int64(0), np.int64(2))
    wheel_zeta(geo, np.int64(GEO_BLOCK), t, np.int64(12), zeta, np.int64(2), np.int64(3))
    x = work[24:24 + m]
    for i in range(m):
        work[40 + i] = -zeta[i]
    lu_solve(LU, piv, work[40:40 + m], x)
    for j in range(n):
        s[j] = 0.0
    for i in range(m):
        s[dep[i]] = x[i]
    # T (n, nu) and the force f = tau - h - M s
    for c in range(nu):
        for j in range(n):
            T[j, c] = 0.0
        T[ind[c], c] = 1.0
        for i in range(m):
            T[dep[i], c] = -X[i, c]
    # (M's upper triangle, mirrored into the full matrix once: straight loops below, the same products.)
    for j in range(n):
        for i in range(j + 1):
            Ms[i, j] = Ms[j, i] = M[i, j]
    for i in range(n):
        acc = tau[i] - h[i]
        for j in range(n):
            acc -= Ms[i, j] * s[j]
        f[i] = acc
        for c in range(nu):
            a = 0.0
            for j in range(n):
                a += Ms[i, j] * T[j, c]
            MT[i, c] = a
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


@kernel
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
    lu_solve_transposed(LU, piv, b, lam, work[m:2 * m])
    drive = residual[i_rear_wheel]
    for i in range(m):
        drive -= A[i, i_rear_wheel] * lam[i]
    return drive
