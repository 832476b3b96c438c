"""Check that the numbers the README quotes are what the programs print now, and print the README's
table of output columns.

Reads ``README.md`` and the shipped scenario files (their header comments), runs the programs the
README quotes (in this process, through :func:`bicycle_mb.cli.main` with ``--json``, so the values
compared are the printed ones at full precision) and writes nothing but a temporary folder for the
scenario runs, removed afterwards.  It checks:

* ``columns``: the table between ``<!-- columns:begin -->`` and ``<!-- columns:end -->`` is the one
  generated from :data:`bicycle_mb.motion.result.COLUMN_UNITS` and ``COLUMN_MEANINGS``;
* ``verify``: the ``verify`` output block (speed, each check's worst error, digits, threshold and
  result, the scaled small-deviation differences and their order);
* ``verify-models``: the worst coefficient errors and small-deviation digits quoted for the simplified
  benchmark and the eight measured bicycles (``verify --json`` on each; a model's worst coefficient
  error is the larger of its two linearization checks, its small-deviation digits those of the two
  small-deviation checks);
* ``eig``: the ``eig --speeds 4:6:3`` example block (every eigenvalue by branch, the weave speed and
  frequency, no capsize or double-root speed in the range, the self-stable range) and the capsize speed
  quoted after it (``eig --json`` over the default speeds);
* ``falls``: every "falls at T s" quoted for a shipped scenario in the README's list of scenarios and
  in the scenario files' header comments, against the run's ``t_end`` (status ``fell``).

A quoted number must agree with the program's value to half a unit in its own last printed digit
(the most that rounding the value for print can explain) plus 4 units in the last place of the double
(the conversion).  Timings are never checked.  A sentence the check expects but cannot find is reported
too, so rewording the README means updating the check.

    python3 scripts/readme_numbers.py [--only columns,verify,verify-models,eig,falls] [--columns]

``--columns`` prints the generated columns table (to paste between the markers) and checks nothing.
Exit status 1 if any quoted number disagrees (each is listed), 0 otherwise.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import re
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
CHECKS = ("columns", "verify", "verify-models", "eig", "falls")
#: The models the README's verify sentences quote, in the README's order (simplified, then the eight).
SIMPLIFIED = "meijaard2007_simplified"
MEASURED = ("CrescendoBenchmark", "FisherBenchmark", "PistaBenchmark", "SilverBenchmark", "BrowserBenchmark",
            "YellowBenchmark", "YellowrevBenchmark", "RigidBenchmark")
COLUMNS_BEGIN, COLUMNS_END = "<!-- columns:begin -->", "<!-- columns:end -->"
_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"


# ------------------------------------------------------------------------------------------------
# Printed numbers


def tolerance(printed: str) -> float:
    """Half a unit in the last printed digit of ``printed`` plus 4 ulps of its value."""
    mantissa, _, exponent = printed.strip().lower().partition("e")
    decimals = len(mantissa.partition(".")[2])
    scale = 10.0 ** (int(exponent) if exponent else 0)
    return 0.5 * 10.0 ** (-decimals) * scale + 4 * float(np.spacing(abs(float(printed))))


class Checker:
    """Collects the comparisons: ``compare(what, printed, value)`` and ``problem(text)``."""

    def __init__(self):
        self.problems: list[str] = []
        self.compared = 0

    def problem(self, text: str) -> None:
        self.problems.append(text)

    def compare(self, what: str, printed: str, value) -> None:
        self.compared += 1
        if value is None:
            self.problem(f"{what}: quoted {printed}, the program gives none")
            return
        err = abs(float(printed) - float(value))
        if not err <= tolerance(printed):
            self.problem(f"{what}: quoted {printed}, the program gives {float(value)!r} "
                         f"(differs by {err:.3g}, more than the {tolerance(printed):.3g} its printing explains)")

    def find(self, pattern: str, text: str, what: str):
        match = re.search(pattern, text, re.S)
        if match is None:
            self.problem(f"{what}: the README no longer has the sentence or block this check reads "
                         f"(pattern {pattern!r}); update scripts/readme_numbers.py with it")
        return match


def run_json(*argv) -> dict:
    """``bicycle-mb ARGV --json``, run in this process: the parsed JSON it prints."""
    from bicycle_mb.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([*argv, "--json"])
    if code not in (0, 1):
        raise RuntimeError(f"bicycle-mb {' '.join(argv)} exited {code}: {err.getvalue()}")
    return json.loads(out.getvalue())


def code_block_after(text: str, marker: str, check: Checker, what: str) -> str | None:
    match = check.find(re.escape(marker) + r".*?```\n(.*?)```", text, what)
    return match.group(1) if match else None


# ------------------------------------------------------------------------------------------------
# The checks


def columns_table() -> str:
    """The README's table of ``trajectory.csv`` columns, from the code."""
    from bicycle_mb.motion.result import column_descriptions

    lines = ["| column | unit | meaning |", "|---|---|---|"]
    lines += [f"| `{name}` | {d['unit'] or '-'} | {d['meaning']} |" for name, d in column_descriptions().items()]
    return "\n".join(lines)


