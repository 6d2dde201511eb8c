"""``gpcdrive montecarlo``: N drives with scattered parameters, one controller, failure odds.

Draws ``--n`` plants from the distributions of ``[montecarlo]`` (J_load, c_T, d_T, dead time,
backlash, friction, sensor noise; seeds reproducible per scenario), runs the configured
controller — the GPC of ``[gpc]`` (a tuned design: ``--config tuned.toml``) or the PI with
``--controller pi`` — on each, and reports the probability of instability and of each spec
violation (the ``[tune]`` bounds) with 95 % Wilson intervals, the worst cases and the two
most influential parameters. With ``--out``: rows streamed to ``DIR/parts`` (a rerun resumes),
``results.csv``, ``montecarlo.json``, ``histograms.png``, ``failure_map.png`` (and with
``--parquet`` ``results.parquet``: the rows with typed columns).
"""

from __future__ import annotations

import csv
import io
import json
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import click

from gpcdrive.cli.common import (
    config_options,
    echo_json,
    handle_errors,
    load_config,
    output_options,
    output_set,
    prepare_out_dir,
)
from gpcdrive.cli.execopts import check_workers, executor_options, open_executor
from gpcdrive.errors import ConfigError
from gpcdrive.exec import ChunkStore, run_study
from gpcdrive.exec.chunked import atomic_write_lines
from gpcdrive.exec.parquet import write_parquet
from gpcdrive.fileio import csv_cell, unit_header
from gpcdrive.studies.montecarlo import (
    METRICS,
    PARAMS,
    ROW_COLUMNS,
    MonteCarloSummary,
    montecarlo_study,
)

CSV_COLUMNS = ("index", *PARAMS, "noise_seed", "stable", *METRICS, "violations")
CSV_UNITS = {"index": "-", "J_load_ratio": "-", "c_T_ratio": "-", "d_T_ratio": "-",
             "extra_dead_time": "samples", "noise_seed": "-", "stable": "-",
             "max_pole_magnitude": "-", "violations": "-"}
"""Units of the results.csv columns whose names do not state one (header ``name [unit]``)."""


def _csv_lines(rows: Iterable[dict[str, Any]]) -> Iterator[str]:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([unit_header(c, CSV_UNITS) for c in CSV_COLUMNS])  # `name [unit]`
    yield buf.getvalue()
    for r in rows:
        buf.seek(0)
        buf.truncate()
        w.writerow([";".join(r[c]) if c == "violations" and r.get(c) is not None
                    else csv_cell(r.get(c)) for c in CSV_COLUMNS])  # no repr artefacts
        yield buf.getvalue()


def _text(s: dict[str, Any]) -> str:
    lines = [f"montecarlo {s['n']} drives, controller {s['controller']}, "
             f"{s['run']['chunks']} chunks on {s['run']['executor']['kind']} "
             f"({s['run']['wall_s']:.1f} s"
             + (f", {s['run']['resumed_chunks']} chunks resumed" if s["run"]["resumed_chunks"]
                else "") + ")",
             "failure          count   probability   95 % interval (Wilson)"]
    for k, v in s["probabilities"].items():
        lines.append(f"  {k:<13} {v['count']:7d}   {v['p']:11.4f}   "
                     f"[{v['ci95'][0]:.4f}, {v['ci95'][1]:.4f}]")
    lines.append(f"most influential on {s['influence_target']}: " + ", ".join(
        f"{k} ({s['influence'][k]:.2f})" for k in s["most_influential"]))
    w = s["worst_cases"]["max_pole_magnitude"][:1]
    if w and w[0]["max_pole_magnitude"] is not None:
        lines.append(f"worst max |z| = {w[0]['max_pole_magnitude']:.6f} (scenario "
                     f"{w[0]['index']})")
    return "\n".join(lines)


@click.command(short_help="Monte-Carlo robustness: failure probabilities over N drives.")
@config_options
@output_options
@click.option("--n", "n", type=int, default=None, metavar="N",
              help="Drives drawn (default montecarlo.n).")
@click.option("--controller", type=click.Choice(["gpc", "pi"]), default=None,
              help="Controller run on every drive (default sim.controller).")
