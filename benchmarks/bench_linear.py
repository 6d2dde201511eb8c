"""The linear stability verdict of a new plant: numpy path vs the numba kernel (issue #15).

Every Monte-Carlo scenario draws a new plant, and its run's verdict needs the closed-loop
poles of the simulated loop's linear part (``sim.linear.linear_max_pole_magnitude``). Measured
per new plant, side by side in one run, for the GPC design of the default config and the PI
baseline, with the dead-time and the first-order current-lag models:

* ``numpy``: ``linear_loop`` + ``_max_pole_magnitude`` (``plant.discrete.discretize`` /
  ``discretize_with_current_lag``, then ``np.convolve`` / ``np.roots``) — the path before;
* ``compiled``: ``sim.linear._compiled_figure`` (``sim.linear_kernel.max_pole_magnitude``
  with the controller's cached RΔ and S, and the Python glue around it);
* ``hybrid``: the alternative considered — the model and P in numba
  (``linear_kernel.model_AB``, ``char_poly``), the roots by one ``np.roots`` in Python;
* ``public``: ``linear_max_pole_magnitude`` on plants it has not seen (cache key, lock and
  cache insertion included) — what a Monte-Carlo scenario pays.

The plants are drawn as in the tests (J_load ×0.5-2, c_T ×0.5-1.5, d_T ×0-3, dead time
0-3); each timed pass runs over distinct plants (more than the verdict cache holds, so the
public entry point misses every time). The figures of the two paths are compared too (equal,
bit for bit). ``python benchmarks/bench_linear.py [--quick]``.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np
from _common import write

from gpcdrive import config
from gpcdrive.plant.two_mass import TwoMassParams
from gpcdrive.sim import linear


def draws(p0: TwoMassParams, n: int, seed: int) -> list[tuple[TwoMassParams, int]]:
    """``n`` drawn plants with their dead times."""
    rng = np.random.default_rng(seed)
    return [(TwoMassParams(p0.J_drive, p0.J_load * rng.uniform(0.5, 2.0),
                           p0.c_T * rng.uniform(0.5, 1.5), p0.d_T * rng.uniform(0.0, 3.0),
                           p0.k_T), int(rng.integers(0, 4))) for _ in range(n)]


def per_call_us(fn: Callable[..., float], items: list[tuple[TwoMassParams, int]],
                scenarios: list[Any], ctl: Any) -> float:
    """µs per call of ``fn(plant, ctl, scenario, None)`` over ``items``."""
    t0 = time.perf_counter()
    for p, d in items:
        fn(p, ctl, scenarios[d], None)
    return (time.perf_counter() - t0) / len(items) * 1e6


def hybrid_figure(params: TwoMassParams, ctl: Any, scenario: Any, _: None) -> float:
    """The figure with P from numba and its roots from ``np.roots`` (the alternative)."""
    mk = linear._kernel()
    _, r_delta, S = linear._loop_polys[id(ctl)]
    tau = (1.0 / (2.0 * np.pi * float(scenario.current_bandwidth_hz))
           if scenario.current_loop == "first_order" else 0.0)
    Ts = linear._controller_Ts(ctl)
    _, A, B = mk.model_AB(params.J_drive, params.J_load, params.c_T, params.d_T, params.k_T,
                          Ts, tau, mk.ABS_MODE)
    P = mk.char_poly(A, B, int(scenario.dead_time), r_delta, S)
    return float(np.max(np.abs(np.roots(P))))


def main() -> None:
    quick = "--quick" in sys.argv
    n = 1200 if quick else 3000  # > LINEAR_CACHE_SIZE = 1024: the public path always misses
    repeat = 3 if quick else 5
    c = config.load()
    gpc = c.design(warn_unstable=False)
    pi = config.load(overrides=["sim.controller='pi'"]).pi_controller()
    sc0 = c.scenario()
    rows: list[list[object]] = []
    results: list[dict[str, object]] = []
    for mode in ("deadtime", "first_order"):
        scenarios = [replace(sc0, dead_time=d, current_loop=mode) for d in range(4)]
        for name, ctl in (("GPC", gpc), ("PI", pi)):
            linear.linear_max_pole_magnitude(c.plant(), ctl, scenarios[1])  # numba loaded
            t: dict[str, float] = {}
            for path, fn in (("numpy", linear._numpy_figure),
                             ("compiled", linear._compiled_figure),
                             ("hybrid", hybrid_figure),
                             ("public", linear.linear_max_pole_magnitude)):
                # fresh plants per path and repetition: nothing cached between passes
                passes = [draws(c.plant(), n, 1000 * k + len(rows)) for k in range(repeat)]
                t[path] = min(per_call_us(fn, items, scenarios, ctl) for items in passes)
            check = draws(c.plant(), 200, 7)
            same = all(repr(linear._numpy_figure(p, ctl, scenarios[d], None))
                       == repr(linear._compiled_figure(p, ctl, scenarios[d], None))
                       == repr(hybrid_figure(p, ctl, scenarios[d], None))
                       for p, d in check)
            results.append({"controller": name, "current_loop": mode,
                            "numpy_us": t["numpy"], "compiled_us": t["compiled"],
                            "hybrid_numba_P_np_roots_us": t["hybrid"],
                            "public_new_plant_us": t["public"],
                            "speedup": t["numpy"] / t["compiled"],
                            "bit_identical_on_200_all_three": same})
            rows.append([name, mode, t["numpy"], t["compiled"], t["hybrid"], t["public"],
                         t["numpy"] / t["compiled"], same])
    write("linear", {"n_plants_per_pass": n, "repeat": repeat, "results": results,
                     "command": "python benchmarks/bench_linear.py" + (" --quick" if quick
                                                                       else "")},
          [("Linear verdict of a new plant (µs per call, best pass of "
            f"{repeat} over {n} distinct plants)",
            ["controller", "current loop", "numpy path µs", "compiled µs",
             "numba P + np.roots µs",
             "linear_max_pole_magnitude µs (new plant)", "speed-up", "bit-identical (200)"],
            rows)])


if __name__ == "__main__":
    main()
