"""Monte-Carlo robustness: N drives with scattered parameters, one fixed controller.

Scenario ``i`` draws its plant from the distributions of ``[montecarlo]`` with the generator
``numpy.random.default_rng([seed, i])`` — so its draw depends only on (seed, i), never on the
chunk or the worker that ran it — and simulates the configured ``[sim]`` run with the
controller designed for the *nominal* plant (the GPC of ``[gpc]``, e.g. a tuned design loaded
with ``--config tuned.toml``, or the PI of ``[pi]`` with its nominal gains). Drawn per scenario:

* ``J_load_ratio`` (× ``sim.J_load_ratio``), ``c_T_ratio``, ``d_T_ratio``: real / nominal;
* ``extra_dead_time``: real dead time = ``control.dead_time`` + k samples;
* ``backlash_deg``, ``friction_coulomb_Nm`` and ``friction_viscous_Nms`` (each side);
* ``noise_std_rad_s`` on the measured speed, with its own noise seed.

Each distribution is ``[lo, hi]`` (uniform) or one number (fixed). A scenario *fails* when it
is not stable — the run verdict of :meth:`SimulationResult.metrics`, the conjunction of the
closed-loop poles of the simulated loop's linear part and the simulation's evidence (see
:mod:`gpcdrive.analysis.verdict`) — or violates a bound of the tuner's spec (``[tune]``:
overshoot, settling time, peak shaft torque, peak current; worst over the steps).
:class:`MonteCarloSummary` turns the rows into probabilities with 95 % Wilson intervals, worst
cases, a first-order influence index of every parameter on failure and histogram data.
"""

from __future__ import annotations

import math
from array import array
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from gpcdrive.batchrun import batch_metrics, objects_metrics
from gpcdrive.config import Config, apply_overrides
from gpcdrive.cost import check_simulation
from gpcdrive.errors import ConfigError
from gpcdrive.exec import Study, auto_chunk_size
from gpcdrive.plant.nonlinear import NonlinearTwoMass
from gpcdrive.sim.scenario import Scenario
from gpcdrive.studies.batch import (
    PASS_SIZE,
    cached_design,
    estimate_scenario_s,
    scenario_config,
)

CONTINUOUS = ("J_load_ratio", "c_T_ratio", "d_T_ratio", "backlash_deg", "friction_coulomb_Nm",
              "friction_viscous_Nms", "noise_std_rad_s")
"""Parameters drawn from [lo, hi] uniform (the ``[montecarlo]`` keys of the same name)."""

PARAMS = (*CONTINUOUS, "extra_dead_time")
"""Every drawn parameter (columns of the rows)."""

VIOLATIONS = ("unstable", "overshoot", "settling", "shaft_torque", "current")
"""Failure kinds: the verdict, then the spec bounds of ``[tune]``."""

METRICS = ("max_pole_magnitude", "overshoot_pct", "settling_time_s", "peak_shaft_torque_Nm",
           "peak_current_A")
"""Figures of every row (worst over the steps)."""

ROW_COLUMNS = (("index", "int"), *((k, "float") for k in CONTINUOUS),
               ("extra_dead_time", "int"), ("noise_seed", "int"), ("stable", "bool"),
               *((k, "float") for k in METRICS), ("violations", "strs"))
"""``(column, kind)`` of a Monte-Carlo's rows (the columns of ``results.csv``; kinds of
:data:`gpcdrive.exec.parquet.KINDS`)."""

Z95 = 1.959963984540054
"""Two-sided 95 % normal quantile (scipy.stats.norm.ppf(0.975))."""

