"""The executor interface: where the tasks of a batch run, behind one small API.

An :class:`Executor` runs top-level functions of picklable arguments (``submit``), reports
their futures as they finish (``as_completed``) and says how many tasks it runs at once
(``n_workers``). Two implementations: :class:`~gpcdrive.exec.local.LocalExecutor` (a process
pool on this machine, the default) and :class:`~gpcdrive.exec.dask_client.DaskExecutor` (a
``distributed.Client`` connected to a Dask scheduler). A task's result depends only on its
arguments, so whichever executor ran it, the result is the same, bit for bit.
"""

from __future__ import annotations

import concurrent.futures as cf
import os
import sys
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Iterator
from typing import Any, Literal


def worker_id() -> str:
    """Identity of the process running the current task.

    Returns
    -------
    str
        ``"dask:<worker address>"`` inside a Dask worker, else ``"local:<pid>"``.

    Examples
    --------
    >>> worker_id().startswith("local:")
    True
    """
    if "distributed" in sys.modules:  # only ever true where Dask runs the task
        try:
            from distributed import get_worker  # noqa: PLC0415  (optional dependency)

            return f"dask:{get_worker().address}"
        except (ImportError, ValueError):
            pass
    return f"local:{os.getpid()}"


class Executor(cf.Executor, ABC):
    """Runs tasks somewhere; one interface for the local pool and Dask.

    A :class:`concurrent.futures.Executor` (``submit``, ``map``, ``shutdown``), so code
    written for one (e.g. :func:`gpcdrive.tuner.search.tune`) takes either. Subclasses
    implement :meth:`submit`, :meth:`as_completed`, :meth:`wait_first`, :attr:`n_workers` and
    :meth:`close`; a local pool also :meth:`restart` (after a worker died).
    ``with make_executor(...) as ex:`` closes it at the end.
    """

    kind: str = "abstract"
    recovers_lost_workers: bool = False
    """True when the engine itself reruns the task of a worker that died (Dask)."""

    @property
    @abstractmethod
    def n_workers(self) -> int:
        """Tasks that run at the same time."""

    @abstractmethod
    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Any:
        """Start ``fn(*args, **kwargs)``; returns a future with ``.result()``."""

    @abstractmethod
    def as_completed(self, futures: Iterable[Any]) -> Iterator[Any]:
        """Yield ``futures`` as they finish."""

    @abstractmethod
    def wait_first(self, futures: Iterable[Any]) -> set[Any]:
        """Block until at least one of ``futures`` is done; return the done ones."""

    def restart(self) -> None:
        """Replace a broken pool (a worker died); no-op where the engine recovers itself."""
        return None

    @abstractmethod
    def close(self) -> None:
        """Release the workers / the connection."""

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """:meth:`close` (the :class:`concurrent.futures.Executor` name)."""
        self.close()

    def describe(self) -> dict[str, Any]:
        """``{"kind", "workers"}`` (plus the scheduler address for Dask), for reports."""
        return {"kind": self.kind, "workers": self.n_workers}

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc: object) -> Literal[False]:
        self.close()
        return False
