"""``gpcdrive analyze``: sensitivity functions, robustness against plant variation, tuning sweeps.

JSON (``--json``): ``sensitivity`` = for each of ``S_G, S_un, S_yn`` (paper form, eqs. 20-22
with the full loop delay) and ``S, T_comp, CS`` (standard forms): ``{peak_db, peak_hz,
nyquist_db}``; ``robustness`` = ``{ratios, max_pole_magnitude, stable, min_stable_ratio,
max_stable_ratio, ...}`` over the J_load ratio grid of ``[analysis]``; ``parameters`` = the
stable ratio interval of ``c_T, d_T, k_T, J_drive`` and the largest stable dead time;
``nominal`` = the nominal closed loop; ``tuning`` = the sweeps asked for with ``--tune``.
"""

from __future__ import annotations

import csv
import io
import sys
from contextlib import nullcontext
from pathlib import Path
from typing import Any

import click
import numpy as np

from gpcdrive.analysis.robustness import (
    RATIO_PARAMS,
    RobustnessResult,
)
from gpcdrive.analysis.sensitivity import SensitivityResult
from gpcdrive.cli.common import (
    EXIT_FAILED,
    config_options,
    echo_json,
    handle_errors,
    load_config,
    output_options,
    output_set,
    prepare_out_dir,
)
from gpcdrive.cli.execopts import (
    check_workers,
    executor_options,
    open_executor,
    scheduler_address,
)
from gpcdrive.config import Config
from gpcdrive.design.gpc import GPCDesign
from gpcdrive.errors import ConfigError
from gpcdrive.report import analysis_plots as ap
from gpcdrive.studies.robustness import (
    analysis_study,
    t_order_sensitivities,
)
from gpcdrive.studies.tuning import (
    SWEEP_KEYS,
    TuningTable,
    tuning_responses,
)


def parse_tune(text: str) -> tuple[str, list[float]]:
    """``PARAM=V1,V2,...`` -> (param, values); error names ``--tune``."""
    if "=" not in text:
        raise ConfigError(f"--tune {text!r} is invalid: allowed the form PARAM=V1,V2,... with "
                          f"PARAM one of {', '.join(SWEEP_KEYS)}")
    name, rhs = (s.strip() for s in text.split("=", 1))
    if name not in SWEEP_KEYS:
        raise ConfigError(f"--tune {text!r} is invalid: PARAM allowed one of "
                          f"{', '.join(SWEEP_KEYS)}")
    try:
        vals = [float(v) for v in rhs.split(",") if v.strip()]
    except ValueError:
        raise ConfigError(f"--tune {text!r} is invalid: values allowed a comma-separated "
                          f"list of numbers") from None
    if not vals or not all(np.isfinite(vals)):
        raise ConfigError(f"--tune {text!r} is invalid: values allowed a non-empty "
                          f"comma-separated list of finite numbers")
    return name, vals


