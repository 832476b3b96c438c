"""Mutation testing of the model code: does ``verify`` (and does the test suite) notice a broken model?

Reads the package's model sources (``bicycle_mb/model/contact.py``, ``kernels/*.py``, ``dynamics.py``,
``reduced_ode.py``, ``tree.py``); writes nothing in the repository.  Each mutant is one operator
changed in one place (seeded draw), applied to a *copy* of the package in a temporary folder, with
its own numba cache inside the copy; then, on that copy:

1. ``python -m bicycle_mb verify --json`` (the embedded benchmark bicycle): *caught* when it exits 1
   with a complete JSON document naming the failed checks; *survived* when it exits 0; *crashed*
   otherwise (a traceback, another exit status, no JSON document, or the time limit);
2. the test suite (``pytest -x -q``, stopping at the first failure; without ``tests/test_mutants.py``,
   which mutates copies of the real package): *caught* or *survived*.

It prints one line per mutant and the scores: the share of suite-caught mutants that ``verify``
names a failed check for (target >= 80%), the number of ``verify`` crashes (target 0) and the
mutants the suite misses (to inspect: equivalent, or a gap in the tests).

    python scripts/mutation.py [--n 40] [--seed 2007] [--jobs 2] [--no-suite] [--json FILE]
    python scripts/mutation.py --list            # the candidate sites, no runs
    python scripts/mutation.py --only model/reduced_ode.py --n 6    # a change's own files

Why our own runner: mutmut (3.x) rewrites every function into a trampoline that dispatches on an
environment variable, which numba's ``@njit`` kernels cannot compile, and drives only pytest;
cosmic-ray mutates the working tree in place and reports one verdict of one test command per
mutant, where we need two (``verify`` and the suite) per mutant, each on a copy, with one kernel
compilation (~15 s) shared by both.

Operators (one per mutant): ``+`` <-> ``-``, ``*`` <-> ``/``, a unary minus dropped, a comparison
flipped (``<`` <-> ``<=`` and ``>`` <-> ``>=`` swapped for their negation ``>=``/``>``, ``==`` <-> ``!=``),
a numeric constant changed (0 -> 1, 1 -> 2, x -> 2x, for floats x -> x (1 + 1e-6)).  Sites inside
docstrings, messages (f-strings, ``raise`` and ``assert`` statements), ``__all__`` and annotations
are skipped: a change there does not change the model.
"""

from __future__ import annotations

import argparse
import ast
import json
import os
import random
import shutil
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "bicycle_mb"
#: The model code that is mutated, relative to the package.
TARGETS = ("model/contact.py", "model/dynamics.py", "model/reduced_ode.py", "model/tree.py",
           *sorted(str(p.relative_to(PACKAGE)) for p in (PACKAGE / "model" / "kernels").glob("*.py")
                   if p.name not in ("jit.py", "compile_helper.py")))  # compiling and caching, not the model
VERIFY_TIMEOUT = 300.0
SUITE_TIMEOUT = 900.0

_SWAP = {ast.Add: ast.Sub, ast.Sub: ast.Add, ast.Mult: ast.Div, ast.Div: ast.Mult}
_CMP = {ast.Lt: ast.GtE, ast.LtE: ast.Gt, ast.Gt: ast.LtE, ast.GtE: ast.Lt, ast.Eq: ast.NotEq, ast.NotEq: ast.Eq}


@dataclass(frozen=True)
class Site:
    """One mutation: file (relative to the package), the source span, the original and new text."""

    file: str
    line: int
    col: int
    end_line: int
    end_col: int
    operator: str
    original: str
    replacement: str

    def label(self) -> str:
        return f"{self.file}:{self.line} {self.operator}: {self.original} -> {self.replacement}"


