"""Pictures of a bicycle and of its runs: the placements they are drawn from, the animation (frame count,
wheels on the ground at the recorded contacts), the side-view drawing and its inertia ellipses, the
re-derived contact forces and the re-drawn figures of a run read back from its folder."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from bicycle_mb.errors import ScenarioError
from bicycle_mb.figures.animation import CIRCLE_POINTS, VIEWS, Animator, frame_count, frame_rows, write_animation
from bicycle_mb.figures.drawing import draw_bicycle, inertia_ellipse
from bicycle_mb.figures.trajectory import FIGURES, draw_recorded_run_figures
from bicycle_mb.model.dynamics import Bicycle, Loads
from bicycle_mb.model.placements import BODIES, body_placements
from bicycle_mb.motion.output import SUMMARY_FILE, write_results
from bicycle_mb.motion.replay import FORCE_COLUMNS, REPLAY_TOLERANCE, contact_forces, load_run
from bicycle_mb.motion.simulate import simulate

MODELS = Path(__file__).resolve().parent.parent / "models"

#: The issue's requirement for the drawn wheels against the recorded contact points (m).  Both come
#: from the same double-precision kinematics at the recorded coordinates (written with round-trip
#: precision), so they agree to round-off, ~1e-15 m times the distance from the origin (a few m here).
CONTACT_TOL = 1e-9


@pytest.fixture(scope="module")
def bike() -> Bicycle:
    return Bicycle.from_file(None)


@pytest.fixture(scope="module")
def leaning_run(bike):
    """A run far from upright (from lean 0.25 rad, steer 0.1 rad at 3 m/s, falling: lean 0.43 rad and
    steer 0.37 rad at its end), so the wheels are leaned, steered and pitched."""
    result = simulate(bike, mode="constant-energy", duration=1.0, speed=3.0,
                      initial={"lean": 0.25, "steer": 0.1, "yaw": 0.4, "lean_rate": 0.2})
    assert result.status == "completed"
    return result


@pytest.fixture(scope="module")
def loaded_folder(bike, tmp_path_factory):
    """A constant-speed run (the drive torque does work) with drag and a steer-torque pulse, written as
    ``simulate`` writes it but without figures (as an older version of the package wrote runs), with
    a scenario record in its summary."""
    from bicycle_mb.motion.schedule import LoadSchedule, SteerTorquePulse

    base = Loads(drag_area=0.5, air_density=1.2)
    loads = LoadSchedule(base=base, pulse=SteerTorquePulse(1.5, 0.2, 0.1))
    result = simulate(bike, mode="constant-speed", duration=0.6, speed=5.0, initial={"lean_rate": 0.4}, loads=loads)
    folder = tmp_path_factory.mktemp("loaded_run")
    write_results(result, folder)
    summary_path = folder / SUMMARY_FILE
    summary = json.loads(summary_path.read_text())
    summary["scenario"] = {
        "scenario": str(folder / "loaded_run.toml"), "model": str(MODELS / "meijaard2007_benchmark.toml"),
        "mode": "constant-speed",
        "loads": {"lean_torque": 0.0, "steer_torque": 0.0, "drag_area": 0.5, "air_density": 1.2,
                  "steer_torque_pulse": {"magnitude": 1.5, "start": 0.2, "duration": 0.1}},
    }
    summary_path.write_text(json.dumps(summary))
    return folder, result


# ------------------------------------------------------------------------------------------------
# Placements: the drawing's geometry is the model's


def test_placements_in_the_reference_configuration_are_table_1(bike):
    """Upright, the placements give back Table 1: wheel centres (0, -rR) and (w, -rF), contacts at
    the origin and at (w, 0, 0), the steer axis meeting the ground at w + c, mass centres and inertia
    tensors as given (round-off only: 1e-15)."""
    p = bike.parameters
    pose = body_placements(bike, bike.state().q)
    assert np.allclose(pose.wheels["rear"].centre, [0.0, 0.0, -p.rR], atol=1e-15)
    assert np.allclose(pose.wheels["front"].centre, [p.w, 0.0, -p.rF], atol=1e-15)
    assert np.allclose(pose.wheels["front"].contact, [p.w, 0.0, 0.0], atol=1e-15)
    assert np.allclose(pose.steer_axis_ground, [p.w + p.c, 0.0, 0.0], atol=1e-15)
    assert np.allclose(pose.steer_axis_direction, [math.sin(p.lam), 0.0, math.cos(p.lam)], atol=1e-15)
    expected = {"rear_frame": ([p.xB, 0, p.zB], p.mB, p.inertia_rear_frame()),
                "rear_wheel": ([0, 0, -p.rR], p.mR, p.inertia_rear_wheel()),
                "front_frame": ([p.xH, 0, p.zH], p.mH, p.inertia_front_frame()),
                "front_wheel": ([p.w, 0, -p.rF], p.mF, p.inertia_front_wheel())}
    for body, (centre, mass, inertia) in expected.items():
        assert np.allclose(pose.mass_centres[body], centre, atol=1e-15), body
        assert pose.masses[body] == mass
        assert np.allclose(pose.inertias[body], inertia, atol=1e-15), body


@pytest.mark.parametrize("model", ["CrescendoBenchmark.txt", "meijaard2007_simplified.toml"])
def test_fork_offset_of_the_placements(model):
    """The front axle's distance from the steer axis (the fork offset) is rF sin(lam) - c cos(lam): the
    axle sits at (w, -rF) and the axis passes through (w + c, 0) along (sin lam, cos lam), so the
    distance is the 2-D cross product (-c, -rF) x (sin lam, cos lam)."""
    bike = Bicycle.from_file(MODELS / model)
    p = bike.parameters
    pose = body_placements(bike, bike.state().q)
    offset = np.linalg.norm(pose.wheels["front"].centre - pose.head_low)
    assert offset == pytest.approx(p.rF * math.sin(p.lam) - p.c * math.cos(p.lam), abs=1e-15)
    # the lower and upper head points lie on the steer axis
    for point in (pose.head_low, pose.head_top):
        along = point - pose.steer_axis_ground
        assert np.linalg.norm(np.cross(along, pose.steer_axis_direction)) < 1e-15


def test_wheel_circles_are_circles_in_the_wheel_planes(bike, leaning_run):
    """Every drawn rim point is rR (rF) from its centre and perpendicular to the axle (round-off)."""
    q = np.array([leaning_run[n][-1] for n in ("x", "y", "yaw", "lean", "pitch", "rear_wheel", "steer",
                                               "front_wheel")])
    pose = body_placements(bike, q)
    for wheel in pose.wheels.values():
        rim = wheel.circle(CIRCLE_POINTS) - wheel.centre
        assert np.allclose(np.linalg.norm(rim, axis=1), wheel.radius, atol=1e-15)
        assert np.max(np.abs(rim @ wheel.axle)) < 1e-15


# ------------------------------------------------------------------------------------------------
# Animation


@pytest.mark.parametrize(("t_end", "fps", "speedup", "frames"), [
    (1.0, 10.0, 2.0, 6),      # one frame every 0.2 s of the run: t = 0, 0.2, ..., 1.0
    (5.0, 20.0, 1.0, 101),    # the 5 s transient in real time
    (0.29, 100.0, 1.0, 30),   # 0.29 * 100 is 28.999999999999996 in floating point: still 29 steps
    (1.0, 24.0, 0.5, 49),     # slow motion: 48 frames per second of the run
    (0.05, 10.0, 1.0, 1),     # shorter than one frame interval: the first frame only
])
def test_frame_count(t_end, fps, speedup, frames):
    assert frame_count(t_end, fps, speedup) == frames


@pytest.mark.parametrize("bad", [dict(fps=0.0), dict(fps=math.nan), dict(speedup=-1.0), dict(speedup=math.inf)])
def test_frame_count_refuses_bad_settings(bad):
    with pytest.raises(ValueError):
        frame_count(1.0, bad.get("fps", 10.0), bad.get("speedup", 1.0))


def test_frame_rows_are_the_nearest_samples():
    """Each frame shows the sample nearest its time: within half a sample interval (0.01 s)."""
    t = np.linspace(0.0, 1.0, 101)
    rows = frame_rows(t, 30.0, 1.0)
    times = np.arange(len(rows)) / 30.0
    assert len(rows) == 31
    assert np.all(np.abs(t[rows] - times) <= 0.005 + 1e-15)


def test_animation_frame_count_in_the_file(bike, leaning_run, tmp_path):
    """The GIF holds floor(t_end fps / speedup) + 1 frames, each shown for 1 / fps s."""
    path, n = write_animation(bike, leaning_run.columns, tmp_path / "run.gif", fps=10.0, speedup=2.0, view="top",
                              figsize=(3.0, 2.4), dpi=40)
    assert n == frame_count(leaning_run.t_end, 10.0, 2.0) == 6
    with Image.open(path) as gif:
        assert gif.n_frames == 6
        assert gif.info["duration"] == pytest.approx(100.0, abs=1.0)  # ms per frame


@pytest.mark.parametrize("view", VIEWS)
def test_drawn_wheels_touch_the_ground_at_the_recorded_contacts(bike, leaning_run, view):
    """At every frame the lowest point of each drawn wheel circle (largest z: z points down) is the
    contact point of the CSV: the rear at (x, y, 0), the front at (front_contact_x, front_contact_y, 0);
    and the drawn lines hold exactly those points in the view's coordinates."""
    columns = leaning_run.columns
    animator = Animator(bike, columns, fps=10.0, speedup=1.0, view=view, figsize=(3.0, 2.4), dpi=40)
    assert animator.n_frames == 11
    for k in range(animator.n_frames):
        geo = animator.draw(k)
        row = geo.row
        recorded = {"rear": np.array([columns["x"][row], columns["y"][row], 0.0]),
                    "front": np.array([columns["front_contact_x"][row], columns["front_contact_y"][row], 0.0])}
        for wheel, rim in geo.wheels.items():
            lowest = rim[np.argmax(rim[:, 2])]
            assert np.max(np.abs(lowest - recorded[wheel])) <= CONTACT_TOL, (view, k, wheel)
            artist = animator.artists[f"{wheel}_wheel"]
            drawn = np.array(artist.get_data_3d() if view == "3d" else artist.get_data(), dtype=float)
            expected = np.array(animator.project(rim, geo))
            assert np.array_equal(drawn, expected), (view, k, wheel)
    assert geo.lean == columns["lean"][-1] and abs(geo.lean) > 0.4  # the last frame is the run's end, leaned


