"""``gpcdrive reproduce``: the paper's figures, tables and claims rebuilt from one preset.

Numbers come from the library (design, analysis, simulation); this module only chooses the
paper's scenarios, judges each claim against explicit criteria (written next to the claim) and
hands figures and tables to :mod:`gpcdrive.report.html`. Every scenario is derived from the
given configuration (default ``kiel2010``) by the overrides the paper states for its figure.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from typing import Any

import numpy as np

from gpcdrive import __version__
from gpcdrive.analysis.metrics import run_metrics
from gpcdrive.analysis.robustness import load_ratio_sweep
from gpcdrive.config import Config
from gpcdrive.report.analysis_plots import (
    figure_png,
    plot_critical_magnitudes,
    plot_pole_map,
    plot_sensitivities,
    plot_step_responses,
)
from gpcdrive.report.html import Claim, Section, Table, fmt_number, render
from gpcdrive.report.timeplots import coinciding
from gpcdrive.report.tune_report import (
    duel_table,
    plot_duel,
    plot_fronts,
    plot_robustness,
    plot_runs,
)
from gpcdrive.report.tune_report import verdict_text as tune_verdict_text
from gpcdrive.studies.autotune import comparison, tune_study
from gpcdrive.studies.robustness import j_load_boundary, t_order_sensitivities
from gpcdrive.studies.tuning import computation_time_table, tuning_sweep
from gpcdrive.tuner.evaluate import TuneProblem
from gpcdrive.tuner.spec import PAPER_OPERATING_POINT

# Paper values quoted for comparison (source in each name's comment)
PAPER_RESONANCE_HZ = 40.3  # Sec. V
PAPER_TABLE_II = [  # Table II: fs [kHz], Np, t_calc [µs] (DS1103)
    (2, 150, 29.0), (2, 1000, 113.0), (3, 200, 35.0), (3, 600, 73.0)]
PAPER_NP_MIN_3KHZ = 200  # Table II
PAPER_FIG6_RANGES = {"z_inf_1": (0.9848, 0.9852), "z_inf_2": (0.986, 0.994)}  # Fig. 6 b-c axes

FIG7: dict[str, Any] = {
    "plant.backlash_deg": 2.52, "sim.w0": 40.0, "sim.steps": [[0.02, 50.0], [1.02, 40.0]],
    "sim.t_end": 2.0, "control.i_max": 8.0}
"""Fig. 7: backlash 2.52°, 40 → 50 → 40 rad/s, i_S,max = 8 A, operating point of Fig. 7. Each
step gets 1 s: with the default (SI-weighted) design the loop needs about 0.5 s to settle."""
FIG89: dict[str, Any] = {
    "gpc.lam": 10.0, "control.i_max": 15.0, "sim.w0": 40.0, "sim.steps": [[0.02, 43.0]],
    "sim.t_end": 1.0}
"""Figs. 8-9: λ = 10, i_S,max = 15 A; the 40 → 43 rad/s step is read off the figures' axes."""
DELTAS = (0.4, 1.0, 5.0)


@dataclass
class Stage:
    """Output of one part of the report."""

    section: Section
    claims: list[Claim] = field(default_factory=list)
    summary: dict[str, Any] = field(default_factory=dict)
    pngs: dict[str, bytes] = field(default_factory=dict)


def _monotone(x: Sequence[float | None], increasing: bool, rel: float = 0.05) -> bool:
    """A real trend: every step in the stated direction and a total change of at least
    ``rel`` of the largest magnitude (changes in the fourth digit are no trend)."""
    v = [a for a in x if a is not None]
    if len(v) != len(x) or len(v) < 2:
        return False
    a = np.asarray(v, dtype=float)
    d = np.diff(a)
    direction = bool(np.all(d > 0) if increasing else np.all(d < 0))
    return direction and abs(a[-1] - a[0]) >= rel * max(float(np.max(np.abs(a))), 1e-12)


def _verdict(ok: bool, partly: bool = False) -> str:
    return "reproduced" if ok else ("partly reproduced" if partly else "not reproduced")


def _fig(stage: Stage, name: str, fig: Any, caption: str) -> None:
    png = figure_png(fig)
    stage.pngs[name] = png
    stage.section.figures[name] = png
    stage.section.captions[name] = caption


# ---- stages -----------------------------------------------------------------------------------


