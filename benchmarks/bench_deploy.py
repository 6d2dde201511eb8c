"""Deployment benchmark (#17): the FMU in FMPy and the controller on a Cortex-M4F in QEMU.

Run: ``python benchmarks/bench_deploy.py [--quick]`` → results/deploy.json, results/deploy.md.

FMU: the paper's design (fs = 3 kHz, Np = 600) as ``gpc.fmu`` (double); a 60 s run at 3 kHz
(180,000 communication steps) in FMPy two ways, side by side in one run: (a) a closed loop,
``FMU2Slave`` stepping (setReal, doStep, getReal) against the design model's difference
equation in Python (the C harness plant of ``codegen/verify.py``), reference 40 → 50 → 40 rad/s
and a 4 A load step; (b) ``fmpy.simulate_fmu`` replaying a recorded input table (FMPy's own
master algorithm). Alongside, the same closed loop with the Python ``RSTController`` (whose
outputs the FMU must equal bit for bit; the check is part of the benchmark). Best of 3.

Cortex-M4F: for Np = 50, 150, 600, 1000 the float controller is cross-compiled
(``arm-none-eabi-gcc -O2 -mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard
-ffp-contract=off``), run in ``qemu-system-arm -M mps2-an386`` on a recorded 3000-period input
sequence and compared with the host float build; size from ``arm-none-eabi-size`` (the
controller's object gathered in one section), instructions per step counted by QEMU
(``-singlestep -d exec,nochain -dfilter``) over 40 periods, and the static instruction count of
the straight-line step function from the disassembly.

Glitch recovery (#11 5.1): the Python RSTController in closed loop on the design model
(reference 40 → 45 rad/s, saturating), one glitch at period 100 of each kind; periods until the
output stays within 1e-3 A of the glitch-free run, against the stated bound
``verify.recovery_steps`` (N_p = 100: max |z| = 0.9899; the paper's N_p = 600: 0.99902).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
from _common import write

import gpcdrive as g
from gpcdrive.codegen.cortex_m4 import build_and_run, missing_tools, recorded_inputs
from gpcdrive.codegen.fmu import build_fmu
from gpcdrive.codegen.verify import plant_output, recovery_steps

FS = 3000.0
T_END = 60.0
I_MAX = 8.0
W_MAX = 607.2  # config default 4 x plant.speed_rated_rad_s
TARGET_FMU_S = 10.0
TARGET_INSNS = 200
TARGET_TEXT_B = 2048


def _design(Np: int):
    m = g.discretize(g.TwoMassParams.kiel2010(), 1 / FS, 1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return g.design_gpc(m, g.GPCSettings(N_p=Np), warn_unstable=False)


def _scenario(n: int):
    w = np.full(n, 40.0)
    w[int(0.02 * FS):] = 50.0
    w[n // 2:] = 40.0
    dist = np.zeros(n)
    dist[n // 3:] = 4.0
    noise = np.random.default_rng(3).normal(0.0, 0.01, n)
    return w, dist, noise


def _closed_loop(step, model, w, dist, noise):
    A, num = [float(a) for a in model.A], [float(b) for b in model.num]
    yh, uh = [40.0] * 8, [0.0] * 8
    n = w.size
    u = np.empty(n)
    y_out = np.empty(n)
    for t in range(n):
        y = plant_output(A, num, yh, uh)
        ut = step(t, float(y + noise[t]), float(w[t]))
        yh = [y] + yh[:-1]
        uh = [ut + float(dist[t])] + uh[:-1]
        u[t] = ut
        y_out[t] = y
    return u, y_out


def bench_fmu(work: Path, reps: int) -> tuple[dict, list[list[object]]]:
    from fmpy import extract, read_model_description, simulate_fmu
    from fmpy.fmi2 import FMU2Slave

    d = _design(600)
    Ts = d.rst.Ts
    n = int(round(T_END * FS))
    path = build_fmu(d, work, name="gpc", i_max_A=I_MAX, w0_rad_s=40.0, w_max_rad_s=W_MAX)
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unz = extract(str(path))
    w, dist, noise = _scenario(n)
    times = {"fmu_closed_loop": [], "python_closed_loop": [], "simulate_fmu": []}
    u_fmu = u_py = None
    y_rec = None
    for _ in range(reps):
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=unz, modelIdentifier="gpc",
                        instanceName="bench")
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setReal([vr["w_M0_rad_s"], vr["i_sq0_A"], vr["i_max_A"]], [40.0, 0.0, I_MAX])
        fmu.exitInitializationMode()
        vin, vout = [vr["w_M_rad_s"], vr["w_ref_rad_s"]], [vr["i_sq_ref_A"]]

        def fstep(t, y, wt, fmu=fmu, vin=vin, vout=vout):
            fmu.setReal(vin, [y, wt])
            fmu.doStep(currentCommunicationPoint=t * Ts, communicationStepSize=Ts)
            return fmu.getReal(vout)[0]

        t0 = time.perf_counter()
        u_fmu, y_rec = _closed_loop(fstep, d.rst.model, w, dist, noise)
        times["fmu_closed_loop"].append(time.perf_counter() - t0)
        fmu.terminate()
        fmu.freeInstance()
        ctl = g.RSTController(d, I_MAX, y0=40.0, y_max=W_MAX)
        t0 = time.perf_counter()
        u_py, _ = _closed_loop(lambda t, y, wt, c=ctl: c.step(y, wt), d.rst.model, w, dist,
                               noise)
        times["python_closed_loop"].append(time.perf_counter() - t0)
        sig = np.zeros(n, dtype=[("time", float), ("w_M_rad_s", float), ("w_ref_rad_s", float)])
        sig["time"] = np.arange(n) * Ts
        sig["w_M_rad_s"] = y_rec + noise
        sig["w_ref_rad_s"] = w
        t0 = time.perf_counter()
        res = simulate_fmu(str(path), start_time=0.0, stop_time=(n - 1) * Ts, step_size=Ts,
                           output_interval=Ts, input=sig, output=["i_sq_ref_A"])
        times["simulate_fmu"].append(time.perf_counter() - t0)
    identical = bool(np.array_equal(u_fmu, u_py))
    replay_identical = bool(np.array_equal(res["i_sq_ref_A"][1:], u_py[:-1]))
    best = {k: min(v) for k, v in times.items()}
    out = {"t_end_s": T_END, "fs_hz": FS, "steps": n, "best_s": best,
           "closed_loop_bit_identical": identical, "simulate_fmu_bit_identical": replay_identical,
           "saturated_fraction": float(np.mean(np.abs(u_py) >= I_MAX)),
           "target_s": TARGET_FMU_S, "met": best["fmu_closed_loop"] < TARGET_FMU_S}
    rows = [["FMPy FMU2Slave closed loop (Python plant)", best["fmu_closed_loop"],
             best["fmu_closed_loop"] / n * 1e6, "yes" if identical else "NO"],
            ["fmpy.simulate_fmu, recorded inputs", best["simulate_fmu"],
             best["simulate_fmu"] / n * 1e6, "yes" if replay_identical else "NO"],
            ["Python RSTController closed loop (same plant)", best["python_closed_loop"],
             best["python_closed_loop"] / n * 1e6, "reference"]]
    return out, rows


def bench_m4(work: Path, quick: bool) -> tuple[dict, list[list[object]]]:
    res, rows = {}, []
    for Np in ((150, 600) if quick else (50, 150, 600, 1000)):
        d = _design(Np)
        y, w = recorded_inputs(d, I_MAX, W_MAX, 40.0, 3000)
        t0 = time.perf_counter()
        r = build_and_run(d, y, w, y0=40.0, i_max_A=I_MAX, w_max_rad_s=W_MAX,
                          directory=work / f"m4_{Np}", count_steps=40)
        dt = time.perf_counter() - t0
        ins = r.insns_per_step
        res[str(Np)] = {"bit_identical": r.identical, "steps": len(r.target_lines),
                        "ctl_text_bytes": r.ctl_text_bytes, "step_fn_bytes": r.step_fn_bytes,
                        "step_fn_insns_static": r.step_fn_insns_static,
                        "insns_per_step_min": min(ins), "insns_per_step_max": max(ins),
                        "build_and_run_s": dt, "nominally_stable": d.rst.stable}
        rows.append([Np, "yes" if r.identical else "NO", len(r.target_lines), r.ctl_text_bytes,
                     r.step_fn_bytes, r.step_fn_insns_static, max(ins), dt])
    return res, rows


GLITCHES = {
    "y = NaN": ("y", float("nan")), "y = 1e308": ("y", 1e308), "w = +inf": ("w", float("inf")),
    "y = 2e306": ("y", 2e306), "y = 600 rad/s (plausible)": ("y", 600.0),
    "y = -600 rad/s (plausible)": ("y", -600.0), "NaN burst, 50 periods": ("burst", 0.0),
    "realised u = 1e308 (update)": ("u", 1e308),
}


def _glitch_run(d, n, kind, val, t0=100):
    ctl = g.RSTController(d, I_MAX, y0=40.0, y_max=W_MAX)
    A, num = [float(a) for a in d.rst.model.A], [float(b) for b in d.rst.model.num]
    yh, uh = [40.0] * 8, [0.0] * 8
    u = np.empty(n)
    for t in range(n):
        y = plant_output(A, num, yh, uh)
        w = 45.0 if t >= 10 else 40.0
        if t == t0 and kind == "u":
            ctl.compute(y, w)
            ctl.update(val)
            ut = ctl.u
        elif (t == t0 and kind in ("y", "w")) or (kind == "burst" and t0 <= t < t0 + 50):
            ut = ctl.step(val if kind == "y" else (float("nan") if kind == "burst" else y),
                          val if kind == "w" else w)
        else:
            ut = ctl.step(y, w)
        yh = [y] + yh[:-1]
        uh = [ut] + uh[:-1]
        u[t] = ut
    return u


def bench_recovery() -> tuple[dict, list[list[object]]]:
    res, rows = {}, []
    for Np in (100, 600):
        d = _design(Np)
        N = recovery_steps(d.rst, I_MAX, 1e-3)
        n = 100 + N + 50
        ref = _glitch_run(d, n, "", 0.0)
        for name, (kind, val) in GLITCHES.items():
            u = _glitch_run(d, n, kind, val)
            bad = np.nonzero(np.abs(u - ref) > 1e-3)[0]
            last = int(bad[-1]) - 100 + 1 if bad.size else 0
            res[f"{Np}/{name}"] = {"recovery_periods": last, "bound_periods": N,
                                   "max_dev_A": float(np.max(np.abs(u - ref)))}
            rows.append([Np, name, float(np.max(np.abs(u - ref))), last, last / FS * 1e3, N,
                         "yes" if last <= N else "NO"])
    return res, rows


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    miss = missing_tools()
    if miss:
        print(f"missing {', '.join(miss)}: nothing to measure", file=sys.stderr)
        sys.exit(1)
    with tempfile.TemporaryDirectory() as tmp:
        fmu, fmu_rows = bench_fmu(Path(tmp), 1 if args.quick else 3)
        m4, m4_rows = bench_m4(Path(tmp), args.quick)
    rec, rec_rows = bench_recovery()
    ins_max = max(v["insns_per_step_max"] for v in m4.values())
    text_max = max(v["ctl_text_bytes"] for v in m4.values())
    flat = len({(v["ctl_text_bytes"], v["insns_per_step_max"]) for v in m4.values()}) == 1
    summary = {"fmu": fmu, "cortex_m4": m4, "recovery": rec,
               "met": {"fmu_60s_under_10s": fmu["met"], "insns_le_200": ins_max <= TARGET_INSNS,
                       "text_le_2kB": text_max <= TARGET_TEXT_B, "flat_in_Np": flat,
                       "recovery_within_bound": all(v["recovery_periods"] <= v["bound_periods"]
                                                    for v in rec.values()),
                       "all_bit_identical": all(v["bit_identical"] for v in m4.values())
                       and fmu["closed_loop_bit_identical"]}}
    write("deploy", summary, [
        (f"FMU (double, Np = 600): {T_END:g} s at {FS:g} Hz = {fmu['steps']} steps in FMPy "
         f"(best of {1 if args.quick else 3})",
         ["run", "wall time [s]", "µs per step", "bit-identical to Python"], fmu_rows),
        ("Cortex-M4F (float) in QEMU mps2-an386 vs host float build",
         ["Np", "bit-identical", "steps", "controller .text [B]", "step function [B]",
          "step fn instructions (static)", "instructions per step (QEMU)", "build+run [s]"],
         m4_rows),
        ("Glitch recovery (Python RSTController, closed loop on the design model, 3 kHz, "
         "w_max = 607.2 rad/s): periods until |u - u_glitch-free| <= 1e-3 A for good",
         ["Np", "glitch at period 100", "max deviation [A]", "recovery [periods]",
          "recovery [ms]", "stated bound N", "within"], rec_rows),
        ("Targets", ["what", "target", "measured", "met"], [
            ["FMU 60 s at 3 kHz in FMPy, closed loop [s]", TARGET_FMU_S,
             fmu["best_s"]["fmu_closed_loop"], fmu["met"]],
            ["instructions per step (any Np)", TARGET_INSNS, ins_max, ins_max <= TARGET_INSNS],
            ["controller .text [B] (any Np)", TARGET_TEXT_B, text_max,
             text_max <= TARGET_TEXT_B],
            ["flat in Np (same size and count)", "yes", "yes" if flat else "no", flat],
        ]),
    ])


if __name__ == "__main__":
    main()