def check_columns(text: str, check: Checker) -> None:
    match = check.find(re.escape(COLUMNS_BEGIN) + r"\n(.*?)\n" + re.escape(COLUMNS_END), text, "columns table")
    if match and match.group(1).strip() != columns_table():
        check.problem("columns table: the README's table differs from the code's COLUMN_UNITS / COLUMN_MEANINGS; "
                      "regenerate it with `python3 scripts/readme_numbers.py --columns`")
    check.compared += 1


def check_verify(text: str, check: Checker) -> None:
    block = code_block_after(text, "`python3 -m bicycle_mb verify` prints the following", check, "verify block")
    if block is None:
        return
    report = run_json("verify")
    checks = {c["name"]: c for c in report["checks"]}
    speed = check.find(r"runs at (" + _NUMBER + r") m/s", block, "verify speed")
    if speed:
        check.compare("verify: speed", speed.group(1), report["speed"])
    rows = re.findall(r"^(\w+)\s+(" + _NUMBER + r")\s+(" + _NUMBER + r")\s+(" + _NUMBER + r")\s+(pass|FAIL)\s*$",
                      block, re.M)
    if sorted(r[0] for r in rows) != sorted(checks):
        check.problem(f"verify block: checks {[r[0] for r in rows]}, the program has {list(checks)}")
    for name, worst, digits, threshold, result in rows:
        if name not in checks:
            continue
        c = checks[name]
        check.compare(f"verify: {name} worst error", worst, c["worst"])
        check.compare(f"verify: {name} digits", digits, c["digits"])
        check.compare(f"verify: {name} threshold", threshold, c["threshold"])
        if (result == "pass") != bool(c["passed"]):
            check.problem(f"verify: {name}: the README says {result}, the program gives passed = {c['passed']}")
    for name in ("small_deviation_modes", "small_deviation_linear"):
        line = check.find(rf"(?m)^{name}: scaled differences by perturbation \((.*?)\); order ({_NUMBER})(?:;.*)?$", block,
                          f"verify block: {name} line")
        if not line or name not in checks:
            continue
        details = checks[name]["details"]
        pairs = re.findall(rf"({_NUMBER}): ({_NUMBER})", line.group(1))
        if [float(p) for p, _ in pairs] != list(details["perturbations"]):
            check.problem(f"verify: {name}: perturbations {[p for p, _ in pairs]}, the program's "
                          f"{details['perturbations']}")
        for (p, d), value in zip(pairs, details["scaled_differences"]):
            check.compare(f"verify: {name} scaled difference at {p}", d, value)
        check.compare(f"verify: {name} order", line.group(2), details["order"])


def _model_numbers(name: str) -> tuple[float, list[float]]:
    """A model's worst coefficient error and its small-deviation digits (``verify --json``)."""
    report = run_json("verify", name)
    checks = {c["name"]: c for c in report["checks"]}
    worst = max(checks[k]["worst"] for k in ("linearization_constant_energy", "linearization_constant_speed"))
    return worst, [checks[k]["digits"] for k in ("small_deviation_modes", "small_deviation_linear")]


