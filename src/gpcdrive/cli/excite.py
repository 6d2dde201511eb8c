"""``gpcdrive excite``: the excitation signal of an identification experiment (``[excite]``),
and with ``--simulate`` the simulated closed-loop experiment in the ``identify`` data format.

Files in ``--out``: ``excitation.csv`` (t_s, r_A for the whole experiment), ``spectrum.png``,
``excite.json``; with ``--simulate`` also ``experiment.csv`` (t_s, r_A, i_sq_ref_A, w_M_rad_s,
w_L_rad_s) and ``experiment.png``.
"""

from __future__ import annotations

import json

import click

from gpcdrive.cli.common import (
    config_options,
    echo_json,
    handle_errors,
    jsonable,
    load_config,
    output_options,
    prepare_out_dir,
    write_set,
)
from gpcdrive.errors import ConfigError
from gpcdrive.ident.dataio import columns_csv, read_excitation, to_csv
from gpcdrive.ident.excitation import design_excitation
from gpcdrive.ident.experiment import run_experiment


def _text(s: dict) -> str:
    p = s["predicted"]
    lines = [
        f"excitation {s['signal']}, {s['f_min_hz']:.4g} .. {s['f_max_hz']:.4g} Hz "
        f"({s['lines']} lines), period {s['period_samples']} samples = {s['period_s']:.4g} s, "
        f"{s['periods']} periods = {s['duration_s']:.4g} s",
        f"amplitude  {s['amplitude_A']:.4g} A peak, {s['rms_A']:.4g} A rms (crest factor "
        f"{s['crest_factor']:.3g}), limited by {p['limited_by']}",
        f"predicted  |i_sq*| <= {p['i_sq_peak_A']:.4g} A (limit {p['i_limit_A']:.4g} A x "
        f"{p['current_margin']:g}, working point {p['i_work_A']:.4g} A), |w - w0| <= "
        f"{p['speed_deviation_rad_s']:.4g} rad/s (band {p['speed_band_rad_s']:g})",
    ]
    if "experiment" in s:
        e = s["experiment"]
        lines.append(f"simulated  {e['drive']}: |i_sq*| <= {e['i_sq_peak_A']:.4g} A, |w_M - w0|"
                     f" <= {e['speed_deviation_rad_s']:.4g} rad/s")
    return "\n".join(lines)


@click.command(short_help="Excitation for identification (multisine/PRBS); --simulate runs it.")
@config_options
@output_options
@click.option("--simulate", "simulate_", is_flag=True,
              help="Also simulate the closed-loop experiment on the configured drive "
                   "(sim.drive) and write experiment.csv for `gpcdrive identify`.")
@click.option("--excitation", "excitation_path", default=None, metavar="FILE",
              help="With --simulate: run the experiment with r of this CSV (t_s, r_A at "
                   "control.fs) instead of the designed excitation.")
@handle_errors
def excite(config_path: str | None, preset: str | None, overrides: tuple[str, ...],
           as_json: bool, out_dir: str | None, quiet: bool, simulate_: bool,
           excitation_path: str | None) -> None:
    """Design the excitation of [excite] (Schroeder multisine or PRBS) with an amplitude that
    keeps i_sq* within excite.current_margin x control.i_max and the speed within
    excite.speed_band_rad_s of sim.w0 (predicted on [plant] under the slow PI speed loop)."""
    c = load_config(config_path, preset, overrides)
    out = prepare_out_dir(out_dir)
    ex = design_excitation(c)
    s = ex.summary()
    files: dict[str, str | bytes] = {}
    data = None
    if excitation_path is not None and not simulate_:
        raise ConfigError("--excitation is invalid without --simulate: allowed together")
    if simulate_:
        r = (ex.r if excitation_path is None
             else read_excitation(excitation_path, c["control"]["fs"]))
        data = run_experiment(c, r)
        w0 = c["sim"]["w0"]
        s["experiment"] = {"drive": c["sim"]["drive"], "excitation": excitation_path or "designed",
                           "i_sq_peak_A": float(abs(data.i_sq_ref_A).max()),
                           "speed_deviation_rad_s": float(abs(data.w_M_rad_s - w0).max()),
                           "samples": data.n}
    if out is not None:
        from gpcdrive.report import ident_plots as ip  # noqa: PLC0415  (matplotlib: only here)

        files["excitation.csv"] = columns_csv([("t_s", ex.t), ("r_A", ex.r)])
        files["spectrum.png"] = ip.figure_png(ip.plot_excitation_spectrum(
            ex.r_period, ex.fs, ex.lines, f"{ex.kind}: amplitude spectrum of one period"))
        if data is not None:
            files["experiment.csv"] = to_csv(data)
            files["experiment.png"] = ip.figure_png(ip.plot_experiment(
                data.t_s, data.r_A, data.i_sq_ref_A, data.w_M_rad_s, data.w_L_rad_s,
                s["predicted"]["i_limit_A"]))
        s["files"] = [str(out / n) for n in [*files, "excite.json"]]
        files["excite.json"] = json.dumps(jsonable(s), indent=1, allow_nan=False)
        members = ["excitation.csv", "spectrum.png", "experiment.csv", "experiment.png",
                   "excite.json"]
        write_set(out, files, members)  # the whole set replaced, or none of it
    if as_json:
        echo_json(s)
    elif not quiet:
        click.echo(_text(s))
        for f in s.get("files", []):
            click.echo(f"wrote      {f}")
