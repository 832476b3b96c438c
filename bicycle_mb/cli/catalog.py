"""The ``models`` and ``scenarios`` subcommands: what ships with the package, by name."""

from __future__ import annotations

import argparse
import warnings

from ..errors import BicycleError, ParameterWarning, ScenarioError
from ..model.parameters import benchmark_parameters, load_model
from ..model.shipped import models_folder, scenarios_folder, shipped_models, shipped_scenarios, shipped_studies
from ..textfile import parse_toml, read_text
from .registry import print_json

__all__ = ["add_models_parser", "add_scenarios_parser"]


def add_models_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "models", help="list the embedded and shipped bicycle parameter sets",
        description="List the bicycle parameter sets that ship with bicycle_mb: the embedded Meijaard et al. "
                    "(2007) benchmark (the default MODEL of every command) and the files of the models folder. "
                    "Any command's MODEL argument takes a listed name or a file path.")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object {folder, models: [{name, path, description}]}")
    p.set_defaults(run=run_models)
    return p


def _model_entry(name, path) -> dict:
    """A listing row; the warnings a model gives when loaded (implausible values, measured inertias
    that break the triangle inequality) are counted here, not printed: they are shown when it is used."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ParameterWarning)
        try:
            params = load_model(path)
            description = params.description or params.name
        except BicycleError as exc:  # a shipped file that no longer loads is listed with its error
            description = f"does not load: {exc}"
    n = sum(issubclass(w.category, ParameterWarning) for w in caught)
    if n:
        description += f" ({n} warning{'s' if n > 1 else ''} when loaded)"
    return {"name": name, "path": str(path), "description": description}


def run_models(args) -> int:
    embedded = benchmark_parameters()
    entries = [{"name": f"{embedded.name} (embedded)", "path": None, "description": embedded.description}]
    entries += [_model_entry(name, path) for name, path in shipped_models().items()]
    folder = models_folder()
    if args.json:
        print_json({"folder": None if folder is None else str(folder), "models": entries})
        return 0
    print(f"bicycle parameter sets (folder: {folder if folder is not None else 'none in this install'}):")
    width = max(len(e["name"]) for e in entries)
    for e in entries:
        print(f"  {e['name']:<{width}}  {e['description']}")
    return 0


def add_scenarios_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "scenarios", help="list the shipped simulation scenarios",
        description="List the scenarios that ship with bicycle_mb. `bicycle-mb simulate NAME` runs one by name.")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object {folder, scenarios: [{name, path, description}]}")
    p.set_defaults(run=run_scenarios)
    return p


def _description(path) -> str:
    try:
        value = parse_toml(read_text(path, error=ScenarioError, what="scenario file"), path,
                           error=ScenarioError).get("description", "")
    except ScenarioError as exc:
        return f"does not read: {exc}"
    return value if isinstance(value, str) else ""


def run_scenarios(args) -> int:
    entries = [{"name": name, "path": str(path), "description": _description(path)}
               for name, path in shipped_scenarios().items()]
    studies = [{"name": name, "path": str(path), "description": _description(path)}
               for name, path in shipped_studies().items()]
    folder = scenarios_folder()
    if args.json:
        print_json({"folder": None if folder is None else str(folder), "scenarios": entries, "studies": studies})
        return 0
    print(f"scenarios (folder: {folder if folder is not None else 'none in this install'}; "
          f"`bicycle-mb simulate NAME`):")
    width = max((len(e["name"]) for e in entries + studies), default=0)
    for e in entries:
        print(f"  {e['name']:<{width}}  {e['description']}")
    if studies:
        print("studies (`bicycle-mb study NAME`):")
        for e in studies:
            print(f"  {e['name']:<{width}}  {e['description']}")
    return 0
