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
    prepare_out_dir,
    write_set,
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
from gpcdrive.fileio import csv_cell, unit_header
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
    w.writerows([csv_cell(x) for x in row] for row in rows)  # no repr artefacts
    return buf.getvalue()


def write_outputs(out: Path, c: Config, d: GPCDesign, sens: SensitivityResult,
                  rob: RobustnessResult, tables: list[TuningTable],
                  responses: bool = False) -> list[Path]:
    """PNG figures and CSV tables into ``out`` (each file written atomically); with
    ``responses`` also the simulated step responses of each tuning sweep (Figs. 8-9)."""
    files: dict[str, bytes | str] = {}
    cols, data = sens.table()
    sens_units = {f"{n}_db": u for n, u in SENS_UNITS.items()}
    files["sensitivity.csv"] = _csv([unit_header(c, sens_units) for c in cols], data.tolist())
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
    files["robustness.csv"] = _csv([f"{h} [-]" for h in header], rows)  # all dimensionless
    pole_rows = [[float(r), j, float(p.real), float(p.imag)]
                 for r, ps in zip(rob.values, rob.poles, strict=True)
                 for j, p in enumerate(ps) if np.isfinite(p)]
    files["poles.csv"] = _csv(["ratio [-]", "branch [-]", "real [-]", "imag [-]"], pole_rows)
    files["pole_map.png"] = ap.figure_png(ap.plot_pole_map(rob))
    files["critical_poles.png"] = ap.figure_png(ap.plot_critical_magnitudes(rob))
    for t in tables:
        files[f"tuning_{t.param}.csv"] = t.to_csv()
        files[f"tuning_{t.param}.png"] = ap.figure_png(ap.plot_tuning_table(t))
        if responses:  # Figs. 8-9: the step responses of the sweep overlaid
            runs = tuning_responses(c, t.param, t.values)
            files[f"tuning_{t.param}_responses.png"] = ap.figure_png(ap.plot_step_responses(
                {f"{t.param} = {v:g}": r for v, r in runs.items()}))
    return write_set(out, files)  # the whole set replaced, or none of it


SENS_UNITS = {"S_un": "dB (A per rad/s)", "CS": "dB (A per rad/s)"}
"""Units of the sensitivity magnitudes (the others are dimensionless: dB)."""

SMALL_MARGIN = 0.2
"""A stable parameter interval ending within 20 % of the nominal value is flagged in words."""


def _aligned(header: list[str], rows: list[list[str]], indent: str = "  ") -> list[str]:
    """Text table: every column as wide as its widest cell, the header aligned with it."""
    w = [max(len(x) for x in col) for col in zip(header, *rows, strict=True)]
    return [indent + "  ".join(c.ljust(k) if i == 0 else c.rjust(k)
                               for i, (c, k) in enumerate(zip(r, w, strict=True))).rstrip()
            for r in [header, *rows]]


def _bound(v: float, limit: float, side: str) -> str:
    """A stable-interval end; "≥ 4 (search limit)" when it is the end of the search range."""
    if abs(v - limit) <= 1e-9 * max(abs(limit), 1.0):
        return f"{'≥' if side == 'hi' else '≤'} {v:.4g} (search limit)"
    return f"{v:.4g}"


