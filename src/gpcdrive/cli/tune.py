"""``gpcdrive tune``: robust auto-tuning of the GPC over the uncertainty set of ``[tune]``.

Exit codes: 0 a verified design meets the spec, 1 the search ran but nothing met the spec (the
least-violating design is still reported), 2 bad input.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import sys
from datetime import UTC, datetime
from typing import Any

import click

from gpcdrive import __version__
from gpcdrive.cli.common import (
    EXIT_FAILED,
    config_options,
    echo_json,
    handle_errors,
    jsonable,
    load_config,
    output_options,
    prepare_out_dir,
    write_set,
)
from gpcdrive.cli.execopts import scheduler_address
from gpcdrive.cost import check_tune
from gpcdrive.errors import ConfigError
from gpcdrive.exec import make_executor
from gpcdrive.fileio import csv_cell, unit_header
from gpcdrive.report import tune_report as tr
from gpcdrive.studies.autotune import comparison, tune_study, tuned_config
from gpcdrive.tuner.evaluate import TuneProblem
from gpcdrive.tuner.search import PARETO_KEYS
from gpcdrive.tuner.spec import PARAMETERS

CSV_UNITS = {"Np": "samples", "Nu": "samples", "lam": "(scaled u)^-2", "tau": "-",
             "T_order": "-", "delta_ramp": "-", "T2_r": "-", "T2_theta": "rad",
             "N1_extra": "samples", "lam_ramp": "-", "max_pole_magnitude_over_set": "-",
             "S_un_peak_db": "dB (A per rad/s)"}
"""Units of the pareto.csv columns whose names do not state one (header ``name [unit]``; the
gpc keys' units as in ``config show``)."""


def _candidates_csv(pareto_search: list[dict[str, Any]]) -> str:
    """Parameters and objectives of every Pareto member (header only if there is none)."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=[*PARAMETERS, *PARETO_KEYS], extrasaction="ignore")
    w.writerow({k: unit_header(k, CSV_UNITS) for k in w.fieldnames})  # `name [unit]`
    w.writerows({k: csv_cell(v) for k, v in r.items()} for r in pareto_search)
    return buf.getvalue()


def _settings_line(st: dict[str, Any]) -> str:
    lam = st["lam"] if isinstance(st["lam"], list) else [st["lam"]]
    delta = st["delta"] if isinstance(st["delta"], list) else [st["delta"]]
    lam_s = f"{lam[0]:.6g}" + (f" .. {lam[-1]:.6g} (lambda(j) = lam j^{st['lam_ramp']:.3g})"
                               if len(lam) > 1 else "")
    delta_s = f"{delta[0]:.6g}" + (f" .. {delta[-1]:.6g} (delta(j))" if len(delta) > 1 else "")
    T = ", ".join(f"{c:.6g}" for c in st["T"])
    pre = (f", reference prefilter {st['prefilter_hz']:.4g} Hz (outside the RST law; not in "
           f"tuned.toml)" if st.get("prefilter_hz") else "")
    return (f"Np = {st['Np']}, Nu = {st['Nu']}, N1 = {st['N1']}, N2 = {st['N2']}, "
            f"lam = {lam_s}, delta = {delta_s}, T = [{T}]{pre}")


def _settling(t_s: Any) -> str:
    """Worst 2 % settling time in words: the tuner's inf (a step that never settles within
    its hold time) reads "not settled within the hold time"."""
    if t_s is None or not math.isfinite(float(t_s)):
        return "not settled within the hold time (tune.hold_s)"
    return f"{float(t_s) * 1e3:.4g} ms"


def _figures(v: dict[str, Any]) -> str:
    return (f"max|z| {v['max_pole_magnitude_over_set']:.6f}, zeta res/all "
            f"{v['min_damping_over_set']:.3f}/{v['min_damping_all_modes_over_set']:.3f}, "
            f"overshoot {v['overshoot_pct']:.3g} %, settling {_settling(v['settling_time_s'])}, "
            f"M_shaft {v['peak_shaft_torque_Nm']:.4g} Nm, "
            f"S_un {v['S_un_peak_db']:.3g} dB, S_yn {v['S_yn_peak_db']:.3g} dB, "
            f"|CS| {v['CS_peak_db']:.3g} dB, |S| {v['S_peak_db']:.3g} dB -> "
            f"{'meets' if v['verified'] else 'fails'} spec")


def _text(s: dict[str, Any]) -> str:
    lines = [
        f"tune       GPC {s['candidates_evaluated']} candidates in total "
        f"({s['candidates_coarse']} in the coarse stage, {s['duel_candidates_evaluated']} in "
        f"the duel, the rest refinement), {s['candidates_feasible']} feasible in total; "
        f"PI {s['pi_candidates_evaluated']} candidates, {s['pi_candidates_feasible']} "
        f"feasible; {s['wall_time_s']:.1f} s",
        "chosen     " + _settings_line(s["settings"])
        + ("" if s["found"] else "   (DOES NOT MEET THE SPEC: " + ", ".join(s["reasons"]) + ")"),
        f"           ({s['choice']})",
    ]
    for name, v in (("GPC", s), ("paper", s["paper_operating_point"]),
                    ("PI tuned", s["pi_tuned"]), ("PI rule", s["pi_baseline"])):
        lines.append(f"{name:<10} " + _figures(v))
    lines.append("verdict    " + tr.verdict_text(s))
    lines.append(f"fronts     GPC {len(s['fronts']['gpc'])} members, PI "
                 f"{len(s['fronts']['pi'])} members on the search grid (five figures)")
    return "\n".join(lines)


@click.command(short_help="Robust auto-tuning over the J_load uncertainty set.")
@config_options
@output_options
@click.option("--workers", type=int, default=None, metavar="N",
              help="Worker processes (overrides tune.workers; 1: in this process).")
@click.option("--scheduler", default=None, metavar="ADDRESS",
              help="Run the evaluations on the Dask cluster of this scheduler, e.g. "
                   "tcp://10.0.0.5:8786 (default: [executor] scheduler, else local).")
@handle_errors
def tune(config_path: str | None, preset: str | None, overrides: tuple[str, ...],
         as_json: bool, out_dir: str | None, quiet: bool, workers: int | None,
         scheduler: str | None) -> None:
    """Tune the GPC (Np, Nu, lambda(j), delta(j), full T, N1) and the PI (gains, feedback
    low-pass / notch, reference prefilter) on [tune]'s spec over the same plants; Pareto fronts
    of both over five figures; choose the GPC that dominates the PIs, else the front's knee."""
    c = load_config(config_path, preset, overrides)
    if workers is not None and workers < 1:
        raise ConfigError(f"--workers = {workers} is invalid: allowed an integer >= 1")
    check_tune(c)  # [limits]: the candidate count before any work
    problem = TuneProblem.from_config(c)
    out = prepare_out_dir(out_dir)
    t = c["tune"]
    n_workers = workers if workers is not None else (t["workers"] or os.cpu_count() or 1)
    log = None if (quiet or as_json) else (lambda m: click.echo(m, err=True))
    addr = scheduler_address(c, scheduler)
    executor = make_executor(addr) if addr else None  # None: n_workers local processes
    s = tune_study(c, problem, workers=n_workers, executor=executor,
                   progress=not quiet and not as_json and sys.stderr.isatty(), log=log)
    if executor is not None:
        executor.close()
    if out is not None:
        _write_outputs(out, s, problem, c)
    if as_json:
        echo_json(s)
    else:
        click.echo(_text(s))
        if out is not None:
            click.echo(f"wrote      {out / 'tune.json'}, {out / 'report.html'}, "
                       f"{out / 'fronts.png'}, {out / 'duel.png'}, "
                       f"{out / 'tuned.toml'} (use with --config)")
    if not s["found"]:
        sys.exit(EXIT_FAILED)


def _write_outputs(out: Any, s: dict[str, Any], problem: TuneProblem, c: Any) -> None:
    cand = s["parameters"]
    runs, summaries, sens = comparison(problem, s)
    files: dict[str, bytes | str] = {
        "pareto.png": tr.figure_png(tr.plot_pareto(s["pareto_search"], summaries, s["pareto"])),
        "fronts.png": tr.figure_png(tr.plot_fronts(s)),
        "robustness.png": tr.figure_png(tr.plot_robustness(summaries)),
        "responses.png": tr.figure_png(tr.plot_runs(runs)),
        "duel.png": tr.figure_png(tr.plot_duel(runs, s, sens)),
        "pareto.csv": _candidates_csv(s["pareto_search"]),
        "report.html": tr.render_report(
            s, runs, c.to_toml(),
            {"gpcdrive": __version__,
             "generated": datetime.now(UTC).isoformat(timespec="seconds")}, sens),
        "tune.json": json.dumps(jsonable(s), indent=1, allow_nan=False),
        "tuned.toml": tuned_config(c, problem, cand).to_toml(),
    }
    write_set(out, files)  # the whole set replaced, or none of it
