"""FOC drive benchmark: control steps per second of the full drive (IM + averaged VSI + R-FOC +
GPC + two-mass + backlash) at 3 kHz, on one core, side by side with motulator if importable.

Run: ``python benchmarks/bench_foc.py [--quick] [--motulator-path DIR]`` → results/foc.json, .md.

Times are CPU seconds of this process (``time.process_time``; the machine is shared with other
jobs, which distorts wall time — wall-clock rates are listed as well).

* gpcdrive: ``run_foc`` (numba, compiled before timing), best of ``repeat`` runs of
  ``t_sim`` simulated seconds, for several RK4 sub-step counts; the accuracy column is the
  largest motor-speed deviation from a 128-sub-step run of the same scenario (rad/s), so speed
  and accuracy are read off the same row. Averaged inverter, and one row with
  carrier-comparison PWM (7 switching segments per period, each with its own RK4 steps).
* motulator (solve_ivp per control period, pure Python; ``pip install motulator``, or
  ``--motulator-path`` to a ``pip install --target`` folder): its own current-vector control
  with PI speed control, the same machine (inverse-Γ parameters of the 5.5 kW preset) and
  two-mass mechanics (no backlash: motulator has none), U_DC = 565 V, at 8 kHz (the issue's
  reference point) and at 3 kHz. Not the same controller, so a cost comparison, not a result
  comparison.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.metadata
import os
import sys
import time

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_v, "1")  # one core: no helper threads in the CPU time

import numpy as np  # noqa: E402
from _common import write  # noqa: E402

from gpcdrive import config as cfg  # noqa: E402
from gpcdrive.sim import foc_kernel as fk  # noqa: E402
from gpcdrive.sim.foc_sim import FOCPackedRun, build_foc_run  # noqa: E402

SCENARIO = ["plant.backlash_deg=2.52", "sim.w0=40", "sim.load_steps=[[0.5, 3.0]]"]


def best_cpu(fn, repeat: int) -> tuple[float, float]:
    """Best (CPU seconds, wall seconds) of ``repeat`` calls: the CPU time of this process is
    the single-core cost even when other jobs share the machine (wall time is reported too)."""
    best_cpu_s, best_wall_s = float("inf"), float("inf")
    for _ in range(repeat):
        c0, w0 = time.process_time(), time.perf_counter()
        fn()
        best_cpu_s = min(best_cpu_s, time.process_time() - c0)
        best_wall_s = min(best_wall_s, time.perf_counter() - w0)
    return best_cpu_s, best_wall_s


def _steps_profile(t_sim: float) -> list[str]:
    # 40 -> 50 -> 40 rad/s every second: the limit, the backlash and the load all act
    pairs = [[float(t) + 0.01, 50.0 if t % 2 == 0 else 40.0] for t in range(int(t_sim))]
    return [f"sim.t_end={t_sim}", f"sim.steps={pairs}"]


def build_foc_scenario(c: cfg.Config) -> FOCPackedRun:
    """The packed kernel arguments of ``c``'s FOC run (as Config.simulate packs them)."""
    dc = c.with_overrides({"sim.drive": "foc"})
    return build_foc_run(dc.foc_drive(), dc.controller(), dc.scenario())


def bench_gpcdrive(t_sim: float, repeat: int, substeps: list[int],
                   controller: str = "gpc", pwm: str = "averaged") -> list[dict[str, float]]:
    base = cfg.load(overrides=[*SCENARIO, *_steps_profile(t_sim), f"sim.controller={controller}",
                               f"drive.pwm='{pwm}'"])
    ref_sc = build_foc_scenario(base.with_overrides({"sim.substeps": 128}))
    ref = ref_sc.run()
    rows = []
    for n in substeps:
        sc = build_foc_scenario(base.with_overrides({"sim.substeps": n}))
        out = sc.run()  # compiles on the first call (cached afterwards)
        t, wall = best_cpu(sc.run, repeat)
        err = float(np.max(np.abs(out[fk.O_W_DRIVE] - ref[fk.O_W_DRIVE])))
        rows.append({"controller": controller, "pwm": pwm, "substeps": n,
                     "control_steps": sc.n_steps,
                     "cpu_seconds": t, "wall_seconds": wall, "steps_per_s": sc.n_steps / t,
                     "steps_per_s_wall": sc.n_steps / wall,
                     "us_per_step": t / sc.n_steps * 1e6, "max_speed_error_rad_s": err})
    return rows