INFLUENCE_BINS = 10
MAP_BINS = 16
HIST_BINS = 24
WORST_N = 5


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion k/n.

    Examples
    --------
    >>> [round(x, 4) for x in wilson_interval(0, 100)]
    [0.0, 0.037]
    """
    if n <= 0:
        return 0.0, 1.0
    p = k / n
    den = 1.0 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    # exact ends for k = 0 and k = n (the formula gives them up to rounding)
    lo = 0.0 if k == 0 else max(0.0, mid - half)
    hi = 1.0 if k == n else min(1.0, mid + half)
    return lo, hi


def distributions(mc: Mapping[str, Any]) -> dict[str, tuple[float, float]]:
    """``{param: (lo, hi)}`` of ``[montecarlo]`` (a number means lo = hi); errors name the key.

    ``extra_dead_time`` is ``(0, extra_dead_time_max)`` (integers, uniform).
    """
    out: dict[str, tuple[float, float]] = {}
    for k in CONTINUOUS:
        v = mc[k]
        vals = [float(x) for x in (v if isinstance(v, list) else [v, v])]
        if len(vals) != 2 or vals[0] > vals[1]:
            raise ConfigError(f"montecarlo.{k} = {v!r} is invalid: allowed [lo, hi] with lo "
                              f"<= hi, or one number")
        out[k] = (vals[0], vals[1])
    out["extra_dead_time"] = (0.0, float(mc["extra_dead_time_max"]))
    return out


def draw(dist: Mapping[str, tuple[float, float]], seed: int, i: int) -> dict[str, Any]:
    """The parameters of scenario ``i`` (and its ``noise_seed``), from ``(seed, i)`` alone.

    Examples
    --------
    >>> d = distributions({"J_load_ratio": [0.5, 1.5], "c_T_ratio": 1.0, "d_T_ratio": 1.0,
    ...     "backlash_deg": 0.0, "friction_coulomb_Nm": 0.0, "friction_viscous_Nms": 0.0,
    ...     "noise_std_rad_s": 0.0, "extra_dead_time_max": 2})
    >>> draw(d, 0, 7) == draw(d, 0, 7), 0.5 <= draw(d, 0, 7)["J_load_ratio"] <= 1.5
    (True, True)
    """
    rng = np.random.default_rng([int(seed), int(i)])
    u = rng.random(len(CONTINUOUS) + 1)
    out: dict[str, Any] = {}
    for j, k in enumerate(CONTINUOUS):
        lo, hi = dist[k]
        out[k] = float(lo + (hi - lo) * u[j])
    k_max = int(dist["extra_dead_time"][1])
    out["extra_dead_time"] = min(k_max, int(u[-1] * (k_max + 1)))
    out["noise_seed"] = int(rng.integers(0, 2**32))
    return out


def scenario_overrides(base: Mapping[str, Any], p: Mapping[str, Any]) -> dict[str, Any]:
    """Config overrides of one drawn plant ``p`` on the nominal configuration ``base``."""
    pl, s = base["plant"], base["sim"]
    return {
        "sim.J_load_ratio": s["J_load_ratio"] * p["J_load_ratio"],
        "plant.c_T": pl["c_T"] * p["c_T_ratio"],
        "plant.d_T": pl["d_T"] * p["d_T_ratio"],
        "control.dead_time": base["control"]["dead_time"] + int(p["extra_dead_time"]),
        "plant.backlash_deg": p["backlash_deg"],
        "plant.friction_coulomb_drive_Nm": p["friction_coulomb_Nm"],
        "plant.friction_coulomb_load_Nm": p["friction_coulomb_Nm"],
        "plant.friction_viscous_drive_Nms": p["friction_viscous_Nms"],
        "plant.friction_viscous_load_Nms": p["friction_viscous_Nms"],
        "sim.noise_std_rad_s": p["noise_std_rad_s"],
        "sim.seed": p["noise_seed"],
    }


def _worst(steps: list[dict[str, Any]], key: str) -> float | None:
    vals = [s[key] for s in steps if s.get(key) is not None]
    return max(vals) if vals else None


def judge(m: Mapping[str, Any], spec: Mapping[str, Any]) -> dict[str, Any]:
    """Worst-case figures of one run's metrics and the list of its violations."""
    steps = [s for s in m["steps"] if s.get("w_to") != s.get("w_from")]
    unsettled = any(s.get("settling_time_s") is None for s in steps)
    out: dict[str, Any] = {
        "stable": bool(m["stable"]),
        "max_pole_magnitude": m.get("max_pole_magnitude"),
        "overshoot_pct": _worst(steps, "overshoot_pct"),
        "settling_time_s": None if unsettled else _worst(steps, "settling_time_s"),
        "peak_shaft_torque_Nm": m.get("run_peak_shaft_torque_Nm"),
        "peak_current_A": m.get("run_peak_current_A"),
    }
    v = []
    if not out["stable"]:
        v.append("unstable")
    if out["overshoot_pct"] is None or out["overshoot_pct"] > spec["overshoot_pct_max"]:
        v.append("overshoot")
    if unsettled or (out["settling_time_s"] or 0.0) > spec["settling_time_s_max"]:
        v.append("settling")
    for kind, key in (("shaft_torque", "peak_shaft_torque_Nm"), ("current", "peak_current_A")):
        lim, x = spec.get(f"{key}_max"), out[key]
        if lim is not None and (x is None or not x <= lim):
            v.append(kind)
    out["violations"] = v
    return out