def stage_plant(c: Config) -> Stage:
    """Resonance (Sec. V) with the corrected and the printed stiffness; N_p,min (eq. 16)."""
    p = c.plant()
    printed = p.replace(c_T=17000.0)
    n, m = c["plant"]["speed_rated_rad_s"], c["plant"]["torque_rated_Nm"]
    tcs = p.time_constants(n, m)
    np_min = p.n_p_min(c.Ts, n, m)
    s = Section("Plant: two-mass model (eq. 3, Table III)", tables=[Table(
        ["quantity", "value"],
        [[f"resonance (c_T = {p.c_T:g} Nm/rad)", f"{p.resonance_hz:.2f} Hz"],
         ["resonance with Table III as printed (17000 Nm/rad)", f"{printed.resonance_hz:.1f} Hz"],
         ["antiresonance", f"{p.antiresonance_hz:.2f} Hz"],
         ["T_Drive, T_Load, T_C (eq. 15)", ", ".join(f"{k} = {v * 1e3:.3g} ms"
                                                       for k, v in tcs.items())],
         ["N_p,min (eq. 16) at fs = {:g} Hz".format(c["control"]["fs"]), np_min]])])
    claims = [
        Claim("Sec. V, Table III", "resonance frequency of the bench ≈ 40.3 Hz with the Table III "
              "parameters", _verdict(abs(p.resonance_hz - PAPER_RESONANCE_HZ) < 0.1, True),
              f"{p.resonance_hz:.2f} Hz with c_T = {p.c_T:g}; {printed.resonance_hz:.1f} Hz with "
              "the printed 17000 Nm/rad", "c_T = 1700 Nm/rad: the printed 17000 is taken as a "
              "misprint"),
        Claim("Sec. III-B, eq. (16), Table II", f"N_p,min ≈ {PAPER_NP_MIN_3KHZ} at fs = 3 kHz",
              _verdict(abs(np_min - PAPER_NP_MIN_3KHZ) <= 0.2 * PAPER_NP_MIN_3KHZ),
              f"T_Load/Ts = {np_min} with rated {n:g} rad/s, {m:g} Nm",
              "rated speed and torque of the 5.5 kW machine are assumptions (not in the paper); "
              "the paper's 200 would need T_Load ≈ 67 ms"),
    ]
    return Stage(s, claims, {"resonance_hz": p.resonance_hz,
                             "resonance_hz_printed_c_T": printed.resonance_hz,
                             "antiresonance_hz": p.antiresonance_hz, "time_constants_s": tcs,
                             "Np_min": np_min})


def stage_sensitivity(c: Config) -> Stage:
    """Fig. 4: S_un, S_G, S_yn for T = (1 - τ z^-1)^n, n = 0, 1, 2."""
    by_order = t_order_sensitivities(c, (0, 1, 2))
    res = {f"n = {n}": r for n, r in by_order.items()}
    summ = {n: r.summary() for n, r in by_order.items()}
    st = Stage(Section("Fig. 4: sensitivity functions for T-filter orders n = 0, 1, 2"))
    _fig(st, "fig4_sensitivities.png", plot_sensitivities(res),
         "Fig. 4 b-d rebuilt: magnitude of the actuating-value noise sensitivity S_un "
         "(dB, A per rad/s), the sensitivity to multiplicative plant uncertainty S_G and the "
         "output-noise sensitivity S_yn (dB) of the paper's design for T-filter orders "
         "n = 0, 1, 2, up to the Nyquist frequency.")
    units = {"S_un": "dB (A per rad/s)"}
    rows = [[n, k, summ[n][k]["peak_db"], summ[n][k]["peak_hz"], summ[n][k]["nyquist_db"],
             units.get(k, "dB")] for n in (0, 1, 2) for k in ("S_G", "S_un", "S_yn")]
    st.section.tables.append(Table(["n", "function", "peak", "at [Hz]", "at Nyquist",
                                    "unit of peak and Nyquist value"], rows))
    ny = {k: [summ[n][k]["nyquist_db"] for n in (0, 1, 2)] for k in ("S_G", "S_un", "S_yn")}
    ok_g = _monotone(ny["S_G"], increasing=False)
    ok_noise = _monotone(ny["S_un"], False) and _monotone(ny["S_yn"], False)
    st.claims += [
        Claim("Sec. IV-A, Fig. 4c", "sensitivity to high-frequency multiplicative uncertainty "
              "(S_G) decreases significantly for higher n", _verdict(ok_g),
              "S_G at Nyquist: " + ", ".join(f"n={n}: {v:.1f} dB" for n, v in enumerate(ny["S_G"])),
              "criterion: strictly decreasing Nyquist value over n = 0, 1, 2"),
        Claim("Sec. IV-A, Fig. 4 b, d", "sensitivity to actuating-value noise (S_un) and output "
              "noise (S_yn) is decreased for higher n", _verdict(ok_noise),
              "Nyquist S_un: " + ", ".join(f"{v:.1f}" for v in ny["S_un"]) + " dB; S_yn: "
              + ", ".join(f"{v:.1f}" for v in ny["S_yn"]) + " dB",
              "paper forms with the T factor (eqs. 21-22) and the full loop delay z^-(d+1)"),
    ]
    st.summary = {f"n{n}": summ[n] for n in (0, 1, 2)}
    return st


