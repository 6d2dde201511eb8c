"""Figures and the HTML page of ``gpcdrive tune --out DIR``.

Compute in :mod:`gpcdrive.tuner`, plot here: the Pareto set, the robustness figures over the
J_load ratio (tuned vs the paper's operating point vs the PI baseline) and the simulations of
every plant of the set for each controller. Every function returns a Figure (no pyplot).
"""

from __future__ import annotations

import html
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from gpcdrive.report.analysis_plots import figure_png
from gpcdrive.report.html import Claim, Section, Table, render

LABELS = {"tuned": "tuned GPC", "paper": "paper operating point", "pi": "PI baseline",
          "pi_tuned": "tuned PI", "pi_baseline": "PI baseline"}
COLORS = {"tuned": "tab:blue", "paper": "tab:red", "pi": "tab:green", "pi_tuned": "tab:orange",
          "pi_baseline": "tab:green"}

FIGURE_WORDS = {"settling_time_s": ("settling time", "ms", 1e3),
                "min_damping_over_set": ("resonant damping", "", 1.0),
                "peak_shaft_torque_Nm": ("peak shaft torque", "Nm", 1.0),
                "S_un_peak_db": ("S_un peak", "dB", 1.0),
                "S_yn_peak_db": ("S_yn peak", "dB", 1.0),
                "S_peak_db": ("|S| peak (inverse modulus margin)", "dB", 1.0),
                "CS_peak_db": ("|CS| peak", "dB", 1.0)}


def _margin_words(key: str, m: float) -> str:
    name, unit, scale = FIGURE_WORDS[key]
    return f"{name} by {abs(m) * scale:.3g}{(' ' + unit) if unit else ''}"


def verdict_text(s: Mapping[str, Any]) -> str:
    """The duel's verdict in words, built from the same margins as the ``duel`` record
    (:func:`gpcdrive.tuner.pareto.verdict`), so no printed number contradicts it."""
    parts = []
    head = ("the chosen GPC DOMINATES the tuned PI and the PI baseline on all five figures"
            if s["dominates_pi"] else
            "no GPC found dominates both PIs on all five figures; the chosen GPC is "
            + s["choice"].split(" (")[0])
    parts.append(head)
    for rival, label in (("pi_tuned", "tuned PI"), ("pi_baseline", "PI baseline")):
        r = s["duel"]["rivals"][rival]
        ahead = [k for k, m in r["margins"].items() if m > 0]
        behind = r["ahead"]
        txt = f"vs the {label}: GPC better on " + (
            ", ".join(_margin_words(k, r["margins"][k]) for k in ahead) or "nothing")
        if behind:
            txt += f"; the {label} stays ahead on " + ", ".join(
                _margin_words(k, r["margins"][k]) for k in behind)
        parts.append(txt)
    sf = s.get("duel_standard_forms")
    if sf is not None:
        parts.append(
            "the paper's S_un = -T·CS and S_yn = T·S weight the GPC's loop by its own noise "
            "model T (the PI has none: T = 1); with the standard forms |CS| and |S| (inverse "
            f"modulus margin) instead — GPC {s['CS_peak_db']:.3g} / {s['S_peak_db']:.3g} dB, "
            f"tuned PI {s['pi_tuned']['CS_peak_db']:.3g} / {s['pi_tuned']['S_peak_db']:.3g} "
            f"dB, PI baseline {s['pi_baseline']['CS_peak_db']:.3g} / "
            f"{s['pi_baseline']['S_peak_db']:.3g} dB — the GPC "
            + ("dominates both PIs on all five" if sf["dominates"]
               else "does not dominate both PIs either"))
        w = s.get("standard_forms_winner")
        if w is not None and not sf["dominates"]:
            parts.append(
                "on those standard forms another verified GPC does dominate both (settling "
                f"{w['settling_time_s'] * 1e3:.4g} ms, damping {w['min_damping_over_set']:.3g}, "
                f"shaft torque {w['peak_shaft_torque_Nm']:.4g} Nm, |CS| {w['CS_peak_db']:.3g} "
                f"dB, |S| {w['S_peak_db']:.3g} dB; its paper-form S_yn is "
                f"{w['S_yn_peak_db']:.3g} dB)")
        elif w is None:
            parts.append("no verified GPC dominates both PIs on the standard forms either")
    return ". ".join(parts) + "."


