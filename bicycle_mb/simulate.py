"""Integration of the constrained motion: stepping, stop events, sampling and the result object.

The first-order system integrated is :class:`bicycle_mb.dynamics.ReducedODE`: the seven coordinates
other than the pitch and the independent speeds.  The pitch and the dependent rates are re-solved
from the constraints at every evaluation, so every sampled state satisfies the holonomic and
nonholonomic constraints to round-off; the residuals are still measured at every sample and reported.

Speed and modes
---------------
``speed`` (m/s) sets the initial rear-wheel rotation rate relative to the rear frame to
``-speed / rR`` in both modes (SPACAR's ``ed 4 1``):

* ``constant-energy``: free coasting.  That rate is only an initial condition; no drive torque acts,
  and without applied loads the total energy is conserved.
* ``constant-speed``: that rate is held for the whole run (one more constraint); the drive torque it
  takes is recorded.  Energy is then not conserved: it changes by the drive work.

The forward speed reported (``speed`` column) is that of the rear contact point along the ground,
``-rR * (pitch_rate + rear_wheel_rate)`` (the rear wheel's spin relative to the heading frame times
its radius); upright it equals the ``speed`` the run started with.

Stepping
--------
The run steps one of scipy's ``solve_ivp`` solver classes by hand (any of :data:`METHODS`; the
default LSODA, Adams methods of variable order, needs fewer right-hand-side evaluations than DOP853
at the default tolerances on all but one shipped scenario), so that each accepted step can be sampled
through its dense output, progress reported, and a failure stop the run with everything up to the
last accepted step kept:

* the bicycle falls: ``|lean|`` reaches ``fall_lean`` (rad, default 80 degrees): the crossing is
  located on the step's dense output; status ``fell``;
* the solver fails (e.g. the step size underflows): status ``failed`` with the solver's message;
* the constraint equations turn singular (an uncontrolled fall can whip the handlebar round towards
  90 degrees, where the front wheel's rolling direction no longer determines the motion, before the
  lean reaches 80): at every accepted step the dependent-rate block ``A_d`` of the constraint matrix is
  checked; a change of sign of ``det A_d`` over the step (the motion crossed the singular
  configuration, which a step can jump without any evaluation noticing) or a reciprocal condition
  number below :data:`NEAR_SINGULAR_RCOND` stops the run at the last state before, status ``failed``,
  the message naming the configuration and the time;
* a :class:`~bicycle_mb.errors.ConfigurationError` raised inside the right-hand side (singular
  equations, pitch not solvable) is caught: the step is retried from the last accepted state with
  smaller steps (a trial stage of a large step may leave the region where the bicycle can roll while
  the true motion does not), and if it persists the run stops with status ``failed`` and a message
  naming the cause and the time.

Loads may be discontinuous in time (a steer-torque pulse): a loads object with a ``breakpoints``
attribute (such as :class:`LoadSchedule`) makes the run restart the solver at each breakpoint, so no
step straddles a jump.

Residuals, energy drift and applied work are measured at the output samples (``sample_interval``
apart, plus the final state).  An energy balance ``E(t) - E(0) - W(t)`` violated beyond what the
tolerances explain adds a warning to the message (:attr:`SimulationResult.energy_warning`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable, Mapping

import numpy as np
from scipy import integrate
from scipy.optimize import brentq

from . import kernels
from .conventions import (
    COORDINATE_NAMES,
    COORDINATES,
    RATE_NAMES,
)
from .dynamics import CONSTANT_ENERGY, MODES, Bicycle, Loads, ReducedODE
from .errors import ConfigurationError
from .kernels import N_OUTPUTS, OUTPUT_QUANTITIES

__all__ = [
    "METHODS",
    "DEFAULTS",
    "INITIAL_NAMES",
    "COLUMNS",
    "COLUMN_UNITS",
    "COMPLETED",
    "FELL",
    "ENERGY_BALANCE_TOLERANCE",
    "ENERGY_BALANCE_TOLERANCE_LOADED",
    "NEAR_SINGULAR_RCOND",
    "FAILED",
    "SteerTorquePulse",
    "LoadSchedule",
    "SimulationResult",
    "simulate",
    "run_scenario",
]

#: The ``solve_ivp`` method names and their solver classes.
METHODS: dict[str, type] = {
    "RK23": integrate.RK23,
    "RK45": integrate.RK45,
    "DOP853": integrate.DOP853,
    "Radau": integrate.Radau,
    "BDF": integrate.BDF,
    "LSODA": integrate.LSODA,
}

#: Defaults of the run settings.  The state is O(1) in SI units, so atol 1e-12 is ~100x below rtol.
DEFAULTS: dict[str, object] = {
    "method": "LSODA",
    "rtol": 1e-10,
    "atol": 1e-12,
    "max_step": math.inf,
    "sample_interval": 0.01,
    "fall_lean": math.radians(80.0),  # 1.3962634015954636 rad
}

#: Initial values a run takes (rad, rad/s); the rear-wheel rate comes from ``speed``.
INITIAL_NAMES: tuple[str, ...] = ("lean", "steer", "yaw", "lean_rate", "steer_rate")

COMPLETED, FELL, FAILED = "completed", "fell", "failed"

#: Output columns, in the order of ``trajectory.csv``, with their units.
COLUMN_UNITS: dict[str, str] = {
    "t": "s",
    **{c.name: c.unit for c in COORDINATES},
    **{c.rate_name: c.rate_unit for c in COORDINATES},
    "speed": "m/s",
    "kinetic_energy": "J",
    "potential_energy": "J",
    "total_energy": "J",
    "holonomic_residual": "m",
    "nonholonomic_residual": "m/s",
    "rear_normal_force": "N",
    "front_normal_force": "N",
    "drive_torque": "N m",
    "applied_power": "W",
    "front_contact_x": "m",
    "front_contact_y": "m",
}
COLUMNS: tuple[str, ...] = tuple(COLUMN_UNITS)

#: Largest relative violation of the energy balance ``E(t) - E(0) - W(t)`` accepted without a warning,
#: without applied power (exact balance; integration error at the default tolerances is ~1e-11) and
#: with it (the Simpson work over 0.01 s samples closes the balance to ~1e-8 over the 5 s transient).
ENERGY_BALANCE_TOLERANCE = 1e-7
ENERGY_BALANCE_TOLERANCE_LOADED = 1e-4

#: A run stops (status failed) when the reciprocal condition number of the constraints' dependent-rate
#: block falls below this at a step's end, or its determinant changes sign over a step (the motion
#: crossed the singular configuration).  Near it the dependent rates grow like 1/rcond and their
#: round-off residual with them (measured 5e-17 to 3e-16 m/s over rcond): 1e-5 keeps it below 1e-10.
NEAR_SINGULAR_RCOND = 1e-5

# A sample row is the time, then the leading entries of ReducedODE.outputs' row.
assert COLUMNS == ("t", *COORDINATE_NAMES, *(c.rate_name for c in COORDINATES), *OUTPUT_QUANTITIES), COLUMNS

#: Largest constraint residuals accepted in the initial state (m, m/s).
_START_TOLERANCE = 1e-10
#: Retries of a step whose right-hand side raised, each with an 8x smaller maximum step.
_RETRIES = 3
_RETRY_SHRINK = 8.0


# ------------------------------------------------------------------------------------------------
# Loads that change in time


@dataclass(frozen=True)
class SteerTorquePulse:
    """A rectangular steer-torque pulse: ``magnitude`` (N m) on ``start <= t < start + duration`` (s)."""

    magnitude: float
    start: float
    duration: float

    @property
    def end(self) -> float:
        return self.start + self.duration


@dataclass(frozen=True)
class LoadSchedule:
    """Constant loads plus an optional steer-torque pulse; callable ``t -> Loads``.

    ``breakpoints`` lists the times where the loads jump, where a run restarts its solver.
    """

    base: Loads = Loads()
    pulse: SteerTorquePulse | None = None

    def __post_init__(self):
        on = None
        if self.pulse is not None:
            on = Loads(lean_torque=self.base.lean_torque,
                       steer_torque=self.base.steer_torque + self.pulse.magnitude,
                       drive_torque=self.base.drive_torque, drag_area=self.base.drag_area,
                       air_density=self.base.air_density)
        object.__setattr__(self, "_on", on)

    @property
    def breakpoints(self) -> tuple[float, ...]:
        return () if self.pulse is None else (self.pulse.start, self.pulse.end)

    def __call__(self, t: float) -> Loads:
        p = self.pulse
        if p is not None and p.start <= t < p.end:
            return self._on
        return self.base


# ------------------------------------------------------------------------------------------------
# Result


@dataclass
class SimulationResult:
    """A run's outcome, in the manner of scipy's ``OdeResult``.

    Attributes
    ----------
    status : str
        ``"completed"`` (reached the end), ``"fell"`` (``|lean|`` reached ``fall_lean``; ``t_end`` is
        the time it did) or ``"failed"`` (solver failure or singular constraints; the samples end at the
        last accepted step).
    message : str
        What happened, with the time, and for a failure what to try.
    t : ndarray, shape (n,)
        Sample times (s): every ``sample_interval`` from 0, then the final time.
    columns : dict of str -> ndarray, shape (n,)
        Sampled values by name, see :data:`COLUMNS` / :data:`COLUMN_UNITS`.
    mode, method : str
    n_rhs : int
        Right-hand-side evaluations (finite-difference Jacobians of the implicit methods included).
    n_steps : int
        Accepted steps.
    wall_time_s : float
        Wall time of the whole run, sampling included (s).
    settings : dict
        The run's settings (duration, speed, initial values, tolerances ...), for the summary.
    """

    status: str
    message: str
    t: np.ndarray
    columns: dict
    mode: str
    method: str
    n_rhs: int
    n_steps: int
    wall_time_s: float
    settings: dict = field(default_factory=dict)

    @property
    def success(self) -> bool:
        """True unless the run failed (a fall is a legitimate outcome of a run)."""
        return self.status != FAILED

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    @property
    def t_end(self) -> float:
        return float(self.t[-1]) if len(self.t) else 0.0

    @property
    def final(self) -> dict[str, float]:
        """The final state by name: the eight coordinates and their rates."""
        return {n: float(self.columns[n][-1]) for n in COORDINATE_NAMES + RATE_NAMES}

    @property
    def max_holonomic_residual(self) -> float:
        """Largest wheel contact height residual over the samples (m)."""
        return float(np.max(self.columns["holonomic_residual"]))

    @property
    def max_nonholonomic_residual(self) -> float:
        """Largest contact-point slip velocity component over the samples (m/s)."""
        return float(np.max(self.columns["nonholonomic_residual"]))

    @property
    def initial_energy(self) -> float:
        return float(self.columns["total_energy"][0])

    @property
    def energy_drift_relative(self) -> float:
        """``(E(t_end) - E(0)) / |E(0)|`` of the total energy.  Conserved only in constant-energy
        mode without loads; otherwise compare :attr:`applied_work`."""
        e = self.columns["total_energy"]
        return float((e[-1] - e[0]) / abs(e[0]))

    @property
    def max_energy_deviation_relative(self) -> float:
        """``max |E(t) - E(0)| / |E(0)|`` over the samples."""
        e = self.columns["total_energy"]
        return float(np.max(np.abs(e - e[0])) / abs(e[0]))

    @property
    def cumulative_applied_work(self) -> np.ndarray:
        """Work of the applied loads and the drive torque from t = 0 to each sample (J), by Simpson's
        rule over the samples (error ~ ``sample_interval**4`` while the power is smooth; the trapezoidal
        rule on scipy < 1.12; exactly zero without applied loads)."""
        p, t = self.columns["applied_power"], self.t
        simpson = getattr(integrate, "cumulative_simpson", None)  # scipy >= 1.12
        if len(t) < 3 or simpson is None:
            return np.concatenate([[0.0], np.cumsum(0.5 * (p[1:] + p[:-1]) * np.diff(t))])[: len(t)]
        return simpson(p, x=t, initial=0.0)

    @property
    def applied_work(self) -> float:
        """Work of the applied loads and the drive torque over the run (J), see
        :attr:`cumulative_applied_work`."""
        return float(self.cumulative_applied_work[-1]) if len(self.t) else 0.0

    @property
    def energy_balance_relative(self) -> float:
        """``(E(t_end) - E(0) - applied work) / |E(0)|``: near zero in both modes (to the accuracy
        of :attr:`applied_work`)."""
        e = self.columns["total_energy"]
        return float((e[-1] - e[0] - self.applied_work) / abs(e[0]))

    @property
    def max_energy_balance_relative(self) -> float:
        """``max |E(t) - E(0) - W(t)| / |E(0)|`` over the samples, W the applied work so far."""
        e = self.columns["total_energy"]
        return float(np.max(np.abs(e - e[0] - self.cumulative_applied_work)) / abs(e[0]))

    @property
    def energy_warning(self) -> str | None:
        """A warning when the energy balance is violated beyond what the integration tolerances and
        the work quadrature explain (the motion passed close to a singular configuration, where the
        results stop being trustworthy), else None.

        Threshold: :data:`ENERGY_BALANCE_TOLERANCE` without applied power (the balance is exact then),
        :data:`ENERGY_BALANCE_TOLERANCE_LOADED` with it (the work is a quadrature over the samples).
        """
        if not len(self.t):
            return None
        e = self.columns["total_energy"]
        error = np.abs(e - e[0] - self.cumulative_applied_work) / abs(e[0])
        loaded = bool(np.any(self.columns["applied_power"] != 0.0))
        limit = ENERGY_BALANCE_TOLERANCE_LOADED if loaded else ENERGY_BALANCE_TOLERANCE
        bad = np.flatnonzero(error > limit)
        if not bad.size:
            return None
        causes = "the motion passed close to a singular configuration or the tolerances are too loose"
        if loaded:
            causes += " (or the samples are too far apart for the work of the applied loads)"
        return (f"the energy balance is violated by {float(np.max(error)):.3g} relative (first above {limit:g} at "
                f"t = {float(self.t[bad[0]]):.6g} s): {causes}; do not trust the results after that time")

    @property
    def first_negative_normal_force(self) -> dict | None:
        """``{"wheel", "t", "force"}`` of the first sample where a wheel's normal force is negative (the
        ground would have to pull: a real wheel lifts off there, the model's bilateral contact does not),
        or None."""
        first = None
        for wheel in ("rear", "front"):
            n = self.columns[f"{wheel}_normal_force"]
            idx = np.flatnonzero(n < 0.0)
            if idx.size and (first is None or self.t[idx[0]] < first["t"]):
                first = {"wheel": wheel, "t": float(self.t[idx[0]]), "force": float(n[idx[0]])}
        return first

    def summary(self) -> dict:
        """The JSON summary (``summary.json``)."""
        note = ("total energy conserved up to the work of the applied loads"
                if self.mode == CONSTANT_ENERGY else
                "constant-speed mode: the total energy changes by the drive work (see applied_work)")
        return {
            "status": self.status,
            "message": self.message,
            "success": self.success,
            "t_end": self.t_end,
            "final": self.final,
            "max_holonomic_residual": self.max_holonomic_residual,
            "max_nonholonomic_residual": self.max_nonholonomic_residual,
            "energy_drift_relative": self.energy_drift_relative,
            "max_energy_deviation_relative": self.max_energy_deviation_relative,
            "applied_work": self.applied_work,
            "energy_balance_relative": self.energy_balance_relative,
            "max_energy_balance_relative": self.max_energy_balance_relative,
            "energy_note": note,
            "energy_warning": self.energy_warning,
            "first_negative_normal_force": self.first_negative_normal_force,
            "n_rhs": self.n_rhs,
            "n_steps": self.n_steps,
            "n_samples": int(len(self.t)),
            "wall_time_s": self.wall_time_s,
            "mode": self.mode,
            "method": self.method,
            "settings": self.settings,
        }


# ------------------------------------------------------------------------------------------------
# The run


def _check_settings(mode, duration, speed, method, rtol, atol, max_step, sample_interval, fall_lean) -> None:
    if mode not in MODES:
        raise ValueError(f"unknown mode {mode!r}; the modes are {', '.join(MODES)}")
    if method not in METHODS:
        raise ValueError(f"unknown integration method {method!r}; the methods are {', '.join(METHODS)}")
    checks = (
        ("duration", duration, duration > 0 and math.isfinite(duration), "a positive finite time (s)"),
        ("speed", speed, math.isfinite(speed), "a finite speed (m/s)"),
        ("rtol", rtol, rtol > 0 and math.isfinite(rtol), "positive"),
        ("atol", atol, atol > 0 and math.isfinite(atol), "positive"),
        ("max_step", max_step, max_step > 0, "positive (inf for no limit)"),
        ("sample_interval", sample_interval, sample_interval > 0 and math.isfinite(sample_interval),
         "a positive finite time (s)"),
        ("fall_lean", fall_lean, 0 < fall_lean < math.pi / 2, "in (0, pi/2) rad"),
    )
    for name, value, ok, what in checks:
        if not ok:
            raise ValueError(f"{name} = {value!r} must be {what}")


def simulate(bicycle: Bicycle, *, mode: str, duration: float, speed: float,
             initial: Mapping[str, float] | None = None, loads: Loads | Callable[[float], Loads] = Loads(),
             method: str = DEFAULTS["method"], rtol: float = DEFAULTS["rtol"], atol: float = DEFAULTS["atol"],
             max_step: float = DEFAULTS["max_step"], sample_interval: float = DEFAULTS["sample_interval"],
             fall_lean: float = DEFAULTS["fall_lean"],
             progress: Callable[[float, float], None] | None = None) -> SimulationResult:
    """Integrate the rolling bicycle from a consistent initial state.

    Parameters
    ----------
    bicycle : Bicycle
    mode : {"constant-energy", "constant-speed"}
    duration : float
        End time (s); the run starts at t = 0.
    speed : float
        Initial forward speed (m/s): the rear-wheel rate relative to the rear frame starts at
        ``-speed / rR`` (and is held there in constant-speed mode).
    initial : dict, optional
        ``lean``, ``steer``, ``yaw`` (rad), ``lean_rate``, ``steer_rate`` (rad/s); missing means 0.
        The pitch and the dependent rates are solved from the constraints.
    loads : Loads or callable t -> Loads
        Applied loads; a callable with a ``breakpoints`` attribute (:class:`LoadSchedule`) restarts
        the solver at each breakpoint.
    method : str
        A ``solve_ivp`` method name, see :data:`METHODS`.
    rtol, atol, max_step : float
        Solver tolerances and step limit.
    sample_interval : float
        Output spacing (s).
    fall_lean : float
        ``|lean|`` (rad) at which the bicycle counts as fallen and the run stops.
    progress : callable (t, duration) -> None, optional
        Called after every accepted step.

    Returns
    -------
    SimulationResult

    Raises
    ------
    ValueError
        A bad setting (names it).
    ConfigurationError
        The initial conditions cannot be made consistent (the run does not start).
    """
    wall0 = time.perf_counter()
    duration, speed, rtol, atol = float(duration), float(speed), float(rtol), float(atol)
    max_step, sample_interval, fall_lean = float(max_step), float(sample_interval), float(fall_lean)
    _check_settings(mode, duration, speed, method, rtol, atol, max_step, sample_interval, fall_lean)
    initial = dict(initial or {})
    unknown = [k for k in initial if k not in INITIAL_NAMES]
    if unknown:
        raise ValueError(f"unknown initial value {unknown[0]!r}; the initial values are {', '.join(INITIAL_NAMES)}")
    for k, v in initial.items():
        if not math.isfinite(v):
            raise ValueError(f"initial {k} = {v!r} is not finite")
    if not abs(initial.get("lean", 0.0)) < fall_lean:
        raise ValueError(f"initial lean = {initial['lean']!r} rad is already beyond fall_lean = {fall_lean!r} rad")

    rear_rate = -speed / bicycle.parameters.rR
    ode = ReducedODE(bicycle, mode, loads=loads, rear_wheel_rate=rear_rate)
    try:
        state0 = bicycle.state(**initial, rear_wheel_rate=rear_rate)
        first = bicycle.evaluate(state0, ode.loads_at(0.0), mode)
    except ConfigurationError as exc:
        raise ConfigurationError(f"cannot make the initial conditions consistent ({_show(initial)}): {exc}") from None
    worst = max(first.holonomic_residual, first.nonholonomic_residual)
    if not worst <= _START_TOLERANCE:
        raise ConfigurationError(
            f"the initial state ({_show(initial)}) violates the constraints by {worst:.3g} "
            f"(tolerance {_START_TOLERANCE:g}); the run does not start")
    y0 = ode.y_from_state(state0)

    stepper = _Stepper(ode, METHODS[method], rtol=rtol, atol=atol, max_step=max_step, duration=duration,
                       sample_interval=sample_interval, fall_lean=fall_lean, progress=progress,
                       breakpoints=getattr(loads, "breakpoints", ()), pitch0=state0.coordinate("pitch"))
    try:
        rcond0 = stepper._step_end(y0)[2]
    except _SampleFailure as exc:
        raise ConfigurationError(f"cannot make the initial conditions consistent ({_show(initial)}): {exc}") from None
    if not rcond0 >= NEAR_SINGULAR_RCOND:
        raise ConfigurationError(
            f"the initial state ({_show(initial)}) is too close to a singular configuration of the rolling "
            f"constraints (reciprocal condition number {rcond0:.2g} < {NEAR_SINGULAR_RCOND:g}); the run does not start")
    status, message = stepper.run(y0)
    t, columns = stepper.columns()
    settings = {
        "duration": duration, "speed": speed, "initial": {k: float(initial.get(k, 0.0)) for k in INITIAL_NAMES},
        "rtol": rtol, "atol": atol, "max_step": max_step, "sample_interval": sample_interval,
        "fall_lean": fall_lean, "rear_wheel_rate_initial": rear_rate,
    }
    result = SimulationResult(status=status, message=message, t=t, columns=columns, mode=mode, method=method,
                              n_rhs=ode.n_evaluations, n_steps=stepper.n_steps, wall_time_s=0.0, settings=settings)
    warnings = [result.energy_warning] if result.energy_warning is not None else []
    lift = result.first_negative_normal_force
    if lift is not None:
        warnings.append(f"the {lift['wheel']} wheel's normal force is negative ({lift['force']:.4g} N) from "
                        f"t = {lift['t']:.6g} s: a real wheel would lift off there, while the model's contact "
                        f"holds it to the ground, so the motion after that time is not physical")
    if warnings:
        result.message = f"{message}. Warning: " + "; ".join(warnings)
    result.wall_time_s = time.perf_counter() - wall0
    return result


def run_scenario(scenario, *, progress: Callable[[float, float], None] | None = None) -> SimulationResult:
    """Run a :class:`bicycle_mb.scenario.Scenario` (any object with its attributes)."""
    return simulate(
        scenario.bicycle(), mode=scenario.mode, duration=scenario.duration, speed=scenario.speed,
        initial=scenario.initial, loads=scenario.loads(), method=scenario.method, rtol=scenario.rtol,
        atol=scenario.atol, max_step=scenario.max_step, sample_interval=scenario.sample_interval,
        fall_lean=scenario.fall_lean, progress=progress)


def _show(initial: Mapping[str, float]) -> str:
    return ", ".join(f"{k} = {initial.get(k, 0.0)!r}" for k in INITIAL_NAMES)


class _Stepper:
    """Steps a scipy solver over [0, duration], segment by segment between load breakpoints, and
    evaluates the full state at the sample times as it goes (so the pitch Newton iteration is always
    warm-started close by, and a run that stops keeps everything up to then)."""

    def __init__(self, ode: ReducedODE, solver_class, *, rtol, atol, max_step, duration, sample_interval,
                 fall_lean, progress, breakpoints, pitch0):
        self.ode = ode
        self.solver_class = solver_class
        self.rtol, self.atol, self.max_step = rtol, atol, max_step
        self.duration, self.dt, self.fall_lean = duration, sample_interval, fall_lean
        self.progress = progress
        self.loads = ode.loads
        self.bounds = [b for b in sorted(set(float(b) for b in breakpoints)) if 0.0 < b < duration] + [duration]
        self.i_lean = ode.index["lean"]
        self.n_steps = 0
        # Output rows: t, then ReducedODE.outputs' row (COLUMNS are its leading entries).
        self._buf = np.empty((int(min(duration / sample_interval, 1e6)) + 8, 1 + N_OUTPUTS))
        self._n = 0
        self._t_last = math.nan  # time of the last row, as a float
        self._next_k = 1
        # Pitch of the latest state solved here (Newton warm start for the next one, so that every
        # sample stays on the branch of the pitch solution the motion is on), and at the last
        # accepted step's end.
        self._pitch = self._pitch_accepted = float(pitch0)
        self._det_sign, self._rcond = math.nan, math.nan

    # samples ------------------------------------------------------------------------------------
    def _step_end(self, y: np.ndarray) -> tuple[float, float, float]:
        """Pitch, sign of ``det A_d`` and reciprocal condition number of ``A_d`` at an accepted step's
        end, ``A_d`` the dependent-rate block of the constraint matrix (the pitch iteration
        warm-started from the latest solved state)."""
        self.ode.pitch_guess = self._pitch
        try:
            return self.ode.constraint_check(y)
        except ConfigurationError as exc:
            raise _SampleFailure(f"the accepted state cannot be evaluated: {exc}") from None

    def _accept(self, pitch: float, sign: float, rcond: float) -> None:
        self._pitch = self._pitch_accepted = pitch
        self._det_sign, self._rcond = sign, rcond

    def _restore_warm_start(self) -> None:
        # ReducedODE warm-starts its pitch Newton iteration from its last evaluation, which after a
        # failed trial stage may lie on another branch of the front contact condition; restart it
        # from the last accepted state (and at the start from the initial pitch, not its default 0).
        self.ode.pitch_guess = self._pitch_accepted
        self._pitch = self._pitch_accepted

    def _record(self, t: float, y: np.ndarray) -> None:
        """Append the sample (t, y), replacing a last sample at the same time.

        The row (see :data:`COLUMNS`) is written in place by :meth:`ReducedODE.outputs`, the
        integrated system itself, its pitch iteration warm-started from the latest solved state."""
        n, buf = self._n, self._buf
        if n == len(buf):
            self._buf = buf = np.concatenate([buf, np.empty_like(buf)])
        ode = self.ode
        ode.pitch_guess = self._pitch
        try:
            ode.outputs(t, y, buf[n, 1:])
        except ConfigurationError as exc:
            raise _SampleFailure(f"the state at t = {t:.6g} s cannot be evaluated: {exc}") from None
        buf[n, 0] = t
        self._pitch = ode.pitch_guess
        if n and abs(self._t_last - t) <= 1e-12 * max(1.0, t):
            buf[n - 1] = buf[n]
        else:
            self._n = n + 1
        self._t_last = t

    @property
    def _last_row(self) -> np.ndarray:
        return self._buf[self._n - 1, : len(COLUMNS)]

    def _sample_until(self, t_new: float, dense) -> None:
        """Record the samples k * dt in (previous, t_new] from a step's dense output."""
        dense = _fast_dense(dense)
        while True:
            tk = self._next_k * self.dt
            if tk > t_new * (1 + 1e-14) or tk > self.duration * (1 + 1e-14):
                return
            tk = min(tk, t_new)
            self._record(tk, np.asarray(dense(tk), dtype=float))
            self._next_k += 1

    def columns(self) -> tuple[np.ndarray, dict]:
        data = self._buf[: self._n, : len(COLUMNS)]
        columns = {name: data[:, i].copy() for i, name in enumerate(COLUMNS)}
        return columns["t"], columns

    # right-hand side per segment ------------------------------------------------------------------
    def _fun_for(self, a: float, b: float):
        """Right-hand side for the segment [a, b]: loads taken from inside the segment (right-continuous
        schedule, so at ``b`` the value just before it).  A failing evaluation raises
        ConfigurationError and leaves its time in ``ode.failed_t``."""
        ode, loads = self.ode, self.loads
        if callable(loads) and len(self.bounds) > 1:
            b_in = math.nextafter(b, -math.inf)
            ode.loads = lambda t: loads(min(max(t, a), b_in))
        else:
            ode.loads = loads
        return ode

    def _solver(self, fun, t, y, t_bound, max_step, first_step=None):
        return self.solver_class(fun, t, y, t_bound, rtol=self.rtol, atol=self.atol, max_step=max_step,
                                 first_step=first_step)

    # the loop -------------------------------------------------------------------------------------
    def run(self, y0: np.ndarray) -> tuple[str, str]:
        try:
            return self._run(np.array(y0, dtype=float))
        except _SampleFailure as failure:
            t_last = float(self._last_row[0]) if self._n else 0.0
            return FAILED, f"{failure}; the output ends at the last good sample, t = {t_last:.6g} s"
        finally:
            self.ode.loads = self.loads

    def _run(self, y: np.ndarray) -> tuple[str, str]:
        t = 0.0
        self._restore_warm_start()  # the ODE's pitch iteration starts from the initial pitch
        self._record(t, y)
        self._accept(*self._step_end(y))
        a = 0.0
        for b in self.bounds:
            fun = self._fun_for(a, b)
            solver, limit, first = None, self.max_step, None
            retries, retry_until = 0, None
            while True:
                try:
                    if solver is None:
                        # (Constructing a solver evaluates the right-hand side too: initial step.)
                        solver = self._solver(fun, t, y, b, limit, first)
                    if solver.status != "running":
                        break
                    message = solver.step()
                except ConfigurationError as failure:  # raised in the right-hand side
                    failure_t = self.ode.failed_t
                    if retries == _RETRIES:
                        self._restore_warm_start()
                        self._record(t, y)
                        return FAILED, (
                            f"{failure} (at t = {failure_t:.6g} s, in a step from t = {t:.6g} s, also after "
                            f"{_RETRIES} retries with smaller steps). The run stopped at t = {t:.6g} s, the last "
                            f"accepted step: the bicycle cannot roll on from there")
                    # Retry from the last accepted state with steps well short of the failing stage.
                    self._restore_warm_start()
                    retries += 1
                    retry_until = failure_t
                    h = failure_t - t if failure_t > t else 1e-3 * (b - t)
                    limit = min(self.max_step, h / _RETRY_SHRINK)
                    first = min(limit, b - t)
                    solver = None
                    continue
                if solver.status == "failed":
                    self._restore_warm_start()
                    self._record(t, y)
                    return FAILED, (
                        f"the integrator ({self.solver_class.__name__}) failed at t = {solver.t:.6g} s: {message}; "
                        f"try a looser rtol/atol, a smaller max_step or another method")
                self.n_steps += 1
                t_old, y_old = t, y
                t, y = float(solver.t), np.array(solver.y, dtype=float)
                end = self.ode.last_constraint_check(t, y) or self._step_end(y)
                if end[1] != self._det_sign or end[2] < NEAR_SINGULAR_RCOND:
                    return self._singular(t_old, y_old, t, end[2], crossed=end[1] != self._det_sign)
                if abs(y[self.i_lean]) >= self.fall_lean:
                    return self._fell(t_old, t, solver.dense_output())
                if self._next_k * self.dt < t:
                    # Dense output only for steps with a sample inside (it costs DOP853 three more
                    # evaluations, LSODA a copy of its history); a sample at the step's end is the
                    # step's own result.
                    self._sample_until(t, solver.dense_output())
                elif self._next_k * self.dt == t:
                    self._sample_until(t, lambda s: y)
                self._accept(*end)
                if self.progress is not None:
                    self.progress(t, self.duration)
                if retry_until is not None and t > retry_until and solver.status == "running":
                    # Past the trouble: back to the normal step limit.
                    retries, retry_until = 0, None
                    solver, limit, first = None, self.max_step, None
            a = b
        self._record(t, y)
        return COMPLETED, f"reached the end of the run, t = {t:.6g} s"

    def _singular(self, t_old, y_old, t_new, rcond_new, crossed: bool) -> tuple[str, str]:
        """The step from t_old to t_new crossed (or came within :data:`NEAR_SINGULAR_RCOND` of) a
        configuration where the dependent-rate block of the constraints is singular: the motion is not
        determined by the independent speeds there, and a step across it is meaningless.  Stop at t_old."""
        self._record(t_old, y_old)
        row = dict(zip(COLUMNS, self._last_row.tolist()))
        how = ("turned singular" if crossed else "became nearly singular")
        why = ("the determinant of the dependent-rate block changed sign" if crossed else
               f"the reciprocal condition number of the dependent-rate block fell below {NEAR_SINGULAR_RCOND:g}")
        return FAILED, (
            f"the rolling constraints {how} between t = {t_old:.9g} s and t = {t_new:.9g} s ({why}; reciprocal "
            f"condition number {self._rcond:.2g} at the start of the step, {rcond_new:.2g} at its end), near "
            f"lean = {row['lean']:.6g} rad, steer = {row['steer']:.6g} rad, pitch = {row['pitch']:.6g} rad: the "
            f"front wheel's rolling direction no longer determines the motion (handlebar turned about 90 "
            f"degrees from it). The run stopped at t = {t_old:.9g} s, the last state before")

    def _fell(self, t_old, t_new, dense) -> tuple[str, str]:
        il, limit = self.i_lean, self.fall_lean
        g = lambda s: abs(float(dense(s)[il])) - limit  # noqa: E731
        t_fall = t_new if g(t_old) >= 0 else brentq(g, t_old, t_new, xtol=1e-13, rtol=4 * np.finfo(float).eps)
        self._sample_until(t_fall, dense)
        self._record(t_fall, np.asarray(dense(t_fall), dtype=float))
        return FELL, (f"lean passed {math.degrees(limit):.4g} degrees ({limit:.6g} rad): the bicycle fell at "
                      f"t = {t_fall:.6g} s")


def _fast_dense(dense):
    """LSODA's dense output evaluated by :func:`bicycle_mb.kernels.nordsieck` (Horner on its
    Nordsieck history, a few times cheaper than scipy's numpy power and dot; a test checks they
    agree to round-off); any other dense output as it is."""
    yh, h, t_n = (getattr(dense, name, None) for name in ("yh", "h", "t"))
    if type(dense).__name__ != "LsodaDenseOutput" or not isinstance(yh, np.ndarray) or yh.ndim != 2 or not h:
        return dense
    yh = np.ascontiguousarray(yh, dtype=float)

    def evaluate(t: float) -> np.ndarray:
        out = np.empty(yh.shape[0])
        kernels.nordsieck(yh, (t - t_n) / h, out)
        return out

    return evaluate


class _SampleFailure(Exception):
    pass
