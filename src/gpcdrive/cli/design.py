"""``gpcdrive design``: plant figures, CARIMA model, GPC gains, RST form, closed-loop poles."""

from __future__ import annotations

import sys

import click
import numpy as np

from gpcdrive.cli.common import (
    EXIT_FAILED,
    config_options,
    echo_json,
    handle_errors,
    load_config,
)
from gpcdrive.studies.summary import design_summary


def _fmt(a: np.ndarray) -> str:
    return "[" + ", ".join(f"{x:.10g}" for x in np.asarray(a)) + "]"


@click.command(short_help="Design the GPC: model, K, R, S, closed-loop poles (or --json).")
@config_options
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object on stdout.")
@click.option("--require-stable", is_flag=True, help="Exit 1 if the nominal loop is unstable.")
@handle_errors
def design(config_path: str | None, preset: str | None, overrides: tuple[str, ...],
           as_json: bool, require_stable: bool) -> None:
    """Design the GPC of a configuration and print its summary (or --json)."""
    c = load_config(config_path, preset, overrides)
    d = c.design()
    s = design_summary(c, d)
    if as_json:
        echo_json(s)
    else:
        mags = np.sort(np.abs(d.rst.poles()))[::-1]
        lines = [
            f"plant      resonance {s['resonance_hz']:.2f} Hz, antiresonance "
            f"{s['antiresonance_hz']:.2f} Hz, damping ratio {s['resonance_damping']:.4f}",
            f"           T_drive {s['time_constants_s']['T_drive']*1e3:.1f} ms, T_load "
            f"{s['time_constants_s']['T_load']*1e3:.1f} ms, T_C "
            f"{s['time_constants_s']['T_C']*1e6:.1f} us, Np,min (eq. 16) = {s['Np_min']}",
            f"model      Ts = {s['Ts']*1e6:.2f} us, d = {s['d']}",
            f"           A = {_fmt(d.model.A)}",
            f"           B = {_fmt(d.model.B)}",
            f"gpc        N1 = {d.N1}, N2 = {d.N2}, Nu = {d.settings.N_u}, T = {_fmt(d.T)}",
            f"           reference gain sum(K) = {s['reference_gain']:.10g} A/(rad/s)",
            f"rst        R = {_fmt(d.rst.R)}",
            f"           S = {_fmt(d.rst.S)}",
            f"poles      max |z| = {s['max_pole_magnitude']:.6f} -> "
            f"{'stable' if s['stable'] else 'UNSTABLE'}",
            "           |z| = " + ", ".join(f"{m:.6f}" for m in mags),
        ]
        click.echo("\n".join(lines))
    if require_stable and not s["stable"]:
        sys.exit(EXIT_FAILED)
