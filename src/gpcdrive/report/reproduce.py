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
from gpcdrive.report.html import Claim, Section, Table, render
from gpcdrive.report.tune_report import plot_robustness, plot_runs
from gpcdrive.studies.robustness import j_load_boundary, t_order_sensitivities
from gpcdrive.studies.tuning import computation_time_table, tuning_sweep
from gpcdrive.tune.evaluate import TuneProblem, comparison_runs
from gpcdrive.tune.search import tune as run_tune
from gpcdrive.tune.spec import PAPER_OPERATING_POINT

# Paper values quoted for comparison (source in each name's comment)
PAPER_RESONANCE_HZ = 40.3  # Sec. V
PAPER_TABLE_II = [  # Table II: fs [kHz], Np, t_calc [µs] (DS1103)
    (2, 150, 29.0), (2, 1000, 113.0), (3, 200, 35.0), (3, 600, 73.0)]
PAPER_NP_MIN_3KHZ = 200  # Table II
PAPER_FIG6_RANGES = {"z_inf_1": (0.9848, 0.9852), "z_inf_2": (0.986, 0.994)}  # Fig. 6 b-c axes

FIG7 = {"plant.backlash_deg": 2.52, "sim.w0": 40.0, "sim.steps": [[0.02, 50.0], [1.02, 40.0]],
        "sim.t_end": 2.0, "control.i_max": 8.0}
