"""Branches, names and characteristic speeds of the numerical eigenvalues (``eig`` on an assembled model).

Oracles:

* the Whipple bicycle pushed through the numerical path: its branches, named by their dominant
  coordinate, are Appendix A's branches named by the quartic's rule, and its weave, capsize and
  double-root speeds are Appendix A's;
* a rider on a stiff hip: as the spring stiffens, the bicycle's branches approach the welded rider's
  Appendix A branches at the rate 1/k (the fast hip follows its quasi-static deflection), under the
  same names;
* Moore's (2012) linear model of the free leaning rider in BicycleParameters: the weave and capsize
  speeds found on his matrices.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from bicycle_mb.cli.main import main
from bicycle_mb.linear.analytic import benchmark_coefficients
from bicycle_mb.linear.branches import follow_branches
from bicycle_mb.linear.eigen import characteristic_speeds, eigenvalues
from bicycle_mb.linear.numerical_eigen import SPEED_TOLERANCE, numerical_eigenvalues
from bicycle_mb.model.bodies import read_bodies
from bicycle_mb.model.dynamics import Bicycle
from bicycle_mb.model.parameters import benchmark_parameters, load_model

ROOT = Path(__file__).resolve().parent.parent
FREE = ROOT / "models" / "moore2012_browser_jason_rider_lean.toml"
PASSIVE = ROOT / "models" / "moore2012_browser_jason_rider_lean_passive.toml"
SPEEDS = np.linspace(0.0, 10.0, 21)

#: The numerical state matrices' entries carry bounds of about 1e-12 of their size (the Richardson
#: bound of bicycle_mb.linear.state_matrix); eigenvalues of size up to ~25 1/s that are not near a
#: double root then agree with the exact ones to ~1e-10 (condition numbers of a few here), so 1e-8 1/s
#: leaves two orders.  Near the double root (sampled at 0.5 and 1.0 m/s, 0.18 m/s from it) a
#: perturbation d moves the pair by ~sqrt(d): 1e-6 1/s there.
EIGENVALUE_TOLERANCE, NEAR_DOUBLE_ROOT = 1e-8, 1e-5


def test_the_whipple_bicycles_numerical_branches_are_appendix_as_named_alike():
    for params in (benchmark_parameters(), load_model(ROOT / "models" / "BrowserBenchmark.txt")):
        numerical = numerical_eigenvalues(Bicycle(params), SPEEDS)
        analytic = eigenvalues(benchmark_coefficients(params), SPEEDS)
        assert numerical.names == analytic.names == ("weave", "weave", "capsize", "castering")
        assert numerical.naming_speed == analytic.naming_speed
        near = np.abs(SPEEDS - 0.75)[:, None] < 0.5
        tolerance = np.where(near, NEAR_DOUBLE_ROOT, EIGENVALUE_TOLERANCE)
        assert np.all(np.abs(numerical.eigenvalues - analytic.eigenvalues) <= tolerance), params.name
        assert (numerical.modes == analytic.modes).all()
        # The speeds: bisection to SPEED_TOLERANCE on matrices good to ~1e-12 (a slope of about one
        # 1/s per m/s turns that into ~1e-12 m/s): 2 SPEED_TOLERANCE.  The double root: the
        # discriminant is linear in v there, and the matrices' error moves it by ~1e-12 as well.
        exact = characteristic_speeds(benchmark_coefficients(params))
        for key in ("weave_speed", "capsize_speed", "double_root_speed"):
            assert abs(getattr(numerical, key) - getattr(exact, key)) <= 2 * SPEED_TOLERANCE, (params.name, key)
        assert abs(numerical.weave_frequency - exact.weave_frequency) <= 1e-8


def test_a_stiffening_hip_gives_the_welded_riders_named_branches_at_the_rate_one_over_k():
    """The differences of the bicycle's four branches from the welded rider's (Appendix A) fall as 1/k
    (see test_revolute_bodies' stiffness test for the derivation): quadrupling k divides them by 4
    (within 10%, the next order's share at these stiffnesses), and the names are the welded rider's,
    the rider's own two (its fast hip oscillation) after them."""
    rider = dict(name="upper_body", attached_to="rear_frame", joint="revolute", axis=[1.0, 0.0, 0.0],
                 point=[0.3, 0.0, -0.85], mass=40.0, mass_centre=[0.3, 0.0, -1.25],
                 inertia={"xx": 2.0, "yy": 1.7, "zz": 1.1, "xz": 0.1})
    base = benchmark_parameters()
    welded = base.replace(bodies=read_bodies([{k: v for k, v in rider.items() if k not in ("axis", "point")}
                                              | {"joint": "fixed"}], "test"))
    speeds = np.array([3.0, 5.0, 7.0])
    reference = eigenvalues(benchmark_coefficients(welded.frozen), speeds)
    differences = []
    for k in (2e4, 8e4, 3.2e5):
        sprung = Bicycle(base.replace(bodies=read_bodies([dict(rider, stiffness=k)], "test")))
        result = numerical_eigenvalues(sprung, speeds)
        assert result.names == reference.names + ("upper_body", "upper_body"), result.names
        rider_mode = result.mode("upper_body")
        assert np.all(np.abs(rider_mode.imag) > 20.0)  # the hip's oscillation, sqrt(k / I) rad/s
        differences.append(float(np.max(np.abs(result.eigenvalues[:, :4] - reference.eigenvalues))))
    ratios = differences[0] / differences[1], differences[1] / differences[2]
    assert all(3.6 <= r <= 4.4 for r in ratios), (differences, ratios)


def _moore(path: Path):
    from bicycleparameters.models import MooreRiderLean2012Model
    from bicycleparameters.parameter_dicts import mooreriderlean2012_browser_jason
    from bicycleparameters.parameter_sets import MooreRiderLean2012ParameterSet

    hip = dict(k9=0.0, c9=0.0) if path == FREE else dict(k9=128.0, c9=50.0)
    model = MooreRiderLean2012Model(MooreRiderLean2012ParameterSet(mooreriderlean2012_browser_jason))
    lateral = [3, 5, 7, 8, 10, 11]
    return lambda v: np.linalg.eigvals(model.form_state_space_matrices(v=float(v), **hip)[0][np.ix_(lateral, lateral)])


@pytest.mark.parametrize("path", [FREE, PASSIVE], ids=["free", "passive"])
def test_the_riders_weave_and_capsize_speeds_are_those_of_moores_matrices(path):
    """On Moore's matrices: his eigenvalue nearest our named branch (interpolated between our grid's
    speeds: the branches are 0.5 m/s apart and separated by more than they move there), each speed by
    brentq on its real part.  The two agree within the bisection's width and
    the speed error of the eigenvalues' agreement (test_rider_lean: within ~1e-10 1/s, over slopes of
    about 0.1-1 1/s per m/s): 1e-8 m/s."""
    ours = numerical_eigenvalues(Bicycle(load_model(path)), SPEEDS)
    moore = _moore(path)

    def branch(name: str, v: float) -> complex:
        """Moore's eigenvalue at ``v`` nearest our named branch there (ours agree to ~1e-10)."""
        named = ours.mode(name)[:, 0]
        z = complex(np.interp(v, SPEEDS, named.real), np.interp(v, SPEEDS, named.imag))
        values = moore(v)
        return values[np.argmin(np.abs(values - z))]

    assert ours.names[:4] == ("weave", "weave", "capsize", "castering") and set(ours.names[4:]) == {"upper_body"}
    weave = brentq(lambda v: branch("weave", v).real, 4.5, 5.6, xtol=1e-13)
    capsize = brentq(lambda v: branch("capsize", v).real, 6.5, 7.5, xtol=1e-13)
    assert abs(ours.weave_speed - weave) <= 1e-8 and abs(ours.capsize_speed - capsize) <= 1e-8
    if path == PASSIVE:  # its stable range is bounded by the two
        assert ours.stable_range == [(ours.weave_speed, ours.capsize_speed)]
    else:  # the upper body's own mode (~7 1/s, the inverted pendulum) leaves no stable range
        assert ours.stable_range == [] and np.all(ours.mode("upper_body").real.max(axis=1) > 5.0)


@pytest.mark.parametrize("count", [6, 8], ids=["enumerated", "hungarian"])
def test_branch_following_takes_any_even_number_of_eigenvalues(count):
    """Six or eight eigenvalues given in scrambled order at each speed, known continuous functions of it (the
    complex pair's real part crossing two real ones'; two real ones meeting would be the partners'
    convention, tested in test_branches): the branches come back continuous, whatever the order."""
    rng = np.random.default_rng(7)
    speeds = np.linspace(0.0, 4.0, 41)

    def exact(v):  # (the last two: a second complex pair, for the assignment beyond MAX_ENUMERATED)
        return np.array([-1.0 + 0.5 * v + 2j, -1.0 + 0.5 * v - 2j, -3.0 + 0.5 * v, 0.1 + 0.2 * v, -6.0, -7.0 - v,
                         -2.0 - 0.3 * v + 5j, -2.0 - 0.3 * v - 5j][:count])

    def eig_fn(vs):
        return np.array([rng.permutation(exact(v)) for v in np.atleast_1d(vs)])

    followed = follow_branches(eig_fn, speeds, name_at=lambda v, eigs: None)
    assert followed.names == (None,) * count
    for b in range(count):
        column = followed.eigenvalues[:, b]
        track = [np.argmin(np.abs(exact(v) - z)) for v, z in zip(speeds, column)]
        assert len(set(track)) == 1, (b, track)


def test_eig_json_of_the_passive_rider_names_its_branches(capsys):
    assert main(["eig", str(PASSIVE), "--speeds", "0:10:11", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["method"] == "numerical" and out["names"][:4] == ["weave", "weave", "capsize", "castering"]
    assert out["branches"] == list(range(6)) and len(out["modes"]) == 11 and len(out["modes"][0]) == 6
    assert out["stable_range"] == [[out["weave_speed"], out["capsize_speed"]]]
    assert 0.5 < out["double_root_speed"] < 1.0 and out["naming_speed"] in (10.0, 20.0)


def test_negative_speeds_are_refused_on_an_assembled_model(capsys):
    """Its eigenvalues come from the linearization about forward running (v >= 0); Appendix A takes any
    sign, so the Whipple bicycle keeps negative speeds."""
    for argv in (["eig", str(PASSIVE), "--speeds=-1:5:3"], ["eig", str(FREE), "--speeds=-1:5:3", "--control",
                                                              str(ROOT / "scenarios" / "pd_control_2p0_push.toml")]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert "--speeds: -1.0 m/s" in err and "v >= 0" in err and "Traceback" not in err, err
    assert main(["eig", "--speeds=-1:1:3", "--json"]) == 0
