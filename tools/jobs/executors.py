"""Where the many runs of the LTL phase and the experiment go: this process, local processes
(spawned: safe beside Zenoh's threads) or a Dask cluster (``pip install zenstage[dask]``)."""

from __future__ import annotations

import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator

from ..common import UserError


class Executor:
    """Maps ``evaluate`` over tasks, yielding results as they finish."""

    workers = 1

    def imap(self, fn: Callable[[dict], dict], tasks: list[dict]) -> Iterator[dict]:
        """Run each task in this process. A first Ctrl-C lets the task in hand finish (its
        result is yielded, then KeyboardInterrupt is raised): a KeyboardInterrupt raised in the
        middle of a compiled kernel's Python callback prints a traceback of its own. A second
        Ctrl-C stops at once."""
        for t in tasks:
            with _DeferredInterrupt() as held:
                result = fn(t)
            yield result
            if held.signalled:
                raise KeyboardInterrupt

    def close(self) -> None:
        pass

    def interrupt(self) -> None:
        """Stop every task now (after Ctrl-C); ``close`` then returns at once."""


class _DeferredInterrupt:
    """Hold SIGINT while the block runs (main thread only, where Python runs signal handlers;
    nothing is held if the process ignores SIGINT, e.g. started in background). ``signalled``
    says whether one came. With ``second_stops`` a second SIGINT raises at once; ``notice``
    is printed at the first."""

    NOTICE = "\nCtrl-C: stopping after the task in hand (Ctrl-C again stops now)\n"

    def __init__(self, notice: str | None = NOTICE, second_stops: bool = True) -> None:
        self.notice = notice
        self.second_stops = second_stops
        self.signalled = False
        self._old = None
        self._active = False

    def _hold(self, signum, frame) -> None:
        if self.signalled and self.second_stops:
            raise KeyboardInterrupt
        if not self.signalled and self.notice:
            sys.stderr.write(self.notice)
            sys.stderr.flush()
        self.signalled = True

    def __enter__(self) -> _DeferredInterrupt:
        ignored = signal.getsignal(signal.SIGINT) == signal.SIG_IGN
        if not ignored and threading.current_thread() is threading.main_thread():
            self._old = signal.signal(signal.SIGINT, self._hold)
            self._active = True
        return self

    def __exit__(self, *exc) -> None:
        if self._active:
            old = self._old if self._old is not None else signal.default_int_handler
            signal.signal(signal.SIGINT, old)


#: Linux's prctl option that signals a process when its parent dies.
PR_SET_PDEATHSIG = 1


def _worker_init(parent: int) -> None:
    """A worker leaves Ctrl-C to its parent, which stops it with SIGTERM: that unwinds the
    task in hand (closing its client) and the worker's finalizers (stopping its server). A
    worker whose parent dies (even by SIGKILL) gets the same SIGTERM, so none is orphaned."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _exit_on_term)
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        pass
    if os.getppid() != parent:  # the parent died before prctl took hold
        raise SystemExit(0)


#: Set in a worker once it is told to stop: the tasks already queued to it are refused.
_STOPPING = False


def _exit_on_term(signum, frame) -> None:
    global _STOPPING
    _STOPPING = True
    raise SystemExit(128 + signum)


def _task(fn: Callable[[dict], dict], task: dict) -> dict:
    """Run one task in a worker, unless the worker is stopping."""
    if _STOPPING:
        raise SystemExit(128 + signal.SIGTERM)
    return fn(task)


def _submit_all(pool, fn, tasks: list[dict]) -> list:
    """Submit every task; a Ctrl-C meanwhile waits until the submits are done.

    Submitting spawns the pool's workers, each started by writing its set-up data down a pipe;
    a KeyboardInterrupt in the middle of that write leaves a half-fed child, which prints a
    traceback of its own. So every interrupt is held and raised once each child has what it
    needs.
    """
    with _DeferredInterrupt(notice=None, second_stops=False) as held:
        futures = [pool.submit(_task, fn, t) for t in tasks]
    if held.signalled:
        for f in futures:
            f.cancel()
        raise KeyboardInterrupt
    return futures


class LocalExecutor(Executor):
    """A pool of spawned local processes (spawn: safe beside threads such as Zenoh's)."""

    def __init__(self, workers: int) -> None:
        import concurrent.futures as cf
        import multiprocessing as mp

        self.workers = workers
        self.pool = cf.ProcessPoolExecutor(
            workers,
            mp_context=mp.get_context("spawn"),
            initializer=_worker_init,
            initargs=(os.getpid(),),
        )

    def imap(self, fn, tasks):
        import concurrent.futures as cf

        futures = _submit_all(self.pool, fn, tasks)
        try:
            for f in cf.as_completed(futures):
                yield f.result()
        finally:
            for f in futures:
                f.cancel()

    def close(self) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)

    def interrupt(self) -> None:
        for proc in list((self.pool._processes or {}).values()):
            if proc.is_alive():
                proc.terminate()  # SIGTERM: see _worker_init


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
        except (OSError, TimeoutError, ValueError) as e:  # ValueError: a malformed address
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
