"""The contact-geometry buffer ``geo`` the kernels share: its layout, and one wheel's geometry into it.

``geo`` (float64, :data:`GEO_SIZE`) holds one block of :data:`GEO_BLOCK` per wheel (rear at 0, front at
``GEO_BLOCK``): centre (3), unit axle (3), unit contact direction ``d`` (3), contact point (3),
``horizontal = |e_z - a_z a|``, height residual, radius; the offsets within a block are the ``GEO_*``
names below.  Formulas: :mod:`bicycle_mb.model.contact`.
"""

from __future__ import annotations

import math

from .jit import kernel

GEO_BLOCK = 15
GEO_SIZE = 2 * GEO_BLOCK
#: Offsets within a wheel's block: centre, axle, contact direction, contact point (3 each), then
#: ``|e_z - a_z a|``, the height residual and the radius.
GEO_CENTRE, GEO_AXLE, GEO_DIRECTION, GEO_POINT, GEO_HORIZONTAL, GEO_HEIGHT, GEO_RADIUS = 0, 3, 6, 9, 12, 13, 14

#: Below this ``|e_z - a_z a|`` a wheel counts as lying flat (axle vertical).
FLAT_AXLE = 1e-9


@kernel
def set_geometry(geo, k, cx, cy, cz, ax, ay, az, r):
    """Contact geometry of one wheel into ``geo[k:k + GEO_BLOCK]`` (see :class:`contact._Geometry`).
    Returns False if the wheel lies flat (axle vertical)."""
    horizontal = math.sqrt(max(0.0, 1.0 - az * az))
    if horizontal < FLAT_AXLE:
        return False
    dx, dy, dz = -az * ax / horizontal, -az * ay / horizontal, horizontal
    geo[k + 0], geo[k + 1], geo[k + 2] = cx, cy, cz
    geo[k + 3], geo[k + 4], geo[k + 5] = ax, ay, az
    geo[k + 6], geo[k + 7], geo[k + 8] = dx, dy, dz
    geo[k + 9], geo[k + 10], geo[k + 11] = cx + r * dx, cy + r * dy, cz + r * dz
    geo[k + GEO_HORIZONTAL] = horizontal
    geo[k + GEO_HEIGHT] = cz + r * horizontal
    geo[k + GEO_RADIUS] = r
    return True