def stage_robustness(c: Config) -> Stage:
    """Fig. 6: closed-loop poles for J_load,real / J_load,nominal in [0.5, 1.5]."""
    d = c.design(warn_unstable=False)
    a = c["analysis"]
    ratios = np.linspace(a["ratio_min"], a["ratio_max"], 21)
    rob = load_ratio_sweep(d, c.plant(), ratios)
    lo, hi = j_load_boundary(c, d)
    st = Stage(Section("Fig. 6: robustness to the load inertia",
                       "The controller is designed for the nominal J_load and kept; the plant's "
                       "J_load is varied. Arrows point to increasing ratio."))
    v0, v1 = float(rob.values[0]), float(rob.values[-1])
    _fig(st, "fig6a_pole_map.png", plot_pole_map(rob),
         f"Fig. 6a rebuilt: closed-loop poles of the fixed nominal design for J_load,real / "
         f"J_load,nominal from {v0:g} (squares) to {v1:g} (triangles) in {ratios.size} steps, "
         "arrows pointing to increasing ratio; the critical pairs in colour, the other poles "
         "grey, the zeros of the reference-to-speed transfer as black circles. Right: zoom on "
         "the critical pairs with the unit circle.")
    _fig(st, "fig6bc_critical_poles.png", plot_critical_magnitudes(rob),
         "Fig. 6 b-c rebuilt: magnitude of the two critical closed-loop pole pairs versus the "
         "load-inertia ratio. Branches are tracked by continuity (assignment between "
         "neighbouring ratios, refined where poles come close; where a complex pair splits "
         "into two real poles the branch follows the larger one), so the curves do not depend "
         "on the grid.")
    cm = rob.critical_magnitudes
    st.section.tables.append(Table(
        ["ratio", "max |z|", "stable", "|z| pair 1", "|z| pair 2", "resonant ζ"],
        [[float(r), float(m), bool(s), *(float(x) for x in cm[i][:2]),
          float(rob.resonant_damping[i])]
         for i, (r, m, s) in enumerate(zip(rob.values, rob.max_pole_magnitude, rob.stable,
                                           strict=True))]))
    all_stable = bool(np.all(rob.stable))
    st.claims.append(Claim(
        "Sec. IV-A, Fig. 6", "the nominal GPC stays stable, with adequate distance to |z| = 1, "
        "for 0.5 <= J_load,real/J_load,nominal <= 1.5", _verdict(all_stable),
        f"max |z| from {rob.max_pole_magnitude.min():.5f} to {rob.max_pole_magnitude.max():.5f}; "
        f"stable ratio interval [{lo:.4f}, {hi:.4f}] (bisection)",
        "weights on SI signals, k_T = 1.71 Nm/A and d = 1 assumed; the paper states none of "
        "these (see 'Units of the weights')"))
    rng = " / ".join(f"{cm[:, k].min():.4f}-{cm[:, k].max():.4f}" for k in range(cm.shape[1]))
    rng = f"{rng} (pairs 1 / 2, tracked by continuity)"
    paper = " / ".join(f"{v[0]}-{v[1]}" for v in PAPER_FIG6_RANGES.values())
    st.claims.append(Claim(
        "Fig. 6 b-c", f"critical pole magnitudes lie in {paper}", _verdict(False),
        f"gpcdrive: {rng}", "the paper's pole magnitudes depend on its unstated weight units, "
        "k_T and dead time; we do not tune the defaults to match"))
    st.summary = {"ratios": rob.values.tolist(),
                  "max_pole_magnitude": rob.max_pole_magnitude.tolist(),
                  "stable": [bool(s) for s in rob.stable], "min_stable_ratio": lo,
                  "max_stable_ratio": hi, "critical_pole_magnitudes": cm.T.tolist()}
    return st


def stage_backlash(c: Config) -> Stage:
    """Fig. 7: step response with a 2.52° backlash gap, not in the design model."""
    cb = c.with_overrides(FIG7)
    c0 = cb.with_overrides({"plant.backlash_deg": 0.0})
    r_b, r_0 = cb.simulate(), c0.simulate()
    m_b, m_0 = run_metrics(r_b), run_metrics(r_0)
    st = Stage(Section("Fig. 7: backlash 2.52° (40 → 50 → 40 rad/s, i_S,max = 8 A)"))
    runs = {"backlash 2.52°": r_b, "no backlash": r_0}
    _fig(st, "fig7_backlash.png", plot_step_responses(runs),
         "Fig. 7 rebuilt: motor speed, q-current reference i_sq* and shaft torque for the "
         "40 → 50 → 40 rad/s steps with a 2.52° backlash gap (solid) and without backlash "
         "(dashed), same design and limits. " + _overlap_note(runs))
    st.section.tables.append(_metrics_table({"backlash 2.52°": m_b, "no backlash": m_0}))
    sizes = np.abs(np.diff([FIG7["sim.w0"]] + [w for _, w in FIG7["sim.steps"]]))
    reached = all(abs(s["final_speed_error"]) < 0.01 * dw
                  for s, dw in zip(m_b["steps"], sizes, strict=True))
    st.claims.append(Claim(
        "Sec. IV-B, Fig. 7", "with an unmodelled 2.52° backlash the GPC remains stable and the "
        "commanded speeds are reached", _verdict(bool(m_b["stable"]) and reached),
        f"{m_b['stability_reason']}; final errors "
        + ", ".join(f"{_num(s['final_speed_error'])} rad/s" for s in m_b["steps"]),
        "dead-zone backlash model; criterion: run stable and |final error| < 1 % of the step"))
    more = m_b["run_peak_shaft_torque_Nm"] > m_0["run_peak_shaft_torque_Nm"]
    st.claims.append(Claim(
        "Sec. IV-B, Fig. 7 c", "backlash raises the shaft torque (higher shaft stress) and adds "
        "oscillation", _verdict(bool(more)),
        f"peak shaft torque {m_b['run_peak_shaft_torque_Nm']:.1f} Nm with vs "
        f"{m_0['run_peak_shaft_torque_Nm']:.1f} Nm without backlash"))
    st.summary = {"backlash": _short(m_b), "no_backlash": _short(m_0)}
    return st


