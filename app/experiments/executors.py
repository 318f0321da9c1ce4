"""Where trials run: a local process pool (one BLAS thread per worker) or a Dask cluster.

Both are ``concurrent.futures.Executor``s, so the experiment code does not know which it has.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
from concurrent.futures import Executor, ProcessPoolExecutor
from typing import Iterator

_ONE_THREAD = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
               "NUMBA_NUM_THREADS": "1"}


@contextlib.contextmanager
def local_pool(workers: int | None = None) -> Iterator[Executor]:
    """A process pool of fresh (spawned) interpreters, each with one BLAS thread.

    Spawned rather than forked: the workers import numpy after the thread limits are set,
    and no lock held by a parent thread is inherited.
    """
    workers = workers or max(1, min(os.cpu_count() or 1, 8))
    saved = {k: os.environ.get(k) for k in _ONE_THREAD}
    os.environ.update(_ONE_THREAD)
    try:
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
            yield pool
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value


@contextlib.contextmanager
def dask_executor(address: str) -> Iterator[Executor]:
    """An executor backed by the Dask distributed scheduler at ``address`` (extra ``dask``)."""
    try:
        from distributed import Client
    except ImportError as exc:  # pragma: no cover - depends on the installed extras
        raise RuntimeError("--scheduler needs the 'dask' extra: pip install 'recna-lab[dask]'") from exc
    with Client(address, timeout="10s") as client:
        yield client.get_executor()


def open_executor(scheduler: str | None = None, workers: int | None = None):
    return dask_executor(scheduler) if scheduler else local_pool(workers)
