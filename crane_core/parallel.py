"""One way to get an executor: serial, local processes, or a Dask scheduler.

:func:`executor` is a context manager that yields a :class:`concurrent.futures.Executor`
(or ``None`` for serial, in-process work) and always releases what it made: a process
pool is shut down, a Dask client is closed.  :func:`executor_workers` reads the worker
count back (for chunk sizing).
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import os

from .config import ConfigError

__all__ = ["executor", "executor_workers", "check_workers"]


def check_workers(workers, key: str = "workers", allow_none: bool = False):
    """A worker count: an integer >= 1 (``None`` allowed when ``allow_none``)."""
    if workers is None and allow_none:
        return None
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigError(key, workers, "must be an integer >= 1")
    if workers > 1024:
        raise ConfigError(key, workers, "must be at most 1024 worker processes")
    return workers


@contextlib.contextmanager
def executor(workers: int | None = 1, scheduler: str | None = None, *,
             default_workers: int | None = None, key: str = "workers"):
    """Yield an executor for ``workers`` local processes, a Dask scheduler's executor, or
    ``None`` (serial) for one worker without a scheduler.

    ``workers=None`` means ``default_workers`` (or the CPU count).  ``scheduler`` (the
    address of a running ``dask.distributed`` scheduler) needs the optional dependency
    ``pip install "laydown-opt[dask]"``.  The pool or client is closed on exit, also on
    an exception.
    """
    if scheduler:
        try:
            from dask.distributed import Client
        except ImportError as exc:  # pragma: no cover - depends on the optional extra
            raise ImportError('--scheduler needs Dask: pip install "laydown-opt[dask]"'
                              ) from exc
        client = Client(scheduler)
        try:
            yield client.get_executor()
        finally:
            client.close()
        return
    if workers is None:
        workers = default_workers or os.cpu_count() or 1
    workers = check_workers(workers, key)
    if workers == 1:
        yield None
        return
    pool = cf.ProcessPoolExecutor(max_workers=workers)
    try:
        yield pool
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def executor_workers(ex) -> int | None:
    """Worker count of a process pool or a Dask client executor; None when unknown."""
    n = getattr(ex, "_max_workers", None)                  # ProcessPoolExecutor
    if isinstance(n, int):
        return n
    client = getattr(ex, "_client", None)                  # distributed.ClientExecutor
    try:
        return int(sum(client.nthreads().values())) or None
    except Exception:  # noqa: BLE001 - anything else: unknown
        return None
