"""Where the many runs of the LTL phase and the experiment go: this process, local processes
(spawned: safe beside Zenoh's threads) or a Dask cluster (``pip install zenstage[dask]``)."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator

from .common import UserError


class Executor:
    """Maps ``evaluate`` over tasks, yielding results as they finish."""

    workers = 1

    def imap(self, fn: Callable[[dict], dict], tasks: list[dict]) -> Iterator[dict]:
        for t in tasks:
            yield fn(t)

    def close(self) -> None:
        pass


class LocalExecutor(Executor):
    """A pool of spawned local processes (spawn: safe beside threads such as Zenoh's)."""

    def __init__(self, workers: int) -> None:
        import concurrent.futures as cf
        import multiprocessing as mp

        self.workers = workers
        self.pool = cf.ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn"))

    def imap(self, fn, tasks):
        import concurrent.futures as cf

        futures = [self.pool.submit(fn, t) for t in tasks]
        try:
            for f in cf.as_completed(futures):
                yield f.result()
        finally:
            for f in futures:
                f.cancel()

    def close(self) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)


class DaskExecutor(Executor):
    """Evaluations on a Dask cluster (``pip install zenstage[dask]``)."""

    def __init__(self, address: str) -> None:
        try:
            from distributed import Client
        except ImportError:
            raise UserError(
                "--scheduler needs Dask: pip install 'dask[distributed]' (zenstage[dask])"
            ) from None
        try:
            self.client = Client(address, timeout=10)
        except (OSError, TimeoutError) as e:
            raise UserError(f"--scheduler {address}: cannot reach the scheduler ({e})") from None
        self.workers = max(1, sum(self.client.nthreads().values()))

    def imap(self, fn, tasks):
        from distributed import as_completed

        futures = [self.client.submit(fn, t, pure=False) for t in tasks]
        try:
            for f in as_completed(futures):
                yield f.result()
        finally:
            for f in futures:
                f.cancel()

    def close(self) -> None:
        self.client.close()


def make_executor(workers: int | None, scheduler: str | None) -> Executor:
    """Dask if a scheduler is given, else ``workers`` local processes (1: this process)."""
    if scheduler:
        return DaskExecutor(scheduler)
    n = workers or cpu_count()
    return LocalExecutor(n) if n > 1 else Executor()


def cpu_count() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1
