"""The one-pass step metrics (numba, issue #15 §2) give the very numbers of the numpy
implementation they replaced: every key, bit for bit (repr-equal, so -0.0, inf and nan count),
on random signals and on real runs.

The reference below is the numpy implementation of ``analysis/metrics.py`` as it was before
the kernel (commit 290ffa8), restated plainly: boolean masks, ``np.sum``, ``np.max``,
``np.flatnonzero``.
"""

import dataclasses
import math

import numpy as np
import pytest

import gpcdrive.config as cfg
from gpcdrive.analysis import metrics_kernel as mk
from gpcdrive.analysis.metrics import FIGURE_KEYS, run_metrics, step_metrics
from gpcdrive.analysis.verdict import decay_time_s, settling_text

# ---- the reference: the numpy implementation -------------------------------------------------


def ref_crossing(t, x, level):
    idx = np.flatnonzero(x >= level)
    if idx.size == 0:
        return None
    i = int(idx[0])
    if i == 0 or x[i] == x[i - 1]:
        return float(t[i])
    return float(t[i - 1] + (level - x[i - 1]) / (x[i] - x[i - 1]) * (t[i] - t[i - 1]))


def ref_converging(err, delta, tol_pct):
    tail = np.abs(err[int(math.floor(0.8 * err.size)):])
    if tail.size == 0:
        return True
    tol = tol_pct / 100 * (abs(delta) if delta != 0.0 else 1.0)
    half = tail.size // 2
    if float(np.max(tail[half:])) <= tol:
        return True
    return half > 0 and float(np.max(tail[half:])) < 0.98 * float(np.max(tail[:half]))


def ref_window(t, w_ref, w, M, i_sq, t_step, w_prev, w_new, tol_pct, window_s=None):
    finite = bool(np.all(np.isfinite(w)) and np.all(np.isfinite(M)) and np.all(np.isfinite(i_sq)))
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    delta, err = w_new - w_prev, w_new - w
    m = {"t_step_s": t_step, "w_from": w_prev, "w_to": w_new,
         "overshoot_pct": None, "settling_time_s": None, "rise_time_s": None,
         "peak_shaft_torque_Nm": float(np.max(np.abs(M))) if finite else math.inf,
         "peak_current_A": float(np.max(np.abs(i_sq))) if finite else math.inf,
         "iae": float(np.sum(np.abs(w_ref - w)) * dt) if finite else math.inf,
         "final_speed_error": float(err[-1])}
    if window_s is None:
        window_s = float(t[-1] - t_step) if t.size else 0.0
    m["window_s"] = window_s
    m["converging"] = m["stable"] = finite and ref_converging(err, delta, tol_pct)
    m["settled"] = False
    m["settling_text"] = settling_text(None, None if delta == 0.0 else window_s)
    if delta == 0.0 or not finite:
        return m
    sgn = 1.0 if delta > 0 else -1.0
    m["overshoot_pct"] = float(max(0.0, np.max(sgn * (w - w_new))) / abs(delta) * 100.0)
    outside = np.flatnonzero(np.abs(err) > 0.02 * abs(delta))
    if outside.size == 0:
        m["settling_time_s"] = 0.0
    elif outside[-1] < w.size - 1:
        m["settling_time_s"] = float(t[outside[-1] + 1] - t_step)
    m["settled"] = m["settling_time_s"] is not None
    m["settling_text"] = settling_text(m["settling_time_s"], window_s)
    x = sgn * (w - w_prev)
    t10, t90 = ref_crossing(t, x, 0.1 * abs(delta)), ref_crossing(t, x, 0.9 * abs(delta))
    if t10 is not None and t90 is not None:
        m["rise_time_s"] = t90 - t10
    return m


def ref_steps(t, w_ref, w, M, i_sq, steps, w0, tol_pct=10.0):
    t = np.asarray(t, float)
    out, w_prev = [], float(w0)
    st = [(float(a), float(b)) for a, b in steps]
    for j, (ts, wn) in enumerate(st):
        t_next = st[j + 1][0] if j + 1 < len(st) else math.inf
        sel = (t >= ts - 1e-9 * (t[1] - t[0] if t.size > 1 else 1.0)) & (t < t_next - 1e-12)
        if np.any(sel):
            end = t_next if math.isfinite(t_next) else float(t[-1])
            out.append(ref_window(t[sel], w_ref[sel], w[sel], M[sel], i_sq[sel], ts, w_prev, wn,
                                  tol_pct, end - ts))
        w_prev = wn
    return out


def same(a, b):
    """Equal, bit for bit: floats by repr (nan == nan, -0.0 != 0.0), containers elementwise."""
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple):
        return type(a) is type(b) and len(a) == len(b) and all(map(same, a, b))
    return type(a) is type(b) and repr(a) == repr(b)


# ---- the pieces -------------------------------------------------------------------------------


def test_pairwise_sum_is_numpys_sum():
    # numpy's own np.sum is the reference, over lengths that exercise every branch
    # (< 8, <= 128 blocks, the recursive halves, > numpy's 8192-element buffer)
    rng = np.random.default_rng(7)
    for n in [*range(1, 140), 255, 256, 1000, 8191, 8192, 8193, 20001, 60001]:
        a, b = rng.standard_normal(n) * 1e3, rng.standard_normal(n)
        assert repr(mk.abs_diff_sum(a, b, 0, n)) == repr(float(np.sum(np.abs(a - b)))), n
        lo = int(rng.integers(0, n))  # a window [lo, hi) inside the arrays, as per step
        hi = int(rng.integers(lo, n + 1))
        assert repr(mk.abs_diff_sum(a, b, lo, hi)) == repr(
            float(np.sum(np.abs(a[lo:hi] - b[lo:hi])))), (n, lo, hi)


