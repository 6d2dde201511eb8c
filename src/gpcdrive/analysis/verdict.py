"""The run verdict: one ``stable`` that the closed-loop poles can never contradict.

A simulation window only shows what happens within it: a loop whose poles lie just outside
the unit circle (``gpc.Np = 200``: max |z| = 1.000056, growth by e every ≈ 6 s) looks calm in
a 2 s run. A nonlinear effect (backlash, friction, the current limit, quantisation) can on the
other hand make a linearly stable loop oscillate. So the verdict ``stable`` of every command is
the conjunction of

(a) the **linear analysis** of the loop that is simulated: the closed-loop poles of the
    controller actually run (the GPC in RST form, or the PI) against the linear part of the
    simulated plant (J_load ratio applied, the dead time, the first-order current loop if
    chosen; see :func:`gpcdrive.sim.simulate.linear_loop`), ``max |z| < 1``; and
(b) the **simulation's own evidence**: every signal finite and every step window converging
    (see :mod:`gpcdrive.analysis.metrics`).

Where the two disagree, ``stability_reason`` says which one failed and why.
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["decay_time_s", "divergence_time_s", "settling_text", "stability_verdict"]


def divergence_time_s(max_pole_magnitude: float, Ts: float) -> float:
    """Time (s) in which the slowest-decaying (or fastest-growing) mode changes by a factor e:
    ``Ts / |ln max|z||`` (inf for |z| = 1).

    Examples
    --------
    >>> round(divergence_time_s(1.000056, 1 / 3000), 2)
    5.95
    """
    lg = abs(math.log(max_pole_magnitude)) if max_pole_magnitude > 0 else math.inf
    return math.inf if lg == 0.0 else Ts / lg


def decay_time_s(max_pole_magnitude: float | None, Ts: float, tol_pct: float) -> float:
    """Time (s) the slowest mode of a stable linear loop needs to decay to ``tol_pct`` % of
    its initial amplitude: ``ln(100 / tol_pct)`` e-fold times; 0 where there is no stable
    linear loop to judge by (None, non-finite or max |z| >= 1).

    A simulated step window shorter than this cannot show convergence of a linearly stable
    loop: its evidence is inconclusive, not "not converging" (see
    :func:`gpcdrive.analysis.metrics.run_metrics`).

    Parameters
    ----------
    max_pole_magnitude : float or None
        Largest closed-loop pole magnitude of the linear loop.
    Ts : float
        Sampling time (s).
    tol_pct : float
        Tolerance of the convergence test (% of the initial amplitude), > 0.

    Returns
    -------
    float
        The decay time (s).

    Examples
    --------
    >>> round(decay_time_s(0.99902, 1 / 3000, 10.0), 3)  # the paper's design: e-fold 0.34 s
    0.783
    >>> decay_time_s(1.000056, 1 / 3000, 10.0)
    0.0
    """
    if (max_pole_magnitude is None or not math.isfinite(max_pole_magnitude)
            or not 0.0 < max_pole_magnitude < 1.0):
        return 0.0
    return divergence_time_s(max_pole_magnitude, Ts) * math.log(100.0 / tol_pct)


def _fmt_s(t: float) -> str:
    if not math.isfinite(t):
        return "never"
    return f"{t:.3g} s" if t >= 0.1 else f"{t * 1e3:.3g} ms"


def stability_verdict(max_pole_magnitude: float | None, simulation_stable: bool,
                      Ts: float, t_end_s: float,
                      simulation_detail: str = "") -> dict[str, Any]:
    """Combine the linear analysis and the simulation's evidence into one verdict.

    Parameters
    ----------
    max_pole_magnitude : float or None
        Largest closed-loop pole magnitude of the simulated loop's linear part (None: not
        available, e.g. a result read from an old file; the verdict then rests on the
        simulation alone and says so).
    simulation_stable : bool
        The simulation's verdict (finite signals, every step window converging).
    Ts : float
        Sampling time (s), for the divergence time of an unstable pole.
    t_end_s : float
        Length of the simulated window (s).
    simulation_detail : str
        Optional words on what the simulation showed (e.g. which step did not converge).

    Returns
    -------
    dict
        ``stable`` (the conjunction), ``linear_stable`` (bool or None),
        ``simulation_stable``, ``max_pole_magnitude`` and ``stability_reason`` (words).

    Examples
    --------
    >>> v = stability_verdict(1.000056, True, 1 / 3000, 2.0)
    >>> v["stable"], v["linear_stable"], v["simulation_stable"]
    (False, False, True)
    """
    sim_ok = bool(simulation_stable)
    detail = f" ({simulation_detail})" if simulation_detail else ""
    if max_pole_magnitude is None or not math.isfinite(max_pole_magnitude):
        lin = None
        stable = sim_ok
        reason = ("linear analysis not available; " +
                  ("the simulated response converges" if sim_ok else
                   f"the simulated response does not converge{detail}"))
    else:
        mag = float(max_pole_magnitude)
        lin = mag < 1.0
        stable = lin and sim_ok
        tau = divergence_time_s(mag, Ts)
        if lin and sim_ok:
            reason = (f"closed-loop poles inside the unit circle (max |z| = {mag:.6f}) and the "
                      f"simulated response converges")
        elif lin:
            reason = (f"the linear loop is stable (max |z| = {mag:.6f}) but the simulated "
                      f"response does not converge{detail}: a nonlinear effect (backlash, "
                      f"friction, current limit, sensor quantisation) or a window too short "
                      f"for a slow decay (e-fold time {_fmt_s(tau)})")
        elif sim_ok and t_end_s < 5.0 * tau:
            reason = (f"the linear loop is unstable (max |z| = {mag:.6f} >= 1: the mode grows "
                      f"by a factor e every {_fmt_s(tau)}); the {t_end_s:g} s simulation is "
                      f"too short to show the divergence")
        elif sim_ok:
            reason = (f"the linear loop is unstable (max |z| = {mag:.6f} >= 1: the mode grows "
                      f"by a factor e every {_fmt_s(tau)}) although the {t_end_s:g} s "
                      f"simulation converges: a nonlinear effect (friction, backlash, the "
                      f"current limit) holds it, or the linear model of the simulated loop "
                      f"does not fit it; not judged stable")
        else:
            reason = (f"the linear loop is unstable (max |z| = {mag:.6f} >= 1) and the "
                      f"simulated response does not converge{detail}")
    return {"stable": bool(stable), "linear_stable": lin, "simulation_stable": sim_ok,
            "max_pole_magnitude": (None if max_pole_magnitude is None
                                   else float(max_pole_magnitude)),
            "stability_reason": ("stable: " if stable else "NOT stable: ") + reason}


def settling_text(settling_time_s: float | None, window_s: float | None) -> str:
    """Words for a settling time: ``"12.3 ms"``, ``"0.412 s"`` or ``"not settled within 0.98 s"``
    (``"—"`` for a step of size zero, where no settling time is defined).

    Examples
    --------
    >>> settling_text(None, 0.3), settling_text(0.0123, 1.0)
    ('not settled within 0.3 s', '12.3 ms')
    """
    if settling_time_s is None:
        if window_s is None:
            return "—"
        return f"not settled within {window_s:.3g} s"
    return _fmt_s(float(settling_time_s))
