"""Is there a GPC that beats the tuned PI on S_yn, and which GPC structures matter?

The two studies behind docs/tuning.md ("The duel"), on the kiel2010 preset and the [tune]
spec, 2 worker processes:

    python examples/05_duel_evidence.py syn_floor    # lower tune.S_yn_peak_db_max step by step
    python examples/05_duel_evidence.py structures   # one open GPC structure at a time

Each prints one line per case and writes a JSON file next to the current directory.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time

from gpcdrive import config
from gpcdrive.tuner.evaluate import TuneProblem
from gpcdrive.tuner.search import search
from gpcdrive.tuner.spec import SearchSpace

FIGS = ("settling_time_s", "min_damping_over_set", "peak_shaft_torque_Nm", "S_un_peak_db",
        "S_yn_peak_db", "S_peak_db", "CS_peak_db")


def syn_floor(base: TuneProblem) -> dict:
    """The smallest S_yn (eq. 22) a GPC reaches while meeting the rest of the spec."""
    out = {}
    for syn in (8.0, 6.0, 4.0, 3.0, 2.3):
        pr = dataclasses.replace(base, spec=base.spec.replace(S_yn_peak_db_max=syn))
        t = time.time()
        rec = search(pr, n_samples=2048, refine_budget=300, n_starts=4, workers=2)
        feas = [r for r in rec["results"] if r["feasible"]]
        best = min(feas, key=lambda r: r["S_yn_peak_db"]) if feas else None
        out[syn] = {"evaluated": len(rec["results"]), "feasible": len(feas),
                    "min_S_yn_db_any_analysed": min(r["S_yn_peak_db"] for r in rec["results"]
                                                    if r["stage"] != "design"),
                    "best": None if best is None else {k: best[k] for k in FIGS},
                    "time_s": time.time() - t}
        print(f"S_yn <= {syn} dB:", out[syn], flush=True)
    return out


def structures(base: TuneProblem) -> dict:
    """The envelope of each figure among feasible designs, one open structure at a time."""
    sp = base.space
    paper = {f: getattr(sp, f) for f in ("Np_min", "Np_max", "Nu_max", "lam_min", "lam_max",
                                          "delta", "tau_min", "tau_max", "T_order_max")}
    variants = {
        "paper structure": {}, "+ free T root pair": {"T2_r_max": 0.95},
        "+ N1 > d": {"N1_extra_max": 3}, "+ lambda(j)": {"lam_ramp_max": 2.0},
        "+ delta(j)": {"delta_ramp_max": 2.0},
        "+ reference prefilter": {"prefilter_hz_max": 100.0},
        "all": {"T2_r_max": 0.95, "N1_extra_max": 3, "lam_ramp_max": 2.0,
                "delta_ramp_max": 2.0, "prefilter_hz_max": 100.0},
    }
    out = {}
    for name, extra in variants.items():
        pr = dataclasses.replace(base, space=SearchSpace(**paper, **extra))
        rec = search(pr, n_samples=1024, refine_budget=100, workers=2)
        f = [r for r in rec["results"] if r["feasible"]]
        sense = {"min_damping_over_set": max}
        out[name] = {"feasible": len(f), **{k: sense.get(k, min)((r[k] for r in f),
                                                                  default=None) for k in FIGS},
                     "min_S_yn_db_any_analysed": min(r["S_yn_peak_db"] for r in rec["results"]
                                                     if r["stage"] != "design")}
        print(name, out[name], flush=True)
    return out


if __name__ == "__main__":
    study = sys.argv[1] if len(sys.argv) > 1 else "syn_floor"
    fn = {"syn_floor": syn_floor, "structures": structures}[study]
    res = fn(TuneProblem.from_config(config.load()))
    with open(f"duel_{study}.json", "w") as fh:
        json.dump(res, fh, indent=1)