@executor_options
@click.option("--chunk-size", type=int, default=None, metavar="N",
              help="Scenarios per task (default: about 2 s of work).")
@click.option("--fresh", is_flag=True, help="With --out: recompute every chunk.")
@click.option("--parquet", is_flag=True,
              help="With --out: also write results.parquet (typed columns, floats exact; "
                   "needs pyarrow: pip install 'gpcdrive[parquet]').")
@handle_errors
def montecarlo(config_path: str | None, preset: str | None, overrides: tuple[str, ...],
               as_json: bool, out_dir: str | None, quiet: bool, n: int | None,
               controller: str | None, scheduler: str | None, workers: int | None,
               chunk_size: int | None, fresh: bool, parquet: bool) -> None:
    """Draw N drives from [montecarlo]'s distributions, run the controller on each, report
    the probability of instability and of every [tune] spec violation."""
    c = load_config(config_path, preset, overrides)
    check_workers(workers)
    if n is not None and n < 1:
        raise ConfigError(f"--n = {n} is invalid: allowed an integer >= 1")
    if chunk_size is not None and chunk_size < 1:
        raise ConfigError(f"--chunk-size = {chunk_size} is invalid: allowed an integer >= 1")
    if parquet and out_dir is None:
        raise ConfigError("--parquet is invalid without --out: allowed with --out DIR")
    out = prepare_out_dir(out_dir)
    study = montecarlo_study(c, n=n, controller=controller, chunk_size=chunk_size)
    with tempfile.TemporaryDirectory(prefix="gpcdrive-mc-") as tmp:
        parts = Path(tmp) if out is None else out / "parts"
        store = ChunkStore(parts, study, resume=not fresh)
        with open_executor(c, scheduler, workers) as ex:
            run = run_study(study, ex, store=store, progress=not (quiet or as_json))
        summ = MonteCarloSummary({k: tuple(v) for k, v in study.payload["dist"].items()})
        summ.add_all(run.rows())
        s = summ.result()
        s["controller"] = study.payload["base"]["sim"]["controller"]
        s["seed"] = study.payload["seed"]
        s["spec"] = study.payload["spec"]
        s["run"] = {"executor": run.executor, "chunks": study.n_chunks,
                    "chunk_size": study.chunk_size, "resumed_chunks": run.resumed,
                    "rerun_chunks": run.reruns, "wall_s": run.wall_s,
                    "workers_used": run.workers(), "study_key": store.key}
        if out is not None:
            _write(out, run, summ, s, parquet)
    if as_json:
        echo_json(s)
    elif not quiet:
        click.echo(_text(s))
        if out is not None:
            click.echo(f"wrote {out / 'results.csv'}, {out / 'montecarlo.json'}, "
                       f"{out / 'histograms.png'}, {out / 'failure_map.png'}"
                       + (f", {out / 'results.parquet'}" if parquet else ""))


def _write(out: Path, run: Any, summ: MonteCarloSummary, s: dict[str, Any],
           parquet: bool = False) -> None:
    # lazy: matplotlib only when figures are written
    from gpcdrive.report.montecarlo_plots import (  # noqa: PLC0415
        plot_failure_map,
        plot_histograms,
    )
    from gpcdrive.report.png import figure_png  # noqa: PLC0415

    a = summ.arrays()
    px, py = s["most_influential"]
    members = ["results.csv", "histograms.png", "failure_map.png", "montecarlo.json",
               "results.parquet"]
    with output_set(out, members) as w:  # the summary set replaced as a whole, or not at all
        atomic_write_lines(w.path("results.csv"), _csv_lines(run.rows()))  # streamed
        if parquet:  # the same rows, typed columns (pyarrow)
            write_parquet(w.path("results.parquet"), run.rows(), ROW_COLUMNS)
        w.write("histograms.png", figure_png(plot_histograms(a)))
        w.write("failure_map.png", figure_png(plot_failure_map(
            a, px, py, summ.dist, s["influence_target"])))
        w.write("montecarlo.json", json.dumps(s, indent=1, allow_nan=False) + "\n")
