"""The nonlinear model against an independent multibody code at a generic large-angle state.

Reference
---------
Basu-Mandal, P., Chatterjee, A. & Papadopoulos, J. M. (2007), "Hands-free circular motions of a
benchmark bicycle", Proc. R. Soc. A 463, 1983-2003, Table 1: one state of the Meijaard et al. (2007)
benchmark bicycle (the parameters of ``benchmark_parameters()``, g = 9.81 m/s^2, no applied loads,
rear wheel free) and the accelerations there, printed to 13 decimals (their table marks 12-14
significant figures as confirmed).  The same numbers are reproduced, in Moore's (2012) coordinates,
by J. K. Moore's DynamicistToolKit (``dtk/bicycle.py``: ``basu_table_one_input``,
``basu_table_one_output``, ``basu_sig_figs``, ``basu_to_moore_input``, ``moore_to_basu``) and by
SymBRiM (mechmotum/symbrim, ``tests/bicycle/test_whipple_bicycle.py``, ``test_basu_mandal``).  Only
the printed numbers are used here; the mapping to this project is derived below and every sign of
it is exercised by the tests (a wrong steer sign alone moves the pitch by 2.3e-2 rad; a wrong rate
sign moves the yaw rate or an acceleration by O(1)).

Basu-Mandal's coordinates
-------------------------
Inertial axes (X, Y, Z) with Z up and X backward; (X, Y, Z) is the rear wheel *centre*; theta
heading, psi lean (pi/2 upright), phi rear frame pitch (pi upright), psi_f steer, beta_r / beta_f
wheel rotations relative to the rear frame / front frame; the speeds are the coordinates' time
derivatives.  Table 1 has X = Y = theta = beta_r = beta_f = 0.

Mapping to this project (x forward, y right, z down; :mod:`bicycle_mb.model.conventions`)
----------------------------------------------------------------------------------
It is the composition of two maps.

1. Basu-Mandal -> Moore (2012), as published with DynamicistToolKit and used by SymBRiM:
   q3 = -theta, q4 = pi/2 - psi, q5 = pi - phi + lam, q6 = -beta_r, q7 = -psi_f, q8 = -beta_f, and
   the same signs for the rates.
2. Moore -> this project.  Moore's rear frame is yawed by q3 about the downward ground z, rolled by
   q4 about the yawed x and pitched by q5 about the rolled y, with its z axis *along the steer axis*
   (so q5 = lam upright); the rear wheel turns by q6 about the rear frame's y, the front frame by q7
   about the (downward) steer axis, the front wheel by q8 about the front frame's y.  That is our
   sequence with our senses, except that our pitch is zero upright: pitch = q5 - lam.

Hence::

    yaw         = -theta                 lean        = pi/2 - psi
    pitch       = pi - phi               steer       = -psi_f
    rear_wheel  = -beta_r                front_wheel = -beta_f

with the same relations for the rates and accelerations.  Their position is the rear wheel centre,
ours the rear contact point.  From our kinematics the centre is rR from the contact along the
leaned frame's upward in-plane unit vector -R_z(yaw) R_x(lean) e_z = (sin(yaw) sin(lean),
-cos(yaw) sin(lean), -cos(lean)); with X = -x, Y = y, Z = -z::

    X = -x + rR sin(yaw) sin(lean)
    Y =  y + rR cos(yaw) sin(lean)
    Z =      rR cos(lean)

and X', Y', Z', X'', Y'', Z'' are these differentiated in time (:func:`_wheel_centre`).  To put the
centre at X = Y = 0 as in Table 1 we take yaw = 0, x = 0, y = -rR sin(lean).

Independent inputs: lean (psi), steer (psi_f), lean, steer and rear wheel rates (psi', psi_f',
beta_r').  Everything else is compared:

* configuration: pitch from our front contact (holonomic) solve against their phi, and the wheel
  centre height Z (a check of the lean mapping and of rR);
* rates from our no-slip solve: yaw (theta'), pitch (phi'), front wheel (beta_f'), and the wheel
  centre velocity X', Y', Z' (checks the rear contact velocity x', y');
* accelerations of ``Bicycle.evaluate(state, Loads(), "constant-energy")``: all nine of Table 1;
* the same nine from the integrated system (``ReducedODE``, the compiled kernels every simulation
  and linearization uses).

Tolerances
----------
Each comparison allows (i) half a unit in the 13th decimal, the rounding of the printed reference;
(ii) the effect of the rounding of the five printed *inputs* (half a unit in the 13th decimal each),
propagated linearly through our model with central-difference sensitivities (up to ~2e-12 on the
accelerations: the steer acceleration changes by ~20 per rad of lean); (iii) our own round-off,
``ROUNDOFF`` = 2e-13, an allowance checked below by re-evaluating the same motion rotated in yaw and
moved by a few decimetres on the ground (measured <= 4e-14; a 5x margin for other builds of
Pinocchio and BLAS).  The round-off grows with the distance from the ground origin (~7e-12 on the
accelerations at 100 m: the tree works in absolute ground coordinates), so the reference state is
evaluated at the origin, as in Table 1.

Observed: every error is below a quarter of its tolerance; 12.4-14.3 significant digits, except the
small pitch rate phi' (0.0119..., 12 significant figures printed; error 2.7e-14, 11.6 digits).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from bicycle_mb.model.dynamics import Bicycle, Loads
from bicycle_mb.model.reduced_ode import ReducedODE
from bicycle_mb.model.parameters import benchmark_parameters

#: Table 1 of Basu-Mandal et al. (2007), as printed: independent coordinates and speeds.
BASU_INPUTS = {
    "psi": "0.9501292851472",
    "psi_f": "0.2311385135743",
    "psi_d": "0.6068425835418",
    "psi_f_d": "0.4859824687093",
    "beta_r_d": "8.9129896614890",
}
#: Table 1, as printed: the dependent quantities of the state (theta = beta_r = beta_f = X = Y = 0).
BASU_STATE = {
    "phi": "3.1257073014894",
    "Z": "0.2440472102925",
    "theta_d": "0.7830033527065",
    "phi_d": "-0.0119185528069",
    "beta_f_d": "8.0133620584155",
    "X_d": "-2.8069345714545",
    "Y_d": "-0.1480982396001",
    "Z_d": "0.1058778746261",
}
#: Table 1, as printed: the accelerations.
BASU_ACCELERATIONS = {
    "X_dd": "-0.5041626315047",
    "Y_dd": "-0.3449706619454",
    "Z_dd": "-1.4604528332980",
    "theta_dd": "0.8353281706379",
    "psi_dd": "-7.8555281128244",
    "phi_dd": "0.1205543897884",
    "psi_f_dd": "-4.6198904039403",
    "beta_r_dd": "1.8472554144217",
    "beta_f_dd": "2.4548072904550",
}
PRINTED_DECIMALS = 13
INPUT_HALF_UNIT = 0.5 * 10.0 ** -PRINTED_DECIMALS
#: Allowance for our own round-off (see test_round_off_allowance).
ROUNDOFF = 2e-13
#: Quantities that do not depend on the heading or the position on the ground.
INVARIANT = ("phi", "Z", "theta_d", "phi_d", "beta_f_d", "Z_d", "Z_dd", "theta_dd", "psi_dd", "phi_dd",
             "psi_f_dd", "beta_r_dd", "beta_f_dd")


def _wheel_centre(q: dict, qd: dict, qdd: dict, rR: float) -> dict:
    """Basu-Mandal's rear wheel centre (X, Y, Z, Z up, X backward) and its first two derivatives from
    our contact point coordinates and yaw, lean (see the module docstring)."""
    sy, cy = math.sin(q["yaw"]), math.cos(q["yaw"])
    sl, cl = math.sin(q["lean"]), math.cos(q["lean"])
    w, l = qd["yaw"], qd["lean"]
    wd, ld = qdd["yaw"], qdd["lean"]
    return {
        "X": -q["x"] + rR * sy * sl,
        "Y": q["y"] + rR * cy * sl,
        "Z": rR * cl,
        "X_d": -qd["x"] + rR * (cy * sl * w + sy * cl * l),
        "Y_d": qd["y"] + rR * (-sy * sl * w + cy * cl * l),
        "Z_d": -rR * sl * l,
        "X_dd": -qdd["x"] + rR * (-sy * sl * (w * w + l * l) + 2.0 * cy * cl * w * l + cy * sl * wd + sy * cl * ld),
        "Y_dd": qdd["y"] + rR * (-cy * sl * (w * w + l * l) - 2.0 * sy * cl * w * l - sy * sl * wd + cy * cl * ld),
        "Z_dd": -rR * (cl * l * l + sl * ld),
    }


def _basu_quantities(bike: Bicycle, inputs: dict, yaw: float = 0.0, shift=(0.0, 0.0)) -> dict:
    """Our model at Basu-Mandal's state, every quantity expressed in their coordinates."""
    rR = bike.parameters.rR
    lean = math.pi / 2 - inputs["psi"]
    x = rR * math.sin(yaw) * math.sin(lean) + shift[0]      # so that X = -shift[0]
    y = -rR * math.cos(yaw) * math.sin(lean) + shift[1]     # so that Y = shift[1]
    state = bike.state(lean=lean, steer=-inputs["psi_f"], yaw=yaw, x=x, y=y,
                       lean_rate=-inputs["psi_d"], steer_rate=-inputs["psi_f_d"],
                       rear_wheel_rate=-inputs["beta_r_d"])
    ev = bike.evaluate(state, Loads(), "constant-energy")
    q, qd, qdd = state.coordinates, state.rates, ev.accelerations
    out = _wheel_centre(q, qd, qdd, rR)
    out.update(
        phi=math.pi - q["pitch"], theta_d=-qd["yaw"], phi_d=-qd["pitch"], beta_f_d=-qd["front_wheel"],
        theta_dd=-qdd["yaw"], psi_dd=-qdd["lean"], phi_dd=-qdd["pitch"], psi_f_dd=-qdd["steer"],
        beta_r_dd=-qdd["rear_wheel"], beta_f_dd=-qdd["front_wheel"],
        holonomic_residual=ev.holonomic_residual, nonholonomic_residual=ev.nonholonomic_residual,
        yaw=q["yaw"], lean=q["lean"], steer=q["steer"],
    )
    return out


