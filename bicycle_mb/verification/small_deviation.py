"""The small-deviation checks: nonlinear runs from upright at a self-stable speed with a lean-rate
perturbation ``eps``, histories scaled by ``eps``.

Two comparisons, each a check:

* ``small_deviation_modes``: constant speed against constant energy;
* ``small_deviation_linear``: both nonlinear runs against the solution of the analytic linear
  equations.

The scaled histories are ``x(t) / eps = x_lin(t) + eps^2 x_3(t) + O(eps^4)``: by the lateral mirror
symmetry the nonlinear terms of the lateral motion are cubic, and at constant energy the speed
changes by O(eps^2).  So each scaled difference is ``d(eps) = C eps^2 (1 + O(eps^2))``, with ``C``
set by the cubic terms of the equations and the speed change.  Each check tests both halves of that
law:

* the *order*: ``d`` at the SPACAR perturbations (1e-3, 1e-4, 1e-5 rad/s, as the paper did) is fitted
  as ``eps^p`` over those the runs resolve (``d`` above the integrator's local error tolerance per
  step on the scaled state, ``sqrt(n) (atol/eps + rtol S)``, about 1e-11: on some bicycles ``C eps^2``
  is of that size at 1e-5, and there ``d`` is the integrator's); at least two must be resolved, and
  ``p`` must lie in :data:`ORDER_RANGE`, 2 +- 0.2.  An error in the linear terms makes
  ``d`` O(1) (``p`` near 0), one that breaks the symmetry O(eps) (``p`` near 1).  The O(eps^2)
  corrections move ``p`` by ~1e-6; the integration error at 1e-5 (measured ~0.4% of ``d``) by ~1e-3;
  0.2 would allow an error of ~60% of ``d`` at the smallest perturbation and still tells 2 from 1
  and 3.
* the *size* ``C``: the same runs at :data:`EPS_CUBIC` = 1e-2 on the integrated path and on the
  reference path (:class:`bicycle_mb.verification.reference_path.ReferenceODE`: contact.py and the
  KKT solve), whose ``C`` must agree.  A change of the cubic terms in either path changes its
  ``C``; the O(eps^2) correction (1e-4 of ``C`` at 1e-2) is the same in both.  ``worst`` is the
  relative difference of the two ``C``.  Threshold: each run keeps each step's local error within
  ``sqrt(n) (atol + rtol |y_i|)`` (RMS norm over the n components), which on the scaled lateral state
  (magnitude ``S``, the largest of the scaled linear solution's lean, steer and rates, plus 1 for
  the components coupled into it) is ``sqrt(n) rtol (S + 1)`` per step; over the N steps of both runs,
  grown by at most ``G = max(1, exp(max Re lambda T))`` (the linear equations' eigenvalues at the
  speed), the difference of the scaled histories is at most ``sqrt(n) rtol (S + 1) G (N_int + N_ref)``.
  :data:`SAFETY` = 10 covers the local error estimate's own uncertainty; divided by ``C eps^2`` it is
  the relative threshold (~2e-3 on the benchmark; measured ~1e-9).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from ..linear.analytic import LinearCoefficients, benchmark_coefficients
from ..model.conventions import LINEAR_COORDINATES
from ..model.dynamics import CONSTANT_ENERGY, CONSTANT_SPEED, MODES, Bicycle
from .records import Check
from .reference_path import CountedODE, ReferenceODE

__all__ = ["SMALL_DEVIATION_RTOL", "SMALL_DEVIATION_ATOL_PER_EPS", "EPS_CUBIC", "ORDER_RANGE", "SAFETY",
           "linear_response", "small_deviation_runs", "small_deviation_checks", "fit_order"]

#: Integration tolerances of the small-deviation runs: relative 1e-12, absolute 1e-13 of the
#: perturbation, so that the integration error stays far below the O(eps^2) differences measured.
SMALL_DEVIATION_RTOL = 1e-12
SMALL_DEVIATION_ATOL_PER_EPS = 1e-13
#: Perturbation (rad/s) at which the eps^2 coefficient is compared between the two paths.
EPS_CUBIC = 1e-2
ORDER_RANGE = (1.8, 2.2)
SAFETY = 10.0
#: The most the linear solution may grow over the runs, ``exp(max Re lambda T)``: where the upright
#: motion is unstable faster than ``ln(MAX_GROWTH) / duration`` (a free upper body falls at about 7 1/s)
#: the runs are shortened to ``T = ln(MAX_GROWTH) / max Re lambda``, so that the perturbed motion stays
#: small: the eps^2 law's own correction is ``O((eps G)^2)`` relative, 1e-2 at eps = 1e-3 and
#: ``G = 100``, which moves the fitted order by about 0.004 of its accepted 0.2.  Unstable by less (every
#: shipped Whipple bicycle is verified at a self-stable speed), the runs keep their duration.
MAX_GROWTH = 100.0


def linear_response(coeffs, speed: float, x0: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Solution ``[lean, steer, lean_rate, steer_rate]`` of the linear equations, shape (n, 4); or, with
    ``coeffs`` a state matrix (ndarray, 2k x 2k, :mod:`bicycle_mb.linear.state_matrix`), of ``z' = A z``."""
    A = coeffs if isinstance(coeffs, np.ndarray) else coeffs.state_matrix(speed)
    return np.array([expm(A * t) @ x0 for t in times])