def _finite(x: Any) -> bool:
    return x is not None and isinstance(x, int | float) and math.isfinite(x)


def plot_pareto(pareto_search: Sequence[Mapping[str, Any]],
                marks: Mapping[str, Mapping[str, Any]],
                verified: Sequence[Mapping[str, Any]] = ()) -> Figure:
    """Pareto set: worst-case settling time vs robustness margin 1 - max|z|, colour = S_un peak.

    ``pareto_search`` holds the search's figures (coarse ratio grid); ``verified`` the re-verified
    members (dense grid, black rings); ``marks``: name → summary with the same keys (e.g. the
    chosen design, the paper's point, the PI baseline), drawn as labelled stars where their
    figures are finite (verified figures).
    """
    fig = Figure(figsize=(7.0, 5.6), layout="constrained")
    ax = fig.subplots()
    if pareto_search:
        st = np.array([p["settling_time_s"] for p in pareto_search], float)
        mg = 1.0 - np.array([p["max_pole_magnitude_over_set"] for p in pareto_search], float)
        nz = np.array([p["S_un_peak_db"] for p in pareto_search], float)
        sc = ax.scatter(st * 1e3, mg, c=nz, cmap="viridis", s=28,
                        label="Pareto set (search grid)")
        fig.colorbar(sc, ax=ax, label="worst-case S_un peak (dB, A per rad/s)")
    if verified:
        ax.scatter([v["settling_time_s"] * 1e3 for v in verified],
                   [1.0 - v["max_pole_magnitude_over_set"] for v in verified], s=70,
                   facecolors="none", edgecolors="k", label="re-verified (dense grid)")
    for name, m in marks.items():
        s, p = m.get("settling_time_s"), m.get("max_pole_magnitude_over_set")
        label = LABELS.get(name, name)
        if s is not None and p is not None and _finite(s) and _finite(p):
            ax.scatter([s * 1e3], [1.0 - p], marker="*", s=180, color=COLORS.get(name, "k"),
                       edgecolor="k", zorder=5, label=label)
        else:
            txt = f"settling {_fmt(s, 1e3)} ms" if _finite(s) else "not settled"
            ax.plot([], [], " ", label=f"{label} (off the plot): {txt}, "
                                       f"1 - max|z| {_fmt(None if p is None else 1 - p)}")
    ax.set_xlabel("worst-case 2 % settling time over the set (ms)")
    ax.set_ylabel("robustness margin 1 - max |z| over the set")
    ax.set_yscale("log")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2,
              frameon=False)  # below the axes, never over a point
    ax.set_title("Pareto set (all minimised: settling, max |z|, S_un peak)")
    return fig


def _fmt(x: Any, scale: float = 1.0) -> str:
    return f"{x * scale:.4g}" if _finite(x) else "n/a"


def plot_robustness(summaries: Mapping[str, Mapping[str, Any]]) -> Figure:
    """Max pole magnitude and resonant-pair damping vs the J_load ratio, per controller;
    legends (controllers; line styles) outside the axes."""
    fig = Figure(figsize=(9.0, 5.0), layout="constrained")
    a1, a2 = fig.subplots(2, 1, sharex=True)
    for name, s in summaries.items():
        rows = [r for r in s["per_case"]["analysis"] if r["case"].startswith("J_load")]
        x = [float(r["case"].split("x")[1].split(",")[0]) for r in rows]
        c = COLORS.get(name, None)
        a1.plot(x, [r["max_pole_magnitude"] for r in rows], "o-", color=c,
                label=LABELS.get(name, name))
        a2.plot(x, [r["damping"] for r in rows], "o-", color=c)
        a2.plot(x, [r["damping_all_modes"] for r in rows], "s--", color=c, mfc="none")
    a1.axhline(1.0, color="k", lw=0.8, label="stability bound |z| = 1")
    a1.set_ylabel("max |z| of the closed loop")
    a1.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    a1.grid(alpha=0.3)
    a2.axhline(0.0, color="k", lw=0.8)
    a2.plot([], [], "o-", color="0.3", label="resonant pair")
    a2.plot([], [], "s--", color="0.3", mfc="none", label="least damped pair")
    a2.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    a2.set_ylabel("damping ratio ζ")
    a2.set_xlabel("J_load,real / J_load,nominal")
    a2.grid(alpha=0.3)
    a1.set_title("Robustness over the load-inertia range (controllers designed for ratio 1)")
    return fig


