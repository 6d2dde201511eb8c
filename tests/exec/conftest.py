"""A real Dask cluster for the executor tests: one ``dask scheduler`` and two ``dask worker``
processes on 127.0.0.1, started as subprocesses (bounded in time) and stopped by the fixture.

Without Dask installed, or when the cluster does not come up within the time bound, the tests
that need it are skipped on a developer machine and FAIL with ``CI=true``.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

START_TIMEOUT_S = 60.0


def _unavailable(msg: str) -> None:
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(f"Dask cluster unavailable under CI=true: {msg}")
    pytest.skip(f"Dask cluster unavailable: {msg}")


def _stop(procs: list[subprocess.Popen]) -> None:
    for p in procs:
        if p.poll() is None:
            try:
                os.killpg(p.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
    deadline = time.monotonic() + 3
    for p in procs:
        try:
            p.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            p.wait(timeout=5)


class Cluster:
    """Handles of the running cluster: address, worker processes, a client."""

    def __init__(self, address: str, workers: list[subprocess.Popen], client) -> None:
        self.address = address
        self.workers = workers
        self.client = client

    def worker_addresses(self) -> list[str]:
        return sorted(self.client.scheduler_info(n_workers=-1)["workers"])

    def worker_pid(self, address: str) -> int:
        return int(self.client.run(os.getpid, workers=[address])[address])


@pytest.fixture(scope="module")
def dask_cluster(tmp_path_factory):
    try:
        from distributed import Client
    except ImportError:
        _unavailable("the 'distributed' package is not installed (pip install gpcdrive[dask])")
    exe = shutil.which("dask") or str(Path(sys.executable).parent / "dask")
    if not Path(exe).exists():
        _unavailable("no `dask` command next to the interpreter")
    d = tmp_path_factory.mktemp("dask")
    sched_file = d / "scheduler.json"
    procs: list[subprocess.Popen] = []
    common = dict(stdout=subprocess.DEVNULL, stderr=open(d / "log.txt", "wb"),
                  start_new_session=True, cwd=d)
    procs.append(subprocess.Popen([exe, "scheduler", "--host", "127.0.0.1", "--port", "0",
                                   "--no-dashboard", "--scheduler-file", str(sched_file)],
                                  **common))
    client = None
    try:
        deadline = time.monotonic() + START_TIMEOUT_S
        while not sched_file.exists():
            if time.monotonic() > deadline or procs[0].poll() is not None:
                _unavailable("the scheduler did not start")
            time.sleep(0.2)
        time.sleep(0.2)
        address = json.loads(sched_file.read_text())["address"]
        workers = []
        for _ in range(2):
            w = subprocess.Popen([exe, "worker", address, "--nthreads", "1", "--no-nanny",
                                  "--no-dashboard", "--host", "127.0.0.1",
                                  "--death-timeout", "60"], **common)
            procs.append(w)
            workers.append(w)
        client = Client(address, timeout=START_TIMEOUT_S, set_as_default=False)
        try:
            client.wait_for_workers(2, timeout=max(1.0, deadline - time.monotonic()))
        except TimeoutError:
            _unavailable("two workers did not register in time")
        yield Cluster(address, workers, client)
    finally:
        if client is not None:
            client.close()
        _stop(procs)
