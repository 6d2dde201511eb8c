"""The batch fast path gives the rows the full path gives (issue #15: cheap per-scenario set-up).

A batch row is ``Config.metrics(design)``: the two-mass kernel writes into a per-thread scratch
array and :func:`gpcdrive.analysis.metrics.signal_metrics` reads it, without a
``SimulationResult``; ``Config.scenario()`` builds the Scenario from the already validated
document without checking its fields again. The reference is the full object path,
``Config.simulate(design).metrics()`` and ``Scenario(**values)`` (every field checked), on
configurations that exercise every branch of the metrics and the verdict.
"""

from __future__ import annotations

import threading
from dataclasses import asdict

import numpy as np
import pytest

import gpcdrive.config as cfg
from gpcdrive.sim.scenario import Scenario
from gpcdrive.studies.batch import cached_design, scenario_metrics

RUN = ["sim.t_end=0.3", "sim.steps=[[0.01, 50.0], [0.15, 40.0]]", "sim.noise_std_rad_s=0.01"]

CASES = [
    {},
    {"gpc.Np": 200},                                   # linearly unstable: verdict from poles
    {"sim.controller": "pi"},
    {"sim.current_loop": "first_order"},
    {"plant.backlash_deg": 5.0, "sim.seed": 3},
    {"plant.friction_coulomb_drive_Nm": 0.5, "plant.friction_viscous_load_Nms": 0.01},
    {"sim.encoder_lines": 4096},
    {"sim.load_steps": [[0.0, 5.0], [0.2, 10.0]]},
    {"sim.steps": [[0.01, 50.0], [0.1, 50.0], [0.2, 30.0]]},   # a zero-size step
    {"sim.t_end": 0.02, "sim.steps": [[0.01, 41.0]]},            # inconclusive window
    {"sim.J_load_ratio": 0.5, "control.dead_time": 2},
    {"control.i_max": 2.0},                                      # current limit active
    {"sim.steps": [[0.3, 41.0]]},                                # a step at t_end
]


def _same(a, b):
    """Equal as the JSON a command prints: same keys, same order, floats by repr."""
    return repr(a) == repr(b)


@pytest.mark.parametrize("over", CASES, ids=[repr(c) for c in CASES])
def test_fast_metrics_equal_the_full_path(over):
    c = cfg.load(overrides=RUN).with_overrides(over)
    d = cached_design(c) if c["sim"]["controller"] == "gpc" else None
    full = c.simulate(d).metrics()
    assert _same(c.metrics(d), full)
    assert _same(c.metrics(d), full)  # the scratch array again: nothing left from before


def test_fast_metrics_of_the_foc_drive_is_the_full_path():
    c = cfg.load(overrides=["sim.drive='foc'", "sim.t_end=0.05", "sim.steps=[[0.01, 41.0]]"])
    assert _same(c.metrics(), c.simulate().metrics())


@pytest.mark.parametrize("over", CASES, ids=[repr(c) for c in CASES])
def test_scenario_from_the_document_equals_the_checked_one(over):
    c = cfg.load(overrides=RUN).with_overrides(over)
    fast = c.scenario()
    checked = Scenario(**asdict(fast))
    assert fast == checked
    assert [type(getattr(fast, k)) for k in asdict(fast)] == \
        [type(getattr(checked, k)) for k in asdict(checked)]


def test_scenario_from_checked_still_checks_the_computed_bound():
    v = asdict(Scenario())
    v["w_max_rad_s"] = -1.0
    with pytest.raises(ValueError, match="w_max_rad_s"):
        Scenario.from_checked(v, computed=("w_max_rad_s",))


