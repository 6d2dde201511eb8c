"""Issue 8: the search — returned designs re-verified independently, Pareto set brute-force
non-dominated and complete, evaluation deterministic and picklable, rejected regions
consistent. Tiny searches only (a few seconds)."""

import itertools
import math
import pickle
from concurrent.futures import Executor, Future, ProcessPoolExecutor

import numpy as np
import pytest

from gpcdrive import config as cfg
from gpcdrive.analysis.metrics import run_metrics
from gpcdrive.design.gpc import GPCSettings, design_gpc
from gpcdrive.plant.discrete import discretize
from gpcdrive.tuner import (
    PAPER_OPERATING_POINT,
    SearchSpace,
    TuneProblem,
    TuneSpec,
    UncertaintySet,
    evaluate,
    pareto_front,
    search,
    tune,
)
from gpcdrive.tuner.evaluate import design_candidate
from gpcdrive.tuner.search import PARETO_KEYS, dominates, score, sobol_candidates

SPEC = TuneSpec(max_pole_magnitude=0.999, zeta_min=0.05, S_un_peak_db_max=None,
                S_yn_peak_db_max=None, overshoot_pct_max=10.0, settling_time_s_max=0.25)


@pytest.fixture(scope="module")
def conf():
    return cfg.load()


@pytest.fixture(scope="module")
def tiny(conf):
    return TuneProblem(conf.data, UncertaintySet(ratio_points=3), SPEC,
                       SearchSpace.paper_structure(Np_min=20, Np_max=120, Nu_max=4),
                       n_freq=128)


@pytest.fixture(scope="module")
def tuned(tiny):
    return tune(tiny, n_samples=32, refine_budget=12, n_starts=1, workers=1,
                verify_points=5, max_pareto=3)


def test_best_meets_spec_on_every_plant_recomputed(tuned, conf):
    assert tuned["found"] and tuned["verified"]
    s = tuned["settings"]
    Ts = conf.Ts
    des = design_gpc(discretize(conf.plant(), Ts, 1),
                     GPCSettings(N_p=s["Np"], N_u=s["Nu"], lam=s["lam"], delta=s["delta"],
                                 tau=s["tau"], T_order=s["T_order"]))
    assert np.allclose(des.T, s["T"])
    # poles recomputed with the core directly, on the verification grid and between its points
    mags = []
    for r in np.linspace(0.5, 1.5, 9):
        m = discretize(conf.plant().with_load_ratio(r), Ts, 1)
        P = des.rst.characteristic_polynomial(m)
        mags.append(np.max(np.abs(np.roots(P))))
    assert max(mags) <= SPEC.max_pole_magnitude
    # the reported worst case is the worst of the verification grid 0.5, 0.75, ..., 1.5
    assert tuned["max_pole_magnitude_over_set"] == pytest.approx(max(mags[::2]), abs=1e-10)
    # time simulation, independently set up: nominal with backlash 2.52 deg and ratio 0.5
    w0 = conf["sim"]["w0"]
    for ratio, bl in ((1.0, 2.52), (0.5, 0.0), (1.5, 0.0)):
        c = conf.with_overrides({"sim.J_load_ratio": ratio, "plant.backlash_deg": bl,
                                 "sim.steps": [[0.01, w0 + 10.0], [0.31, w0]],
                                 "sim.t_end": 0.61})
        m = run_metrics(c.simulate(des))
        assert m["stable"]
        for st in m["steps"]:
            assert st["settling_time_s"] is not None
            assert st["settling_time_s"] <= SPEC.settling_time_s_max
            assert st["overshoot_pct"] <= SPEC.overshoot_pct_max
    cases = [c["case"] for c in tuned["per_case"]["simulation"]]
    assert cases[-1] == "backlash 2.52 deg" and len(cases) == 5 + 1


def test_tuned_beats_paper_point_in_robustness(tuned):
    # same set, same spec: the paper's point is unstable at ratio 0.5 (max |z| > 1)
    paper = tuned["paper_operating_point"]
    assert paper["max_pole_magnitude_over_set"] > 1.0 and not paper["verified"]
    assert tuned["max_pole_magnitude_over_set"] < paper["max_pole_magnitude_over_set"]
    assert tuned["min_damping_over_set"] > paper["min_damping_over_set"]
    assert tuned["pi_baseline"]["settings"] is None


