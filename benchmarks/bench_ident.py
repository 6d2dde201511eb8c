"""Identification accuracy and speed on simulated closed-loop experiments (issue 13 targets).

For several plants unlike the kiel2010 preset, on both drives (two-mass with a 500 Hz
first-order current loop the fitted model does not have; induction machine + R-FOC with PWM
delay and 200 Hz current loops), with multisine and PRBS excitation: 10 s at 3 kHz, speed
noise 0.03 rad/s, Coulomb and viscous friction on both sides, a 1 Hz PI speed loop holding
40 rad/s. The identification starts from the preset configuration (only k_T, fs, the dead
time's starting value and [ident] are used). Targets: resonance within 1 %, antiresonance
within 2 %, J_drive, J_load, c_T within 5 %; identification of a 10 s record < 2 s.

Then the loop closes: identify -> ``gpcdrive tune`` (library function, reduced budget) on the
identified configuration and its suggested uncertainty set -> the tuned GPC, designed on the
identified model, analysed and simulated on the *true* plant against the tuning spec.

``python benchmarks/bench_ident.py [--quick]`` (quick: one plant, no tuning).
"""

from __future__ import annotations

import math
import sys
import time
import warnings

from _common import best_of, write

from gpcdrive import config
from gpcdrive.design.gpc import GPCSettings, design_gpc
from gpcdrive.ident.excitation import design_excitation
from gpcdrive.ident.experiment import run_experiment
from gpcdrive.ident.fit import identify
from gpcdrive.ident.result import identified_config
from gpcdrive.plant.two_mass import TwoMassParams
from gpcdrive.tuner.evaluate import TuneProblem, analyse_design, simulate_design, violation
from gpcdrive.tuner.search import tune

PLANTS = {
    "A (49.7 Hz, J ratio 1.6)": TwoMassParams(0.05, 0.08, 3000.0, 0.3, 1.71),
    "B (22.5 Hz, light load)": TwoMassParams(0.2, 0.05, 800.0, 0.05, 1.71),
    "C (124 Hz, heavy load)": TwoMassParams(0.01, 0.4, 6000.0, 1.0, 1.71),
}
REALISTIC = {"sim.noise_std_rad_s": 0.03, "plant.friction_coulomb_drive_Nm": 0.4,
             "plant.friction_viscous_drive_Nms": 0.005, "plant.friction_coulomb_load_Nm": 0.3,
             "plant.friction_viscous_load_Nms": 0.005, "sim.current_loop": "first_order",
             "sim.current_bandwidth_hz": 500.0}
RECORD_S = 10.0
TARGETS = {"resonance": 0.01, "antiresonance": 0.02, "J_drive": 0.05, "J_load": 0.05,
           "c_T": 0.05}


def true_config(p: TwoMassParams, drive: str, signal: str) -> config.Config:
    """The simulated drive: plant ``p``, realistic effects, a 10 s experiment."""
    base = config.load().with_overrides({
        "plant.J_drive": p.J_drive, "plant.J_load": p.J_load, "plant.c_T": p.c_T,
        "plant.d_T": p.d_T, **REALISTIC, "sim.drive": drive, "excite.signal": signal})
    period = design_excitation(base).period_samples / base["control"]["fs"]
    return base.with_overrides({"excite.periods": max(4, round(RECORD_S / period))})


def errors(found: TwoMassParams, true: TwoMassParams) -> dict[str, float]:
    """Relative errors (signed)."""
    e = {k: getattr(found, k) / getattr(true, k) - 1 for k in ("J_drive", "J_load", "c_T",
                                                               "d_T")}
    e["resonance"] = found.resonance_hz / true.resonance_hz - 1
    e["antiresonance"] = found.antiresonance_hz / true.antiresonance_hz - 1
    return e


