"""The shipped leaning-rider models against BicycleParameters' ``MooreRiderLean2012Model``.

``scripts/rider_lean_models.py`` translates Moore's (2012) measured parameter set for the rider Jason on
the Batavus Browser into two model files (free upper body; passive hip).  Moore's linear model of the
same bicycle (``bicycleparameters.models.MooreRiderLean2012Model``, his Autolev-generated equations
evaluated in double precision) is an independent derivation: other coordinates (his rear frame pitched
along the steer axis), other equations (Kane's method, symbolic linearization).  Its 12 states hold our
lateral ones (roll ``q4``, steer ``q7``, rider lean ``q9`` and their rates ``u4, u7, u9``) beside six that
do not feed back (positions, yaw, wheel angles, the rear wheel's rate).

Tolerances.  Our lateral state matrix is differentiated from the nonlinear model with a bound per
entry (``A_bound``, the Richardson bound: truncation and measured round-off), and our model's data are
rounded to about 1e-14 relative (``bicycle_mb.linear.linearize``, item 3).  Moore's entries come from
``eval_linear``, 5031 intermediate values each rounded once (eps = 2.2e-16 relative), so each entry's
round-off is at most about ``5031 eps`` of the largest entry in its row (the intermediate sums are of
that size): 1.1e-12 relative.  Each entry must agree within ``A_bound + (5031 + 100) eps |row|``.
Eigenvalues then agree within the Bauer-Fike bound ``kappa(V) ||dA||_2`` of that entrywise bound, and a
speed where the largest real part crosses zero within ``SPEED_TOLERANCE`` (our bisection) plus that
eigenvalue bound over the real part's slope there.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
from bicycleparameters.models import MooreRiderLean2012Model
from bicycleparameters.parameter_dicts import mooreriderlean2012_browser_jason
from bicycleparameters.parameter_sets import MooreRiderLean2012ParameterSet
from scipy.optimize import brentq

from bicycle_mb.linear.analytic import benchmark_coefficients
from bicycle_mb.linear.linearize import MATRIX_NAMES, linearize
from bicycle_mb.linear.numerical_eigen import SPEED_TOLERANCE, numerical_eigenvalues
from bicycle_mb.linear.state_matrix import lateral_state_matrix
from bicycle_mb.model.dynamics import CONSTANT_SPEED, Bicycle
from bicycle_mb.model.parameters import load_model
from bicycle_mb.verification.verify import relative_errors

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "models"
FREE = MODELS / "moore2012_browser_jason_rider_lean.toml"
PASSIVE = MODELS / "moore2012_browser_jason_rider_lean_passive.toml"
#: Moore's passive hip for each shipped file (the script's constants: de Lorenzo & Hubbard 1996).
HIP = {FREE: dict(k9=0.0, c9=0.0), PASSIVE: dict(k9=128.0, c9=50.0)}
#: Moore's state indices of roll, steer, rider lean and their rates; his inputs T4, T7, T9.
LATERAL = [3, 5, 7, 8, 10, 11]
#: Round-off of one of Moore's entries, relative to its row (module docstring).
MOORE_ROUNDING = (5031 + 100) * np.finfo(float).eps
SPEEDS = [0.0, 0.5, 2.0, 4.0, 4.8, 6.0, 6.9, 8.0, 10.0]


def _script():
    spec = importlib.util.spec_from_file_location("rider_lean_models", ROOT / "scripts" / "rider_lean_models.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def moore(path: Path):
    model = MooreRiderLean2012Model(MooreRiderLean2012ParameterSet(mooreriderlean2012_browser_jason))

    def matrices(v: float):
        A, B = model.form_state_space_matrices(v=v, **HIP[path])
        return A, A[np.ix_(LATERAL, LATERAL)], B[LATERAL]

    return matrices


def _tolerance(bound: np.ndarray, reference: np.ndarray) -> np.ndarray:
    row = np.max(np.abs(reference), axis=1, keepdims=True)
    return bound + MOORE_ROUNDING * row


def test_the_shipped_rider_models_are_what_the_script_writes_from_bicycleparameters():
    texts = _script().model_texts()
    assert sorted(texts) == sorted([FREE.name, PASSIVE.name])
    for name, text in texts.items():
        assert (MODELS / name).read_text() == text, f"rerun scripts/rider_lean_models.py: {name} differs"
    assert _script().main(["--check"]) == 0


def test_the_bicycle_without_the_upper_body_is_bicycleparameters_own_benchmark_set():
    """BicycleParameters also ships the benchmark parameters of this bicycle with only the rider's legs
    on the rear frame (``meijaard2007_browser_jasonlegs``, converted by Moore's own code).  The
    script's translation gives the same 26 numbers: each comes from at most about eight rounded
    operations (a rotation, sums, products) on numbers of size at most 2 (m, kg m^2), so to 8 ulps of 2
    absolute (the trail is a difference of two lengths near 1.2 m)."""
    from bicycleparameters.parameter_dicts import meijaard2007_browser_jasonlegs as legs

    ours = load_model(FREE).as_dict()
    for symbol, value in ours.items():
        assert abs(value - legs[symbol]) <= 8 * np.spacing(2.0), (symbol, value, legs[symbol])


def test_the_folded_rider_is_bicycleparameters_benchmark_set_of_the_same_rider():
    """BicycleParameters' ``meijaard2007_browser_jason`` (the benchmark parameters of this bicycle with
    the whole rider on the rear frame, rounded in BicycleParameters' own derivation): B's ten numbers
    agree to 5e-5 relative (4.5e-5 measured, IBxz; the set's rounding), every other symbol but the
    wheels' Ixx to 1e-9.  The wheels' IRxx and IFxx are swapped between that set and the rider-lean set
    (each holds the other's value exactly): ours follow the rider-lean set, which the state-matrix
    comparison with Moore's model above checks."""
    from bicycleparameters.parameter_dicts import meijaard2007_browser_jason as whole

    ours = load_model(FREE).frozen.as_dict()
    for symbol, value in ours.items():
        if symbol in ("IRxx", "IFxx"):
            continue
        tolerance = 5e-5 if symbol.endswith("B") or "IB" in symbol else 1e-9
        assert abs(value - whole[symbol]) <= tolerance * abs(whole[symbol]), (symbol, value, whole[symbol])
    assert (ours["IRxx"], ours["IFxx"]) == (whole["IFxx"], whole["IRxx"]) and ours["IRxx"] != ours["IFxx"]


def test_the_passive_model_is_the_free_one_with_moores_hip():
    free, passive = load_model(FREE), load_model(PASSIVE)
    assert free.whipple == passive.whipple
    (a,), (b,) = free.bodies, passive.bodies
    assert (a.stiffness, a.damping) == (0.0, 0.0) and (b.stiffness, b.damping) == (128.0, 50.0)
    assert a.as_table() == dict(b.as_table(), stiffness=0.0, damping=0.0)


@pytest.mark.parametrize("path", [FREE, PASSIVE], ids=["free", "passive"])
def test_the_lateral_state_matrix_is_moores(path):
    bicycle = Bicycle(load_model(path))
    assert bicycle.parameters.lateral_coordinates == ("lean", "steer", "upper_body")
    matrices = moore(path)
    for v in SPEEDS:
        full, A, B = matrices(v)
        ours = lateral_state_matrix(bicycle, speed=v, mode=CONSTANT_SPEED)
        tol_A = _tolerance(ours.A_bound, A)
        assert np.all(np.abs(ours.A - A) <= tol_A), (v, np.max(np.abs(ours.A - A) - tol_A))
        tol_B = _tolerance(ours.B_bound, B)
        assert np.all(np.abs(ours.B - B) <= tol_B), (v, np.max(np.abs(ours.B - B) - tol_B))
        # The lateral block is the whole dynamics: Moore's twelve eigenvalues are its six and six zeros.
        rest = np.sort_complex(np.linalg.eigvals(full))
        lateral = np.linalg.eigvals(A)
        assert np.sum(np.abs(rest) < 1e-9 * np.max(np.abs(lateral))) >= 6
        # Eigenvalues: Bauer-Fike, kappa(V) times the 2-norm of the entrywise bound.
        values, vectors = np.linalg.eig(A)
        radius = np.linalg.cond(vectors) * np.linalg.norm(tol_A, 2)
        for z in ours.eigenvalues():
            assert np.min(np.abs(values - z)) <= radius, (v, z, values, radius)


def _largest_real(A: np.ndarray) -> float:
    return float(np.max(np.linalg.eigvals(A).real))


def test_the_stable_speed_range_and_crossings_are_moores():
    """The passive rider is self-stable between two speeds (Moore 2012: the hip's stiffness and damping
    restore the Whipple bicycle's stable range); the free upper body is unstable at every speed (its
    inverted-pendulum mode, about 7 1/s, does not change with speed)."""
    grid = np.linspace(0.0, 10.0, 21)
    for path in (FREE, PASSIVE):
        matrices = moore(path)
        top = [_largest_real(matrices(v)[1]) for v in grid]
        ours = numerical_eigenvalues(Bicycle(load_model(path)), grid)
        expected = []
        for a, b, ra, rb in zip(grid[:-1], grid[1:], top[:-1], top[1:]):
            if (ra < 0) != (rb < 0):
                expected.append(brentq(lambda v: _largest_real(matrices(v)[1]), a, b, xtol=1e-13))
        assert [c["speed"] for c in ours.crossings] == pytest.approx(expected, abs=1.0)  # same count, order
        for crossing, speed in zip(ours.crossings, expected):
            A = matrices(speed)[1]
            values, vectors = np.linalg.eig(A)
            bound = lateral_state_matrix(Bicycle(load_model(path)), speed=speed).A_bound
            radius = np.linalg.cond(vectors) * np.linalg.norm(_tolerance(bound, A), 2)
            h = 1e-4
            slope = abs(_largest_real(matrices(speed + h)[1]) - _largest_real(matrices(speed - h)[1])) / (2 * h)
            assert abs(crossing["speed"] - speed) <= SPEED_TOLERANCE + radius / slope, (crossing, speed)
        if path is FREE:
            assert expected == [] and ours.stable_range == [] and min(top) > 5.0
        else:
            assert len(expected) == 2 and len(ours.stable_range) == 1
            low, high = ours.stable_range[0]
            assert (low, high) == (ours.crossings[0]["speed"], ours.crossings[1]["speed"])
            assert 4.0 < low < high < 8.0


def welded_model(path: Path) -> Path:
    """The free rider model with its hip ``fixed`` (the rigid rider), written next to ``path``."""
    text = FREE.read_text()
    for key in ("axis", "point", "stiffness", "damping"):
        text = "\n".join(line for line in text.splitlines() if not line.startswith(f"{key} = ")) + "\n"
    path.write_text(text.replace('joint = "revolute"', 'joint = "fixed"'))
    return path


def test_the_rider_welded_is_the_folded_rigid_rider_of_appendix_a(tmp_path):
    """With the hip ``fixed`` the model is the rigid-rider bicycle: the upper body folded into the rear
    frame by the parallel-axis theorem, whose coefficients Appendix A gives (the linearizer's 1e-12
    relative, as in ``tests/test_bodies.py``)."""
    welded = Bicycle(load_model(welded_model(tmp_path / "welded.toml")))
    assert welded.parameters.lateral_coordinates == ("lean", "steer")
    reference = benchmark_coefficients(load_model(FREE).frozen)
    lin = linearize(welded, speed=5.0, mode=CONSTANT_SPEED)
    for name in MATRIX_NAMES:
        err = relative_errors(getattr(lin.coefficients, name), getattr(reference, name))
        assert err.max() <= 1e-12, (name, err)


def test_the_shipped_rider_scenarios(tmp_path):
    """The passive rider's kick dies away inside its stable range; the free upper body falls at a speed
    where the rigid rider is self-stable, and the rigid rider from the same state does not.

    Bounds: the passive run's slowest eigenvalues at 5.5 m/s have real part -0.51 1/s (the lateral
    state matrix); from its peak (about 0.09 rad near 1 s) the lean must have fallen by at least
    ``exp(-0.3 * 8)`` by 10 s, a margin for the nonlinear terms at 0.09 rad and for the slow
    oscillation of the pair.  The free upper body grows at 7.2 1/s (e^8.7 over the run from an initial
    tilt of order 1e-4 rad): past 1 rad by 1.2 s; the rigid rider's least stable eigenvalue at 6 m/s
    is negative, so its lean stays of the order of the kick's 0.01 rad/s times a second."""
    from bicycle_mb.motion.scenario import load_scenario
    from bicycle_mb.motion.simulate import run_scenario

    passive = run_scenario(load_scenario(ROOT / "scenarios" / "rider_lean_passive_coast_5p5.toml"))
    assert passive.status == "completed"
    lean = np.abs(passive["lean"])
    peak = int(np.argmax(lean))
    assert lean[-1] <= lean[peak] * np.exp(-0.3 * (passive["t"][-1] - passive["t"][peak] - 1.0))
    free_scenario = ROOT / "scenarios" / "rider_lean_free_fall_6p0.toml"
    free = run_scenario(load_scenario(free_scenario))
    assert free.status == "completed" and abs(free["upper_body"][-1]) > 1.0 and np.max(np.abs(free["lean"])) < 0.3
    rigid_scenario = tmp_path / "rigid.toml"
    rigid_scenario.write_text(free_scenario.read_text().replace(
        'model = "../models/moore2012_browser_jason_rider_lean.toml"',
        f'model = "{welded_model(tmp_path / "welded.toml").as_posix()}"'))
    rigid = run_scenario(load_scenario(rigid_scenario))
    assert rigid.status == "completed" and np.max(np.abs(rigid["lean"])) < 0.01


@pytest.mark.parametrize("path", [FREE, PASSIVE], ids=["free", "passive"])
def test_verify_passes_on_the_rider_models(path):
    """Every applicable check passes.  The free upper body is unstable at max Re lambda ~ 7.2 1/s at
    5 m/s: its small-deviation runs are cut to ln(MAX_GROWTH) / max Re lambda (the linear solution
    grows at most 100-fold), the passive one (stable at 5 m/s) keeps the 3 s asked for."""
    import math

    from bicycle_mb.verification.small_deviation import MAX_GROWTH
    from bicycle_mb.verification.verify import verify

    report = verify(Bicycle(load_model(path)))
    assert report.passed, [c.name for c in report.checks if c.passed is False]
    details = next(c.details for c in report.checks if c.name == "small_deviation_linear")
    assert details["requested_duration"] == 3.0
    fastest = float(np.max(lateral_state_matrix(Bicycle(load_model(path)), speed=report.speed).eigenvalues().real))
    assert details["fastest_growth_rate"] == pytest.approx(fastest, rel=1e-9)
    if fastest * 3.0 > math.log(MAX_GROWTH):
        assert path == FREE and details["duration"] == pytest.approx(math.log(MAX_GROWTH) / fastest, rel=1e-12)
    else:
        assert path == PASSIVE and details["duration"] == 3.0