def test_animator_refuses_an_unknown_view(bike, leaning_run):
    with pytest.raises(ValueError, match="side"):
        Animator(bike, leaning_run.columns, view="side")


def test_animation_refuses_an_unknown_format(bike, leaning_run, tmp_path):
    animator = Animator(bike, leaning_run.columns, fps=2.0, figsize=(2.0, 2.0), dpi=20)
    with pytest.raises(ValueError, match="gif or .mp4"):
        animator.save(tmp_path / "run.avi", fps=2.0)


# ------------------------------------------------------------------------------------------------
# Drawing and inertia ellipses


def test_inertia_ellipse_of_a_ring_and_a_tilted_rod():
    """A thin ring of radius r in the x-z plane (Ixx = Izz = m r^2 / 2): a circle of radius r / sqrt 2.
    A thin rod of length L in the x-z plane rising forward at 30 degrees (points s (cos t, 0, -sin t)):
    Ixx = m L^2/12 sin^2 t, Izz = m L^2/12 cos^2 t, Ixz = -int x z dm = m L^2/12 cos t sin t; its
    ellipse is the segment of half-length L / sqrt 12 along the rod."""
    m, r = 2.0, 0.3
    ring = np.diag([m * r**2 / 2, m * r**2, m * r**2 / 2])
    a, b, _ = inertia_ellipse(ring, m)
    assert a == pytest.approx(r / math.sqrt(2), rel=1e-14) and b == pytest.approx(r / math.sqrt(2), rel=1e-14)
    L, t = 1.2, math.radians(30.0)
    k = m * L**2 / 12
    rod = np.array([[k * math.sin(t) ** 2, 0.0, k * math.cos(t) * math.sin(t)], [0.0, k, 0.0],
                    [k * math.cos(t) * math.sin(t), 0.0, k * math.cos(t) ** 2]])
    a, b, angle = inertia_ellipse(rod, m)
    assert a == pytest.approx(L / math.sqrt(12), rel=1e-14) and b == pytest.approx(0.0, abs=1e-7)
    assert math.remainder(angle - t, math.pi) == pytest.approx(0.0, abs=1e-14)
    assert inertia_ellipse(np.zeros((3, 3)), 5.0) is None  # a point mass
    assert inertia_ellipse(ring, 0.0) is None  # massless


