"""The suite depends on nothing of the developer's machine: a program the tests start is found through
the running interpreter (``sys.executable -m ...``, or the scripts folder beside it), never by a bare
name looked up on ``PATH`` (where a tool installed by hand outside the project's environment could
answer).  ``.ci/run`` runs the suite with ``PATH`` reduced to the system's folders, so a bare name that
slipped through fails there as on a fresh machine; this test names it before that.
"""

from __future__ import annotations

import ast
from pathlib import Path

TESTS = Path(__file__).resolve().parent
#: The subprocess functions whose first argument is the command.
_STARTERS = {"run", "Popen", "call", "check_call", "check_output"}
#: System programs a fresh machine of this kind has in its system folders (used by no test today;
#: listed so that the rule says what it allows).
_SYSTEM_PROGRAMS = {"bash", "sh", "kill", "sleep"}


def _bare_program_names(path: Path) -> list[str]:
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if not (isinstance(node, ast.Call) and node.args):
            continue
        func = node.func
        # subprocess.run(...) and friends (a test's own helper named ``run`` is not one of them)
        if not (isinstance(func, ast.Attribute) and func.attr in _STARTERS and isinstance(func.value, ast.Name)
                and func.value.id == "subprocess"):
            continue
        command = node.args[0]
        first = command.elts[0] if isinstance(command, (ast.List, ast.Tuple)) and command.elts else command
        if isinstance(first, ast.Constant) and isinstance(first.value, str):
            program = first.value.split()[0] if first.value.split() else first.value
            if "/" not in program and program not in _SYSTEM_PROGRAMS:
                found.append(f"{path.name}:{node.lineno}: {program!r}")
    return found


def test_no_test_starts_a_program_by_a_bare_name():
    found = [hit for path in sorted(TESTS.glob("*.py")) for hit in _bare_program_names(path)]
    assert found == [], f"programs started by a bare name (found on PATH): {found}"


def test_the_check_sees_a_bare_name(tmp_path):
    """The rule can fail: the dask test as it once was (``dask scheduler`` from PATH) is caught."""
    bad = tmp_path / "test_bad.py"
    bad.write_text('import subprocess\nsubprocess.Popen(["dask", "scheduler", "--port", "0"])\n'
                   'subprocess.run([sys.executable, "-m", "dask"])\n')
    assert _bare_program_names(bad) == ["test_bad.py:2: 'dask'"]


def test_ci_runs_the_suite_with_the_system_path_only():
    run = (TESTS.parent / ".ci" / "run").read_text(encoding="utf-8")
    assert 'export PATH="$only_python:/usr/sbin:/usr/bin:/sbin:/bin"' in run
    assert run.rstrip().endswith('python3 -m venv .venv && .venv/bin/python -m pip install -e ".[test]" && '
                                 '.venv/bin/python -m pytest')


def test_a_run_outside_the_environment_says_so_instead_of_failing_to_collect():
    """``pytest`` run by an interpreter without the project's dependencies (the machine's own Python,
    say) stops with one message naming what is missing and the README's test command, exit status 4
    (pytest's usage error), instead of one import error per test module.  Here numba is hidden."""
    import subprocess
    import sys

    code = ("import sys; sys.modules['numba'] = None; import pytest; "
            "sys.exit(pytest.main(['-q', '-p', 'no:cacheprovider', 'tests/test_environment_independence.py']))")
    proc = subprocess.run([sys.executable, "-c", code], cwd=TESTS.parent, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 4, proc.stdout + proc.stderr
    assert "lacks numba;" in proc.stderr
    assert 'python3 -m venv .venv && .venv/bin/python -m pip install -e ".[test]" && .venv/bin/python -m pytest' \
        in proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout and "ERROR" not in proc.stdout
