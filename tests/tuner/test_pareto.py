"""Issue 14: the five-figure Pareto filter, dominance and knee against brute force."""

import itertools

import numpy as np
import pytest

from gpcdrive.tuner import pareto as pa


def _rows(v):
    keys = pa.DUEL_KEYS
    return [{**{k: float(x) * pa.DUEL_SENSE[k] for k, x in zip(keys, r, strict=True)},
             "feasible": True, "i": i} for i, r in enumerate(v)]


@pytest.mark.parametrize("seed", range(4))
def test_front_equals_brute_force_dominance(seed):
    rng = np.random.default_rng(seed)
    v = rng.integers(0, 6, size=(120, 5)).astype(float)  # many ties and duplicates
    rows = _rows(v)
    rows[3]["feasible"] = False
    got = {r["i"] for r in pa.front(rows)}
    # brute force on the minimised vectors: i is on the front iff no feasible j is <= in
    # every entry and < in one; of identical vectors only the first counts
    want = set()
    seen = set()
    for i in range(len(v)):
        if i == 3:
            continue
        dominated = any(j != 3 and np.all(v[j] <= v[i]) and np.any(v[j] < v[i])
                        for j in range(len(v)))
        if not dominated and tuple(v[i]) not in seen:
            seen.add(tuple(v[i]))
            want.add(i)
    assert {tuple(v[i]) for i in got} == {tuple(v[i]) for i in want}
    assert len(got) == len(want)


def test_damping_is_maximised():
    a = {"settling_time_s": 0.1, "min_damping_over_set": 0.5, "peak_shaft_torque_Nm": 30,
         "S_un_peak_db": 20, "S_yn_peak_db": 3}
    b = {**a, "min_damping_over_set": 0.4}
    assert pa.pareto_dominates(pa.duel_vector(a), pa.duel_vector(b))
    assert not pa.dominates_all(a, b)  # equal on four figures: not better on all five
    better = {k: v - 0.01 if k != "min_damping_over_set" else v + 0.01 for k, v in a.items()}
    assert pa.dominates_all(better, a) and not pa.dominates_all(a, better)
    m = pa.margins(better, a)
    assert all(x > 0 for x in m.values())


def test_knee_is_nearest_to_the_ideal_point():
    # a two-figure trade-off (the other three equal): normalised distances 1, 1/sqrt(2), 1
    rows = _rows([[0, 10, 5, 5, 5], [5, 5, 5, 5, 5], [10, 0, 5, 5, 5]])
    assert pa.knee(rows)["i"] == 1
    # ... and a brute-force check on random fronts
    rng = np.random.default_rng(9)
    v = rng.random((30, 5))
    rows = pa.front(_rows(v))
    vec = np.array([pa.duel_vector(r) for r in rows])
    lo, hi = vec.min(0), vec.max(0)
    d = [np.linalg.norm((x - lo) / (hi - lo)) for x in vec]
    assert pa.knee(rows) is rows[int(np.argmin(d))]
    assert pa.knee([]) is None


def test_verdict_flags_follow_the_margins():
    base = {"settling_time_s": 0.2, "min_damping_over_set": 0.3, "peak_shaft_torque_Nm": 39,
            "S_un_peak_db": 24, "S_yn_peak_db": 2.5}
    for signs in itertools.product((-1, 1), repeat=5):
        g = {k: base[k] - s * 0.01 * pa.DUEL_SENSE[k]
             for k, s in zip(pa.DUEL_KEYS, signs, strict=True)}
        v = pa.verdict(g, {"pi": base})
        assert v["dominates"] == all(s > 0 for s in signs)
        assert v["rivals"]["pi"]["ahead"] == [k for k, s in zip(pa.DUEL_KEYS, signs,
                                                                strict=True) if s < 0]