def check_verify_models(text: str, check: Checker) -> None:
    numbers = {name: _model_numbers(name) for name in (SIMPLIFIED, *MEASURED)}
    worst = [numbers[n][0] for n in MEASURED]
    digits = [d for n in MEASURED for d in numbers[n][1]]
    both = check.find(rf"worst coefficient errors of\s+({_NUMBER})\s+and\s+({_NUMBER})\s+to\s+({_NUMBER})\.", text,
                      "verify of the other models (section 'What verify checks')")
    if both:
        check.compare(f"verify {SIMPLIFIED}: worst coefficient error", both.group(1), numbers[SIMPLIFIED][0])
        check.compare("verify, measured bicycles: smallest worst coefficient error", both.group(2), min(worst))
        check.compare("verify, measured bicycles: largest worst coefficient error", both.group(3), max(worst))
    eight = check.find(rf"worst coefficient errors are\s+({_NUMBER})\s+to\s+({_NUMBER})\s+and\s+the\s+small-deviation\s+"
                       rf"runs\s+agree\s+to\s+({_NUMBER})-({_NUMBER})\s+digits", text, "verify of the measured bicycles "
                       "(section 'Bicycle parameter files')")
    if eight:
        check.compare("verify, measured bicycles: smallest worst coefficient error", eight.group(1), min(worst))
        check.compare("verify, measured bicycles: largest worst coefficient error", eight.group(2), max(worst))
        check.compare("verify, measured bicycles: fewest small-deviation digits", eight.group(3), min(digits))
        check.compare("verify, measured bicycles: most small-deviation digits", eight.group(4), max(digits))


def _parts(cell: str) -> tuple[str, str]:
    """The real and imaginary parts of a printed eigenvalue (`a+bi`, `a`), as printed."""
    cell = cell.rstrip("*")
    if cell.endswith("i"):
        split = max(cell.rfind("+", 1), cell.rfind("-", 1))
        while cell[split - 1] in "eE":  # the sign of an exponent
            split = max(cell.rfind("+", 1, split - 1), cell.rfind("-", 1, split - 1))
        return cell[:split], cell[split:-1]
    return cell, "0"


def check_eig(text: str, check: Checker) -> None:
    marker = "Example, `bicycle-mb eig models/meijaard2007_benchmark.toml --speeds 4:6:3`"
    block = code_block_after(text, marker, check, "eig block")
    if block is not None:
        result = run_json("eig", str(ROOT / "models" / "meijaard2007_benchmark.toml"), "--speeds", "4:6:3")
        rows = [line.split() for line in block.splitlines() if re.match(r"^\s*" + _NUMBER + r"\s", line)]
        if len(rows) != len(result["speeds"]):
            check.problem(f"eig block: {len(rows)} rows, the program prints {len(result['speeds'])}")
        for row, v, eigs, branches in zip(rows, result["speeds"], result["eigenvalues"], result["branches"]):
            check.compare("eig: speed", row[0], v)
            by_branch = {b: z for b, z in zip(branches, eigs)}
            for b, cell in enumerate(row[1:]):
                re_text, im_text = _parts(cell)
                z = by_branch.get(b)
                check.compare(f"eig at {row[0]} m/s, branch {b}: real part", re_text, None if z is None else z[0])
                check.compare(f"eig at {row[0]} m/s, branch {b}: imaginary part", im_text, None if z is None else z[1])
        weave = check.find(rf"weave speed v_w:\s+({_NUMBER}) m/s \(weave eigenvalues \+-({_NUMBER})i", block,
                           "eig block: weave speed")
        if weave:
            check.compare("eig: weave speed", weave.group(1), result["weave_speed"])
            check.compare("eig: weave frequency", weave.group(2), result["weave_frequency"])
        for key, label in (("capsize_speed", "capsize speed v_c"), ("double_root_speed", "double-root speed v_d")):
            if check.find(rf"{label}:\s+none in the searched range", block, f"eig block: {label}") and \
                    result[key] is not None:
                check.problem(f"eig block: {label}: the README says none, the program gives {result[key]!r}")
        stable = check.find(rf"self-stable \(all real parts < 0\): ({_NUMBER}) to ({_NUMBER}) m/s", block,
                            "eig block: self-stable range")
        if stable and len(result["stable_range"]) == 1:
            check.compare("eig: self-stable from", stable.group(1), result["stable_range"][0][0])
            check.compare("eig: self-stable to", stable.group(2), result["stable_range"][0][1])
        elif stable:
            check.problem(f"eig: self-stable ranges {result['stable_range']}, the README quotes one")
    capsize = check.find(rf"The capsize speed, ({_NUMBER}) m/s, lies just outside", text, "capsize speed")
    if capsize:
        check.compare("eig (default speeds): capsize speed", capsize.group(1), run_json("eig")["capsize_speed"])


