"""Where a study's chunks run: in this process, a local process pool, or a Dask cluster.

* ``serial``: one chunk after another in this process.
* ``processes``: :class:`concurrent.futures.ProcessPoolExecutor` with ``workers`` processes (default:
  :func:`usable_cores`), started with ``spawn``; each loads the compiled kernels once, in its initializer.
* ``dask-local``: a :class:`dask.distributed.LocalCluster` of ``workers`` single-threaded worker processes.
* ``tcp://HOST:PORT``: a running Dask scheduler (``dask scheduler``, with ``dask worker`` processes);
  its workers must be able to import this package.

With Dask the chunks are submitted with ``Client.map`` and gathered with ``as_completed``, as Dask's
documentation does it; every worker first loads the compiled kernels once (``Client.run``).  Each chunk is
a pure function of its inputs, so the results do not depend on the scheduler or the number of workers.
``dask[distributed]`` is an optional dependency (``pip install -e ".[dask]"``); without it ``serial`` and
``processes`` work and the Dask schedulers raise a :class:`~bicycle_mb.errors.StudyError` saying what to
install.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Iterable, Iterator

from ..errors import StudyError

__all__ = ["SCHEDULERS", "Executor", "chunk_size", "make_executor", "run_chunk", "warm_up"]

#: The most local worker processes a study starts (processes, dask-local).
MAX_WORKERS = 256
#: The scheduler names (besides a ``tcp://HOST:PORT`` address).
SCHEDULERS = ("serial", "processes", "dask-local")
_DASK_MISSING = ("the {name} scheduler needs dask.distributed, which is not installed: "
                 "pip install \"dask[distributed]\" (or pip install -e \".[dask]\" in this project); "
                 "serial and processes need nothing more")


def run_chunk(chunk):
    """Run one chunk (linear or nonlinear) and return its :class:`~bicycle_mb.studies.records.CaseRecord` list."""
    from .linear_case import LinearChunk, run_linear_chunk
    from .nonlinear_case import run_nonlinear_chunk

    return run_linear_chunk(chunk) if isinstance(chunk, LinearChunk) else run_nonlinear_chunk(chunk)


def warm_up(kind: str) -> None:
    """Load what a worker needs for ``kind`` cases (the compiled kernels), once per process."""
    from .linear_case import warm_up_linear
    from .nonlinear_case import warm_up_nonlinear

    (warm_up_linear if kind == "linear" else warm_up_nonlinear)()


#: Thread-count variables set to 1 in the pool's processes (unless already set).
_ONE_THREAD = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def _started(_) -> int:
    """A task that returns at once: its process has been started and warmed up."""
    return os.getpid()


class Executor:
    """Runs chunks and yields their results as they finish (any order).  A context manager."""

    name = "serial"

    def __init__(self, kind: str, workers: int = 1):
        self.kind = kind
        self.workers = workers

    def __enter__(self):
        warm_up(self.kind)
        return self

    def __exit__(self, *exc) -> None:
        pass

    def run(self, chunks: Iterable) -> Iterator[list]:
        for chunk in chunks:
            yield run_chunk(chunk)


class _Processes(Executor):
    name = "processes"

    def __enter__(self):
        self.pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=multiprocessing.get_context("spawn"),
                                        initializer=warm_up, initargs=(self.kind,))
        # The pool starts its processes on demand: start them all now (each runs warm_up first), with
        # one BLAS thread each, as Dask starts its workers (the cases' matrices are 4x4 to 20x20).
        saved = {k: os.environ.get(k) for k in _ONE_THREAD}
        os.environ.update({k: v if v is not None else "1" for k, v in saved.items()})
        try:
            list(self.pool.map(_started, range(self.workers)))
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
        return self

    def __exit__(self, *exc) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)

    def run(self, chunks: Iterable) -> Iterator[list]:
        futures = [self.pool.submit(run_chunk, chunk) for chunk in chunks]
        for future in as_completed(futures):
            yield future.result()


class _Dask(Executor):
    def __init__(self, kind: str, workers: int | None, address: str | None):
        super().__init__(kind, workers or 0)
        self.address = address
        self.name = address or "dask-local"

    def __enter__(self):
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise StudyError(_DASK_MISSING.format(name=self.name)) from None
        self.cluster = None
        try:
            if self.address is None:
                self.cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True,
                                            dashboard_address=None, silence_logs=logging.ERROR)
                self.client = Client(self.cluster)
            else:
                self.client = Client(self.address, timeout="20s")
                self.client.wait_for_workers(1, timeout=60)
        except (OSError, TimeoutError) as exc:
            self.__exit__()
            raise StudyError(f"scheduler {self.name}: cannot connect or start workers: {exc}") from None
        self.workers = len(self.client.scheduler_info()["workers"])
        self.client.run(warm_up, self.kind)  # on every worker, before any chunk
        return self

    def __exit__(self, *exc) -> None:
        client, cluster = getattr(self, "client", None), getattr(self, "cluster", None)
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()

    def run(self, chunks: Iterable) -> Iterator[list]:
        from dask.distributed import as_completed as dask_as_completed

        futures = self.client.map(run_chunk, list(chunks), pure=False)
        for future in dask_as_completed(futures):
            yield future.result()
            future.release()


def usable_cores() -> int:
    """The cores this process may run on: its CPU affinity where the system reports one (a container or
    ``taskset`` may allow fewer than the machine has, which is all ``os.cpu_count`` sees), else the
    machine's count, at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # not Linux
        return max(1, os.cpu_count() or 1)


def make_executor(scheduler: str, workers: int | None, kind: str) -> Executor:
    """The executor for ``scheduler`` (see the module docstring); ``workers`` None means the cores.

    Raises
    ------
    StudyError
        An unknown scheduler or a bad number of workers.
    """
    if workers is not None and not 1 <= workers <= MAX_WORKERS:
        raise StudyError(f"--workers {workers!r}: must be 1 to {MAX_WORKERS} (each a process of its own; this "
                         f"machine has {usable_cores()} core(s))")
    cores = usable_cores()
    if scheduler == "serial":
        return Executor(kind, 1)
    if scheduler == "processes":
        return _Processes(kind, workers or cores)
    if scheduler == "dask-local":
        return _Dask(kind, workers or cores, None)
    if scheduler.startswith("tcp://"):
        return _Dask(kind, None, check_address(scheduler))
    raise StudyError(f"--scheduler {scheduler!r}: unknown; choose serial, processes, dask-local or a Dask "
                     f"scheduler address tcp://HOST:PORT")


def check_address(address: str) -> str:
    """A Dask scheduler address ``tcp://HOST:PORT`` checked before any connection: a host name or IPv4
    address, or an IPv6 one in brackets, and a port 1-65535 (StudyError naming the address otherwise)."""
    import re

    found = re.fullmatch(r"tcp://(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9._-]+):([0-9]{1,5})", address)
    if found is None or not 1 <= int(found.group(2)) <= 65535:
        raise StudyError(f"--scheduler {address!r}: not a scheduler address tcp://HOST:PORT (a host name or IPv4 "
                         f"address, or an IPv6 one in brackets, and a port 1-65535)")
    return address


def chunk_size(kind: str, n_pending: int, workers: int) -> int:
    """Cases per chunk: linear cases in batches of up to 500 (the sweep is vectorized over a chunk), at
    least 4 chunks per worker; nonlinear cases (50 ms to seconds each) in small chunks, about 16 per
    worker, so that the load balances and finished cases are persisted often."""
    per_worker = 4 if kind == "linear" else 16
    size = -(-n_pending // max(1, workers * per_worker))
    return max(1, min(size, 500 if kind == "linear" else 20))

