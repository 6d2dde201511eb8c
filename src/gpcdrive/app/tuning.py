"""'Tune from here': the robust tuner as a background job of the server.

The search (:func:`gpcdrive.studies.autotune.tune_study`: what ``gpcdrive tune`` runs, with
the effort of the ``[tune]`` section) runs in a thread of the server; its candidate
evaluations run in worker processes (a spawn-started
:class:`~concurrent.futures.ProcessPoolExecutor`, so the server keeps serving the page).
Progress is counted on the executor: every finished task (a batch of candidates, or one
re-verification) advances it. The page polls :meth:`TuneJobs.status`.
"""

from __future__ import annotations

import itertools
import multiprocessing
import os
import threading
import time
import traceback
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from typing import Any

from gpcdrive.config import Config
from gpcdrive.jsonio import jsonable
from gpcdrive.studies.autotune import tune_study, tuned_config
from gpcdrive.tuner import TuneProblem

BUDGETS: dict[str, dict[str, int] | None] = {
    # [tune] keys overridden by the budget (keys the schema does not have are ignored)
    "quick": {"samples": 256, "refine_budget": 40, "refine_starts": 2, "max_pareto": 2,
              "pi_samples": 128, "pi_refine_budget": 16, "duel_budget": 32},
    "full": None,  # the configuration's [tune] section as it is
}
"""Search budgets the page offers; ``quick`` takes seconds on two cores."""

COMPARE = ("paper_operating_point", "pi_tuned", "pi_baseline")
"""Designs the tuner verifies for comparison, shown next to the tuned one (when present)."""

BATCH = 16
"""Candidates per task of the coarse stage and refinement (the tuner's default batch)."""


class CountingExecutor(Executor):
    """An executor wrapper that counts submitted and finished tasks (for the progress bar).

    Parameters
    ----------
    inner : Executor
        Where the tasks run.

    Examples
    --------
    >>> from concurrent.futures import ThreadPoolExecutor
    >>> with ThreadPoolExecutor(1) as pool:
    ...     ex = CountingExecutor(pool)
    ...     ex.submit(abs, -2).result(), ex.done
    (2, 1)
    """

    def __init__(self, inner: Executor) -> None:
        self.inner = inner
        self.submitted = 0
        self.done = 0
        self._lock = threading.Lock()

    def _finished(self, _f: Future) -> None:
        with self._lock:
            self.done += 1

    def submit(self, fn: Any, /, *args: Any, **kwargs: Any) -> Future:
        """Submit to the inner executor and count the task."""
        with self._lock:
            self.submitted += 1
        fut = self.inner.submit(fn, *args, **kwargs)
        # count before the caller's result() returns (add_done_callback runs it on the
        # finishing thread, before waiters are woken)
        fut.add_done_callback(self._finished)
        return fut

    def shutdown(self, wait: bool = True, **kw: Any) -> None:
        """Shut the inner executor down."""
        self.inner.shutdown(wait=wait, **kw)


def tuned_overrides(c: Config, problem: TuneProblem, result: dict[str, Any]) -> dict[str, Any]:
    """The ``gpc.*`` values that make the page use the tuned design: the ``[gpc]`` section of
    :func:`gpcdrive.studies.autotune.tuned_config` (what ``gpcdrive tune`` writes to
    ``tuned.toml``), as ``{"gpc.key": value}`` (unset keys ``None``).

    Parameters
    ----------
    c : Config
        The configuration the tuner started from.
    problem : TuneProblem
    result : dict
        The tuner's result (its ``parameters``: the chosen candidate).

    Returns
    -------
    dict
    """
    tuned = tuned_config(c, problem, result["parameters"])
    return {f"gpc.{k}": v for k, v in tuned["gpc"].items() if v != c["gpc"][k]}


