"""Bad and odd model files through the command line: refused with exit 2 and one message naming
the file, never a traceback; implausible ones warn on stderr and run."""

from __future__ import annotations

import codecs
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from bicycle_mb.cli import main

MODELS = Path(__file__).resolve().parent.parent / "models"
BENCHMARK_TOML = MODELS / "meijaard2007_benchmark.toml"
EVALUATE = ["--lean", "0.1", "--steer", "0.05", "--lean-rate", "0", "--steer-rate", "0", "--rear-wheel-rate=-10"]
COMMANDS = {"analytic": [], "evaluate": EVALUATE}


def run(capsys, *argv) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def _toml_with(tmp_path: Path, old: str, new: str) -> Path:
    text = BENCHMARK_TOML.read_text()
    assert old in text
    path = tmp_path / "bike.toml"
    path.write_text(text.replace(old, new))
    return path


def _bytes(tmp_path: Path, data: bytes, name: str = "BadBenchmark.txt") -> Path:
    path = tmp_path / name
    path.write_bytes(data)
    return path


def _fifo(tmp_path: Path) -> Path:
    path = tmp_path / "bike.toml"
    os.mkfifo(path)
    return path


def _dev_zero(tmp_path: Path) -> Path:
    path = tmp_path / "bike.toml"
    path.symlink_to("/dev/zero")
    return path


#: Each case: a function making the file, and text the error message must contain.
BAD_FILES = {
    "latin-1 comment": (lambda t: _bytes(t, "# tilt 18\u00b0\nw = 1.02\n".encode("latin-1")), "not UTF-8 text"),
    "UTF-16 with BOM": (lambda t: _bytes(t, codecs.BOM_UTF16_LE + BENCHMARK_TOML.read_text().encode("utf-16-le"),
                                         "bike.toml"), "UTF-16"),
    "binary": (lambda t: _bytes(t, bytes(range(256)) * 4, "bike.toml"), "not UTF-8 text"),
    "FIFO": (_fifo, "is a FIFO (named pipe)"),
    "symlink to /dev/zero": (_dev_zero, "is a character device"),
    "TOML integer 10**400": (lambda t: _toml_with(t, "mB = 85.0", "mB = 1" + "0" * 400), "too large for a double"),
    "geometry 1e300": (lambda t: _toml_with(t, "xB = 0.3", "xB = 1e300"), "outside its valid range [-100, 100] m"),
    "w = 1e-300": (lambda t: _toml_with(t, "w = 1.02", "w = 1e-300"), "outside its valid range [1e-30, 100] m"),
    "rR = 5e-324": (lambda t: _toml_with(t, "rR = 0.3", "rR = 5e-324"), "subnormal"),
    "9_1 in a txt file": (lambda t: _bytes(t, (MODELS / "CrescendoBenchmark.txt").read_bytes().replace(
        b"mB = 9.1+/-0.02", b"mB = 9_1")), "parameter mB = '9_1' is not a number"),
}


@pytest.mark.parametrize("command", list(COMMANDS))
@pytest.mark.parametrize("case", list(BAD_FILES), ids=list(BAD_FILES))
def test_bad_model_files_are_refused(capsys, tmp_path, command, case):
    make, expected = BAD_FILES[case]
    if (case == "FIFO" and not hasattr(os, "mkfifo")) or (case == "symlink to /dev/zero"
                                                          and not Path("/dev/zero").exists()):
        pytest.skip("not on this system")
    path = make(tmp_path)
    code, out, err = run(capsys, command, path, *COMMANDS[command])
    assert code == 2 and out == ""
    assert err.startswith(f"bicycle-mb: error: {path}: ") and err.count("\n") == 1, err
    assert expected in err, err


def test_nul_in_the_model_path(capsys):
    code, out, err = run(capsys, "analytic", "models/bike\x00.toml")
    assert code == 2 and out == "" and "path contains a NUL character" in err


def test_implausible_model_warns_and_runs(capsys, tmp_path):
    path = _toml_with(tmp_path, "mB = 85.0", "mB = 1000.0")
    code, out, err = run(capsys, "analytic", path, "--json")
    assert code == 0
    assert err == (f"bicycle-mb: warning: {path}: parameter mB = 1000.0 kg is implausible for a bicycle "
                   f"(plausible range [0, 500] kg); computing with it anyway\n")
    assert json.loads(out)["M"][0][0] > 0


def test_triangle_warning_once_per_run(capsys):
    code, out, err = run(capsys, "evaluate", MODELS / "YellowBenchmark.txt", *EVALUATE)
    assert code == 0 and out
    assert err.count("bicycle-mb: warning: ") == 1 and "front frame H breaks the triangle inequality" in err


def test_warning_via_subprocess_has_no_source_line():
    proc = subprocess.run([sys.executable, "-m", "bicycle_mb", "analytic", str(MODELS / "BrowserBenchmark.txt")],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and "Traceback" not in proc.stderr
    assert proc.stderr.startswith("bicycle-mb: warning: ") and proc.stderr.count("\n") == 1, proc.stderr
