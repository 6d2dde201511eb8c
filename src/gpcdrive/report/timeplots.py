"""Time-response figures of simulation runs (paper Fig. 7 style): speed, i_sq*, shaft torque.

Compute in :mod:`gpcdrive.sim`, plot here; every function returns a
:class:`matplotlib.figure.Figure` (no pyplot state), see ``figure_png`` for PNG bytes.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from gpcdrive.report.png import figure_png

__all__ = ["figure_png", "plot_time_response", "plot_comparison"]


def _window(t: np.ndarray, t_window: tuple[float, float] | None) -> np.ndarray | slice:
    if t_window is None:
        return slice(None)
    return (t >= t_window[0]) & (t <= t_window[1])


def plot_time_response(result: Any, t_window: tuple[float, float] | None = None,
                       title: str | None = None, show_twist: bool | None = None) -> Figure:
    """One run: (a) reference, motor, load and measured speed (rad/s), (b) i_sq* (and the
    realised i_sq) (A) with the limit, (c) shaft torque (Nm); (d) the shaft twist with the
    backlash gap when the plant has one (``show_twist`` forces it on/off)."""
    cfg = result.config if isinstance(result.config, dict) else {}
    gap_deg = cfg.get("plant", {}).get("backlash_deg", 0.0)
    if show_twist is None:
        show_twist = gap_deg > 0
    n_ax = 4 if show_twist else 3
    fig = Figure(figsize=(7.0, 2.2 * n_ax + 0.4))
    axes = fig.subplots(n_ax, 1, sharex=True)
    sel = _window(result.t, t_window)
    t = result.t[sel]
    ax = axes[0]
    ax.plot(t, result.w_ref[sel], "k--", lw=0.9, label="reference")
    if not np.array_equal(result.w_meas, result.w_drive):
        ax.plot(t, result.w_meas[sel], color="0.7", lw=0.6, label="measured")
    ax.plot(t, result.w_drive[sel], lw=1.2, label="motor")
    ax.plot(t, result.w_load[sel], lw=1.0, label="load")
    ax.set_ylabel("speed (rad/s)")
    ax.legend(fontsize=8, ncol=4)
    ax = axes[1]
    ax.plot(t, result.i_sq_ref[sel], lw=1.0, label="i_sq*")
    if "i_sq" in result.extra and not np.array_equal(result.extra["i_sq"], result.i_sq_ref):
        ax.plot(t, np.asarray(result.extra["i_sq"])[sel], lw=0.8, label="i_sq")
    i_max = cfg.get("control", {}).get("i_max")
    if i_max is not None:
        for s in (-1, 1):
            ax.axhline(s * i_max, color="r", lw=0.6, ls=":")
    ax.set_ylabel("current (A)")
    ax.legend(fontsize=8)
    axes[2].plot(t, result.M_shaft[sel], lw=1.0)
    axes[2].set_ylabel("shaft torque (Nm)")
    if show_twist:
        ax = axes[3]
        ax.plot(t, np.degrees(result.twist[sel]), lw=1.0)
        for s in (-1, 1):
            ax.axhline(s * gap_deg / 2, color="r", lw=0.6, ls=":")
        ax.set_ylabel("twist (deg)")
    for a in axes:
        a.grid(True, lw=0.3)
    axes[-1].set_xlabel("t (s)")
    if title is None:
        sim = cfg.get("sim", {})
        title = f"{sim.get('controller', '?')} speed control"
        if gap_deg:
            title += f", backlash {gap_deg:g}°"
    axes[0].set_title(title, fontsize=10)
    fig.tight_layout()
    return fig


def plot_comparison(runs: Mapping[str, Any], t_window: tuple[float, float] | None = None,
                    title: str | None = None) -> Figure:
    """Several runs overlaid (e.g. ``{"GPC": r1, "PI": r2}``): motor speed, i_sq*, shaft
    torque — the GPC/PI comparison on the same plant, limits and disturbances."""
    fig = Figure(figsize=(7.0, 7.0))
    axes = fig.subplots(3, 1, sharex=True)
    first = True
    for label, r in runs.items():
        sel = _window(r.t, t_window)
        if first:
            axes[0].plot(r.t[sel], r.w_ref[sel], "k--", lw=0.8, label="reference")
            first = False
        axes[0].plot(r.t[sel], r.w_drive[sel], lw=1.1, label=label)
        axes[1].plot(r.t[sel], r.i_sq_ref[sel], lw=1.0, label=label)
        axes[2].plot(r.t[sel], r.M_shaft[sel], lw=1.0, label=label)
    for ax, lab in zip(axes, ("motor speed (rad/s)", "i_sq* (A)", "shaft torque (Nm)"),
                       strict=True):
        ax.set_ylabel(lab)
        ax.grid(True, lw=0.3)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("t (s)")
    if title:
        axes[0].set_title(title, fontsize=10)
    fig.tight_layout()
    return fig