def _skipped_spans(tree: ast.AST) -> list[tuple[int, int]]:
    """Line ranges whose mutations would not change the model (messages, docstrings, __all__)."""
    spans = []
    for node in ast.walk(tree):
        if isinstance(node, (ast.Raise, ast.Assert, ast.JoinedStr)):
            spans.append((node.lineno, node.end_lineno))
        elif isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets):
            spans.append((node.lineno, node.end_lineno))
        elif isinstance(node, (ast.FunctionDef, ast.ClassDef, ast.Module)) and ast.get_docstring(node) is not None:
            doc = node.body[0]
            spans.append((doc.lineno, doc.end_lineno))
        elif isinstance(node, (ast.arg, ast.AnnAssign)) and getattr(node, "annotation", None) is not None:
            spans.append((node.annotation.lineno, node.annotation.end_lineno))
        elif isinstance(node, ast.FunctionDef) and node.returns is not None:
            spans.append((node.returns.lineno, node.returns.end_lineno))
    return spans


def _mutations(node: ast.AST):
    """(operator name, mutated copy of ``node``) pairs for one node."""
    import copy

    if isinstance(node, ast.BinOp) and type(node.op) in _SWAP:
        new = copy.deepcopy(node)
        new.op = _SWAP[type(node.op)]()
        yield f"{type(node.op).__name__}->{type(new.op).__name__}", new
    elif isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub) and not isinstance(node.operand, ast.Constant):
        yield "drop unary minus", node.operand
    elif isinstance(node, ast.Compare) and len(node.ops) == 1 and type(node.ops[0]) in _CMP:
        new = copy.deepcopy(node)
        new.ops = [_CMP[type(node.ops[0])]()]
        yield f"{type(node.ops[0]).__name__}->{type(new.ops[0]).__name__}", new
    elif isinstance(node, ast.Constant) and type(node.value) in (int, float) and not isinstance(node.value, bool):
        v = node.value
        if isinstance(v, int):
            new_value = 1 if v == 0 else v + 1
        else:
            new_value = 1.0 if v == 0 else (2.0 * v if abs(v) >= 1e-3 else v * (1 + 1e-6))
        yield "constant", ast.Constant(new_value)


def candidates(files=TARGETS, package: Path = PACKAGE) -> list[Site]:
    """Every mutation site in ``files``, in a fixed order."""
    sites = []
    for rel in files:
        text = (package / rel).read_text()
        tree = ast.parse(text)
        skipped = _skipped_spans(tree)
        for node in ast.walk(tree):
            if not hasattr(node, "lineno"):
                continue
            if any(a <= node.lineno <= b for a, b in skipped):
                continue
            for operator, new in _mutations(node):
                original = ast.get_source_segment(text, node)
                if original is None:
                    continue
                replacement = f"({ast.unparse(new)})"
                sites.append(Site(rel, node.lineno, node.col_offset, node.end_lineno, node.end_col_offset, operator,
                                  " ".join(original.split()), replacement))
    return sites


def apply(text: str, site: Site) -> str:
    """``text`` with ``site``'s span replaced (the result must still parse)."""
    lines = text.splitlines(keepends=True)
    start = sum(len(l) for l in lines[:site.line - 1]) + _byte_to_char(lines[site.line - 1], site.col)
    end = sum(len(l) for l in lines[:site.end_line - 1]) + _byte_to_char(lines[site.end_line - 1], site.end_col)
    new = text[:start] + site.replacement + text[end:]
    ast.parse(new)
    return new


def _byte_to_char(line: str, offset: int) -> int:
    return len(line.encode()[:offset].decode())


#: What the test suite needs beside the package, copied with it for a suite run: the tests find
#: models, scenarios and scripts beside themselves and run ``python -m bicycle_mb`` from the root.
REPOSITORY_PARTS = ("tests", "models", "scenarios", "scripts", "pyproject.toml", "README.md")


def copy_package(dest: Path, package: Path = PACKAGE, with_repository: bool = False) -> Path:
    """Copy the package (with its numba cache, which stays valid where the kernels are unchanged and
    is dropped by the kernels' digest where they are not) into ``dest``, with ``with_repository``
    also :data:`REPOSITORY_PARTS`; returns the copy's root."""
    dest.mkdir(parents=True, exist_ok=True)
    ignore = shutil.ignore_patterns("*.pyc", ".pytest_cache")
    shutil.copytree(package, dest / package.name, ignore=ignore, copy_function=shutil.copy2)
    if with_repository:
        for part in REPOSITORY_PARTS:
            source = package.parent / part
            if source.is_dir():
                shutil.copytree(source, dest / part, ignore=ignore)
            elif source.is_file():
                shutil.copy2(source, dest / part)
    return dest


