"""``gpcdrive identify DATA.csv``: two-mass model + delay from a (closed-loop) experiment.

Files in ``--out``: ``identified.toml`` (the configuration with the identified plant, dead time
and a suggested tune uncertainty set: use it with ``--config``), ``bode.png`` (measured vs
fitted with the coherence), ``validation.png`` and ``identify.json``.
"""

from __future__ import annotations

import json

import click
import numpy as np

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
from gpcdrive.ident.dataio import read_csv
from gpcdrive.ident.fit import identify as run_identify
from gpcdrive.ident.result import identified_config, report


def _ci(ci: list[float], fmt: str = "{:.5g}") -> str:
    return "[" + fmt.format(ci[0]) + ", " + fmt.format(ci[1]) + "]"


def _text(s: dict) -> str:
    p, ci, f = s["plant"], s["ci95"], s["fit"]
    lines = [f"{k:<17}{p[k]:<12.5g} 95 % {_ci(ci[k])}" for k in ("J_drive", "J_load", "c_T",
                                                                 "d_T")]
    lines += [
        f"{'resonance_hz':<17}{s['resonance_hz']:<12.5g} 95 % {_ci(ci['resonance_hz'])}",
        f"{'antiresonance_hz':<17}{s['antiresonance_hz']:<12.5g} 95 % "
        f"{_ci(ci['antiresonance_hz'])}",
        f"{'delay':<17}{s['delay_samples']:<12.4g} samples ({s['delay_s'] * 1e3:.4g} ms "
        f"beyond the ZOH; control.dead_time -> {s['dead_time_samples']})",
        f"fit              {f['n_points']} points {f['f_min_hz']:.4g} .. {f['f_max_hz']:.4g} Hz"
        f" ({f['method']}, {f['n_avg']} averages), median coherence "
        f"{f['coherence_median']:.3f}, reduced chi2 {f['reduced_chi2']:.3g}",
        f"validation       NRMSE {f['nrmse_validation']:.4f} on t = {f['validation_s'][0]:.4g}"
        f" .. {f['validation_s'][1]:.4g} s, {f['time_s']:.2f} s",
    ]
    lines += [f"warning          {w}" for w in s["warnings"]]
    return "\n".join(lines)


@click.command(short_help="Identify J_drive, J_load, c_T, d_T (+ delay) from experiment data.")
@click.argument("data_path", metavar="DATA.csv")
@config_options
@output_options
@handle_errors
def identify(data_path: str, config_path: str | None, preset: str | None,
             overrides: tuple[str, ...], as_json: bool, out_dir: str | None,
             quiet: bool) -> None:
    """Identify the two-mass model of eq. (3) with its loop delay from DATA.csv (columns t_s,
    r_A, i_sq_ref_A, w_M_rad_s[, w_L_rad_s]; closed loop allowed: r is the instrument).
    plant.k_T, control.* and [ident] come from the configuration."""
    c = load_config(config_path, preset, overrides)
    data = read_csv(data_path)
    res = run_identify(data, c)
    s = report(res, c)
    out = prepare_out_dir(out_dir)  # after the identification: no output on bad data
    if out is not None:
        ident_cfg = identified_config(c, res, data.fs)
        from gpcdrive.report import ident_plots as ip  # noqa: PLC0415  (matplotlib: only here)

        fr = res.frf
        f_dense = np.geomspace(max(fr.f_hz.min(), 0.1), fr.f_hz.max(), 2000)
        files: dict[str, str | bytes] = {
            "identified.toml": "# identified by gpcdrive identify " + data_path + "\n"
                               + ident_cfg.to_toml(),
            "bode.png": ip.figure_png(ip.plot_bode_fit(
                fr.f_hz, fr.G, fr.coherence, res.used, f_dense, res.G_fit(f_dense),
                res.plant.resonance_hz, res.plant.antiresonance_hz)),
            "validation.png": ip.figure_png(ip.plot_validation(
                res.validation["t_s"], res.validation["w_meas"], res.validation["w_model"],
                res.fit["nrmse_validation"])),
        }
        s["files"] = [str(out / n) for n in [*files, "identify.json"]]
        files["identify.json"] = json.dumps(jsonable(s), indent=1, allow_nan=False)
        write_set(out, files)  # the whole set replaced, or none of it
    if as_json:
        echo_json(s)
    elif not quiet:
        click.echo(_text(s))
        for f in s.get("files", []):
            click.echo(f"wrote            {f}")