def _import_motulator(path: str | None):
    if path:
        sys.path.insert(0, path)
    try:
        return (importlib.import_module("motulator.drive.model"),
                importlib.import_module("motulator.drive.control.im"),
                importlib.import_module("motulator.drive.utils"))
    except ImportError:
        return None


def bench_motulator(mods, fs: float, t_stop: float) -> dict[str, float]:
    model, control, utils = mods
    m = cfg.load().machine()
    ig = m.inverse_gamma
    par = utils.InductionMachineInvGammaPars(n_p=m.pole_pairs, R_s=ig["R_s"], R_R=ig["R_R"],
                                             L_sgm=ig["L_sigma"], L_M=ig["L_M"])
    mech = model.TwoMassMechanicalSystem(utils.TwoMassMechanicalSystemPars(
        J_M=0.03338, J_L=0.12887, K_S=1700.0, C_S=0.15))
    mdl = model.Drive(model.VoltageSourceConverter(u_dc=565.0),
                      model.InductionMachine(
                          utils.InductionMachinePars.from_inv_gamma_model_pars(par)), mech)
    ref_cfg = control.CurrentReferenceCfg(par, max_i_s=8.0, nom_psi_R=m.k_r * 0.6)
    ctrl = control.CurrentVectorControl(par, ref_cfg, J=0.16225, T_s=1.0 / fs,
                                        sensorless=False)
    ctrl.ref.w_m = lambda t: (t > 0.02) * 10.0
    sim = model.Simulation(mdl, ctrl)
    dt, wall = best_cpu(lambda: sim.simulate(t_stop=t_stop), 1)
    n = round(t_stop * fs)
    return {"fs_hz": fs, "control_steps": n, "cpu_seconds": dt, "wall_seconds": wall,
            "steps_per_s": n / dt, "steps_per_s_wall": n / wall}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--motulator-path", default=None,
                    help="folder holding the motulator package (pip install --target)")
    args = ap.parse_args()
    t_sim = 2.0 if args.quick else 10.0
    repeat = 3 if args.quick else 5
    rows = bench_gpcdrive(t_sim, repeat, [1, 2, 4, 10])
    rows += bench_gpcdrive(t_sim, repeat, [4], controller="pi")
    rows += bench_gpcdrive(t_sim, repeat, [4], pwm="carrier")

    mods = _import_motulator(args.motulator_path)
    mot_rows: list[dict[str, float]] = []
    mot_note = "motulator not importable: not measured"
    if mods is not None:
        t_stop = 0.1 if args.quick else 0.3
        mot_rows = [bench_motulator(mods, fs, t_stop) for fs in (8000.0, 3000.0)]
        mod = importlib.import_module("motulator")
        try:
            ver = importlib.metadata.version("motulator")
        except importlib.metadata.PackageNotFoundError:
            ver = "?"
        mot_note = f"motulator {ver} from {os.path.dirname(mod.__file__)}"
    ours4 = next(r for r in rows if r["substeps"] == 4 and r["controller"] == "gpc"
                 and r["pwm"] == "averaged")
    ratios = [{"motulator_fs_hz": r["fs_hz"],
               "ratio_gpcdrive_4substeps_over_motulator": ours4["steps_per_s"] / r["steps_per_s"]}
              for r in mot_rows]

    write("foc", {"gpcdrive": rows, "motulator": mot_rows, "motulator_note": mot_note,
                  "ratios": ratios, "target_steps_per_s": 300000, "t_sim_s": t_sim}, [
        (f"Full FOC drive at 3 kHz, one core, {t_sim:g} s simulated (best of {repeat})",
         ["controller", "inverter", "RK4 sub-steps", "control steps per CPU-s", "CPU us/step",
          "steps per wall-s", "max |w - w_128| rad/s"],
         [[r["controller"], r["pwm"], r["substeps"], r["steps_per_s"], r["us_per_step"],
           r["steps_per_s_wall"], r["max_speed_error_rad_s"]] for r in rows]),
        (f"motulator, same machine and two-mass mechanics ({mot_note})",
         ["fs Hz", "control steps per CPU-s", "gpcdrive (4 sub-steps, 3 kHz) / motulator"],
         [[r["fs_hz"], r["steps_per_s"], q["ratio_gpcdrive_4substeps_over_motulator"]]
          for r, q in zip(mot_rows, ratios, strict=True)]),
    ])


if __name__ == "__main__":
    main()