def plot_runs(runs: Mapping[str, Mapping[str, Any]]) -> Figure:
    """Motor speed, shaft torque and i_sq* of every simulated plant, one column per controller.

    ``runs``: name → :func:`gpcdrive.tuner.evaluate.verify` output with ``keep_results``.
    """
    names = list(runs)
    fig = Figure(figsize=(4.0 * len(names) + 1.6, 8.0), layout="constrained")
    axes = fig.subplots(3, len(names), sharex=True, squeeze=False)
    for j, name in enumerate(names):
        res = runs[name]["results"]
        labels = [c["case"] for c in runs[name]["sim_cases"]]
        n = len(res)
        cmap = [(0.15 + 0.7 * k / max(n - 2, 1)) for k in range(n)]
        for k, (r, lab) in enumerate(zip(res, labels, strict=True)):
            back = lab.startswith("backlash")
            col = "k" if back else (cmap[k], 0.3, 1 - cmap[k])
            lw = 1.3 if back else 0.8
            kw = {"color": col, "lw": lw, "label": lab if (back or k in (0, n - 2)) else None}
            axes[0, j].plot(r.t, r.w_drive, **kw)
            axes[1, j].plot(r.t, r.M_shaft, **kw)
            axes[2, j].plot(r.t, r.i_sq_ref, **kw)
        axes[0, j].plot(res[0].t, res[0].w_ref, "k--", lw=0.8)
        axes[0, j].set_title(LABELS.get(name, name))
        axes[2, j].set_xlabel("t (s)")
        for i in range(3):
            axes[i, j].grid(alpha=0.3)
        if j == len(names) - 1:  # one legend, outside the axes (never over a trace)
            axes[0, j].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0),
                              borderaxespad=0)
    axes[0, 0].set_ylabel("motor speed (rad/s)")
    axes[1, 0].set_ylabel("shaft torque (Nm)")
    axes[2, 0].set_ylabel("i_sq* (A)")
    return fig


_FIG_ROWS = [
    ("max_pole_magnitude_over_set", "max |z| over the set", ""),
    ("min_damping_over_set", "min damping of the resonant pair", ""),
    ("min_damping_all_modes_over_set", "min damping of every oscillatory pair", ""),
    ("S_un_peak_db", "worst S_un peak", "dB"),
    ("S_yn_peak_db", "worst S_yn peak", "dB"),
    ("S_peak_db", "worst |S| peak (inverse modulus margin)", "dB"),
    ("S_un_nyquist_db", "worst S_un at Nyquist", "dB"),
    ("S_yn_nyquist_db", "worst S_yn at Nyquist", "dB"),
    ("overshoot_pct", "worst overshoot", "%"),
    ("settling_time_s", "worst 2 % settling time", "s"),
    ("peak_shaft_torque_Nm", "worst peak |shaft torque|", "Nm"),
    ("peak_current_A", "worst peak |i_sq*|", "A"),
]


def _pi_text(p: Mapping[str, Any] | None) -> str:
    if not p:
        return "PI ([pi] section)"
    filt = []
    if p.get("lowpass_hz"):
        filt.append(f"low-pass {p['lowpass_hz']:.4g} Hz")
    if p.get("notch_hz"):
        filt.append(f"notch {p['notch_hz']:.4g} Hz (zeta_p {p['notch_width']:.3g}, depth "
                    f"{p['notch_depth']:.3g})")
    if p.get("prefilter_hz"):
        filt.append(f"prefilter {p['prefilter_hz']:.4g} Hz")
    return (f"PI kp={p['kp']:.4g} A s/rad, ki={p['ki']:.4g} A/rad"
            + (", " + ", ".join(filt) if filt else ", no filters"))


