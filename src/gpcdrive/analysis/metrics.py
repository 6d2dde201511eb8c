"""Step-response metrics of a closed-loop run (paper section V: overshoot, settling time, ...).

Each reference step j at time t_j (from the reference before it, w_prev, to w_j; step size
``Δ = w_j - w_prev``) is judged over its window ``[t_j, t_{j+1})`` (the last one up to the end
of the run) on the *true* motor speed (not the measured one):

* ``overshoot_pct``: ``max(0, max sign(Δ)(w - w_j)) / |Δ| · 100``.
* ``settling_time_s``: 2 % settling, the last exit from the band ``|w - w_j| <= 0.02 |Δ|``:
  the time of the first sample after the last sample outside the band, minus t_j. ``None``
  if the window ends outside the band (not settled).
* ``rise_time_s``: 10 % → 90 % of Δ, first crossings, linearly interpolated between samples.
* ``peak_shaft_torque_Nm``: max |M_shaft|; ``peak_current_A``: max |i_sq*|.
* ``iae``: ``∫ |w_ref - w| dt`` over the window (rectangle rule, rad).
* ``final_speed_error``: ``w_j - w`` at the last sample of the window (rad/s).
* ``stable``: all signals finite in the window, and over its last 20 % either the error stays
  within tol = ``stable_tol_pct`` % of |Δ| (default 10 %; of 1 rad/s for Δ = 0) in the later
  half, or its envelope still decays (max |error| of the later half < 0.98 × that of the
  earlier half). A slow but converging loop is stable; a growing oscillation or a sustained
  limit cycle outside the band is not. ``settled``: the 2 % band was reached and kept.

Steps with Δ = 0 give ``None`` for overshoot, settling and rise time.

Each step also carries ``window_s`` (its window's length, s), ``settling_text`` (words:
``"12.3 ms"`` or ``"not settled within 0.98 s"``, for tables), ``converging`` (the
simulation's evidence above) and ``stable``: ``converging`` and the linear verdict of the run
(see :mod:`gpcdrive.analysis.verdict`), so no step is called stable in a loop whose poles say
otherwise.

Top level of :func:`run_metrics` (which step a figure describes is in its name):

* ``worst_<key>`` for ``overshoot_pct, settling_time_s, rise_time_s, peak_shaft_torque_Nm,
  peak_current_A, iae, final_speed_error``: the worst over all steps (largest; the final
  error with the largest magnitude; ``worst_settling_time_s`` is None if any step did not
  settle, and ``worst_settling_text`` says which).
* the un-prefixed keys ``overshoot_pct`` … ``final_speed_error`` at top level are kept for
  scripts of 0.1 and are the **first step's** values (``steps[0][key]``); tables print the
  ``worst_*`` figures or the per-step list.
* ``stable``, ``simulation_stable``, ``linear_stable``, ``max_pole_magnitude``,
  ``stability_reason``: the run verdict of :func:`gpcdrive.analysis.verdict.stability_verdict`;
  ``settled``: every step with Δ ≠ 0 settled.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from gpcdrive.analysis.verdict import decay_time_s, settling_text, stability_verdict

DECAY_FACTOR = 0.98
"""A window that has not settled counts as stable if its error envelope still decays by this
factor between the two halves of its last 20 %."""

STEP_KEYS = ("overshoot_pct", "settling_time_s", "rise_time_s", "peak_shaft_torque_Nm",
             "peak_current_A", "iae", "final_speed_error", "stable")

FIGURE_KEYS = STEP_KEYS[:-1]
"""Step figures that have a worst-over-steps value ``worst_<key>`` at the top level."""

WORST_KEYS = tuple(f"worst_{k}" for k in FIGURE_KEYS)
"""Top-level keys of the worst figures over all steps."""

VERDICT_KEYS = ("stable", "simulation_stable", "linear_stable", "max_pole_magnitude",
                "stability_reason")
"""Top-level keys of the run verdict."""


def _crossing_time(t_i: float, t_prev: float, x1: float, x0: float, level: float,
                   first: bool) -> float:
    """Interpolated time of the first sample (time ``t_i``) where ``x = sgn (w - w_prev) >=
    level`` (x rising): linear between the sample before it (``t_prev``, ``x0``) and it
    (``x1``); ``first``: it is the window's first sample (no sample before)."""
    if first or x1 == x0:
        return t_i
    return t_prev + (level - x0) / (x1 - x0) * (t_i - t_prev)


