"""``gpcdrive simulate``: one closed-loop run; metrics on stdout, CSV + PNG (+ NPZ) to --out."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import click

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
from gpcdrive.sim.result import SimulationResult

COLUMNS = (("overshoot_pct", "overshoot %", "{:.2f}"), ("settling_text", "t_settle (2 %)", "{}"),
           ("rise_time_s", "t_rise s", "{:.4f}"), ("peak_shaft_torque_Nm", "M_shaft,max Nm",
                                                   "{:.3f}"),
           ("peak_current_A", "i_sq,max A", "{:.3f}"), ("iae", "IAE rad", "{:.4g}"),
           ("final_speed_error", "e_final rad/s", "{:.3g}"), ("stable", "stable", "{}"))


def _cell(v: Any, fmt: str) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    return fmt.format(v)


def metrics_table(m: dict[str, Any]) -> str:
    """Plain-text table: one row per reference step, then the worst over all steps and the
    run verdict with its reason (the linear poles and the simulation's evidence)."""
    head = ["step"] + [h for _, h, _ in COLUMNS]
    rows = []
    for s in m["steps"]:
        step = f"{s['w_from']:g} -> {s['w_to']:g} rad/s @ {s['t_step_s']:g} s"
        rows.append([step] + [_cell(s[k], f) for k, _, f in COLUMNS])
    if len(m["steps"]) > 1:
        worst = {k: m.get(f"worst_{k}") for k, _, _ in COLUMNS}
        worst["settling_text"] = m.get("worst_settling_text")
        worst["stable"] = m["stable"]
        rows.append(["worst over all steps"] + [_cell(worst[k], f) for k, _, f in COLUMNS])
    widths = [max(len(r[i]) for r in [head, *rows]) for i in range(len(head))]
    lines = ["  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in [head, *rows]]
    lines.append(f"run: {'stable' if m['stable'] else 'NOT stable'}, peak |M_shaft| "
                 f"{_cell(m['run_peak_shaft_torque_Nm'], '{:.3f}')} Nm, peak |i_sq*| "
                 f"{_cell(m['run_peak_current_A'], '{:.3f}')} A")
    if m.get("stability_reason"):
        lines.append(m["stability_reason"])
    return "\n".join(lines)


OUTPUT_SET = ("sim.csv", "sim.png", "sim.npz")
"""The files of one ``simulate --out`` run: replaced together (a stale sim.npz is removed)."""


def write_outputs(result: SimulationResult, out_dir: str | Path, npz: bool = False
                  ) -> list[str]:
    """Write ``sim.csv`` and ``sim.png`` (and ``sim.npz``) to ``out_dir`` as one output set
    (all replaced or none, see :func:`gpcdrive.fileio.output_set`); returns the paths."""
    from gpcdrive.report.timeplots import figure_png  # noqa: PLC0415  (matplotlib: only here)

    files: dict[str, bytes | str] = {"sim.csv": result.csv_text(),
                                     "sim.png": figure_png(result.plot())}
    if npz:
        files["sim.npz"] = result.npz_bytes()
    return [str(p) for p in write_set(out_dir, files, OUTPUT_SET)]


@click.command(short_help="Simulate one closed-loop run: metrics, CSV + PNG (or --json).")
@config_options
@output_options
@click.option("--npz", is_flag=True, help="Also write sim.npz (all signals + config) to --out.")
@click.option("--require-stable", is_flag=True,
              help="Exit 1 if the run is not stable: a closed-loop pole of the simulated loop's "
                   "linear part on or outside the unit circle, or a simulated response that "
                   "does not converge.")
@handle_errors
def simulate(config_path: str | None, preset: str | None, overrides: tuple[str, ...],
             as_json: bool, out_dir: str | None, quiet: bool, npz: bool,
             require_stable: bool) -> None:
    """Simulate the closed loop of a configuration and print its step metrics (or --json).

    Keys of the run (--set KEY=VALUE; all of them: `gpcdrive config show`):
    sim.drive ("two_mass" or "foc": the full induction machine + R-FOC drive),
    sim.controller ("gpc" or "pi"), plant.backlash_deg, sim.t_end, sim.w0, sim.steps,
    sim.substeps, sim.current_loop ("deadtime"/"first_order"), sim.noise_std_rad_s,
    sim.encoder_lines, sim.load_steps, sim.J_load_ratio, [pi].

    Example: gpcdrive simulate --set sim.drive=foc --set sim.controller=pi --out out/run
    """
    c = load_config(config_path, preset, overrides)
    out = prepare_out_dir(out_dir)
    result = c.simulate()
    m = result.metrics()
    files = write_outputs(result, out, npz) if out is not None else []
    if as_json:
        echo_json({**m, "files": files})
    elif not quiet:
        click.echo(metrics_table(m))
        for f in files:
            click.echo(f"wrote {f}")
    if require_stable and not m["stable"]:
        click.echo(f"--require-stable: {m['stability_reason']}", err=True)
        sys.exit(EXIT_FAILED)