def mutant_env(root: Path, extra: dict | None = None) -> dict:
    """The environment of a run on the copy at ``root``: its package first on the path."""
    env = dict(os.environ)
    env.pop("NUMBA_CACHE_DIR", None)  # the copy's own in-tree cache
    env["PYTHONPATH"] = str(root)
    env["MPLBACKEND"] = "Agg"
    env.update(extra or {})
    return env


def run_verify(root: Path, extra_env: dict | None = None, timeout: float = VERIFY_TIMEOUT,
               args: tuple = ()) -> dict:
    """``verify --json`` on the copy at ``root``: status ``caught`` (exit 1, complete JSON naming the
    failed checks), ``passed`` (exit 0) or ``crashed`` (anything else), the failed checks, and the
    last lines of stderr."""
    try:
        proc = subprocess.run([sys.executable, "-m", "bicycle_mb", "verify", *args, "--json"], cwd=root,
                              env=mutant_env(root, extra_env), capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"status": "crashed", "why": f"timeout after {timeout:g} s", "failed": [], "returncode": None}
    tail = "\n".join(proc.stderr.strip().splitlines()[-3:])
    try:
        doc = json.loads(proc.stdout)
        complete = isinstance(doc, dict) and "checks" in doc and "passed" in doc
    except json.JSONDecodeError:
        doc, complete = None, False
    if "Traceback" in proc.stderr or not complete:
        return {"status": "crashed", "why": tail or "no JSON document", "failed": [], "returncode": proc.returncode}
    failed = [c["name"] for c in doc["checks"] if c["passed"] is False]
    if proc.returncode == 0 and doc["passed"] and not failed:
        return {"status": "passed", "failed": [], "returncode": 0, "document": doc}
    if proc.returncode == 1 and failed and not doc["passed"]:
        return {"status": "caught", "failed": failed, "returncode": 1, "document": doc}
    return {"status": "crashed", "why": f"exit {proc.returncode} with failed {failed}", "failed": failed,
            "returncode": proc.returncode}


#: Test files run first: the fast ones that exercise the model directly, so that a caught mutant
#: stops early (``-x``); the rest follow in name order.
FIRST_TESTS = ("test_contact.py", "test_kernels.py", "test_dynamics.py", "test_independent_reference.py",
               "test_verify.py", "test_simulate.py")


def suite_files(root: Path = ROOT) -> list[str]:
    """The test files of the repository (or copy) at ``root`` in the order they run:
    :data:`FIRST_TESTS`, then the others, without ``test_mutants.py`` (it mutates copies of the
    package it is given, and costs minutes)."""
    tests = root / "tests"
    rest = sorted(p.name for p in tests.glob("test_*.py") if p.name not in FIRST_TESTS and p.name != "test_mutants.py")
    return [str(tests / name) for name in (*FIRST_TESTS, *rest)]


def run_suite(root: Path, timeout: float = SUITE_TIMEOUT) -> dict:
    """The copy's test suite at ``root`` (from :func:`copy_package` ``with_repository``), run from
    the copy's root so that every import and every ``python -m bicycle_mb`` of the tests finds the
    mutant (``python -m`` puts the working folder first on the path); stops at the first failure."""
    try:
        proc = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *suite_files(root)],
                              cwd=root, env=mutant_env(root), capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"caught": True, "why": f"timeout after {timeout:g} s"}
    lines = proc.stdout.strip().splitlines()
    first = next((l for l in lines if l.startswith("FAILED") or l.startswith("ERROR")), lines[-1] if lines else "")
    return {"caught": proc.returncode != 0, "why": first}


@dataclass
class Outcome:
    site: Site
    verify: dict = field(default_factory=dict)
    suite: dict = field(default_factory=dict)