def _window_metrics(t: np.ndarray, w_ref: np.ndarray, w: np.ndarray, M_shaft: np.ndarray,
                    i_sq_ref: np.ndarray, t_step: float, w_prev: float, w_new: float,
                    stable_tol_pct: float, window_s: float | None = None) -> dict[str, Any]:
    """Metrics of one window (all samples of the arrays)."""
    mk = _kernels()
    delta = w_new - w_prev
    sgn = 1.0 if delta > 0 else -1.0
    tol = stable_tol_pct / 100 * (abs(delta) if delta != 0.0 else 1.0)
    s = np.empty(mk.N_WINDOW_STATS)
    mk.window_stats(w_ref, w, M_shaft, i_sq_ref, 0, t.size, w_prev, w_new, sgn, tol,
                    DECAY_FACTOR, 0.02 * abs(delta), 0.1 * abs(delta), 0.9 * abs(delta), s)
    return _window_dict(t, 0, t.size, s.tolist(), t_step, w_prev, w_new, window_s)


def _window_dict(ta: np.ndarray, lo: int, hi: int, s: list[float], t_step: float,
                 w_prev: float, w_new: float, window_s: float | None) -> dict[str, Any]:
    """The metrics of the window of samples ``lo .. hi-1`` (sampling instants ``ta``) from
    its raw figures ``s`` (:func:`gpcdrive.analysis.metrics_kernel.window_stats`; plain
    floats): the formulas of the module docstring."""
    mk = _kernels()
    t = ta.item  # t(k): the instant k as a Python float (a few are read, not the array)
    n = hi - lo
    dt = t(lo + 1) - t(lo) if n > 1 else 0.0
    delta = w_new - w_prev
    sgn = 1.0 if delta > 0 else -1.0
    finite = bool(s[mk.W_FINITE])
    m: dict[str, Any] = {
        "t_step_s": t_step, "w_from": w_prev, "w_to": w_new,
        "overshoot_pct": None, "settling_time_s": None, "rise_time_s": None,
        "peak_shaft_torque_Nm": s[mk.W_PEAK_M] if finite else math.inf,
        "peak_current_A": s[mk.W_PEAK_I] if finite else math.inf,
        "iae": s[mk.W_ABS_ERR_SUM] * dt if finite else math.inf,
        "final_speed_error": s[mk.W_FINAL_ERR],
    }
    if window_s is None:
        window_s = t(hi - 1) - t_step if n else 0.0
    m["window_s"] = window_s
    m["converging"] = finite and bool(s[mk.W_CONVERGING])
    m["stable"] = m["converging"]
    m["settled"] = False
    if delta == 0.0 or not finite:
        m["settling_text"] = settling_text(None, None if delta == 0.0 else window_s)
        return m
    m["overshoot_pct"] = max(0.0, s[mk.W_EXCESS]) / abs(delta) * 100.0
    last_out = int(s[mk.W_LAST_OUTSIDE])
    if last_out < 0:
        m["settling_time_s"] = 0.0
    elif last_out < n - 1:
        m["settling_time_s"] = t(lo + last_out + 1) - t_step
    m["settled"] = m["settling_time_s"] is not None
    m["settling_text"] = settling_text(m["settling_time_s"], window_s)
    i10, i90 = int(s[mk.W_I10]), int(s[mk.W_I90])
    if i10 >= 0 and i90 >= 0:
        def cross(i: int, w_i: float, w_before: float, level: float) -> float:
            k = lo + i
            return _crossing_time(t(k), t(k - 1) if i > 0 else t(k), sgn * (w_i - w_prev),
                                  sgn * (w_before - w_prev), level, i == 0)

        m["rise_time_s"] = (cross(i90, s[mk.W_W90], s[mk.W_W90_PREV], 0.9 * abs(delta))
                            - cross(i10, s[mk.W_W10], s[mk.W_W10_PREV], 0.1 * abs(delta)))
    return m


