"""The local executor: a process pool on this machine whose workers die with their parent.

Workers are forked (so kernels compiled in the parent before the first task are inherited, not
compiled again) and, on Linux, ask the kernel to SIGKILL them when the parent dies
(``prctl(PR_SET_PDEATHSIG)``); a watchdog thread in every worker also exits it as soon as its
parent process is gone, so a SIGKILLed ``gpcdrive sweep`` never leaves workers running.
With one worker the tasks run in this process, one after the other.
"""

from __future__ import annotations

import concurrent.futures as cf
import ctypes
import multiprocessing as mp
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from gpcdrive.errors import ConfigError
from gpcdrive.exec.base import Executor

PR_SET_PDEATHSIG = 1
WATCHDOG_PERIOD_S = 0.5


def _watch_parent(parent_pid: int) -> None:
    while True:
        time.sleep(WATCHDOG_PERIOD_S)
        if os.getppid() != parent_pid:
            os._exit(1)


def _worker_init(parent_pid: int) -> None:
    """Pool initializer: die with the parent (prctl on Linux, watchdog thread everywhere)."""
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):
            pass  # the watchdog below still covers it
    if os.getppid() != parent_pid:  # the parent died before we got here
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True,
                     name="gpcdrive-parent-watchdog").start()


def resolve_workers(workers: int | None, what: str = "--workers") -> int:
    """Number of local worker processes: ``None`` or 0 → all cores.

    Parameters
    ----------
    workers : int or None
        Requested number (>= 0).
    what : str
        Name of the option in the error message.

    Returns
    -------
    int
        At least 1.

    Examples
    --------
    >>> resolve_workers(3)
    3
    """
    if workers is None or workers == 0:
        return os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 0:
        raise ConfigError(f"{what} = {workers!r} is invalid: allowed an integer >= 1 "
                          f"(0: all cores)")
    return workers


class LocalExecutor(Executor):
    """Process pool on this machine (``workers = 1``: in this process).

    Parameters
    ----------
    workers : int or None
        Worker processes; ``None`` or 0: all cores.

    Examples
    --------
    >>> with LocalExecutor(1) as ex:
    ...     ex.submit(pow, 2, 10).result()
    1024
    """

    kind = "local"

    def __init__(self, workers: int | None = None) -> None:
        self._n = resolve_workers(workers)
        self._pool: cf.ProcessPoolExecutor | None = None

    @property
    def n_workers(self) -> int:
        """Worker processes (1: inline)."""
        return self._n

    def _get_pool(self) -> cf.ProcessPoolExecutor:
        if self._pool is None:
            self._pool = cf.ProcessPoolExecutor(self._n, mp_context=mp.get_context("fork"),
                                                initializer=_worker_init,
                                                initargs=(os.getpid(),))
        return self._pool

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> cf.Future:
        """Start ``fn(*args, **kwargs)`` in a worker (inline with one worker: done on
        return)."""
        if self._n == 1:
            fut: cf.Future = cf.Future()
            try:
                fut.set_result(fn(*args, **kwargs))
            except Exception as e:  # delivered through the future, like a pool would
                fut.set_exception(e)
            return fut
        return self._get_pool().submit(fn, *args, **kwargs)

    def as_completed(self, futures: Iterable[Any]) -> Iterator[Any]:
        """:func:`concurrent.futures.as_completed`."""
        return cf.as_completed(list(futures))

    def wait_first(self, futures: Iterable[Any]) -> set[Any]:
        """:func:`concurrent.futures.wait` with ``FIRST_COMPLETED``."""
        done, _ = cf.wait(list(futures), return_when=cf.FIRST_COMPLETED)
        return set(done)

    def worker_pids(self) -> list[int]:
        """PIDs of the pool's worker processes (empty inline or before the first task)."""
        procs = getattr(self._pool, "_processes", None) or {}
        return sorted(procs)

    def restart(self) -> None:
        """Drop a broken pool; the next :meth:`submit` starts a fresh one."""
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None

    def close(self) -> None:
        """Shut the pool down (waits for running tasks)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
