"""Every compiled entry point is run by ``verify`` (issue 24, item 4): what users read is what
``verify`` checked.

``bicycle_mb.model.kernels.ENTRY_POINTS`` lists the compiled kernels called from Python.  The first test
keeps the registry complete: a numba kernel referenced as ``kernels.<name>`` anywhere in the package
outside the kernels themselves must be listed.  The second runs ``verify`` on the benchmark bicycle with
every entry point recording its calls (through the entry-point binding of
:mod:`bicycle_mb.model.kernels.entry` and the module's own names), and fails naming any that no check
called: a new compiled path must come with the check that sees it.
"""

from __future__ import annotations

import re
from pathlib import Path

import bicycle_mb.model.kernels as kernels
import bicycle_mb.model.kernels.entry as entry
from bicycle_mb.model.dynamics import Bicycle
from bicycle_mb.model.parameters import benchmark_parameters
from bicycle_mb.verification.verify import verify

PACKAGE = Path(kernels.__file__).resolve().parent.parent.parent


def _is_kernel(obj) -> bool:
    return hasattr(obj, "py_func")  # a numba dispatcher


def test_the_registry_lists_every_kernel_called_from_outside_the_kernels():
    referenced = set()
    for path in PACKAGE.rglob("*.py"):
        if "kernels" in path.relative_to(PACKAGE).parts[:-1] or "__pycache__" in path.parts:
            continue
        code = "\n".join(line for line in path.read_text().splitlines() if not line.lstrip().startswith("#"))
        referenced |= set(re.findall(r"\bkernels\.([a-z_]+)\s*\(", code))
    called = {name for name in referenced if _is_kernel(getattr(kernels, name, None))}
    assert called, "the scan found no kernel calls: it is broken"
    assert called <= set(kernels.ENTRY_POINTS), sorted(called - set(kernels.ENTRY_POINTS))
    assert all(_is_kernel(getattr(kernels, name)) for name in kernels.ENTRY_POINTS)


def test_verify_runs_every_compiled_entry_point(monkeypatch):
    called = set()
    real = entry.entry_point

    def recording_entry_point(dispatcher, *args):
        target = getattr(dispatcher, "recorded_dispatcher", dispatcher)  # (not __wrapped__: numba's own is py_func)
        called.add(target.__name__)
        return real(target, *args)

    def recording(name, dispatcher):
        def call(*args):
            called.add(name)
            return dispatcher(*args)

        call.recorded_dispatcher, call.__name__ = dispatcher, name
        return call

    monkeypatch.setattr(entry, "entry_point", recording_entry_point)
    for name in kernels.ENTRY_POINTS:
        monkeypatch.setattr(kernels, name, recording(name, getattr(kernels, name)))
    report = verify(Bicycle(benchmark_parameters()))
    assert report.passed
    expected = set(kernels.ENTRY_POINTS) - set(kernels.FALLBACK_ENTRY_POINTS)
    missing = sorted(expected - called)
    assert not missing, f"no verify check runs the compiled entry point(s) {missing}"
    # A fallback is one: listed with the entry points, with where it is tested, and not on verify's path.
    assert set(kernels.FALLBACK_ENTRY_POINTS) <= set(kernels.ENTRY_POINTS)
    for name, why in kernels.FALLBACK_ENTRY_POINTS.items():
        assert "tests/" in why and name not in called, (name, why)