class TuneJobs:
    """The tuning jobs of one server: at most one runs at a time.

    Examples
    --------
    >>> jobs = TuneJobs()
    >>> jobs.status("nope")["state"]
    'unknown'
    """

    def __init__(self) -> None:
        self._jobs: dict[str, dict[str, Any]] = {}
        self._ids = itertools.count(1)
        self._lock = threading.Lock()

    def start(self, c: Config, budget: str = "quick", workers: int | None = None) -> str:
        """Start tuning from configuration ``c``; returns the job id.

        Parameters
        ----------
        c : Config
            The configuration of the page (its ``[tune]`` section, J_load set and plant).
        budget : str
            A key of :data:`BUDGETS`.
        workers : int, optional
            Worker processes (default ``tune.workers``, 0 = all cores).
        """
        if budget not in BUDGETS:
            raise ValueError(f"budget = {budget!r} is invalid: allowed one of "
                             + ", ".join(repr(b) for b in BUDGETS))
        with self._lock:
            if any(j["state"] == "running" for j in self._jobs.values()):
                raise ValueError("tune: a tuning job is already running; wait for it")
            job_id = str(next(self._ids))
            small = BUDGETS[budget] or {}
            c = c.with_overrides({f"tune.{k}": v for k, v in small.items() if k in c["tune"]})
            t = c["tune"]
            n_workers = workers or t["workers"] or os.cpu_count() or 1
            # tasks: GPC and PI searches in batches, duel refinement, re-verifications
            cands = (t["samples"] + t["refine_budget"] + t.get("pi_samples", 0)
                     + t.get("pi_refine_budget", 0) + t.get("duel_budget", 0))
            total = cands / BATCH + 2 * (6 + t["max_pareto"]) + 4
            job: dict[str, Any] = {"state": "running", "budget": budget, "log": [],
                                   "started": time.time(), "total_tasks": total,
                                   "executor": None, "result": None, "error": None,
                                   "apply": None}
            self._jobs[job_id] = job
        th = threading.Thread(target=self._run, args=(job, c, t, n_workers), daemon=True,
                              name=f"gpcdrive-tune-{job_id}")
        th.start()
        return job_id

    def _run(self, job: dict[str, Any], c: Config, t: dict[str, Any], workers: int) -> None:
        ctx = multiprocessing.get_context("spawn")
        try:
            problem = TuneProblem.from_config(c)
            with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
                ex = CountingExecutor(pool)
                job["executor"] = ex
                res = tune_study(c, problem, executor=ex, log=job["log"].append)
            keep = ("settings", "found", "verified", "reasons", "candidates_evaluated",
                    "candidates_feasible", "wall_time_s", "max_pole_magnitude_over_set",
                    "min_damping_over_set", "min_damping_all_modes_over_set",
                    "overshoot_pct", "settling_time_s", "peak_shaft_torque_Nm",
                    "S_un_peak_db", "S_yn_peak_db")
            out = {k: res.get(k) for k in keep}
            out["compare"] = {name: {k: v for k, v in res[name].items() if k != "per_case"}
                              for name in COMPARE if isinstance(res.get(name), dict)}
            job["result"] = jsonable(out)
            job["apply"] = tuned_overrides(c, problem, res)
            job["state"] = "done"
        except Exception as e:  # noqa: BLE001  (reported to the page, never swallowed)
            job["error"] = f"error: {e}" if str(e) else traceback.format_exc(limit=1)
            job["state"] = "error"
        finally:
            job["finished"] = time.time()

    def status(self, job_id: str) -> dict[str, Any]:
        """JSON status of a job: ``state`` (running, done, error, unknown), ``progress``
        (0..1), ``elapsed_s``, ``log``, and when done ``result`` and ``apply``.

        Parameters
        ----------
        job_id : str
        """
        job = self._jobs.get(job_id)
        if job is None:
            return {"state": "unknown", "error": f"error: no tuning job {job_id!r}"}
        ex = job["executor"]
        done = ex.done if ex is not None else 0
        if job["state"] == "running":
            progress = min(0.99, done / job["total_tasks"])
        else:
            progress = 1.0
        end = job.get("finished", time.time())
        return {"state": job["state"], "budget": job["budget"], "progress": progress,
                "tasks_done": done, "elapsed_s": end - job["started"],
                "log": list(job["log"]), "result": job["result"], "apply": job["apply"],
                "error": job["error"]}
