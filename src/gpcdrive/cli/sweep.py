"""``gpcdrive sweep``: batch simulations over a grid of config values, one table of metrics.

The grid is the cartesian product of ``--grid section.key=v1,v2,...`` (repeatable; values are
TOML, e.g. ``--grid sim.controller=gpc,pi --grid plant.backlash_deg=0,2.52``) and/or of a
``[sweep]`` table in ``--grid-file FILE`` (TOML: ``"gpc.lam" = [10, 20]``).
"""

from __future__ import annotations

import csv
import difflib
import io
import json
import tomllib
import warnings
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import click

from gpcdrive.cli.common import (
    config_options,
    handle_errors,
    load_config,
    prepare_out_dir,
)
from gpcdrive.cli.execopts import check_workers, executor_options, open_executor
from gpcdrive.config import SCHEMA, Config, load_file
from gpcdrive.cost import check_simulation, check_sweep
from gpcdrive.errors import ConfigError
from gpcdrive.exec.chunked import atomic_write_lines
from gpcdrive.exec.parquet import write_parquet
from gpcdrive.fileio import csv_cell, unit_header
from gpcdrive.jsonio import dumps
from gpcdrive.studies.batch import (
    SUMMARY_KEYS,
    check_grid,
    row_columns,
    run_sweep,
    sweep_study,
)

TABLE_KEYS = ("worst_overshoot_pct", "worst_settling_text", "worst_peak_shaft_torque_Nm",
              "worst_peak_current_A", "run_iae", "max_pole_magnitude", "stable")
TABLE_HEADERS = {"worst_overshoot_pct": "overshoot %", "worst_settling_text": "t_settle (2 %)",
                 "worst_peak_shaft_torque_Nm": "M_shaft,max Nm",
                 "worst_peak_current_A": "i_sq,max A", "run_iae": "IAE rad",
                 "max_pole_magnitude": "max |z|", "stable": "stable"}
"""Table columns: the worst over all steps of each run (``worst_*``), the run's IAE, the
largest closed-loop pole magnitude of the simulated loop and the run verdict."""


def _split_top(text: str) -> list[str]:
    """Split at commas outside brackets/quotes (so list values like [[0.01, 50]] survive)."""
    parts: list[str] = []
    cur: list[str] = []
    depth, quote = 0, ""
    for ch in text:
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append("".join(cur))
            cur = []
            continue
        cur.append(ch)
    parts.append("".join(cur))
    return [p.strip() for p in parts]


def _value(text: str) -> Any:
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _check_key(key: str, origin: str) -> None:
    sec, _, k = key.partition(".")
    if not k or sec not in SCHEMA or k not in SCHEMA[sec]:
        known = [f"{s}.{f}" for s, fs in SCHEMA.items() for f in fs]
        close = difflib.get_close_matches(key, known, n=1, cutoff=0.6)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ConfigError(f"{origin} {key!r} is invalid: allowed a config key section.key "
                          f"(see `gpcdrive config show`){hint}")


def parse_grid(items: tuple[str, ...], grid_file: str | None) -> dict[str, list[Any]]:
    """The grid spec ``{"section.key": [values]}`` of ``--grid`` options and ``--grid-file``."""
    spec: dict[str, list[Any]] = {}
    if grid_file is not None:
        # a regular UTF-8 file within the input size limit, TOML (errors name the file)
        doc = load_file(grid_file, "--grid-file")
        table = doc.get("sweep")
        if not isinstance(table, dict) or not table:
            raise ConfigError(f"--grid-file {grid_file!r}: needs a non-empty [sweep] table of "
                              f"\"section.key\" = [values]")
        for key, vals in table.items():
            _check_key(key, "--grid-file key")
            if not isinstance(vals, list) or not vals:
                raise ConfigError(f"--grid-file {key} = {vals!r} is invalid: allowed a "
                                  f"non-empty list of values")
            spec[key] = vals
    for item in items:
        if "=" not in item:
            raise ConfigError(f"--grid {item!r} is invalid: allowed section.key=v1,v2,...")
        key, rhs = (s.strip() for s in item.split("=", 1))
        _check_key(key, "--grid")
        vals = [_value(v) for v in _split_top(rhs) if v != ""]
        if not vals:
            raise ConfigError(f"--grid {item!r} is invalid: allowed section.key=v1,v2,...")
        spec[key] = vals
    if not spec:
        raise ConfigError("--grid is missing: give --grid section.key=v1,v2,... or --grid-file")
    return spec


