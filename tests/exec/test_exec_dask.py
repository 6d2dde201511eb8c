"""The Dask executor against a real cluster (scheduler + 2 workers on 127.0.0.1, see conftest):
results bit-identical to the local run and in the same order, the tasks ran on the cluster's
workers, and a worker killed mid-run loses no result."""

from __future__ import annotations

import json
import os
import signal
import time

from click.testing import CliRunner

import gpcdrive.config as cfg
from gpcdrive.cli.main import cli
from gpcdrive.exec import LocalExecutor, make_executor
from gpcdrive.exec.dask_client import DaskExecutor
from gpcdrive.studies.batch import run_sweep

SHORT = ["sim.t_end=0.05", "sim.steps=[[0.005, 41.0], [0.03, 40.0]]", "gpc.Np=300",
         "sim.noise_std_rad_s=0.01"]
SPEC = {"sim.J_load_ratio": [0.7, 1.0, 1.3], "plant.backlash_deg": [0.0, 2.52],
        "sim.controller": ["gpc", "pi"]}


def test_sweep_on_dask_equals_local_bit_for_bit(dask_cluster):
    base = cfg.load(overrides=SHORT)
    local = list(run_sweep(base, SPEC, LocalExecutor(1), keep_steps=True, chunk_size=2).rows())
    with make_executor(dask_cluster.address) as ex:
        assert isinstance(ex, DaskExecutor) and ex.n_workers == 2
        run = run_sweep(base, SPEC, ex, keep_steps=True, chunk_size=2)
        remote = list(run.rows())
    # == on floats is bit equality (no NaN here: every run is finite); JSON text too
    assert remote == local
    assert json.dumps(remote) == json.dumps(local)
    assert [(r["sim.J_load_ratio"], r["plant.backlash_deg"], r["sim.controller"])
            for r in remote] == [(j, b, c) for j in SPEC["sim.J_load_ratio"]
                                 for b in SPEC["plant.backlash_deg"]
                                 for c in SPEC["sim.controller"]]
    # every chunk was computed by one of the cluster's workers, none in this process
    addrs = {f"dask:{a}" for a in dask_cluster.worker_addresses()}
    log = run.chunk_log()
    assert len(log) == 6 and {c["worker"] for c in log} <= addrs
    assert run.executor["kind"] == "dask"


def test_cli_sweep_and_montecarlo_with_scheduler_print_the_same(dask_cluster):
    sets = [a for s in SHORT for a in ("--set", s)]
    grid = ["--grid", "sim.J_load_ratio=0.8,1.2", "--grid", "sim.controller=gpc,pi"]
    r_loc = CliRunner().invoke(cli, ["sweep", *sets, *grid, "--workers", "1", "--json"])
    r_dsk = CliRunner().invoke(cli, ["sweep", *sets, *grid, "--scheduler",
                                     dask_cluster.address, "--json", "--chunk-size", "1"])
    assert r_loc.exit_code == 0 and r_dsk.exit_code == 0, r_loc.output + r_dsk.output
    assert r_dsk.stdout == r_loc.stdout  # the same text, so the same floats, same order
    # [executor] scheduler in the config does the same as --scheduler
    mc = ["montecarlo", *sets, "--n", "6", "--json", "--chunk-size", "2"]
    m_loc = CliRunner().invoke(cli, [*mc, "--workers", "1"])
    m_dsk = CliRunner().invoke(cli, [*mc, "--set", f"executor.scheduler={dask_cluster.address}"])
    assert m_loc.exit_code == 0 and m_dsk.exit_code == 0, m_loc.output + m_dsk.output
    a, b = json.loads(m_loc.stdout), json.loads(m_dsk.stdout)
    assert b["run"]["executor"]["kind"] == "dask"
    assert all(w.startswith("dask:") for w in b["run"]["workers_used"])
    a.pop("run"), b.pop("run")
    assert a == b


def test_analyze_tuning_sweeps_on_dask_equal_local(dask_cluster):
    args = ["analyze", "--tune", "delta=0.4,5", "--simulate", "--json", "--set",
            "analysis.freq_points=64", "--set", "analysis.ratio_points=3"]
    loc = CliRunner().invoke(cli, args)
    dsk = CliRunner().invoke(cli, [*args, "--scheduler", dask_cluster.address])
    assert loc.exit_code == 0 and dsk.exit_code == 0, loc.output + dsk.output
    assert dsk.stdout == loc.stdout


def test_worker_killed_mid_run_loses_no_result(dask_cluster):
    base = cfg.load(overrides=SHORT)
    spec = {"sim.J_load_ratio": [0.6 + 0.01 * k for k in range(60)],
            "sim.controller": ["gpc", "pi"]}
    with LocalExecutor(2) as ex:
        reference = list(run_sweep(base, spec, ex, chunk_size=8).rows())
    killed: dict[str, object] = {}

    def kill_a_busy_worker(i, rec):
        if killed:
            return
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:  # a worker with a task in flight
            busy = [w for w, keys in ex.client.processing().items() if keys]
            if busy:
                pid = dask_cluster.worker_pid(busy[0])
                os.kill(pid, signal.SIGKILL)
                killed.update(address=busy[0], pid=pid, after_chunk=i)
                return
            time.sleep(0.01)

    with DaskExecutor(dask_cluster.address) as ex:
        # the study runs through run_sweep's Study; the callback fires after each stored chunk
        from gpcdrive.exec import run_study
        from gpcdrive.studies.batch import sweep_study

        st = sweep_study(base, spec, chunk_size=8)
        run = run_study(st, ex, on_chunk=kill_a_busy_worker, max_in_flight=6)
        rows = list(run.rows())
    assert killed, "no worker was busy: the kill did not happen"
    assert rows == reference  # nothing lost, nothing changed, same order
    assert len(run.chunk_log()) == st.n_chunks == 15
    # the chunks after the kill ran on the surviving worker
    survivors = {f"dask:{a}" for a in dask_cluster.worker_addresses()}
    assert f"dask:{killed['address']}" not in survivors
    late = [c for c in run.chunk_log() if c["worker"] in survivors]
    assert late


def _untimed(x):
    """The tune JSON without its wall-clock figures."""
    if isinstance(x, dict):
        return {k: _untimed(v) for k, v in x.items()
                if not (k.endswith("_s") and "time" in k) and k != "candidates_per_s"}
    if isinstance(x, list):
        return [_untimed(v) for v in x]
    return x


def test_tune_with_scheduler_finds_what_the_local_run_finds(dask_cluster):
    small = ["--set", "tune.samples=4", "--set", "tune.refine_budget=0", "--set",
             "tune.pi_samples=4", "--set", "tune.pi_refine_budget=0", "--set",
             "tune.duel_budget=0", "--set", "tune.max_pareto=1", "--set",
             "analysis.ratio_points=3", "--json"]
    loc = CliRunner().invoke(cli, ["tune", *small, "--workers", "1"])
    dsk = CliRunner().invoke(cli, ["tune", *small, "--scheduler", dask_cluster.address])
    assert loc.exit_code == dsk.exit_code and loc.exit_code in (0, 1), loc.output + dsk.output
    assert _untimed(json.loads(dsk.stdout)) == _untimed(json.loads(loc.stdout))
