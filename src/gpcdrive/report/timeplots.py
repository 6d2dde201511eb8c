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

__all__ = ["coinciding", "figure_png", "plot_comparison", "plot_time_response"]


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
    fig = Figure(figsize=(8.4, 2.2 * n_ax + 0.4))
    axes = fig.subplots(n_ax, 1, sharex=True)
    sel = _window(result.t, t_window)
    t = result.t[sel]
    ax = axes[0]
    ax.plot(t, result.w_ref[sel], "k--", lw=0.9, label="reference")
    if not np.array_equal(result.w_meas, result.w_drive):
        ax.plot(t, result.w_meas[sel], color="0.7", lw=0.6, label="measured")
    ax.plot(t, result.w_drive[sel], lw=1.4, label="motor")
    ax.plot(t, result.w_load[sel], lw=1.0, ls="--", label="load")
    ax.set_ylabel("speed (rad/s)")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    ax = axes[1]
    ax.plot(t, result.i_sq_ref[sel], lw=1.8, label="i_sq*")
    if "i_sq" in result.extra and not np.array_equal(result.extra["i_sq"], result.i_sq_ref):
        # dashed and thinner: i_sq follows i_sq* one dead time later and nearly covers it
        ax.plot(t, np.asarray(result.extra["i_sq"])[sel], lw=0.9, ls="--",
                label="i_sq (realised)")
    i_max = cfg.get("control", {}).get("i_max")
    if i_max is not None:
        for s in (-1, 1):
            ax.axhline(s * i_max, color="r", lw=0.6, ls=":")
    ax.set_ylabel("current (A)")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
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


STYLES = ("-", "--", ":", "-.")
"""Line styles of overlaid runs, so coinciding traces stay visible (widths decrease too)."""


def coinciding(runs: Mapping[str, Any], signal: str, rel_tol: float = 1e-3,
               t_window: tuple[float, float] | None = None) -> list[list[str]]:
    """Groups (of two or more labels) of runs whose ``signal`` coincides to within ``rel_tol``
    of the signal's range over all runs (max |difference|), e.g. ``[["δ = 0.4", "δ = 1"]]``.

    Examples
    --------
    >>> from types import SimpleNamespace as NS
    >>> t = np.linspace(0, 1, 11)
    >>> runs = {"a": NS(t=t, w_drive=t), "b": NS(t=t, w_drive=t + 1e-6),
    ...         "c": NS(t=t, w_drive=2 * t)}
    >>> coinciding(runs, "w_drive")
    [['a', 'b']]
    """
    labels = list(runs)
    sig = {k: np.asarray(getattr(r, signal))[_window(r.t, t_window)] for k, r in runs.items()}
    allv = np.concatenate([v[np.isfinite(v)] for v in sig.values()] or [np.zeros(1)])
    span = float(np.max(allv) - np.min(allv)) if allv.size else 0.0
    tol = rel_tol * (span if span > 0 else 1.0)
    groups: list[list[str]] = []
    used: set[str] = set()
    for i, a in enumerate(labels):
        if a in used:
            continue
        g = [a]
        for b in labels[i + 1:]:
            if b not in used and sig[a].shape == sig[b].shape and \
                    float(np.max(np.abs(sig[a] - sig[b]))) <= tol:
                g.append(b)
        if len(g) > 1:
            groups.append(g)
            used.update(g)
    return groups


def plot_comparison(runs: Mapping[str, Any], t_window: tuple[float, float] | None = None,
                    title: str | None = None) -> Figure:
    """Several runs overlaid (e.g. ``{"GPC": r1, "PI": r2}``): motor speed, i_sq*, shaft
    torque — the GPC/PI comparison on the same plant, limits and disturbances. Each run has
    its own line style and width (solid and wide first), so coinciding traces stay visible
    (see :func:`coinciding`); the legend sits outside the axes, never over a trace."""
    fig = Figure(figsize=(8.6, 7.0))
    axes = fig.subplots(3, 1, sharex=True)
    first = True
    n = max(len(runs), 1)
    for j, (label, r) in enumerate(runs.items()):
        sel = _window(r.t, t_window)
        if first:
            axes[0].plot(r.t[sel], r.w_ref[sel], color="k", ls=(0, (4, 2)), lw=0.7,
                         label="reference")
            first = False
        st = {"ls": STYLES[j % len(STYLES)], "lw": 2.2 - 1.2 * j / max(n - 1, 1),
              "color": f"C{j % 10}"}
        axes[0].plot(r.t[sel], r.w_drive[sel], label=label, **st)
        axes[1].plot(r.t[sel], r.i_sq_ref[sel], label=label, **st)
        axes[2].plot(r.t[sel], r.M_shaft[sel], label=label, **st)
    for ax, lab in zip(axes, ("motor speed (rad/s)", "i_sq* (A)", "shaft torque (Nm)"),
                       strict=True):
        ax.set_ylabel(lab)
        ax.grid(True, lw=0.3)
    axes[0].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    axes[-1].set_xlabel("t (s)")
    if title:
        axes[0].set_title(title, fontsize=10)
    fig.tight_layout()
    return fig
