"""Issue #11 §5.3, §5.8 (umask): a command's output set is replaced as a whole or not at all.

Covers :func:`gpcdrive.fileio.output_set` directly (commit, failure, recovery after a kill,
the directory lock, modes) and through the commands: ``codegen`` with ``gpc.c`` a directory,
``simulate`` with ``sim.png`` a directory, a SIGKILLed ``simulate --npz`` and two concurrent
``simulate`` runs into one ``--out``.
"""

import errno
import os
import signal
import stat
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from gpcdrive import fileio
from gpcdrive.cli.main import cli

GPCDRIVE = [sys.executable, "-c", "from gpcdrive.cli.main import main; main()"]
SHORT = ["--set", "sim.t_end=0.1", "--set", "sim.steps=[[0.01, 41.0]]"]


def _umask() -> int:
    m = os.umask(0)
    os.umask(m)
    return m


def _hidden(d: Path) -> list[str]:
    return [p.name for p in d.iterdir() if p.name.startswith(".")]


# ---- the mechanism ------------------------------------------------------------------------

def test_commit_replaces_the_set_and_removes_stale_members(tmp_path):
    with fileio.output_set(tmp_path, ["a", "b", "c"]) as w:
        w.write("a", "1")
        w.write("b", b"2")
        w.write("c", "3")
        assert not (tmp_path / "a").exists()  # nothing visible before the commit
    with fileio.output_set(tmp_path, ["a", "b", "c"]) as w:
        w.write("a", "new a")
        w.write("b", "new b")
    assert (tmp_path / "a").read_text() == "new a" and (tmp_path / "b").read_text() == "new b"
    assert not (tmp_path / "c").exists()  # a stale member of the set does not stay beside
    assert _hidden(tmp_path) == []


def test_failure_leaves_the_old_set_and_no_temp(tmp_path):
    with fileio.output_set(tmp_path, ["a", "b"]) as w:
        w.write("a", "old a")
        w.write("b", "old b")
    with pytest.raises(RuntimeError), fileio.output_set(tmp_path, ["a", "b"]) as w:
        w.write("a", "new a")
        raise RuntimeError("figure failed")
    assert (tmp_path / "a").read_text() == "old a" and (tmp_path / "b").read_text() == "old b"
    assert _hidden(tmp_path) == []


def test_recover_rolls_a_committed_staging_folder_forward_and_drops_others(tmp_path):
    (tmp_path / "a").write_text("old a")
    (tmp_path / "b").write_text("old b")
    # a run killed after writing its manifest, during the renames: a already moved
    done = tmp_path / (fileio.STAGING_PREFIX + "killed1")
    done.mkdir()
    (done / "b").write_text("new b")
    (tmp_path / "a").write_text("new a")
    (done / ".commit.json").write_text('{"place": ["a", "b"], "remove": []}')
    # a run killed before its manifest: discarded
    half = tmp_path / (fileio.STAGING_PREFIX + "killed2")
    half.mkdir()
    (half / "a").write_text("half a")
    with fileio.output_set(tmp_path, ["x"]) as w:  # any later command on the directory
        w.write("x", "x")
    assert (tmp_path / "a").read_text() == "new a" and (tmp_path / "b").read_text() == "new b"
    assert _hidden(tmp_path) == []


def test_files_follow_the_umask(tmp_path):
    old = os.umask(0o027)
    try:
        with fileio.output_set(tmp_path / "s", ["a"]) as w:
            w.write("a", "x")
        fileio.atomic_write(tmp_path / "one", "x")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "s" / "a").stat().st_mode) == 0o640
    assert stat.S_IMODE((tmp_path / "one").stat().st_mode) == 0o640  # not mkstemp's 0600


def test_the_directory_lock_serialises_two_writers(tmp_path):
    times = {}
    inside = threading.Event()

    def slow():
        with fileio.output_set(tmp_path, ["a", "b"]) as w:
            inside.set()
            w.write("a", "slow")
            time.sleep(0.3)
            w.write("b", "slow")
            times["slow done"] = time.perf_counter()

    t = threading.Thread(target=slow)
    t.start()
    inside.wait(10)
    with fileio.output_set(tmp_path, ["a", "b"]) as w:  # waits for the slow one's commit
        times["fast enters"] = time.perf_counter()
        w.write("a", "fast")
        w.write("b", "fast")
    t.join(10)
    assert times["fast enters"] > times["slow done"]
    assert {(tmp_path / n).read_text() for n in "ab"} == {"fast"}


# ---- through the commands -------------------------------------------------------------------

