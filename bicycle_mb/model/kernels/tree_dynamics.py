"""The tree's kinematics and dynamics in compiled code, for the output rows evaluated in batches.

An evaluation of the integrated system asks Pinocchio for the joint Jacobians, the mass matrix and
the nonlinear effects (three calls from Python, :mod:`bicycle_mb.model.reduced_ode`).  A batch of
output rows (:func:`bicycle_mb.model.kernels.stages.stage_rows`) runs in one compiled call instead,
on the same quantities computed here from the same model data (Pinocchio's joint placements, joint
kinds and body inertias, copied into the workspace): the tests check each against Pinocchio at random
configurations of every shipped bicycle.

Spatial vectors are Pinocchio's world-frame ones, taken at the world origin, linear part first: a
motion ``(v, w)`` (``v`` the velocity of the body point at the origin), a force ``(f, n)`` (``n`` the
moment about the origin).  A joint's column of the Jacobian ``J`` (6 x nv) is its motion subspace in
the world: ``(a, 0)`` for a prismatic joint along the world axis ``a``, ``(p x a, a)`` for a revolute
one about ``a`` through ``p``.  A body's spatial inertia at the origin is kept as its mass ``m``, first
moment ``h = m c`` (``c`` the mass centre) and rotational inertia about the origin ``I_O = I_c + m
(|c|^2 1 - c c^T)``: it maps a motion to the momentum ``(m v - h x w, I_O w + h x v)``, and inertias add
(a composite body's is the sum).  References: Featherstone, Rigid Body Dynamics Algorithms (2008),
chapters 2 and 5-6 (the composite-rigid-body and recursive Newton-Euler algorithms), in this
single-frame form.
"""

from __future__ import annotations

import math

from .jit import kernel

#: Layout of one spatial inertia in the workspace's inertia rows: mass, first moment (3), the
#: rotational inertia about the origin's upper triangle (xx, xy, xz, yy, yz, zz).
INERTIA_SIZE = 10


@kernel
def tree_kinematics(q, parents, kinds, idx, placements, oM, JT):
    """Every joint's world placement after its motion into ``oM[t]`` (4x4) and its Jacobian column into
    ``JT[idx[t]]`` (6: ``JT`` is ``J`` transposed), joint ``t`` of the tree having the parent
    ``parents[t]`` (-1: the world; parents come first), the kind ``kinds[t]``
    (:data:`bicycle_mb.model.kernels.JOINT_KINDS`), the coordinate ``idx[t]`` and the placement in
    its parent ``placements[t]``.  Pinocchio's ``forwardKinematics`` and ``computeJointJacobians``."""
    n = parents.shape[0]
    for t in range(n):
        P = placements[t]
        p = parents[t]
        for i in range(3):
            if p < 0:
                r0, r1, r2, pt = 1.0 if i == 0 else 0.0, 1.0 if i == 1 else 0.0, 1.0 if i == 2 else 0.0, 0.0
            else:
                r0, r1, r2, pt = oM[p, i, 0], oM[p, i, 1], oM[p, i, 2], oM[p, i, 3]
            for j in range(3):
                oM[t, i, j] = r0 * P[0, j] + r1 * P[1, j] + r2 * P[2, j]
            oM[t, i, 3] = r0 * P[0, 3] + r1 * P[1, 3] + r2 * P[2, 3] + pt
        for j in range(3):
            oM[t, 3, j] = 0.0
        oM[t, 3, 3] = 1.0
        v = q[idx[t]]
        kind = kinds[t]
        col = JT[idx[t]]
        if kind < 3:  # prismatic along the joint frame's axis ``kind``
            for i in range(3):
                oM[t, i, 3] += oM[t, i, kind] * v
                col[i] = oM[t, i, kind]
                col[3 + i] = 0.0
        else:  # revolute about axis ``kind - 3``: the two other columns turn by v
            axis = kind - 3
            a, b = (axis + 1) % 3, (axis + 2) % 3
            c, s = math.cos(v), math.sin(v)
            for i in range(3):
                ha, hb = oM[t, i, a], oM[t, i, b]
                oM[t, i, a] = ha * c + hb * s
                oM[t, i, b] = hb * c - ha * s
            ax, ay, az = oM[t, 0, axis], oM[t, 1, axis], oM[t, 2, axis]
            px, py, pz = oM[t, 0, 3], oM[t, 1, 3], oM[t, 2, 3]
            col[0], col[1], col[2] = py * az - pz * ay, pz * ax - px * az, px * ay - py * ax
            col[3], col[4], col[5] = ax, ay, az


