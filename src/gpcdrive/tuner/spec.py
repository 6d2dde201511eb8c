"""What the tuner searches for: the specification, the uncertainty set and the search space.

All three are frozen dataclasses of plain numbers, so a candidate evaluation
(:func:`gpcdrive.tuner.evaluate.evaluate`) receives everything it needs as picklable arguments
and can run in any process or on any machine.

* :class:`UncertaintySet` — the plants the controller must cope with: the nominal plant with
  ``J_load`` scaled by a ratio grid (paper Fig. 6: 0.5-1.5), optionally scaled ``c_T`` and
  ``d_T`` and longer dead times, plus one backlash case for the time simulations (paper Fig. 7).
* :class:`TuneSpec` — the bounds every plant of the set has to meet (pole magnitude, damping of
  the resonant pair, noise sensitivities, step-response figures).
* :class:`SearchSpace` — the ranges of the GPC parameters (N_p, N_u, λ, τ, T order n).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from gpcdrive.design import tune_params as tp
from gpcdrive.design.gpc import GPCSettings
from gpcdrive.errors import ParameterError
from gpcdrive.plant.two_mass import TwoMassParams
from gpcdrive.schema import check_fields, shared
from gpcdrive.validate import check_positive

# ---- the uncertainty set -----------------------------------------------------------------


@dataclass(frozen=True)
class PlantCase:
    """One plant of the uncertainty set.

    Attributes
    ----------
    label : str
        Human-readable name, e.g. ``"J_load x0.50"``.
    params : TwoMassParams
        The (real) plant, SI units.
    dead_time : int
        Dead time of the real loop (samples).
    backlash_deg : float
        Total backlash gap (deg); only time simulations see it (the analysis is linear).
    ratio : float
        J_load,real / J_load,nominal of this case.
    """

    label: str
    params: TwoMassParams
    dead_time: int
    backlash_deg: float = 0.0
    ratio: float = 1.0


@dataclass(frozen=True)
class UncertaintySet:
    """Plants around a nominal one (ratios and scales are dimensionless multipliers).

    Parameters
    ----------
    ratio_min, ratio_max : float
        Range of J_load,real / J_load,nominal (paper: 0.5-1.5).
    ratio_points : int
        Grid points of the ratio range (>= 2; includes both ends).
    c_T_scales, d_T_scales : tuple of float
        Multipliers of the shaft stiffness c_T and damping d_T (default only 1).
    extra_dead_times : int
        The set holds the dead times d, d+1, …, d+extra (samples).
    backlash_deg : float
        Total backlash gap of the extra backlash case (deg; paper Fig. 7: 2.52). 0 disables it.
    """

    ratio_min: float = 0.5
    ratio_max: float = 1.5
    ratio_points: int = shared(tp.RATIO_POINTS)
    c_T_scales: tuple[float, ...] = shared(tp.C_T_SCALES)
    d_T_scales: tuple[float, ...] = shared(tp.D_T_SCALES)
    extra_dead_times: int = shared(tp.EXTRA_DEAD_TIMES)
    backlash_deg: float = shared(tp.BACKLASH_DEG)

    def __post_init__(self) -> None:
        # ratio_min/max are analysis.ratio_min/max (config-only keys), checked here
        lo = check_positive("tune.ratio_min", self.ratio_min)
        hi = check_positive("tune.ratio_max", self.ratio_max)
        if not hi > lo:
            raise ParameterError("ratio_max", self.ratio_max, f"a number > ratio_min = {lo}")
        object.__setattr__(self, "ratio_min", lo)
        object.__setattr__(self, "ratio_max", hi)
        check_fields(self)  # the [tune] declarations (design/tune_params.py)
        for name in ("c_T_scales", "d_T_scales"):  # "floats" keeps a lone number as is
            if not isinstance(getattr(self, name), tuple):
                object.__setattr__(self, name, (getattr(self, name),))

    @property
    def ratios(self) -> np.ndarray:
        """The J_load ratio grid."""
        return np.linspace(self.ratio_min, self.ratio_max, self.ratio_points)

    def replace(self, **changes: object) -> UncertaintySet:
        """A copy with some fields changed (validated again)."""
        vals = {f.name: getattr(self, f.name) for f in fields(self)}
        vals.update(changes)
        return UncertaintySet(**vals)

    def linear_cases(self, nominal: TwoMassParams, dead_time: int) -> list[PlantCase]:
        """Every linear plant of the set (ratio × c_T scale × d_T scale × dead time)."""
        out = []
        for r in self.ratios:
            for cs in self.c_T_scales:
                for ds in self.d_T_scales:
                    p = nominal.with_load_ratio(float(r)).replace(
                        c_T=nominal.c_T * cs, d_T=nominal.d_T * ds)
                    for dd in range(self.extra_dead_times + 1):
                        label = f"J_load x{r:.2f}"
                        if cs != 1.0:
                            label += f", c_T x{cs:g}"
                        if ds != 1.0:
                            label += f", d_T x{ds:g}"
                        if dd:
                            label += f", d+{dd}"
                        out.append(PlantCase(label, p, dead_time + dd, 0.0, float(r)))
        return out

    def simulation_cases(self, nominal: TwoMassParams, dead_time: int) -> list[PlantCase]:
        """The linear cases plus the backlash case (nominal plant with ``backlash_deg``)."""
        cases = self.linear_cases(nominal, dead_time)
        if self.backlash_deg > 0.0:
            cases.append(PlantCase(f"backlash {self.backlash_deg:g} deg", nominal, dead_time,
                                   self.backlash_deg, 1.0))
        return cases


# ---- the specification ------------------------------------------------------------------

REASONS: tuple[str, ...] = (
    "invalid_settings",
    "unstable",
    "pole_margin",
    "damping",
    "damping_all_modes",
    "noise_S_un",
    "noise_S_yn",
    "noise_CS",
    "noise_S",
    "sim_unstable",
    "overshoot",
    "settling_time",
    "shaft_torque",
    "current",
)
"""Rejection reasons in the order they are checked (analysis first, then simulation)."""


@dataclass(frozen=True)
class TuneSpec:
    """Bounds every plant of the uncertainty set must meet; ``None`` disables a bound.

    Defaults: the noise bounds are the paper's operating point on the nominal kiel2010 plant
    rounded up (S_un 49.6 dB, S_yn 12.5 dB: "no more noise amplification than the paper"),
    the settling bound leaves room for the current-limited 10 rad/s step at J_load x1.5
    (k_T i_max / J_total = 60 rad/s^2, so 9.8 rad/s take at least 0.163 s).

    Parameters
    ----------
    max_pole_magnitude : float
        Largest allowed closed-loop pole magnitude |z| (< 1: a stability margin).
    zeta_min : float
        Smallest allowed damping ratio of the resonant closed-loop pole pair (the pair whose
        damped frequency is nearest the real plant's resonance).
    zeta_min_all_modes : float
        Smallest allowed damping ratio of *every* oscillatory closed-loop pole pair. Fast
        designs move the resonant pair away but leave a pair near the plant's antiresonance
        zeros (the load-side mode, 15-26 Hz on kiel2010), lightly damped and nearly
        invisible in the motor speed, but ringing in the load speed and the shaft torque;
        this bound catches it. 0 disables it.
    S_un_peak_db_max, S_yn_peak_db_max : float or None
        Bounds of the peaks of the noise sensitivities S_un, S_yn (paper eqs. 21-22, dB).
    overshoot_pct_max : float or None
        Overshoot of the first reference step (% of the step).
    settling_time_s_max : float or None
        2 % settling time of the first reference step (s).
    peak_shaft_torque_Nm_max : float or None
        Peak |shaft torque| over the run (Nm).
    peak_current_A_max : float or None
        Peak |i_sq*| over the run (A). The runtime clips to ``control.i_max``; set this below
        it to demand head-room.
    CS_peak_db_max, S_peak_db_max : float or None
        Bounds of the peaks of the standard (not T-weighted) control sensitivity C/(1 + GC)
        and sensitivity 1/(1 + GC) (dB; default: none). Used by the duel's second
        refinement (:mod:`gpcdrive.tuner.duel`).
    """

    max_pole_magnitude: float = shared(tp.MAX_POLE_MAGNITUDE)
    zeta_min: float = shared(tp.ZETA_MIN)
    zeta_min_all_modes: float = shared(tp.ZETA_MIN_ALL_MODES)
    S_un_peak_db_max: float | None = shared(tp.S_UN_PEAK_DB_MAX)
    S_yn_peak_db_max: float | None = shared(tp.S_YN_PEAK_DB_MAX)
    overshoot_pct_max: float | None = shared(tp.OVERSHOOT_PCT_MAX)
    settling_time_s_max: float | None = shared(tp.SETTLING_TIME_S_MAX)
    peak_shaft_torque_Nm_max: float | None = shared(tp.PEAK_SHAFT_TORQUE_NM_MAX)
    peak_current_A_max: float | None = shared(tp.PEAK_CURRENT_A_MAX)
    CS_peak_db_max: float | None = None  # not [tune] keys: set by the duel (tuner/duel.py)
    S_peak_db_max: float | None = None

    def __post_init__(self) -> None:
        check_fields(self)  # the [tune] declarations (design/tune_params.py)
        for name in ("CS_peak_db_max", "S_peak_db_max"):
            v = getattr(self, name)
            if v is not None and not math.isfinite(float(v)):
                raise ParameterError(f"tune.{name}", v, "a finite number (dB)")

    def replace(self, **changes: object) -> TuneSpec:
        """A copy with some fields changed (validated again)."""
        vals = {f.name: getattr(self, f.name) for f in fields(self)}
        vals.update(changes)
        return TuneSpec(**vals)

    def analysis_violations(self, fig: dict[str, float]) -> list[str]:
        """Reasons (of :data:`REASONS`) why worst-case analysis figures ``fig`` fail the spec."""
        out = []
        mp = fig["max_pole_magnitude_over_set"]
        if not mp < 1.0:
            out.append("unstable")
        elif mp > self.max_pole_magnitude:
            out.append("pole_margin")
        if not fig["min_damping_over_set"] >= self.zeta_min:
            out.append("damping")
        if self.zeta_min_all_modes > 0.0 and \
                not fig["min_damping_all_modes_over_set"] >= self.zeta_min_all_modes:
            out.append("damping_all_modes")
        if self.S_un_peak_db_max is not None and not fig["S_un_peak_db"] <= self.S_un_peak_db_max:
            out.append("noise_S_un")
        if self.S_yn_peak_db_max is not None and not fig["S_yn_peak_db"] <= self.S_yn_peak_db_max:
            out.append("noise_S_yn")
        if self.CS_peak_db_max is not None and not fig["CS_peak_db"] <= self.CS_peak_db_max:
            out.append("noise_CS")
        if self.S_peak_db_max is not None and not fig["S_peak_db"] <= self.S_peak_db_max:
            out.append("noise_S")
        return out

    def simulation_violations(self, fig: dict[str, float]) -> list[str]:
        """Reasons why worst-case simulation figures ``fig`` fail the spec."""
        out = []
        if not fig["sim_stable"]:
            out.append("sim_unstable")
        for key, bound, reason in (
            ("overshoot_pct", self.overshoot_pct_max, "overshoot"),
            ("settling_time_s", self.settling_time_s_max, "settling_time"),
            ("peak_shaft_torque_Nm", self.peak_shaft_torque_Nm_max, "shaft_torque"),
            ("peak_current_A", self.peak_current_A_max, "current"),
        ):
            if bound is not None and not fig[key] <= bound:
                out.append(reason)
        return out


# ---- the search space --------------------------------------------------------------------

PARAMETERS: tuple[str, ...] = ("Np", "Nu", "lam", "tau", "T_order", "delta_ramp", "T2_r",
                               "T2_theta", "N1_extra", "lam_ramp", "prefilter_hz")
"""The searched parameters, in the order of the unit-cube coordinates. The first five are
always searched; each further one only when its range is switched on in
:class:`SearchSpace` (``delta_ramp_max``, ``T2_r_max`` (with ``T2_theta``),
``N1_extra_max``, ``lam_ramp_max``, ``prefilter_hz_max`` > 0)."""

BASE_PARAMETERS = PARAMETERS[:5]

CANDIDATE_DEFAULTS: dict[str, float | int] = {
    "delta_ramp": 0.0, "T2_r": 0.0, "T2_theta": 0.0, "N1_extra": 0, "lam_ramp": 0.0,
    "prefilter_hz": 0.0,
}
"""Values of the optional parameters when a candidate does not set them (structure off)."""

PREFILTER_OFF_SHARE = 0.25
"""Share of the prefilter coordinate that means "no prefilter" (the rest is log-uniform)."""


def delta_sequence(delta: float, ramp: float, n: int) -> np.ndarray:
    """Command weights ``δ(j) = δ·(k/n)^ramp``, k = 1..n over the cost window (ramp 0:
    constant δ; ramp > 0 weights late errors more, the start of the window less)."""
    k = np.arange(1, n + 1, dtype=float)
    return delta * (k / n) ** ramp


def lam_sequence(lam: float, ramp: float, n: int) -> np.ndarray:
    """Control weights ``λ(j) = λ·j^ramp``, j = 1..N_u (ramp 0: constant λ; ramp > 0 makes
    later moves of the control horizon dearer, so the first move carries the action)."""
    return lam * np.arange(1, n + 1, dtype=float) ** ramp


def t_polynomial(tau: float, order: int, r: float = 0.0, theta: float = 0.0) -> np.ndarray:
    """The searched T polynomial ``(1 - τ z^-1)^n · (1 - 2 r cos θ z^-1 + r² z^-2)``.

    The second factor is a free stable pair of roots ``r e^{±jθ}`` (r < 1): real and equal
    for θ = 0, complex for 0 < θ < π, on the negative real axis for θ = π (there T is small
    near Nyquist, where the paper's (1 - τz^-1)^n is largest); r = 0 switches it off.

    Examples
    --------
    >>> t_polynomial(0.5, 1, 0.5, math.pi).round(6).tolist()
    [1.0, 0.5, -0.25, -0.125]
    """
    base = np.array([1.0])
    for _ in range(int(order)):
        base = np.convolve(base, [1.0, -float(tau)])
    if r > 0.0:
        base = np.convolve(base, [1.0, -2.0 * r * math.cos(theta), r * r])
    return base


@dataclass(frozen=True)
class SearchSpace:
    """Ranges of the searched GPC parameters.

    N_p and λ are sampled log-uniformly, τ uniformly, N_u and the T order n uniformly over
    their integers. δ stays fixed: with constant weights the gain vector K depends on λ/δ only
    (``K = δ g / (δ Σg² + λ)`` for N_u = 1), so searching λ at fixed δ covers every ratio.

    The structures the paper leaves open are searched when their range is > 0: weight
    sequences δ(j) (``delta_ramp_max``) and λ(j) (``lam_ramp_max``), a free second root pair
    of T (``T2_r_max``), N1 > d (``N1_extra_max``) — on by default, as in ``[tune]`` — and a
    first-order reference prefilter (``prefilter_hz_max``, default off).
    :meth:`paper_structure` switches them all off (the paper's structure, 5 coordinates).

    The defaults, units and ranges are the ``[tune]`` declarations
    (:mod:`gpcdrive.design.tune_params`); only the cross-field rules are checked here.

    Parameters
    ----------
    Np_min, Np_max : int
        Prediction horizon range (samples); N2 = Np, N1 = max(d, 1) + N1_extra.
    Nu_max : int
        Largest control horizon (samples); N_u ranges over 1..Nu_max.
    lam_min, lam_max : float
        Control weighting range (A^-2 with SI scaling).
    delta : float
        Fixed command weighting ((rad/s)^-2).
    tau_min, tau_max : float
        Range of the T-filter root τ of eq. (19).
    T_order_max : int
        Largest T-filter order n; n ranges over 0..T_order_max.
    delta_ramp_max : float
        Exponent range [0, max] of δ(j) = δ·(k/N)^ramp (:func:`delta_sequence`).
    T2_r_max : float
        Radius range [0, max] (< 1) of the extra T root pair ``r e^{±jθ}``, θ in [0, π]
        (:func:`t_polynomial`).
    N1_extra_max : int
        N1 ranges over max(d, 1) .. max(d, 1) + N1_extra_max.
    lam_ramp_max : float
        Exponent range [0, max] of λ(j) = λ·j^ramp (:func:`lam_sequence`).
    prefilter_hz_min, prefilter_hz_max : float
        Corner range (Hz, log-uniform) of a first-order reference prefilter; a quarter of
        the coordinate means "none".
    fixed : dict
        Parameters held at a value (names of :data:`PARAMETERS`).
    """

    Np_min: int = shared(tp.NP_MIN)
    Np_max: int = shared(tp.NP_MAX)
    Nu_max: int = shared(tp.NU_MAX)
    lam_min: float = shared(tp.LAM_MIN)
    lam_max: float = shared(tp.LAM_MAX)
    delta: float = shared(tp.DELTA)
    tau_min: float = shared(tp.TAU_MIN)
    tau_max: float = shared(tp.TAU_MAX)
    T_order_max: int = shared(tp.T_ORDER_MAX)
    delta_ramp_max: float = shared(tp.DELTA_RAMP_MAX)
    T2_r_max: float = shared(tp.T2_R_MAX)
    N1_extra_max: int = shared(tp.N1_EXTRA_MAX)
    lam_ramp_max: float = shared(tp.LAM_RAMP_MAX)
    prefilter_hz_min: float = shared(tp.PREFILTER_HZ_MIN)
    prefilter_hz_max: float = shared(tp.PREFILTER_HZ_MAX)
    fixed: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_fields(self)  # the [tune] declarations (design/tune_params.py)
        for lo, hi in (("Np_min", "Np_max"), ("lam_min", "lam_max"), ("tau_min", "tau_max")):
            a, b = getattr(self, lo), getattr(self, hi)
            if not b >= a:
                raise ParameterError(f"tune.{hi}", b, f"a number >= tune.{lo} = {a}")
        if self.prefilter_hz_max > 0.0 and self.prefilter_hz_max < self.prefilter_hz_min:
            raise ParameterError("tune.prefilter_hz_max", self.prefilter_hz_max,
                                 f"0 (off) or a number >= tune.prefilter_hz_min = "
                                 f"{self.prefilter_hz_min}")
        unknown = set(self.fixed) - set(PARAMETERS)
        if unknown:
            raise ParameterError("fixed", sorted(unknown), f"names among {PARAMETERS}")

    @classmethod
    def paper_structure(cls, **changes: object) -> SearchSpace:
        """The paper's structure: constant weights, T = (1 - τ z^-1)^n, N1 = max(d, 1), no
        prefilter (only N_p, N_u, λ, τ, n searched); ``changes`` set other fields.

        Examples
        --------
        >>> SearchSpace.paper_structure().dim, SearchSpace().dim
        (5, 10)
        """
        off: dict[str, object] = {"delta_ramp_max": 0.0, "T2_r_max": 0.0, "N1_extra_max": 0,
                                  "lam_ramp_max": 0.0, "prefilter_hz_max": 0.0}
        return cls(**{**off, **changes})  # type: ignore[arg-type]

    @property
    def ramps(self) -> bool:
        """Weight sequences δ(j) searched (``delta_ramp_max > 0``)."""
        return self.delta_ramp_max > 0.0

    @property
    def active(self) -> tuple[str, ...]:
        """The searched parameters (unit-cube coordinates, in order)."""
        on = {"delta_ramp": self.ramps, "T2_r": self.T2_r_max > 0.0,
              "T2_theta": self.T2_r_max > 0.0, "N1_extra": self.N1_extra_max > 0,
              "lam_ramp": self.lam_ramp_max > 0.0, "prefilter_hz": self.prefilter_hz_max > 0.0}
        return BASE_PARAMETERS + tuple(p for p in PARAMETERS[5:] if on[p])

    @property
    def dim(self) -> int:
        """Number of unit-cube coordinates (5 for the paper's structure)."""
        return len(self.active)

    def prefilter_from_unit(self, u: float) -> float:
        """Prefilter corner (Hz, 0: none) of a unit coordinate."""
        if u < PREFILTER_OFF_SHARE:
            return 0.0
        x = (u - PREFILTER_OFF_SHARE) / (1.0 - PREFILTER_OFF_SHARE)
        return float(math.exp(math.log(self.prefilter_hz_min) + x * (
            math.log(self.prefilter_hz_max) - math.log(self.prefilter_hz_min))))

    def prefilter_to_unit(self, f_hz: float) -> float:
        """Inverse of :meth:`prefilter_from_unit` (0 Hz maps to the middle of the off share)."""
        if f_hz <= 0.0:
            return 0.5 * PREFILTER_OFF_SHARE
        span = max(math.log(self.prefilter_hz_max) - math.log(self.prefilter_hz_min), 1e-12)
        x = (math.log(f_hz) - math.log(self.prefilter_hz_min)) / span
        return PREFILTER_OFF_SHARE + x * (1.0 - PREFILTER_OFF_SHARE)

    def from_unit(self, u: np.ndarray) -> dict[str, float | int]:
        """Map a point of the unit cube [0, 1)^dim to a candidate (parameter dict)."""
        u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0 - 1e-12)
        lnp = math.log(self.Np_min) + u[0] * (math.log(self.Np_max) - math.log(self.Np_min))
        cand: dict[str, float | int] = {
            "Np": int(round(math.exp(lnp))),
            "Nu": 1 + int(u[1] * self.Nu_max),
            "lam": float(10 ** (math.log10(self.lam_min)
                                + u[2] * (math.log10(self.lam_max) - math.log10(self.lam_min)))),
            "tau": float(self.tau_min + u[3] * (self.tau_max - self.tau_min)),
            "T_order": int(u[4] * (self.T_order_max + 1)),
        }
        for name, x in zip(self.active[5:], u[5:], strict=True):
            if name == "delta_ramp":
                cand[name] = float(x * self.delta_ramp_max)
            elif name == "T2_r":
                cand[name] = float(x * self.T2_r_max)
            elif name == "T2_theta":
                cand[name] = float(x * math.pi)
            elif name == "N1_extra":
                cand[name] = int(x * (self.N1_extra_max + 1))
            elif name == "lam_ramp":
                cand[name] = float(x * self.lam_ramp_max)
            else:
                cand[name] = self.prefilter_from_unit(float(x))
        cand.update(self.fixed)
        return cand

    def clip(self, cand: dict[str, float | int]) -> dict[str, float | int]:
        """``cand`` with every parameter clipped into its range (integers rounded)."""
        out = dict(cand)
        out["Np"] = int(min(max(round(out["Np"]), self.Np_min), self.Np_max))
        out["Nu"] = int(min(max(round(out["Nu"]), 1), self.Nu_max))
        out["lam"] = float(min(max(out["lam"], self.lam_min), self.lam_max))
        out["tau"] = float(min(max(out["tau"], self.tau_min), self.tau_max))
        out["T_order"] = int(min(max(round(out["T_order"]), 0), self.T_order_max))
        for name, hi in (("delta_ramp", self.delta_ramp_max), ("T2_r", self.T2_r_max),
                         ("T2_theta", math.pi), ("lam_ramp", self.lam_ramp_max)):
            if name in out:
                out[name] = float(min(max(out[name], 0.0), hi))
        if "N1_extra" in out:
            out["N1_extra"] = int(min(max(round(out["N1_extra"]), 0), self.N1_extra_max))
        if "prefilter_hz" in out and out["prefilter_hz"] > 0.0:
            out["prefilter_hz"] = float(min(max(out["prefilter_hz"], self.prefilter_hz_min),
                                            self.prefilter_hz_max))
        out.update(self.fixed)
        return out

    def settings(self, cand: dict[str, float | int], dead_time: int = 1) -> GPCSettings:
        """The :class:`GPCSettings` of a candidate: N1 = max(d, 1) + N1_extra, N2 = Np, the
        explicit T of :func:`t_polynomial`, δ(j) of :func:`delta_sequence` over the
        N2 - N1 + 1 cost instants for a ``delta_ramp`` > 0 and λ(j) of :func:`lam_sequence`
        for a ``lam_ramp`` > 0 (``dead_time`` d in samples). The prefilter is outside the GPC
        law (the tuner filters the reference profile)."""
        c = {**CANDIDATE_DEFAULTS, **cand}
        delta: float | tuple[float, ...] = float(c.get("delta", self.delta))
        N1 = max(int(dead_time), 1) + int(c["N1_extra"])
        n = int(c["Np"]) - N1 + 1
        if float(c["delta_ramp"]) > 0.0 and n >= 1:
            delta = tuple(delta_sequence(float(c.get("delta", self.delta)),
                                         float(c["delta_ramp"]), n))
        lam: float | tuple[float, ...] = float(c["lam"])
        if float(c["lam_ramp"]) > 0.0 and int(c["Nu"]) > 1:
            lam = tuple(lam_sequence(float(c["lam"]), float(c["lam_ramp"]), int(c["Nu"])))
        T = None  # the paper's (1 - τ z^-1)^n, built by GPCSettings itself
        if float(c["T2_r"]) > 0.0:
            T = tuple(float(x) for x in t_polynomial(float(c["tau"]), int(c["T_order"]),
                                                     float(c["T2_r"]), float(c["T2_theta"])))
        return GPCSettings(N_p=int(c["Np"]), N_u=int(c["Nu"]), lam=lam, delta=delta,
                           tau=float(c["tau"]), T_order=int(c["T_order"]), T=T,
                           N1=N1 if int(c["N1_extra"]) > 0 else None)


PAPER_OPERATING_POINT: dict[str, float | int] = {
    "Np": 600, "Nu": 1, "lam": 20.0, "delta": 0.4, "tau": 0.97, "T_order": 2,
}
"""The paper's operating point (fs = 3 kHz, Np = 600, λ = 20, δ = 0.4, T = (1-0.97 z^-1)^2)."""