def stage_delta(c: Config) -> Stage:
    """Figs. 8-9: δ = 0.4, 1, 5 at λ = 10, N_p = 600 and 200, i_S,max = 15 A."""
    st = Stage(Section("Figs. 8-9: command weighting δ at N_p = 600 and 200 (λ = 10)"))
    for Np, fig_no in ((600, 8), (200, 9)):
        cf = c.with_overrides({**FIG89, "gpc.Np": Np})
        runs = {}
        for dl in DELTAS:
            cd = cf.with_overrides({"gpc.delta": dl})
            runs[f"δ = {dl:g}"] = cd.simulate(cd.design(warn_unstable=False))
        _fig(st, f"fig{fig_no}_delta_Np{Np}.png",
             plot_step_responses(runs, t_window=(0.0, FIG89["sim.t_end"])),
             f"Fig. {fig_no} rebuilt: motor speed, i_sq* and shaft torque of the 40 → 43 rad/s "
             f"step at N_p = {Np}, λ = 10 for δ = " + ", ".join(f"{d:g}" for d in DELTAS)
             + " (solid, dashed, dotted). " + _overlap_note(runs))
        tab = tuning_sweep(cf, "delta", DELTAS, simulate=True, robustness=False)
        st.section.tables.append(_tuning_table(tab, f"Fig. {fig_no}: N_p = {Np}"))
        ov = [r["overshoot_pct"] for r in tab.rows]
        ts = [r["settling_time_s"] for r in tab.rows]
        all_stable = all(_row_stable(r) for r in tab.rows)
        ok_ov, ok_ts = _monotone(ov, True) and all_stable, _monotone(ts, False) and all_stable
        st.claims.append(Claim(
            f"Sec. III-C, Fig. {fig_no}", f"at N_p = {Np}: larger δ → larger overshoot and "
            "shorter settling time", _verdict(ok_ov and ok_ts, ok_ov or ok_ts),
            "δ = " + ", ".join(f"{d:g}" for d in DELTAS) + ": overshoot "
            + ", ".join(_f(v, "%") for v in ov) + "; settling " + ", ".join(_ts(v) for v in ts)
            + "; stable (poles and simulation) "
            + ", ".join("yes" if _row_stable(r) else "no" for r in tab.rows),
            "step 40 → 43 rad/s read off the figure axes; criterion: every run stable and a "
            "monotone change of at least 5 %"))
        st.summary[f"Np{Np}"] = tab.rows
    return st


def stage_trends(c: Config) -> Stage:
    """λ and N_p trends of Sec. III-B/C and the N_u = 1 recommendation (eq. 14)."""
    st = Stage(Section("Tuning trends: λ, N_p, N_u (Sec. III)"))
    base = c.with_overrides({k: v for k, v in FIG89.items() if k != "gpc.lam"})
    specs = [("lam", (5.0, 10.0, 20.0, 40.0), "Sec. III-C", "larger λ → smaller overshoot and "
              "longer settling time", (False, True)),
             ("Np", (200, 400, 600, 1000), "Sec. III-B, [5]", "larger N_p → slightly longer "
              "settling time and smaller overshoot", (False, True))]
    for param, values, src, text, (ov_up, ts_up) in specs:
        tab = tuning_sweep(base, param, values, simulate=True, robustness=False)
        st.section.tables.append(_tuning_table(tab, f"sweep of {param}"))
        ov = [r["overshoot_pct"] for r in tab.rows]
        ts = [r["settling_time_s"] for r in tab.rows]
        ok_ov, ok_ts = _monotone(ov, ov_up), _monotone(ts, ts_up)
        st.claims.append(Claim(
            src, text, _verdict(ok_ov and ok_ts, ok_ov or ok_ts),
            f"{param} = " + ", ".join(f"{v:g}" for v in values) + ": overshoot "
            + ", ".join(_f(v, "%") for v in ov) + "; settling " + ", ".join(_ts(v) for v in ts)
            + "; max |z| " + ", ".join(f"{r['max_pole_magnitude']:.5f}" for r in tab.rows)))
        st.summary[param] = tab.rows
    tab = tuning_sweep(base, "Nu", (1, 2, 3), simulate=True, robustness=False)
    st.section.tables.append(_tuning_table(tab, "sweep of N_u"))
    ts = [r["settling_time_s"] for r in tab.rows]
    ov = [r["overshoot_pct"] for r in tab.rows]
    gain = (ts[0] - min(t for t in ts if t is not None)) / ts[0] if all(ts) else None
    st.claims.append(Claim(
        "Sec. III-B, eq. (14)", "N_u > 1 improves the performance only marginally",
        _verdict(gain is not None and gain < 0.1),
        "N_u = 1, 2, 3: settling " + ", ".join(_ts(v) for v in ts) + "; overshoot "
        + ", ".join(_f(v, "%") for v in ov),
        "criterion: settling time improves by < 10 %"))
    st.summary["Nu"] = tab.rows
    return st


