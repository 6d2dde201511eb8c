"""Simulation benchmark: control steps per second of the closed-loop kernel, a 10^4-scenario
batch on all cores, and python-control's ``input_output_response`` on the same discrete loop.

Run: ``python benchmarks/bench_sim.py [--quick]`` → results/sim.json, results/sim.md.

(a) single scenario: two-mass + 2.52° backlash + GPC (RST kernel, limitation network) at
    3 kHz with 10 RK4 sub-steps; kernel only (best of several) and end-to-end ``simulate()``.
(b) batch: 10^4 scenarios × 1 s (grid over J_load ratio × backlash × controller × seed) with
    ``run_batch`` on all cores (--quick: 10^3), wall time including designs and metrics.
(c) python-control: the linear loop (exact ZOH plant, dead-time line, the same RST kernel with
    the limit) as a discrete ``NonlinearIOSystem`` (dt = Ts) through ``input_output_response``,
    timed side by side with our kernel on the same loop; both outputs are compared.
JIT: first call in a fresh process with an empty numba cache (compile) and with the cache.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from _common import best_of, write

import gpcdrive.config as cfg
from gpcdrive.control import kernels as ck
from gpcdrive.sim import kernels as sk
from gpcdrive.sim.simulate import PackedRun, pack_two_mass
from gpcdrive.studies.batch import grid, run_batch

TARGETS = {"steps_per_s_a": 2_000_000, "batch_10k_s": 30.0}
FIG7 = {"plant.backlash_deg": 2.52, "sim.substeps": 10, "control.fs": 3000.0}


def build_scenario(c: cfg.Config) -> PackedRun:
    """The packed kernel arguments of ``c``'s two-mass run (as Config.simulate packs them)."""
    return pack_two_mass(c.mechanics(), c.controller(), c.scenario())


def kernel_rate(c: cfg.Config, repeat: int) -> float:
    """Control steps per second of run_two_mass alone (scenario packed once)."""
    sc = build_scenario(c)
    out = np.empty((sk.N_SIG, sc.n_steps))
    ss, ast = np.zeros(1), np.zeros(sk.act_state_size(sc.ap))

    def run() -> None:
        sk.run_two_mass(*sc.kernel_args(), out, ss, ast)

    run()
    return sc.n_steps / best_of(run, repeat=repeat)


def control_loop_system(c: cfg.Config):
    """The linear closed loop as a discrete python-control NonlinearIOSystem (input w)."""
    import control  # noqa: PLC0415  (slow import; only this benchmark needs it)
    from scipy.linalg import expm  # noqa: PLC0415

    p = c.plant()
    Ts, d = c.Ts, c["control"]["dead_time"]
    Ac, Bc, _, _ = p.state_space()
    M = np.zeros((4, 4))
    M[:3, :3], M[:3, 3:] = Ac, Bc
    E = expm(M * Ts)
    Phi, Gam = E[:3, :3], E[:3, 3]
    sc = build_scenario(c)
    coef, n_c = sc.coef, sc.cstate.size

    def upd(t, x, u, params):
        xp, line, cs = x[:3], x[3:3 + d], x[3 + d:].copy()
        ui = ck.rst_step(coef, cs, xp[0], u[0])
        applied = line[0] if d > 0 else ui
        new_line = np.r_[line[1:], ui] if d > 0 else line
        return np.concatenate([Phi @ xp + Gam * applied, new_line, cs])

    def out(t, x, u, params):
        return x[:1]

    sys_ = control.NonlinearIOSystem(upd, out, inputs=1, outputs=1, states=3 + d + n_c,
                                     dt=Ts, name="gpc_loop")
    x0 = np.concatenate([sc.x0, np.zeros(d), sc.cstate])
    return control, sys_, x0


def python_control_side_by_side(n_steps: int, repeat: int) -> dict[str, float]:
    c = cfg.load().with_overrides({"sim.t_end": (n_steps - 1) / 3000.0,
                                   "sim.steps": [[0.005, 41.0]], "gpc.Np": 600})
    control, sys_, x0 = control_loop_system(c)
    T = np.arange(n_steps) * c.Ts
    sc = build_scenario(c)
    W = sk.profile_value  # reference as the kernel sees it
    U = np.array([W(sc.ref_k, sc.ref_v, sc.w0, k) for k in range(n_steps)])
    res = {}

    def run_ct():
        res["ct"] = control.input_output_response(sys_, T, U, x0)

    t_ct = best_of(run_ct, repeat=repeat)
    r = c.simulate()
    t_k = best_of(lambda: c.simulate(), repeat=max(repeat, 5))
    sc_rate = kernel_rate(c, max(repeat, 5))
    y_ct = np.asarray(res["ct"].outputs).ravel()
    return {
        "n_steps": n_steps,
        "python_control_us_per_step": t_ct / n_steps * 1e6,
        "kernel_us_per_step": 1e6 / sc_rate,
        "simulate_us_per_step": t_k / n_steps * 1e6,
        "ratio_python_control_over_kernel": (t_ct / n_steps) * sc_rate,
        "ratio_python_control_over_simulate": t_ct / t_k,
        # our loop integrates with RK4 (10 sub-steps), python-control steps the exact ZOH
        "max_abs_speed_difference_rad_s": float(np.max(np.abs(y_ct - r.w_drive))),
    }