def _settings_text(s: Mapping[str, Any] | None, params: Mapping[str, Any] | None = None
                   ) -> str:
    if s is None:
        return _pi_text(params)

    def seq(v: Any) -> str:
        return f"{v[0]:.4g}..{v[-1]:.4g}" if isinstance(v, list) else f"{v:.4g}"

    T = s.get("T")
    t_txt = ("T=[" + ", ".join(f"{c:.4g}" for c in T) + "]") if T else \
        f"T=(1-{s['tau']:.4g} z^-1)^{s['T_order']}"
    n1 = f", N1={s['N1']}" if "N1" in s else ""
    return (f"Np={s['Np']}, Nu={s['Nu']}{n1}, lam={seq(s['lam'])}, delta={seq(s['delta'])}, "
            + t_txt)


def comparison_table(summaries: Mapping[str, Mapping[str, Any]]) -> Table:
    """Worst-case figures of each controller side by side."""
    names = list(summaries)
    rows: list[list[Any]] = [["settings"] + [_settings_text(summaries[n]["settings"],
                                                            summaries[n].get("parameters"))
                                             for n in names]]
    for key, label, unit in _FIG_ROWS:
        rows.append([f"{label}" + (f" ({unit})" if unit else "")]
                    + [_cell(summaries[n][key]) for n in names])
    rows.append(["meets the spec"] + [summaries[n]["verified"] for n in names])
    rows.append(["violated"] + [", ".join(summaries[n]["reasons"]) or "-" for n in names])
    return Table(["", *[LABELS.get(n, n) for n in names]], rows,
                 "Worst case over every plant of the set (analysis: linear plants; "
                 "simulation: linear plants + the backlash case)")


def _cell(x: Any) -> Any:
    return x if _finite(x) else ("never settles" if x == math.inf or x is None else x)


def case_table(runs: Mapping[str, Mapping[str, Any]]) -> Table:
    """Per-plant simulation figures of every controller."""
    names = list(runs)
    cases = [c["case"] for c in runs[names[0]]["sim_cases"]]
    rows = []
    for i, case in enumerate(cases):
        row: list[Any] = [case]
        for n in names:
            c = runs[n]["sim_cases"][i]
            row.append(f"{_fmt(c['settling_time_s'], 1e3)} ms / {_fmt(c['overshoot_pct'])} % / "
                       f"{_fmt(c['peak_shaft_torque_Nm'])} Nm")
        rows.append(row)
    return Table(["plant", *[LABELS.get(n, n) for n in names]], rows,
                 "Settling time / overshoot / peak shaft torque (worst of the two steps)")


def regions_table(regions: Sequence[Mapping[str, Any]]) -> Table:
    """Why each region of the search space was rejected."""
    rows = []
    for r in regions:
        lo, hi = r["range"]
        rng = f"{lo:.4g}" if lo == hi else f"{lo:.4g} .. {hi:.4g}"
        reasons = ", ".join(f"{k} {v}" for k, v in r["first_reasons"].items())
        rows.append([r["param"], rng, r["n"], r["n_feasible"], r["dominant_reason"] or "-",
                     reasons])
    return Table(["parameter", "range", "candidates", "feasible", "dominant reason",
                  "first reason counts"], rows,
                 "Rejected regions of the coarse stage (a uniform sample of the space; each "
                 "candidate counted once, by its first violated bound)")


def worst_case_index(runs: Mapping[str, Mapping[str, Any]], names: Sequence[str]) -> int:
    """Index of the simulated plant with the longest settling time of any of ``names``
    (the "worst plant" of the duel's plots)."""
    n = len(runs[names[0]]["sim_cases"])
    return max(range(n), key=lambda i: max(float(runs[k]["sim_cases"][i]["settling_time_s"])
                                           for k in names))