def stage_timing(c: Config, Np_values: Sequence[int] = (150, 200, 600, 1000)) -> Stage:
    """Table II: per-step computation time of both runtime forms vs N_p, on this machine."""
    rows = computation_time_table(c, Np_values, n_steps=20000, repeat=5)
    st = Stage(Section("Table II: computation time per control step",
                       "Measured on this machine (a PC, not the paper's dSPACE DS1103), per "
                       "Python call of the numba kernel, both forms side by side in one run."))
    st.section.tables.append(Table(
        ["Np", "RST form [µs]", "literal law [µs]", "literal / RST"],
        [[r["Np"], r["t_rst_us"], r["t_time_domain_us"], r["ratio"]] for r in rows]))
    st.section.tables.append(Table(["fs [kHz]", "Np", "paper t_calc [µs] (DS1103)"],
                                   [list(x) for x in PAPER_TABLE_II]))
    flat = rows[-1]["t_rst_us"] / rows[0]["t_rst_us"]
    grow = rows[-1]["t_time_domain_us"] / rows[0]["t_time_domain_us"]
    st.claims.append(Claim(
        "Sec. III-B, Table II", "the computation time grows with N_p (29 µs at N_p = 150 to "
        "113 µs at N_p = 1000), which limits N_p,max", _verdict(grow > 1.5, True),
        f"literal law: ×{grow:.2f} from N_p = {rows[0]['Np']} to {rows[-1]['Np']}; exact RST "
        f"form: ×{flat:.2f} ({'flat' if flat <= 1.1 else 'no growth by design; timing noise'})"
        " — in RST form the cost does not depend on N_p",
        "different hardware; the growth is a property of evaluating the free response each step"))
    st.summary = {"rows": rows, "paper": [list(x) for x in PAPER_TABLE_II]}
    return st


def stage_pi(c: Config) -> Stage:
    """GPC vs the PI baseline on the same plant, limits and scenario (with and without backlash)."""
    st = Stage(Section("GPC vs PI speed control (same plant, limits, scenario)"))
    base = c.with_overrides({k: v for k, v in FIG7.items() if k != "plant.backlash_deg"})
    runs, mets = {}, {}
    for bl in (0.0, 2.52):
        for ctl in ("gpc", "pi"):
            cc = base.with_overrides({"plant.backlash_deg": bl, "sim.controller": ctl})
            label = f"{ctl.upper()}, backlash {bl:g}°"
            runs[label] = cc.simulate()
            mets[label] = run_metrics(runs[label])
    shown = {k: v for k, v in runs.items() if "backlash 0°" in k}
    _fig(st, "gpc_vs_pi.png", plot_step_responses(shown),
         "GPC (solid) and PI (dashed) on the same plant without backlash, same current limit "
         "and 40 → 50 → 40 rad/s steps: motor speed, i_sq* and shaft torque. "
         + _overlap_note(shown))
    st.section.tables.append(_metrics_table(mets))
    g0, p0 = mets["GPC, backlash 0°"], mets["PI, backlash 0°"]
    less_torque = g0["worst_peak_shaft_torque_Nm"] < p0["worst_peak_shaft_torque_Nm"]
    not_slower = (g0["worst_settling_time_s"] is not None
                  and p0["worst_settling_time_s"] is not None
                  and g0["worst_settling_time_s"] <= 1.2 * p0["worst_settling_time_s"])
    st.claims.append(Claim(
        "Sec. VI (conclusion)", "the GPC decreases torsional vibrations without decreasing the "
        "speed-control dynamics (vs conventional control)", _verdict(less_torque and not_slower,
                                                                    less_torque or not_slower),
        f"worst over both steps: peak shaft torque GPC {g0['worst_peak_shaft_torque_Nm']:.1f} "
        f"Nm vs PI {p0['worst_peak_shaft_torque_Nm']:.1f} Nm; settling GPC "
        f"{g0['worst_settling_text']} vs PI {p0['worst_settling_text']}",
        f"PI tuned by '{c['pi']['tuning']}' on the rigid-body model (the paper compares with no "
        "specific PI); criterion: less shaft torque and settling no more than 20 % longer"))
    st.summary = {k: _short(v) for k, v in mets.items()}
    return st


def stage_drive(c: Config) -> Stage:
    """Fig. 2b: the GPC on the full IM + R-FOC drive vs the dead-time design model (eq. 5)."""
    small = {"sim.w0": 40.0, "sim.steps": [[0.02, 41.0]], "sim.t_end": 0.8}
    c_model = c.with_overrides({**small, "sim.drive": "two_mass"})
    c_foc = c.with_overrides({**small, "sim.drive": "foc"})
    d = c_model.design(warn_unstable=False)
    r_m, r_f = c_model.simulate(d), c_foc.simulate(d)
    m_m, m_f = run_metrics(r_m), r_f.metrics()  # FOC results add stator-current and flux keys
    dev = float(np.max(np.abs(r_f.w_drive - r_m.w_drive)))
    st = Stage(Section(
        "Fig. 2b: GPC speed loop on the full induction-machine drive",
        "Rotor-flux-oriented control with PI current and flux loops, averaged inverter "
        "(U_DC = 565 V) with one period of PWM delay, current-model flux estimator; the speed "
        "controller is the same design. Compared with the design model, where the current loop "
        "is a pure dead time (eq. 5), for a small 40 → 41 rad/s step without active limits."))
    runs = {"IM + R-FOC drive": r_f, "design model (dead time)": r_m}
    _fig(st, "fig2b_foc_vs_design_model.png", plot_step_responses(runs),
         "The same GPC on the full induction-machine drive with R-FOC (solid) and on the "
         "design model with a dead-time current loop (dashed), 40 → 41 rad/s: motor speed, "
         "i_sq* and shaft torque. " + _overlap_note(runs))
    st.section.tables.append(_metrics_table({"IM + R-FOC drive": m_f,
                                             "design model (dead time)": m_m}))
    ok = dev < 0.1 * 1.0
    st.claims.append(Claim(
        "Sec. II, eq. (5)", "with a current loop much faster than the speed loop, the inner "
        "loop can be approximated by a dead time in the GPC synthesis", _verdict(ok),
        f"max |speed difference| full drive vs design model = {dev:.4f} rad/s for a 1 rad/s "
        f"step; settling {m_f['worst_settling_text']} vs {m_m['worst_settling_text']}",
        "machine preset of docs/foc.md (assumed data giving k_T = 1.71 Nm/A); criterion: "
        "deviation < 10 % of the step"))
    st.summary = {"max_speed_deviation_rad_s": dev, "foc": _short(m_f), "design_model":
                  _short(m_m), "peak_stator_current_A": m_f.get("peak_stator_current_A"),
                  "flux_error": m_f.get("flux_error")}
    return st


