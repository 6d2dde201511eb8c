"""Local executor and chunked studies: chunking never changes results, resume skips finished
chunks, a worker that dies has its chunk rerun, workers die with their parent."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import gpcdrive.config as cfg
from gpcdrive.errors import ConfigError
from gpcdrive.exec import ChunkStore, LocalExecutor, Study, auto_chunk_size, run_study
from gpcdrive.studies.batch import grid, grid_point, run_batch, run_sweep, sweep_study

SHORT = ["sim.t_end=0.05", "sim.steps=[[0.005, 41.0], [0.03, 40.0]]", "gpc.Np=300"]
SPEC = {"sim.J_load_ratio": [0.8, 1.0, 1.2], "plant.backlash_deg": [0.0, 1.0, 2.52]}


def test_grid_point_is_the_grid_by_index():
    spec = {"a": [1, 2, 3], "b": ["x", "y"], "c": [0.5, 1.5]}
    g = grid(spec)
    assert [grid_point(spec, i) for i in range(len(g))] == g  # itertools.product order


def test_chunk_size_never_changes_the_rows():
    base = cfg.load(overrides=SHORT)
    ex = LocalExecutor(1)
    a = list(run_sweep(base, SPEC, ex, chunk_size=1).rows())
    b = list(run_sweep(base, SPEC, ex, chunk_size=4).rows())
    c = run_batch(base, grid(SPEC), workers=2, progress=False, keep_steps=False)
    assert a == b == c and len(a) == 9


def test_resume_skips_finished_chunks(tmp_path):
    base = cfg.load(overrides=SHORT)
    st = sweep_study(base, SPEC, chunk_size=2)  # 5 chunks
    full = list(run_study(st, LocalExecutor(1)).rows())

    class Stop(Exception):
        pass

    def interrupt(i, rec):
        if i == 1:
            raise Stop

    with pytest.raises(Stop):
        run_study(st, LocalExecutor(1), store=ChunkStore(tmp_path, st), on_chunk=interrupt)
    assert sorted(p.name for p in tmp_path.glob("part-*")) == ["part-000000.jsonl",
                                                               "part-000001.jsonl"]
    computed = []
    run = run_study(st, LocalExecutor(1), store=ChunkStore(tmp_path, st),
                    on_chunk=lambda i, rec: computed.append(i))
    assert run.resumed == 2 and computed == [2, 3, 4]
    assert list(run.rows()) == full  # resumed rows are bit-identical (JSON float round trip)
    # another study in the same directory starts afresh instead of mixing rows
    st2 = sweep_study(base, {"sim.J_load_ratio": [0.9]}, chunk_size=2)
    run2 = run_study(st2, LocalExecutor(1), store=ChunkStore(tmp_path, st2))
    assert run2.resumed == 0 and len(list(run2.rows())) == 1
    assert not (tmp_path / "part-000004.jsonl").exists()


def _die_once(payload, start, stop):
    """A task whose worker process dies (SIGKILL) the first time it runs chunk 2."""
    marker = Path(payload) / "died"
    if start == 4 and not marker.exists():
        marker.write_text(str(os.getpid()))
        os.kill(os.getpid(), signal.SIGKILL)
    return [{"i": i, "pid_free": i * i} for i in range(start, stop)]


def test_dead_local_worker_has_its_chunk_rerun(tmp_path):
    st = Study("die", _die_once, str(tmp_path), n=12, chunk_size=2)
    with LocalExecutor(2) as ex:
        run = run_study(st, ex)
    assert (tmp_path / "died").exists()  # the worker really died
    assert [r["i"] for r in run.rows()] == list(range(12))
    assert run.reruns >= 1


def _children(pid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(d.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_sigkilled_sweep_parent_takes_its_workers_with_it(tmp_path):
    # a sweep long enough to be mid-run when killed (it is killed, so its length costs no
    # test time): 2 workers, 200 runs of 20 s (a 2 s run takes ~1 ms of kernel time: a short
    # sweep can finish before its workers are seen)
    cmd = [sys.executable, "-c", "from gpcdrive.cli.main import main; main()", "sweep",
           "--workers", "2", "--quiet",
           "--set", "sim.t_end=20.0", "--set", "sim.steps=[[0.02, 50.0], [10.02, 40.0]]",
           "--grid",
           "sim.J_load_ratio=" + ",".join(f"{0.8 + 0.002 * k:.3f}" for k in range(200))]
    err = open(tmp_path / "stderr.txt", "wb")
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err, start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        kids: list[int] = []
        while time.monotonic() < deadline and len(kids) < 2 and p.poll() is None:
            kids = _children(p.pid)
            time.sleep(0.02)
        assert len(kids) >= 2, ("the sweep did not start its workers: "
                                + (tmp_path / "stderr.txt").read_text())
        os.kill(p.pid, signal.SIGKILL)
        p.wait(timeout=10)
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline and any(_alive(k) for k in kids):
            time.sleep(0.05)
        assert not any(_alive(k) for k in kids), "workers outlived their parent"
    finally:
        try:
            os.killpg(p.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def test_auto_chunk_size_keeps_tasks_long_and_many():
    # about TARGET_TASK_S = 2 s of work per task, >= 8 chunks, <= 4096 scenarios
    assert auto_chunk_size(10**6, 1e-3) == 2000
    assert auto_chunk_size(16, 1e-3) == 2
    assert auto_chunk_size(10**7, 1e-4) == 4096
    assert auto_chunk_size(10, 60.0) == 1


def test_study_rejects_bad_sizes():
    with pytest.raises(ConfigError, match="--chunk-size"):
        Study("x", _die_once, None, n=3, chunk_size=0)


def test_parts_are_json_lines_with_exact_floats(tmp_path):
    base = cfg.load(overrides=SHORT)
    st = sweep_study(base, {"sim.J_load_ratio": [0.8, 1.1]}, chunk_size=1)
    run = run_study(st, LocalExecutor(1), store=ChunkStore(tmp_path, st))
    man = json.loads((tmp_path / "manifest.json").read_text())
    assert man["study_key"] == st.key() and man["n_chunks"] == 2
    first = json.loads((tmp_path / "part-000000.jsonl").read_text().splitlines()[0])
    assert first == next(run.rows())


def test_linear_verdict_is_reused_only_for_the_same_loop():
    from gpcdrive.sim.linear import linear_loop, linear_max_pole_magnitude

    base = cfg.load(overrides=SHORT)
    d = base.design(warn_unstable=False)
    sc = base.scenario()
    p = base.plant()
    first = linear_max_pole_magnitude(p, d, sc)
    rst, model = linear_loop(p, d, sc)
    assert first == rst.max_pole_magnitude(model)  # the cached value is the computed one
    assert linear_max_pole_magnitude(p, d, sc) == first
    heavier = p.with_load_ratio(0.55)
    rst, model = linear_loop(heavier, d, sc)
    assert linear_max_pole_magnitude(heavier, d, sc) == rst.max_pole_magnitude(model) > 1.0
    other = base.with_overrides({"gpc.Np": 200}).design(warn_unstable=False)
    assert linear_max_pole_magnitude(p, other, sc) == pytest.approx(1.000056, abs=1e-6)


def test_a_million_point_grid_is_never_expanded():
    import pickle

    from cli_assert import assert_bad_input
    from click.testing import CliRunner

    from gpcdrive.cli.main import cli

    base = cfg.load(overrides=SHORT)
    spec = {"sim.J_load_ratio": [0.5 + k * 1e-3 for k in range(1000)],
            "plant.backlash_deg": [k * 1e-3 for k in range(1000)]}
    t0 = time.perf_counter()
    st = sweep_study(base, spec)
    assert st.n == 10**6 and time.perf_counter() - t0 < 5.0  # no 10^6 dicts built
    # a task carries the grid spec (2000 values), not a million override dicts
    assert len(pickle.dumps(st.chunk_payload(st.n_chunks - 1))) < 200_000
    assert grid_point(spec, st.n - 1) == {"sim.J_load_ratio": spec["sim.J_load_ratio"][-1],
                                          "plant.backlash_deg": spec["plant.backlash_deg"][-1]}
    # without --out such a sweep would have to be held in memory: refused, naming --out
    args = ["sweep", *[a for s in SHORT for a in ("--set", s)],
            "--grid", "sim.J_load_ratio=" + ",".join(map(str, spec["sim.J_load_ratio"])),
            "--grid", "plant.backlash_deg=" + ",".join(map(str, spec["plant.backlash_deg"]))]
    assert_bad_input(CliRunner().invoke(cli, args), "--out")


def test_cli_sweep_out_streams_and_resumes(tmp_path):
    from click.testing import CliRunner

    from gpcdrive.cli.main import cli

    args = ["sweep", *[a for s in SHORT for a in ("--set", s)], "--grid",
            "sim.J_load_ratio=0.8,0.9,1.0,1.1", "--workers", "1", "--chunk-size", "1",
            "--out", str(tmp_path)]
    r1 = CliRunner().invoke(cli, args)
    assert r1.exit_code == 0, r1.output
    csv1 = (tmp_path / "sweep.csv").read_text()
    assert len(csv1.splitlines()) == 5 and len(list((tmp_path / "parts").glob("part-*"))) == 4
    (tmp_path / "parts" / "part-000002.jsonl").unlink()  # as if killed before chunk 2
    r2 = CliRunner().invoke(cli, args)
    assert r2.exit_code == 0 and "resumed: 3 of 4 chunks" in r2.stdout, r2.output
    assert (tmp_path / "sweep.csv").read_text() == csv1