def test_pareto_members_verified(tuned):
    for p in tuned["pareto"]:
        assert p["verified"] and p["reasons"] == []
        assert p["max_pole_magnitude_over_set"] <= SPEC.max_pole_magnitude


def test_pareto_front_brute_force(conf):
    # a loose spec (only stability and a 0.3 s settling bound) so that many are feasible
    loose = TuneProblem(conf.data, UncertaintySet(ratio_points=2, backlash_deg=0.0),
                        TuneSpec(max_pole_magnitude=1.0, zeta_min=0.0, S_un_peak_db_max=None,
                                 S_yn_peak_db_max=None, overshoot_pct_max=None,
                                 settling_time_s_max=0.3),
                        SearchSpace.paper_structure(Np_min=20, Np_max=120), n_freq=64)
    rec = search(loose, n_samples=64, refine_budget=0, workers=1)
    res = rec["results"]
    feas = [r for r in res if r["feasible"]]
    assert len(feas) >= 5
    vec = {id(r): tuple(r[k] for k in PARETO_KEYS) for r in feas}
    front = rec["pareto"]
    fids = {id(r) for r in front}
    for r in front:  # nobody dominates a member
        assert not any(dominates(vec[id(o)], vec[id(r)]) for o in feas)
    for r in feas:  # every non-member is dominated by someone, or duplicates a member
        if id(r) not in fids:
            assert any(dominates(vec[id(o)], vec[id(r)]) for o in feas) or \
                vec[id(r)] in {vec[i] for i in fids}
    assert all(r["feasible"] for r in front)
    assert 2 <= len(front) < len(feas)  # a real trade-off, and some candidates dominated


def test_pareto_front_synthetic():
    # hand-made objective vectors: the front is {a, b, c}; d is dominated by b, e duplicates a
    pts = {"a": (1, 5, 5), "b": (2, 2, 2), "c": (5, 1, 9), "d": (3, 3, 3), "e": (1, 5, 5),
           "x": (0, 0, 0)}
    rs = [{"name": n, "feasible": n != "x", **dict(zip(PARETO_KEYS, v, strict=True))}
          for n, v in pts.items()]
    assert [r["name"] for r in pareto_front(rs)] == ["a", "b", "c"]
    assert dominates((1, 1, 1), (1, 1, 2)) and not dominates((1, 1, 1), (1, 1, 1))


def test_evaluate_deterministic_and_picklable(tiny):
    cand = {"Np": 60, "Nu": 3, "lam": 0.3, "tau": 0.8, "T_order": 2}
    p2 = pickle.loads(pickle.dumps(tiny))
    a, b = evaluate(cand, tiny), evaluate(cand, p2)
    assert a == b
    with ProcessPoolExecutor(max_workers=1) as ex:
        c = ex.submit(evaluate, cand, tiny).result()
    assert c == a
    assert pickle.loads(pickle.dumps(a)) == a


def test_sobol_deterministic_and_in_range(tiny):
    a = sobol_candidates(tiny.space, 64, seed=3)
    assert a == sobol_candidates(tiny.space, 64, seed=3)
    assert a != sobol_candidates(tiny.space, 64, seed=4)
    sp = tiny.space
    for c in a:
        assert sp.Np_min <= c["Np"] <= sp.Np_max and 1 <= c["Nu"] <= sp.Nu_max
        assert sp.lam_min <= c["lam"] <= sp.lam_max and sp.tau_min <= c["tau"] <= sp.tau_max
        assert 0 <= c["T_order"] <= sp.T_order_max


def test_rejected_regions_partition(tiny):
    rec = search(tiny, n_samples=32, refine_budget=8, n_starts=1, workers=1)
    n = rec["n_coarse"]  # the regions describe the uniform coarse sample only
    assert rec["n_evaluated"] > n
    for p in ("Np", "Nu", "lam", "tau", "T_order"):
        regs = [r for r in rec["rejected_regions"] if r["param"] == p]
        assert sum(r["n"] for r in regs) == n  # every candidate in exactly one bin
        for r in regs:
            n_rej = r["n"] - r["n_feasible"]
            assert sum(r["first_reasons"].values()) == n_rej
            if n_rej:
                assert r["dominant_reason"] == max(r["first_reasons"],
                                                   key=r["first_reasons"].get)