@pytest.fixture(scope="module")
def bike() -> Bicycle:
    return Bicycle(benchmark_parameters())


@pytest.fixture(scope="module")
def inputs() -> dict:
    return {k: float(v) for k, v in BASU_INPUTS.items()}


@pytest.fixture(scope="module")
def ours(bike, inputs) -> dict:
    return _basu_quantities(bike, inputs)


@pytest.fixture(scope="module")
def input_rounding(bike, inputs) -> dict:
    """Bound on each quantity's change when the five printed inputs move by their rounding (half a
    unit in the 13th decimal): sum over inputs of |d quantity / d input| * half unit, the
    derivatives by central differences (step 1e-6; truncation error ~1e-12 relative, negligible)."""
    h = 1e-6
    bound = {k: 0.0 for k in (*BASU_STATE, *BASU_ACCELERATIONS)}
    for name in inputs:
        plus, minus = dict(inputs), dict(inputs)
        plus[name] += h
        minus[name] -= h
        qp, qm = _basu_quantities(bike, plus), _basu_quantities(bike, minus)
        for k in bound:
            bound[k] += abs(qp[k] - qm[k]) / (2 * h) * INPUT_HALF_UNIT
    return bound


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
        turned = _basu_quantities(bike, inputs, yaw=yaw, shift=(0.3, -0.2))
        worst = max(abs(turned[k] - ours[k]) for k in INVARIANT)
        assert worst < ROUNDOFF, f"yaw {yaw}: round-off {worst:.3g} larger than assumed"
        # The heading-dependent ones rotate with the heading: |(X', Y')| and |(X'', Y'')| are invariant.
        for a, b in (("X_d", "Y_d"), ("X_dd", "Y_dd")):
            assert abs(np.hypot(turned[a], turned[b]) - np.hypot(ours[a], ours[b])) < ROUNDOFF