"""Fig. 7: backlash 2.52°, 40 → 50 → 40 rad/s, i_S,max = 8 A, operating point of Fig. 7. Each
step gets 1 s: with the default (SI-weighted) design the loop needs about 0.5 s to settle."""
FIG89 = {"gpc.lam": 10.0, "control.i_max": 15.0, "sim.w0": 40.0, "sim.steps": [[0.02, 43.0]],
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


def _fig(stage: Stage, name: str, fig: Any) -> None:
    png = figure_png(fig)
    stage.pngs[name] = png
    stage.section.figures[name] = png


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
    _fig(st, "fig4_sensitivities.png", plot_sensitivities(res))
    rows = [[n, k, summ[n][k]["peak_db"], summ[n][k]["peak_hz"], summ[n][k]["nyquist_db"]]
            for n in (0, 1, 2) for k in ("S_G", "S_un", "S_yn")]
    st.section.tables.append(Table(["n", "function", "peak [dB]", "at [Hz]", "Nyquist [dB]"],
                                   rows))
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
    _fig(st, "fig6a_pole_map.png", plot_pole_map(rob))
    _fig(st, "fig6bc_critical_poles.png", plot_critical_magnitudes(rob))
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
    _fig(st, "fig7_backlash.png", plot_step_responses({"backlash 2.52°": r_b,
                                                       "no backlash": r_0}))
    st.section.tables.append(_metrics_table({"backlash 2.52°": m_b, "no backlash": m_0}))
    sizes = np.abs(np.diff([FIG7["sim.w0"]] + [w for _, w in FIG7["sim.steps"]]))
    reached = all(abs(s["final_speed_error"]) < 0.01 * dw
                  for s, dw in zip(m_b["steps"], sizes, strict=True))
    st.claims.append(Claim(
        "Sec. IV-B, Fig. 7", "with an unmodelled 2.52° backlash the GPC remains stable and the "
        "commanded speeds are reached", _verdict(bool(m_b["stable"]) and reached),
        f"stable = {m_b['stable']}; final errors "
        + ", ".join(f"{s['final_speed_error']:.3g} rad/s" for s in m_b["steps"]),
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
             plot_step_responses(runs, t_window=(0.0, FIG89["sim.t_end"])))
        tab = tuning_sweep(cf, "delta", DELTAS, simulate=True, robustness=False)
        st.section.tables.append(_tuning_table(tab, f"Fig. {fig_no}: N_p = {Np}"))
        ov = [r["overshoot_pct"] for r in tab.rows]
        ts = [r["settling_time_s"] for r in tab.rows]
        all_stable = all(bool(r["sim_stable"]) for r in tab.rows)
        ok_ov, ok_ts = _monotone(ov, True) and all_stable, _monotone(ts, False) and all_stable
        st.claims.append(Claim(
            f"Sec. III-C, Fig. {fig_no}", f"at N_p = {Np}: larger δ → larger overshoot and "
            "shorter settling time", _verdict(ok_ov and ok_ts, ok_ov or ok_ts),
            "δ = " + ", ".join(f"{d:g}" for d in DELTAS) + ": overshoot "
            + ", ".join(_f(v, "%") for v in ov) + "; settling " + ", ".join(_f(v, " s") for v in ts)
            + "; stable " + ", ".join(str(r["sim_stable"]) for r in tab.rows),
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
            + ", ".join(_f(v, "%") for v in ov) + "; settling " + ", ".join(_f(v, " s") for v in ts)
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
        "N_u = 1, 2, 3: settling " + ", ".join(_f(v, " s") for v in ts) + "; overshoot "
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
    _fig(st, "gpc_vs_pi.png", plot_step_responses({k: v for k, v in runs.items()
                                                   if "backlash 0°" in k}))
    st.section.tables.append(_metrics_table(mets))
    g0, p0 = mets["GPC, backlash 0°"], mets["PI, backlash 0°"]
    less_torque = g0["peak_shaft_torque_Nm"] < p0["peak_shaft_torque_Nm"]
    not_slower = (g0["settling_time_s"] is not None and p0["settling_time_s"] is not None
                  and g0["settling_time_s"] <= 1.2 * p0["settling_time_s"])
    st.claims.append(Claim(
        "Sec. VI (conclusion)", "the GPC decreases torsional vibrations without decreasing the "
        "speed-control dynamics (vs conventional control)", _verdict(less_torque and not_slower,
                                                                    less_torque or not_slower),
        f"peak shaft torque GPC {g0['peak_shaft_torque_Nm']:.1f} Nm vs PI "
        f"{p0['peak_shaft_torque_Nm']:.1f} Nm; settling GPC {_f(g0['settling_time_s'], ' s')} vs"
        f" PI {_f(p0['settling_time_s'], ' s')}",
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
    _fig(st, "fig2b_foc_vs_design_model.png",
         plot_step_responses({"IM + R-FOC drive": r_f, "design model (dead time)": r_m}))
    st.section.tables.append(_metrics_table({"IM + R-FOC drive": m_f,
                                             "design model (dead time)": m_m}))
    ok = dev < 0.1 * 1.0
    st.claims.append(Claim(
        "Sec. II, eq. (5)", "with a current loop much faster than the speed loop, the inner "
        "loop can be approximated by a dead time in the GPC synthesis", _verdict(ok),
        f"max |speed difference| full drive vs design model = {dev:.4f} rad/s for a 1 rad/s "
        f"step; settling {_f(m_f['settling_time_s'], ' s')} vs {_f(m_m['settling_time_s'], ' s')}",
        "machine preset of docs/foc.md (assumed data giving k_T = 1.71 Nm/A); criterion: "
        "deviation < 10 % of the step"))
    st.summary = {"max_speed_deviation_rad_s": dev, "foc": _short(m_f), "design_model":
                  _short(m_m), "peak_stator_current_A": m_f.get("peak_stator_current_A"),
                  "flux_error": m_f.get("flux_error")}
    return st


def stage_tuning(c: Config) -> Stage:
    """The robust design the paper's title promises, searched by ``gpcdrive tune``."""
    t = c["tune"]
    problem = TuneProblem.from_config(c)
    res = run_tune(problem, n_samples=t["samples"], refine_budget=t["refine_budget"],
                   n_starts=t["refine_starts"], seed=t["seed"], workers=t["workers"] or None,
                   verify_points=c["analysis"]["ratio_points"], max_pareto=t["max_pareto"])
    st_ = res["settings"]
    cand = {k: st_[k] for k in ("Np", "Nu", "lam", "delta", "tau", "T_order", "delta_ramp")}
    runs = comparison_runs(problem, {"tuned GPC": cand, "paper point": dict(PAPER_OPERATING_POINT),
                                     "PI": None}, res["verify_ratio_points"])
    summaries = {"tuned GPC": res, "paper point": res["paper_operating_point"],
                 "PI": res["pi_baseline"]}
    st = Stage(Section(
        "Robust tuning over J_load ratio 0.5-1.5 (gpcdrive tune)",
        f"A Sobol search over N_p, N_u, λ, τ and n with local refinement "
        f"({res['candidates_evaluated']} candidates, {res['search_time_s']:.1f} s); every "
        "returned design re-verified by analysis on every plant of the set and by simulation, "
        "including a backlash case. Specification: [tune] section of the configuration."))
    _fig(st, "tuning_robustness.png", plot_robustness(summaries))
    _fig(st, "tuning_responses.png", plot_runs(runs))
    cols = ("max_pole_magnitude_over_set", "min_damping_over_set",
            "min_damping_all_modes_over_set", "overshoot_pct", "settling_time_s",
            "peak_shaft_torque_Nm", "S_un_peak_db", "verified")
    st.section.tables.append(Table(["controller", *cols],
                                   [[k, *(v.get(cc) for cc in cols)] for k, v in
                                    summaries.items()], "worst case over the plant set"))
    paper = res["paper_operating_point"]
    st.claims.append(Claim(
        "Title, Sec. IV", "an appropriately tuned GPC is robust to the load-inertia range "
        "0.5-1.5 and damps the torsional resonance", _verdict(bool(res["found"])),
        f"tuned: N_p = {st_['Np']}, N_u = {st_['Nu']}, λ = {st_['lam']:.3g}, δ = "
        f"{st_['delta']:.3g}, T = (1 - {st_['tau']:.3g} z^-1)^{st_['T_order']}: max |z| "
        f"{res['max_pole_magnitude_over_set']:.4f}, resonant ζ >= "
        f"{res['min_damping_over_set']:.3f}; the paper's operating point: max |z| "
        f"{paper['max_pole_magnitude_over_set']:.4f}, ζ >= {paper['min_damping_over_set']:.3f}",
        "found by search, not by the paper's rules (N_u = 1, long N_p); SI weights"))
    st.summary = {"settings": st_, "found": res["found"],
                  **{k: res.get(k) for k in cols if k != "verified"},
                  "paper_operating_point": {k: paper.get(k) for k in cols},
                  "pi_baseline": {k: res["pi_baseline"].get(k) for k in cols},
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
                     m["overshoot_pct"], m["settling_time_s"]])
        summ[label] = {"reference_gain": d.reference_gain,
                       "max_pole_magnitude_ratio_0.5_1_1.5": rob.max_pole_magnitude.tolist(),
                       "overshoot_pct": m["overshoot_pct"],
                       "settling_time_s": m["settling_time_s"]}
    st.section.tables.append(Table(
        ["signal units", "Σ K [A/(rad/s)]", "max |z| at ratio 0.5", "at 1.0", "at 1.5",
         "overshoot [%]", "settling [s]"], rows,
        "λ, δ of the configuration; step 40 → 43 rad/s"))
    st.summary = summ
    return st


# ---- helpers ----------------------------------------------------------------------------------


def _f(v: float | None, unit: str = "") -> str:
    return "—" if v is None else f"{v:.3g}{unit}"


METRIC_COLS = ("overshoot_pct", "settling_time_s", "rise_time_s", "peak_shaft_torque_Nm",
               "peak_current_A", "final_speed_error", "stable")


def _short(m: dict[str, Any]) -> dict[str, Any]:
    return {k: m.get(k) for k in (*METRIC_COLS, "run_peak_shaft_torque_Nm", "steps")}


def _metrics_table(mets: dict[str, dict[str, Any]]) -> Table:
    return Table(["run", *METRIC_COLS], [[k, *(m.get(c) for c in METRIC_COLS)]
                                        for k, m in mets.items()], "first reference step")


def _tuning_table(tab: Any, caption: str) -> Table:
    cols = [c for c in ("max_pole_magnitude", "resonant_zeta", "overshoot_pct",
                        "settling_time_s", "peak_shaft_torque_Nm", "peak_current_A",
                        "sim_stable") if c in tab.columns]
    return Table([tab.param, *cols], [[v, *(r[c] for c in cols)]
                                     for v, r in zip(tab.values, tab.rows, strict=True)], caption)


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
