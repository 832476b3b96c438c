"""The ``simulate`` subcommand: run a scenario file and write its results.

``bicycle-mb simulate SCENARIO [--set KEY=VALUE ...] [--out DIR] [--overwrite] [--json]`` reads the
scenario, applies the ``--set`` overrides to it (:mod:`bicycle_mb.motion.overrides`) and validates the
result (and the model it names; implausible values are warned about on stderr), checks that the output
folder can be written, locks it against a second process, refuses a folder that holds anything but an
earlier run of this scenario unless ``--overwrite`` (:mod:`bicycle_mb.cli.output_folder`) and checks
that the initial conditions can be made consistent, all before integrating; then runs it with a progress bar on stderr (for runs that take more than a second)
and writes ``trajectory.csv``, the figures and, last, ``summary.json`` into DIR (default
``./out/<scenario stem>``), each file whole, after removing the files of an earlier run there.
``--json`` prints the summary as one JSON object on stdout and nothing else.

Exit status (:data:`bicycle_mb.cli.registry.EXIT_STATUS`): 0 when the run completed, the bicycle fell or
reached the singular configuration (physical endings), 1 when the integration failed (the partial
results are still written), 130 after SIGINT or SIGTERM (what was computed is written, status
``interrupted``), 2 for bad input and 74 for a file that cannot be written (reported by
:func:`bicycle_mb.cli.main`).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

from .progress import StreamProgress

__all__ = ["add_parser", "run", "ProgressBar"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "simulate", help="integrate the nonlinear bicycle for a scenario file; write trajectory, summary, plots",
        description="Integrate the constrained nonlinear equations of motion for a scenario (TOML; see "
                    "scenarios/ and bicycle_mb.motion.scenario).  Writes trajectory.csv (t in s, angles in rad, rates in "
                    "rad/s, speed in m/s, energies in J, residuals in m and m/s, forces in N, torque in N m), "
                    "summary.json (with each column's unit and meaning) and PNG figures into the output folder.  "
                    "Vary a scenario without editing it with --set KEY=VALUE.  Exit status 0 when the run completed, "
                    "the bicycle fell or reached the singular handlebar configuration, 1 when the integration "
                    "failed (partial results written), 130 after SIGINT/SIGTERM (partial results written, status "
                    "interrupted), 2 for a bad scenario or --set, a missing model, an output folder in use or "
                    "holding other files without --overwrite (all before any integration), 74 when a file cannot be written.")
    p.add_argument("scenario", metavar="SCENARIO",
                   help="scenario file (.toml), or the name of a shipped scenario (listed by `bicycle-mb scenarios`)")
    p.add_argument("--set", metavar="KEY=VALUE", action="append", default=[], dest="overrides", type=_key_value,
                   help="override a scenario key, by its dotted name, with a TOML value, validated as in the "
                        "file (repeatable): --set speed=5 (m/s) --set initial.lean_rate=0.3 (rad/s) "
                        "--set integrator.rtol=1e-8 --set control.gains.lean=60 (N m/rad) "
                        "--set integrator.method=RK45; the keys are the scenario file's (an unknown one is "
                        "refused, listing its table's keys); the summary records them")
    p.add_argument("--out", metavar="DIR",
                   help="output folder (default ./out/<scenario file stem>, created if missing); it must be "
                        "empty or hold an earlier run of the same scenario file, whose files are replaced")
    p.add_argument("--overwrite", action="store_true",
                   help="write into an output folder that holds other files: the files an earlier run there "
                        "lists are removed first, files no run wrote are kept (same-named ones replaced)")
    p.add_argument("--json", action="store_true",
                   help="print the summary as one JSON object on stdout: status (completed, fell, singular, failed, "
                        "interrupted), "
                        "message, t_end (s), final (state by coordinate name, rad, m, rad/s, m/s), "
                        "max_holonomic_residual (m), max_nonholonomic_residual (m/s), energy_drift_relative, "
                        "n_rhs, wall_time_s, columns (unit and meaning of each CSV column), scenario (the "
                        "settings, with the overrides) and more")
    p.set_defaults(run=run)
    return p


def _key_value(text: str) -> str:
    """A ``--set`` argument with its ``=`` (the rest is checked with the scenario, naming its file)."""
    if "=" not in text:
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}: write --set {text}=VALUE, with no "
                                         f"space around the = (e.g. --set speed=5)")
    return text


class ProgressBar(StreamProgress):
    """A text progress bar on a stream, shown only once a run has taken ``delay`` seconds.

    On a terminal it redraws one line; otherwise it writes a line at every 10 %.
    """

    def __init__(self, stream=None, *, delay: float = 1.0, width: int = 30):
        super().__init__(stream)
        self.delay = delay
        self.width = width
        self.start = time.perf_counter()
        self._last_draw = 0.0
        self._last_decile = -1

    def __call__(self, t: float, duration: float) -> None:
        now = time.perf_counter()
        if now - self.start < self.delay:
            return
        fraction = min(max(t / duration, 0.0), 1.0) if duration > 0 else 1.0
        if self.tty:
            if self.shown and now - self._last_draw < 0.1 and fraction < 1.0:
                return
            filled = int(round(self.width * fraction))
            bar = "#" * filled + "." * (self.width - filled)
            self.stream.write(f"\r[{bar}] {100 * fraction:5.1f}%  t = {t:.3f} / {duration:g} s  "
                              f"({now - self.start:.1f} s)")
        else:
            decile = int(10 * fraction)
            if decile == self._last_decile:
                return
            self._last_decile = decile
            self.stream.write(f"simulate: {100 * fraction:3.0f}%  t = {t:.3f} / {duration:g} s  "
                              f"({now - self.start:.1f} s)\n")
        self.stream.flush()
        self.shown = True
        self._last_draw = now


def run(args) -> int:
    """Run the scenario; returns the exit status of its ending (:data:`~bicycle_mb.cli.registry.EXIT_STATUS`).

    Raises
    ------
    ScenarioError
        Bad scenario, missing model, an output folder that is a file or in use, or initial conditions
        that cannot be made consistent: raised before any integration; :func:`bicycle_mb.cli.main`
        prints it and exits 2.
    OutputError
        A file that cannot be written (exit 74).
    """
    from pathlib import Path

    from ..errors import ConfigurationError, ScenarioError
    from ..model.shipped import find_scenario
    from ..motion.output import FolderLock, default_output_folder, prepare_output_folder, write_results
    from ..motion.result import columns_of
    from ..motion.stream import TrajectoryStream
    from ..motion.scenario import load_scenario
    from .interrupts import INTERRUPTS
    from .output_folder import check_output_folder
    from .registry import EXIT_INTERRUPTED, EXIT_STATUS, PROG

    scenario = load_scenario(find_scenario(args.scenario), overrides=getattr(args, "overrides", ()))
    for warning in scenario.warnings:
        print(f"{PROG}: warning: {warning}", file=sys.stderr)
    folder = Path(args.out) if args.out else default_output_folder(scenario.path)
    prepare_output_folder(folder, scenario_path=scenario.path)
    with FolderLock(folder, scenario_path=scenario.path):
        check_output_folder(folder, scenario.path, overwrite=getattr(args, "overwrite", False))
        from ..motion.simulate import run_scenario  # Pinocchio and numba: after the cheap checks

        figures = None
        if scenario.plots:
            from ..figures.trajectory import draw_run_figures as figures
        columns = columns_of(scenario.parameters.layout)
        with INTERRUPTS.deferred(), TrajectoryStream(folder, columns) as rows:  # rows streamed to a temporary file
            progress = ProgressBar(sys.stderr)
            try:
                result = run_scenario(scenario, progress=progress, should_stop=INTERRUPTS.requested, rows=rows)
            except ScenarioError:  # already names the file and the key (e.g. no steady turn to start on)
                raise
            except (ConfigurationError, ValueError) as exc:
                raise ScenarioError(f"{scenario.path}: [initial] {_initial(scenario)}, speed = {scenario.speed!r}: "
                                    f"the run cannot start: {exc}") from None
            finally:
                progress.close()
            summary = write_results(result, folder, scenario=scenario, figures=figures, trajectory=rows)
            if args.json:
                from ..motion.output import jsonable

                print(json.dumps(jsonable(summary), allow_nan=False))
            else:
                _print_summary(scenario, result, summary, folder)
    if INTERRUPTS.requested():  # also a signal that came after the run, while writing
        return EXIT_INTERRUPTED
    return EXIT_STATUS[str(result.status)]


def _initial(scenario) -> str:
    return ", ".join(f"{k} = {v!r}" for k, v in scenario.initial.items())


def _print_summary(scenario, result, summary, folder) -> None:
    print(f"scenario: {scenario.path}" + (f" ({scenario.description})" if scenario.description else ""))
    if scenario.overrides:
        print("overrides: " + ", ".join(f"{k} = {v!r}" for k, v in scenario.overrides.items()))
    print(f"model: {scenario.parameters.name}; mode: {scenario.mode}; method: {scenario.method}, "
          f"rtol {scenario.rtol:g}, atol {scenario.atol:g}")
    print(f"status: {result.status}: {result.message}")
    print(f"t_end = {result.t_end:.6g} s; final lean = {result.final['lean']:.6g} rad, "
          f"steer = {result.final['steer']:.6g} rad, speed = {result.columns['speed'][-1]:.6g} m/s")
    print(f"max residuals: holonomic {result.max_holonomic_residual:.3g} m, "
          f"nonholonomic {result.max_nonholonomic_residual:.3g} m/s")
    print(f"energy: drift {result.energy_drift_relative:.3g} relative; applied work {result.applied_work:.6g} J "
          f"(balance {result.energy_balance_relative:.3g} relative)")
    print(f"{result.n_rhs} right-hand-side evaluations, {result.n_steps} steps, {result.n_samples} samples, "
          f"{result.wall_time_s:.3f} s")
    print(f"written to {folder}: {', '.join([*summary['files'], 'summary.json'])}")