def _csv(header: list[str], rows: list[list[Any]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    return buf.getvalue()


def write_outputs(out: Path, c: Config, d: GPCDesign, sens: SensitivityResult,
                  rob: RobustnessResult, tables: list[TuningTable],
                  responses: bool = False) -> list[Path]:
    """PNG figures and CSV tables into ``out`` (each file written atomically); with
    ``responses`` also the simulated step responses of each tuning sweep (Figs. 8-9)."""
    files: dict[str, bytes | str] = {}
    cols, data = sens.table()
    files["sensitivity.csv"] = _csv(cols, data.tolist())
    by_order = {f"n = {n}": r for n, r in t_order_sensitivities(c).items()}
    files["sensitivity_T_orders.png"] = ap.figure_png(ap.plot_sensitivities(by_order))
    files["sensitivity_standard.png"] = ap.figure_png(
        ap.plot_sensitivities({"configured design": sens}, ("S", "T_comp", "CS")))
    crit = rob.critical_magnitudes
    header = ["ratio", "max_pole_magnitude", "stable", "resonant_damping", "small_gain_margin"]
    header += [f"critical_pair_{k + 1}_magnitude" for k in range(crit.shape[1])]
    rows = [[float(r), float(m), bool(s), float(z), float(g), *map(float, cr)]
            for r, m, s, z, g, cr in zip(rob.values, rob.max_pole_magnitude, rob.stable,
                                         rob.resonant_damping, rob.small_gain_margin, crit,
                                         strict=True)]
    files["robustness.csv"] = _csv(header, rows)
    pole_rows = [[float(r), j, float(p.real), float(p.imag)]
                 for r, ps in zip(rob.values, rob.poles, strict=True)
                 for j, p in enumerate(ps) if np.isfinite(p)]
    files["poles.csv"] = _csv(["ratio", "branch", "real", "imag"], pole_rows)
    files["pole_map.png"] = ap.figure_png(ap.plot_pole_map(rob))
    files["critical_poles.png"] = ap.figure_png(ap.plot_critical_magnitudes(rob))
    for t in tables:
        files[f"tuning_{t.param}.csv"] = t.to_csv()
        files[f"tuning_{t.param}.png"] = ap.figure_png(ap.plot_tuning_table(t))
        if responses:  # Figs. 8-9: the step responses of the sweep overlaid
            runs = tuning_responses(c, t.param, t.values)
            files[f"tuning_{t.param}_responses.png"] = ap.figure_png(ap.plot_step_responses(
                {f"{t.param} = {v:g}": r for v, r in runs.items()}))
    with output_set(out, files) as w:  # the whole set replaced, or none of it
        return [w.write(name, data_) for name, data_ in files.items()]


def _text(s: dict[str, Any]) -> str:
    n, r = s["nominal"], s["robustness"]
    lines = [
        f"nominal    max |z| = {n['max_pole_magnitude']:.6f} "
        f"({'stable' if n['stable'] else 'UNSTABLE'}), resonant pair zeta = "
        f"{n['resonant_damping']:.4f} at {n['resonant_f_hz']:.2f} Hz "
        f"(plant: zeta {n['plant_resonance_damping']:.4f} at {n['plant_resonance_hz']:.2f} Hz)",
        "sensitivity            peak dB   at Hz    Nyquist dB",
    ]
    for k, v in s["sensitivity"].items():
        lines.append(f"  {k:8s} {v['peak_db']:14.2f} {v['peak_hz']:9.2f} {v['nyquist_db']:11.2f}")
    lines.append("J_load ratio   max |z|    stable")
    for ratio, m, st in zip(r["ratios"], r["max_pole_magnitude"], r["stable"], strict=True):
        lines.append(f"  {ratio:8.3f} {m:12.6f}   {'yes' if st else 'NO'}")
    p = s["parameters"]
    if not n["stable"]:
        lines.append("the nominal loop is unstable: no stable parameter interval around the "
                     "nominal plant; the sensitivity functions above are those of an unstable "
                     "loop")
    else:
        lines.append(f"stable J_load ratios (bisection in [{r['search_range'][0]:g}, "
                     f"{r['search_range'][1]:g}]): {r['min_stable_ratio']:.6g} .. "
                     f"{r['max_stable_ratio']:.6g}")
        for k in RATIO_PARAMS:
            if k in p:
                lines.append(f"stable {k} ratios: {p[k]['min_stable_ratio']:.4g} .. "
                             f"{p[k]['max_stable_ratio']:.4g}")
        lines.append(f"largest stable dead time: {p['dead_time']['max_stable']} samples "
                     f"(nominal {p['dead_time']['nominal']})")
    lines.append(f"Np,min (eq. 16) = {s['Np_min']['Np_min']}")
    for t in s.get("tuning", {}).values():
        lines.append(f"tuning sweep of {t['param']}: see --json or --out")
    return "\n".join(lines)


@click.command(short_help="Sensitivities (eqs. 20-22), J_load robustness (Fig. 6), tuning.")
@config_options
@output_options
@click.option("--tune", "tune", multiple=True, metavar="PARAM=V1,V2,...",
              help="Tuning sweep of delta, lam, Np, Nu, tau or n (repeatable), "
                   "e.g. --tune delta=0.4,1,5.")
@click.option("--simulate", is_flag=True,
              help="Add step metrics from a closed-loop simulation to the tuning sweeps "
                   "(and, with --out, their step responses overlaid).")
@click.option("--require-robust", is_flag=True,
              help="Exit 1 unless every J_load ratio of the grid is stable.")
@executor_options
@handle_errors
def analyze(config_path: str | None, preset: str | None, overrides: tuple[str, ...],
            as_json: bool, out_dir: str | None, quiet: bool, tune: tuple[str, ...],
            simulate: bool, require_robust: bool, scheduler: str | None,
            workers: int | None) -> None:
    """Sensitivity functions (Fig. 4), robustness against J_load and other plant variations
    (Fig. 6), tuning sweeps (Figs. 8-9) of a configured GPC design."""
    c = load_config(config_path, preset, overrides)
    sweeps = [parse_tune(t) for t in tune]
    out = prepare_out_dir(out_dir)
    check_workers(workers)
    addr = scheduler_address(c, scheduler)  # the tuning sweeps fan out (one task per value)
    with (open_executor(c, addr, workers) if addr or workers else nullcontext()) as ex:
        study = analysis_study(c, sweeps, simulate=simulate, executor=ex)
    d, sens, rob, tables, s = (study.design, study.sensitivity, study.robustness, study.tables,
                               study.summary)
    if out is not None:
        paths = write_outputs(out, c, d, sens, rob, tables, responses=simulate)
        if not quiet and not as_json:
            click.echo(f"wrote {len(paths)} files to {out}", err=True)
    if as_json:
        echo_json(s)
    elif not quiet:
        click.echo(_text(s))
    if require_robust and not all(s["robustness"]["stable"]):
        sys.exit(EXIT_FAILED)