#: Where the README quotes a shipped scenario's fall time (the scenario files' comments are found by
#: their own "falls at T s").
README_FALLS = {
    "low_speed_weave_fall": r"`low_speed_weave_fall`:[^\n]*?falls at (" + _NUMBER + r") s",
    "slow_capsize": r"`slow_capsize`:[^\n]*?falls at (" + _NUMBER + r") s",
    "lateral_push_3p0": r"At 3 m/s \(below the weave speed\)\s+it falls at (" + _NUMBER + r") s",
}


def _fall_time(name: str, folder: Path):
    summary = run_json("simulate", name, "--set", "output.plots=false", "--out", str(folder / name))
    return summary["t_end"] if summary["status"] == "fell" else None


def check_falls(text: str, check: Checker) -> None:
    from bicycle_mb.model.shipped import shipped_scenarios

    quotes = []
    for name, pattern in README_FALLS.items():
        match = check.find(pattern, text, f"README: fall time of {name}")
        if match:
            quotes.append((f"README: {name} falls at", name, match.group(1)))
    for name, path in shipped_scenarios().items():
        comments = " ".join(line.lstrip("# ") for line in path.read_text().splitlines() if line.startswith("#"))
        for printed in re.findall(r"falls at (" + _NUMBER + r") s", comments):
            quotes.append((f"{path.name} comment: falls at", name, printed))
    with tempfile.TemporaryDirectory(prefix="readme-numbers-") as tmp:
        times = {name: _fall_time(name, Path(tmp)) for name in dict.fromkeys(n for _, n, _ in quotes)}
    for what, name, printed in quotes:
        check.compare(what, printed, times[name])


RUNNERS = {"columns": check_columns, "verify": check_verify, "verify-models": check_verify_models,
           "eig": check_eig, "falls": check_falls}


def check_readme(only=CHECKS, text: str | None = None) -> Checker:
    """Run the checks named in ``only`` on ``text`` (default: README.md); the :class:`Checker` holds the
    problems found and the count of numbers compared."""
    text = README.read_text() if text is None else text
    check = Checker()
    for name in only:
        RUNNERS[name](text, check)
    return check


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--only", default=",".join(CHECKS), help=f"comma-separated checks ({', '.join(CHECKS)})")
    parser.add_argument("--columns", action="store_true", help="print the columns table and check nothing")
    args = parser.parse_args(argv)
    if args.columns:
        print(columns_table())
        return 0
    only = [c.strip() for c in args.only.split(",") if c.strip()]
    unknown = [c for c in only if c not in CHECKS]
    if unknown:
        parser.error(f"unknown checks {unknown}; choose from {', '.join(CHECKS)}")
    check = check_readme(only)
    for problem in check.problems:
        print(f"MISMATCH {problem}")
    print(f"{check.compared} quoted numbers compared, {len(check.problems)} problems")
    return 1 if check.problems else 0


if __name__ == "__main__":
    sys.exit(main())
