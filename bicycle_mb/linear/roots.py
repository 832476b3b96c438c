"""A bracketed root of a scalar function to full double precision, with numpy only.

:mod:`bicycle_mb.linear.eigen` refines the characteristic speeds with it; importing scipy.optimize
for its brentq alone would take longer than the light commands (``analytic``, ``eig``, ``--help``) may
take in all (issue 17: under 0.2 s).
"""

from __future__ import annotations

import numpy as np

__all__ = ["refine_root"]


def refine_root(f, a: float, b: float) -> float | None:
    """Root of ``f`` in [a, b] to full double precision, or None if f does not change sign.

    The bracket shrinks until no double lies between its ends (so the result does not depend on the
    bracket it started from); the end with the smaller ``|f|`` is returned.  (scipy's brentq, used
    before, stopped at a width of ``4 eps`` of the root; the two agree to that on the shipped bicycles,
    a test checks.)  Each step is a false-position step (the secant through the bracket's ends, with the
    Illinois halving of the end that stays, so that one end cannot stall), replaced by bisection
    whenever it falls outside the bracket's middle 98 % or the bracket did not at least halve over the
    last two steps: at most about 2 x 64 evaluations, for a smooth root far fewer."""
    a, b = float(a), float(b)
    fa, fb = float(f(a)), float(f(b))
    if fa == 0.0:
        return a
    if fb == 0.0:
        return b
    if np.sign(fa) == np.sign(fb):
        return None
    ga, gb = fa, fb  # the ends' values as the false-position step uses them (Illinois-scaled)
    widths = [abs(b - a)] * 2
    side = 0
    for _ in range(400):
        width = abs(b - a)
        if np.nextafter(a, b) == b:
            break
        c = b - gb * (b - a) / (gb - ga)
        lo, hi = min(a, b), max(a, b)
        if not (lo + 0.01 * width < c < hi - 0.01 * width) or width > 0.5 * widths[-2]:
            c = 0.5 * (a + b)
        widths.append(width)
        fc = float(f(c))
        if fc == 0.0:
            return c
        if np.sign(fc) == np.sign(fb):
            b, fb, gb = c, fc, fc
            if side == 1:
                ga *= 0.5
            side = 1
        else:
            a, fa, ga = c, fc, fc
            if side == -1:
                gb *= 0.5
            side = -1
    return a if abs(fa) < abs(fb) else b
