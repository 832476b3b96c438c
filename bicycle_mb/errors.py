"""Exception and warning types.  Every error the command line reports is one of these."""

from __future__ import annotations

__all__ = ["BicycleError", "ParameterError", "ParameterWarning", "CompileNotice", "ConfigurationError",
           "ScenarioError", "OutputError", "StudyError"]


class BicycleError(Exception):
    """Base class of the package's errors; the CLI prints the message and exits non-zero."""


class ParameterError(BicycleError, ValueError):
    """A bicycle parameter file or parameter set is invalid.

    The message names the file (where there is one), the key and the offending value.
    """

    def __init__(self, message: str, *, source: str | None = None, key: str | None = None, value=None):
        self.source = source
        self.key = key
        self.value = value
        where = f"{source}: " if source else ""
        super().__init__(where + message)


class ParameterWarning(UserWarning):
    """A parameter set that is computed with but looks wrong: a value outside its plausible
    range, or inertias that break the triangle inequality.  The command line prints it on stderr
    as ``bicycle-mb: warning: <message>``."""


class CompileNotice(UserWarning):
    """The compiled kernels are not in numba's cache and are being compiled (the first run after
    installing or changing them takes several seconds longer).  Issued once per process, at the first
    kernel compiled; the command line prints it on stderr as ``bicycle-mb: <message>``."""


class ConfigurationError(BicycleError, ValueError):
    """A state is not a configuration of the rolling bicycle (front wheel cannot touch the
    ground, lean at or past 90 degrees, constraint equations singular, Newton not converged)."""


class ScenarioError(BicycleError, ValueError):
    """A scenario file is invalid (unknown or bad key, missing model, unwritable output)."""


class OutputError(BicycleError, OSError):
    """A file of a run's output could not be written (disk full, permission, a vanished folder).

    The message names the file; ``path`` holds it.  The command line exits with its own status for
    it (``EXIT_IO``), distinct from bad input.
    """

    def __init__(self, path, reason: str):
        self.path = str(path)
        super().__init__(f"{path}: cannot be written: {reason}")

    def __str__(self) -> str:  # OSError's own str would show the args tuple
        return self.args[0]


class StudyError(BicycleError, ValueError):
    """A study file is invalid, its output folder holds another study, or its scheduler is unavailable."""