def _fmt(v: Any, key: str = "") -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.6f}" if key == "max_pole_magnitude" else f"{v:.4g}"
    if isinstance(v, list):
        return json.dumps(v)
    return str(v)


def rows_table(rows: list[dict[str, Any]], keys: list[str]) -> str:
    """Plain-text table of the grid keys and the main metrics (worst over each run's steps),
    then one line per run that is not stable saying why."""
    cols = keys + list(TABLE_KEYS)
    head = [TABLE_HEADERS.get(c, c) for c in cols]
    body = [[_fmt(r.get(c), c) for c in cols] for r in rows]
    widths = [max(len(x) for x in [h, *(b[i] for b in body)]) for i, h in enumerate(head)]
    lines = ["  ".join(c.rjust(w) for c, w in zip(head, widths, strict=True))]
    lines += ["  ".join(x.rjust(w) for x, w in zip(b, widths, strict=True)) for b in body]
    for r in rows:
        if not r.get("stable", True) and r.get("stability_reason"):
            point = ", ".join(f"{k}={_fmt(r.get(k))}" for k in keys)
            lines.append(f"{point}: {r['stability_reason']}")
    return "\n".join(lines)


def csv_columns(keys: list[str]) -> list[str]:
    """Columns of sweep.csv: the grid keys, :data:`SUMMARY_KEYS`, ``max_pole_magnitude``."""
    return keys + list(SUMMARY_KEYS) + ["max_pole_magnitude"]


CSV_UNITS = {"iae": "rad", "run_iae": "rad", "final_speed_error": "rad/s",
             "worst_final_speed_error": "rad/s", "stable": "-", "worst_settling_text": "-",
             "simulation_stable": "-", "linear_stable": "-", "stability_reason": "-",
             "max_pole_magnitude": "-"}
"""Units of the sweep.csv metric columns whose names do not end in one (``_s``, ``_Nm``,
``_A``, ``_pct``: :func:`gpcdrive.fileio.unit_header` reads those); every header cell is
``name [unit]`` as in ``sim.csv`` (``iae [rad]``, ``overshoot_pct [%]``, ``gpc.Np [samples]``:
a grid key's unit from the configuration schema, ``[-]`` where it has none). The JSON keys
stay unchanged."""


def csv_header(col: str) -> str:
    """The sweep.csv header cell of ``col`` (a grid key ``section.key`` or a metric)."""
    if "." in col:
        sec, _, key = col.partition(".")
        f = SCHEMA.get(sec, {}).get(key)
        return f"{col} [{(f.unit if f is not None else '') or '-'}]"
    return unit_header(col, CSV_UNITS)


def rows_csv(rows: Iterable[dict[str, Any]], keys: list[str]) -> Iterator[str]:
    """CSV lines (header first): grid keys, then the metrics (lists as JSON, None as empty)."""
    cols = csv_columns(keys)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([csv_header(c) for c in cols])
    yield buf.getvalue()
    for r in rows:
        buf.seek(0)
        buf.truncate()
        w.writerow([csv_cell(r.get(c)) for c in cols])  # lists as JSON, no repr artefacts
        yield buf.getvalue()


def write_csv(path: Path, rows: Iterable[dict[str, Any]], keys: list[str]) -> None:
    """Stream the rows into ``path`` (atomically: a temp file renamed at the end)."""
    atomic_write_lines(path, rows_csv(rows, keys))


def precheck_designs(c: Config, spec: dict[str, list[Any]]) -> None:
    """Design the controller for each value of each design key of the grid (``gpc.*``,
    ``plant.*``, ``control.*``) changed alone — all values of a list of up to 20, else its
    first, last, smallest and largest — so that settings the design rejects (``gpc.Nu = 700``
    with Np = 600) fail before the workers and the progress bar start. Raises the design's
    :class:`~gpcdrive.errors.ParameterError`."""
    if c["sim"]["controller"] != "gpc" and "sim.controller" not in spec:
        return
    for key, vals in spec.items():
        if key.split(".")[0] not in ("gpc", "plant", "control"):
            continue
        pick = list(vals)
        if len(pick) > 20:
            nums = [v for v in pick if isinstance(v, int | float)]
            pick = [pick[0], pick[-1], *((min(nums), max(nums)) if nums else ())]
        for v in pick:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                c.with_overrides({key: v}).design_config().design(warn_unstable=False)