def fit_order(eps: np.ndarray, values: np.ndarray) -> float:
    """Least-squares slope of log(values) against log(eps) (NaN with fewer than two positive values)."""
    good = np.isfinite(values) & (values > 0)
    if good.sum() < 2:
        return math.nan
    return float(np.polyfit(np.log(eps[good]), np.log(values[good]), 1)[0])


def _run(fun, ode, y0, duration, times, eps, coordinates=LINEAR_COORDINATES):
    sol = solve_ivp(CountedODE(fun), (0.0, duration), y0, method="DOP853", t_eval=times, rtol=SMALL_DEVIATION_RTOL,
                    atol=SMALL_DEVIATION_ATOL_PER_EPS * eps)
    if not sol.success:
        raise RuntimeError(f"small-deviation run ({ode.mode}, eps = {eps:g}) failed: {sol.message}")
    cols = [ode.index[n] for n in coordinates]
    # DOP853 takes 12 evaluations per step (the last stage is reused): the number of steps.
    return sol.y[cols].T / eps, max(1, int(sol.nfev) // 12)


def _differences(histories: dict, linear: np.ndarray) -> tuple[float, float]:
    cs, ce = histories[CONSTANT_SPEED], histories[CONSTANT_ENERGY]
    return (float(np.max(np.abs(cs - ce))),
            float(max(np.max(np.abs(cs - linear)), np.max(np.abs(ce - linear)))))


def small_deviation_runs(bicycle: Bicycle, *, speed: float, perturbations, duration: float,
                         analytic: LinearCoefficients | None = None, state_matrix: np.ndarray | None = None,
                         n_samples: int = 301, progress=None) -> dict:
    """Nonlinear runs from upright at ``speed`` with initial lean rate ``eps``, in both modes, on the
    integrated path (:class:`ReducedODE`, as every simulation), and at :data:`EPS_CUBIC` on both paths.

    The linear solution is that of ``analytic`` (default: Appendix A of the bicycle), or, for a model
    with extra coordinates, of its own lateral ``state_matrix`` (:mod:`bicycle_mb.linear.state_matrix`,
    over its :attr:`~bicycle_mb.model.parameters.BicycleParameters.lateral_coordinates`), whose
    coordinates are then the ones compared.

    The runs last ``duration`` (s), or less where the upright motion is unstable fast
    (:data:`MAX_GROWTH`).  Returns the duration run, the one asked for and the largest real part of the
    linear equations' eigenvalues (1/s), the sample times, the scaled histories of the lateral coordinates (lean and steer for the
    Whipple bicycle) ``/ eps`` per mode and perturbation, the linear solution (scaled), for each
    perturbation the largest scaled difference between the modes and between the nonlinear and linear
    solutions, and under ``"cubic"`` the same two differences at :data:`EPS_CUBIC` from both paths with
    their step counts and the bound's terms.
    """
    from ..model.reduced_ode import ReducedODE

    say = progress or (lambda message: None)
    coordinates = bicycle.parameters.lateral_coordinates
    k = len(coordinates)
    if state_matrix is None:
        linear_model = analytic or benchmark_coefficients(bicycle.parameters)
    else:
        linear_model = np.asarray(state_matrix, float)
    rate = -speed / bicycle.parameters.rR
    A = linear_model if isinstance(linear_model, np.ndarray) else linear_model.state_matrix(speed)
    fastest = float(np.linalg.eigvals(A).real.max())
    requested = duration
    if fastest * duration > math.log(MAX_GROWTH):
        duration = math.log(MAX_GROWTH) / fastest
    times = np.linspace(0.0, duration, n_samples)
    x0 = np.zeros(2 * k)
    x0[k] = 1.0  # the lean rate
    linear_full = linear_response(linear_model, speed, x0, times)
    linear = linear_full[:, :k]
    histories: dict = {mode: [] for mode in MODES}
    stats: dict = {mode: [] for mode in MODES}
    for eps in perturbations:
        for mode in MODES:
            say(f"  {mode}, lean rate {eps:g} rad/s")
            ode = ReducedODE(bicycle, mode, rear_wheel_rate=rate)
            y0 = ode.y_from_state(bicycle.state(lean_rate=eps, rear_wheel_rate=rate))
            h, steps = _run(ode, ode, y0, duration, times, eps, coordinates)
            histories[mode].append(h)
            stats[mode].append({"n_steps": steps})
    modes_diff, linear_diff = [], []
    for k in range(len(perturbations)):
        m, l = _differences({mode: histories[mode][k] for mode in MODES}, linear)
        modes_diff.append(m)
        linear_diff.append(l)

    say(f"  eps^2 coefficient at lean rate {EPS_CUBIC:g} rad/s: integrated and reference path")
    cubic = {"eps": EPS_CUBIC}
    for path in ("integrated", "reference"):
        hist, steps = {}, 0
        for mode in MODES:
            ode = ReducedODE(bicycle, mode, rear_wheel_rate=rate)
            state = bicycle.state(lean_rate=EPS_CUBIC, rear_wheel_rate=rate)
            fun = ode if path == "integrated" else ReferenceODE(bicycle, ode, rear_wheel_rate=rate)
            hist[mode], n = _run(fun, ode, ode.y_from_state(state), duration, times, EPS_CUBIC, coordinates)
            steps = max(steps, n)
        cubic[path] = dict(zip(("modes_difference", "linear_difference"), _differences(hist, linear)))
        cubic[path]["n_steps"] = steps
    cubic["growth"] = float(max(1.0, math.exp(fastest * duration)))
    cubic["scale"] = float(np.max(np.abs(linear_full))) + 1.0
    cubic["n_components"] = len(ReducedODE(bicycle, CONSTANT_ENERGY).names)
    return {"speed": speed, "perturbations": list(perturbations), "duration": duration,
            "requested_duration": requested, "fastest_growth_rate": fastest, "times": times, "linear": linear,
            "histories": histories, "modes_difference": modes_diff, "linear_difference": linear_diff,
            "stats": stats, "cubic": cubic}


def small_deviation_checks(small: dict) -> list:
    """The two checks from :func:`small_deviation_runs` (module docstring)."""
    eps = np.array(small["perturbations"])
    cubic = small["cubic"]
    floor = (SAFETY * math.sqrt(cubic["n_components"]) * SMALL_DEVIATION_RTOL * cubic["scale"] * cubic["growth"]
             * (cubic["integrated"]["n_steps"] + cubic["reference"]["n_steps"]))
    step_tolerance = math.sqrt(cubic["n_components"]) * (SMALL_DEVIATION_ATOL_PER_EPS
                                                         + SMALL_DEVIATION_RTOL * cubic["scale"])
    out = []
    for key, name, what in (("modes_difference", "small_deviation_modes", "constant speed vs constant energy"),
                            ("linear_difference", "small_deviation_linear", "nonlinear vs analytic linear solution")):
        diffs = np.array(small[key])
        # The order is fitted over the perturbations whose scaled difference the runs resolve: above the
        # integrator's local error tolerance per step on the scaled state, sqrt(n) (atol/eps + rtol S).
        # Below it (on some bicycles at 1e-5, where C eps^2 is ~1e-12) the difference is the integrator's.
        resolved = diffs > step_tolerance
        order = fit_order(eps[resolved], diffs[resolved]) if resolved.sum() >= 2 else math.nan
        ref, got = cubic["reference"][key], cubic["integrated"][key]
        worst = abs(got - ref) / ref if ref > 0 else math.nan
        threshold = floor / ref if ref > 0 else math.nan
        order_ok = ORDER_RANGE[0] <= order <= ORDER_RANGE[1]
        details = {"perturbations": eps.tolist(), "scaled_differences": diffs.tolist(),
                   "resolved": resolved.tolist(), "step_tolerance": step_tolerance,
                   "digits": [-math.log10(d) if d > 0 else 16.0 for d in diffs], "order": order,
                   "order_range": list(ORDER_RANGE), "order_ok": order_ok,
                   "duration": small.get("duration"), "requested_duration": small.get("requested_duration"),
                   "fastest_growth_rate": small.get("fastest_growth_rate"),
                   "eps_squared_coefficient": {"eps": cubic["eps"], "integrated": got / cubic["eps"] ** 2,
                                               "reference": ref / cubic["eps"] ** 2}}
        passed = bool(worst <= threshold and order_ok)
        if resolved.sum() < 2:
            details["error"] = (f"fewer than two perturbations give a scaled difference above the integrator's "
                                f"per-step tolerance {step_tolerance:.2g}: the eps^2 law cannot be fitted")
        elif not order_ok:
            details["error"] = (f"the scaled differences fall as eps^{order:.3g}, not eps^2 (accepted "
                                f"{ORDER_RANGE[0]}-{ORDER_RANGE[1]})")
        out.append(Check(name, f"nonlinear small-deviation runs, {what}: the eps^2 law, its order over eps = "
                         f"{', '.join(f'{e:g}' for e in eps)} rad/s (accepted {ORDER_RANGE[0]}-{ORDER_RANGE[1]}) and "
                         f"its coefficient at eps = {cubic['eps']:g} from the integrated vs the reference path "
                         f"(relative difference)", worst, threshold, passed, details))
    return out
