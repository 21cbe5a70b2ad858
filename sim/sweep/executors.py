"""Where trials run: a local process pool, or a Dask cluster, behind ``concurrent.futures``.

The local pool starts its workers with the ``spawn`` method (no fork of a process that holds
MuJoCo, numba's threads or a progress thread) and with one compute thread each
(``NUMBA_NUM_THREADS``, ``OMP_NUM_THREADS`` and the BLAS variables set to 1 while the workers
start, then restored), so K workers use K cores and do not fight over them.  A Dask cluster
(``tcp://HOST:PORT``; the ``cluster`` extra) runs ``Client(address).get_executor()``; its
workers must be able to import this package, and their threads are theirs to set
(``dask worker --nthreads 1`` suits a trial, which is single-threaded but for the DRR).
``workers = 0`` runs each trial in the calling process when it is submitted (no pool: for a
debugger, a profiler, or a sweep of a few trials whose pool would cost more than they do).
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import multiprocessing.connection
import os
import threading
from collections.abc import Callable
from typing import Any

THREAD_VARIABLES = (
    "NUMBA_NUM_THREADS",
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
)


def _started() -> int:
    return os.getpid()


def _exit_with_parent() -> None:
    """Wait for the parent process to end, then end this worker (a daemon thread's body)."""
    parent = multiprocessing.parent_process()
    if parent is not None:
        multiprocessing.connection.wait([parent.sentinel])
        os._exit(1)


def _init_worker(initializer: Callable[..., object] | None, initargs: tuple[Any, ...]) -> None:
    """Each worker's start: follow the parent (a killed sweep leaves no idle workers behind),
    then the caller's ``initializer``."""
    threading.Thread(target=_exit_with_parent, name="exit-with-parent", daemon=True).start()
    if initializer is not None:
        initializer(*initargs)


class Workers:
    """An executor for trials and the number of trials it runs at once (``slots``)."""

    def __init__(self, workers: int = 2, scheduler: str | None = None) -> None:
        if scheduler is None and workers < 0:
            raise ValueError(f"--workers must be 0 (this process) or more, got {workers}")
        self.workers = workers
        self.scheduler = scheduler
        self._client: Any = None
        self._closed = False
        self.executor: cf.Executor = self._open()

    @property
    def label(self) -> str:
        """Words for the progress line and the summary."""
        if self.scheduler is not None:
            return f"dask {self.scheduler} ({self.slots} threads)"
        if self.workers == 0:
            return "this process"
        return f"{self.workers} local worker process(es)"

    @property
    def slots(self) -> int:
        """Trials that run at the same time."""
        if self._client is not None:
            return max(1, sum(self._client.nthreads().values()))
        return max(1, self.workers)

    @property
    def in_process(self) -> bool:
        """True for ``workers = 0``: each trial runs when it is submitted, in this process."""
        return self.scheduler is None and self.workers == 0

    @property
    def can_restart(self) -> bool:
        """True for the local pool, which a crashed worker breaks for good."""
        return self._client is None

    def submit(self, fn: Callable[..., Any], *args: Any) -> cf.Future:
        return self.executor.submit(fn, *args)

    def restart(self) -> None:
        """Replace a broken local pool by a fresh one."""
        self.executor.shutdown(wait=False, cancel_futures=True)
        self.executor = self._open()

    def close(self, cancel: bool = False) -> None:
        """Shut down; with ``cancel`` the trials not started are dropped."""
        if self._closed:
            return
        self._closed = True
        if self._client is not None:
            self.executor.shutdown(wait=not cancel)
            self._client.close()
        else:
            self.executor.shutdown(wait=not cancel, cancel_futures=cancel)

    def __enter__(self) -> Workers:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close(cancel=exc[0] is not None)

    def _open(self) -> cf.Executor:
        if self.scheduler is not None:
            return self._dask()
        if self.workers == 0:
            return InProcess()
        return process_pool(self.workers)

    def _dask(self) -> cf.Executor:
        try:
            from distributed import Client
        except ImportError as exc:
            raise RuntimeError(
                "--scheduler needs Dask: pip install 'distalnav[cluster]' (dask[distributed])"
            ) from exc
        self._client = Client(self.scheduler, set_as_default=False)
        return self._client.get_executor(pure=False)


class InProcess(cf.Executor):
    """Runs each submitted call at once, in the caller's thread; the future is already done."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> cf.Future:
        future: cf.Future = cf.Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except Exception as exc:
            future.set_exception(exc)
        return future


def process_pool(
    workers: int,
    initializer: Callable[..., object] | None = None,
    initargs: tuple[Any, ...] = (),
) -> cf.ProcessPoolExecutor:
    """A spawn-started pool whose ``workers`` processes are all running, one thread each.

    ``initializer(*initargs)`` runs in each worker first (a benchmark warms its caches there);
    this returns when every worker has finished it."""
    pool = cf.ProcessPoolExecutor(
        workers,
        mp_context=multiprocessing.get_context("spawn"),
        initializer=_init_worker,
        initargs=(initializer, initargs),
    )
    saved = {name: os.environ.get(name) for name in THREAD_VARIABLES}
    try:
        os.environ.update(dict.fromkeys(THREAD_VARIABLES, "1"))
        # A spawn pool starts a process per submit while none is idle: start them all now,
        # under the one-thread environment.
        started = [pool.submit(_started) for _ in range(workers)]
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value
    try:
        for future in started:
            future.result()
    except cf.process.BrokenProcessPool as exc:
        pool.shutdown(wait=False)
        raise RuntimeError(
            "the worker processes did not start (with the spawn method the main script must "
            "guard its entry point with `if __name__ == '__main__':`)"
        ) from exc
    return pool
