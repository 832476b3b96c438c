"""The nonlinear model against an independent multibody code at a generic large-angle state.

The reference data, the mapping to this project's coordinates and the tolerances are in
:mod:`bicycle_mb.verification.basu_mandal2007` (one copy, shared with ``verify``'s
``nonlinear_reference`` check); its docstring derives them.  Every sign of the mapping is exercised
here (a wrong steer sign alone moves the pitch by 2.3e-2 rad; a wrong rate sign moves the yaw rate or
an acceleration by O(1)).

Compared: the pitch from our front contact solve and the wheel centre height (configuration); the
rates from our no-slip solve; the nine accelerations of ``Bicycle.evaluate`` (constant energy, no
loads) and the same nine from the integrated system (``ReducedODE``, the compiled kernels).  The
round-off grows with the distance from the ground origin (~7e-12 on the accelerations at 100 m: the
tree works in absolute ground coordinates), so the reference state is evaluated at the origin, as in
Table 1.

Observed: every error is below a quarter of its tolerance; 12.4-14.3 significant digits, except the
small pitch rate phi' (0.0119..., 12 significant figures printed; error 2.7e-14, 11.6 digits).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from bicycle_mb.model.dynamics import Bicycle
from bicycle_mb.model.parameters import benchmark_parameters
from bicycle_mb.verification import basu_mandal2007 as bm
from bicycle_mb.verification.basu_mandal2007 import (BASU_ACCELERATIONS, BASU_STATE, INVARIANT, ROUNDOFF)


@pytest.fixture(scope="module")
def bike() -> Bicycle:
    return Bicycle(benchmark_parameters())


@pytest.fixture(scope="module")
def inputs() -> dict:
    return bm.inputs()


@pytest.fixture(scope="module")
def ours(bike, inputs) -> dict:
    return bm.basu_quantities(bike, inputs)


@pytest.fixture(scope="module")
def input_rounding(bike, inputs) -> dict:
    """Bound on each quantity's change from the rounding of the five printed inputs
    (:func:`bicycle_mb.verification.basu_mandal2007.input_rounding`)."""
    return bm.input_rounding(bike, inputs)


def _check(check_printed, ours, input_rounding, name, printed):
    # Tolerance = half a unit in the printed 13th decimal (reference rounding) + 4 ulps (conftest)
    # + propagated rounding of the printed inputs + our round-off allowance.
    check_printed(ours[name], printed, extra=input_rounding[name] + ROUNDOFF, what=f"Basu-Mandal {name}")


def test_inputs_mapped(ours, inputs):
    # The mapping of the independent coordinates is exact (a sign and an offset of pi/2).
    assert ours["lean"] == math.pi / 2 - inputs["psi"]
    assert ours["steer"] == -inputs["psi_f"]
    assert ours["yaw"] == 0.0
    # X = Y = 0 as in Table 1: our contact point was placed under their wheel centre (round-off only).
    assert abs(ours["X"]) < 1e-16 and abs(ours["Y"]) < 1e-16


def test_state_is_consistent(ours):
    # Our own constraint residuals at the state (the solve's verified accuracy is 1e-13 m).
    assert ours["holonomic_residual"] < 1e-13
    assert ours["nonholonomic_residual"] < 1e-13


@pytest.mark.parametrize("name", ["phi", "Z"])
def test_configuration(check_printed, ours, input_rounding, name):
    """Their pitch phi from our front-contact solve with their lean and steer: the first check of the
    mapping and of our holonomic constraint (observed error 5.1e-14, 13.8 significant digits;
    tolerance 2.6e-13; Z: error 1e-14)."""
    _check(check_printed, ours, input_rounding, name, BASU_STATE[name])


@pytest.mark.parametrize("name", ["theta_d", "phi_d", "beta_f_d", "X_d", "Y_d", "Z_d"])
def test_dependent_rates(check_printed, ours, input_rounding, name):
    """Rates from our no-slip solve (observed errors <= 4.6e-14, 12.4-14.3 significant digits;
    tolerances 2.7e-13 to 4.9e-13)."""
    _check(check_printed, ours, input_rounding, name, BASU_STATE[name])


@pytest.mark.parametrize("name", list(BASU_ACCELERATIONS))
def test_accelerations(check_printed, ours, input_rounding, name):
    """Constant-energy accelerations, no applied loads (observed errors: 5.3e-13 on the steer
    acceleration, 12.9 significant digits; the others <= 2.6e-13, 12.5-13.9 digits; tolerances
    5.2e-13 to 2.3e-12, mostly the propagated rounding of the printed inputs)."""
    _check(check_printed, ours, input_rounding, name, BASU_ACCELERATIONS[name])


def test_round_off_allowance(bike, inputs, ours):
    """The same motion, turned in yaw and moved a little on the ground, takes a different round-off
    path through the model; its heading-invariant quantities agree with the original inside
    ROUNDOFF (measured <= 4e-14), which is what the allowance in the other tests assumes."""
    for yaw in (1.0, -2.5):
        turned = bm.basu_quantities(bike, inputs, yaw=yaw, shift=(0.3, -0.2))
        worst = max(abs(turned[k] - ours[k]) for k in INVARIANT)
        assert worst < ROUNDOFF, f"yaw {yaw}: round-off {worst:.3g} larger than assumed"
        # The heading-dependent ones rotate with the heading: |(X', Y')| and |(X'', Y'')| are invariant.
        for a, b in (("X_d", "Y_d"), ("X_dd", "Y_dd")):
            assert abs(np.hypot(turned[a], turned[b]) - np.hypot(ours[a], ours[b])) < ROUNDOFF


@pytest.fixture(scope="module")
def integrated(bike, inputs) -> dict:
    """The accelerations at the same state from the integrated system that every simulation and
    linearization uses (ReducedODE and its compiled kernels), not from Bicycle.evaluate."""
    return bm.integrated_accelerations(bike, inputs)


def test_tolerances_match_the_tests(input_rounding):
    # verify's nonlinear_reference uses bm.tolerances; they are the tolerances asserted here.
    # Half a unit in the 13th printed decimal + 4 ulps of the printed value + input rounding + ROUNDOFF,
    # the tolerance of check_printed (conftest) with the extra of _check.
    tol = bm.tolerances(input_rounding)
    for name, printed in {**BASU_STATE, **BASU_ACCELERATIONS}.items():
        expected = 0.5e-13 + 4 * float(np.spacing(abs(float(printed)))) + input_rounding[name] + ROUNDOFF
        assert tol[name] == pytest.approx(expected, rel=1e-15)


def test_applicability():
    ok, why = bm.applicable(benchmark_parameters())
    assert ok and why == ""
    other = benchmark_parameters().replace(rF=0.35 + 1e-6)
    ok, why = bm.applicable(other)
    assert not ok and "rF" in why


@pytest.mark.parametrize("name", list(BASU_ACCELERATIONS))
def test_integrated_system_accelerations(check_printed, integrated, input_rounding, name):
    """The same nine accelerations from the integrated system (the compiled fast path), with the
    same tolerances as test_accelerations."""
    _check(check_printed, integrated, input_rounding, name, BASU_ACCELERATIONS[name])