def test_benchmark_rider_ellipse_leans_forward(bike):
    """Table 1's rider (IBxz = 2.4 kg m^2 > 0, so int x z dm < 0: mass above the centre lies ahead of
    it) gives a long axis tilted forward from the vertical, about 73 degrees from the x axis."""
    p = bike.parameters
    a, b, angle = inertia_ellipse(p.inertia_rear_frame(), p.mB)
    S = np.array([[p.IBzz, -p.IBxz], [-p.IBxz, p.IBxx]]) / p.mB
    assert a * a + b * b == pytest.approx(np.trace(S), rel=1e-14) and a * b == pytest.approx(
        math.sqrt(np.linalg.det(S)), rel=1e-14)
    assert 60.0 < math.degrees(math.remainder(angle, math.pi)) < 90.0


@pytest.mark.parametrize("model", [None, "meijaard2007_simplified.toml", "FisherBenchmark.txt"])
def test_draw_bicycle_writes_a_png(model, tmp_path):
    bike = Bicycle.from_file(None if model is None else MODELS / model)
    path = draw_bicycle(bike, tmp_path / "bike.png")
    with Image.open(path) as image:
        assert image.format == "PNG" and image.size[0] > 800


# ------------------------------------------------------------------------------------------------
# A run read back: contact forces and figures


