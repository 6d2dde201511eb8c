"""numba kernels of the step metrics (:mod:`gpcdrive.analysis.metrics`): one pass over a
window's samples instead of some thirty numpy calls per step.

They return the raw figures (maxima, sample indices, the sum of |w_ref - w|); the metric
formulas stay in :mod:`gpcdrive.analysis.metrics`, which applies them to these figures exactly
as numpy applied them to the arrays, so every metric is the same number, bit for bit:

* maxima of finite values do not depend on the order they are visited in;
* the IAE sum replicates numpy's pairwise summation of ``np.sum`` on a contiguous float64
  array (blocks of 128 with eight accumulators, halves rounded down to multiples of 8, the
  reduction started from 0.0), checked against ``np.sum`` in ``tests/analysis``.

Imported lazily (numba is heavy; ``gpcdrive --help`` must start fast).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

PW_BLOCKSIZE = 128
"""numpy's pairwise-summation block (``PW_BLOCKSIZE`` in numpy's ``loops_utils.h``)."""

# layout of the array filled by window_stats; W_W10_PREV .. W_W90: the speeds at the samples
# before and at the 10 % and 90 % crossings (for the interpolated rise time: the figures of a
# window need nothing else from its signals)
W_FINITE, W_PEAK_M, W_PEAK_I, W_ABS_ERR_SUM, W_FINAL_ERR, W_CONVERGING, W_EXCESS, \
    W_LAST_OUTSIDE, W_I10, W_I90, W_W10_PREV, W_W10, W_W90_PREV, W_W90 = range(14)
N_WINDOW_STATS = 14


@njit(cache=True, inline="always")
def _absdiff(a: np.ndarray, b: np.ndarray, i: int) -> float:
    return abs(a[i] - b[i])


@njit(cache=True)
def _block_absdiff_sum(a: np.ndarray, b: np.ndarray, lo: int, n: int) -> float:
    """numpy's ``pairwise_sum`` leaf (``n <= PW_BLOCKSIZE``: eight accumulators over
    multiples of 8, then the rest) of the values ``|a[i] - b[i]|``, ``i`` in
    ``[lo, lo + n)``, computed as they are read (no temporary array)."""
    if n < 8:
        res = 0.0
        for i in range(lo, lo + n):
            res += _absdiff(a, b, i)
        return res
    r0 = _absdiff(a, b, lo)
    r1 = _absdiff(a, b, lo + 1)
    r2 = _absdiff(a, b, lo + 2)
    r3 = _absdiff(a, b, lo + 3)
    r4 = _absdiff(a, b, lo + 4)
    r5 = _absdiff(a, b, lo + 5)
    r6 = _absdiff(a, b, lo + 6)
    r7 = _absdiff(a, b, lo + 7)
    i = 8
    m = n - n % 8
    while i < m:
        c = lo + i
        r0 += _absdiff(a, b, c)
        r1 += _absdiff(a, b, c + 1)
        r2 += _absdiff(a, b, c + 2)
        r3 += _absdiff(a, b, c + 3)
        r4 += _absdiff(a, b, c + 4)
        r5 += _absdiff(a, b, c + 5)
        r6 += _absdiff(a, b, c + 6)
        r7 += _absdiff(a, b, c + 7)
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += _absdiff(a, b, lo + i)
        i += 1
    return res


@njit(cache=True)
def abs_diff_sum(a: np.ndarray, b: np.ndarray, lo: int, hi: int) -> float:
    """``np.sum(np.abs(a[lo:hi] - b[lo:hi]))``, the same number: numpy's pairwise order
    (its recursion ``n2 = n // 2`` rounded down to a multiple of 8, left half + right half,
    run on an explicit stack: numba's cached recursion is not reliable) over the values
    ``|a[i] - b[i]|`` computed as they are read, the reduction started from 0.0."""
    n = hi - lo
    if n <= PW_BLOCKSIZE:
        return 0.0 + _block_absdiff_sum(a, b, lo, n)
    depth = 128
    f_lo = np.empty(depth, np.int64)
    f_n = np.empty(depth, np.int64)
    f_state = np.empty(depth, np.int64)
    f_left = np.empty(depth)
    f_lo[0], f_n[0], f_state[0] = lo, n, 0
    sp = 1
    while True:
        top = sp - 1
        if f_state[top] == 0 and f_n[top] > PW_BLOCKSIZE:
            n2 = f_n[top] // 2
            n2 -= n2 % 8
            f_state[top] = 1
            f_lo[sp], f_n[sp], f_state[sp] = f_lo[top], n2, 0
            sp += 1
            continue
        v = _block_absdiff_sum(a, b, f_lo[top], f_n[top])
        sp -= 1
        while sp > 0:
            par = sp - 1
            if f_state[par] == 1:
                n2 = f_n[par] // 2
                n2 -= n2 % 8
                f_left[par] = v
                f_state[par] = 2
                f_lo[sp], f_n[sp], f_state[sp] = f_lo[par] + n2, f_n[par] - n2, 0
                sp += 1
                break
            v = f_left[par] + v
            sp -= 1
        if sp == 0:
            return 0.0 + v


@njit(cache=True)
def window_bounds(t: np.ndarray, t_lo: float, t_hi: float) -> tuple[int, int, int]:
    """``(first, last + 1, count)`` of the samples with ``t_lo <= t < t_hi``
    (``count == last + 1 - first``: they are one slice; ``count == 0``: none)."""
    first = -1
    last = -1
    count = 0
    for k in range(t.size):
        if t[k] >= t_lo and t[k] < t_hi:
            if first < 0:
                first = k
            last = k
            count += 1
    return first, last + 1, count


@njit(cache=True)
def window_stats(w_ref: np.ndarray, w: np.ndarray, M_shaft: np.ndarray, i_sq_ref: np.ndarray,
                 lo: int, hi: int, w_prev: float, w_new: float, sgn: float, tol: float,
                 decay: float, band: float, level10: float, level90: float,
                 out: np.ndarray, known_finite: bool = False) -> None:
    """Raw figures of the window ``[lo, hi)`` into ``out`` (layout ``W_*``; indices relative
    to ``lo``, -1 for none). Figures other than the final error are valid only if finite.
    ``known_finite``: w, M_shaft and i_sq_ref are known to be finite over the window (checked
    for the whole run by :func:`run_stats`), so the check is not repeated."""
    n = hi - lo
    out[W_FINAL_ERR] = w_new - w[hi - 1]
    finite = True
    pm = abs(M_shaft[lo])
    pi = abs(i_sq_ref[lo])
    excess = sgn * (w[lo] - w_new)
    for k in range(lo, hi):  # finiteness (unless known) and maxima in one pass: the maxima
        # count only if every value is finite, and of finite values any order gives the same
        if not known_finite and not (np.isfinite(w[k]) and np.isfinite(M_shaft[k])
                                     and np.isfinite(i_sq_ref[k])):
            finite = False
            break
        a = abs(M_shaft[k])
        pm = a if a > pm else pm
        a = abs(i_sq_ref[k])
        pi = a if a > pi else pi
        e = sgn * (w[k] - w_new)
        excess = e if e > excess else excess
    out[W_FINITE] = 1.0 if finite else 0.0
    if not finite:
        return
    last_out = -1  # the last sample outside the band: searched from the end
    for k in range(hi - 1, lo - 1, -1):
        if abs(w_new - w[k]) > band:
            last_out = k - lo
            break
    i10 = -1  # first crossings of 10 % and 90 % of the step
    for k in range(lo, hi):
        if sgn * (w[k] - w_prev) >= level10:
            i10 = k - lo
            break
    i90 = -1
    for k in range(lo, hi):
        if sgn * (w[k] - w_prev) >= level90:
            i90 = k - lo
            break
    out[W_PEAK_M] = pm
    out[W_PEAK_I] = pi
    out[W_EXCESS] = excess
    out[W_LAST_OUTSIDE] = last_out
    out[W_I10] = i10
    out[W_I90] = i90
    out[W_W10] = w[lo + i10] if i10 >= 0 else np.nan
    out[W_W10_PREV] = w[lo + i10 - 1] if i10 > 0 else np.nan
    out[W_W90] = w[lo + i90] if i90 >= 0 else np.nan
    out[W_W90_PREV] = w[lo + i90 - 1] if i90 > 0 else np.nan
    out[W_ABS_ERR_SUM] = abs_diff_sum(w_ref, w, lo, hi)
    # convergence over the last 20 % (metrics._converging)
    start = lo + int(math.floor(0.8 * n))
    size = hi - start
    conv = True
    if size > 0:
        half = size // 2
        late = 0.0
        for k in range(start + half, hi):
            a = abs(w_new - w[k])
            if k == start + half or a > late:
                late = a
        if not late <= tol:
            early = 0.0
            for k in range(start, start + half):
                a = abs(w_new - w[k])
                if k == start or a > early:
                    early = a
            conv = half > 0 and late < decay * early
    out[W_CONVERGING] = 1.0 if conv else 0.0


@njit(cache=True)
def run_stats(w_ref: np.ndarray, w_drive: np.ndarray, w_load: np.ndarray,
              M_shaft: np.ndarray, i_sq_ref: np.ndarray, out: np.ndarray) -> None:
    """Whole-run figures into ``out``: [finite (w_drive, w_load, M_shaft, i_sq_ref),
    max |M_shaft|, max |i_sq_ref|, Σ |w_ref - w_drive|] (the last three only if finite)."""
    n = w_drive.size
    finite = True
    pm = abs(M_shaft[0]) if n else 0.0
    pi = abs(i_sq_ref[0]) if n else 0.0
    for k in range(n):  # finiteness and maxima in one pass, as in window_stats
        if not (np.isfinite(w_drive[k]) and np.isfinite(w_load[k]) and np.isfinite(M_shaft[k])
                and np.isfinite(i_sq_ref[k])):
            finite = False
            break
        a = abs(M_shaft[k])
        if a > pm:
            pm = a
        a = abs(i_sq_ref[k])
        if a > pi:
            pi = a
    out[0] = 1.0 if finite else 0.0
    if not finite or n == 0:
        return
    out[1] = pm
    out[2] = pi
    out[3] = abs_diff_sum(w_ref, w_drive, 0, n)


# layout of a row of steps_stats: the window's bounds, then the W_* figures
S_LO, S_HI, S_COUNT = N_WINDOW_STATS, N_WINDOW_STATS + 1, N_WINDOW_STATS + 2
N_STEP_STATS = N_WINDOW_STATS + 3


@njit(cache=True)
def steps_stats(t: np.ndarray, w_ref: np.ndarray, w: np.ndarray, M_shaft: np.ndarray,
                i_sq_ref: np.ndarray, step_t: np.ndarray, step_w: np.ndarray, w0: float,
                tol_pct: float, decay: float, out: np.ndarray,
                known_finite: bool = False) -> None:
    """Every step's window (``metrics.step_metrics``'s masks: ``t_j - 1e-9 dt <= t <
    t_{j+1} - 1e-12``) and, where it is one slice, its raw figures: row j of ``out``
    (layout ``W_*``, ``S_LO``, ``S_HI``, ``S_COUNT``) — one call per run."""
    dt = t[1] - t[0] if t.size > 1 else 1.0
    increasing = True  # non-decreasing (and no nan): the masks are slices, found by bisection
    for i in range(1, t.size):
        if not t[i] >= t[i - 1]:
            increasing = False
            break
    w_prev = w0
    k = step_t.size
    for j in range(k):
        ts = step_t[j]
        wn = step_w[j]
        t_next = step_t[j + 1] if j + 1 < k else np.inf
        if increasing and t.size > 0 and t[0] == t[0]:
            lo = np.searchsorted(t, ts - 1e-9 * dt, side="left")  # first t >= t_lo
            hi = np.searchsorted(t, t_next - 1e-12, side="left")  # first t >= t_hi
            hi = max(hi, lo)
            count = hi - lo
        else:
            lo, hi, count = window_bounds(t, ts - 1e-9 * dt, t_next - 1e-12)
        out[j, S_LO] = lo
        out[j, S_HI] = hi
        out[j, S_COUNT] = count
        if count > 0 and count == hi - lo:
            delta = wn - w_prev
            sgn = 1.0 if delta > 0 else -1.0
            tol = tol_pct / 100 * (abs(delta) if delta != 0.0 else 1.0)
            window_stats(w_ref, w, M_shaft, i_sq_ref, lo, hi, w_prev, wn, sgn, tol, decay,
                         0.02 * abs(delta), 0.1 * abs(delta), 0.9 * abs(delta), out[j],
                         known_finite)
        w_prev = wn


@njit(cache=True)
def run_summary_stats(t: np.ndarray, w_ref: np.ndarray, w: np.ndarray, w_load: np.ndarray,
                      M_shaft: np.ndarray, i_sq_ref: np.ndarray, step_t: np.ndarray,
                      step_w: np.ndarray, w0: float, tol_pct: float, decay: float,
                      out_steps: np.ndarray, out_run: np.ndarray) -> None:
    """Every raw figure of a run's metrics in one compiled call: :func:`steps_stats` into
    the first ``step_t.size`` rows of ``out_steps`` and :func:`run_stats` into ``out_run``.
    The last row of ``out_steps`` (``step_t.size + 1`` rows) is the whole run judged against
    ``w0`` (the window ``[0, n)``, a step of size zero), filled only where no step window
    has a sample (``metrics.run_metrics`` judges such a run that way)."""
    run_stats(w_ref, w, w_load, M_shaft, i_sq_ref, out_run)
    finite = out_run[0] == 1.0  # every window of a finite run is finite: not checked again
    k = step_t.size
    steps_stats(t, w_ref, w, M_shaft, i_sq_ref, step_t, step_w, w0, tol_pct, decay,
                out_steps[:k], finite)
    empty = True
    for j in range(k):
        if out_steps[j, S_COUNT] > 0:
            empty = False
    n = t.size
    out_steps[k, S_LO] = 0
    out_steps[k, S_HI] = n
    out_steps[k, S_COUNT] = n
    if empty and n > 0:
        window_stats(w_ref, w, M_shaft, i_sq_ref, 0, n, w0, w0, -1.0, tol_pct / 100,
                     decay, 0.0, 0.0, 0.0, out_steps[k], finite)