def mc_task(payload: Mapping[str, Any], start: int, stop: int) -> list[dict[str, Any]]:
    """Rows of scenarios ``start .. stop-1`` (one executor task; pure and idempotent)."""
    base = payload["base"]
    dist = {k: tuple(v) for k, v in payload["dist"].items()}
    nominal = Config(base)
    design = cached_design(nominal) if base["sim"]["controller"] == "gpc" else None
    drawn = None if base["sim"]["drive"] == "foc" else DrawnRuns(nominal, design)
    rows: list[dict[str, Any]] = []
    for a in range(start, stop, PASS_SIZE):  # passes of objects_metrics (batchrun)
        idx = range(a, min(stop, a + PASS_SIZE))
        ps = [draw(dist, payload["seed"], i) for i in idx]
        if drawn is None:
            ms = batch_metrics([(scenario_config(base, scenario_overrides(base, p)), design)
                                for p in ps])
        else:
            ms = objects_metrics([drawn.run(p) for p in ps])
        rows.extend({"index": i, **p, **judge(m, payload["spec"])}
                    for i, p, m in zip(idx, ps, ms, strict=True))
    return rows


class DrawnRuns:
    """The two-mass runs of drawn plants as objects: ``run(p)`` is
    ``(c.mechanics(), c.controller(design), c.scenario())`` of the configuration
    ``c = scenario_config(base, scenario_overrides(base, p))`` — the same numbers, with the
    drawn values set without checking them again (the study checked the corners of the
    distributions' box as whole configurations; each drawn value lies inside it, and the
    mechanics check their own fields) and one controller object for every drawn plant (its
    caches, e.g. the compiled linear verdict, apply).

    Parameters
    ----------
    nominal : Config
        The nominal configuration (two-mass drive).
    design : GPCDesign or None
        Its GPC design (None for the PI).

    Examples
    --------
    >>> import gpcdrive.config as cfg
    >>> c = cfg.load(overrides=["sim.t_end=0.05", "sim.steps=[[0.01, 41.0]]"])
    >>> d = distributions(c["montecarlo"])
    >>> p = draw(d, 0, 3)
    >>> mech, ctl, sc = DrawnRuns(c, c.design(warn_unstable=False)).run(p)
    >>> c2 = scenario_config(c.data, scenario_overrides(c.data, p))
    >>> mech == c2.mechanics(), sc == c2.scenario()
    (True, True)
    """

    def __init__(self, nominal: Config, design: Any) -> None:
        check_simulation(nominal)  # the drawn keys do not change the run's cost
        self.base = nominal.data
        self.controller = nominal.controller(design)

    def run(self, p: Mapping[str, Any]) -> tuple[NonlinearTwoMass, Any, Scenario]:
        """``(mechanics, controller, scenario)`` of the drawn parameters ``p``."""
        c = Config(apply_overrides(self.base, scenario_overrides(self.base, p)))
        return c.mechanics(), self.controller, c.scenario()


MAX_N = 10_000_000
"""Largest study (its summary columns take about 1 GB)."""

SPEC_KEYS = ("overshoot_pct_max", "settling_time_s_max", "peak_shaft_torque_Nm_max",
             "peak_current_A_max")


