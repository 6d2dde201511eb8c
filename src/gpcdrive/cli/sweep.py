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
from pathlib import Path
from typing import Any

import click

from gpcdrive.cli.common import (
    atomic_write,
    config_options,
    echo_json,
    handle_errors,
    load_config,
    prepare_out_dir,
)
from gpcdrive.config import SCHEMA
from gpcdrive.errors import ConfigError
from gpcdrive.sim.batch import SUMMARY_KEYS, grid, run_batch

TABLE_KEYS = ("overshoot_pct", "settling_time_s", "peak_shaft_torque_Nm", "peak_current_A",
              "iae", "stable")


def _split_top(text: str) -> list[str]:
    """Split at commas outside brackets/quotes (so list values like [[0.01, 50]] survive)."""
    parts, depth, quote, cur = [], 0, "", []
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
        try:
            doc = tomllib.loads(Path(grid_file).read_text("utf-8"))
        except OSError as e:
            raise ConfigError(f"--grid-file {grid_file!r}: cannot read ({e.strerror})") from None
        except tomllib.TOMLDecodeError as e:
            raise ConfigError(f"--grid-file {grid_file!r}: malformed TOML ({e})") from None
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


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, list):
        return json.dumps(v)
    return str(v)


def rows_table(rows: list[dict[str, Any]], keys: list[str]) -> str:
    """Plain-text table of the grid keys and the main metrics."""
    cols = keys + list(TABLE_KEYS)
    body = [[_fmt(r.get(c)) for c in cols] for r in rows]
    widths = [max(len(x) for x in [c, *(b[i] for b in body)]) for i, c in enumerate(cols)]
    lines = ["  ".join(c.rjust(w) for c, w in zip(cols, widths, strict=True))]
    lines += ["  ".join(x.rjust(w) for x, w in zip(b, widths, strict=True)) for b in body]
    return "\n".join(lines)


def rows_csv(rows: list[dict[str, Any]], keys: list[str]) -> str:
    """CSV text: grid keys, then :data:`SUMMARY_KEYS` (lists as JSON, None as empty)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    cols = keys + list(SUMMARY_KEYS)
    w.writerow(cols)
    for r in rows:
        w.writerow(["" if r.get(c) is None else
                    (json.dumps(r[c]) if isinstance(r[c], list) else r[c]) for c in cols])
    return buf.getvalue()


@click.command(short_help="Simulate a grid of config values in parallel: metrics table.")
@config_options
@click.option("--grid", "grid_items", multiple=True, metavar="SECTION.KEY=V1,V2,...",
              help="Values of one config key (repeatable; the grid is the cartesian product).")
@click.option("--grid-file", default=None, metavar="FILE",
              help="TOML file with a [sweep] table of \"section.key\" = [values].")
@click.option("--processes", type=int, default=None, metavar="N",
              help="Worker processes (default: all cores).")
@click.option("--json", "as_json", is_flag=True, help="Print a JSON list (one object per run).")
@click.option("--out", "out_dir", default=None, metavar="DIR",
              help="Directory for the table as sweep.csv.")
@click.option("--quiet", is_flag=True, help="No progress bar, no table.")
@handle_errors
def sweep(config_path: str | None, preset: str | None, overrides: tuple[str, ...],
          grid_items: tuple[str, ...], grid_file: str | None, processes: int | None,
          as_json: bool, out_dir: str | None, quiet: bool) -> None:
    """Simulate every point of a grid of config values in parallel; print the metrics table."""
    c = load_config(config_path, preset, overrides)
    spec = parse_grid(grid_items, grid_file)
    if processes is not None and processes < 1:
        raise ConfigError(f"--processes {processes} is invalid: allowed an integer >= 1")
    out = prepare_out_dir(out_dir)
    out_path = out / "sweep.csv" if out is not None else None
    scen = grid(spec)
    rows = run_batch(c, scen, processes=processes, progress=not (quiet or as_json),
                     keep_steps=as_json)
    keys = list(spec)
    if out_path is not None:
        atomic_write(out_path, rows_csv(rows, keys))
    if as_json:
        echo_json(rows)
    elif not quiet:
        click.echo(rows_table(rows, keys))
        if out_path is not None:
            click.echo(f"wrote {out_path}")
