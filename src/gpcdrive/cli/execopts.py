"""``--scheduler ADDRESS`` and ``--workers N``: the executor options of every batch command.

Without ``--scheduler`` (and with ``[executor] scheduler`` empty) the work runs in a local
process pool; with it, on the Dask cluster of that scheduler (see ``docs/scale-out.md``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import click

from gpcdrive.config import Config
from gpcdrive.errors import ConfigError
from gpcdrive.exec import Executor, make_executor


def executor_options(f: Callable[..., Any]) -> Callable[..., Any]:
    """Add ``--scheduler ADDRESS`` and ``--workers N`` to a command."""
    f = click.option("--workers", type=int, default=None, metavar="N",
                     help="Local worker processes (default: all cores; 1: in this "
                          "process).")(f)
    f = click.option("--scheduler", default=None, metavar="ADDRESS",
                     help="Run on the Dask cluster of this scheduler, e.g. "
                          "tcp://10.0.0.5:8786 (default: [executor] scheduler, else "
                          "local).")(f)
    return f


def check_workers(workers: int | None) -> None:
    """``--workers`` must be >= 1 (error names it)."""
    if workers is not None and workers < 1:
        raise ConfigError(f"--workers = {workers} is invalid: allowed an integer >= 1")


def scheduler_address(c: Config, scheduler: str | None) -> str | None:
    """``--scheduler``, else ``[executor] scheduler``; ``None`` for local."""
    addr = scheduler if scheduler is not None else c["executor"]["scheduler"]
    if addr and "://" not in addr:
        raise ConfigError(f"--scheduler {addr!r} is invalid: allowed an address like "
                          f"tcp://HOST:8786 (or [executor] scheduler = \"\" for local)")
    return addr or None


def open_executor(c: Config, scheduler: str | None, workers: int | None) -> Executor:
    """The executor of ``--scheduler`` (else ``[executor] scheduler``) and ``--workers``."""
    check_workers(workers)
    return make_executor(scheduler_address(c, scheduler), workers)