def jit_times() -> dict[str, float]:
    """Seconds for import + first simulate() in a fresh process: cold (empty cache) and warm."""
    code = ("import time; t = time.perf_counter(); import gpcdrive.config as c; "
            "import gpcdrive.sim.simulate; t1 = time.perf_counter(); "
            "c.load().with_overrides({'sim.t_end': 0.01, 'sim.steps': [[0.0, 40.0]]}).simulate();"
            "c.load().with_overrides({'sim.t_end': 0.01, 'sim.steps': [[0.0, 40.0]],"
            " 'sim.controller': 'pi'}).simulate(); print(t1 - t, time.perf_counter() - t1)")
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=tmp)
        for label in ("cold", "warm"):  # the second run loads what the first compiled
            r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                               text=True, check=True)
            imp, first = map(float, r.stdout.split())
            out[f"import_s_{label}"] = imp
            out[f"first_two_runs_s_{label}"] = first
    return out


def batch(n_total: int, processes: int) -> dict[str, float]:
    base = cfg.load().with_overrides({"sim.t_end": 1.0, "sim.steps": [[0.01, 50.0],
                                                                     [0.5, 40.0]]})
    n_seed = max(1, n_total // (25 * 20 * 2))
    spec = {"sim.J_load_ratio": [float(x) for x in np.linspace(0.5, 1.5, 25)],
            "plant.backlash_deg": [float(x) for x in np.linspace(0.0, 10.51, 20)],
            "sim.controller": ["gpc", "pi"], "sim.seed": list(range(n_seed)),
            "sim.noise_std_rad_s": [0.01]}
    scen = grid(spec)
    t0 = time.perf_counter()
    rows = run_batch(base, scen, workers=processes, progress=False, keep_steps=False)
    wall = time.perf_counter() - t0
    n_steps = 3001 * len(rows)
    return {"scenarios": len(rows), "processes": processes, "wall_s": wall,
            "control_steps_per_s": n_steps / wall,
            "stable_fraction_gpc": float(np.mean([r["stable"] for r in rows
                                                  if r["sim.controller"] == "gpc"])),
            "stable_fraction_pi": float(np.mean([r["stable"] for r in rows
                                                 if r["sim.controller"] == "pi"]))}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    rep = 3 if args.quick else 7
    jit = jit_times()
    t_end = 2.0 if args.quick else 10.0
    rates = {}
    rows_a = []
    for label, extra in [("GPC, backlash 2.52°, deadtime", {}),
                         ("GPC, linear shaft, deadtime", {"plant.backlash_deg": 0.0}),
                         ("GPC, backlash, first-order current loop",
                          {"sim.current_loop": "first_order"}),
                         ("GPC, backlash, encoder 4096 + noise", {"sim.encoder_lines": 4096,
                                                                  "sim.noise_std_rad_s": 0.01}),
                         ("PI, backlash 2.52°, deadtime", {"sim.controller": "pi"})]:
        c = cfg.load().with_overrides({**FIG7, "sim.t_end": t_end, **extra})
        kr = kernel_rate(c, rep)
        n = int(round(t_end * 3000)) + 1
        te = best_of(lambda c=c: c.simulate(), repeat=rep)
        rates[label] = {"kernel_steps_per_s": kr, "simulate_steps_per_s": n / te}
        rows_a.append([label, kr / 1e6, n / te / 1e6, 1e9 / kr])
    a = rates["GPC, backlash 2.52°, deadtime"]["kernel_steps_per_s"]
    pc = python_control_side_by_side(300 if args.quick else 900, 1 if args.quick else 3)
    nb = 1000 if args.quick else 10_000
    procs = os.cpu_count() or 1
    b = batch(nb, procs)
    b_10k_est = b["wall_s"] * 10_000 / b["scenarios"]
    summary = {
        "jit": jit, "single": rates, "python_control": pc, "batch": b,
        "batch_10k_s_estimate": b_10k_est, "targets": TARGETS,
        "met": {"steps_per_s_a": a >= TARGETS["steps_per_s_a"],
                "batch_10k_s": b_10k_est <= TARGETS["batch_10k_s"]},
    }
    write("sim", summary, [
        (f"(a) Single scenario, 3 kHz, 10 RK4 sub-steps, {t_end:g} s simulated",
         ["scenario", "kernel [M steps/s]", "simulate() [M steps/s]", "kernel [ns/step]"],
         rows_a),
        ("(b) Batch of 1 s scenarios on all cores (J_load ratio × backlash × controller × "
         "seed)", ["scenarios", "processes", "wall [s]", "control steps/s",
                   "10^4 scenarios [s]"],
         [[b["scenarios"], b["processes"], b["wall_s"], b["control_steps_per_s"],
           b_10k_est]]),
        ("(c) python-control input_output_response on the same discrete loop, side by side",
         ["steps", "python-control [µs/step]", "kernel [µs/step]", "simulate() [µs/step]",
          "ratio (python-control / kernel)", "max |Δw| [rad/s]"],
         [[pc["n_steps"], pc["python_control_us_per_step"], pc["kernel_us_per_step"],
           pc["simulate_us_per_step"], pc["ratio_python_control_over_kernel"],
           pc["max_abs_speed_difference_rad_s"]]]),
        ("JIT (fresh process; numba cache empty = cold, filled = warm)",
         ["what", "cold [s]", "warm [s]"],
         [["import gpcdrive.sim", jit["import_s_cold"], jit["import_s_warm"]],
          ["first GPC + PI run", jit["first_two_runs_s_cold"],
           jit["first_two_runs_s_warm"]]]),
        ("Targets", ["what", "target", "measured", "met"], [
            ["(a) kernel control steps/s", TARGETS["steps_per_s_a"], a,
             summary["met"]["steps_per_s_a"]],
            ["(b) 10^4 × 1 s on all cores [s]", TARGETS["batch_10k_s"], b_10k_est,
             summary["met"]["batch_10k_s"]],
        ]),
    ])


if __name__ == "__main__":
    main()
