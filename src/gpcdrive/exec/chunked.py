"""Chunked studies: many scenarios in tasks of many, streamed to disk, resumable.

A :class:`Study` is ``n`` scenarios computed by a pure top-level function
``task(payload, start, stop) -> list[row]`` (scenario ``i``'s row depends only on ``payload``
and ``i``, never on the chunk it falls in). :func:`run_study` cuts it into chunks of
``chunk_size`` scenarios, keeps a bounded number of chunks in flight on an
:class:`~gpcdrive.exec.base.Executor`, follows them with a progress bar and hands every
finished chunk to a :class:`ChunkStore` (one part file per chunk + a manifest keyed by a hash
of the study) or keeps it in memory. Rows come back in scenario order whichever executor, chunk
size or completion order produced them.

Resume: run the same study into the same directory again and the chunks already on disk are
skipped (the manifest's key must match: a changed study starts afresh). A local worker that
dies breaks the process pool: the pool is replaced and the chunks in flight are rerun; on Dask
the scheduler reruns the lost tasks itself.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tqdm import tqdm

from gpcdrive import __version__
from gpcdrive.errors import ConfigError, GpcdriveError
from gpcdrive.exec.base import Executor, worker_id
from gpcdrive.fileio import atomic_write

TARGET_TASK_S = 2.0
"""Work per task the automatic chunk size aims at: a Dask task costs 2-30 ms on this
project's loaded 2-core machines (``benchmarks/bench_exec.py``), so scheduling stays well
under 5 % (under 1.5 % at 30 ms)."""

MAX_CHUNK = 4096
"""Largest automatic chunk (bounds the memory of one chunk's rows)."""

MIN_CHUNKS = 8
"""The automatic chunk size leaves at least this many chunks (progress, balance, resume)."""

MAX_POOL_RESTARTS = 5
"""A local pool replaced more often than this (workers keep dying) is an error."""

MANIFEST = "manifest.json"
CHUNK_LOG = "chunks.jsonl"


def atomic_write_lines(path: str | Path, lines: Iterable[str]) -> None:
    """Write text ``lines`` to ``path`` streaming, via a temporary file in the same directory
    renamed at the end (complete or not at all; permissions follow the umask).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "x.csv"
    >>> atomic_write_lines(p, iter(["a\\n", "b\\n"])); p.read_text()
    'a\\nb\\n'
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "w", encoding="utf-8") as fh:
            for line in lines:
                fh.write(line)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def auto_chunk_size(n: int, scenario_s: float) -> int:
    """Scenarios per task: about :data:`TARGET_TASK_S` of work, at least :data:`MIN_CHUNKS`
    chunks, at most :data:`MAX_CHUNK` scenarios.

    Independent of the number of workers, so a study resumed with other workers (or on a
    cluster) keeps its chunks.

    Parameters
    ----------
    n : int
        Scenarios of the study.
    scenario_s : float
        Estimated time of one scenario on one core (s).

    Returns
    -------
    int

    Examples
    --------
    >>> auto_chunk_size(10_000, 1e-3)
    1250
    """
    by_work = math.ceil(TARGET_TASK_S / max(scenario_s, 1e-9))
    by_count = math.ceil(n / MIN_CHUNKS)
    return int(max(1, min(by_work, by_count, MAX_CHUNK)))


@dataclass(frozen=True)
class Study:
    """``n`` scenarios computed by ``task(payload, start, stop)`` in chunks.

    Parameters
    ----------
    name : str
        What it is (``"sweep"``, ``"montecarlo"``); part of the key.
    task : callable
        Top-level (picklable) pure function ``(payload, start, stop) -> list[dict]`` returning
        the rows of scenarios ``start .. stop-1``.
    payload : object
        Its picklable, JSON-serialisable argument (the study definition).
    n : int
        Number of scenarios.
    chunk_size : int
        Scenarios per task.
    slicer : callable, optional
        ``slicer(payload, start, stop)`` → the payload one chunk needs (e.g. only its slice of
        a list of scenarios); default: every task gets the whole payload.
    """

    name: str
    task: Callable[[Any, int, int], list[dict[str, Any]]]
    payload: Any
    n: int
    chunk_size: int
    slicer: Callable[[Any, int, int], Any] | None = None

    def __post_init__(self) -> None:
        if self.n < 0:
            raise ConfigError(f"study size = {self.n} is invalid: allowed an integer >= 0")
        if self.chunk_size < 1:
            raise ConfigError(f"--chunk-size = {self.chunk_size} is invalid: allowed an "
                              f"integer >= 1")

    @property
    def n_chunks(self) -> int:
        """Number of chunks."""
        return -(-self.n // self.chunk_size)

    def bounds(self, i: int) -> tuple[int, int]:
        """``(start, stop)`` of chunk ``i``."""
        s = i * self.chunk_size
        return s, min(self.n, s + self.chunk_size)

    def chunk_payload(self, i: int) -> Any:
        """The payload of chunk ``i``'s task."""
        if self.slicer is None:
            return self.payload
        return self.slicer(self.payload, *self.bounds(i))

    def key(self) -> str:
        """SHA-256 of everything that determines the rows and their chunking."""
        doc = {"name": self.name, "task": f"{self.task.__module__}.{self.task.__qualname__}",
               "payload": self.payload, "n": self.n, "chunk_size": self.chunk_size,
               "gpcdrive": __version__}
        text = json.dumps(doc, sort_keys=True, default=repr, allow_nan=True)
        return hashlib.sha256(text.encode()).hexdigest()


def run_chunk(task: Callable[[Any, int, int], list[dict[str, Any]]], payload: Any,
              start: int, stop: int) -> dict[str, Any]:
    """One task: the rows of scenarios ``start .. stop-1``, which worker ran them, how long.

    Parameters
    ----------
    task, payload : see :class:`Study`.
    start, stop : int
        Scenario range.

    Returns
    -------
    dict
        ``rows``, ``worker`` (see :func:`~gpcdrive.exec.base.worker_id`), ``elapsed_s``.

    Examples
    --------
    >>> run_chunk(lambda p, a, b: [{"i": i} for i in range(a, b)], None, 2, 4)["rows"]
    [{'i': 2}, {'i': 3}]
    """
    t0 = time.perf_counter()
    rows = task(payload, start, stop)
    return {"rows": rows, "worker": worker_id(), "elapsed_s": time.perf_counter() - t0}


class ChunkStore:
    """One JSON-lines part file per chunk in ``directory`` plus a manifest.

    ``manifest.json`` holds the study key; ``chunks.jsonl`` one line per finished chunk
    (index, range, worker, time, file). Parts are written atomically, so a part on disk is
    complete; JSON keeps every float exactly (``repr`` round trip), so resumed rows are
    bit-identical to computed ones.

    Parameters
    ----------
    directory : path
        Where the parts go (created).
    study : Study
        The study; a manifest of another study in ``directory`` is replaced and its parts
        deleted.
    resume : bool
        Keep the finished chunks of the same study (default); ``False`` starts afresh.
    """

    def __init__(self, directory: str | Path, study: Study, resume: bool = True) -> None:
        self.dir = Path(directory)
        self.study = study
        self.key = study.key()
        self.dir.mkdir(parents=True, exist_ok=True)
        self.done: dict[int, dict[str, Any]] = {}
        man = self.dir / MANIFEST
        same = False
        if resume and man.exists():
            try:
                same = json.loads(man.read_text("utf-8")).get("study_key") == self.key
            except (OSError, ValueError):
                same = False
        if same:
            self._load_log()
        else:
            self._clear()
            atomic_write(man, json.dumps({
                "study_key": self.key, "name": study.name, "n": study.n,
                "chunk_size": study.chunk_size, "n_chunks": study.n_chunks,
                "gpcdrive": __version__}, indent=1) + "\n")

    def part(self, i: int) -> Path:
        """Path of chunk ``i``'s part file."""
        return self.dir / f"part-{i:06d}.jsonl"

    def _clear(self) -> None:
        for p in self.dir.glob("part-*.jsonl"):
            p.unlink()
        for name in (CHUNK_LOG, MANIFEST):
            (self.dir / name).unlink(missing_ok=True)

    def _load_log(self) -> None:
        log = self.dir / CHUNK_LOG
        if not log.exists():
            return
        for line in log.read_text("utf-8").splitlines():
            try:
                rec = json.loads(line)
            except ValueError:
                continue  # a line cut by a kill: that chunk is recomputed
            i = rec.get("chunk")
            if isinstance(i, int) and self.part(i).exists() \
                    and tuple(self.study.bounds(i)) == (rec.get("start"), rec.get("stop")):
                self.done[i] = rec

    def write(self, i: int, out: dict[str, Any]) -> dict[str, Any]:
        """Store chunk ``i``'s task output; returns its log record."""
        start, stop = self.study.bounds(i)
        rows = out["rows"]
        if len(rows) != stop - start:
            raise GpcdriveError(f"internal error: chunk {i} returned {len(rows)} rows for "
                                f"{stop - start} scenarios")
        atomic_write(self.part(i), "".join(json.dumps(r, allow_nan=True) + "\n"
                                           for r in rows))
        rec = {"chunk": i, "start": start, "stop": stop, "worker": out["worker"],
               "elapsed_s": out["elapsed_s"], "file": self.part(i).name}
        with open(self.dir / CHUNK_LOG, "a", encoding="utf-8") as fh:
            fh.write(json.dumps(rec) + "\n")
            fh.flush()
            os.fsync(fh.fileno())
        self.done[i] = rec
        return rec

    def read(self, i: int) -> list[dict[str, Any]]:
        """Rows of chunk ``i`` from its part file."""
        with open(self.part(i), encoding="utf-8") as fh:
            return [json.loads(line) for line in fh]


@dataclass
class StudyRun:
    """What :func:`run_study` did; :meth:`rows` iterates the results in scenario order."""

    study: Study
    store: ChunkStore | None
    chunks: dict[int, dict[str, Any]] = field(default_factory=dict)
    memory: dict[int, list[dict[str, Any]]] = field(default_factory=dict)
    resumed: int = 0
    reruns: int = 0
    wall_s: float = 0.0
    executor: dict[str, Any] = field(default_factory=dict)

    def rows(self) -> Iterator[dict[str, Any]]:
        """Every row, scenario 0 first (read chunk by chunk from disk when stored)."""
        for i in range(self.study.n_chunks):
            if self.store is not None:
                yield from self.store.read(i)
            else:
                yield from self.memory[i]

    def chunk_log(self) -> list[dict[str, Any]]:
        """One record per chunk (index, range, worker, elapsed_s; ``resumed`` if skipped)."""
        return [self.chunks[i] for i in sorted(self.chunks)]

    def workers(self) -> list[str]:
        """Distinct workers that computed chunks in this run."""
        return sorted({c["worker"] for c in self.chunks.values() if not c.get("resumed")})


def run_study(study: Study, executor: Executor, store: ChunkStore | None = None,
              progress: bool = False, max_in_flight: int | None = None,
              on_chunk: Callable[[int, dict[str, Any]], None] | None = None) -> StudyRun:
    """Run every chunk of ``study`` not yet in ``store`` on ``executor``.

    Parameters
    ----------
    study : Study
    executor : Executor
        Where the chunks run.
    store : ChunkStore, optional
        Stream finished chunks to disk (and skip those already there); ``None`` keeps the
        rows in memory.
    progress : bool
        tqdm bar on stderr, advanced as chunks finish.
    max_in_flight : int, optional
        Chunks submitted at a time (default ``2 * workers + 2``): bounds the memory of
        results not yet written.
    on_chunk : callable, optional
        Called with ``(index, record)`` after each chunk is stored (tests use it to
        interrupt a run).

    Returns
    -------
    StudyRun

    Examples
    --------
    >>> from gpcdrive.exec.local import LocalExecutor
    >>> st = Study("demo", _squares, None, n=5, chunk_size=2)
    >>> [r["y"] for r in run_study(st, LocalExecutor(1)).rows()]
    [0, 1, 4, 9, 16]
    """
    t0 = time.perf_counter()
    run = StudyRun(study, store, executor=executor.describe())
    done = set(store.done) if store is not None else set()
    for i in sorted(done):
        run.chunks[i] = {**store.done[i], "resumed": True}  # type: ignore[union-attr]
    run.resumed = len(done)
    pending = deque(i for i in range(study.n_chunks) if i not in done)
    cap = max_in_flight or (2 * executor.n_workers + 2)
    n_done = sum(study.bounds(i)[1] - study.bounds(i)[0] for i in done)
    bar = tqdm(total=study.n, initial=n_done, unit="scenario", disable=not progress,
               leave=False, dynamic_ncols=True)
    inflight: dict[Any, int] = {}
    restarts = 0
    try:
        while pending or inflight:
            while pending and len(inflight) < cap:
                i = pending.popleft()
                s, e = study.bounds(i)
                inflight[executor.submit(run_chunk, study.task, study.chunk_payload(i), s, e)] = i
            for fut in sorted(executor.wait_first(inflight), key=inflight.__getitem__):
                i = inflight.pop(fut)
                try:
                    out = fut.result()
                except BrokenProcessPool:
                    # a local worker died: every chunk in flight is lost with the pool
                    restarts += 1
                    if restarts > MAX_POOL_RESTARTS:
                        raise GpcdriveError(f"local workers died {restarts} times; giving "
                                            f"up (last chunk {i})") from None
                    lost = sorted([i, *inflight.values()])
                    inflight.clear()
                    executor.restart()
                    pending.extendleft(reversed(lost))
                    run.reruns += len(lost)
                    break
                rec = store.write(i, out) if store is not None else {
                    "chunk": i, "start": study.bounds(i)[0], "stop": study.bounds(i)[1],
                    "worker": out["worker"], "elapsed_s": out["elapsed_s"]}
                if store is None:
                    run.memory[i] = out["rows"]
                run.chunks[i] = rec
                bar.update(len(out["rows"]))
                if on_chunk is not None:
                    on_chunk(i, rec)
    finally:
        for fut in inflight:
            fut.cancel()
        bar.close()
    run.wall_s = time.perf_counter() - t0
    return run


def _squares(payload: Any, start: int, stop: int) -> list[dict[str, Any]]:
    """Demo task of the docstring example."""
    return [{"i": i, "y": i * i} for i in range(start, stop)]