def test_simulate_with_sim_png_a_directory_writes_nothing(tmp_path):
    (tmp_path / "sim.png").mkdir()
    r = CliRunner().invoke(cli, ["simulate", *SHORT, "--out", str(tmp_path), "--quiet"])
    assert r.exit_code == 1 and r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and str(tmp_path / "sim.png") in lines[0], lines
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sim.png"]  # no sim.csv beside


def test_full_disk_keeps_the_old_set_and_names_the_file(tmp_path, monkeypatch):
    r = CliRunner().invoke(cli, ["simulate", *SHORT, "--out", str(tmp_path), "--quiet"])
    assert r.exit_code == 0
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    real_open = open

    def full(path, mode="r", *a, **k):  # the disk fills up while the PNG is written
        if "w" in mode and str(path).endswith("sim.png"):
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        return real_open(path, mode, *a, **k)

    monkeypatch.setattr(fileio, "open", full, raising=False)
    r = CliRunner().invoke(cli, ["simulate", *SHORT, "--set", "sim.w0=41", "--out",
                                 str(tmp_path), "--quiet"])
    assert r.exit_code == 1 and r.stdout == ""
    assert r.stderr.strip() == f"error: {tmp_path / 'sim.png'}: No space left on device"
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


def _set_of(out: Path) -> tuple[int, int, bytes]:
    """(CSV rows, NPZ samples, PNG bytes) of the set in ``out``."""
    rows = len((out / "sim.csv").read_text().splitlines()) - 1
    with np.load(out / "sim.npz") as z:
        n = int(z["t"].size)
    return rows, n, (out / "sim.png").read_bytes()


def test_sigkilled_simulate_leaves_the_old_or_the_new_set(tmp_path):
    out = tmp_path / "o"
    old = ["--set", "sim.t_end=0.05", "--set", "sim.steps=[[0.01, 41.0]]"]
    new = ["--set", "sim.t_end=0.2", "--set", "sim.steps=[[0.01, 42.0]]"]
    t0 = time.perf_counter()
    r = subprocess.run([*GPCDRIVE, "simulate", *old, "--npz", "--out", str(out), "--quiet"],
                       capture_output=True, timeout=120)
    full = time.perf_counter() - t0  # about the duration of the new run too
    assert r.returncode == 0, r.stderr
    old_set = _set_of(out)
    assert old_set[:2] == (151, 151)  # t_end·fs + 1 = 0.05·3000 + 1
    for frac in (0.6, 0.95):  # kills late in the run: before, during or after the commit
        p = subprocess.Popen([*GPCDRIVE, "simulate", *new, "--npz", "--out", str(out),
                              "--quiet"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(full * frac)
        p.send_signal(signal.SIGKILL)
        p.wait(30)
        rows, n, png = _set_of(out)
        if (rows, n) == old_set[:2]:
            assert png == old_set[2]  # the old set, whole
        else:
            assert (rows, n) == (601, 601) and png != old_set[2]  # the new set, whole
    # the next command on the directory removes whatever staging folder the kill left
    with fileio.output_set(out, []):
        pass
    assert _hidden(out) == []


def test_concurrent_simulate_into_one_out_do_not_mix(tmp_path):
    out = tmp_path / "o"
    runs = [["--set", f"sim.t_end={t}", "--set", "sim.steps=[[0.01, 41.0]]"]
            for t in (0.05, 0.15)]
    procs = [subprocess.Popen([*GPCDRIVE, "simulate", *a, "--npz", "--out", str(out),
                               "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
             for a in runs]
    for p in procs:
        _, err = p.communicate(timeout=120)
        assert p.returncode == 0, err
    rows, n, _ = _set_of(out)
    assert rows == n and n in (151, 451)  # CSV and NPZ from the same run (t_end·fs + 1)
    assert _hidden(out) == []


def test_read_input_text_refuses_special_and_large_files(tmp_path):
    with pytest.raises(fileio.InputFileError, match="character device"):
        fileio.read_input_text("/dev/zero", "--config")
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    with pytest.raises(fileio.InputFileError, match="a FIFO"):  # and does not hang
        fileio.read_input_text(fifo, "--config")
    big = tmp_path / "big.toml"
    with open(big, "wb") as fh:  # sparse: 17 MiB of size, no disk
        fh.truncate(17 * 1024 * 1024)
    with pytest.raises(fileio.InputFileError, match="larger than the limit"):
        fileio.read_input_text(big, "--config")
    bad = tmp_path / "bad.toml"
    bad.write_bytes(b"[plant]\nJ_drive = 0.1\n# caf\xe9\n")
    with pytest.raises(fileio.InputFileError, match=r"bad.toml.*not UTF-8.*line 3"):
        fileio.read_input_text(bad, "--config")
