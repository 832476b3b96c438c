"""Parameter studies: many linear or nonlinear cases of one bicycle, on one core, a process pool or Dask.

* :mod:`.spec`: study files (TOML), their validation and the cases (grid or seeded random);
* :mod:`.linear_case`, :mod:`.nonlinear_case`: one chunk of cases (bisection on whole runs included);
* :mod:`.records`: a finished case;
* :mod:`.executors`: serial, ``processes``, ``dask-local`` and ``tcp://`` schedulers;
* :mod:`.store`: persistence as cases finish, resume, and the output files;
* :mod:`.runner`: :func:`run_study`, which ties them together.
"""

from .runner import run_study
from .spec import Study, load_study

__all__ = ["Study", "load_study", "run_study"]
