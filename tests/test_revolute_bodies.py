"""Extra bodies on revolute joints: a coordinate of their own, springs and dampers, in both paths.

The checks reuse the verification's own (:mod:`bicycle_mb.verification.nonlinear_checks`,
:mod:`bicycle_mb.verification.large_motion`), whose thresholds are derived there (the KKT condition
number times eps at each state; the DOP853 tolerances' bound on the energy; eps times the bicycle's
size for the constraints), on assembled models the Whipple tests never see: a rider whose upper body
leans about a fore-aft axis (free, sprung, damped), a basket turning about a tilted axis on the front
frame, a pendulum turning about a lateral axis (a longitudinal coordinate), and a chain of two joints
with a welded body on the second.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from bicycle_mb.errors import ParameterError
from bicycle_mb.linear.analytic import AppendixNotApplicable, benchmark_coefficients
from bicycle_mb.linear.state_matrix import lateral_state_matrix
from bicycle_mb.model.bodies import MAX_REVOLUTE, read_bodies
from bicycle_mb.model.dynamics import CONSTANT_ENERGY, CONSTANT_SPEED, MODES, Bicycle, Loads
from bicycle_mb.model.parameters import benchmark_parameters
from bicycle_mb.model.reduced_ode import ReducedODE
from bicycle_mb.verification.large_motion import constraints_check, energy_check, large_motion_runs
from bicycle_mb.verification.nonlinear_checks import outputs_check, paths_agree_check, random_states

#: The benchmark's rear frame B keeps its 85 kg; the upper body adds 40 kg above the saddle, turning
#: about a fore-aft axis through the hip (a leaning rider, in the spirit of Moore 2012).
UPPER_BODY = dict(name="upper_body", attached_to="rear_frame", joint="revolute", axis=[1.0, 0.0, 0.0],
                  point=[0.3, 0.0, -0.85], mass=40.0, mass_centre=[0.3, 0.0, -1.25],
                  inertia={"xx": 2.0, "yy": 1.7, "zz": 1.1, "xz": 0.1})
#: The same upper body welded to the rear frame.
WELDED_UPPER_BODY = {k: v for k, v in UPPER_BODY.items() if k not in ("axis", "point")} | {"joint": "fixed"}
#: A basket on the front frame turning about an axis tilted in the plane of symmetry.
BASKET = dict(name="basket", attached_to="front_frame", joint="revolute", axis=[0.6, 0.0, 0.8],
              point=[1.0, 0.0, -0.8], stiffness=30.0, damping=0.5, mass=3.0, mass_centre=[1.05, 0.0, -0.95],
              inertia={"xx": 0.05, "yy": 0.04, "zz": 0.03, "xz": 0.01})
#: A pendulum on the rear frame turning about a lateral axis: a longitudinal coordinate, hanging straight
#: down from its pivot (in equilibrium upright).
PENDULUM = dict(name="pendulum", attached_to="rear_frame", joint="revolute", axis=[0.0, 1.0, 0.0],
                point=[-0.2, 0.0, -0.6], stiffness=200.0, mass=5.0, mass_centre=[-0.2, 0.0, -0.3],
                inertia={"xx": 0.1, "yy": 0.1, "zz": 0.02, "xz": 0.0})
#: An arm on the upper body, and a bag welded to the arm: a revolute joint on a revolute joint.
ARM = dict(name="arm", attached_to="upper_body", joint="revolute", axis=[0.0, 0.0, 1.0], point=[0.5, 0.0, -1.3],
           stiffness=50.0, damping=1.0, mass=4.0, mass_centre=[0.7, 0.0, -1.1],
           inertia={"xx": 0.05, "yy": 0.3, "zz": 0.3, "xz": 0.02})
BAG = dict(name="bag", attached_to="arm", joint="fixed", mass=2.0, mass_centre=[0.85, 0.0, -1.0],
           inertia={"xx": 0.02, "yy": 0.02, "zz": 0.02, "xz": 0.0})


def model(*tables, base=None):
    base = base or benchmark_parameters()
    return Bicycle(base.replace(bodies=read_bodies([dict(t) for t in tables], "test")))


MODELS = {
    "free rider": (UPPER_BODY,),
    "sprung damped rider": (dict(UPPER_BODY, stiffness=800.0, damping=20.0, rest_angle=0.05),),
    "basket": (BASKET,),
    "pendulum": (PENDULUM,),
    "chain": (dict(UPPER_BODY, stiffness=600.0), ARM, BAG),
    # Joints on both frames, listed out of the tree's depth-first order (the arm's parent before the
    # basket): Pinocchio's mass matrix is only right with each joint's descendants contiguous.
    "both frames": (dict(UPPER_BODY, stiffness=600.0), BASKET, ARM),
}


def test_a_revolute_body_adds_its_coordinate_and_speed_after_the_whipple_ones():
    bike = model(UPPER_BODY, ARM, BAG)
    assert bike.layout.names[8:] == ("upper_body", "arm")
    assert bike.parameters.lateral_coordinates == ("lean", "steer", "upper_body", "arm")
    assert model(PENDULUM).parameters.lateral_coordinates == ("lean", "steer")
    assert bike.tree.model.nv == 10
    ce = ReducedODE(bike, CONSTANT_ENERGY)
    cs = ReducedODE(bike, CONSTANT_SPEED, rear_wheel_rate=-10.0)
    assert ce.speeds == ("lean", "steer", "rear_wheel", "upper_body", "arm")
    assert cs.speeds == ("lean", "steer", "upper_body", "arm")
    state = bike.state(upper_body=0.2, arm_rate=-0.5, rear_wheel_rate=-10.0)
    assert state.coordinate("upper_body") == 0.2 and state.rate("arm") == -0.5
    y = cs.y_from_state(state)
    assert y[cs.index["upper_body"]] == 0.2 and y[cs.index["arm_rate"]] == -0.5
    # The joint's rate is free: no contact constraint involves it (the rows' columns are zero).
    assert bike.state(upper_body_rate=0.7).rate("upper_body") == 0.7


def test_the_extra_coordinates_follow_the_tree_depth_first():
    """Front-frame joints first, then the rear frame's, each followed by what it carries: the file order
    upper_body, basket, arm (arm on upper_body) becomes basket, upper_body, arm, and the mass matrix is
    the kinetic energy's (1/2 u^T M u = Pinocchio's kinetic energy from the body velocities, which does
    not use the joint order; they differed by 1 % when the joints were added in the file's order)."""
    import pinocchio as pin

    bike = model(*MODELS["both frames"])
    assert bike.layout.extra == ("basket", "upper_body", "arm")
    rng = np.random.default_rng(7)
    for name in MODELS:
        m = model(*MODELS[name]).model
        d = m.createData()
        for _ in range(3):
            q, v = rng.normal(size=m.nq) * 0.5, rng.normal(size=m.nv)
            M = pin.crba(m, d, q)
            M = np.triu(M) + np.triu(M, 1).T
            T = pin.computeKineticEnergy(m, d, q, v)
            assert abs(0.5 * v @ M @ v - T) <= 1e-13 * T, name


