"""The shipped parameter sets and scenarios: where they are, whatever the install, and their names.

In a source checkout (and an editable install) they are the repository's ``models/`` and
``scenarios/`` folders; a regular install carries the same files as package data under
``bicycle_mb/_data/models`` and ``bicycle_mb/_data/scenarios`` (``pyproject.toml`` maps them), so the
scenarios' relative model paths (``../models/...``) hold in both.  A shipped file is named by its
file name without the extension (``meijaard2007_benchmark``, ``transient_4p6_constant_energy``).
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["models_folder", "scenarios_folder", "shipped_models", "shipped_scenarios", "find_model", "model_in_file", "find_scenario", "shipped_studies", "find_study",
           "MODEL_SUFFIXES"]

_PACKAGE = Path(__file__).resolve().parent.parent
#: File endings of parameter files (this project's TOML, BicycleParameters' text files).
MODEL_SUFFIXES = (".toml", ".txt")


def _folder(name: str) -> Path | None:
    for candidate in (_PACKAGE / "_data" / name, _PACKAGE.parent / name):
        if candidate.is_dir():
            return candidate
    return None


def models_folder() -> Path | None:
    """The folder of the shipped parameter files (None if this install has none)."""
    return _folder("models")


def scenarios_folder() -> Path | None:
    """The folder of the shipped scenarios (None if this install has none)."""
    return _folder("scenarios")


def _listing(folder: Path | None, suffixes: tuple[str, ...]) -> dict[str, Path]:
    if folder is None:
        return {}
    return {p.stem: p for p in sorted(folder.iterdir()) if p.is_file() and p.suffix.lower() in suffixes}


def shipped_models() -> dict[str, Path]:
    """Name -> path of every shipped parameter file, sorted by name."""
    return _listing(models_folder(), MODEL_SUFFIXES)


def shipped_scenarios() -> dict[str, Path]:
    """Name -> path of every shipped scenario (``scenarios/*.toml``), sorted by name."""
    return _listing(scenarios_folder(), (".toml",))


def _find(text: str | Path, shipped: dict[str, Path]) -> Path:
    path = Path(text)
    if path.exists() or path.parent != Path("."):
        return path
    name = path.stem if path.suffix.lower() in MODEL_SUFFIXES else path.name
    return shipped.get(name, path)


def find_model(text: str | Path) -> Path:
    """A model argument as a path: an existing file or any path with a folder as it is, else a shipped
    model's name (with or without its extension); anything else unchanged, so that reading it
    reports it as not found."""
    return _find(text, shipped_models())


def model_in_file(value: str, folder: Path) -> Path:
    """The ``model`` key of a scenario or study file in ``folder``: an absolute path as it is, a relative
    one from the file's folder; a bare name that is no file there is a shipped model's name (as
    :func:`find_model`).  Anything else unchanged, so that reading it reports it as not found."""
    model = Path(value) if Path(value).is_absolute() else (folder / value).resolve()
    if not model.exists() and Path(value).parent == Path("."):
        shipped = find_model(value)
        if shipped.exists():
            return shipped.resolve()
    return model


def find_scenario(text: str | Path) -> Path:
    """A scenario argument as a path, as :func:`find_model` does for models."""
    return _find(text, shipped_scenarios())


def shipped_studies() -> dict[str, Path]:
    """Name -> path of every shipped study (``scenarios/studies/*.toml``), sorted by name."""
    folder = scenarios_folder()
    return _listing(None if folder is None or not (folder / "studies").is_dir() else folder / "studies", (".toml",))


def find_study(text: str | Path) -> Path:
    """A study argument as a path, as :func:`find_model` does for models."""
    return _find(text, shipped_studies())