def montecarlo_study(config: Config, n: int | None = None, controller: str | None = None,
                     chunk_size: int | None = None) -> Study:
    """The :class:`~gpcdrive.exec.Study` of a Monte-Carlo run of ``config`` (checked).

    Parameters
    ----------
    config : Config
        Nominal configuration: plant, controller (``[gpc]`` or ``[pi]``), run ``[sim]``,
        distributions ``[montecarlo]``, spec ``[tune]``.
    n : int, optional
        Scenarios (default ``montecarlo.n``).
    controller : {"gpc", "pi"}, optional
        Default ``sim.controller``.
    chunk_size : int, optional
        Scenarios per task (default automatic).

    Examples
    --------
    >>> import gpcdrive.config as cfg
    >>> st = montecarlo_study(cfg.load(), n=10)
    >>> st.n, st.name
    (10, 'montecarlo')
    """
    mc = config["montecarlo"]
    n = mc["n"] if n is None else int(n)
    if not 1 <= n <= MAX_N:
        raise ConfigError(f"--n = {n} is invalid: allowed an integer 1 .. {MAX_N} (the summary "
                          f"keeps 13 numbers per scenario in memory)")
    ctl = controller or config["sim"]["controller"]
    if ctl not in ("gpc", "pi"):
        raise ConfigError(f"--controller = {ctl!r} is invalid: allowed one of 'gpc', 'pi'")
    over: dict[str, Any] = {"sim.controller": ctl}
    if ctl == "pi":  # the PI keeps its nominal gains on every drawn plant
        kp, ki = config.with_overrides(over).pi_gains()
        over.update({"pi.tuning": "explicit", "pi.kp": kp, "pi.ki": ki})
    nominal = config.with_overrides(over)
    dist = distributions(mc)
    # every corner of the box must be a valid scenario (RK4 step, holding current, ...)
    for corner in (0, 1):
        p = {k: v[corner] for k, v in dist.items()}
        p["noise_seed"] = 0
        c = scenario_config(nominal.data, scenario_overrides(nominal.data, p))
        c.with_overrides({"sim.t_end": 2 * c.Ts, "sim.steps": [[0.0, c["sim"]["w0"]]],
                          "sim.load_steps": []}).simulate(
            cached_design(nominal) if ctl == "gpc" else None)
    if chunk_size is None:
        chunk_size = auto_chunk_size(n, estimate_scenario_s(nominal))
    payload = {"base": nominal.data, "dist": {k: list(v) for k, v in dist.items()},
               "seed": mc["seed"], "spec": {k: config["tune"][k] for k in SPEC_KEYS}}
    return Study("montecarlo", mc_task, payload, n, int(chunk_size))