@kernel
def tree_inertias(parents, oM, masses, levers, inertias, body, composite):
    """Each joint's body inertia in the world (:data:`INERTIA_SIZE` numbers, module docstring) into
    ``body[t]``, and the composite inertia of the subtree it carries into ``composite[t]``, from the
    placements ``oM`` and the bodies' masses, mass centres ``levers[t]`` and rotational inertias about
    them ``inertias[t]`` (3x3), both in the joint's frame (Pinocchio's ``model.inertias``)."""
    n = parents.shape[0]
    for t in range(n):
        m = masses[t]
        R = oM[t]
        row = body[t]
        empty = m == 0.0
        for a in range(3):
            for b in range(3):
                empty = empty and inertias[t, a, b] == 0.0
        if empty:  # a joint without a body of its own (the x, y, yaw and lean joints)
            for k in range(INERTIA_SIZE):
                row[k] = 0.0
            continue
        lx, ly, lz = levers[t, 0], levers[t, 1], levers[t, 2]
        cx = R[0, 0] * lx + R[0, 1] * ly + R[0, 2] * lz + R[0, 3]
        cy = R[1, 0] * lx + R[1, 1] * ly + R[1, 2] * lz + R[1, 3]
        cz = R[2, 0] * lx + R[2, 1] * ly + R[2, 2] * lz + R[2, 3]
        row[0], row[1], row[2], row[3] = m, m * cx, m * cy, m * cz
        c2 = cx * cx + cy * cy + cz * cz
        k = 4
        for i in range(3):
            for j in range(i, 3):
                acc = 0.0  # (R I R^T)[i, j]
                for a in range(3):
                    ria = 0.0
                    for b in range(3):
                        ria += inertias[t, a, b] * R[j, b]
                    acc += R[i, a] * ria
                ci = cx if i == 0 else (cy if i == 1 else cz)
                cj = cx if j == 0 else (cy if j == 1 else cz)
                row[k] = acc + m * ((c2 if i == j else 0.0) - ci * cj)
                k += 1
    for t in range(n):
        for k in range(INERTIA_SIZE):
            composite[t, k] = body[t, k]
    for t in range(n - 1, -1, -1):
        p = parents[t]
        if p >= 0:
            for k in range(INERTIA_SIZE):
                composite[p, k] += composite[t, k]


@kernel
def momentum(Y, vx, vy, vz, wx, wy, wz):
    """The momentum ``(m v - h x w, I_O w + h x v)`` of the spatial inertia ``Y`` (its
    :data:`INERTIA_SIZE` numbers) moving with the motion ``(v, w)``."""
    m, hx, hy, hz = Y[0], Y[1], Y[2], Y[3]
    ixx, ixy, ixz, iyy, iyz, izz = Y[4], Y[5], Y[6], Y[7], Y[8], Y[9]
    fx = m * vx - (hy * wz - hz * wy)
    fy = m * vy - (hz * wx - hx * wz)
    fz = m * vz - (hx * wy - hy * wx)
    nx = ixx * wx + ixy * wy + ixz * wz + (hy * vz - hz * vy)
    ny = ixy * wx + iyy * wy + iyz * wz + (hz * vx - hx * vz)
    nz = ixz * wx + iyz * wy + izz * wz + (hx * vy - hy * vx)
    return fx, fy, fz, nx, ny, nz


@kernel
def tree_mass_matrix(parents, idx, JT, composite, Mt):
    """The joint-space mass matrix into ``Mt`` (whole, symmetric), by composite rigid bodies:
    ``M[idx[k], idx[t]] = S_k . (Y_t S_t)`` for every joint ``k`` supporting ``t`` (``Y_t`` the composite
    inertia of the subtree ``t`` carries, ``S`` the Jacobian columns), zero between joints on different
    branches.  Pinocchio's ``crba``."""
    n = parents.shape[0]
    for i in range(Mt.shape[0]):
        for j in range(Mt.shape[1]):
            Mt[i, j] = 0.0
    for t in range(n):
        S = JT[idx[t]]
        fx, fy, fz, nx, ny, nz = momentum(composite[t], S[0], S[1], S[2], S[3], S[4], S[5])
        k = t
        while k >= 0:
            Sk = JT[idx[k]]
            value = Sk[0] * fx + Sk[1] * fy + Sk[2] * fz + Sk[3] * nx + Sk[4] * ny + Sk[5] * nz
            Mt[idx[k], idx[t]] = value
            Mt[idx[t], idx[k]] = value
            k = parents[k]