MAX_IN_MEMORY = 100_000
"""Largest sweep kept in memory; a bigger one needs --out (streamed to disk, resumable)."""


@click.command(short_help="Simulate a grid of config values in parallel: metrics table.")
@config_options
@click.option("--grid", "grid_items", multiple=True, metavar="SECTION.KEY=V1,V2,...",
              help="Values of one config key (repeatable; the grid is the cartesian product).")
@click.option("--grid-file", default=None, metavar="FILE",
              help="TOML file with a [sweep] table of \"section.key\" = [values].")
@executor_options
@click.option("--chunk-size", type=int, default=None, metavar="N",
              help="Scenarios per task (default: about 2 s of work).")
@click.option("--json", "as_json", is_flag=True, help="Print a JSON list (one object per run).")
@click.option("--out", "out_dir", default=None, metavar="DIR",
              help="Directory for sweep.csv; rows are streamed to DIR/parts as chunks "
                   "finish, and a rerun into DIR skips the finished chunks.")
@click.option("--fresh", is_flag=True, help="With --out: recompute every chunk.")
@click.option("--parquet", is_flag=True,
              help="With --out: also write sweep.parquet (typed columns, floats exact; "
                   "needs pyarrow: pip install 'gpcdrive[parquet]').")
@click.option("--quiet", is_flag=True, help="No progress bar, no table.")
@handle_errors
def sweep(config_path: str | None, preset: str | None, overrides: tuple[str, ...],
          grid_items: tuple[str, ...], grid_file: str | None, scheduler: str | None,
          workers: int | None, chunk_size: int | None, as_json: bool, out_dir: str | None,
          fresh: bool, parquet: bool, quiet: bool) -> None:
    """Simulate every point of a grid of config values in parallel; print the metrics table."""
    c = load_config(config_path, preset, overrides)
    spec = parse_grid(grid_items, grid_file)
    check_workers(workers)
    if parquet and out_dir is None:
        raise ConfigError("--parquet is invalid without --out: allowed with --out DIR")
    if chunk_size is not None and chunk_size < 1:
        raise ConfigError(f"--chunk-size = {chunk_size} is invalid: allowed an integer >= 1")
    n = check_grid(spec)
    check_sweep(c, {k: len(v) for k, v in spec.items()})  # [limits]: before any work
    size_keys = [k for k in ("sim.t_end", "control.fs", "sim.substeps") if k in spec
                 and all(isinstance(v, int | float) for v in spec[k])]
    check_simulation(c.with_overrides({k: max(spec[k]) for k in size_keys}))  # largest run
    precheck_designs(c, spec)  # a design the grid cannot build: one error line, no bar
    if out_dir is None and n > MAX_IN_MEMORY:
        raise ConfigError(f"--grid has {n} points: allowed <= {MAX_IN_MEMORY} without --out "
                          f"(give --out DIR to stream the rows to disk)")
    out = prepare_out_dir(out_dir)
    study = sweep_study(c, spec, keep_steps=as_json, chunk_size=chunk_size)  # checks first
    with open_executor(c, scheduler, workers) as ex:
        run = run_sweep(c, spec, ex, store_dir=None if out is None else str(out / "parts"),
                        keep_steps=as_json, chunk_size=study.chunk_size,
                        progress=not (quiet or as_json), resume=not fresh)
    keys = list(spec)
    out_path = out / "sweep.csv" if out is not None else None
    if out_path is not None:
        write_csv(out_path, run.rows(), keys)
        pq_path = out_path.with_name("sweep.parquet")
        if parquet:  # the same rows, typed columns (pyarrow)
            write_parquet(pq_path, run.rows(), row_columns(keys))
        else:  # no sweep.parquet of an older run beside this run's sweep.csv
            pq_path.unlink(missing_ok=True)
    if as_json:
        click.echo("[" + ",".join(dumps(r) for r in run.rows()) + "]")
    elif not quiet:
        if n <= MAX_IN_MEMORY:
            click.echo(rows_table(list(run.rows()), keys))
        if run.resumed:
            click.echo(f"resumed: {run.resumed} of {study.n_chunks} chunks were on disk")
        if out_path is not None:
            click.echo(f"wrote {out_path}" + (f", {pq_path}" if parquet else ""))