def _f64(a: Any) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=float)


_mk: Any = None


def _kernels() -> Any:
    """:mod:`gpcdrive.analysis.metrics_kernel`, imported on first use (numba is heavy)."""
    global _mk
    if _mk is None:
        from gpcdrive.analysis import metrics_kernel  # noqa: PLC0415  (numba: lazy)

        _mk = metrics_kernel
    return _mk


def step_metrics(t: np.ndarray, w_ref: np.ndarray, w: np.ndarray, M_shaft: np.ndarray,
                 i_sq_ref: np.ndarray, steps: list[list[float]] | np.ndarray, w0: float,
                 stable_tol_pct: float = 10.0) -> list[dict[str, Any]]:
    """Metrics of every reference step (see module docstring), one dict per step.

    Parameters
    ----------
    t : ndarray
        Sampling instants (s), equidistant.
    w_ref, w : ndarray
        Reference and true motor speed (rad/s).
    M_shaft : ndarray
        Shaft torque (Nm).
    i_sq_ref : ndarray
        q-current reference (A).
    steps : list of [t_s, w_rad_s]
        Reference steps; ``w0`` (rad/s) is the reference before the first.
    """
    return _steps(_f64(t), _f64(w_ref), _f64(w), _f64(M_shaft), _f64(i_sq_ref), steps, w0,
                  stable_tol_pct)


def _steps(t: np.ndarray, w_ref: np.ndarray, w: np.ndarray, M_shaft: np.ndarray,
           i_sq_ref: np.ndarray, steps: list[list[float]] | np.ndarray, w0: float,
           stable_tol_pct: float) -> list[dict[str, Any]]:
    """:func:`step_metrics` of contiguous float64 arrays."""
    mk = _kernels()
    st = [(float(a), float(b)) for a, b in steps]
    if not st:
        return []
    S = np.empty((len(st), mk.N_STEP_STATS))
    mk.steps_stats(t, w_ref, w, M_shaft, i_sq_ref, np.array([a for a, _ in st]),
                   np.array([b for _, b in st]), float(w0), float(stable_tol_pct),
                   DECAY_FACTOR, S)
    return _step_dicts(t, st, w0, S.tolist(), stable_tol_pct,
                       (t, w_ref, w, M_shaft, i_sq_ref))


def _step_dicts(t: np.ndarray, st: list[tuple[float, float]], w0: float,
                S: list[list[float]], stable_tol_pct: float,
                arrays: tuple[np.ndarray, ...] | None) -> list[dict[str, Any]]:
    """The per-step dicts of the steps ``st`` from their raw figures ``S`` (rows of
    :func:`gpcdrive.analysis.metrics_kernel.steps_stats`); ``arrays`` (t, w_ref, w, M_shaft,
    i_sq_ref) are read only for a window that is not one slice (``t`` not increasing)."""
    mk = _kernels()
    out = []
    w_prev = float(w0)
    for j, (ts, wn) in enumerate(st):
        t_next = st[j + 1][0] if j + 1 < len(st) else math.inf
        row = S[j]
        lo, hi, count = int(row[mk.S_LO]), int(row[mk.S_HI]), int(row[mk.S_COUNT])
        end = t_next if math.isfinite(t_next) else t.item(-1)
        if count == 0:
            pass
        elif count == hi - lo:  # one slice (t increasing): figures computed above
            out.append(_window_dict(t, lo, hi, row, ts, w_prev, wn, end - ts))
        elif arrays is None:
            raise ValueError("the sampling instants are not increasing: pass the signals")
        else:  # t not increasing: the samples of the mask, copied
            ta, w_ref, w, M_shaft, i_sq_ref = arrays
            sel = ((ta >= ts - 1e-9 * (ta[1] - ta[0] if ta.size > 1 else 1.0))
                   & (ta < t_next - 1e-12))
            out.append(_window_metrics(ta[sel], w_ref[sel], w[sel], M_shaft[sel], i_sq_ref[sel],
                                       ts, w_prev, wn, stable_tol_pct, end - ts))
        w_prev = wn
    return out