def test_rows_from_threads_equal_the_sequential_rows():
    # Dask runs tasks in threads: each thread has its own scratch array
    base = cfg.load(overrides=RUN)
    overs = [{"plant.backlash_deg": b, "sim.seed": s} for b in (0.0, 2.52) for s in range(4)]
    seq = [scenario_metrics(base.data, o, False) for o in overs]
    got: dict[int, list] = {}

    def work(k):
        got[k] = [scenario_metrics(base.data, o, False) for o in overs[k::2]]

    ts = [threading.Thread(target=work, args=(k,)) for k in (0, 1)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    par = [None] * len(overs)
    par[0::2], par[1::2] = got[0], got[1]
    assert _same(par, seq)


def test_scratch_signals_are_per_thread():
    from gpcdrive.sim.simulate import scratch_signals

    here = scratch_signals(11)
    there = []
    t = threading.Thread(target=lambda: there.append(scratch_signals(11)))
    t.start()
    t.join()
    assert there[0] is not here and np.shares_memory(here, here)
    assert not np.shares_memory(here, there[0])


def test_mechanics_setup_is_shared_and_never_written_by_the_kernel():
    from gpcdrive.sim.setup import mechanics_setup
    from gpcdrive.sim.simulate import pack_two_mass

    c = cfg.load(overrides=RUN).with_overrides({"plant.backlash_deg": 2.52})
    mech, sc = c.mechanics(), c.scenario()
    ms = mechanics_setup(mech, sc, c.Ts)
    assert mechanics_setup(mech, sc, c.Ts) is ms  # the same set-up for the same run
    # a profile equal as numbers but not as bits is another set-up
    neg = sc.replace(steps=((0.01, 50.0), (0.15, -0.0)))
    pos = sc.replace(steps=((0.01, 50.0), (0.15, 0.0)))
    assert mechanics_setup(mech, neg, c.Ts) is not mechanics_setup(mech, pos, c.Ts)
    before = {k: getattr(ms, k).copy() for k in ("mp", "ref_k", "ref_v", "load_k", "load_v",
                                                  "x0")}
    run = pack_two_mass(mech, c.controller(cached_design(c)), sc)
    first = run.run().copy()
    again = pack_two_mass(mech, c.controller(cached_design(c)), sc).run()
    assert np.array_equal(first, again)
    for k, v in before.items():  # the kernel reads the shared arrays, never writes them
        assert np.array_equal(getattr(ms, k), v), k


MC_RUN = ["sim.t_end=0.2", "sim.steps=[[0.01, 50.0], [0.1, 40.0]]",
          "montecarlo.extra_dead_time_max=2", "montecarlo.backlash_deg=[0.0, 5.0]",
          "montecarlo.friction_coulomb_Nm=[0.0, 0.5]",
          "montecarlo.friction_viscous_Nms=[0.0, 0.02]",
          "montecarlo.noise_std_rad_s=[0.0, 0.05]", "montecarlo.J_load_ratio=[0.4, 1.8]"]


@pytest.mark.parametrize("ctl", ["gpc", "pi"])
def test_monte_carlo_rows_equal_the_full_path(ctl):
    # the reference: a configuration per drawn plant, simulated whole (SimulationResult)
    from gpcdrive.studies.montecarlo import (
        PARAMS,
        DrawnRuns,
        judge,
        mc_task,
        montecarlo_study,
        scenario_config,
        scenario_overrides,
    )

    base = cfg.load(overrides=MC_RUN)
    st = montecarlo_study(base, n=24, chunk_size=24, controller=ctl)
    pl = st.payload
    nominal = cfg.Config(pl["base"])
    design = cached_design(nominal) if ctl == "gpc" else None
    rows = mc_task(pl, 0, 24)
    drawn = DrawnRuns(nominal, design)
    for r in rows:
        p = {k: r[k] for k in (*PARAMS, "noise_seed")}  # the draw, as the row holds it
        c = scenario_config(pl["base"], scenario_overrides(pl["base"], p))
        mech, _, sc = drawn.run(p)
        assert mech == c.mechanics() and sc == c.scenario()
        full = judge(c.simulate(design).metrics(), pl["spec"])
        assert _same({k: r[k] for k in full}, full), r["index"]


def test_pi_rows_use_one_cached_controller_and_equal_the_full_path():
    from gpcdrive.studies.batch import cached_pi, scenario_config, scenario_rows

    base = cfg.load(overrides=[*RUN, "sim.controller='pi'"])
    overs = [{"plant.backlash_deg": b, "plant.c_T": k, "sim.seed": 1}
             for b in (0.0, 2.52) for k in (1500.0, 1700.0)]
    rows = scenario_rows(base.data, overs, True)
    for o, r in zip(overs, rows, strict=True):
        c = scenario_config(base.data, o)
        full = c.simulate().metrics()  # a fresh PI controller, the whole result
        assert _same({k: r[k] for k in full if k in r}, {k: full[k] for k in full if k in r})
        assert _same(r["steps"], full["steps"])
        pi = cached_pi(c)
        fresh = c.pi_controller()
        assert (pi.kp, pi.ki) == (fresh.kp, fresh.ki) and np.array_equal(pi.coef, fresh.coef)
    # the gains follow the nominal plant: another c_T is another controller
    c1, c2 = (scenario_config(base.data, o) for o in overs[:2])
    assert cached_pi(c1) is not cached_pi(c2)
    assert cached_pi(c1) is cached_pi(scenario_config(base.data, overs[2]))  # backlash only