@pytest.fixture(scope="module")
def integrated(bike, inputs) -> dict:
    """The accelerations at the same state from the integrated system that every simulation and
    linearization uses (ReducedODE and its compiled kernels), not from Bicycle.evaluate."""
    rR = bike.parameters.rR
    lean = math.pi / 2 - inputs["psi"]
    state = bike.state(lean=lean, steer=-inputs["psi_f"], x=0.0, y=-rR * math.sin(lean),
                       lean_rate=-inputs["psi_d"], steer_rate=-inputs["psi_f_d"], rear_wheel_rate=-inputs["beta_r_d"])
    ode = ReducedODE(bike, "constant-energy")
    ode.pitch_guess = state.coordinate("pitch")
    ode.outputs(0.0, ode.y_from_state(state))
    names = list(state.coordinates)
    qdd = dict(zip(names, ode.qddot.tolist()))
    out = _wheel_centre(state.coordinates, state.rates, qdd, rR)
    out.update(theta_dd=-qdd["yaw"], psi_dd=-qdd["lean"], phi_dd=-qdd["pitch"], psi_f_dd=-qdd["steer"],
               beta_r_dd=-qdd["rear_wheel"], beta_f_dd=-qdd["front_wheel"])
    return out


@pytest.mark.parametrize("name", list(BASU_ACCELERATIONS))
def test_integrated_system_accelerations(check_printed, integrated, input_rounding, name):
    """The same nine accelerations from the integrated system (the compiled fast path), with the
    same tolerances as test_accelerations."""
    _check(check_printed, integrated, input_rounding, name, BASU_ACCELERATIONS[name])