def accuracy(quick: bool) -> tuple[list[dict], list[list[object]]]:
    rows, table, td_table = [], [], []
    plants = dict(list(PLANTS.items())[:1]) if quick else PLANTS
    prior = config.load()
    refined = prior.with_overrides({"ident.time_refinement": True})
    for name, p in plants.items():
        for drive in ("two_mass", "foc"):
            for signal in ("multisine", "prbs"):
                tc = true_config(p, drive, signal)
                data = run_experiment(tc, design_excitation(tc))
                with warnings.catch_warnings(record=True) as caught:
                    warnings.simplefilter("always")
                    res = identify(data, prior)
                t_id = best_of(lambda d=data: identify(d, prior), repeat=3)
                e = errors(res.plant, p)
                t0 = time.perf_counter()
                res_td = identify(data, refined)
                t_td = time.perf_counter() - t0
                e_td = errors(res_td.plant, p)
                ok_td = all(abs(e_td[k]) <= v for k, v in TARGETS.items())
                ok = all(abs(e[k]) <= v for k, v in TARGETS.items())
                rows.append({"plant": name, "drive": drive, "signal": signal,
                             "record_s": data.duration_s, "errors": e, "meets_targets": ok,
                             "identify_time_s": t_id, "delay_samples": res.delay_s / data.Ts,
                             "nrmse_validation": res.fit["nrmse_validation"],
                             "reduced_chi2": res.fit["reduced_chi2"],
                             "warnings": [str(w.message) for w in caught],
                             "time_refined": {"errors": e_td, "meets_targets": ok_td,
                                              "identify_time_s": t_td}})
                td_table.append([name, drive, signal,
                                 *(f"{100 * e_td[k]:+.2f}" for k in ("resonance",
                                                                     "antiresonance",
                                                                     "J_drive", "J_load",
                                                                     "c_T", "d_T")),
                                 f"{t_td * 1e3:.0f}", "yes" if ok_td else "NO"])
                table.append([name, drive, signal, f"{data.duration_s:.2f}",
                              *(f"{100 * e[k]:+.2f}" for k in ("resonance", "antiresonance",
                                                               "J_drive", "J_load", "c_T",
                                                               "d_T")),
                              f"{res.fit['nrmse_validation']:.3f}", f"{t_id * 1e3:.0f}",
                              "yes" if ok else "NO"])
                print(table[-1], flush=True)
    return rows, table, td_table


def _settings(st: dict) -> GPCSettings:
    def seq(v):
        return tuple(v) if isinstance(v, list) else v

    return GPCSettings(N_p=st["Np"], N_u=st["Nu"], lam=seq(st["lam"]), delta=seq(st["delta"]),
                       tau=st["tau"], T_order=st["T_order"], T=tuple(st["T"]), N1=st["N1"],
                       N2=st["N2"])


