"""The linear checks of :func:`bicycle_mb.verification.verify.verify` on a model with extra coordinates.

Appendix A describes the Whipple bicycle only, so on a model with revolute bodies
(:mod:`bicycle_mb.model.bodies`) the checks against it (``linearization_*``, ``eigenvalues``,
``characteristic_speeds``) are reported not applicable, saying why.  What still holds is SPACAR's
other test: the constant-speed and the constant-energy linearizations of the same nonlinear model must
agree, for the lateral subsystem has the same first-order equations in both modes (the rear-wheel rate
does not change to first order).  ``modes`` compares the two lateral state matrices
(:func:`bicycle_mb.linear.state_matrix.lateral_state_matrix`), entry by entry, against the sum of their
finite-difference bounds and the model's own rounding of its data (``64 eps`` of the entry's row scale,
the allowance :mod:`bicycle_mb.linear.linearize` derives for it, item 3).  It passes when every entry is
within its allowance; ``worst`` and the threshold are the difference and the allowance, relative to the
row's largest entry, of the entry nearest its allowance.  The constant-speed matrix is then the linear model the small-deviation runs
are compared with.
"""

from __future__ import annotations

import math

import numpy as np

from ..linear.state_matrix import StateMatrix, lateral_state_matrix
from ..model.dynamics import CONSTANT_ENERGY, CONSTANT_SPEED, Bicycle
from .records import Check, not_applicable

__all__ = ["assembled_linear_checks", "MODEL_ROUNDING", "DEFAULT_SPEED"]

#: The model's own rounding of its data, relative to the row scale (:mod:`bicycle_mb.linear.linearize`).
MODEL_ROUNDING = 64 * float(np.finfo(float).eps)
#: Speed (m/s) of the linear checks and small-deviation runs when none is asked (there is no analytic
#: self-stable range to take the middle of).
DEFAULT_SPEED = 5.0

_ANALYTIC = ("linearization_constant_energy", "linearization_constant_speed", "eigenvalues", "characteristic_speeds")


def modes_check(name: str, description: str, cs: StateMatrix, ce: StateMatrix) -> Check:
    """The two modes' lateral state matrices against each other (module docstring)."""
    diff = np.abs(cs.A - ce.A)
    scale = np.max(np.abs(cs.A), axis=1, keepdims=True) * np.ones_like(cs.A)
    allowed = cs.A_bound + ce.A_bound + MODEL_ROUNDING * scale
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(diff == 0, 0.0, diff / allowed)
    i, j = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
    names = cs.state_names
    # Reported at the entry nearest its allowance: its difference and allowance relative to the row scale.
    worst, threshold = float(diff[i, j] / scale[i, j]), float(allowed[i, j] / scale[i, j])
    return Check(name, description, worst, threshold, bool(np.all(ratio <= 1.0)),
                 {"method": "numerical", "state": list(names), "constant_speed": cs.A.tolist(),
                  "constant_energy": ce.A.tolist(), "worst_entry": [names[i], names[j]],
                  "largest_ratio": float(ratio[i, j]), "speed": cs.speed})


def assembled_linear_checks(bicycle: Bicycle, speed: float, what: dict) -> tuple[list, StateMatrix]:
    """The linear checks on a model with extra coordinates, and its constant-speed lateral state matrix."""
    extra = ", ".join(bicycle.layout.extra)
    why = (f"Appendix A describes the Whipple bicycle; this model has extra coordinates ({extra}): its "
           f"linearization is checked between the two modes instead")
    checks = [not_applicable(n, what[n], math.nan, why) for n in _ANALYTIC]
    cs = lateral_state_matrix(bicycle, speed=speed, mode=CONSTANT_SPEED)
    ce = lateral_state_matrix(bicycle, speed=speed, mode=CONSTANT_ENERGY)
    checks.append(modes_check("modes", f"constant-speed vs constant-energy lateral state matrix at {speed:g} m/s "
                              f"(numerical; threshold: their bounds plus the model's rounding)", cs, ce))
    return checks, cs