def test_only_lambda_over_delta_matters(model):
    # the search keeps delta fixed: K depends on lam/delta only (cost J/delta is unchanged)
    for nu in (1, 3):
        k1 = design_gpc(model, GPCSettings(N_p=80, N_u=nu, lam=2.0, delta=0.4)).K
        k2 = design_gpc(model, GPCSettings(N_p=80, N_u=nu, lam=5.0, delta=1.0)).K
        assert np.allclose(k1, k2, rtol=1e-10, atol=0)


def test_refinement_does_not_worsen(tiny):
    rec0 = search(tiny, n_samples=16, refine_budget=0, workers=1)
    rec1 = search(tiny, n_samples=16, refine_budget=20, n_starts=1, workers=1)
    best0 = min(score(r) for r in rec0["results"])
    best1 = min(score(r) for r in rec1["results"])
    assert best1 <= best0
    assert rec1["n_evaluated"] > rec0["n_evaluated"]


def test_paper_point_is_evaluated_in_the_search(tuned):
    p = tuned["paper_operating_point"]["settings"]
    assert (p["Np"], p["Nu"], p["lam"], p["delta"], p["tau"], p["T_order"]) == tuple(
        PAPER_OPERATING_POINT[k] for k in ("Np", "Nu", "lam", "delta", "tau", "T_order"))
    assert math.isclose(p["T"][1], -2 * 0.97) and math.isclose(p["T"][2], 0.97 ** 2)
    assert list(itertools.islice(tuned["rejection_counts"], 1))  # some rejection recorded


class RecordingExecutor(Executor):
    """A stand-in for a distributed executor: runs each task in this thread after a pickle
    round trip of the function and its arguments (what a remote worker would receive)."""

    def __init__(self):
        self.tasks = 0

    def submit(self, fn, /, *args, **kwargs):
        self.tasks += 1
        fn2, args2, kw2 = pickle.loads(pickle.dumps((fn, args, kwargs)))
        f = Future()
        f.set_result(fn2(*args2, **kw2))
        return f


def test_pluggable_executor_gives_same_search(tiny):
    ex = RecordingExecutor()
    a = search(tiny, n_samples=32, refine_budget=6, n_starts=1, executor=ex, batch_size=8)
    b = search(tiny, n_samples=32, refine_budget=6, n_starts=1, workers=1)
    assert ex.tasks >= 4  # 32 coarse candidates in batches of 8, plus refinement batches
    assert [r["candidate"] for r in a["results"]] == [r["candidate"] for r in b["results"]]
    assert a["results"] == b["results"]


def test_delta_ramp_weights(conf, tiny):
    # candidate with a ramp: the design's K equals the one of the explicit weight sequence
    # δ(j) = 0.4 (k/N)^1.5, k = 1..N over N1..N2 = 1..40 (d = 1: N1 = 1)
    space = SearchSpace.paper_structure(Np_min=20, Np_max=120, delta_ramp_max=2.0)
    pr = TuneProblem(conf.data, tiny.uncertainty, tiny.spec, space, n_freq=64)
    cand = {"Np": 40, "Nu": 2, "lam": 0.5, "tau": 0.9, "T_order": 2, "delta_ramp": 1.5}
    k = np.arange(1, 41)
    ref = design_gpc(conf.model(), GPCSettings(N_p=40, N_u=2, lam=0.5, tau=0.9, T_order=2,
                                               delta=tuple(0.4 * (k / 40) ** 1.5)),
                     warn_unstable=False)
    assert np.array_equal(design_candidate(cand, pr).K, ref.K)
    # ramp 0 is the constant weight
    c0 = design_candidate({**cand, "delta_ramp": 0.0}, pr)
    assert np.array_equal(c0.K, design_gpc(conf.model(), GPCSettings(
        N_p=40, N_u=2, lam=0.5, delta=0.4, tau=0.9, T_order=2), warn_unstable=False).K)
    # the search samples the sixth coordinate inside its range
    cands = sobol_candidates(space, 32, seed=0)
    ramps = [c["delta_ramp"] for c in cands]
    assert space.dim == 6 and min(ramps) >= 0.0 and max(ramps) <= 2.0 and max(ramps) > 1.0
    assert "delta_ramp" not in sobol_candidates(tiny.space, 4)[0]
