"""The ``[tune]`` keys, declared once (no numba, no tuner import).

The tuner's dataclasses (:class:`~gpcdrive.tuner.spec.UncertaintySet`,
:class:`~gpcdrive.tuner.spec.TuneSpec`, :class:`~gpcdrive.tuner.spec.SearchSpace`,
:class:`~gpcdrive.tuner.evaluate.TuneProblem`) hold these :class:`~gpcdrive.schema.Field`
objects with :func:`~gpcdrive.schema.shared`, and the effort keys are the fields of
:class:`TuneEffort`; :mod:`gpcdrive.config` derives its ``[tune]`` section from
:data:`TUNE_FIELDS` (in this order). The tuner sits above the configuration (it runs
simulations of a ``Config``), so the declarations live here, in the design layer, where both
reach them. One message format on both paths::

    tune.tau_max = 1.0 is invalid: allowed a number >= 0 and < 1
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from gpcdrive.schema import Field, check_fields, fields_of, param


def _f(key: str, kind: str, default: Any, doc: str, unit: str = "", **spec: Any) -> Field:
    return Field(kind, default, doc, unit, key=f"tune.{key}", **spec)


def _pos(key: str, default: Any, doc: str, unit: str = "", **spec: Any) -> Field:
    return _f(key, "float", default, doc, unit, lo=0.0, lo_open=True, **spec)


def _nonneg(key: str, default: Any, doc: str, unit: str = "", **spec: Any) -> Field:
    return _f(key, "float", default, doc, unit, lo=0.0, **spec)


def _int(key: str, default: int, doc: str, lo: int, hi: int, unit: str = "") -> Field:
    return _f(key, "int", default, doc, unit, lo=lo, hi=hi)


def _unit_interval(key: str, default: float, doc: str) -> Field:
    return _f(key, "float", default, doc, lo=0.0, hi=1.0, hi_open=True)


# ---- uncertainty set (UncertaintySet; J_load range: analysis.ratio_min .. ratio_max) --------
RATIO_POINTS = _int("ratio_points", 5, "J_load ratio grid of the search (the verification "
                    "uses analysis.ratio_points)", 2, 10_000)
C_T_SCALES = _f("c_T_scales", "floats", (1.0,), "c_T multipliers of the uncertainty set",
                lo=0.0, lo_open=True)
D_T_SCALES = _f("d_T_scales", "floats", (1.0,), "d_T multipliers of the uncertainty set",
                lo=0.0, lo_open=True)
EXTRA_DEAD_TIMES = _int("extra_dead_times", 0, "the set holds dead times d .. d + extra", 0,
                        100, "samples")
BACKLASH_DEG = _nonneg("backlash_deg", 2.52, "backlash gap of the extra simulated case (paper "
                       "Fig. 7; 0: none)", "deg", hi=360.0, hi_open=True)

# ---- specification, worst case over the set (TuneSpec; None: no bound) ----------------------
MAX_POLE_MAGNITUDE = _pos("max_pole_magnitude", 0.999, "largest closed-loop pole magnitude",
                          hi=1.0)
ZETA_MIN = _unit_interval("zeta_min", 0.1, "smallest damping ratio of the resonant pole pair")
ZETA_MIN_ALL_MODES = _unit_interval("zeta_min_all_modes", 0.1, "smallest damping ratio of "
                                    "every oscillatory closed-loop pair, incl. the one near "
                                    "the antiresonance (0: no bound)")
S_UN_PEAK_DB_MAX = _f("S_un_peak_db_max", "float", 50.0, "largest peak of S_un (eq. 21)", "dB",
                      optional=True)
S_YN_PEAK_DB_MAX = _f("S_yn_peak_db_max", "float", 12.5, "largest peak of S_yn (eq. 22)", "dB",
                      optional=True)
OVERSHOOT_PCT_MAX = _pos("overshoot_pct_max", 10.0, "largest overshoot of either step", "%",
                         optional=True)
SETTLING_TIME_S_MAX = _pos("settling_time_s_max", 0.25, "largest 2 % settling time of either "
                           "step", "s", optional=True)
PEAK_SHAFT_TORQUE_NM_MAX = _pos("peak_shaft_torque_Nm_max", None, "largest |shaft torque| "
                                "(unset: no bound)", "Nm", optional=True)
PEAK_CURRENT_A_MAX = _pos("peak_current_A_max", None, "largest |i_sq*| (unset: no bound; the "
                          "runtime clips to control.i_max)", "A", optional=True)

# ---- the problem: objective and simulated scenario (TuneProblem) ----------------------------
OBJECTIVE = _f("objective", "str", "settling_time_s", "minimised among designs meeting the "
               "spec (worst case; 'damping' maximises the least damped pair)",
               choices=("settling_time_s", "peak_shaft_torque_Nm", "S_un_peak_db",
                        "max_pole_magnitude_over_set", "damping"))
STEP_RAD_S = _f("step_rad_s", "float", 10.0, "reference step from sim.w0, and back", "rad/s")
HOLD_S = _pos("hold_s", 0.3, "duration of each of the two steps", "s", hi=100.0)
FREQ_POINTS = _int("freq_points", 512, "frequency points of the sensitivity peaks", 16,
                   100_000)

# ---- search space (SearchSpace) -------------------------------------------------------------
NP_MIN = _int("Np_min", 10, "smallest prediction horizon", 1, 100_000, "samples")
NP_MAX = _int("Np_max", 600, "largest prediction horizon", 1, 100_000, "samples")
NU_MAX = _int("Nu_max", 8, "largest control horizon", 1, 100, "samples")
LAM_MIN = _pos("lam_min", 1e-3, "smallest control weighting lambda", "A^-2")
LAM_MAX = _pos("lam_max", 1e3, "largest control weighting lambda", "A^-2")
DELTA = _pos("delta", 0.4, "fixed command weighting (only lambda/delta matters)", "(rad/s)^-2")
TAU_MIN = _unit_interval("tau_min", 0.5, "smallest T-filter root")
TAU_MAX = _unit_interval("tau_max", 0.99, "largest T-filter root")
T_ORDER_MAX = _int("T_order_max", 3, "largest T-filter order n", 0, 10)
DELTA_RAMP_MAX = _nonneg("delta_ramp_max", 2.0, "weight sequences: search delta(j) = delta "
                         "(k/N)^ramp with ramp in [0, delta_ramp_max] (0: constant weights)")
LAM_RAMP_MAX = _nonneg("lam_ramp_max", 2.0, "weight sequences: search lambda(j) = lambda "
                       "j^ramp with ramp in [0, lam_ramp_max] (0: constant lambda)")
T2_R_MAX = _unit_interval("T2_r_max", 0.95, "full T: search an extra root pair r e^(+-j theta) "
                          "of T, r in [0, T2_r_max], theta in [0, pi] (0: paper's T)")
N1_EXTRA_MAX = _int("N1_extra_max", 3, "search N1 = max(d, 1) .. max(d, 1) + N1_extra_max", 0,
                    1000, "samples")
PREFILTER_HZ_MIN = _pos("prefilter_hz_min", 2.0, "GPC reference prefilter: smallest searched "
                        "corner", "Hz")
PREFILTER_HZ_MAX = _nonneg("prefilter_hz_max", 0.0, "GPC reference prefilter: largest searched "
                           "corner (a quarter of the coordinate is 'none'; 0: not searched - "
                           "the default: it costs 15x per simulation and did not help on "
                           "kiel2010, docs/tuning.md)", "Hz")


@dataclass(frozen=True)
class TuneEffort:
    """How hard the tuner searches (the effort keys of ``[tune]``; the arguments of
    :func:`gpcdrive.tuner.duel.tune`).

    Parameters
    ----------
    pi_samples, pi_refine_budget : int
        Sobol points and refinement candidates of the PI search.
    duel_budget : int
        Candidates of the GPC refinement against the tuned PI's figures (0: none).
    samples, refine_budget, refine_starts : int
        Sobol points of the coarse GPC stage, candidates and starts of its refinement.
    seed : int
        Sobol scrambling seed.
    workers : int
        Worker processes (0: all cores).
    max_pareto : int
        Pareto members re-verified and returned.

    Examples
    --------
    >>> TuneEffort().samples, TuneEffort(samples=64).samples
    (2048, 64)
    """

    pi_samples: int = param(1024, "int", "Sobol points of the PI search (gains and filters)",
                            key="tune.pi_samples", lo=1, hi=10_000_000)
    pi_refine_budget: int = param(150, "int", "candidates of the PI refinement",
                                  key="tune.pi_refine_budget", lo=0, hi=1_000_000)
    duel_budget: int = param(200, "int", "candidates of the GPC refinement against the tuned "
                             "PI's figures (0: none)", key="tune.duel_budget", lo=0,
                             hi=1_000_000)
    samples: int = param(2048, "int", "Sobol points of the coarse stage", key="tune.samples",
                         lo=1, hi=10_000_000)
    refine_budget: int = param(150, "int", "candidates of the local refinement",
                               key="tune.refine_budget", lo=0, hi=1_000_000)
    refine_starts: int = param(3, "int", "refinement starts (best coarse candidates)",
                               key="tune.refine_starts", lo=1, hi=100)
    seed: int = param(0, "int", "Sobol scrambling seed", key="tune.seed", lo=0, hi=2**32 - 1)
    workers: int = param(0, "int", "worker processes (0: all cores)", key="tune.workers", lo=0,
                         hi=1024)
    max_pareto: int = param(8, "int", "Pareto members re-verified and returned",
                            key="tune.max_pareto", lo=0, hi=1000)

    def __post_init__(self) -> None:
        check_fields(self)


_ORDER: tuple[Field, ...] = (
    RATIO_POINTS, C_T_SCALES, D_T_SCALES, EXTRA_DEAD_TIMES, BACKLASH_DEG,
    MAX_POLE_MAGNITUDE, ZETA_MIN, ZETA_MIN_ALL_MODES, S_UN_PEAK_DB_MAX, S_YN_PEAK_DB_MAX,
    OVERSHOOT_PCT_MAX, SETTLING_TIME_S_MAX, PEAK_SHAFT_TORQUE_NM_MAX, PEAK_CURRENT_A_MAX,
    OBJECTIVE, STEP_RAD_S, HOLD_S,
    NP_MIN, NP_MAX, NU_MAX, LAM_MIN, LAM_MAX, DELTA, TAU_MIN, TAU_MAX, T_ORDER_MAX,
    DELTA_RAMP_MAX, LAM_RAMP_MAX, T2_R_MAX, N1_EXTRA_MAX, PREFILTER_HZ_MIN, PREFILTER_HZ_MAX,
)
_EFFORT = {key.split(".")[1]: f for key, f in fields_of(TuneEffort).values()}

TUNE_FIELDS: dict[str, Field] = {
    **{f.key.split(".")[1]: f for f in _ORDER},
    **{k: _EFFORT[k] for k in ("pi_samples", "pi_refine_budget", "duel_budget", "samples",
                               "refine_budget", "refine_starts", "seed", "workers")},
    "freq_points": FREQ_POINTS,
    "max_pareto": _EFFORT["max_pareto"],
}
"""Every ``[tune]`` key (name without ``tune.``) and its declaration, in the order of the
configuration (``gpcdrive config show``)."""

__all__ = ["TUNE_FIELDS", "TuneEffort"]