class MonteCarloSummary:
    """Probabilities, intervals, worst cases, influence and histogram data of the rows.

    Rows are read once, in order (from disk: the rows themselves are not kept; per scenario
    the drawn parameters, the figures and the failure flags are, as float arrays).

    Parameters
    ----------
    dist : dict
        ``{param: (lo, hi)}`` of :func:`distributions` (fixes the bins).

    Examples
    --------
    >>> s = MonteCarloSummary({k: (0.0, 1.0) for k in PARAMS})
    >>> s.add_all([{"index": 0, **{k: 0.5 for k in PARAMS}, "stable": True,
    ...             "violations": [], **{k: 0.1 for k in METRICS}}])
    >>> s.result()["probabilities"]["any_failure"]["count"]
    0
    """

    def __init__(self, dist: Mapping[str, tuple[float, float]]) -> None:
        self.dist = {k: (float(v[0]), float(v[1])) for k, v in dist.items()}
        # compact columns: 8 bytes per number (a 10^6 study: about 100 MB)
        self.params: dict[str, array] = {k: array("d") for k in PARAMS}
        self.metrics: dict[str, array] = {k: array("d") for k in METRICS}
        self.flags: dict[str, array] = {k: array("b") for k in VIOLATIONS}
        self.index = array("q")

    def add_all(self, rows: Iterable[Mapping[str, Any]]) -> None:
        """Accumulate rows."""
        for r in rows:
            self.index.append(int(r["index"]))
            for k in PARAMS:
                self.params[k].append(float(r[k]))
            for k in METRICS:
                v = r.get(k)
                self.metrics[k].append(math.nan if v is None else float(v))
            vs = set(r["violations"])
            for k in VIOLATIONS:
                self.flags[k].append(k in vs)  # array('b') stores the bool as 0/1

    def arrays(self) -> dict[str, np.ndarray]:
        """Columns as arrays: parameters, figures, ``fail_<kind>`` and ``fail``."""
        out: dict[str, np.ndarray] = {
            k: np.frombuffer(v, np.float64) if len(v) else np.zeros(0)
               for k, v in {**self.params, **self.metrics}.items()}
        for k, v in self.flags.items():
            out[f"fail_{k}"] = np.asarray(v, bool)
        out["fail"] = np.zeros(len(self.index), bool)
        for k in VIOLATIONS:
            out["fail"] |= out[f"fail_{k}"]
        out["index"] = np.asarray(self.index, np.int64)
        return out

    def influence(self, a: Mapping[str, np.ndarray], target: str = "fail") -> dict[str, float]:
        """First-order index of every parameter on a failure indicator (``a[target]``): the
        share of its variance explained by the parameter's bin (``INFLUENCE_BINS`` equal bins
        of the range; one bin per dead-time value): ``Σ_b n_b (p_b - p)² / (n p (1 - p))``
        (0 for a fixed parameter or when every scenario, or none, fails)."""
        fail = a[target].astype(float)
        n = fail.size
        p = float(fail.mean()) if n else 0.0
        out = {}
        for k in PARAMS:
            lo, hi = self.dist[k]
            if n == 0 or p in (0.0, 1.0) or hi <= lo:
                out[k] = 0.0
                continue
            bins = int(hi - lo) + 1 if k == "extra_dead_time" else INFLUENCE_BINS
            b = np.clip(((a[k] - lo) / (hi - lo) * bins).astype(int), 0, bins - 1) \
                if k != "extra_dead_time" else np.clip((a[k] - lo).astype(int), 0, bins - 1)
            nb = np.bincount(b, minlength=bins).astype(float)
            fb = np.bincount(b, weights=fail, minlength=bins)
            m = nb > 0
            out[k] = float(np.sum(nb[m] * (fb[m] / nb[m] - p) ** 2) / (n * p * (1 - p)))
        return out

    def result(self, top: int = WORST_N) -> dict[str, Any]:
        """The summary dict (the ``montecarlo --json`` object without run information)."""
        a = self.arrays()
        n = int(a["fail"].size)
        probs = {}
        for k in (*VIOLATIONS, "any_failure"):
            f = a["fail"] if k == "any_failure" else a[f"fail_{k}"]
            c = int(f.sum())
            lo, hi = wilson_interval(c, n)
            probs[k] = {"count": c, "p": c / n if n else 0.0, "ci95": [lo, hi]}
        worst = {}
        for k in METRICS:
            v = np.where(np.isnan(a[k]), np.inf, a[k])  # not settled / no value: worst
            order = np.lexsort((a["index"], -v))[:top]
            worst[k] = [{"index": int(a["index"][j]), k: _num(a[k][j]),
                         **{p: _num(a[p][j]) for p in PARAMS}} for j in order]
        target = map_target(a)
        infl = self.influence(a, "fail" if target == "any_failure" else f"fail_{target}")
        ranked = sorted(PARAMS, key=lambda k: (-infl[k], PARAMS.index(k)))
        return {"n": n, "probabilities": probs, "worst_cases": worst, "influence": infl,
                "influence_target": target, "most_influential": ranked[:2],
                "distributions": {k: list(v) for k, v in self.dist.items()},
                "confidence_level": 0.95, "interval": "wilson"}


def map_target(a: Mapping[str, np.ndarray]) -> str:
    """The failure kind the influence ranking and the failure map describe: ``any_failure``
    unless every scenario (or none) fails, then the first kind of :data:`VIOLATIONS` that
    some but not all scenarios show (``any_failure`` if none does)."""
    for k in ("any_failure", *VIOLATIONS):
        f = a["fail"] if k == "any_failure" else a[f"fail_{k}"]
        if 0 < int(f.sum()) < f.size:
            return k
    return "any_failure"


def _num(x: float) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None