@kernel
def tree_nonlinear_effects(parents, idx, JT, qdot, body, gravity, motion, h):
    """The nonlinear effects ``h(q, q')`` (Coriolis, centrifugal and gravity forces: ``M q'' + h =
    tau``) into ``h``, by recursive Newton-Euler with ``q'' = 0``: outward, each body's velocity ``V_t =
    V_parent + S_t q'_t`` and acceleration ``A_t = A_parent + V_t x S_t q'_t`` from the world's
    ``(-g, 0)`` (gravity as an upward acceleration of the base, as in Pinocchio); its force ``Y_t A_t +
    V_t x* (Y_t V_t)``; inward, each joint's ``h = S_t . F_t`` with ``F_t`` the forces of the subtree it
    carries.  ``motion`` (n, 18) is scratch: velocity, acceleration and force per joint.
    Pinocchio's ``nonLinearEffects``."""
    n = parents.shape[0]
    for t in range(n):
        S = JT[idx[t]]
        r = qdot[idx[t]]
        p = parents[t]
        row = motion[t]
        if p < 0:
            vx = vy = vz = wx = wy = wz = 0.0
            ax, ay, az, bx, by, bz = -gravity[0], -gravity[1], -gravity[2], 0.0, 0.0, 0.0
        else:
            up = motion[p]
            vx, vy, vz, wx, wy, wz = up[0], up[1], up[2], up[3], up[4], up[5]
            ax, ay, az, bx, by, bz = up[6], up[7], up[8], up[9], up[10], up[11]
        sx, sy, sz, tx, ty, tz = S[0] * r, S[1] * r, S[2] * r, S[3] * r, S[4] * r, S[5] * r
        vx, vy, vz, wx, wy, wz = vx + sx, vy + sy, vz + sz, wx + tx, wy + ty, wz + tz
        # A += V x (S q'): (w x s + v x t, w x t)
        ax += wy * sz - wz * sy + vy * tz - vz * ty
        ay += wz * sx - wx * sz + vz * tx - vx * tz
        az += wx * sy - wy * sx + vx * ty - vy * tx
        bx += wy * tz - wz * ty
        by += wz * tx - wx * tz
        bz += wx * ty - wy * tx
        row[0], row[1], row[2], row[3], row[4], row[5] = vx, vy, vz, wx, wy, wz
        row[6], row[7], row[8], row[9], row[10], row[11] = ax, ay, az, bx, by, bz
        Y = body[t]
        fx, fy, fz, nx, ny, nz = momentum(Y, ax, ay, az, bx, by, bz)
        px, py, pz, lx, ly, lz = momentum(Y, vx, vy, vz, wx, wy, wz)
        # + V x* (p, L) = (w x p, w x L + v x p)
        row[12] = fx + wy * pz - wz * py
        row[13] = fy + wz * px - wx * pz
        row[14] = fz + wx * py - wy * px
        row[15] = nx + wy * lz - wz * ly + vy * pz - vz * py
        row[16] = ny + wz * lx - wx * lz + vz * px - vx * pz
        row[17] = nz + wx * ly - wy * lx + vx * py - vy * px
    for t in range(n - 1, -1, -1):
        S = JT[idx[t]]
        F = motion[t, 12:18]
        h[idx[t]] = S[0] * F[0] + S[1] * F[1] + S[2] * F[2] + S[3] * F[3] + S[4] * F[4] + S[5] * F[5]
        p = parents[t]
        if p >= 0:
            for k in range(6):
                motion[p, 12 + k] += F[k]


@kernel
def tree_mass_centre_z(parents, idx, JT, qddot, body, gravity, motion):
    """Height of the whole tree's mass centre and its vertical acceleration at the accelerations
    ``qddot``, after :func:`tree_nonlinear_effects` (whose velocities and velocity-product
    accelerations, ``motion[:, :12]``, it reads; the forces' columns, ``motion[:, 12:]``, become the
    accelerations ``sum S q''`` of each body).  A body's mass centre ``c`` accelerates as ``a_O + alpha
    x c + w x (v_O + w x c)`` with ``(v_O, w)`` its velocity and ``(a_O, alpha)`` its acceleration (the
    velocity product terms, without the base's ``-g``, plus ``sum S q''``), as in
    :func:`bicycle_mb.model.kernels.mass_centre_z`, which does the same along each body's chain."""
    n = parents.shape[0]
    total = z = az = 0.0
    for t in range(n):
        S = JT[idx[t]]
        r = qddot[idx[t]]
        p = parents[t]
        row = motion[t]
        for k in range(6):
            row[12 + k] = (motion[p, 12 + k] if p >= 0 else 0.0) + S[k] * r
        m = body[t, 0]
        if m == 0.0:
            continue
        cx, cy, cz = body[t, 1] / m, body[t, 2] / m, body[t, 3] / m
        vx, vy, wx, wy, wz = row[0], row[1], row[3], row[4], row[5]
        a_z = row[8] + gravity[2] + row[14]
        alx, aly = row[9] + row[15], row[10] + row[16]
        vpx = vx + wy * cz - wz * cy
        vpy = vy + wz * cx - wx * cz
        total += m
        z += m * cz
        az += m * (a_z + alx * cy - aly * cx + wx * vpy - wy * vpx)
    return z / total, az / total