def test_contact_forces_balance_the_mass_centre_acceleration(bike):
    """d'Alembert for the whole bicycle, horizontally, without loads: the ground's horizontal forces on
    both wheels (the re-derived lateral and longitudinal components, put back together along each
    wheel's axes) equal M a_G, with a_G from central second differences of the mass centre positions
    of the recorded states.  The differences' truncation error is dt^2 / 12 max|x''''|, bounded here
    by the fourth differences of the same positions (times 2); the samples' interpolation error
    (dense output, ~1e-10 m) divided by dt^2 adds ~1e-4 m/s^2."""
    dt = 0.002
    run = simulate(bike, mode="constant-energy", duration=0.6, speed=4.0, initial={"lean": 0.05, "lean_rate": 0.5},
                   sample_interval=dt)
    cols = run.columns
    forces = contact_forces(bike, "constant-energy", Loads(), cols)
    names = ("x", "y", "yaw", "lean", "pitch", "rear_wheel", "steer", "front_wheel")
    total = bike.parameters.total_mass
    com, ground = [], []
    for i in range(len(run.t)):
        pose = body_placements(bike, np.array([cols[n][i] for n in names]))
        com.append(sum(pose.masses[b] * pose.mass_centres[b] for b in BODIES) / total)
        f = np.zeros(2)
        for wheel in ("rear", "front"):
            axle = pose.wheels[wheel].axle
            lateral = np.array([axle[0], axle[1]]) / math.hypot(axle[0], axle[1])
            forward = np.array([lateral[1], -lateral[0]])
            f += forces[f"{wheel}_lateral_force"][i] * lateral + forces[f"{wheel}_longitudinal_force"][i] * forward
        ground.append(f)
    com, ground = np.array(com)[:, :2], np.array(ground)
    acc = (com[2:] - 2 * com[1:-1] + com[:-2]) / dt**2
    fourth = np.max(np.abs(com[4:] - 4 * com[3:-1] + 6 * com[2:-2] - 4 * com[1:-3] + com[:-4])) / dt**4
    tol = total * (2 * dt**2 / 12 * fourth + 1e-4)
    assert np.max(np.abs(total * acc - ground[1:-1])) <= tol
    assert np.max(np.abs(ground)) > 100 * tol  # the forces are not trivially small


