"""SPACAR-style verification of the nonlinear model against the analytic benchmark equations.

The paper's authors verified their linearized equations by linearizing a nonlinear multibody model
numerically (SPACAR) at constant speed and at constant energy (same coefficients to about 14 digits)
and by comparing nonlinear small-deviation runs at constant speed and constant energy (about 9
digits).  :func:`verify` does the same for any bicycle and says how many digits it got:

1. ``linearization``: the finite-difference linearization (:mod:`bicycle_mb.linear.linearize`) in both
   modes against the Appendix A coefficients, per entry (and its own check that the state matrix
   linearized at the verification speed agrees with the one assembled from the coefficients);
2. ``modes``: constant-speed against constant-energy linearization (scaled by the analytic entries);
3. ``eigenvalues``: eigenvalues from the numerical matrices against the analytic ones over a speed
   range, and the weave and capsize speeds from both;
4. ``small_deviation_modes``: nonlinear runs from upright at a self-stable speed with lean-rate
   perturbations ``eps``, scaled by ``eps``, at constant speed against constant energy: the
   difference, and its order in ``eps`` (2 expected: the speed change is O(eps^2));
5. ``small_deviation_linear``: the same nonlinear runs against the solution of the analytic linear
   equations (order 2 expected: by mirror symmetry the nonlinear terms are cubic).

*Digits* of agreement of ``a`` with reference ``r`` are ``-log10(|a - r| / |r|)`` (for a zero
reference entry, relative to the largest entry of its matrix), capped at 16.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm

from ..linear.analytic import LinearCoefficients, benchmark_coefficients
from ..model.conventions import LINEAR_COORDINATES
from ..model.dynamics import CONSTANT_ENERGY, CONSTANT_SPEED, MODES, Bicycle
from ..linear.eigen import characteristic_speeds, eigenvalues
from ..linear.linearize import MATRIX_NAMES, Linearization, linearize
from ..model.parameters import BicycleParameters

__all__ = ["Thresholds", "Check", "VerificationReport", "verify", "digits", "relative_errors"]


@dataclass(frozen=True)
class Thresholds:
    """Pass thresholds of the checks (all relative).

    coefficient : largest error of a linear coefficient (zeros: relative to the matrix's largest entry).
    eigenvalue : largest ``|lambda_num - lambda_ref| / max(1, |lambda_ref|)`` over the speed range.
    speed : largest relative error of the weave and capsize speeds.
    small_deviation : largest scaled difference (rad per rad/s of perturbation) at the smallest
        perturbation, for both small-deviation comparisons.
    order_range : accepted range of the fitted order of the scaled differences in the perturbation.
    """

    coefficient: float = 1e-13
    eigenvalue: float = 1e-12
    speed: float = 1e-12
    small_deviation: float = 1e-8
    order_range: tuple[float, float] = (1.8, 2.2)


@dataclass
class Check:
    """One verification check: what was measured, against what threshold, and whether it passed."""

    name: str
    description: str
    worst: float
    threshold: float
    passed: bool
    details: dict = field(default_factory=dict)

    @property
    def digits(self) -> float:
        return digits_of(self.worst)

    def as_dict(self) -> dict:
        return {"name": self.name, "description": self.description, "worst": self.worst,
                "digits": self.digits, "threshold": self.threshold, "passed": self.passed,
                "details": self.details}


@dataclass
class VerificationReport:
    """All checks for one bicycle, plus the data behind them (for plots and reports)."""

    model: str
    speed: float
    checks: list
    analytic: LinearCoefficients
    linearizations: dict
    eigen_speeds: np.ndarray
    eigen: dict
    small_deviation: dict

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)

    @property
    def failed(self) -> list:
        return [c for c in self.checks if not c.passed]

    def as_dict(self) -> dict:
        return {"model": self.model, "speed": self.speed, "passed": self.passed,
                "checks": [c.as_dict() for c in self.checks]}


def digits_of(error: float) -> float:
    """Significant digits of agreement for a relative error (capped at 16)."""
    if not np.isfinite(error):
        return 0.0
    return float(min(16.0, -math.log10(error))) if error > 0 else 16.0


def relative_errors(value: np.ndarray, reference: np.ndarray, scale_from: np.ndarray | None = None) -> np.ndarray:
    """Per-entry relative error of ``value`` against ``reference``.

    Each entry is divided by the magnitude of the corresponding entry of ``scale_from`` (default:
    the reference); where that entry is zero, by the largest entry of ``scale_from``.
    """
    value, reference = np.asarray(value, float), np.asarray(reference, float)
    s = reference if scale_from is None else np.asarray(scale_from, float)
    scale = np.where(s != 0, np.abs(s), np.max(np.abs(s)))
    return np.abs(value - reference) / scale


def digits(value: np.ndarray, reference: np.ndarray, scale_from: np.ndarray | None = None) -> np.ndarray:
    """Per-entry significant digits of agreement (see :func:`relative_errors`)."""
    return np.vectorize(digits_of)(relative_errors(value, reference, scale_from))


def _coefficient_check(name, description, numeric: LinearCoefficients, reference: LinearCoefficients,
                       threshold: float, scale_from: LinearCoefficients | None = None) -> Check:
    details, worst = {}, 0.0
    scale_from = scale_from or reference
    for m in MATRIX_NAMES:
        err = relative_errors(getattr(numeric, m), getattr(reference, m), getattr(scale_from, m))
        worst = max(worst, float(err.max()))
        details[m] = {"digits": [[digits_of(e) for e in row] for row in err], "relative_error": err.tolist()}
    return Check(name, description, worst, threshold, worst <= threshold, details)


def _eigen_checks(analytic: LinearCoefficients, lins: dict, speeds: np.ndarray, th: Thresholds):
    ref = eigenvalues(analytic, speeds, characteristic=False).eigenvalues
    ref_speeds = characteristic_speeds(analytic, float(speeds.min()), float(speeds.max()))
    eig = {"analytic": ref}
    worst_eig, worst_speed, details = 0.0, 0.0, {}
    for mode, lin in lins.items():
        num = eigenvalues(lin.coefficients, speeds, characteristic=False).eigenvalues
        eig[mode] = num
        err = float(np.max(np.abs(num - ref) / np.maximum(1.0, np.abs(ref))))
        worst_eig = max(worst_eig, err)
        found = characteristic_speeds(lin.coefficients, float(speeds.min()), float(speeds.max()))
        d = {"eigenvalue_error": err}
        for key in ("weave_speed", "capsize_speed"):
            a, n = getattr(ref_speeds, key), getattr(found, key)
            if a is None or n is None:
                e = 0.0 if a is None and n is None else math.inf
            else:
                e = abs(n - a) / abs(a)
            worst_speed = max(worst_speed, e)
            d[key] = {"analytic": a, "numerical": n, "relative_error": e, "digits": digits_of(e)}
        details[mode] = d
    checks = [
        Check("eigenvalues", f"eigenvalues from the numerical matrices vs analytic, {speeds.min():g}-"
              f"{speeds.max():g} m/s ({speeds.size} speeds)", worst_eig, th.eigenvalue,
              worst_eig <= th.eigenvalue, {m: {"eigenvalue_error": d["eigenvalue_error"]} for m, d in details.items()}),
        Check("characteristic_speeds", "weave and capsize speeds from the numerical vs analytic matrices",
              worst_speed, th.speed, worst_speed <= th.speed,
              {m: {k: d[k] for k in ("weave_speed", "capsize_speed")} for m, d in details.items()}),
    ]
    return checks, eig


def verify(bicycle: Bicycle, *, reference: BicycleParameters | None = None, speed: float | None = None,
           eigen_speeds=None, perturbations=(1e-3, 1e-4, 1e-5), duration: float = 3.0,
           thresholds: Thresholds = Thresholds(), progress=None) -> VerificationReport:
    """Run all checks on one bicycle.

    Parameters
    ----------
    reference : BicycleParameters, optional
        Parameters of the analytic reference (default: the bicycle's own).  Giving other ones
        checks that the verification notices a model that differs from its reference.
    speed : float, optional
        Speed (m/s) of the linearizations and small-deviation runs.  Default: the middle of the
        self-stable range of the analytic equations, or 5 m/s if there is none in 0-10 m/s.
    eigen_speeds : array_like, optional
        Speeds of the eigenvalue comparison (default 0-10 m/s, 101 speeds).
    perturbations : sequence of float
        Initial lean rates (rad/s) of the small-deviation runs.
    duration : float
        Duration of each small-deviation run (s).
    progress : callable(str), optional
        Called with a short message as each stage starts.
    """
    say = progress or (lambda message: None)
    analytic = benchmark_coefficients(reference or bicycle.parameters)
    if speed is None:
        found = characteristic_speeds(analytic, 0.0, 10.0)
        speed = float(np.mean(found.stable_range[0])) if found.stable_range else 5.0
    speeds = np.linspace(0.0, 10.0, 101) if eigen_speeds is None else np.asarray(eigen_speeds, float)
    checks = []

    say("finite-difference linearization, both modes")
    lins: dict[str, Linearization] = {mode: linearize(bicycle, speed=speed, mode=mode) for mode in MODES}
    for mode, lin in lins.items():
        checks.append(_coefficient_check(
            f"linearization_{mode.replace('-', '_')}", f"{mode} linearization at {speed:g} m/s vs Appendix A",
            lin.coefficients, analytic, thresholds.coefficient))
        checks[-1].details["error_estimate"] = {k: v.tolist() for k, v in lin.error_estimate.items()}
        # The state matrix linearized at the asked speed must agree with the one assembled from the
        # coefficients (extracted at the reference speed), within their error bounds.
        checks[-1].details["speed_check"] = {"ratio": lin.speed_check.ratio, "passed": lin.speed_check.passed,
                                             "reference_speed": lin.reference_speed}
        checks[-1].passed = checks[-1].passed and lin.speed_check.passed
    checks.append(_coefficient_check(
        "modes", "constant-speed vs constant-energy linearization", lins[CONSTANT_SPEED].coefficients,
        lins[CONSTANT_ENERGY].coefficients, thresholds.coefficient, scale_from=analytic))

    say("eigenvalues against speed")
    eig_checks, eig = _eigen_checks(analytic, lins, speeds, thresholds)
    checks.extend(eig_checks)

    say("nonlinear small-deviation runs")
    small = small_deviation_runs(bicycle, speed=speed, perturbations=perturbations, duration=duration,
                                 analytic=analytic, progress=say)
    checks.extend(_small_deviation_checks(small, thresholds))
    return VerificationReport(model=bicycle.name, speed=float(speed), checks=checks, analytic=analytic,
                              linearizations=lins, eigen_speeds=speeds, eigen=eig, small_deviation=small)


# ------------------------------------------------------------------------------------------------
# Small-deviation runs


def linear_response(coeffs: LinearCoefficients, speed: float, x0: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Solution ``[lean, steer, lean_rate, steer_rate]`` of the linear equations, shape (n, 4)."""
    A = coeffs.state_matrix(speed)
    return np.array([expm(A * t) @ x0 for t in times])


def _fit_order(eps: np.ndarray, values: np.ndarray) -> float:
    """Least-squares slope of log(values) against log(eps)."""
    good = values > 0
    if good.sum() < 2:
        return math.nan
    return float(np.polyfit(np.log(eps[good]), np.log(values[good]), 1)[0])


def _small_deviation_checks(small: dict, th: Thresholds) -> list:
    eps = np.array(small["perturbations"])
    out = []
    for key, name, what in (("modes_difference", "small_deviation_modes", "constant speed vs constant energy"),
                            ("linear_difference", "small_deviation_linear", "nonlinear vs analytic linear solution")):
        diffs = np.array(small[key])
        order = _fit_order(eps, diffs)
        worst = float(diffs[np.argmin(eps)])
        ok = worst <= th.small_deviation and th.order_range[0] <= order <= th.order_range[1]
        out.append(Check(name, f"nonlinear small-deviation runs, {what}: largest scaled difference at the smallest "
                         f"perturbation, and its order in the perturbation (expected 2, accepted "
                         f"{th.order_range[0]}-{th.order_range[1]})", worst, th.small_deviation, ok,
                         {"perturbations": eps.tolist(), "scaled_differences": diffs.tolist(),
                          "digits": [digits_of(d) for d in diffs], "order": order}))
    return out


#: Integration tolerances of the small-deviation runs: relative 1e-12, absolute 1e-13 of the
#: perturbation, so that integration error stays far below the O(eps^2) differences measured.
SMALL_DEVIATION_RTOL = 1e-12
SMALL_DEVIATION_ATOL_PER_EPS = 1e-13


def small_deviation_runs(bicycle: Bicycle, *, speed: float, perturbations, duration: float,
                         analytic: LinearCoefficients | None = None, n_samples: int = 301, progress=None) -> dict:
    """Nonlinear runs from upright at ``speed`` with initial lean rate ``eps``, in both modes.

    Returns the sample times, the scaled lean and steer histories ``(lean, steer) / eps`` per mode and
    perturbation, the linear solution (scaled), and for each perturbation the largest scaled
    difference between the modes and between the nonlinear (constant-speed and constant-energy) and
    linear solutions.  The runs use the same first-order system as every simulation
    (:class:`bicycle_mb.model.reduced_ode.ReducedODE`).
    """
    from scipy.integrate import solve_ivp

    from ..model.reduced_ode import ReducedODE

    say = progress or (lambda message: None)
    analytic = analytic or benchmark_coefficients(bicycle.parameters)
    rate = -speed / bicycle.parameters.rR
    times = np.linspace(0.0, duration, n_samples)
    linear = linear_response(analytic, speed, np.array([0.0, 0.0, 1.0, 0.0]), times)[:, :2]
    histories: dict = {mode: [] for mode in MODES}
    stats: dict = {mode: [] for mode in MODES}
    for eps in perturbations:
        for mode in MODES:
            say(f"  {mode}, lean rate {eps:g} rad/s")
            ode = ReducedODE(bicycle, mode, rear_wheel_rate=rate)
            y0 = ode.y_from_state(bicycle.state(lean_rate=eps, rear_wheel_rate=rate))
            sol = solve_ivp(ode, (0.0, duration), y0, method="DOP853", t_eval=times, rtol=SMALL_DEVIATION_RTOL,
                            atol=SMALL_DEVIATION_ATOL_PER_EPS * eps)
            if not sol.success:
                raise RuntimeError(f"small-deviation run ({mode}, eps = {eps:g}) failed: {sol.message}")
            cols = [ode.index[n] for n in LINEAR_COORDINATES]
            histories[mode].append((sol.y[cols].T / eps))
            stats[mode].append({"n_rhs": int(sol.nfev)})
    modes_diff, linear_diff = [], []
    for k, eps in enumerate(perturbations):
        cs, ce = histories[CONSTANT_SPEED][k], histories[CONSTANT_ENERGY][k]
        modes_diff.append(float(np.max(np.abs(cs - ce))))
        linear_diff.append(float(max(np.max(np.abs(cs - linear)), np.max(np.abs(ce - linear)))))
    return {"speed": speed, "perturbations": list(perturbations), "times": times, "linear": linear,
            "histories": histories, "modes_difference": modes_diff, "linear_difference": linear_diff,
            "stats": stats}