def test_the_joint_angle_turns_the_body_right_handed_about_its_axis():
    """The right-hand rule about +x turns +z (down) towards -y, so a point a height d above the axis
    (at -d along z) goes to y = +d sin(a): the upper body leans to the right for a > 0, as lean does."""
    bike = model(UPPER_BODY)
    import pinocchio as pin

    a = 0.3
    q = np.zeros(bike.n)
    q[bike.layout.index["upper_body"]] = a
    pin.forwardKinematics(bike.model, bike.data, q)
    joint = bike.tree.joint_ids["upper_body"]
    centre = bike.data.oMi[joint].act(np.array(bike.model.inertias[joint].lever))
    # Reference: the mass centre 0.4 m above the axis (z = -1.25 against -0.85) rotated about x by a.
    height = 1.25 - 0.85
    expected = np.array([0.3, height * math.sin(a), -0.85 - height * math.cos(a)])
    assert np.allclose(centre, expected, rtol=0, atol=1e-15)


@pytest.mark.parametrize("name", list(MODELS))
def test_the_two_paths_and_the_output_rows_agree_on_assembled_models(name):
    bike = model(*MODELS[name])
    states = random_states(bike, n=8)
    for check in (paths_agree_check(bike, states), outputs_check(bike, states)):
        assert check.passed, (check.name, check.worst, check.threshold, check.details.get("error"))


