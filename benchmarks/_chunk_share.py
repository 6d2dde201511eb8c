"""One measurement of ``bench_exec.py --compare-src``: the kernel's share of an in-process
sweep chunk, Monte-Carlo chunk and PI sweep chunk, printed as JSON.

Run as a script with the source tree under test first on ``PYTHONPATH`` (it uses only
``batch_task``, ``mc_task``, ``montecarlo_study`` and ``warm_up``, which every tree since
0.2.0's executor work has); the kernel calls are timed inside the run.
"""

from __future__ import annotations

import json
import sys
import time

import gpcdrive.config as cfg
from gpcdrive.sim import kernels as sk
from gpcdrive.studies.batch import batch_task, warm_up
from gpcdrive.studies.montecarlo import mc_task, montecarlo_study

RUN = ["sim.t_end=1.0", "sim.steps=[[0.01, 50.0], [0.5, 40.0]]", "sim.noise_std_rad_s=0.01"]


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 2000
    base = cfg.load(overrides=RUN)
    pi_base = base.with_overrides({"sim.controller": "pi"})
    warm_up(base)
    warm_up(pi_base)
    sweep = {"base": base.data, "keep_steps": False,
             "grid": {"plant.backlash_deg": [0.0, 1.0, 2.52, 5.0],
                      "sim.noise_std_rad_s": [0.0, 0.01], "sim.seed": list(range(n // 8))}}
    pi = {"base": pi_base.data, "keep_steps": False,
          "grid": {"plant.backlash_deg": [0.0, 1.0, 2.52, 5.0], "sim.J_load_ratio": [0.7, 1.3],
                   "sim.seed": list(range(n // 16))}}
    n_mc = n // 10
    mc = montecarlo_study(base, n=2 * n_mc, chunk_size=n_mc).payload
    batch_task(sweep, 0, 2), batch_task(pi, 0, 2), mc_task(mc, 0, 2)  # caches, kernels
    kernel, spent = sk.run_two_mass, [0.0]

    def timed(*a):
        t = time.perf_counter()
        kernel(*a)
        spent[0] += time.perf_counter() - t

    sk.run_two_mass = timed
    out = {}
    for name, fn in (("sweep", lambda: batch_task(sweep, 0, n)),
                     ("montecarlo", lambda: mc_task(mc, n_mc, 2 * n_mc)),
                     ("pi_sweep", lambda: batch_task(pi, 0, n // 2))):
        spent[0] = 0.0
        t0 = time.perf_counter()
        fn()
        out[name] = spent[0] / (time.perf_counter() - t0)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
