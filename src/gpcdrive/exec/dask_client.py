"""The Dask executor: tasks on a ``distributed`` cluster, through a ``Client``.

``DaskExecutor("tcp://10.0.0.5:8786")`` connects to a running scheduler (start one with
``dask scheduler`` and workers with ``dask worker tcp://…:8786``; every worker needs gpcdrive
installed). Dask reruns the tasks of a worker that dies on the remaining workers, so a lost
worker costs time, not results; the tasks of gpcdrive are pure functions of their arguments,
so a rerun gives the same result. ``dask`` is imported only here, only when used.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from typing import Any

from gpcdrive.errors import ConfigError, GpcdriveError
from gpcdrive.exec.base import Executor

CONNECT_TIMEOUT_S = 20.0


class DaskExecutor(Executor):
    """Tasks on the Dask cluster whose scheduler listens at ``address``.

    Parameters
    ----------
    address : str
        Scheduler address, e.g. ``"tcp://10.0.0.5:8786"``.
    timeout_s : float
        How long to wait for the connection.

    Examples
    --------
    >>> ex = DaskExecutor("tcp://127.0.0.1:8786")  # doctest: +SKIP
    >>> ex.submit(pow, 2, 10).result()              # doctest: +SKIP
    1024
    """

    kind = "dask"
    recovers_lost_workers = True

    def __init__(self, address: str, timeout_s: float = CONNECT_TIMEOUT_S) -> None:
        try:
            from distributed import Client  # noqa: PLC0415  (optional, heavy)
        except ImportError:
            raise ConfigError("--scheduler needs Dask: pip install 'gpcdrive[dask]'") from None
        if not isinstance(address, str) or "://" not in address:
            raise ConfigError(f"--scheduler {address!r} is invalid: allowed an address like "
                              f"tcp://HOST:8786")
        self.address = address
        self._queue: Any = None
        self._queued: set[Any] = set()
        try:
            self.client = Client(address, timeout=timeout_s, set_as_default=False)
        except OSError as e:
            raise GpcdriveError(f"--scheduler {address!r}: cannot connect ({e})") from None

    @property
    def n_workers(self) -> int:
        """Worker threads of the cluster right now (at least 1)."""
        info = self.client.scheduler_info(n_workers=-1)
        return max(1, sum(int(w.get("nthreads", 1)) for w in info["workers"].values()))

    def worker_addresses(self) -> list[str]:
        """Addresses of the workers the scheduler knows."""
        return sorted(self.client.scheduler_info(n_workers=-1)["workers"])

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Any:
        """``client.submit(fn, *args, **kwargs)`` (not memoised by Dask: ``pure=False``)."""
        return self.client.submit(fn, *args, pure=False, **kwargs)

    def as_completed(self, futures: Iterable[Any]) -> Iterator[Any]:
        """:class:`distributed.as_completed` on this client's event loop."""
        from distributed import as_completed  # noqa: PLC0415

        return iter(as_completed(list(futures), loop=self.client.loop))

    def wait_first(self, futures: Iterable[Any]) -> set[Any]:
        """Block until at least one of ``futures`` is done; return every done one.

        One :class:`distributed.as_completed` queue lives as long as the executor; futures
        are added to it once, so a long study costs no new waiter per completion.
        """
        from distributed import as_completed  # noqa: PLC0415

        want = {f.key: f for f in futures}
        if self._queue is None:
            self._queue = as_completed(loop=self.client.loop, raise_errors=False)
        for k, f in want.items():
            if k not in self._queued:
                self._queue.add(f)
                self._queued.add(k)
        done: set[Any] = set()
        while not done:
            batch = [next(self._queue), *self._queue.next_batch(block=False)]
            for f in batch:
                self._queued.discard(f.key)
                if f.key in want:  # others: futures of an earlier, abandoned run
                    done.add(want[f.key])
        return done

    def describe(self) -> dict[str, Any]:
        """``{"kind": "dask", "workers", "scheduler"}``."""
        return {**super().describe(), "scheduler": self.address}

    def close(self) -> None:
        """Close the client (the cluster keeps running)."""
        self.client.close()