@pytest.mark.parametrize("name", ["free rider", "sprung damped rider", "chain"])
def test_energy_and_constraints_along_large_motion_on_assembled_models(name):
    """Free joints conserve energy at constant energy (springs as stored energy); dampers lose their
    work, which the run integrates as applied work; the constraints stay at round-off."""
    bike = model(*MODELS[name])
    runs = large_motion_runs(bike)
    for check in (energy_check(bike, runs), constraints_check(bike, runs)):
        assert check.passed, (check.name, check.worst, check.threshold)
    if any(b.damping for b in bike.parameters.bodies if b.joint == "revolute"):
        # The work integral is the dampers' (no other load acts at constant energy): it is negative, and
        # far larger than the energy check's threshold (so the balance is not passed by neglecting it).
        run = runs[CONSTANT_ENERGY]
        check = energy_check(bike, runs)
        assert run["work"][-1] < -100 * check.threshold * abs(run["energy"][0]), (run["work"][-1], check.threshold)


def test_a_damper_loses_exactly_its_work():
    """At constant energy with no load, E(t) - E(0) is the damper's work -c int a'^2 dt: the run's work
    integral (applied power includes the damper) against an independent quadrature of -c a'^2 over the
    dense output; both agree to the integration tolerance."""
    c = 20.0
    bike = model(dict(UPPER_BODY, stiffness=800.0, damping=c))
    ode = ReducedODE(bike, CONSTANT_ENERGY, with_work=True)
    y0 = ode.y_from_state(bike.state(lean=0.05, upper_body=0.1, rear_wheel_rate=-5.0 / 0.3))
    sol = solve_ivp(ode, (0.0, 2.0), y0, method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
    assert sol.success
    times = np.linspace(0.0, 2.0, 4001)
    rate = sol.sol(times)[ode.index["upper_body_rate"]]
    # Simpson's rule on 4000 intervals: error ~ (h^4 / 180) max |f''''| T, far below 1e-8 of the work here.
    h = times[1] - times[0]
    f = -c * rate ** 2
    quadrature = h / 3 * (f[0] + f[-1] + 4 * f[1:-1:2].sum() + 2 * f[2:-1:2].sum())
    work = sol.y[-1, -1]
    assert work < -0.1  # the damper does work (about -0.5 J here): the comparison is not of zeros
    assert abs(work - quadrature) <= 1e-8 * abs(work), (work, quadrature)
    e0 = ode.evaluate(0.0, y0).total_energy
    e1 = ode.evaluate(2.0, sol.y[:, -1]).total_energy
    assert abs((e1 - e0) - work) <= 1e-9 * abs(e0), (e1 - e0, work)


def test_the_spring_energy_is_potential_and_its_power_is_not_applied():
    sprung = model(dict(UPPER_BODY, stiffness=800.0, rest_angle=0.05))
    free = model(UPPER_BODY)
    kwargs = dict(lean=0.1, steer=0.05, upper_body=0.2, upper_body_rate=0.4, rear_wheel_rate=-12.0)
    a, b = sprung.evaluate(sprung.state(**kwargs)), free.evaluate(free.state(**kwargs))
    assert a.potential_energy - b.potential_energy == pytest.approx(0.5 * 800.0 * 0.15 ** 2, rel=1e-12)
    assert a.applied_power == 0.0 and b.applied_power == 0.0
    torque = Loads(joint_torques={"upper_body": 3.0})
    assert free.evaluate(free.state(**kwargs), torque).applied_power == pytest.approx(3.0 * 0.4, rel=1e-14)
    damped = model(dict(UPPER_BODY, damping=20.0))
    assert damped.evaluate(damped.state(**kwargs)).applied_power == pytest.approx(-20.0 * 0.4 ** 2, rel=1e-14)
    for bike in (sprung, free, damped):  # the integrated path's row says the same
        for mode in MODES:
            ode = ReducedODE(bike, mode, rear_wheel_rate=-12.0)
            state = bike.state(**kwargs)
            ref, row = bike.evaluate(state, mode=mode), ode.evaluate(0.0, ode.y_from_state(state))
            assert row.potential_energy == pytest.approx(ref.potential_energy, rel=1e-13)
            # The load-free evaluation's own joint torques (ReducedODE's scalar path) against the
            # reference path's generalized loads: the accelerations of the same equations, to round-off.
            scale = float(np.max(np.abs(ref.qddot)))
            assert np.max(np.abs(row.qddot - ref.qddot)) <= 1e-12 * scale, (mode, row.qddot - ref.qddot)
            assert row.applied_power == pytest.approx(ref.applied_power, rel=1e-12, abs=1e-9)


def _mirror(bike, y, ode):
    """The mirror image of a state vector: y, yaw, lean, steer and the lateral extra coordinates negated."""
    lateral = set(bike.parameters.lateral_coordinates) | {"y", "yaw"}
    out = y.copy()
    for name, i in ode.index.items():
        if name.removesuffix("_rate") in lateral:
            out[i] = -out[i]
    return out


@pytest.mark.parametrize("name", ["sprung damped rider", "basket", "pendulum", "chain"])
def test_the_mirrored_state_gives_the_mirrored_motion(name):
    """Tolerance: both runs at rtol = atol = 1e-11 over 1.5 s (some hundreds of steps): each is within
    ~1e-9 of the exact motion, which is the mirror of the other's.  (A rest angle is not mirrored by
    the state: it is set to zero here.)"""
    bike = model(*(dict(t, rest_angle=0.0) if t.get("joint") == "revolute" else t for t in MODELS[name]))
    extra = {n: 0.05 * (k + 1) for k, n in enumerate(bike.layout.extra)}
    extra.update({f"{n}_rate": -0.1 for n in bike.layout.extra})
    state = bike.state(lean=0.05, steer=-0.02, lean_rate=0.1, yaw=0.2, y=0.1, rear_wheel_rate=-15.0, **extra)
    ode = ReducedODE(bike, CONSTANT_ENERGY)
    y0 = ode.y_from_state(state)
    runs = [solve_ivp(ode, (0.0, 1.5), y, method="DOP853", rtol=1e-11, atol=1e-11, t_eval=np.linspace(0, 1.5, 31))
            for y in (y0, _mirror(bike, y0, ode))]
    assert all(r.success for r in runs)
    mirrored = np.array([_mirror(bike, y, ode) for y in runs[1].y.T]).T
    assert np.max(np.abs(runs[0].y - mirrored)) <= 1e-8
    assert np.max(np.abs(runs[0].y[ode.index["lean"]])) > 0.01  # it moves


def test_a_stiffer_spring_approaches_the_welded_body_at_the_rate_its_frequency_implies():
    """A rider sprung at stiffness k against the same rider welded: the slow (bicycle) eigenvalues of
    the sprung model differ from the welded one's by O((w_slow / w_spring)^2) = O(1/k) (the fast joint
    follows its quasi-static deflection, torque / k), so quadrupling k divides the difference by 4; the
    fast pair's frequency is sqrt(k / I), I the joint's effective inertia (the body's against the rest of
    the bicycle, the same at every k): its square grows as k."""
    welded = model(WELDED_UPPER_BODY)
    speed = 5.0
    reference = np.sort_complex(lateral_state_matrix(welded, speed=speed).eigenvalues())
    differences, inertias = [], []
    stiffnesses = (2e4, 8e4, 3.2e5)
    for k in stiffnesses:
        ev = lateral_state_matrix(model(dict(UPPER_BODY, stiffness=k)), speed=speed).eigenvalues()
        fast = ev[np.argsort(-np.abs(ev))[:2]]
        slow = np.sort_complex(ev[np.argsort(-np.abs(ev))[2:]])
        inertias.append(k / float(np.max(np.abs(fast.imag))) ** 2)
        differences.append(float(np.max(np.abs(slow - reference))))
    # The effective inertia itself converges as 1/k too: 1% covers its change from 2e4 on.
    assert max(inertias) / min(inertias) - 1 < 0.01, inertias
    # The upper body's own inertia about the hip axis bounds it from above (the bicycle yields).
    assert max(inertias) < 2.0 + 40.0 * 0.4 ** 2
    ratios = differences[0] / differences[1], differences[1] / differences[2]
    assert all(3.6 <= r <= 4.4 for r in ratios), (differences, ratios)


def test_appendix_a_is_refused_on_a_model_with_extra_coordinates_but_not_on_a_welded_one():
    with pytest.raises(AppendixNotApplicable, match="extra coordinates \\(upper_body\\)"):
        benchmark_coefficients(model(UPPER_BODY).parameters)
    benchmark_coefficients(model(WELDED_UPPER_BODY).parameters)


def test_the_lateral_state_matrix_of_the_whipple_bicycle_is_appendix_a():
    """The numerical state matrix against Appendix A's at three speeds, within its bound plus the
    model's own rounding (64 eps of the row scale, :mod:`bicycle_mb.linear.linearize` item 3)."""
    bike = Bicycle(benchmark_parameters())
    coefficients = benchmark_coefficients(bike.parameters)
    for speed in (0.0, 3.0, 6.0):
        numerical = lateral_state_matrix(bike, speed=speed)
        exact = coefficients.state_matrix(speed)
        scale = np.max(np.abs(exact), axis=1, keepdims=True)
        allowed = numerical.A_bound + 64 * np.finfo(float).eps * scale
        assert np.all(np.abs(numerical.A - exact) <= allowed), speed
        assert np.allclose(numerical.B[2:], np.linalg.inv(coefficients.M), rtol=1e-12)


def test_bad_extra_coordinates_and_joint_torques_are_refused():
    bike = model(UPPER_BODY)
    with pytest.raises(TypeError, match="unknown coordinate or rate 'uper_body'"):
        bike.state(uper_body=0.1)
    with pytest.raises(ValueError, match="joint torque on 'arm'"):
        bike.evaluate(bike.state(), Loads(joint_torques={"arm": 1.0}))
    with pytest.raises(ValueError, match="finite torque"):
        Loads(joint_torques={"upper_body": math.nan})
    many = [dict(UPPER_BODY, name=f"body_{k}") for k in range(MAX_REVOLUTE + 1)]
    with pytest.raises(ParameterError, match=f"more than {MAX_REVOLUTE} revolute joints"):
        read_bodies(many, "test")


# --- runs: simulate, the row table and the command line on an assembled model ----------------------


def test_the_batch_rows_of_a_model_with_a_free_joint_are_the_single_rows():
    """A free joint (no spring, no damper) applies no load, so the rows are evaluated in one compiled
    pass on the kernels' own tree dynamics (nine joints here); each must be the row of one evaluation
    on Pinocchio's, to round-off (1e-12 of each column's scale: the two are the same algorithms on the
    same model data, a few hundred roundings apart)."""
    bike = model(UPPER_BODY, dict(ARM, stiffness=0.0, damping=0.0))
    for mode in MODES:
        ode = ReducedODE(bike, mode, rear_wheel_rate=-15.0)
        assert ode.rows_in_one_pass
        states = [bike.state(lean=0.3 * k, steer=-0.2 * k, upper_body=0.4 - 0.2 * k, arm=0.3, arm_rate=1.0 - k,
                             upper_body_rate=0.5 * k, lean_rate=0.2, rear_wheel_rate=-15.0) for k in range(4)]
        Y = np.ascontiguousarray([ode.y_from_state(s) for s in states])
        pitch = np.array([s.coordinate("pitch") for s in states])
        batch = np.zeros((len(Y), ode.n_outputs))
        ode.output_rows(np.zeros(len(Y)), Y, pitch, batch)
        single = np.array([ode.outputs(0.0, y).copy() for y in Y])
        scale = np.maximum(1.0, np.max(np.abs(single), axis=0))
        assert np.all(np.abs(batch - single) <= 1e-12 * scale), np.max(np.abs(batch - single) / scale)
        # The coordinates are the states' (the pitch re-solved from its own value: to an ulp or two).
        q = np.array([s.q for s in states])
        i_pitch = bike.layout.index["pitch"]
        assert np.array_equal(np.delete(batch[:, :bike.n], i_pitch, 1), np.delete(q, i_pitch, 1))
        assert np.allclose(batch[:, i_pitch], q[:, i_pitch], rtol=0, atol=1e-15)


def test_simulate_writes_the_extra_coordinates_and_balances_the_dampers_work():
    from bicycle_mb.motion.result import ENERGY_BALANCE_TOLERANCE, columns_of
    from bicycle_mb.motion.simulate import simulate

    bike = model(dict(UPPER_BODY, stiffness=800.0, damping=20.0))
    run = simulate(bike, mode=CONSTANT_ENERGY, duration=2.0, speed=5.0,
                   initial={"lean_rate": 0.3, "upper_body": 0.1, "upper_body_rate": -0.2})
    assert run.status == "completed"
    assert tuple(run.columns) == columns_of(bike.layout)
    assert run.columns["upper_body"][0] == 0.1 and run.columns["upper_body_rate"][0] == -0.2
    assert run.final["upper_body"] == run.columns["upper_body"][-1]
    # The damper's work is the only work at constant energy: the energy falls by it, and the balance holds.
    assert run.columns["applied_work"][-1] < -1.0
    assert run.max_energy_balance_relative <= ENERGY_BALANCE_TOLERANCE
    assert run.max_holonomic_residual <= 1e-12 and run.max_nonholonomic_residual <= 1e-12
    assert run.settings["initial"]["upper_body"] == 0.1
    with pytest.raises(ValueError, match="unknown initial value 'arm'"):
        simulate(bike, mode=CONSTANT_ENERGY, duration=1.0, speed=5.0, initial={"arm": 0.1})
    with pytest.raises(ValueError, match="initial.upper_body = 4.0: must be .*half turn"):
        simulate(bike, mode=CONSTANT_ENERGY, duration=1.0, speed=5.0, initial={"upper_body": 4.0})


def _sprung_rider_file(path):
    """The benchmark with a sprung, damped upper body on a fore-aft hip axis, as a model file."""
    lines = ["[meta]", 'name = "rider"', "[parameters]"]
    lines += [f"{k} = {v!r}" for k, v in benchmark_parameters().as_dict().items()]
    lines += ["[[bodies]]", 'name = "upper_body"', 'attached_to = "rear_frame"', 'joint = "revolute"',
              "axis = [1.0, 0.0, 0.0]", "point = [0.3, 0.0, -0.85]", "stiffness = 800.0", "damping = 20.0",
              "mass = 40.0", "mass_centre = [0.3, 0.0, -1.25]", "inertia = { xx = 2.0, yy = 1.7, zz = 1.1, xz = 0.1 }"]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_a_scenario_sets_an_extra_coordinate_by_name_and_the_csv_names_its_columns(tmp_path):
    import json

    from bicycle_mb.cli import main
    from bicycle_mb.motion.output import read_trajectory_csv

    model_file = _sprung_rider_file(tmp_path / "rider.toml")
    scenario = tmp_path / "lean.toml"
    scenario.write_text(f'model = "{model_file.name}"\nmode = "constant-energy"\nduration = 1.0\nspeed = 5.0\n'
                        "[initial]\nupper_body = 0.1\nupper_body_rate = -0.2\n[output]\nplots = false\n")
    out = tmp_path / "out"
    assert main(["simulate", str(scenario), "--out", str(out)]) == 0
    columns = read_trajectory_csv(out / "trajectory.csv")
    assert columns["upper_body"][0] == 0.1 and columns["upper_body_rate"][0] == -0.2
    summary = json.loads((out / "summary.json").read_text())
    assert summary["columns"]["upper_body"]["unit"] == "rad"
    assert summary["columns"]["upper_body_rate"]["unit"] == "rad/s"
    bad = tmp_path / "bad.toml"
    bad.write_text(scenario.read_text().replace("upper_body = 0.1", "uper_body = 0.1"))
    assert main(["simulate", str(bad), "--out", str(tmp_path / "bad")]) == 2


def test_the_linearization_of_a_free_rider_is_the_hand_derived_one():
    """M and K0 of lean, steer and a free upper body on a fore-aft hip axis, by hand (paper axes, upright,
    v = 0 for M).  The kinetic energy with the hip locked is the welded bicycle's, so the lean-steer block
    is Appendix A of the frozen bicycle.  Lean turns the body about the ground x axis, the hip about a
    parallel axis a distance d = 0.4 m below its mass centre (h = 1.25 m high, x_c = 0.3 m ahead):
    ``M[lean, hip] = I_xx + m h d`` and ``M[hip, hip] = I_xx + m d^2``.  Steering at rest yaws the rear
    frame at ``c cos(lam) / w`` per unit steer rate (the front contact may not slip sideways), which turns
    the body about the vertical through the rear contact: ``M[steer, hip] = (c cos(lam) / w) (I_xz + m
    x_c d)``.  The potential is ``m g (h_p cos(lean) + d cos(lean + hip))`` (``h_p`` the hip's height), so
    ``K0[lean, hip] = K0[hip, hip] = -m d`` (per unit g, the paper's sign: ``K0[0, 0] = m_T z_T``).  Each
    entry must agree within the linearizer's own bound plus 4 eps of the entry (its formula's rounding)."""
    from bicycle_mb.linear.linearize import linearize

    bike = model(UPPER_BODY)
    p = bike.parameters
    m, d, h, x_c, Ixx, Ixz = 40.0, 0.4, 1.25, 0.3, 2.0, 0.1
    frozen = benchmark_coefficients(p.frozen)
    expected_M = np.zeros((3, 3))
    expected_M[:2, :2] = frozen.M
    expected_M[0, 2] = expected_M[2, 0] = Ixx + m * h * d
    expected_M[1, 2] = expected_M[2, 1] = p.c * math.cos(p.lam) / p.w * (Ixz + m * x_c * d)
    expected_M[2, 2] = Ixx + m * d ** 2
    lin = linearize(bike, speed=5.0)
    eps = np.finfo(float).eps
    assert np.all(np.abs(lin.coefficients.M - expected_M) <= lin.error_estimate["M"] + 4 * eps * np.abs(expected_M))
    K0 = lin.coefficients.K0
    for i, j in ((0, 2), (2, 0), (2, 2)):
        assert abs(K0[i, j] - (-m * d)) <= lin.error_estimate["K0"][i, j] + 4 * eps * m * d, (i, j, K0[i, j])
    assert np.all(np.abs(K0[:2, :2] - frozen.K0) <= lin.error_estimate["K0"][:2, :2] + 4 * eps * np.abs(frozen.K0))
    # The state matrix of the M, C1, K0, K2 form is the one differentiated directly.
    sm = lateral_state_matrix(bike, speed=5.0)
    assert np.all(np.abs(lin.coefficients.state_matrix(5.0) - sm.A)
                  <= sm.A_bound + lin.speed_check.assembled_bound + 64 * eps * np.abs(sm.A).max(axis=1, keepdims=True))


def test_a_joint_spring_in_the_lateral_motion_leaves_no_coefficient_form_and_says_so():
    from bicycle_mb.linear.linearize import NoCoefficientForm, linearize

    with pytest.raises(NoCoefficientForm, match="upper_body takes the lateral equations out of the form"):
        linearize(model(dict(UPPER_BODY, stiffness=10.0)))
    # A sprung longitudinal joint (about y) leaves the lateral equations alone: they keep the form, and
    # to first order the pendulum (hanging in equilibrium) moves laterally with the rear frame: they are
    # Appendix A of the frozen bicycle, within the linearizer's bound and the allowance of 1e-13 that
    # verify gives the Whipple's coefficients.
    bike = model(PENDULUM)
    lin = linearize(bike, speed=4.0)
    assert lin.coefficients.M.shape == (2, 2) and lin.speed_check.passed
    frozen = benchmark_coefficients(bike.parameters.frozen)
    for name in ("M", "C1", "K0", "K2"):
        got, want = getattr(lin.coefficients, name), getattr(frozen, name)
        assert np.all(np.abs(got - want) <= lin.error_estimate[name] + 1e-13 * np.abs(want).max()), name


def test_numerical_eigenvalues_of_the_whipple_bicycle_give_appendix_as_characteristic_speeds():
    """The stable range from the numerical state matrices against Appendix A's (the quartic's roots):
    the bisection's width (1e-9 m/s) plus the speed error the matrices' ~1e-12 error makes through the
    real part's slope (about 1 per m/s here: ~1e-12), so 2e-9 m/s."""
    from bicycle_mb.linear.eigen import characteristic_speeds
    from bicycle_mb.linear.numerical_eigen import SPEED_TOLERANCE, numerical_eigenvalues

    bike = Bicycle(benchmark_parameters())
    numerical = numerical_eigenvalues(bike, np.linspace(0.0, 10.0, 21))
    analytic = characteristic_speeds(benchmark_coefficients(bike.parameters)).stable_range
    assert len(numerical.stable_range) == len(analytic) == 1
    assert np.allclose(numerical.stable_range[0], analytic[0], rtol=0, atol=2 * SPEED_TOLERANCE)
    kinds = [c["kind"] for c in numerical.crossings]
    assert kinds == ["complex pair", "real"]  # the weave stabilizes, the capsize destabilizes


def test_eig_of_an_assembled_model_is_numerical_and_says_so(tmp_path, capsys):
    import json

    from bicycle_mb.cli import main

    model_file = _sprung_rider_file(tmp_path / "rider.toml")
    assert main(["eig", str(model_file), "--speeds", "0:10:11", "--json", "--plot", str(tmp_path / "e.png")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["method"] == "numerical" and out["coordinates"] == ["lean", "steer", "upper_body"]
    assert len(out["eigenvalues"][0]) == 6 and (tmp_path / "e.png").stat().st_size > 0
    assert main(["eig", "--speeds", "0:10:11", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["method"] == "analytic"
    assert main(["linearize", str(model_file), "--json"]) == 0
    matrix = json.loads(capsys.readouterr().out)
    assert matrix["method"] == "numerical" and len(matrix["A"]) == 6
