"""The picture commands: ``bicycle-mb plot``, ``animate`` and ``draw`` (exit status, files written, bad input)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from PIL import Image

from bicycle_mb.cli import main
from bicycle_mb.cli import animate as animate_cli
from bicycle_mb.figures.animation import VIEWS, ffmpeg_available, frame_count
from bicycle_mb.figures.trajectory import FIGURES
from bicycle_mb.motion.output import SUMMARY_FILE, TRAJECTORY_FILE

ROOT = Path(__file__).resolve().parent.parent

SCENARIO = """model = "{model}"
mode = "constant-energy"
duration = 0.8
speed = 4.6

[initial]
lean_rate = 0.5

[loads]
drag_area = 0.4

[output]
plots = false
"""


def run(capsys, *argv) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory) -> Path:
    """A short run with drag, written by ``bicycle-mb simulate`` without figures (as an older run
    folder holds them: no pitch, yaw or contact-force plots)."""
    folder = tmp_path_factory.mktemp("cli_run")
    scenario = folder / "short_drag.toml"
    scenario.write_text(SCENARIO.format(model=ROOT / "models" / "meijaard2007_benchmark.toml"))
    assert main(["simulate", str(scenario), "--out", str(folder / "out"), "--json"]) == 0
    return folder / "out"


def test_plot_redraws_every_figure(capsys, run_folder, tmp_path):
    assert sorted(p.name for p in run_folder.iterdir()) == sorted([TRAJECTORY_FILE, SUMMARY_FILE])
    code, out, err = run(capsys, "plot", run_folder, "--out", tmp_path)
    assert code == 0 and err == ""
    assert "short_drag: 81 samples" in out and "meijaard2007_benchmark" in out
    for name in FIGURES.values():
        with Image.open(tmp_path / name) as image:
            assert image.format == "PNG", name


def test_plot_refuses_a_model_that_is_not_the_runs(capsys, run_folder, tmp_path):
    pista = ROOT / "models" / "PistaBenchmark.txt"
    code, out, err = run(capsys, "plot", run_folder, "--out", tmp_path, "--model", pista)
    assert code == 2 and out == ""
    assert "trajectory.csv: re-evaluating the recorded states with model 'Pista' puts the front contact" in err
    assert "Traceback" not in err


@pytest.mark.parametrize(("make", "message"), [
    (lambda d: d / "missing", "not a run folder"),
    (lambda d: d, "trajectory.csv: not found"),
], ids=["no folder", "empty folder"])
def test_plot_refuses_a_folder_without_a_run(capsys, tmp_path, make, message):
    code, out, err = run(capsys, "plot", make(tmp_path))
    assert code == 2 and message in err and "Traceback" not in err


def test_plot_names_a_model_file_that_has_gone(capsys, run_folder, tmp_path):
    for name in (TRAJECTORY_FILE, SUMMARY_FILE):
        (tmp_path / name).write_text((run_folder / name).read_text())
    summary = json.loads((tmp_path / SUMMARY_FILE).read_text())
    summary["scenario"]["model"] = str(tmp_path / "moved.toml")
    (tmp_path / SUMMARY_FILE).write_text(json.dumps(summary))
    code, _, err = run(capsys, "plot", tmp_path)
    assert code == 2 and "summary.json: scenario.model" in err and "moved.toml" in err and "no longer there" in err


def test_animate_writes_the_frames(capsys, run_folder, tmp_path):
    out_file = tmp_path / "a.gif"
    code, out, err = run(capsys, "animate", run_folder, "--out", out_file, "--fps", "5", "--speedup", "2",
                         "--view", "rear", "--dpi", "25")
    assert code == 0
    n = frame_count(0.8, 5.0, 2.0)
    assert n == 3 and f"{n} frames at 5 fps" in out
    with Image.open(out_file) as gif:
        assert gif.n_frames == n


def test_animate_views_are_the_figures(capsys):
    assert animate_cli.VIEWS == VIEWS


@pytest.mark.parametrize(("args", "message"), [
    (["--out", "{tmp}/a.avi"], "gif or .mp4"),
    (["--out", "{tmp}/no/such/folder/a.gif"], "does not exist"),
    (["--fps", "0"], "must be positive"),
    (["--speedup", "nan"], "must be positive"),
    (["--view", "side"], "invalid choice"),
], ids=["format", "folder", "fps", "speedup", "view"])
def test_animate_refuses_bad_arguments(capsys, run_folder, tmp_path, args, message):
    code, _, err = run(capsys, "animate", run_folder, *[a.format(tmp=tmp_path) for a in args])
    assert code == 2 and message in err and "Traceback" not in err


@pytest.mark.skipif(ffmpeg_available(), reason="ffmpeg is installed here: MP4 is written")
def test_animate_mp4_without_ffmpeg_says_so(capsys, run_folder, tmp_path):
    code, _, err = run(capsys, "animate", run_folder, "--out", tmp_path / "a.mp4")
    assert code == 2 and "MP4 needs ffmpeg" in err


@pytest.mark.parametrize("model", [None, "models/meijaard2007_simplified.toml"], ids=["embedded", "simplified"])
def test_draw_writes_the_side_view(capsys, tmp_path, model):
    out_file = tmp_path / "bike.png"
    code, out, err = run(capsys, "draw", *([ROOT / model] if model else []), "--out", out_file)
    assert code == 0 and err == "" and str(out_file) in out
    with Image.open(out_file) as image:
        assert image.format == "PNG"


@pytest.mark.parametrize(("args", "message"), [
    (["{tmp}/none.toml"], "model file not found"),
    (["--out", "{tmp}/bike.jpg"], ".png, .pdf or .svg"),
], ids=["model", "format"])
def test_draw_refuses_bad_arguments(capsys, tmp_path, args, message):
    code, _, err = run(capsys, "draw", *[a.format(tmp=tmp_path) for a in args])
    assert code == 2 and message in err


def test_plot_of_a_trajectory_without_recorded_ground_forces_re_derives_and_checks_them(capsys, run_folder,
                                                                                         tmp_path):
    """An older trajectory (before the ground forces were columns): the forces are re-derived with the
    recorded loads, and a model that is not the run's is refused by the re-derivation's check."""
    import shutil

    from bicycle_mb.motion.replay import RECORDED_FORCES

    old = tmp_path / "old"
    shutil.copytree(run_folder, old)
    lines = (old / TRAJECTORY_FILE).read_text().splitlines()
    header = lines[0].split(",")
    keep = [k for k, name in enumerate(header) if name not in RECORDED_FORCES]
    (old / TRAJECTORY_FILE).write_text("\n".join(",".join(row.split(",")[k] for k in keep) for row in lines) + "\n")
    code, out, err = run(capsys, "plot", old, "--out", tmp_path / "figs")
    assert code == 0 and err == "" and (tmp_path / "figs" / FIGURES["contact_forces"]).is_file()
    code, out, err = run(capsys, "plot", old, "--out", tmp_path / "figs", "--model",
                         ROOT / "models" / "PistaBenchmark.txt")
    assert code == 2 and "re-evaluating the recorded states with model 'Pista' and the recorded loads gives" in err
