"""Reading input text files: UTF-8 only (BOM allowed), regular files only, bounded size.

Each refusal is checked through :func:`bicycle_mb.textfile.read_text` with both error classes and
through :func:`bicycle_mb.load_model` for both file formats.
"""

from __future__ import annotations

import codecs
import os
import threading
from pathlib import Path

import numpy as np
import pytest

from bicycle_mb import ParameterError, ScenarioError, load_model
from bicycle_mb.textfile import MAX_BYTES, read_text

MODELS = Path(__file__).resolve().parent.parent / "models"
BENCHMARK_TOML = MODELS / "meijaard2007_benchmark.toml"
CRESCENDO_TXT = MODELS / "CrescendoBenchmark.txt"


def test_plain_utf8_is_read_unchanged(tmp_path):
    text = "# 90\u00b0 is a right angle\nw = 1.02\r\nc = 0.08\n"
    path = tmp_path / "f.txt"
    path.write_bytes(text.encode("utf-8"))
    assert read_text(path) == text


@pytest.mark.parametrize("model", [BENCHMARK_TOML, CRESCENDO_TXT], ids=["toml", "txt"])
def test_utf8_byte_order_mark_is_allowed(tmp_path, model):
    path = tmp_path / model.name
    path.write_bytes(codecs.BOM_UTF8 + model.read_bytes())
    assert read_text(path) == model.read_text()
    assert load_model(path) == load_model(model)


# Each case: the file's bytes, and text the message must contain.
_DEGREE_LATIN1 = "# lean in \u00b0\nw = 1.02\n".encode("latin-1")
BAD_BYTES = {
    "latin-1 degree sign": (_DEGREE_LATIN1, "byte 0xb0 at line 1, column 11 is not valid UTF-8"),
    "UTF-16-LE with BOM": (codecs.BOM_UTF16_LE + "w = 1.02\n".encode("utf-16-le"), "UTF-16 (little-endian)"),
    "UTF-16-BE with BOM": (codecs.BOM_UTF16_BE + "w = 1.02\n".encode("utf-16-be"), "UTF-16 (big-endian)"),
    "UTF-32-LE with BOM": (codecs.BOM_UTF32_LE + "w = 1.02\n".encode("utf-32-le"), "UTF-32 (little-endian)"),
    "UTF-16 without BOM": ("w = 1.02\n".encode("utf-16-le"), "NUL character at line 1, column 2"),
    "NUL in text": (b"w = 1.02\nc = 0\x00.08\n", "NUL character at line 2, column 6"),
    "truncated UTF-8": ("w = 1.02 # \u00e9".encode("utf-8")[:-1], "is not valid UTF-8"),
    # Seeded random bytes: 0xff never occurs in UTF-8, so at least one is undecodable.
    "binary garbage": (np.random.default_rng(12).integers(0, 256, 4096, dtype=np.uint8).tobytes() + b"\xff",
                       "not UTF-8"),
}


@pytest.mark.parametrize("case", list(BAD_BYTES), ids=list(BAD_BYTES))
@pytest.mark.parametrize("suffix", [".toml", ".txt"])
def test_undecodable_files_are_refused(tmp_path, case, suffix):
    data, expected = BAD_BYTES[case]
    path = tmp_path / f"Bad{suffix}"
    path.write_bytes(data)
    with pytest.raises(ParameterError) as info:
        load_model(path)
    assert str(info.value).startswith(f"{path}: ") and expected in str(info.value), str(info.value)
    assert info.value.source == str(path)


def test_scenario_error_gets_the_path_in_front(tmp_path):
    path = tmp_path / "run.toml"
    path.write_bytes(_DEGREE_LATIN1)
    with pytest.raises(ScenarioError) as info:
        read_text(path, error=ScenarioError, what="scenario file")
    assert str(info.value).startswith(f"{path}: the scenario file is not UTF-8 text: byte 0xb0")


def test_nul_in_the_path(tmp_path):
    path = str(tmp_path / "bi\x00ke.toml")
    with pytest.raises(ParameterError, match="the model file path contains a NUL character") as info:
        load_model(path)
    assert repr(path) in str(info.value)


def test_missing_file(tmp_path):
    with pytest.raises(ScenarioError, match=r"none\.toml: scenario file not found"):
        read_text(tmp_path / "none.toml", error=ScenarioError, what="scenario file")


def test_folder_is_refused(tmp_path):
    folder = tmp_path / "bike.toml"
    folder.mkdir()
    with pytest.raises(ParameterError, match="the model file is a folder, not a regular file"):
        load_model(folder)


@pytest.mark.skipif(not Path("/dev/zero").exists(), reason="needs /dev/zero")
def test_symlink_to_dev_zero_is_refused(tmp_path):
    link = tmp_path / "ZeroBenchmark.txt"
    link.symlink_to("/dev/zero")
    with pytest.raises(ParameterError, match="is a character device, not a regular file") as info:
        load_model(link)
    assert str(link) in str(info.value)


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_fifo_is_refused_without_waiting(tmp_path):
    fifo = tmp_path / "bike.toml"
    os.mkfifo(fifo)
    outcome = []

    def load():
        try:
            load_model(fifo)
        except ParameterError as exc:
            outcome.append(str(exc))

    worker = threading.Thread(target=load, daemon=True)
    worker.start()
    worker.join(timeout=10)  # refusing takes microseconds; a blocking open would wait for a writer forever
    if worker.is_alive():  # release it before failing
        os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
    assert not worker.is_alive(), "reading a FIFO blocked"
    assert outcome and "is a FIFO (named pipe), not a regular file" in outcome[0]


def test_oversized_file_is_refused(tmp_path):
    path = tmp_path / "HugeBenchmark.txt"
    with open(path, "wb") as f:  # sparse: no disk space used
        f.truncate(MAX_BYTES + 1)
    with pytest.raises(ParameterError, match=f"is {MAX_BYTES + 1} bytes long, more than the {MAX_BYTES} bytes"):
        load_model(path)


def test_size_limit_is_inclusive(tmp_path):
    path = tmp_path / "f.txt"
    path.write_bytes(b"x" * 100)
    assert read_text(path, max_bytes=100) == "x" * 100
    with pytest.raises(ParameterError, match="is 100 bytes long, more than the 99 bytes"):
        read_text(path, max_bytes=99)
