"""What a newcomer met on the way (issue 29, item 7), each fixed: a shipped model's name works in the
Python API as on the command line, a shipped scenario's name in ``eig --control``, the shipped studies
are listed, and a range below zero needs no ``=``."""

from __future__ import annotations

import json

from bicycle_mb import Bicycle
from bicycle_mb.cli import main
from bicycle_mb.model.shipped import shipped_studies


def test_a_shipped_models_name_works_in_the_python_api():
    assert Bicycle.from_file("FisherBenchmark").name == Bicycle.from_file("models/FisherBenchmark.txt").name == "Fisher"


def test_a_shipped_scenarios_name_works_in_eig_control(capsys):
    assert main(["eig", "--control", "pd_control_2p0_push", "--speeds", "1:3:3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["model"] == "meijaard2007_benchmark" and out["control"]["lean"] != 0.0


def test_the_shipped_studies_are_listed(capsys):
    assert main(["scenarios", "--json"]) == 0
    listed = {s["name"] for s in json.loads(capsys.readouterr().out)["studies"]}
    assert listed == set(shipped_studies()) and listed
    assert main(["scenarios"]) == 0
    text = capsys.readouterr().out
    assert "studies (`bicycle-mb study NAME`):" in text and all(name in text for name in listed)


def test_a_range_below_zero_needs_no_equals_sign(capsys):
    assert main(["eig", "--speeds", "-1:1:3", "--json"]) == main(["eig", "--speeds=-1:1:3", "--json"]) == 0
    first, second = capsys.readouterr().out.splitlines()[:2]
    assert json.loads(first)["speeds"] == json.loads(second)["speeds"] == [-1.0, 0.0, 1.0]
    assert main(["steady-turns", "--lean", "-0.2:0.2:3", "--speed", "5", "--json"]) == 0
