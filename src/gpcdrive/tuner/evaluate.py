"""Evaluation of one tuning candidate: an independent, deterministic task.

:func:`evaluate` is a plain top-level function of picklable arguments (a candidate dict and a
:class:`TuneProblem`) returning a dict of plain numbers, so any executor — a local process
pool or a distributed one — can run it. The order of work is cheapest first:

1. design the GPC for the *nominal* model (≈ 0.3 ms at N_p = 600);
2. closed-loop poles with every linear plant of the uncertainty set (≈ 0.1 ms each): worst
   pole magnitude and worst damping of the resonant pair;
3. noise sensitivities S_un, S_yn (paper eqs. 21-22) on every plant of the set;
4. only if 1-3 meet the spec: time simulations of every plant of the set plus the backlash
   case (the nonlinear plant), worst-case step-response figures.

A candidate failing a stage is rejected with the reasons of that stage (names of
:data:`gpcdrive.tuner.spec.REASONS`) and is not simulated.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from gpcdrive.analysis.metrics import run_metrics
from gpcdrive.analysis.robustness import resonant_pole_damping
from gpcdrive.analysis.sensitivity import sensitivities
from gpcdrive.config import Config
from gpcdrive.control.pi import first_order_lowpass, pi_rst
from gpcdrive.design import tune_params as tp
from gpcdrive.design.gpc import GPCDesign, design_gpc
from gpcdrive.design.rst import RST
from gpcdrive.errors import GpcdriveError, UnstableDesignWarning
from gpcdrive.plant.discrete import DiscreteModel, discretize
from gpcdrive.plant.two_mass import TwoMassParams
from gpcdrive.schema import check_fields, fields_of, shared
from gpcdrive.tuner.spec import PlantCase, SearchSpace, TuneSpec, UncertaintySet

T_STEP_S = 0.01
"""Time of the first reference step of the tuning scenario (s)."""


@dataclass(frozen=True, eq=False)
class TuneProblem:
    """Everything a candidate evaluation needs (picklable).

    Attributes
    ----------
    config_data : dict
        The validated configuration (``Config.data``): nominal plant, ``control`` (fs, dead
        time, i_max) and the ``sim`` scenario (reference steps, t_end) used for the runs.
    uncertainty : UncertaintySet
    spec : TuneSpec
    space : SearchSpace
    n_freq : int
        Frequency points up to Nyquist for the sensitivity peaks.
    simulate : bool
        Run the time simulations of stage 4 (False: analysis only).
    objective : str
        What the search minimises among feasible candidates (a name of :data:`OBJECTIVES`).
    step_rad_s, hold_s : float
        The simulated scenario: from ``sim.w0`` a reference step of ``step_rad_s`` (rad/s) at
        t = 10 ms, held ``hold_s`` (s), then back to ``sim.w0`` for another ``hold_s``; the
        figures are the worst over both steps (the down step is where backlash bites, Fig. 7).
    """

    config_data: dict[str, dict[str, Any]]
    uncertainty: UncertaintySet = field(default_factory=UncertaintySet)
    spec: TuneSpec = field(default_factory=TuneSpec)
    space: SearchSpace = field(default_factory=SearchSpace)
    n_freq: int = shared(tp.FREQ_POINTS)
    simulate: bool = True
    step_rad_s: float = shared(tp.STEP_RAD_S)
    hold_s: float = shared(tp.HOLD_S)
    objective: str = shared(tp.OBJECTIVE)  # its choices: the names of OBJECTIVES

    def __post_init__(self) -> None:
        check_fields(self)  # the [tune] declarations (design/tune_params.py)

    @classmethod
    def from_config(cls, c: Config, simulate: bool = True) -> TuneProblem:
        """The problem of a configuration's ``[tune]`` section (J_load range from
        ``analysis.ratio_min`` .. ``analysis.ratio_max``)."""
        t, a = c["tune"], c["analysis"]

        def keys(owner: Any) -> dict[str, Any]:  # the [tune] values of owner's fields
            return {name: t[key.split(".")[1]] for name, (key, _) in fields_of(owner).items()}

        unc = UncertaintySet(ratio_min=a["ratio_min"], ratio_max=a["ratio_max"],
                             **keys(UncertaintySet))
        return cls(c.data, unc, TuneSpec(**keys(TuneSpec)), SearchSpace(**keys(SearchSpace)),
                   simulate=simulate, **keys(cls))

    def with_ratio_points(self, n: int) -> TuneProblem:
        """The same problem on a J_load ratio grid of ``n`` points."""
        return TuneProblem(self.config_data, self.uncertainty.replace(ratio_points=int(n)),
                           self.spec, self.space, self.n_freq, self.simulate, self.step_rad_s,
                           self.hold_s, self.objective)

    @property
    def config(self) -> Config:
        """The configuration object."""
        return Config(self.config_data)

    @property
    def nominal(self) -> TwoMassParams:
        """Nominal plant (the design model's plant)."""
        return self.config.plant()

    @property
    def dead_time(self) -> int:
        """Nominal dead time (samples)."""
        return int(self.config_data["control"]["dead_time"])

    @property
    def Ts(self) -> float:
        """Sampling time (s)."""
        return self.config.Ts

    def linear_cases(self) -> list[PlantCase]:
        """Linear plants of the uncertainty set."""
        return self.uncertainty.linear_cases(self.nominal, self.dead_time)

    @cached_property
    def nominal_model(self) -> DiscreteModel:
        """The design model (ZOH + nominal dead time of the nominal plant), computed once."""
        return self.config.model()

    @cached_property
    def linear_models(self) -> list[DiscreteModel]:
        """Discrete models of :meth:`linear_cases` (computed once per process: the matrix
        exponential dominates an evaluation otherwise)."""
        return [discretize(c.params, self.Ts, c.dead_time) for c in self.linear_cases()]

    def simulation_cases(self) -> list[PlantCase]:
        """Linear plants plus the backlash case."""
        return self.uncertainty.simulation_cases(self.nominal, self.dead_time)

    def case_config(self, case: PlantCase, controller: str = "gpc",
                    extra: dict[str, Any] | None = None) -> Config:
        """The configuration of one simulated plant.

        J_load varies through ``sim.J_load_ratio``, so the configured (nominal) plant stays the
        one the controllers are designed for: the GPC is passed in designed on the nominal
        model, the PI baseline (``controller = "pi"``) is tuned by the simulation on the
        nominal rigid-body model. c_T, d_T, backlash and dead time are the real plant's.
        ``extra`` are further overrides (e.g. the ``pi.*`` keys of a PI candidate).
        """
        p = case.params
        return self.config.with_overrides({
            "sim.J_load_ratio": case.ratio, "plant.c_T": p.c_T, "plant.d_T": p.d_T,
            "plant.backlash_deg": case.backlash_deg, "control.dead_time": case.dead_time,
            "sim.controller": controller, **self.scenario(), **(extra or {}),
        })

    def scenario(self, prefilter_hz: float = 0.0) -> dict[str, Any]:
        """Config overrides of the simulated scenario (``sim.steps``, ``sim.t_end``).

        With ``prefilter_hz`` > 0 the reference is the steps through a first-order prefilter
        (the matched-pole filter of :func:`gpcdrive.control.pi.first_order_lowpass`),
        sampled: one ``sim.steps`` entry per control period from the first step on (a
        GPC's reference prefilter is outside its RST law, so it is applied to the profile).
        """
        w0 = float(self.config_data["sim"]["w0"])
        t0 = T_STEP_S
        steps = [[t0, w0 + self.step_rad_s], [t0 + self.hold_s, w0]]
        t_end = t0 + 2.0 * self.hold_s
        if prefilter_hz > 0.0:
            steps = prefiltered_steps(steps, w0, t_end, self.Ts, prefilter_hz)
        return {"sim.steps": steps, "sim.t_end": t_end, "sim.load_steps": []}

    def raw_steps(self) -> list[list[float]]:
        """The commanded reference steps of the scenario (before any prefilter)."""
        w0 = float(self.config_data["sim"]["w0"])
        return [[T_STEP_S, w0 + self.step_rad_s], [T_STEP_S + self.hold_s, w0]]


def prefiltered_steps(steps: list[list[float]], w0: float, t_end: float, Ts: float,
                      f_hz: float) -> list[list[float]]:
    """A step profile through the first-order prefilter of corner ``f_hz`` (Hz), as one
    ``[t_k, w_f(k)]`` entry per sampling instant from the first step until it is within
    :data:`PREFILTER_TOL` of the step's target; the raw profile is sampled like the
    simulation does (first instant at or after each t)."""
    lp = first_order_lowpass(f_hz, Ts)
    b0, a1 = lp[0], lp[3]
    k_idx = [math.ceil(t / Ts - 1e-9) for t, _ in steps]
    n = int(math.floor(t_end / Ts + 1e-9)) + 1
    out: list[list[float]] = []
    wf, j, w = float(w0), 0, float(w0)
    tol = PREFILTER_TOL * max(abs(float(v) - float(w0)) for _, v in steps)
    for k in range(k_idx[0], n):
        while j < len(steps) and k >= k_idx[j]:
            w = float(steps[j][1])
            j += 1
        settled = abs(wf - w) <= tol
        wf = w if settled else b0 * w - a1 * wf
        if not (settled and out and out[-1][1] == w):
            out.append([k * Ts, wf])
    return out


PREFILTER_TOL = 1e-7
"""The prefiltered profile jumps to its target once within this fraction of the step (and
adds no more entries until the next step): the long per-sample profile is validated by the
configuration, which dominated the run time."""


def design_candidate(cand: dict[str, float | int], problem: TuneProblem) -> GPCDesign:
    """The GPC design of a candidate on the nominal model (no instability warning)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UnstableDesignWarning)
        return design_gpc(problem.nominal_model,
                          problem.space.settings(cand, problem.dead_time),
                          warn_unstable=False)


def min_mode_damping(poles: np.ndarray, Ts: float, im_tol: float = 1e-9) -> float:
    """Smallest damping ratio ``-Re(s)/|s|`` (``s = ln(z)/Ts``) over every complex pole;
    1.0 when no pole is complex (no oscillatory mode)."""
    p = np.asarray(poles, dtype=complex)
    p = p[p.imag > im_tol]
    if p.size == 0:
        return 1.0
    s = np.log(p) / Ts
    return float(np.min(-s.real / np.abs(s)))


def pi_baseline_rst(problem: TuneProblem) -> RST:
    """The PI baseline of ``[pi]`` (tuned for the nominal plant) in RST form, for the analysis.

    Its T polynomial is set to 1: in :func:`pi_rst` T is the reference prefilter S/g, not a
    noise model, so the paper's T-weighted forms S_un = -T·CS, S_yn = T·S would inflate the
    PI's noise figures by |S/g| (≈ 34 dB at Nyquist); with T = 1 they are the standard -CS
    and S. Poles and the feedback path are unchanged (they do not involve T).
    """
    kp, ki = problem.config.pi_gains()
    r = pi_rst(kp, ki, problem.nominal_model)
    return RST(R=r.R, S=r.S, T=np.array([1.0]), reference_gain=r.reference_gain,
               model=r.model)


def analyse_design(des: GPCDesign | RST, problem: TuneProblem, refine_peaks: bool = False
                   ) -> dict[str, Any]:
    """Closed-loop poles, resonant-pair damping and noise-sensitivity peaks over the set.

    Returns worst-case figures (``max_pole_magnitude_over_set``, ``min_damping_over_set``
    (resonant pair), ``min_damping_all_modes_over_set`` (every complex pair),
    ``S_un_peak_db``, ``S_yn_peak_db`` (paper eqs. 21-22: T-weighted), the standard
    forms ``S_peak_db`` (1/(1 + GC): the inverse modulus margin) and ``CS_peak_db``
    (C/(1 + GC)) — equal to S_yn and |S_un| for T = 1, as for the PI — and the
    high-frequency values at Nyquist
    ``S_un_nyquist_db``, ``S_yn_nyquist_db``) and the per-case lists ``cases``, ``ratios``,
    ``max_pole_magnitude``, ``damping``. The peaks are the maxima on the ``n_freq`` grid, or
    with ``refine_peaks`` located more precisely between grid points
    (:meth:`SensitivityResult.peak`, ~10× slower; used by the verification).
    """
    cases = problem.linear_cases()
    rst = des.rst if isinstance(des, GPCDesign) else des
    mags: list[float] = []
    zetas: list[float] = []
    zall: list[float] = []
    sun: list[float] = []
    syn: list[float] = []
    sstd: list[float] = []
    cs: list[float] = []
    nyq: list[tuple[float, float]] = []
    for case, model in zip(cases, problem.linear_models, strict=True):
        poles = rst.poles(model)
        mags.append(float(np.max(np.abs(poles))))
        # the pair whose damped frequency is nearest the real plant's resonance
        zetas.append(resonant_pole_damping(poles, problem.Ts, case.params.resonance_hz).zeta)
        zall.append(min_mode_damping(poles, problem.Ts))
        sens = sensitivities(rst, model, problem.n_freq)
        for name, acc in (("S_un", sun), ("S_yn", syn), ("S", sstd), ("CS", cs)):
            acc.append(sens.peak(name)[0] if refine_peaks
                       else float(np.max(sens.magnitude_db(name))))
        nyq.append((sens.nyquist_db("S_un"), sens.nyquist_db("S_yn")))
    return {
        "max_pole_magnitude_over_set": float(max(mags)),
        "min_damping_over_set": float(min(zetas)),
        "min_damping_all_modes_over_set": float(min(zall)),
        "S_un_peak_db": float(max(sun)),
        "S_yn_peak_db": float(max(syn)),
        "S_peak_db": float(max(sstd)),
        "CS_peak_db": float(max(cs)),
        "S_un_nyquist_db": float(max(n[0] for n in nyq)),
        "S_yn_nyquist_db": float(max(n[1] for n in nyq)),
        "cases": [c.label for c in cases],
        "ratios": [c.ratio for c in cases],
        "max_pole_magnitude": [float(m) for m in mags],
        "damping": [float(z) for z in zetas],
        "damping_all_modes": [float(z) for z in zall],
    }


SIM_KEYS = ("overshoot_pct", "settling_time_s", "peak_shaft_torque_Nm", "peak_current_A")


def simulate_design(des: GPCDesign | None, problem: TuneProblem,
                    cases: list[PlantCase] | None = None,
                    keep_results: bool = False,
                    pi: dict[str, Any] | None = None,
                    prefilter_hz: float = 0.0) -> dict[str, Any]:
    """Time simulations of the nominal design on every simulation case; worst-case figures.

    ``des = None`` runs the PI of ``[pi]`` instead (same plants, limits, scenario), with the
    ``pi.*`` overrides ``pi`` (a tuned PI: gains and filters) if given. ``prefilter_hz`` > 0
    runs the GPC on the prefiltered reference (:meth:`TuneProblem.scenario`); the figures
    are always measured against the commanded steps.

    Per case: the worst overshoot and settling time over the reference steps of the scenario
    (a step that never settles counts as +inf) and the run-wide peaks of |M_shaft| and |i_sq*|.

    With ``keep_results`` the :class:`SimulationResult` objects are returned under
    ``"results"`` (for the report; not picklable-light, so off in the search).
    """
    cases = problem.simulation_cases() if cases is None else cases
    per_case: list[dict[str, Any]] = []
    results = []
    for case in cases:
        ctl = "pi" if des is None else "gpc"
        extra = dict(pi) if (des is None and pi) else {}
        if prefilter_hz > 0.0 and des is not None:
            extra.update(problem.scenario(prefilter_hz))
        res = problem.case_config(case, ctl, extra).simulate(des)
        if prefilter_hz > 0.0 and des is not None:  # judged against the commanded steps
            sim = {**res.config["sim"], "steps": problem.raw_steps()}
            res = dataclasses.replace(res, config={**res.config, "sim": sim})
        m = run_metrics(res)
        steps = m["steps"]
        per_case.append({
            "case": case.label, "stable": bool(m["stable"]),
            "overshoot_pct": max(_num(s["overshoot_pct"]) for s in steps),
            "settling_time_s": max(_num(s["settling_time_s"]) for s in steps),
            "peak_shaft_torque_Nm": _num(m["run_peak_shaft_torque_Nm"]),
            "peak_current_A": _num(m["run_peak_current_A"]),
        })
        if keep_results:
            results.append(res)
    out: dict[str, Any] = {"sim_stable": all(c["stable"] for c in per_case)}
    for k in SIM_KEYS:
        out[k] = max(c[k] for c in per_case)
    out["sim_cases"] = per_case
    if keep_results:
        out["results"] = results
    return out


def _num(x: Any) -> float:
    """A metric as float; a missing value (None / NaN, e.g. never settled) becomes +inf."""
    if x is None:
        return math.inf
    v = float(x)
    return v if math.isfinite(v) else math.inf


def violation(fig: dict[str, Any], spec: TuneSpec) -> float:
    """Sum of normalised constraint violations (0 for a candidate meeting the spec).

    Used as a continuous penalty by the local refinement; each term is
    ``max(0, (value - bound) / scale)`` with a scale that makes the terms comparable.
    """
    v = 0.0
    mp = fig.get("max_pole_magnitude_over_set", math.inf)
    v += max(0.0, (mp - spec.max_pole_magnitude) / max(1.0 - spec.max_pole_magnitude, 1e-4))
    z = fig.get("min_damping_over_set", -math.inf)
    v += max(0.0, (spec.zeta_min - z) / max(spec.zeta_min, 1e-2))
    if spec.zeta_min_all_modes > 0.0:
        za = fig.get("min_damping_all_modes_over_set", -math.inf)
        v += max(0.0, (spec.zeta_min_all_modes - za) / spec.zeta_min_all_modes)
    for key, bound in (("S_un_peak_db", spec.S_un_peak_db_max),
                       ("S_yn_peak_db", spec.S_yn_peak_db_max),
                       ("CS_peak_db", spec.CS_peak_db_max),
                       ("S_peak_db", spec.S_peak_db_max)):
        if bound is not None and key in fig:
            v += max(0.0, (fig[key] - bound) / 6.0)
    for key, bound in (("overshoot_pct", spec.overshoot_pct_max),
                       ("settling_time_s", spec.settling_time_s_max),
                       ("peak_shaft_torque_Nm", spec.peak_shaft_torque_Nm_max),
                       ("peak_current_A", spec.peak_current_A_max)):
        if bound is not None and key in fig:
            v += max(0.0, (fig[key] - bound) / bound)
    return float(v) if math.isfinite(v) else 1e6


def evaluate(cand: dict[str, float | int], problem: TuneProblem) -> dict[str, Any]:
    """Evaluate one candidate against the spec over the uncertainty set.

    Parameters
    ----------
    cand : dict
        ``{"Np", "Nu", "lam", "tau", "T_order"}`` (and optionally ``"delta"``,
        ``"delta_ramp"``).
    problem : TuneProblem

    Returns
    -------
    dict
        ``candidate``, ``feasible`` (bool), ``reasons`` (list of rejection reasons), ``stage``
        (``"design"``, ``"analysis"`` or ``"simulation"``: the last stage run), the worst-case
        figures of the stages run, ``violation`` (see :func:`violation`) and ``objective``
        (:func:`objective` of ``problem.objective`` for a feasible candidate, +inf otherwise).
        Deterministic: the same arguments give the same dict.
    """
    out: dict[str, Any] = {"candidate": dict(cand), "feasible": False, "reasons": [],
                           "stage": "design", "objective": math.inf}
    try:
        des = design_candidate(cand, problem)
    except GpcdriveError as e:  # settings the design rejects; anything else is a bug
        out["reasons"] = ["invalid_settings"]
        out["error"] = str(e)
        out["violation"] = 1e6
        return out
    return judge(out, analyse_design(des, problem), problem,
                 lambda: simulate_design(des, problem,
                                         prefilter_hz=float(cand.get("prefilter_hz", 0.0))))


def judge(out: dict[str, Any], fig: dict[str, Any], problem: TuneProblem,
          run_simulations: Callable[[], dict[str, Any]]) -> dict[str, Any]:
    """Complete the record ``out`` of a designed candidate (GPC or PI) the same way: its
    analysis figures ``fig``, then, if they meet the spec and the problem simulates, the
    figures of ``run_simulations()``; the reasons, violation, feasibility and objective.

    Parameters
    ----------
    out : dict
        The candidate's record so far (updated in place and returned).
    fig : dict
        Its worst-case analysis figures (:func:`analyse_design`).
    problem : TuneProblem
        The spec, objective and whether to simulate.
    run_simulations : callable
        Runs the candidate's simulations; returns their worst-case figures.

    Returns
    -------
    dict
        ``out``, with the keys of :func:`evaluate`.
    """
    out.update(fig)
    out["stage"] = "analysis"
    reasons = problem.spec.analysis_violations(fig)
    if not reasons and problem.simulate:
        sim = run_simulations()
        out.update(sim)
        out["stage"] = "simulation"
        reasons = problem.spec.simulation_violations(sim)
    out["reasons"] = reasons
    out["violation"] = violation(out, problem.spec)
    out["feasible"] = not reasons
    if out["feasible"]:
        out["objective"] = objective(out, problem.objective) if problem.simulate else 0.0
    return out


OBJECTIVES: dict[str, tuple[str, float]] = {
    "settling_time_s": ("settling_time_s", 1.0),
    "peak_shaft_torque_Nm": ("peak_shaft_torque_Nm", 1.0),
    "S_un_peak_db": ("S_un_peak_db", 1.0),
    "max_pole_magnitude_over_set": ("max_pole_magnitude_over_set", 1.0),
    "damping": ("min_damping_all_modes_over_set", -1.0),
}
"""Selectable objectives (``tune.objective``): name → (figure, sign); all are minimised, so
``"damping"`` maximises the worst damping of every oscillatory pair."""

TIE_BREAK = 1e-6
"""Weight of the tie-breaking figure (S_un peak in dB; for the S_un objective the settling
time in ms): far below one sample (333 µs at 3 kHz) of the settling time for any realistic
peak, so it only breaks ties of the (sample-quantised) settling time."""


def objective(fig: dict[str, Any], name: str = "settling_time_s") -> float:
    """Minimised objective of a feasible candidate (worst case over the set and both steps):
    by default the worst 2 % settling time (s); ties broken by the lower worst S_un peak."""
    key, sign = OBJECTIVES[name]
    tie = 1e3 * float(fig["settling_time_s"]) if key == "S_un_peak_db" \
        else float(fig["S_un_peak_db"])
    return sign * float(fig[key]) + TIE_BREAK * tie



def verify(cand: dict[str, float | int] | None, problem: TuneProblem, ratio_points: int = 11,
           keep_results: bool = False) -> dict[str, Any]:
    """Re-verify a candidate on a denser ratio grid: analysis AND simulation of every plant.

    Unlike :func:`evaluate` nothing is skipped: the time simulations run even when the
    analysis fails (the report shows them), and the sensitivity peaks are refined between
    grid points. ``ratio_points`` is the J_load ratio grid of the verification (the search
    may use a coarser one, so this also checks between its points). ``cand = None`` verifies
    the PI baseline of ``[pi]`` (its RST form for the analysis, its kernel for the runs).

    Returns the figures of :func:`analyse_design` and :func:`simulate_design`, ``reasons``
    (every violated bound), ``meets_spec``, and with ``keep_results`` the simulation results
    and ``design`` (the :class:`GPCDesign`, None for PI).
    """
    dense = problem.with_ratio_points(ratio_points)
    des = None if cand is None else design_candidate(cand, dense)
    out: dict[str, Any] = {"candidate": None if cand is None else dict(cand)}
    out.update(analyse_design(pi_baseline_rst(dense) if des is None else des, dense,
                              refine_peaks=True))
    out.update(simulate_design(des, dense, keep_results=keep_results,
                               prefilter_hz=0.0 if cand is None
                               else float(cand.get("prefilter_hz", 0.0))))
    reasons = (dense.spec.analysis_violations(out) + dense.spec.simulation_violations(out))
    out["reasons"] = reasons
    out["meets_spec"] = not reasons
    if keep_results:
        out["design"] = des
    return out


def comparison_runs(problem: TuneProblem, cands: dict[str, dict[str, float | int] | None],
                    ratio_points: int = 11) -> dict[str, dict[str, Any]]:
    """:func:`verify` with the simulation results kept, for several controllers on the same
    plants (``cands``: name → candidate, or ``None`` for the PI baseline) — for the report."""
    return {name: verify(c, problem, ratio_points, keep_results=True)
            for name, c in cands.items()}