def margin_words(s: dict[str, Any]) -> str | None:
    """The small robustness margins of an analyze summary in words, e.g. "+9.5 % c_T,
    −11 % J_drive or one more sample of dead time destabilises this design" (None if no
    interval ends within :data:`SMALL_MARGIN` of the nominal plant)."""
    p, r = s["parameters"], s["robustness"]
    items: list[str] = []
    ends = {"J_load": (r["min_stable_ratio"], r["max_stable_ratio"],
                       r.get("min_boundary_found", True), r.get("max_boundary_found", True))}
    lo_lim, hi_lim = p["search_range"]
    for k in RATIO_PARAMS:
        if k in p:
            lo, hi = p[k]["min_stable_ratio"], p[k]["max_stable_ratio"]
            ends[k] = (lo, hi, lo > lo_lim * (1 + 1e-9), hi < hi_lim * (1 - 1e-9))
    for k, (lo, hi, lo_found, hi_found) in ends.items():
        if not (np.isfinite(lo) and np.isfinite(hi)):
            continue
        if hi_found and hi - 1.0 < SMALL_MARGIN:
            items.append(f"+{(hi - 1.0) * 100:.2g} % {k}")
        if lo_found and 1.0 - lo < SMALL_MARGIN:
            items.append(f"−{(1.0 - lo) * 100:.2g} % {k}")
    dt = p["dead_time"]
    if dt["max_stable"] == dt["nominal"] and dt["nominal"] < dt["searched_up_to"]:
        items.append("one more sample of dead time")
    if not items:
        return None
    listed = items[0] if len(items) == 1 else ", ".join(items[:-1]) + " or " + items[-1]
    return f"small margins: {listed} destabilises this design"


def _text(s: dict[str, Any]) -> str:
    n, r = s["nominal"], s["robustness"]
    lines = [
        f"nominal loop: max |z| = {n['max_pole_magnitude']:.6f} "
        f"({'stable' if n['stable'] else 'UNSTABLE'}), resonant pair ζ = "
        f"{n['resonant_damping']:.4f} at {n['resonant_f_hz']:.2f} Hz "
        f"(plant: ζ = {n['plant_resonance_damping']:.4f} at {n['plant_resonance_hz']:.2f} Hz)",
        "",
        "sensitivity functions (eqs. 20-22 and the standard S, T, CS):",
    ]
    rows = [[k, f"{v['peak_db']:.2f}", f"{v['peak_hz']:.2f}", f"{v['nyquist_db']:.2f}",
             SENS_UNITS.get(k, "dB")] for k, v in s["sensitivity"].items()]
    lines += _aligned(["function", "peak", "at [Hz]", "at Nyquist", "unit of peak, Nyquist"],
                      rows)
    lines += ["", "closed-loop poles over the J_load ratio grid (design kept nominal):"]
    rows = [[f"{ratio:.3f}", f"{m:.6f}", "yes" if st else "NO"]
            for ratio, m, st in zip(r["ratios"], r["max_pole_magnitude"], r["stable"],
                                    strict=True)]
    lines += _aligned(["J_load ratio", "max |z|", "stable"], rows)
    lines.append("")
    p = s["parameters"]
    if not n["stable"]:
        lines.append("the nominal loop is unstable: no stable parameter interval around the "
                     "nominal plant; the sensitivity functions above are those of an unstable "
                     "loop")
    else:
        lo_s, hi_s = r["search_range"]
        lines.append(f"stable intervals (real / nominal, bisection; J_load searched in "
                     f"[{lo_s:g}, {hi_s:g}], the others in [{p['search_range'][0]:g}, "
                     f"{p['search_range'][1]:g}]):")
        rows = [["J_load",
                 _bound(r["min_stable_ratio"], lo_s, "lo") if not r["min_boundary_found"]
                 else f"{r['min_stable_ratio']:.6g}",
                 _bound(r["max_stable_ratio"], hi_s, "hi") if not r["max_boundary_found"]
                 else f"{r['max_stable_ratio']:.6g}"]]
        for k in RATIO_PARAMS:
            if k in p:
                rows.append([k, _bound(p[k]["min_stable_ratio"], p["search_range"][0], "lo"),
                             _bound(p[k]["max_stable_ratio"], p["search_range"][1], "hi")])
        lines += _aligned(["parameter", "from", "to"], rows)
        dt = p["dead_time"]
        top = (f"≥ {dt['max_stable']} (search limit)" if dt["max_stable"] >= dt["searched_up_to"]
               else str(dt["max_stable"]))
        lines.append(f"largest stable dead time: {top} samples (nominal {dt['nominal']})")
        words = margin_words(s)
        if words:
            lines.append(words)
    lines.append(f"Np,min (eq. 16) = {s['Np_min']['Np_min']} samples")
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
