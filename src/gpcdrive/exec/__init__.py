"""Executors: where batch work runs — a local process pool or a Dask cluster, one interface.

``make_executor(scheduler=None, workers=None)`` gives a :class:`LocalExecutor` (default: no
cluster needed) or, with a scheduler address, a :class:`DaskExecutor`. Studies are cut into
chunks and streamed to disk by :func:`run_study` (see :mod:`gpcdrive.exec.chunked`). Results
are identical, bit for bit and in the same order, whichever executor ran them.
"""

from __future__ import annotations

from gpcdrive.exec.base import Executor, worker_id
from gpcdrive.exec.chunked import ChunkStore, Study, StudyRun, auto_chunk_size, run_study
from gpcdrive.exec.local import LocalExecutor, resolve_workers

__all__ = ["ChunkStore", "Executor", "LocalExecutor", "Study", "StudyRun", "auto_chunk_size",
           "make_executor", "resolve_workers", "run_study", "worker_id"]


def make_executor(scheduler: str | None = None, workers: int | None = None) -> Executor:
    """The executor of ``--scheduler`` / ``[executor] scheduler`` and ``--workers``.

    Parameters
    ----------
    scheduler : str, optional
        Dask scheduler address (``tcp://HOST:PORT``); ``None`` or ``""``: local.
    workers : int, optional
        Local worker processes (``None``/0: all cores); ignored with a scheduler (the
        cluster has its own workers).

    Returns
    -------
    Executor

    Examples
    --------
    >>> make_executor(None, 1).describe()
    {'kind': 'local', 'workers': 1}
    """
    if scheduler:
        from gpcdrive.exec.dask_client import DaskExecutor  # noqa: PLC0415  (imports dask)

        return DaskExecutor(scheduler)
    return LocalExecutor(workers)