def test_lateral_forces_point_into_a_steady_turn(bike):
    """Turning right (yaw rate > 0) the ground pushes both wheels to the right: positive lateral
    forces, in total about M v^2 / R with R = v / yaw rate the rear contact's turn radius (5 %: the
    mass centre turns on a slightly different radius, and after 2 s the turn is not quite steady)."""
    run = simulate(bike, mode="constant-speed", duration=2.0, speed=6.0, initial={"lean": 0.05, "steer": 0.01},
                   sample_interval=0.05)
    forces = contact_forces(bike, "constant-speed", Loads(), run.columns)
    i = -1
    yaw_rate, v = run["yaw_rate"][i], run["speed"][i]
    assert yaw_rate > 0
    assert forces["rear_lateral_force"][i] > 0 and forces["front_lateral_force"][i] > 0
    centripetal = bike.parameters.total_mass * v * yaw_rate
    lateral = forces["rear_lateral_force"][i] + forces["front_lateral_force"][i]
    assert lateral == pytest.approx(centripetal, rel=0.05)


def test_recorded_run_reproduces_the_recorded_columns(loaded_folder, bike):
    """Re-evaluating a loaded constant-speed run (drag, drive torque, a steer-torque pulse with samples
    on its jumps) from its CSV reproduces its normal forces, drive torque, applied power and energy
    (else contact_forces raises), and its energy balance is the one the run reported."""
    folder, result = loaded_folder
    run = load_run(folder)
    assert run.mode == "constant-speed" and run.name == "loaded_run"
    forces = contact_forces(run.bicycle(), run.mode, run.loads(), run.columns)
    assert set(FORCE_COLUMNS) <= set(forces)
    assert np.max(np.abs(forces["rear_normal_force"] - result["rear_normal_force"])) <= (
        REPLAY_TOLERANCE * bike.parameters.total_mass * bike.parameters.g)
    # The CSV holds every value with round-trip precision: the balance is the run's, bit for bit.
    assert np.array_equal(run.result().cumulative_applied_work, result.cumulative_applied_work)
    assert run.result().max_energy_balance_relative == result.max_energy_balance_relative
    assert abs(result.applied_work) > 1.0  # the loads do work: the energy plot has its balance panel


def test_recorded_run_with_the_wrong_loads_is_refused(loaded_folder, tmp_path):
    """A trajectory without the recorded ground forces (as written before they were columns) has them
    re-derived with the summary's loads, and loads that are not the run's are refused."""
    from bicycle_mb.motion.replay import RECORDED_FORCES

    folder, _ = loaded_folder
    copy = tmp_path / "copy"
    copy.mkdir()
    for name in ("trajectory.csv", SUMMARY_FILE):
        (copy / name).write_text((folder / name).read_text())
    lines = (copy / "trajectory.csv").read_text().splitlines()
    keep = [k for k, name in enumerate(lines[0].split(",")) if name not in RECORDED_FORCES]
    (copy / "trajectory.csv").write_text("\n".join(",".join(r.split(",")[k] for k in keep) for r in lines) + "\n")
    summary = json.loads((copy / SUMMARY_FILE).read_text())
    summary["scenario"]["loads"]["drag_area"] = 0.6
    (copy / SUMMARY_FILE).write_text(json.dumps(summary))
    run = load_run(copy)
    with pytest.raises(ScenarioError, match="trajectory.csv: re-evaluating .* not those of the run"):
        draw_recorded_run_figures(run, copy)


def test_recorded_run_figures(loaded_folder, tmp_path):
    folder, _ = loaded_folder
    paths = draw_recorded_run_figures(load_run(folder), tmp_path)
    assert sorted(p.name for p in paths) == sorted(FIGURES.values())
    for p in paths:
        with Image.open(p) as image:
            assert image.format == "PNG"