def _worst(per: list[dict[str, Any]]) -> dict[str, Any]:
    """``worst_<key>`` over the steps (see module docstring)."""
    out: dict[str, Any] = {}
    for k in FIGURE_KEYS:
        vals = [s[k] for s in per if s[k] is not None]
        if k == "final_speed_error":
            out[f"worst_{k}"] = max(vals, key=abs) if vals else None
        else:
            out[f"worst_{k}"] = max(vals) if vals else None
    moving = [s for s in per if s["w_to"] != s["w_from"]]
    unsettled = [s for s in moving if s["settling_time_s"] is None]
    if unsettled:
        out["worst_settling_time_s"] = None
        s0 = unsettled[0]
        out["worst_settling_text"] = f"{s0['settling_text']} (step at {s0['t_step_s']:g} s)"
    elif moving:
        out["worst_settling_text"] = settling_text(out["worst_settling_time_s"], None)
    else:
        out["worst_settling_text"] = "—"
    return out


def run_metrics(result: Any, stable_tol_pct: float = 10.0) -> dict[str, Any]:
    """Metrics of a :class:`~gpcdrive.sim.result.SimulationResult` (see module docstring).

    Parameters
    ----------
    result : SimulationResult
        The run; its ``config["sim"]`` gives the steps and ``w0``, its
        ``linear_max_pole_magnitude`` (if set) the linear half of the verdict.
    stable_tol_pct : float
        Tolerance of the convergence test (% of the step size).

    Returns
    -------
    dict
        ``worst_*`` figures, the run verdict, ``steps`` (one dict per step), the first step's
        figures under their 0.1 names, and run-wide peaks.

    Examples
    --------
    >>> import gpcdrive.config as cfg
    >>> c = cfg.load(overrides=["sim.t_end=1.2", "sim.steps=[[0.01, 41.0]]"])
    >>> m = run_metrics(c.simulate())
    >>> m["stable"], m["max_pole_magnitude"] < 1, m["settled"]
    (True, True, True)
    """
    sim = result.config.get("sim", {}) if isinstance(result.config, dict) else {}
    return signal_metrics(result.t, result.w_ref, result.w_drive, result.w_load,
                          result.M_shaft, result.i_sq_ref, float(result.Ts),
                          sim.get("steps", []), sim.get("w0", float(result.w_ref[0])),
                          getattr(result, "linear_max_pole_magnitude", None), stable_tol_pct)