_PAIRS = (("settling_time_s", "min_damping_over_set"), ("settling_time_s", "peak_shaft_torque_Nm"),
          ("S_un_peak_db", "S_yn_peak_db"), ("min_damping_over_set", "S_yn_peak_db"))


def plot_fronts(s: Mapping[str, Any]) -> Figure:
    """The GPC's and the PI's Pareto fronts over the five figures side by side (four
    projections), with the chosen GPC, the tuned PI and the PI baseline (verified figures)."""
    fig = Figure(figsize=(10.0, 8.2), layout="constrained")
    axes = fig.subplots(2, 2).ravel()
    fr = s["fronts"]
    marks = {"tuned": s, "pi_tuned": s["pi_tuned"], "pi_baseline": s["pi_baseline"]}
    for ax, (kx, ky) in zip(axes, _PAIRS, strict=True):
        for name, pts, col in (("GPC front", fr["gpc"], "tab:blue"),
                               ("PI front", fr["pi"], "tab:orange")):
            if pts:
                sx = FIGURE_WORDS[kx][2]
                sy = FIGURE_WORDS[ky][2]
                ax.scatter([p[kx] * sx for p in pts], [p[ky] * sy for p in pts], s=14,
                           color=col, alpha=0.55, label=f"{name} ({len(pts)}, search grid)")
        for name, m in marks.items():
            x, y = m.get(kx), m.get(ky)
            if _finite(x) and _finite(y):
                ax.scatter([x * FIGURE_WORDS[kx][2]], [y * FIGURE_WORDS[ky][2]], marker="*",
                           s=200, color=COLORS[name], edgecolor="k", zorder=5,
                           label=LABELS[name] + " (verified)")
        for ax_set, k in ((ax.set_xlabel, kx), (ax.set_ylabel, ky)):
            n, u, _ = FIGURE_WORDS[k]
            ax_set(f"worst {n}" + (f" ({u})" if u else ""))
        ax.grid(alpha=0.3)
    # one legend below the panels, never over a point
    fig.legend(*axes[0].get_legend_handles_labels(), loc="outside lower center", ncol=3,
               fontsize=8, frameon=False)
    fig.suptitle("Pareto fronts over (settling, resonant damping, shaft torque, S_un, S_yn); "
                 "damping: larger is better", fontsize=10)
    return fig


def plot_duel(runs: Mapping[str, Mapping[str, Any]], s: Mapping[str, Any],
              sens: Mapping[str, Mapping[str, Any]] | None = None,
              names: Sequence[str] = ("tuned", "pi_tuned")) -> Figure:
    """The duel on the worst plant: speed, shaft torque and i_sq* of the chosen GPC and the
    tuned PI (``runs`` of :func:`gpcdrive.tuner.duel.comparison_runs`), and with ``sens``
    (:func:`gpcdrive.tuner.duel.duel_sensitivities`) their S_un, S_yn and |S|."""
    i = worst_case_index(runs, names)
    fig = Figure(figsize=(11.0, 8.0), layout="constrained")
    ax = fig.subplots(2, 3)
    case = runs[names[0]]["sim_cases"][i]["case"]
    for n in names:
        r = runs[n]["results"][i]
        c = COLORS.get(n)
        lab = LABELS.get(n, n)
        ax[0, 0].plot(r.t, r.w_drive, color=c, label=lab)
        ax[0, 1].plot(r.t, r.M_shaft, color=c, label=lab)
        ax[0, 2].plot(r.t, r.i_sq_ref, color=c, label=lab)
    r0 = runs[names[0]]["results"][i]
    ax[0, 0].plot(r0.t, r0.w_ref, "k--", lw=0.8, label="reference")
    ax[0, 0].set_title(f"motor speed (rad/s), worst plant: {case}", fontsize=9)
    ax[0, 1].set_title("shaft torque (Nm)", fontsize=9)
    ax[0, 2].set_title("i_sq* (A)", fontsize=9)
    for a in ax[0]:
        a.set_xlabel("t (s)")
        a.grid(alpha=0.3)
    fig.legend(*ax[0, 0].get_legend_handles_labels(), loc="outside lower center", ncol=3,
               fontsize=8, frameon=False)  # below the panels, never over a trace
    if sens:
        for j, (key, title) in enumerate((("S_un_db", "S_un (dB, A per rad/s)"),
                                          ("S_yn_db", "S_yn = T·S (dB)"),
                                          ("S_db", "|S| = 1/|1+GC| (dB)"))):
            for n, col in (("gpc", COLORS["tuned"]), ("pi", COLORS["pi_tuned"])):
                d = sens[n]
                ax[1, j].semilogx(d["f_hz"], d[key], color=col,
                                  label=("GPC" if n == "gpc" else "tuned PI"))
            ax[1, j].set_title(f"{title}, {sens['gpc']['case']}", fontsize=9)
            ax[1, j].set_xlabel("f (Hz)")
            ax[1, j].grid(alpha=0.3, which="both")
    else:
        for a in ax[1]:
            a.set_visible(False)
    fig.suptitle("Chosen GPC vs tuned PI — " + ("GPC dominates" if s["dominates_pi"]
                                                 else "no dominance"), fontsize=10)
    return fig