def _random_case(rng):
    n = int(rng.integers(2, 4000))
    Ts = float(rng.choice([1 / 3000, 1e-3, 0.37e-4]))
    t = np.arange(n) * Ts
    w0 = float(rng.uniform(-50, 50))
    k = int(rng.integers(0, 5))
    ts = np.sort(rng.uniform(-0.1 * n * Ts, 1.1 * n * Ts, k))
    if k and rng.random() < 0.3:
        ts[0] = t[int(rng.integers(0, n))]  # exactly on a sample
    vals = rng.choice([w0, w0 + 10, w0 - 7.5, 0.0], k)  # repeats: steps with delta = 0
    steps = [[float(a), float(b)] for a, b in zip(ts, vals, strict=True)]
    w_ref = np.full(n, w0)
    for a, b in steps:
        w_ref[t >= a] = b
    # a second-order response with random damping, plus noise; sometimes exactly on target
    z, wn = rng.uniform(-0.05, 1.5), rng.uniform(5, 400)
    w = w_ref + rng.standard_normal() * 5 * np.exp(-z * wn * t) * np.cos(wn * t)
    w += rng.standard_normal(n) * 10.0 ** rng.uniform(-6, 0)
    if rng.random() < 0.2:
        w = np.round(w, 1)  # plateaus: equal neighbours in the rise-time interpolation
    M, i_sq = rng.standard_normal(n) * 30, rng.standard_normal(n) * 5
    if rng.random() < 0.1:
        (w if rng.random() < 0.5 else M)[int(rng.integers(0, n))] = rng.choice([np.nan, np.inf])
    return t, w_ref, w, M, i_sq, steps, w0, float(rng.choice([10.0, 2.0, 25.0]))


def test_step_metrics_equal_the_numpy_implementation_on_random_signals():
    rng = np.random.default_rng(2026)
    for _ in range(400):
        case = _random_case(rng)
        assert same(step_metrics(*case), ref_steps(*case))


def test_non_increasing_time_axis_still_uses_the_mask():
    # a t that is not one increasing slice (two runs concatenated): same masks as numpy
    rng = np.random.default_rng(3)
    t = np.concatenate([np.arange(300), np.arange(200)]) * 1e-3
    w, M, i_sq = (rng.standard_normal(500) for _ in range(3))
    args = (t, np.zeros(500), w + 1, M, i_sq, [[0.05, 1.0], [0.25, 0.0]], 0.0)
    assert same(step_metrics(*args), ref_steps(*args))


# ---- real runs --------------------------------------------------------------------------------

RUNS = [
    ["sim.t_end=1.0", "sim.steps=[[0.01, 50.0], [0.5, 40.0]]", "sim.noise_std_rad_s=0.01",
     "plant.backlash_deg=2.52"],
    ["sim.t_end=0.6", "sim.steps=[[0.01, 50.0], [0.3, 40.0]]", "sim.controller=pi"],
    ["sim.t_end=0.4", "sim.steps=[[0.01, 50.0], [0.2, 50.0]]", "gpc.Np=200"],  # delta = 0
    ["sim.t_end=0.3", "sim.steps=[[0.3, 50.0]]"],  # judged as if stepped after the end
]


@pytest.mark.parametrize("ov", RUNS)
def test_run_metrics_equal_the_numpy_implementation_on_real_runs(ov):
    r = cfg.load(overrides=ov).simulate()
    if ov[-1] == "sim.steps=[[0.3, 50.0]]":  # no step inside the run: judged against w0
        r = dataclasses.replace(r, config={**r.config, "sim": {**r.config["sim"],
                                                                "steps": [[5.0, 50.0]]}})
    m = run_metrics(r)
    steps = r.config["sim"]["steps"]
    w0 = r.config["sim"]["w0"]
    ref = ref_steps(r.t, r.w_ref, r.w_drive, r.M_shaft, r.i_sq_ref, steps, w0)
    per = ref or [ref_window(r.t, r.w_ref, r.w_drive, r.M_shaft, r.i_sq_ref, float(r.t[0]),
                             float(w0), float(w0), 10.0)]
    t_need = decay_time_s(m["max_pole_magnitude"], r.Ts, 10.0)
    for s in per:  # the run verdict joins the linear half in (analysis.verdict)
        # a window too short for the linear loop to decay into the band is inconclusive
        s["inconclusive"] = bool(not s["converging"] and s["window_s"] < t_need
                                 and np.all(np.isfinite(r.w_drive)))
        s["evidence"] = ("converging" if s["converging"] else
                         "inconclusive" if s["inconclusive"] else "not converging")
        s["stable"] = bool((s["converging"] or s["inconclusive"])
                           and m["linear_stable"] is not False)
    assert same(m["steps"], ref)
    assert all(same(m[k], per[0][k]) for k in FIGURE_KEYS)
    assert same(m["run_peak_shaft_torque_Nm"], float(np.max(np.abs(r.M_shaft))))
    assert same(m["run_peak_current_A"], float(np.max(np.abs(r.i_sq_ref))))
    assert same(m["run_iae"], float(np.sum(np.abs(r.w_ref - r.w_drive)) * r.Ts))
