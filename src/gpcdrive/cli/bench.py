"""``gpcdrive bench``: design time and per-step time of both runtime forms on this machine.

The full benchmark suite (simulation, C code, FOC drive, tuner) is ``python
benchmarks/run_all.py`` in a source checkout; this command is the quick in-package part.
"""

from __future__ import annotations

import time

import click
from tqdm import tqdm

from gpcdrive.cli.common import config_options, echo_json, handle_errors, load_config
from gpcdrive.design.gpc import design_gpc
from gpcdrive.studies.tuning import computation_time_table


def _parse_np(text: str) -> list[int]:
    try:
        vals = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise click.BadParameter(f"{text!r}: allowed a comma-separated list of integers >= 1",
                                 param_hint="--np") from None
    if not vals or min(vals) < 1:
        raise click.BadParameter(f"{text!r}: allowed a comma-separated list of integers >= 1",
                                 param_hint="--np")
    return vals


@click.command("bench",
               short_help="Time the design and one step of both runtime forms vs Np.")
@config_options
@click.option("--np", "np_text", default="150,200,600,1000", show_default=True,
              help="Prediction horizons to time.")
@click.option("--steps", "n_steps", default=20000, show_default=True,
              type=click.IntRange(100, 10_000_000), help="Controller steps per measurement.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object on stdout.")
@click.option("--quiet", is_flag=True, help="No progress bar.")
@handle_errors
def bench(config_path: str | None, preset: str | None, overrides: tuple[str, ...],
          np_text: str, n_steps: int, as_json: bool, quiet: bool) -> None:
    """Time the GPC design and one control step of the RST form and the literal law vs Np."""
    c = load_config(config_path, preset, overrides)
    nps = _parse_np(np_text)
    # every horizon validated and designed once before the progress bar starts: bad input
    # gives one error line, never a bar followed by an error
    prepared = []
    for Np in nps:
        cn = c.with_overrides({"gpc.Np": Np})
        model, settings = cn.model(), cn.gpc_settings()
        design_gpc(model, settings, warn_unstable=False)
        prepared.append((Np, cn, model, settings))
    rows = []
    for Np, cn, model, settings in tqdm(prepared, desc="bench", disable=quiet, leave=False):
        best = float("inf")
        for _ in range(20):  # the design alone (discretisation is done once per plant)
            t0 = time.perf_counter()
            design_gpc(model, settings, warn_unstable=False)
            best = min(best, time.perf_counter() - t0)
        row = computation_time_table(cn, [Np], n_steps=n_steps, repeat=5)[0]
        row["design_ms"] = best * 1e3
        rows.append(row)
    if as_json:
        echo_json({"fs_hz": c["control"]["fs"], "rows": rows})
        return
    click.echo(f"{'Np':>6} {'design [ms]':>12} {'RST [us]':>10} {'literal [us]':>13} "
               f"{'literal/RST':>12}")
    for r in rows:
        click.echo(f"{r['Np']:>6} {r['design_ms']:>12.4f} {r['t_rst_us']:>10.3f} "
                   f"{r['t_time_domain_us']:>13.3f} {r['ratio']:>12.2f}")