def duel_table(s: Mapping[str, Any]) -> Table:
    """The five figures (and |S|) of the chosen GPC, the tuned PI and the PI baseline, with
    the GPC's margins (> 0: GPC better)."""
    rows = []
    keys = ("settling_time_s", "min_damping_over_set", "peak_shaft_torque_Nm", "S_un_peak_db",
            "S_yn_peak_db", "CS_peak_db", "S_peak_db", "max_pole_magnitude_over_set")
    for k in keys:
        label = FIGURE_WORDS.get(k, ("max |z| over the set", "", 1.0))
        row: list[Any] = [label[0] + (f" ({label[1]})" if label[1] else "")]
        sc = label[2]
        for v in (s, s["pi_tuned"], s["pi_baseline"]):
            row.append(_fmt(v[k], sc))
        for rival in ("pi_tuned", "pi_baseline"):
            m = s["duel"]["rivals"][rival]["margins"].get(
                k, s["duel_standard_forms"]["rivals"][rival]["margins"].get(k))
            row.append("-" if m is None else f"{m * sc:+.3g}")
        rows.append(row)
    return Table(["figure (worst over the set)", "chosen GPC", "tuned PI", "PI baseline",
                  "GPC margin vs tuned PI", "GPC margin vs PI baseline"], rows,
                 "The duel (verified figures; margin > 0: the GPC is better)")


def _nu_claim(summary: Mapping[str, Any]) -> Claim:
    nu = {int(r["range"][0]): r for r in summary["rejected_regions"] if r["param"] == "Nu"}
    one = nu.get(1)
    more = [r for k, r in nu.items() if k > 1]
    n1 = (one["n_feasible"], one["n"]) if one else (0, 0)
    nm = (sum(r["n_feasible"] for r in more), sum(r["n"] for r in more))
    frac1 = n1[0] / n1[1] if n1[1] else 0.0
    fracm = nm[0] / nm[1] if nm[1] else 0.0
    verdict = "not reproduced" if fracm > 2 * frac1 else "reproduced"
    return Claim("Sec. II-B, eq. (14)",
                 "A control horizon Nu > 1 increases the effort while improving the speed "
                 "control performance only marginally.", verdict,
                 f"share of the coarse (uniform Sobol) candidates meeting the robust spec: "
                 f"Nu = 1: "
                 f"{n1[0]}/{n1[1]}, Nu > 1: {nm[0]}/{nm[1]}; chosen: "
                 f"{_settings_text(summary['settings'])}",
                 "robust spec over the whole J_load set, not the paper's nominal plant")