def stage_tuning(c: Config) -> Stage:
    """The robust design the paper's title promises, and the duel with a PI tuned the same
    way (issue #14), searched by ``gpcdrive tune``."""
    problem = TuneProblem.from_config(c)
    res = tune_study(c, problem, workers=c["tune"]["workers"] or None)
    st_ = res["settings"]
    runs, summaries, sens = comparison(problem, res)
    st = Stage(Section(
        "Robust tuning over J_load ratio 0.5-1.5, and the duel with a tuned PI (gpcdrive tune)",
        f"GPC and PI searched the same way on the same spec and plants (Sobol + refinement; "
        f"GPC: N_p, N_u, λ(j), δ(j), a full T, N1, a reference prefilter — "
        f"{res['candidates_evaluated']} candidates; PI: gains, feedback low-pass and notch, "
        f"reference prefilter — {res['pi_candidates_evaluated']} candidates); every returned "
        "design re-verified by analysis on every plant of the set and by simulation, "
        "including a backlash case. Specification: [tune] section of the configuration. "
        "Verdict: " + tune_verdict_text(res)))
    _fig(st, "tuning_fronts.png", plot_fronts(res),
         "The duel: Pareto fronts of the GPC (blue) and the PI (orange) over the five figures "
         "(four projections); stars: the chosen GPC, the tuned PI and the PI baseline.")
    _fig(st, "tuning_duel.png", plot_duel(runs, res, sens),
         "The duel on the worst plant of the set: chosen GPC vs tuned PI — motor speed, shaft "
         "torque, i_sq* (top) and S_un, S_yn, |S| (bottom).")
    _fig(st, "tuning_robustness.png", plot_robustness(summaries),
         "Robust tuning: largest closed-loop pole magnitude (top) and damping ratio of the "
         "resonant pair and of the least damped oscillatory pair (bottom) versus the "
         "load-inertia ratio, for the searched GPC, the paper's operating point, the tuned PI "
         "and the PI baseline, each designed for ratio 1.")
    _fig(st, "tuning_responses.png", plot_runs(runs),
         "Robust tuning: motor speed, shaft torque and i_sq* of every simulated plant of the "
         "set (blue to red: increasing J_load ratio; black: the backlash case), one column "
         "per controller.")
    st.section.tables.append(duel_table(res))
    cols = ("max_pole_magnitude_over_set", "min_damping_over_set",
            "min_damping_all_modes_over_set", "overshoot_pct", "settling_time_s",
            "peak_shaft_torque_Nm", "S_un_peak_db", "S_yn_peak_db", "verified")
    names = {"tuned": "tuned GPC", "paper": "paper point", "pi_tuned": "tuned PI",
             "pi": "PI baseline"}
    st.section.tables.append(Table(
        ["controller", *cols],
        [[names[k], *(_ts(v.get(cc)) if cc == "settling_time_s" else v.get(cc)
                      for cc in cols)]
         for k, v in summaries.items()],
        "worst case over the plant set (J_load ratio grid and the backlash case)"))
    paper = res["paper_operating_point"]
    spec_mag, spec_zeta = problem.spec.max_pole_magnitude, problem.spec.zeta_min
    paper_ok = (paper["max_pole_magnitude_over_set"] <= spec_mag
                and paper["min_damping_over_set"] >= spec_zeta)
    paper_stable = paper["max_pole_magnitude_over_set"] < 1.0
    op = dict(PAPER_OPERATING_POINT)
    st.claims.append(Claim(
        "Title, Sec. IV", "the paper's tuning (N_p = {Np}, N_u = {Nu}, λ = {lam:g}, δ = "
        "{delta:g}, T = (1 - {tau:g} z^-1)^{T_order}) is robust to the load-inertia range "
        "0.5-1.5 and damps the torsional resonance".format(**op),
        _verdict(paper_ok, paper_stable),
        f"the paper's design over the set: max |z| {paper['max_pole_magnitude_over_set']:.5f}"
        f" ({'stable' if paper_stable else 'NOT stable'} on the whole set), resonant ζ >= "
        f"{paper['min_damping_over_set']:.3f}; criterion: max |z| <= {spec_mag:g} and ζ >= "
        f"{spec_zeta:g} on every plant of the set ([tune] spec)",
        "SI weights, k_T = 1.71 Nm/A and d = 1 assumed (the paper states none of these)"))
    st.claims.append(Claim(
        "Title, Sec. IV", "a GPC can be tuned to be robust to the load-inertia range 0.5-1.5 "
        "and to damp the torsional resonance (judged here on a design found by search, not "
        "on the paper's tuning)", _verdict(bool(res["found"])),
        f"searched: N_p = {st_['Np']}, N_u = {st_['Nu']}, N1 = {st_['N1']}, T = "
        f"[{', '.join(f'{x:.4g}' for x in st_['T'])}]: max |z| "
        f"{res['max_pole_magnitude_over_set']:.4f}, resonant ζ >= "
        f"{res['min_damping_over_set']:.3f} over the set",
        "found by search, not by the paper's rules (N_u = 1, long N_p); SI weights"))
    st.claims.append(Claim(
        "Sec. VI (conclusion), robust duel",
        "the GPC damps the torsional vibration better than conventional (PI) control without "
        "losing speed — judged as: a GPC that beats the tuned PI and the PI baseline on all "
        "five figures (settling time, resonant damping, peak shaft torque, "
        "S_un peak, S_yn peak) over the whole set", _verdict(bool(res["dominates_pi"])),
        tune_verdict_text(res),
        "PI tuned by the same search (gains, feedback low-pass / notch, prefilter) on the same "
        "spec and plants; S_un, S_yn are the paper's T-weighted forms (eqs. 21-22)"))
    st.summary = {"settings": st_, "found": res["found"], "dominates_pi": res["dominates_pi"],
                  **{k: res.get(k) for k in cols if k != "verified"},
                  "paper_operating_point": {k: paper.get(k) for k in cols},
                  "pi_tuned": {k: res["pi_tuned"].get(k) for k in cols},
                  "pi_tuned_parameters": res["pi_tuned"]["parameters"],
                  "pi_baseline": {k: res["pi_baseline"].get(k) for k in cols},
                  "duel": res["duel"],
                  "candidates_evaluated": res["candidates_evaluated"],
                  "search_time_s": res["search_time_s"]}
    return st