def run_mutant(site: Site, workdir: Path, suite: bool) -> Outcome:
    root = copy_package(workdir, with_repository=suite)
    target = root / PACKAGE.name / site.file
    target.write_text(apply(target.read_text(), site))
    outcome = Outcome(site, run_verify(root))
    outcome.verify.pop("document", None)
    if suite:
        outcome.suite = run_suite(root)
    shutil.rmtree(root, ignore_errors=True)
    return outcome


def sample(n: int, seed: int, files=TARGETS) -> list[Site]:
    """``n`` sites drawn without replacement with ``random.Random(seed)``."""
    sites = candidates(files)
    return random.Random(seed).sample(sites, min(n, len(sites)))


def scores(outcomes: list[Outcome], suite: bool) -> dict:
    caught_v = [o for o in outcomes if o.verify["status"] == "caught"]
    crashed = [o for o in outcomes if o.verify["status"] == "crashed"]
    out = {"mutants": len(outcomes), "verify_caught": len(caught_v), "verify_crashed": len(crashed),
           "verify_passed": len(outcomes) - len(caught_v) - len(crashed)}
    if suite:
        suite_caught = [o for o in outcomes if o.suite.get("caught")]
        both = [o for o in suite_caught if o.verify["status"] == "caught"]
        out.update(suite_caught=len(suite_caught), verify_caught_of_suite_caught=len(both),
                   verify_rate_among_suite_caught=(len(both) / len(suite_caught)) if suite_caught else None,
                   suite_survivors=[o.site.label() for o in outcomes if not o.suite.get("caught")])
    out["verify_survivors"] = [o.site.label() for o in outcomes if o.verify["status"] == "passed"]
    out["verify_crashes"] = [f"{o.site.label()}: {o.verify.get('why', '')}" for o in crashed]
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=40, help="number of mutants (default 40)")
    ap.add_argument("--seed", type=int, default=2007, help="seed of the draw (default 2007)")
    ap.add_argument("--jobs", type=int, default=2, help="mutants run at once (default 2)")
    ap.add_argument("--no-suite", action="store_true", help="run only verify on each mutant")
    ap.add_argument("--list", action="store_true", help="print the candidate sites and stop")
    ap.add_argument("--json", metavar="FILE", help="also write every outcome and the scores to FILE")
    ap.add_argument("--only", action="append", metavar="FILE", default=[],
                    help="draw only from these model files (paths as --list prints them, e.g. model/reduced_ode.py; "
                         "repeatable): a change's own files")
    args = ap.parse_args(argv)
    files = TARGETS
    if args.only:
        files = [f for f in TARGETS if any(str(f).endswith(only) for only in args.only)]
        if not files:
            ap.error(f"--only {', '.join(args.only)}: none of the mutated files (--list shows them)")
    if args.list:
        for s in candidates():
            print(s.label())
        return 0
    sites = sample(args.n, args.seed, files)
    suite = not args.no_suite
    with tempfile.TemporaryDirectory(prefix="bicycle-mb-mutants-") as tmp:
        def one(k_site):
            k, site = k_site
            o = run_mutant(site, Path(tmp) / f"m{k:03d}", suite)
            sv = "" if not suite else f"  suite {'caught' if o.suite['caught'] else 'SURVIVED'}"
            print(f"[{k + 1:3d}/{len(sites)}] {site.label()}\n      verify {o.verify['status']}"
                  f"{' (' + ', '.join(o.verify['failed']) + ')' if o.verify['failed'] else ''}"
                  f"{': ' + o.verify.get('why', '') if o.verify['status'] == 'crashed' else ''}{sv}", flush=True)
            return o
        with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
            outcomes = list(pool.map(one, enumerate(sites)))
    result = scores(outcomes, suite)
    print(json.dumps(result, indent=2))
    if args.json:
        Path(args.json).write_text(json.dumps({"seed": args.seed, "scores": result,
                                               "outcomes": [{"site": asdict(o.site), "verify": o.verify, "suite": o.suite}
                                                            for o in outcomes]}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