def signal_metrics(t: Any, w_ref: Any, w_drive: Any, w_load: Any, M_shaft: Any,
                   i_sq_ref: Any, Ts: float, steps: Any, w0: float,
                   max_pole_magnitude: float | None,
                   stable_tol_pct: float = 10.0) -> dict[str, Any]:
    """:func:`run_metrics` of a run given as its signals (what a batch calls on the raw
    kernel output, without building a :class:`~gpcdrive.sim.result.SimulationResult`).

    Parameters
    ----------
    t : array_like
        Sampling instants (s).
    w_ref, w_drive, w_load : array_like
        Reference, true motor and load speeds (rad/s).
    M_shaft : array_like
        Shaft torque (Nm).
    i_sq_ref : array_like
        q-current reference (A).
    Ts : float
        Sampling time (s).
    steps : list of [t_s, w_rad_s]
        Reference steps; ``w0`` (rad/s) is the reference before the first.
    w0 : float
        Reference before the first step (rad/s).
    max_pole_magnitude : float or None
        The linear half of the verdict (None: not available).
    stable_tol_pct : float
        Tolerance of the convergence test (% of the step size).

    Returns
    -------
    dict
        The same dict as :func:`run_metrics`.

    Examples
    --------
    >>> import gpcdrive.config as cfg
    >>> r = cfg.load(overrides=["sim.t_end=1.2", "sim.steps=[[0.01, 41.0]]"]).simulate()
    >>> m = signal_metrics(r.t, r.w_ref, r.w_drive, r.w_load, r.M_shaft, r.i_sq_ref, r.Ts,
    ...                    [[0.01, 41.0]], 40.0, r.linear_max_pole_magnitude)
    >>> m == run_metrics(r)
    True
    """
    ta, wr, w, wl, ms, iq = (_f64(a) for a in (t, w_ref, w_drive, w_load, M_shaft, i_sq_ref))
    S, rs = raw_stats(ta, wr, w, wl, ms, iq, steps, w0, stable_tol_pct)
    return metrics_from_stats(ta, Ts, steps, w0, max_pole_magnitude, stable_tol_pct, S, rs,
                              arrays=(ta, wr, w, ms, iq))


def raw_stats(t: np.ndarray, w_ref: np.ndarray, w_drive: np.ndarray, w_load: np.ndarray,
              M_shaft: np.ndarray, i_sq_ref: np.ndarray, steps: Any, w0: float,
              stable_tol_pct: float = 10.0) -> tuple[np.ndarray, np.ndarray]:
    """The raw figures of a run (contiguous float64 signals): every step's window row and
    the run-wide figures (:func:`gpcdrive.analysis.metrics_kernel.run_summary_stats`, one
    compiled call). :func:`metrics_from_stats` turns them into the metrics dict; a batch
    keeps only these few numbers of a run, so its signals can be dropped at once.

    Parameters
    ----------
    t : ndarray
        Sampling instants (s).
    w_ref, w_drive, w_load : ndarray
        Reference, true motor and load speeds (rad/s).
    M_shaft : ndarray
        Shaft torque (Nm).
    i_sq_ref : ndarray
        q-current reference (A).
    steps : list of [t_s, w_rad_s]
        Reference steps.
    w0 : float
        Reference before the first step (rad/s).
    stable_tol_pct : float
        Tolerance of the convergence test (%).

    Returns
    -------
    (ndarray, ndarray)
        Step rows ``(len(steps) + 1, N_STEP_STATS)`` (the last: the whole run against
        ``w0``, filled where no step window has a sample) and the run figures (4).

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(4) * 0.1
    >>> S, rs = raw_stats(t, t * 0, t * 0, t * 0, t * 0, t * 0, [], 0.0)
    >>> S.shape[0], rs.tolist()
    (1, [1.0, 0.0, 0.0, 0.0])
    """
    mk = _kernels()
    st = [(float(a), float(b)) for a, b in steps]
    S = np.empty((len(st) + 1, mk.N_STEP_STATS))
    rs = np.empty(4)
    mk.run_summary_stats(t, w_ref, w_drive, w_load, M_shaft, i_sq_ref,
                         np.array([a for a, _ in st], dtype=float),
                         np.array([b for _, b in st], dtype=float), float(w0),
                         float(stable_tol_pct), DECAY_FACTOR, S, rs)
    return S, rs


