"""Executors side by side: scenarios/s on 1 and 2 local workers and on a Dask cluster.

``python benchmarks/bench_exec.py [--quick] [--compare-src DIR]`` measures, in one run on this
machine:

* the single-run kernel rate (control steps/s of ``run_two_mass`` alone on single runs of
  an even sample of the batch's own 1 s scenarios, median of 3 passes) — the ceiling a
  batch can reach per core — measured right before and after each batch, and the kernel's
  share of the worker cores' wall time (the kernel calls timed inside the workers during the
  batch: immune to the machine's changing speed); every executor's processes are warmed up
  first (kernels compiled or loaded: a one-time cost per process, not per scenario);
* a sweep of 1 s scenarios (J_load ratio × backlash × seed) on ``LocalExecutor(1)``,
  ``LocalExecutor(2)`` and a Dask cluster of 2 single-thread workers on 127.0.0.1 (a real
  ``dask scheduler`` and two ``dask worker`` processes, started here): scenarios/s, control
  steps/s, and the kernel-rate fraction per core (batch steps/s per worker / kernel rate);
* the per-task overhead: no-op chunks (``run_chunk`` of an empty task) through each executor,
  sequentially (latency) and 2·workers in flight (throughput);
* where the time of one scenario goes (profile of the set-up: validation, design lookup,
  packing, the linear verdict, metrics);
* Monte-Carlo scenarios/s on the local executor (the default [sim] run of the preset) and a
  projection of a 10⁶-scenario Monte-Carlo on a 100-core Dask cluster, assumptions stated;
* with ``--compare-src DIR``: the kernel's share of in-process sweep, Monte-Carlo and PI sweep
  chunks of another source tree and of this one, alternating in fresh processes
  (``_chunk_share.py``): before and after, side by side in the same run.
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import json
import os
import pstats
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _common import write

import gpcdrive.config as cfg
from gpcdrive.exec import LocalExecutor, Study, auto_chunk_size, run_study
from gpcdrive.exec.chunked import run_chunk
from gpcdrive.studies.batch import (
    batch_task,
    cached_design,
    estimate_scenario_s,
    scenario_metrics,
    sweep_study,
    warm_up,
)
from gpcdrive.studies.montecarlo import mc_task, montecarlo_study

RUN = ["sim.t_end=1.0", "sim.steps=[[0.01, 50.0], [0.5, 40.0]]", "sim.noise_std_rad_s=0.01"]


def _noop(payload, start, stop):
    return [{"i": i} for i in range(start, stop)]


WORKER_ENV = {"DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED": "False"}
"""Dask workers for compute: without the worker's statistical profiler (it samples every
thread's stack every 10 ms, a few % of a busy worker's CPU; docs/scale-out.md)."""


def start_cluster(tmp: Path, n_workers: int = 2, worker_env: dict | None = None):
    exe = shutil.which("dask") or str(Path(sys.executable).parent / "dask")
    sched = tmp / "scheduler.json"
    kw = dict(stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    procs = [subprocess.Popen([exe, "scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--no-dashboard", "--scheduler-file", str(sched)], **kw)]
    t0 = time.monotonic()
    while not sched.exists():
        if time.monotonic() - t0 > 60:
            raise RuntimeError("dask scheduler did not start")
        time.sleep(0.2)
    time.sleep(0.2)
    addr = json.loads(sched.read_text())["address"]
    env = {**os.environ, **(WORKER_ENV if worker_env is None else worker_env)}
    for _ in range(n_workers):
        procs.append(subprocess.Popen([exe, "worker", addr, "--nthreads", "1", "--no-nanny",
                                       "--no-dashboard", "--host", "127.0.0.1"], env=env,
                                      **kw))
    return addr, procs


def stop_cluster(procs) -> None:
    for p in procs:
        try:
            os.killpg(p.pid, signal.SIGTERM)
        except ProcessLookupError:
            pass
    for p in procs:
        try:
            p.wait(timeout=5)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)


def kernel_rate(base: cfg.Config, spec: dict, repeat: int, n_sample: int = 24) -> float:
    """Control steps/s of the kernel alone, on single runs of the batch's own scenarios: an
    even sample of ``n_sample`` grid points, packed outside the timing, each run once per
    pass (one scenario after another, as single runs come: running the same one again and
    again trains the branch predictor, ~6 % faster); the median of ``repeat`` passes."""
    from gpcdrive.sim.simulate import pack_two_mass  # noqa: PLC0415
    from gpcdrive.studies.batch import grid_point, scenario_config  # noqa: PLC0415

    n = 1
    for v in spec.values():
        n *= len(v)
    runs = []
    for i in np.linspace(0, n - 1, n_sample).round().astype(int):
        c = scenario_config(base.data, grid_point(spec, int(i)))
        runs.append(pack_two_mass(c.mechanics(), c.controller(cached_design(c)),
                                  c.scenario()))
    runs[0].run()
    rates = []
    for _ in range(repeat):
        secs = sum(_timed(r.run) for r in runs)
        rates.append(sum(r.n_steps for r in runs) / secs)
    return float(np.median(rates))


def cpu_s(pids) -> float:
    """CPU time (user + system, s) the processes ``pids`` and their children have used so
    far (/proc)."""
    tick = os.sysconf("SC_CLK_TCK")
    total = 0.0
    todo, seen = list(pids), set()
    while todo:
        pid = todo.pop()
        if pid in seen:
            continue
        seen.add(pid)
        for task in Path(f"/proc/{pid}/task").glob("*/children"):
            try:
                todo.extend(int(c) for c in task.read_text().split())
            except OSError:
                pass
    for pid in seen:
        try:
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        total += (int(fields[11]) + int(fields[12])) / tick  # utime, stime
    return total


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def sweep_spec(n: int) -> dict:
    n_seed = max(1, n // (10 * 4))
    return {"sim.J_load_ratio": [float(x) for x in np.linspace(0.7, 1.3, 10)],
            "plant.backlash_deg": [0.0, 1.0, 2.52, 5.0], "sim.seed": list(range(n_seed))}


def timed_batch_task(payload, start, stop):
    """``batch_task`` with the kernel calls timed inside the worker that runs it: each row
    gets ``_kernel_s``, the time its scenario spent in ``run_two_mass`` (in that process, at
    that moment: a machine whose speed varies cannot bias it)."""
    from gpcdrive.sim import kernels as sk  # noqa: PLC0415

    kernel, spent, cpu = sk.run_two_mass, [], []

    def timed(*a):
        t, c = time.perf_counter(), time.thread_time()
        kernel(*a)
        cpu.append(time.thread_time() - c)
        spent.append(time.perf_counter() - t)

    sk.run_two_mass = timed
    try:
        rows = batch_task(payload, start, stop)
    finally:
        sk.run_two_mass = kernel
    for r, k, c in zip(rows, spent, cpu, strict=True):
        r["_kernel_s"] = k
        r["_kernel_cpu_s"] = c
    return rows


def batch(base, spec, ex, label: str, workers: int, worker_pids=None) -> dict:
    """One timed sweep on ``ex`` (``batch_task`` with the kernel timed in the workers);
    ``worker_pids()`` (optional) gives the worker processes, whose CPU time during the batch
    is measured."""
    warm_up(base)  # kernels loaded in this process (a local pool forks after it)
    st = dataclasses.replace(sweep_study(base, spec), task=timed_batch_task)
    pids = [os.getpid()] if worker_pids is None else None
    if worker_pids is not None:  # start the workers before the timing
        one = dataclasses.replace(sweep_study(base, {k: v[:1] for k, v in spec.items()}),
                                  task=timed_batch_task)
        sum(1 for _ in run_study(one, ex).rows())
        pids = worker_pids()
    cpu0 = cpu_s(pids)
    t0 = time.perf_counter()
    run = run_study(st, ex)
    kern, kern_cpu = [], []
    for r in run.rows():
        kern.append(r["_kernel_s"])
        kern_cpu.append(r["_kernel_cpu_s"])
    wall = time.perf_counter() - t0
    cpu = cpu_s(pids) - cpu0
    n = len(kern)
    steps = 3001 * n
    return {"executor": label, "workers": workers, "scenarios": n, "wall_s": wall,
            "scenarios_per_s": n / wall, "control_steps_per_s": steps / wall,
            "worker_cpu_s": cpu, "control_steps_per_worker_cpu_s": steps / cpu,
            "kernel_s_in_workers": float(sum(kern)),
            "kernel_share_of_worker_wall": float(sum(kern)) / (workers * wall),
            "kernel_cpu_s_in_workers": float(sum(kern_cpu)),
            "kernel_share_of_worker_cpu": float(sum(kern_cpu)) / cpu,
            "chunk_size": run.study.chunk_size, "chunks": run.study.n_chunks,
            "task_time_mean_s": float(np.mean([c["elapsed_s"] for c in run.chunk_log()]))}


def inline_kernel_share(fn) -> dict:
    """Wall time of ``fn()`` in this process and the share of it spent in the two-mass kernel
    (the kernel calls timed inside the very run: the load-independent kernel-rate fraction)."""
    from gpcdrive.sim import kernels as sk  # noqa: PLC0415

    kernel, spent = sk.run_two_mass, [0.0]

    def timed(*a):
        t = time.perf_counter()
        kernel(*a)
        spent[0] += time.perf_counter() - t

    sk.run_two_mass = timed
    try:
        t0 = time.perf_counter()
        fn()
        wall = time.perf_counter() - t0
    finally:
        sk.run_two_mass = kernel
    return {"wall_s": wall, "kernel_s": spent[0], "kernel_share_of_wall": spent[0] / wall}


def task_overhead(ex, n_tasks: int) -> dict:
    st = Study("noop", _noop, None, n=n_tasks, chunk_size=1)
    t0 = time.perf_counter()
    for i in range(min(n_tasks, 50)):  # latency: one at a time
        ex.submit(run_chunk, _noop, None, i, i + 1).result()
    lat = (time.perf_counter() - t0) / min(n_tasks, 50)
    t0 = time.perf_counter()
    run_study(st, ex)
    thr = (time.perf_counter() - t0) / n_tasks
    return {"latency_per_task_s": lat, "wall_per_task_s": thr,
            "cost_per_task_s": thr * ex.n_workers}


def side_by_side(other_src: str, n: int, rounds: int) -> list[dict]:
    """``_chunk_share.py`` in fresh processes, alternating the tree ``other_src`` and this
    one, ``rounds`` times each (the same machine moments for both)."""
    here = str(Path(__file__).resolve().parent)
    this_src = str(Path(__file__).resolve().parents[1] / "src")
    out = []
    for _ in range(rounds):
        for tree, src in (("other", other_src), ("this", this_src)):
            env = {**os.environ, "PYTHONPATH": src}
            r = subprocess.run([sys.executable, str(Path(here) / "_chunk_share.py"), str(n)],
                               env=env, cwd=tempfile.gettempdir(), capture_output=True,
                               text=True, check=True)
            out.append({"tree": tree, **json.loads(r.stdout.strip().splitlines()[-1])})
    return out


def setup_profile(fn, top: tuple[str, str]) -> dict:
    """Share of the time of ``fn()`` (many scenarios, 1 process) in the kernel vs set-up,
    verdict and metrics; ``top`` is the profiled entry (file, function)."""
    pr = cProfile.Profile()
    t0 = time.perf_counter()
    pr.enable()
    fn()
    pr.disable()
    total = time.perf_counter() - t0
    st = pstats.Stats(pr)
    cum = {}
    for (file, _, name), (_, _, _, ct, _) in st.stats.items():
        cum[(Path(file).name, name)] = cum.get((Path(file).name, name), 0.0) + ct
    parts = {"kernel run_two_mass": [("kernels.py", "run_two_mass")],
             "linear verdict (poles)": [("linear.py", "linear_max_pole_magnitude")],
             "metrics (raw figures, dicts)": [("metrics.py", "raw_stats"),
                                              ("metrics.py", "metrics_from_stats")],
             "packing (controller, mechanics)": [("simulate.py", "pack_two_mass")],
             "GPC design (cache misses)": [("gpc.py", "design_gpc")],
             "scenario objects (validation, Scenario, mechanics)": [
                 ("batch.py", "scenario_config"), ("config.py", "scenario"),
                 ("config.py", "mechanics"), ("montecarlo.py", "run")]}
    prof_total = cum.get(top, total)
    return {k: sum(cum.get(e, 0.0) for e in v) / prof_total for k, v in parts.items()}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--worker-profiler", action="store_true",
                    help="keep the Dask workers' statistical profiler on (Dask's default)")
    ap.add_argument("--compare-src", default=None, metavar="DIR",
                    help="also measure the in-process chunks of another source tree (e.g. "
                         "`git archive REV src | tar -x -C /tmp/old`, DIR=/tmp/old/src), "
                         "alternating with this one: before/after side by side")
    ap.add_argument("--compare-label", default="before", help="label of --compare-src")
    args = ap.parse_args()
    worker_env = {} if args.worker_profiler else WORKER_ENV
    n = 160 if args.quick else 2400
    base = cfg.load(overrides=RUN)
    spec = sweep_spec(n)
    reps = 3
    rates = []  # the kernel alone, measured right before and after each batch (mean)
    rows, over = [], {}

    def bracket(run_batch):
        before = kernel_rate(base, spec, reps)
        r = run_batch()
        rates.append(0.5 * (before + kernel_rate(base, spec, reps)))
        rows.append(r)

    for w in (1, 2):
        with LocalExecutor(w) as ex:
            bracket(lambda ex=ex, w=w: batch(
                base, spec, ex, f"local, {w} worker{'s' if w > 1 else ''}"
                + (" (in this process)" if w == 1 else " (fork pool)"), w,
                worker_pids=ex.worker_pids if w > 1 else None))
            over[f"local {w}"] = task_overhead(ex, 100 if args.quick else 300)
    dask_ok = True
    try:
        from gpcdrive.exec.dask_client import DaskExecutor  # noqa: PLC0415

        for nw in (1, 2):
            with tempfile.TemporaryDirectory() as tmp:
                addr, procs = start_cluster(Path(tmp), nw, worker_env)
                try:
                    with DaskExecutor(addr) as ex:
                        ex.client.wait_for_workers(nw, timeout=60)
                        ex.client.run(warm_up, base)  # kernels loaded in each worker once
                        label = (f"dask, {nw} worker{'s' if nw > 1 else ''} (127.0.0.1; "
                                 f"scheduler and client on the same 2 cores)")
                        bracket(lambda ex=ex, label=label, nw=nw, procs=procs: batch(
                            base, spec, ex, label, nw,
                            worker_pids=lambda procs=procs: [p.pid for p in procs[1:]]))
                        if nw == 2:
                            over["dask 2"] = task_overhead(ex, 100 if args.quick else 300)
                finally:
                    stop_cluster(procs)
    except (ImportError, RuntimeError) as e:
        dask_ok = False
        print(f"dask skipped: {e}", file=sys.stderr)
    rate = float(np.median(rates))
    for r, rt in zip(rows, rates, strict=True):
        r["kernel_rate_steps_per_s"] = rt
        r["kernel_rate_fraction_per_core"] = r["control_steps_per_s"] / r["workers"] / rt
        r["kernel_rate_fraction_per_worker_cpu_s"] = r["control_steps_per_worker_cpu_s"] / rt
        r["overhead_fraction_per_task"] = (
            over["dask 2" if r["executor"].startswith("dask") else f"local {r['workers']}"]
            ["cost_per_task_s"] / max(r["task_time_mean_s"], 1e-12))  # dask: 2-worker cost
    n_prof = 60 if args.quick else 200
    scenario_metrics(base.data, {"plant.backlash_deg": 1.0}, False)
    mc_prof = montecarlo_study(base, n=2 * n_prof, chunk_size=n_prof)
    mc_task(mc_prof.payload, 0, 2)
    # the kernel's share of one process's wall time, unprofiled: a sweep chunk over
    # backlash, noise and seed (one linear loop) and a Monte-Carlo chunk (every plant new;
    # scenarios the profile below does not run, so no verdict comes from a cache)
    n_in = 400 if args.quick else 2000
    in_spec = {"plant.backlash_deg": [0.0, 1.0, 2.52, 5.0], "sim.noise_std_rad_s": [0.0, 0.01],
               "sim.seed": list(range(max(1, n_in // 8)))}
    in_payload = {"base": base.data, "grid": in_spec, "keep_steps": False}
    pi_base = base.with_overrides({"sim.controller": "pi"})
    warm_up(pi_base)
    pi_spec = {"plant.backlash_deg": [0.0, 1.0, 2.52, 5.0], "sim.J_load_ratio": [0.7, 1.3],
               "sim.seed": list(range(max(1, n_in // 16)))}
    pi_payload = {"base": pi_base.data, "grid": pi_spec, "keep_steps": False}
    batch_task(pi_payload, 0, 2)
    n_pi = n_in // 2
    inline = {"sweep chunk (backlash × noise × seed)": inline_kernel_share(
                  lambda: batch_task(in_payload, 0, n_in)),
              "Monte-Carlo chunk (every plant new)": inline_kernel_share(
                  lambda: mc_task(mc_prof.payload, n_prof, 2 * n_prof)),
              "PI sweep chunk (backlash × J_load × seed)": inline_kernel_share(
                  lambda: batch_task(pi_payload, 0, n_pi))}
    for k, n_k in zip(inline, (n_in, n_prof, n_pi), strict=True):
        inline[k]["scenarios"] = n_k
    prof = {"sweep over backlash (one linear loop)": setup_profile(
                lambda: [scenario_metrics(base.data, {"plant.backlash_deg": 1e-3 * i}, False)
                         for i in range(n_prof)], ("batch.py", "scenario_metrics")),
            "Monte-Carlo (every plant new)": setup_profile(
                lambda: mc_task(mc_prof.payload, 0, n_prof), ("montecarlo.py", "mc_task"))}
    # Monte-Carlo on the preset's own run (Fig. 7 scenario), 2 local workers
    mc_n = 40 if args.quick else 120
    mc_cfg = cfg.load()
    st = montecarlo_study(mc_cfg, n=mc_n)
    warm_up(mc_cfg)
    with LocalExecutor(2) as ex:
        t0 = time.perf_counter()
        sum(1 for _ in run_study(st, ex).rows())
        mc_wall = time.perf_counter() - t0
    mc_core_s = mc_wall * 2 / mc_n  # core-seconds per scenario
    d_over = over.get("dask 2", over["local 2"])["cost_per_task_s"]
    cores, n_mc = 100, 10**6
    chunk = auto_chunk_size(n_mc, estimate_scenario_s(mc_cfg))  # what a 10^6 run would use
    tasks = -(-n_mc // chunk)
    proj = n_mc * mc_core_s / cores + tasks * d_over / cores
    projection = {
        "scenarios": n_mc, "cores": cores, "core_s_per_scenario": mc_core_s,
        "chunk_size": chunk, "tasks": tasks, "per_task_overhead_s": d_over,
        "projected_wall_s": proj, "projected_wall_h": proj / 3600,
        "assumptions": [
            "100 cores as fast as one core of this machine under the same load, one "
            "single-thread Dask worker per core (the per-scenario cost below is measured "
            "with 2 workers on a 2-core machine shared with other jobs: conservative)",
            f"per-scenario cost measured here on 2 local workers ({mc_core_s * 1e3:.1f} "
            "core-ms, the preset's 2 s Fig. 7 run with drawn plants)",
            "per-task overhead as measured on the loopback Dask cluster (a LAN adds about a "
            "millisecond per task, negligible at 2 s tasks)",
            "the client streams about 0.5 kB per scenario to disk (0.5 GB in total) and the "
            "scheduler handles the task count easily (Dask: ~1 ms per task)",
            "no stragglers or lost workers (a lost worker's chunks are rerun: + one chunk "
            "time each)"]}
    side = side_by_side(args.compare_src, 400 if args.quick else 2000,
                        2 if args.quick else 3) if args.compare_src else []
    out = {"side_by_side": {"label": args.compare_label, "src": args.compare_src,
                            "rounds": side}, "kernel_rate_steps_per_s": rate,
           "batch": rows, "task_overhead": over,
           "setup_profile_fraction": prof, "montecarlo": {
               "scenarios": mc_n, "wall_s": mc_wall, "scenarios_per_s": mc_n / mc_wall,
               "chunk_size": st.chunk_size}, "projection_1e6_on_100_cores": projection,
           "dask_measured": dask_ok, "inline_kernel_share": inline}
    tables = [
        ("Batch of 1 s scenarios (GPC, backlash 0-5°, noise)",
         ["executor", "scenarios", "chunk", "wall [s]", "scenarios/s", "control steps/s",
          "kernel share of the workers' wall time", "kernel share of the workers' CPU time",
          "kernel alone [steps/s]",
          "kernel-rate fraction per core (wall)", "kernel-rate fraction per worker CPU-second",
          "task overhead / task time"],
         [[r["executor"], r["scenarios"], r["chunk_size"], r["wall_s"], r["scenarios_per_s"],
           r["control_steps_per_s"], r["kernel_share_of_worker_wall"],
           r["kernel_share_of_worker_cpu"],
           r["kernel_rate_steps_per_s"], r["kernel_rate_fraction_per_core"],
           r["kernel_rate_fraction_per_worker_cpu_s"], r["overhead_fraction_per_task"]]
          for r in rows]),
        ("Kernel share of one process's wall time (unprofiled, kernel calls timed inside "
         "the run: the load-independent kernel-rate fraction per core)",
         ["chunk", "scenarios", "wall [s]", "kernel [s]", "kernel share"],
         [[k, v["scenarios"], v["wall_s"], v["kernel_s"], v["kernel_share_of_wall"]]
          for k, v in inline.items()]),
        *([(f"Side by side: kernel share of in-process chunks, {args.compare_label} "
            f"({args.compare_src}) and this tree, alternating rounds",
            ["round", "tree", "sweep chunk", "Monte-Carlo chunk", "PI sweep chunk"],
            [[i // 2 + 1, r["tree"], r["sweep"], r["montecarlo"], r["pi_sweep"]]
             for i, r in enumerate(side)])] if side else []),
        ("Single-run kernel rate (ceiling per core, median of the runs above)",
         ["control steps/s"], [[rate]]),
        ("Per-task overhead (no-op chunk)", ["executor", "latency [ms]", "wall per task [ms]",
                                             "cost per task [core-ms]"],
         [[k, v["latency_per_task_s"] * 1e3, v["wall_per_task_s"] * 1e3,
           v["cost_per_task_s"] * 1e3] for k, v in over.items()]),
        ("Where one scenario's time goes (1 process, profiled)",
         ["part", *prof], [[k, *(p[k] for p in prof.values())]
                           for k in next(iter(prof.values()))]),
        ("Projection: 10^6-scenario Monte-Carlo on 100 cores",
         ["core-s / scenario", "chunk", "tasks", "task overhead [ms]", "projected wall [h]"],
         [[mc_core_s, chunk, tasks, d_over * 1e3, proj / 3600]]),
    ]
    write("exec", out, tables)
    print("assumptions: " + "; ".join(projection["assumptions"]))


if __name__ == "__main__":
    main()