def close_the_loop(name: str, drive: str) -> dict:
    """identify -> tune (reduced budget) -> the tuned design on the true plant."""
    p = PLANTS[name]
    tc = true_config(p, drive, "multisine")
    data = run_experiment(tc, design_excitation(tc))
    prior = config.load()
    res = identify(data, prior)
    # a 2 rad/s step: small enough that none of the plants needs the current limit to settle
    # in 250 ms (plant C: 2 rad/s x 0.41 kg m^2 / (1.71 Nm/A x 8 A) = 60 ms at full current;
    # the default 10 rad/s would need 300 ms, beyond the spec whatever the controller)
    effort = {"tune.ratio_points": 3, "tune.backlash_deg": 0.0, "tune.step_rad_s": 2.0}
    if "prefilter_hz_max" in prior["tune"]:  # keep the RST law alone (no reference prefilter)
        effort["tune.prefilter_hz_max"] = 0.0
    ic = identified_config(prior, res, data.fs).with_overrides(effort)
    problem = TuneProblem.from_config(ic)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = tune(problem, n_samples=256, refine_budget=40, workers=2, verify_points=5)
    t_tune = time.perf_counter() - t0
    design = design_gpc(ic.model(), _settings(s["settings"]), warn_unstable=False)
    # the true plant: its own parameters and dead time, a one-point J_load "set" around it,
    # the realistic simulation (friction, noise, current-loop lag) of the experiment
    truth = tc.with_overrides({**{k: v for k, v in effort.items() if k.startswith("tune.")},
                               "analysis.ratio_min": 0.9999, "analysis.ratio_max": 1.0001,
                               "tune.ratio_points": 2, "tune.c_T_scales": [1.0],
                               "tune.d_T_scales": [1.0], "tune.extra_dead_times": 0,
                               "sim.drive": drive})
    tp = TuneProblem.from_config(truth)
    fig = {**analyse_design(design, tp), **simulate_design(design, tp)}
    viol = violation(fig, tp.spec)
    spec = tp.spec
    return {"plant": name, "drive": drive, "identified": res.summary()["plant"],
            "tune_found": bool(s["found"]), "tune_time_s": t_tune,
            "settings": {k: s["settings"][k] for k in ("Np", "Nu", "lam", "tau", "T_order")},
            "true_plant": {
                "max_pole_magnitude": fig["max_pole_magnitude_over_set"],
                "min_damping": fig["min_damping_over_set"],
                "overshoot_pct": fig["overshoot_pct"], "settling_time_s": fig["settling_time_s"],
                "S_un_peak_db": fig["S_un_peak_db"], "S_yn_peak_db": fig["S_yn_peak_db"]},
            "spec": {"max_pole_magnitude": spec.max_pole_magnitude, "zeta_min": spec.zeta_min,
                     "overshoot_pct_max": spec.overshoot_pct_max,
                     "settling_time_s_max": spec.settling_time_s_max,
                     "S_un_peak_db_max": spec.S_un_peak_db_max,
                     "S_yn_peak_db_max": spec.S_yn_peak_db_max},
            "violation": viol, "meets_spec_on_true_plant": bool(viol == 0.0)}


def main() -> None:
    quick = "--quick" in sys.argv
    rows, table, td_table = accuracy(quick)
    loops = [] if quick else [close_the_loop(name, drive) for name in PLANTS
                              for drive in ("two_mass", "foc")]
    for lp in loops:
        print(lp, flush=True)
    ok = all(r["meets_targets"] for r in rows)
    t_max = max(r["identify_time_s"] for r in rows)
    loop_rows = [[lp["plant"], lp["drive"], "yes" if lp["tune_found"] else "no",
                  f"{lp['tune_time_s']:.0f}",
                  f"{lp['true_plant']['max_pole_magnitude']:.5f}",
                  f"{lp['true_plant']['min_damping']:.3f}",
                  f"{lp['true_plant']['overshoot_pct']:.2f}",
                  f"{lp['true_plant']['settling_time_s'] * 1e3:.0f}"
                  if math.isfinite(lp['true_plant']['settling_time_s']) else "inf",
                  "yes" if lp["meets_spec_on_true_plant"] else "NO"] for lp in loops]
    write("ident", {"targets": TARGETS, "record_s": RECORD_S, "realistic": REALISTIC,
                    "all_meet_targets": ok, "identify_time_s_max": t_max, "cases": rows,
                    "closed_loop": loops},
          [("Accuracy (signed errors in %, 10 s records)",
            ["plant", "drive", "signal", "record s", "f_res", "f_ares", "J_drive", "J_load",
             "c_T", "d_T", "NRMSE val", "identify ms", "targets"], table),
           ("The same records with ident.time_refinement = true (signed errors in %)",
            ["plant", "drive", "signal", "f_res", "f_ares", "J_drive", "J_load", "c_T", "d_T",
             "identify ms", "targets"], td_table),
           ("identify -> tune -> true plant (2 rad/s steps; spec: abs(z) <= 0.999, zeta >= 0.1, "
            "overshoot <= 10 %, settling <= 250 ms, S_un <= 50 dB, S_yn <= 12.5 dB)",
            ["plant", "drive", "tune found", "tune s", "max abs(z)", "zeta res", "overshoot %",
             "settling ms", "meets spec"], loop_rows)])


if __name__ == "__main__":
    main()