@pytest.mark.parametrize(("break_it", "message"), [
    (lambda f: (f / "trajectory.csv").unlink(), "trajectory.csv: not found"),
    (lambda f: (f / "trajectory.csv").write_text("t,x\n0.0,0.0\n"), "column 'y' missing"),
    (lambda f: (f / SUMMARY_FILE).write_text("{not json"), "summary.json: not valid JSON"),
], ids=["no csv", "missing column", "bad summary"])
def test_load_run_refuses_a_broken_folder(loaded_folder, tmp_path, break_it, message):
    folder, _ = loaded_folder
    for name in ("trajectory.csv", SUMMARY_FILE):
        (tmp_path / name).write_text((folder / name).read_text())
    break_it(tmp_path)
    with pytest.raises(ScenarioError, match=message):
        load_run(tmp_path)


def test_wheel_axles_are_those_of_the_placements(bike, leaning_run):
    from bicycle_mb.model.placements import wheel_axles

    cols = leaning_run.columns
    q = np.array([cols[n][-1] for n in ("x", "y", "yaw", "lean", "pitch", "rear_wheel", "steer", "front_wheel")])
    axles, pose = wheel_axles(bike, q), body_placements(bike, q)
    for wheel in ("rear", "front"):
        assert np.array_equal(axles[wheel], pose.wheels[wheel].axle)


def test_recorded_loads_are_not_guessed(loaded_folder, tmp_path):
    """A summary whose loads lack a key is refused, naming it, rather than given a default."""
    folder, _ = loaded_folder
    (tmp_path / "trajectory.csv").write_text((folder / "trajectory.csv").read_text())
    summary = json.loads((folder / SUMMARY_FILE).read_text())
    del summary["scenario"]["loads"]["air_density"]
    (tmp_path / SUMMARY_FILE).write_text(json.dumps(summary))
    with pytest.raises(ScenarioError, match=r"summary.json: scenario.loads.air_density = None"):
        load_run(tmp_path).loads()


# ------------------------------------------------------------------------------------------------
# An assembled model: its extra bodies are drawn from the tree's placements


def _assembled() -> Bicycle:
    """The benchmark with a welded rider, an upper body leaning on it about a fore-aft hip axis and a
    basket on the front frame turning about a tilted axis (values illustrative)."""
    from bicycle_mb.model.bodies import read_bodies
    from bicycle_mb.model.parameters import benchmark_parameters

    tables = [
        dict(name="rider", attached_to="rear_frame", joint="fixed", mass=40.0, mass_centre=[0.25, 0.0, -1.15],
             inertia={"xx": 3.1, "yy": 2.9, "zz": 1.2, "xz": 0.4}),
        dict(name="upper_body", attached_to="rider", joint="revolute", axis=[1.0, 0.0, 0.0], point=[0.3, 0.0, -0.85],
             stiffness=800.0, mass=30.0, mass_centre=[0.3, 0.0, -1.2],
             inertia={"xx": 1.5, "yy": 1.2, "zz": 0.8, "xz": 0.3}),
        dict(name="basket", attached_to="front_frame", joint="revolute", axis=[0.6, 0.0, 0.8], point=[1.0, 0.0, -0.8],
             mass=3.0, mass_centre=[1.05, 0.0, -0.95], inertia={"xx": 0.05, "yy": 0.04, "zz": 0.03, "xz": 0.01}),
    ]
    base = benchmark_parameters()
    return Bicycle(base.replace(bodies=read_bodies(tables, "test")))


def _rotation(axis, angle: float) -> np.ndarray:
    """Rodrigues' rotation about the unit ``axis`` by ``angle`` (right-handed)."""
    k = np.asarray(axis, dtype=float)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * K @ K


