"""``gpcdrive tune``: robust auto-tuning of the GPC over the uncertainty set of ``[tune]``.

Exit codes: 0 a verified design meets the spec, 1 the search ran but nothing met the spec (the
least-violating design is still reported), 2 bad input.
"""

from __future__ import annotations

import csv
import io
import json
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
    output_set,
    prepare_out_dir,
)
from gpcdrive.errors import ConfigError
from gpcdrive.report import tune_report as tr
from gpcdrive.tune.evaluate import TuneProblem, comparison_runs
from gpcdrive.tune.search import PARETO_KEYS
from gpcdrive.tune.search import tune as run_tune
from gpcdrive.tune.spec import PAPER_OPERATING_POINT, PARAMETERS


def _candidates_csv(pareto_search: list[dict[str, Any]]) -> str:
    """Parameters and objectives of every Pareto member (header only if there is none)."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=[*PARAMETERS, *PARETO_KEYS], extrasaction="ignore")
    w.writeheader()
    w.writerows(pareto_search)
    return buf.getvalue()


def _text(s: dict[str, Any]) -> str:
    st = s["settings"]
    lines = [
        f"tune       {s['candidates_evaluated']} candidates ({s['candidates_coarse']} coarse), "
        f"{s['candidates_feasible']} feasible, {s['search_time_s']:.1f} s "
        f"({s['candidates_per_s']:.0f}/s)",
        f"chosen     Np = {st['Np']}, Nu = {st['Nu']}, lam = {st['lam']:.6g}, "
        f"delta = {st['delta']:.6g}"
        + (f" x (k/N)^{st['delta_ramp']:.3g}" if st["delta_ramp"] else "")
        + f", T = (1 - {st['tau']:.6g} z^-1)^{st['T_order']}"
        + ("" if s["found"] else "   (DOES NOT MEET THE SPEC: " + ", ".join(s["reasons"]) + ")"),
    ]
    for name, v in (("tuned", s), ("paper", s["paper_operating_point"]),
                    ("PI", s["pi_baseline"])):
        lines.append(
            f"{name:<10} max|z| {v['max_pole_magnitude_over_set']:.6f}, zeta res/all "
            f"{v['min_damping_over_set']:.3f}/{v['min_damping_all_modes_over_set']:.3f}, "
            f"overshoot {v['overshoot_pct']:.3g} %, settling "
            f"{v['settling_time_s'] * 1e3:.4g} ms, M_shaft {v['peak_shaft_torque_Nm']:.4g} Nm, "
            f"S_un {v['S_un_peak_db']:.3g} dB -> {'meets' if v['verified'] else 'fails'} spec")
    lines.append(f"pareto     {s['pareto_size']} members on the search grid, "
                 f"{len(s['pareto'])} re-verified and passing, "
                 f"{s['pareto_rejected_on_verification']} failed the re-verification")
    return "\n".join(lines)


@click.command(short_help="Robust auto-tuning over the J_load uncertainty set.")
@config_options
@output_options
@click.option("--workers", type=int, default=None, metavar="N",
              help="Worker processes (overrides tune.workers; 1: in this process).")
@handle_errors
def tune(config_path: str | None, preset: str | None, overrides: tuple[str, ...],
         as_json: bool, out_dir: str | None, quiet: bool, workers: int | None) -> None:
    """Search GPC settings (Np, Nu, lambda, tau, T order) that meet [tune]'s spec on every
    plant of the uncertainty set; re-verify by analysis and simulation (incl. backlash)."""
    c = load_config(config_path, preset, overrides)
    if workers is not None and workers < 1:
        raise ConfigError(f"--workers = {workers} is invalid: allowed an integer >= 1")
    problem = TuneProblem.from_config(c)
    out = prepare_out_dir(out_dir)
    t = c["tune"]
    n_workers = workers if workers is not None else (t["workers"] or os.cpu_count() or 1)
    log = None if (quiet or as_json) else (lambda m: click.echo(m, err=True))
    s = run_tune(problem, n_samples=t["samples"], refine_budget=t["refine_budget"],
                 n_starts=t["refine_starts"], seed=t["seed"], workers=n_workers,
                 progress=not quiet and not as_json and sys.stderr.isatty(),
                 verify_points=c["analysis"]["ratio_points"], max_pareto=t["max_pareto"],
                 log=log)
    if out is not None:
        _write_outputs(out, s, problem, c)
    if as_json:
        echo_json(s)
    else:
        click.echo(_text(s))
        if out is not None:
            click.echo(f"wrote      {out / 'tune.json'}, {out / 'report.html'}, "
                       f"{out / 'pareto.png'}, {out / 'responses.png'}, "
                       f"{out / 'tuned.toml'} (use with --config)")
    if not s["found"]:
        sys.exit(EXIT_FAILED)


def tuned_config(c: Any, problem: TuneProblem, cand: dict[str, Any]) -> Any:
    """The configuration ``c`` with its ``[gpc]`` section set to the tuned candidate, ready
    for ``--config`` of every other command (SI weights; explicit δ(j) for a δ ramp)."""
    st = problem.space.settings(cand, c["control"]["dead_time"])
    delta = list(st.delta) if isinstance(st.delta, tuple) else st.delta
    return c.with_overrides({"gpc.Np": st.N_p, "gpc.Nu": st.N_u, "gpc.lam": st.lam,
                             "gpc.delta": delta, "gpc.tau": cand["tau"],
                             "gpc.T_order": int(cand["T_order"]),
                             "gpc.T": None, "gpc.N1": None, "gpc.N2": None,
                             "gpc.scaling": "si"})


def _write_outputs(out: Any, s: dict[str, Any], problem: TuneProblem, c: Any) -> None:
    cand = {k: s["settings"][k] for k in ("Np", "Nu", "lam", "delta", "tau", "T_order",
                                           "delta_ramp")}
    runs = comparison_runs(problem, {"tuned": cand, "paper": dict(PAPER_OPERATING_POINT),
                                     "pi": None}, s["verify_ratio_points"])
    summaries = {"tuned": s, "paper": s["paper_operating_point"], "pi": s["pi_baseline"]}
    files = {
        "pareto.png": tr.figure_png(tr.plot_pareto(s["pareto_search"], summaries, s["pareto"])),
        "robustness.png": tr.figure_png(tr.plot_robustness(summaries)),
        "responses.png": tr.figure_png(tr.plot_runs(runs)),
        "pareto.csv": _candidates_csv(s["pareto_search"]),
        "report.html": tr.render_report(
            s, runs, c.to_toml(),
            {"gpcdrive": __version__,
             "generated": datetime.now(UTC).isoformat(timespec="seconds")}),
        "tune.json": json.dumps(jsonable(s), indent=1, allow_nan=False),
        "tuned.toml": tuned_config(c, problem, cand).to_toml(),
    }
    with output_set(out, files) as w:  # the whole set replaced, or none of it
        for name, data in files.items():
            w.write(name, data)
