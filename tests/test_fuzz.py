"""A seeded fuzz of ``bicycle-mb simulate`` (scripts/soak.py's generators, a few hundred cases): bad scenario
files, random valid scenarios, disk faults and signals.  Every case must end cleanly: no traceback, no hang
(a wall-time bound per run), whole outputs; see scripts/soak.py for what each class checks."""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def soak():
    spec = importlib.util.spec_from_file_location("soak", ROOT / "scripts" / "soak.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


#: Cases per class: about 20 s on this machine in all (the signal cases are subprocesses of ~2 s each).
COUNTS = {"bad": 250, "valid": 40, "faults": 20, "signals": 3}


@pytest.mark.skipif(not os.path.exists("/proc/self/fd"), reason="the disk-fault cases find files through /proc")
@pytest.mark.parametrize("name", list(COUNTS))
def test_every_case_ends_cleanly(soak, name):
    report = soak.soak(seed=20240612, counts={name: COUNTS[name]})[name]
    assert report["cases"] == COUNTS[name]
    assert report["failures"] == [], "\n".join(report["failures"])