def metrics_from_stats(t: np.ndarray, Ts: float, steps: Any, w0: float,
                       max_pole_magnitude: float | None, stable_tol_pct: float,
                       S: np.ndarray, rs: np.ndarray,
                       arrays: tuple[np.ndarray, ...] | None = None) -> dict[str, Any]:
    """The metrics dict of :func:`run_metrics` from a run's raw figures (:func:`raw_stats`)
    and its sampling instants ``t`` (increasing, as every simulation's; ``arrays``: the
    signals ``(t, w_ref, w, M_shaft, i_sq_ref)``, needed only for instants that are not).

    Parameters
    ----------
    t : ndarray
        Sampling instants (s).
    Ts : float
        Sampling time (s).
    steps : list of [t_s, w_rad_s]
        Reference steps.
    w0 : float
        Reference before the first step (rad/s).
    max_pole_magnitude : float or None
        The linear half of the verdict.
    stable_tol_pct : float
        Tolerance of the convergence test (%).
    S, rs : ndarray
        The raw figures of :func:`raw_stats`.
    arrays : tuple of ndarray, optional
        The signals, for sampling instants that are not increasing.

    Returns
    -------
    dict
        The same dict as :func:`run_metrics`.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(4) * 0.1
    >>> S, rs = raw_stats(t, t * 0, t * 0, t * 0, t * 0, t * 0, [], 0.0)
    >>> metrics_from_stats(t, 0.1, [], 0.0, 0.5, 10.0, S, rs)["stable"]
    True
    """
    st = [(float(a), float(b)) for a, b in steps]
    rows = S.tolist()
    per = _step_dicts(t, st, w0, rows, stable_tol_pct, arrays) if st else []
    finite = bool(rs[0])
    if not per:  # no reference step in the run: the whole run against w0 (last row of S)
        per_eval = [_window_dict(t, 0, t.size, rows[-1], t.item(0), float(w0), float(w0),
                                 None)]
    else:
        per_eval = per
    mag = max_pole_magnitude
    t_need = decay_time_s(mag, float(Ts), stable_tol_pct)
    for s in per_eval:
        # a finite window shorter than the linear loop needs to decay into the tolerance
        # shows nothing either way: its evidence is inconclusive, not "not converging"
        s["inconclusive"] = bool(finite and not s["converging"] and s["window_s"] < t_need)
        s["evidence"] = ("converging" if s["converging"] else
                         "inconclusive" if s["inconclusive"] else "not converging")
    sim_ok = finite and all(s["converging"] or s["inconclusive"] for s in per_eval)
    bad = [s for s in per_eval if not (s["converging"] or s["inconclusive"])]
    short = [s for s in per_eval if s["inconclusive"]]
    detail = ("signals not finite" if not finite else
              "; ".join(f"no convergence after the step at {s['t_step_s']:g} s" for s in bad))
    t_end = float(t[-1]) if t.size else 0.0
    verdict = stability_verdict(mag, sim_ok, float(Ts), t_end, detail)
    if short and sim_ok:
        verdict["stability_reason"] = verdict["stability_reason"].replace(
            " and the simulated response converges", "") + (
            f"; the simulation does not contradict them but cannot confirm them: inconclusive "
            f"window{'s' if len(short) > 1 else ''} after the step"
            f"{'s' if len(short) > 1 else ''} at "
            + ", ".join(f"{s['t_step_s']:g} s" for s in short)
            + f": shorter than the {t_need:.3g} s the slowest closed-loop mode needs to decay "
            f"to {stable_tol_pct:g} % (the verdict there rests on the poles)")
    top_evidence = ("not converging" if not sim_ok else
                    "inconclusive" if short else "converging")
    for s in per_eval:
        s["stable"] = bool((s["converging"] or s["inconclusive"])
                           and verdict["linear_stable"] is not False)
    top: dict[str, Any] = _worst(per_eval)
    top.update(verdict)
    top["simulation_evidence"] = top_evidence
    top["settled"] = all(s["settled"] for s in per_eval if s["w_to"] != s["w_from"])
    first = per_eval[0]
    top.update({k: first[k] for k in FIGURE_KEYS})
    top["steps"] = per
    top["run_peak_shaft_torque_Nm"] = float(rs[1]) if finite else None
    top["run_peak_current_A"] = float(rs[2]) if finite else None
    top["run_iae"] = float(rs[3] * Ts) if finite else None
    return top
