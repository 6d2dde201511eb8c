"""Rows as Parquet (``gpcdrive.exec.parquet``, ``sweep/montecarlo --out DIR --parquet``).

The reference is the rows themselves: pyarrow reads the file back and every cell must equal
the row's value exactly (floats by ``repr``), over several row groups, with nulls; the CLI's
files must hold the very rows the library computes for the same study (``run_sweep``,
``mc_task``). A failed write leaves no file behind.
"""

from __future__ import annotations

import json
import math

import pyarrow.parquet as pq
import pytest
from cli_assert import assert_bad_input
from click.testing import CliRunner

import gpcdrive.config as cfg
from gpcdrive.cli.main import cli
from gpcdrive.errors import ConfigError
from gpcdrive.exec import LocalExecutor
from gpcdrive.exec.parquet import write_parquet
from gpcdrive.studies.batch import row_columns, run_sweep
from gpcdrive.studies.montecarlo import ROW_COLUMNS, mc_task, montecarlo_study

COLS = [("x", "float"), ("k", "int"), ("ok", "bool"), ("s", "str"), ("v", "strs"),
        ("j", "json")]


def _rows(n):
    for i in range(n):
        yield {"x": None if i % 4 == 3 else (i + 0.1) * 10.0 ** (i - 5) * (-1) ** i,
               "k": 2**32 - i, "ok": i % 2 == 0, "s": f"step {i} — ok",
               "v": ["overshoot", "settling"][: i % 3], "j": [[0.01 * i, 50.0]]}


def _same(a, b):
    return repr(a) == repr(b)


def test_round_trip_over_several_row_groups(tmp_path):
    p = tmp_path / "r.parquet"
    assert write_parquet(p, _rows(10), COLS, group_rows=3) == 10
    f = pq.ParquetFile(p)
    assert f.metadata.num_row_groups == 4
    got = f.read().to_pylist()
    for g, r in zip(got, _rows(10), strict=True):
        assert _same(g["x"], r["x"]) and g["k"] == r["k"] and g["ok"] is r["ok"]
        assert g["s"] == r["s"] and g["v"] == r["v"] and json.loads(g["j"]) == r["j"]
    assert [c.name for c in f.schema_arrow] == [c for c, _ in COLS]
    assert str(f.schema_arrow.field("x").type) == "double"
    assert str(f.schema_arrow.field("k").type) == "int64"


def test_an_empty_study_is_a_file_with_the_columns(tmp_path):
    p = tmp_path / "e.parquet"
    assert write_parquet(p, [], COLS) == 0
    t = pq.read_table(p)
    assert t.num_rows == 0 and t.column_names == [c for c, _ in COLS]


def test_a_failed_write_leaves_no_file(tmp_path):
    p = tmp_path / "f.parquet"

    def broken():
        yield from _rows(5)
        raise RuntimeError("worker lost")

    with pytest.raises(RuntimeError):
        write_parquet(p, broken(), COLS, group_rows=2)
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(ConfigError, match="column k"):
        write_parquet(p, [{"k": "seven"}], COLS)
    with pytest.raises(ConfigError, match="kind"):
        write_parquet(p, [], [("x", "decimal")])
    assert list(tmp_path.iterdir()) == []


SHORT = ["sim.t_end=0.05", "sim.steps=[[0.005, 41.0], [0.03, 40.0]]"]


def test_sweep_parquet_holds_the_library_rows(tmp_path):
    out = tmp_path / "sw"
    sets = [a for s in SHORT for a in ("--set", s)]
    grid = ["--grid", "plant.backlash_deg=0,2.52", "--grid", "gpc.Np=200,600"]
    r = CliRunner().invoke(cli, ["sweep", *sets, *grid, "--workers", "1", "--quiet",
                                 "--out", str(out), "--parquet"])
    assert r.exit_code == 0, r.output
    base = cfg.load(overrides=SHORT)
    spec = {"plant.backlash_deg": [0, 2.52], "gpc.Np": [200, 600]}
    ref = list(run_sweep(base, spec, LocalExecutor(1)).rows())
    got = pq.read_table(out / "sweep.parquet").to_pylist()
    assert len(got) == 4
    for g, row in zip(got, ref, strict=True):
        for col, kind in row_columns(list(spec)):
            want = float(row[col]) if kind == "float" and row[col] is not None else row[col]
            assert _same(g[col], want), col
    assert [g["stable"] for g in got] == [False, True, False, True]  # Np = 200: unstable
    # a rerun without --parquet leaves no parquet of the older run beside the new csv
    r2 = CliRunner().invoke(cli, ["sweep", *sets, *grid, "--workers", "1", "--quiet",
                                  "--out", str(out)])
    assert r2.exit_code == 0, r2.output
    assert (out / "sweep.csv").exists() and not (out / "sweep.parquet").exists()


def test_montecarlo_parquet_holds_the_library_rows(tmp_path):
    out = tmp_path / "mc"
    sets = [a for s in SHORT for a in ("--set", s)]
    r = CliRunner().invoke(cli, ["montecarlo", *sets, "--n", "6", "--workers", "1",
                                 "--quiet", "--out", str(out), "--parquet"])
    assert r.exit_code == 0, r.output
    st = montecarlo_study(cfg.load(overrides=SHORT), n=6)
    ref = mc_task(st.payload, 0, 6)
    got = pq.read_table(out / "results.parquet").to_pylist()
    assert [c for c, _ in ROW_COLUMNS] == list(got[0])
    for g, row in zip(got, ref, strict=True):
        for col, _ in ROW_COLUMNS:
            assert _same(g[col], row[col]), col
    assert all(math.isfinite(g["max_pole_magnitude"]) for g in got)


@pytest.mark.parametrize("cmd", [["sweep", "--grid", "gpc.Np=300,600"],
                                 ["montecarlo", "--n", "4"]])
def test_parquet_needs_out(cmd):
    assert_bad_input(CliRunner().invoke(cli, [*cmd, "--parquet"]), "--parquet")