def stage_units(c: Config) -> Stage:
    """Why the weights' units matter: the same λ, δ in SI, rpm and per-unit signals."""
    st = Stage(Section(
        "Units of the weights: the same λ and δ in SI, rpm and per-unit",
        "δ multiplies a squared speed and λ a squared current, so λ = 20, δ = 0.4 mean different "
        "controllers for different signal units. With SI units and N_p = 600, δ·Σg_j² is far "
        "larger than λ, so K ≈ g/Σg² and the law hardly depends on λ and δ (a mean-level-like "
        "controller); in per-unit the weights matter. The paper does not state its units."))
    rpm = 2 * np.pi / 60
    variants = {"SI (rad/s, A)": ("si", 1.0, 1.0), "rpm, A": ("pu", rpm, 1.0),
                "per-unit (151.8 rad/s, 8 A)": ("pu", 151.8, 8.0)}
    rows, summ = [], {}
    p = c.plant()
    for label, (sc, yb, ub) in variants.items():
        cv = c.with_overrides({"gpc.scaling": sc, "gpc.speed_base_rad_s": yb,
                               "gpc.current_base_A": ub})
        d = cv.design(warn_unstable=False)
        rob = load_ratio_sweep(d, p, [0.5, 1.0, 1.5])
        m = run_metrics(cv.with_overrides(
            {k: v for k, v in FIG89.items() if k not in ("gpc.lam", "control.i_max")}).simulate(d))
        rows.append([label, d.reference_gain, *rob.max_pole_magnitude.tolist(),
                     m["overshoot_pct"], m["settling_text"] if "settling_text" in m
                     else _ts(m["settling_time_s"])])
        summ[label] = {"reference_gain": d.reference_gain,
                       "max_pole_magnitude_ratio_0.5_1_1.5": rob.max_pole_magnitude.tolist(),
                       "overshoot_pct": m["overshoot_pct"],
                       "settling_time_s": m["settling_time_s"]}
    st.section.tables.append(Table(
        ["signal units", "Σ K [A/(rad/s)]", "max |z| at ratio 0.5", "at 1.0", "at 1.5",
         "overshoot [%]", "2 % settling time"], rows,
        "λ, δ of the configuration; step 40 → 43 rad/s"))
    st.summary = summ
    return st


# ---- helpers ----------------------------------------------------------------------------------


def _f(v: float | None, unit: str = "") -> str:
    return "—" if v is None else f"{v:.3g}{unit}"


def _num(v: float | None) -> str:
    """A number for claim text: rounding noise below 1e-9 reads 0 (see html.fmt_number)."""
    return "—" if v is None else fmt_number(float(v), 3)


def _ts(v: float | None) -> str:
    """A settling time in words: None or inf (the tuner's "not settled") → "not settled"."""
    if v is None or not np.isfinite(v):
        return "not settled"
    return f"{v:.3g} s"


def _row_stable(r: dict[str, Any]) -> bool:
    """Verdict of a tuning-sweep row: the simulation converges AND max |z| < 1."""
    lin = r.get("max_pole_magnitude")
    return bool(r.get("sim_stable", True)) and (lin is None or lin < 1.0)