def render_report(summary: Mapping[str, Any], runs: Mapping[str, Mapping[str, Any]],
                  config_toml: str, meta: Mapping[str, str],
                  sens: Mapping[str, Mapping[str, Any]] | None = None) -> str:
    """The HTML page: the duel (fronts, worst-plant runs, sensitivities, verdict), then the
    tuned design vs the paper's point vs both PIs on one set. ``sens``: the curves of
    :func:`gpcdrive.tuner.duel.duel_sensitivities` (optional)."""
    summaries = {"tuned": summary, "paper": summary["paper_operating_point"],
                 "pi_tuned": summary["pi_tuned"], "pi": summary["pi_baseline"]}
    paper = summaries["paper"]
    per = paper["per_case"]["analysis"]
    unstable = [r["case"] for r in per if r["max_pole_magnitude"] >= 1.0]
    claims = [
        Claim("Sec. IV-A, Fig. 6",
              "With T = (1-0.97 z^-1)^2 the GPC stays stable with adequate distance to the "
              "stability limit for 0.5 <= J_load,real/J_load,nominal <= 1.5.",
              "not reproduced" if unstable else "reproduced",
              f"max |z| over the set {paper['max_pole_magnitude_over_set']:.6f}; "
              f"unstable at {', '.join(unstable) if unstable else 'no ratio'}; "
              f"min damping of the resonant pair {paper['min_damping_over_set']:.4f}",
              "SI weights (lam in A^-2, delta in (rad/s)^-2), k_T = 1.71 Nm/A assumed, "
              "c_T = 1700 Nm/rad, d = 1"),
        _nu_claim(summary),
    ]
    intro = html.escape(
        f"{summary['candidates_evaluated']} candidates evaluated "
        f"({summary['candidates_coarse']} coarse Sobol + refinement) in "
        f"{summary['search_time_s']:.1f} s; {summary['candidates_feasible']} met the spec in "
        f"the search; the chosen design and {len(summary['pareto'])} Pareto members were "
        f"re-verified on {summary['verify_ratio_points']} J_load ratios plus the backlash "
        f"case. Found a design meeting the spec: {'yes' if summary['found'] else 'NO'}.")
    sections = [
        Section("The duel: chosen GPC vs tuned PI vs PI baseline",
                html.escape(verdict_text(summary)) + " " + html.escape(
                    f"Chosen: {summary['choice']}. PI: {summary['pi_candidates_evaluated']} "
                    f"candidates ({summary['pi_candidates_feasible']} meet the spec); duel "
                    f"refinement: {summary['duel_candidates_evaluated']} GPC candidates "
                    f"against the PIs' figures, {summary['duel_candidates_beating_both']} beat "
                    f"both on the search grid."),
                {"Pareto fronts of GPC and PI": figure_png(plot_fronts(summary)),
                 "chosen GPC vs tuned PI on the worst plant": figure_png(
                     plot_duel(runs, summary, sens))},
                [duel_table(summary)]),
        Section("Tuned design vs the paper's operating point vs PI",
                "All three controllers are designed / tuned for the nominal plant and run on "
                "the same plants, limits and reference steps.",
                {"robustness over the load-inertia range": figure_png(plot_robustness(summaries)),
                 "simulations of every plant of the set": figure_png(plot_runs(runs))},
                [comparison_table(summaries), case_table(runs)]),
        Section("Pareto set",
                f"{summary['pareto_size']} non-dominated feasible candidates over "
                f"{', '.join(summary['pareto_keys'])} (all minimised).",
                {"Pareto set": figure_png(plot_pareto(summary["pareto_search"], summaries,
                                                      summary["pareto"]))},
                [Table(["settings", "max |z|", "damping resonant / least damped",
                        "settling (s)", "S_un peak (dB)", "peak |M_shaft| (Nm)", "verified"],
                       [[_settings_text(p["settings"]), p["max_pole_magnitude_over_set"],
                         f"{p['min_damping_over_set']:.3f} / "
                         f"{p['min_damping_all_modes_over_set']:.3f}",
                         p["settling_time_s"], p["S_un_peak_db"], p["peak_shaft_torque_Nm"],
                         p["verified"]] for p in summary["pareto"]],
                       "Re-verified Pareto members")]),
        Section("Why the rest was rejected", "", {}, [regions_table(summary["rejected_regions"])]),
    ]
    return render("gpcdrive tune: robust GPC over the load-inertia range", intro, claims,
                  sections, config_toml, dict(meta))