def test_placements_of_an_assembled_model_place_every_body_as_the_file_does():
    """Upright, every body is where the model file puts it (Table 1's four, B without the rider, and the
    extras), the masses add up to the total, a revolute joint sits at its point along its axis; with the
    upper body turned by a (lean and steer zero) its mass centre is the file's rotated about the hip axis
    by a (Rodrigues), to round-off."""
    bike = _assembled()
    p = bike.parameters
    pose = body_placements(bike, bike.state().q)
    assert list(pose.masses) == [*BODIES, "rider", "upper_body", "basket"]
    assert math.isclose(sum(pose.masses.values()), p.total_mass, rel_tol=1e-15)
    assert pose.masses["rear_frame"] == p.mB and np.allclose(pose.mass_centres["rear_frame"], [p.xB, 0, p.zB],
                                                             atol=1e-15)
    for body in p.bodies:
        assert pose.masses[body.name] == body.mass
        assert np.allclose(pose.mass_centres[body.name], body.mass_centre, atol=1e-15), body.name
        assert np.allclose(pose.inertias[body.name], body.inertia_tensor(), atol=1e-14), body.name
        joint = pose.joints[body.name]
        if body.joint == "revolute":
            assert np.allclose(joint.anchor, body.point, atol=1e-15) and np.allclose(joint.axis, body.axis, atol=1e-15)
        else:
            assert joint.axis is None and np.allclose(joint.anchor, pose.mass_centres[body.attached_to])
    a = 0.4
    q = bike.state(upper_body=a).q
    assert q[bike.layout.index["lean"]] == 0.0
    turned = body_placements(bike, q)
    hip = np.array([0.3, 0.0, -0.85])
    centre = hip + _rotation([1.0, 0.0, 0.0], a) @ (np.array([0.3, 0.0, -1.2]) - hip)
    # (the pitch is 0 with lean and steer 0: the front contact does not depend on the upper body)
    assert np.allclose(turned.mass_centres["upper_body"], centre, atol=1e-15)
    assert np.allclose(turned.mass_centres["rider"], [0.25, 0.0, -1.15], atol=1e-15)


def test_draw_and_animate_an_assembled_model(tmp_path):
    """The drawing and every animation view run on an assembled model; each frame carries a link per
    extra body ending at its mass centre."""
    from bicycle_mb.figures.animation import frame_geometry

    bike = _assembled()
    with Image.open(draw_bicycle(bike, tmp_path / "assembled.png")) as image:
        assert image.format == "PNG" and image.size[0] > 800
    result = simulate(bike, mode="constant-energy", duration=0.3, speed=4.0,
                      initial={"lean_rate": 0.5, "upper_body": 0.1})
    assert result.status == "completed"
    geo = frame_geometry(bike, result.columns, len(result.t) - 1)
    assert set(geo.links) == {"rider", "upper_body", "basket"}
    for body, link in geo.links.items():
        assert np.array_equal(link[1], geo.mass_centres[body])
    for view in VIEWS:
        animator = Animator(bike, result.columns, view=view)
        assert animator.draw(animator.n_frames - 1).row == len(result.t) - 1


def test_lean_steer_figure_has_a_joint_panel_only_on_an_assembled_model(tmp_path):
    """The run figure gets a third panel, the extra coordinates and their rates, on a model that has
    them (a rider's lean), and keeps its two on the Whipple bicycle: 3.0 in a panel at 110 dpi."""
    from bicycle_mb.figures.trajectory import extra_coordinates, plot_lean_steer
    from bicycle_mb.model.parameters import load_model

    root = Path(__file__).resolve().parent.parent
    rider = Bicycle(load_model(root / "models" / "moore2012_browser_jason_rider_lean_passive.toml"))
    for bike, panels in ((rider, 3), (Bicycle(load_model(root / "models" / "meijaard2007_benchmark.toml")), 2)):
        run = simulate(bike, mode="constant-speed", duration=0.3, speed=5.5, initial={"lean_rate": 0.2})
        columns = {"t": run.t, **run.columns}
        assert extra_coordinates(columns) == bike.layout.extra
        path = plot_lean_steer(columns, tmp_path / f"{panels}.png")
        assert Image.open(path).size[1] == round(3.0 * panels * 110)