def _overlap_note(runs: dict[str, Any]) -> str:
    """Caption sentence on coinciding traces, computed (timeplots.coinciding), per signal."""
    notes = []
    for sig, what in (("w_drive", "speeds"), ("i_sq_ref", "currents i_sq*"),
                      ("M_shaft", "shaft torques")):
        groups = coinciding(runs, sig)
        for g in groups:
            notes.append(f"the {what} of {', '.join(g)} coincide (within 0.1 % of the range: "
                         "the line styles keep all of them visible)")
    if not notes:
        return "No two traces coincide."
    return notes[0][0].upper() + "; ".join(notes)[1:] + "."


METRIC_COLS = ("worst_overshoot_pct", "worst_settling_time_s", "worst_peak_shaft_torque_Nm",
               "worst_peak_current_A", "worst_final_speed_error", "max_pole_magnitude",
               "stable")
"""Run-table columns: the worst over all steps of each run, max |z| and the run verdict."""


def _short(m: dict[str, Any]) -> dict[str, Any]:
    keys = ("overshoot_pct", "settling_time_s", "rise_time_s", "peak_shaft_torque_Nm",
            "peak_current_A", "final_speed_error", *METRIC_COLS, "worst_settling_text",
            "stability_reason", "run_peak_shaft_torque_Nm", "steps")
    return {k: m.get(k) for k in keys}


def _metrics_table(mets: dict[str, dict[str, Any]]) -> Table:
    def cell(m: dict[str, Any], c: str) -> Any:
        return m.get("worst_settling_text") if c == "worst_settling_time_s" else m.get(c)

    return Table(["run", *METRIC_COLS], [[k, *(cell(m, c) for c in METRIC_COLS)]
                                        for k, m in mets.items()],
                 "worst over all reference steps of each run; stable = closed-loop poles of "
                 "the simulated loop inside the unit circle and the simulated response "
                 "converging")


def _tuning_table(tab: Any, caption: str) -> Table:
    cols = [c for c in ("max_pole_magnitude", "resonant_zeta", "overshoot_pct",
                        "settling_time_s", "peak_shaft_torque_Nm", "peak_current_A")
            if c in tab.columns]

    def cell(r: dict[str, Any], c: str) -> Any:
        return _ts(r[c]) if c == "settling_time_s" else r[c]

    rows = [[v, *(cell(r, c) for c in cols), _row_stable(r)]
            for v, r in zip(tab.values, tab.rows, strict=True)]
    return Table([tab.param, *cols, "stable"], rows,
                 f"{caption} (first step; stable = max |z| < 1 and the simulation converges)")


STAGES: list[tuple[str, Callable[[Config], Stage]]] = [
    ("plant", stage_plant), ("fig4", stage_sensitivity), ("fig6", stage_robustness),
    ("fig7", stage_backlash), ("fig8_9", stage_delta), ("trends", stage_trends),
    ("table2", stage_timing), ("gpc_vs_pi", stage_pi), ("drive", stage_drive),
    ("weight_units", stage_units), ("robust_tuning", stage_tuning)]


@dataclass
class Reproduction:
    """Everything ``reproduce`` writes: PNGs, the HTML report and the summary."""

    html: str
    summary: dict[str, Any]
    pngs: dict[str, bytes]


def reproduce(c: Config, tick: Callable[[str], None] | None = None) -> Reproduction:
    """Run every stage on ``c``; ``tick(name)`` is called after each (progress bars)."""
    t0 = time.perf_counter()
    stages: dict[str, Stage] = {}
    for name, fn in STAGES:
        stages[name] = fn(c)
        if tick is not None:
            tick(name)
    claims = [cl for s in stages.values() for cl in s.claims]
    date = datetime.now(UTC).isoformat(timespec="seconds")
    meta = {"gpcdrive": __version__, "date": date,
            "wall time": f"{time.perf_counter() - t0:.1f} s"}
    intro = ("Hoffmann, Thomsen, Fuchs (2010), <i>Appropriate Tuning and Robust Design of a "
             "Generalized Predictive Speed Controller for Drive Systems with Resonant Loads</i>, "
             "rebuilt from the configuration below. Model assumptions: c_T = 1700 Nm/rad (the "
             "printed 17000 gives 127 Hz, not the measured 40.3 Hz); k_T = 1.71 Nm/A and a "
             "current-loop dead time of d = 1 sample are assumed (not stated in the paper); "
             "δ and λ act on SI signals (rad/s, A) unless gpc.scaling = 'pu'. The simulations "
             "use the two-mass model with an ideal dead-time current loop, not the real bench.")
    html = render("gpcdrive: the paper reproduced", intro, claims,
                  [s.section for s in stages.values()], c.to_toml(), meta)
    summary = {"gpcdrive_version": __version__, "date": date,
               "wall_time_s": time.perf_counter() - t0,
               "claims": [{"source": cl.source, "statement": cl.statement,
                           "verdict": cl.verdict, "evidence": cl.evidence} for cl in claims],
               **{name: s.summary for name, s in stages.items()}}
    pngs = {k: v for s in stages.values() for k, v in s.pngs.items()}
    return Reproduction(html, summary, pngs)
