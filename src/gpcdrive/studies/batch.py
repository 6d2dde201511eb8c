"""Batch runs: many scenarios (a grid of config overrides), one table of metrics, any executor.

The unit of work is :func:`scenario_metrics` (the base configuration as a dict and one
``{"section.key": value}`` override dict → one row). Scenarios are run in chunks by
:func:`gpcdrive.exec.run_study` on a local process pool or a Dask cluster
(:func:`gpcdrive.exec.make_executor`); a grid is never expanded in memory: chunk ``[a, b)``
computes its grid points from the grid spec by index (:func:`grid_point`), so a 10⁶-point
sweep costs memory only for the chunks in flight, and with a store on disk
(:class:`~gpcdrive.exec.ChunkStore`) it streams and resumes.

Per-scenario set-up is kept small: the base configuration is validated once and each
scenario only its changed keys (:func:`gpcdrive.config.validate_overrides`); GPC designs are
cached per process, keyed by everything a design depends on (plant parameters, sampling, dead
time, ``[gpc]``), so a grid over plant nonlinearities, J_load ratio, sensors or the
controller's limits designs once per worker.
"""

from __future__ import annotations

import itertools
import json
import math
import threading
from collections import OrderedDict
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

from gpcdrive.batchrun import batch_metrics
from gpcdrive.config import SCHEMA, Config, check_value, validate_overrides
from gpcdrive.design.gpc import GPCDesign
from gpcdrive.errors import ConfigError
from gpcdrive.exec import Executor, LocalExecutor, Study, StudyRun, auto_chunk_size, run_study
from gpcdrive.exec.chunked import ChunkStore

DESIGN_CACHE_SIZE = 256
_designs: OrderedDict[str, GPCDesign] = OrderedDict()
_designs_lock = threading.Lock()

SUMMARY_KEYS = ("overshoot_pct", "settling_time_s", "rise_time_s", "peak_shaft_torque_Nm",
                "peak_current_A", "iae", "final_speed_error", "stable",
                "run_peak_shaft_torque_Nm", "run_peak_current_A", "run_iae",
                # worst over all steps and the run verdict (analysis.metrics, analysis.verdict);
                # the un-prefixed step figures above are the first step's
                "worst_overshoot_pct", "worst_settling_time_s", "worst_settling_text",
                "worst_rise_time_s", "worst_peak_shaft_torque_Nm", "worst_peak_current_A",
                "worst_final_speed_error", "simulation_stable", "linear_stable",
                "stability_reason")

SUMMARY_KINDS = {"stable": "bool", "simulation_stable": "bool", "linear_stable": "bool",
                 "worst_settling_text": "str", "stability_reason": "str"}
"""Column kinds (:data:`gpcdrive.exec.parquet.KINDS`) of the :data:`SUMMARY_KEYS` that are not
floats."""


def row_columns(keys: Sequence[str]) -> list[tuple[str, str]]:
    """``(column, kind)`` of a sweep's rows: the grid keys (kinds from their fields), then
    :data:`SUMMARY_KEYS` and ``max_pole_magnitude`` (the columns of ``sweep.csv``).

    Examples
    --------
    >>> row_columns(["gpc.Np"])[:2]
    [('gpc.Np', 'int'), ('overshoot_pct', 'float')]
    """
    from gpcdrive.exec.parquet import schema_kind  # noqa: PLC0415

    cols = []
    for k in keys:
        sec, _, key = str(k).partition(".")
        f = SCHEMA.get(sec, {}).get(key)
        cols.append((str(k), schema_kind(f.kind) if f is not None else "json"))
    cols += [(k, SUMMARY_KINDS.get(k, "float")) for k in SUMMARY_KEYS]
    return [*cols, ("max_pole_magnitude", "float")]


SETUP_S = 2e-4
"""Estimated set-up + verdict + metrics time of one scenario (s), for the automatic chunk
size (measured: 0.1-0.2 ms per 1 s two-mass scenario in a sweep or a Monte-Carlo chunk,
``benchmarks/bench_exec.py``: ``(1 - kernel share) × kernel time``)."""

SUBSTEP_S = 2.6e-8
"""Estimated time of one RK4 sub-step of the two-mass kernel (s): 3.8e6 control steps/s
with 10 sub-steps (``benchmarks/bench_exec.py``); the FOC drive ×20."""


def grid(spec: Mapping[str, Sequence[Any]]) -> list[dict[str, Any]]:
    """Cartesian product of ``{"section.key": [v1, v2, ...], ...}`` as override dicts."""
    check_grid(spec)
    keys = list(spec)
    return [dict(zip(keys, combo, strict=True))
            for combo in itertools.product(*(spec[k] for k in keys))]


def check_grid(spec: Mapping[str, Sequence[Any]]) -> int:
    """Check a grid spec (every key a non-empty list); returns its number of points."""
    n = 1
    for k in spec:
        if not isinstance(spec[k], list | tuple) or len(spec[k]) == 0:
            raise ConfigError(f"--grid {k}: allowed a non-empty list of values")
        n *= len(spec[k])
    return n


def grid_point(spec: Mapping[str, Sequence[Any]], i: int) -> dict[str, Any]:
    """Point ``i`` of :func:`grid` (same order: the last key varies fastest), without
    building the grid.

    Examples
    --------
    >>> grid_point({"a": [1, 2], "b": [10, 20, 30]}, 4)
    {'a': 2, 'b': 20}
    """
    keys = list(spec)
    out: dict[str, Any] = {}
    for k in reversed(keys):
        i, r = divmod(i, len(spec[k]))
        out[k] = spec[k][r]
    return {k: out[k] for k in keys}


def scenario_config(base_data: Mapping[str, Any], overrides: Mapping[str, Any]) -> Config:
    """The validated config of one scenario (raises ConfigError naming the key).

    ``base_data`` must be a validated document (``Config.data``); only the overridden keys
    and the cross-field rules are checked again.
    """
    for k in overrides:
        if not isinstance(k, str) or k.count(".") != 1:
            raise ConfigError(f"override {k!r} is invalid: allowed the form section.key")
    return Config(validate_overrides(base_data, overrides))


def _design_key(c: Config) -> str:
    """Everything a design depends on, as text (``repr``: floats round-trip exactly, so two
    keys are equal only for equal values; cheaper than ``json.dumps``)."""
    p = c["plant"]
    return repr(([p[k] for k in ("J_drive", "J_load", "c_T", "d_T", "k_T")],
                 c["control"]["fs"], c["control"]["dead_time"], sorted(c["gpc"].items())))


def _cached(cache: OrderedDict[str, Any], key: str, build: Callable[[], Any]) -> Any:
    """``cache[key]``, built by ``build()`` on a miss; least recently used entries beyond
    :data:`DESIGN_CACHE_SIZE` dropped (thread-safe: Dask runs tasks in threads)."""
    with _designs_lock:
        hit = cache.get(key)
        if hit is not None:
            cache.move_to_end(key)
            return hit
    value = build()
    with _designs_lock:
        cache[key] = value
        while len(cache) > DESIGN_CACHE_SIZE:
            cache.popitem(last=False)
    return value


def cached_design(c: Config) -> GPCDesign:
    """``c.design()`` through the per-process cache (thread-safe: Dask runs tasks in threads)."""
    d: GPCDesign = _cached(_designs, _design_key(c), lambda: c.design(warn_unstable=False))
    return d


DESIGN_KEYS = frozenset({"plant.J_drive", "plant.J_load", "plant.c_T", "plant.d_T", "plant.k_T",
                         "control.fs", "control.dead_time", "sim.controller"})
"""Override keys that change a scenario's design (with every ``gpc.*`` key): the keys of
:func:`_design_key`, and the controller choice."""


def changes_design(keys: Iterable[str]) -> bool:
    """True if overriding ``keys`` can change the design :func:`cached_design` returns."""
    return any(k in DESIGN_KEYS or str(k).startswith("gpc.") for k in keys)


def chunk_design(base_data: Mapping[str, Any], keys: Iterable[str]) -> GPCDesign | None:
    """The design shared by every scenario of a chunk that overrides only ``keys``, or None
    (the keys change the design, or the controller is not the GPC): looked up once per chunk
    instead of once per scenario; the same object :func:`cached_design` returns for each."""
    if changes_design(keys) or base_data["sim"]["controller"] != "gpc":
        return None
    return cached_design(Config(dict(base_data)))


PASS_SIZE = 64
"""Scenarios set up, run and summarised per pass of :func:`gpcdrive.batchrun.batch_metrics`
(a task's scenarios go through it in groups of this size: the set-up of a group runs back to
back, its memory stays small)."""


def _row(overrides: Mapping[str, Any], m: Mapping[str, Any], keep_steps: bool
         ) -> dict[str, Any]:
    row: dict[str, Any] = dict(overrides)
    row.update({k: m[k] for k in SUMMARY_KEYS})
    if "max_pole_magnitude" in m:
        row["max_pole_magnitude"] = m["max_pole_magnitude"]
    if keep_steps:
        row["steps"] = m["steps"]
    return row


_pis: OrderedDict[str, Any] = OrderedDict()


def _pi_key(c: Config) -> str:
    """Everything :meth:`Config.pi_controller` depends on, as text (``repr``: exact)."""
    p, ctl, s = c["plant"], c["control"], c["sim"]
    bw = s["current_bandwidth_hz"] if s["current_loop"] == "first_order" else None
    return repr((sorted(c["pi"].items()), [p[k] for k in ("J_drive", "J_load", "c_T", "d_T",
                                                           "k_T")],
                 ctl["fs"], ctl["dead_time"], ctl["i_max"], s["current_loop"], bw))


def cached_pi(c: Config) -> Any:
    """``c.pi_controller()`` through a per-process cache (thread-safe), keyed by everything it
    depends on (``[pi]``, the nominal plant, sampling, dead time, current limit and loop):
    a batch of PI runs builds its controller once, and the caches keyed by the controller
    object (packed coefficients, the compiled linear verdict) apply to every run. The
    simulation reads a controller's gains and filters, never its running state.

    Examples
    --------
    >>> import gpcdrive.config as cfg
    >>> c = cfg.load(overrides=["sim.controller='pi'"])
    >>> cached_pi(c) is cached_pi(c.with_overrides({"sim.seed": 3}))
    True
    """
    return _cached(_pis, _pi_key(c), c.pi_controller)


def _with_design(c: Config, design: GPCDesign | None) -> tuple[Config, Any]:
    """A run of :func:`gpcdrive.batchrun.batch_metrics`: the configuration and its controller
    (the GPC design, or for ``sim.controller = "pi"`` on the two-mass drive the cached PI)."""
    if c["sim"]["controller"] != "gpc":
        return c, cached_pi(c) if c["sim"]["drive"] != "foc" else None
    return c, cached_design(c) if design is None else design


def scenario_metrics(base_data: Mapping[str, Any], overrides: Mapping[str, Any],
                     keep_steps: bool = True, *,
                     design: GPCDesign | None = None) -> dict[str, Any]:
    """Simulate one scenario; returns its overrides and metrics (one table row).

    Keys: the override keys (``"section.key"``), then :data:`SUMMARY_KEYS` (first step at
    top level, ``stable`` for the whole run), ``max_pole_magnitude`` of the simulated loop's
    linear part when the run reports it, and, with ``keep_steps``, ``steps``. ``design``:
    the scenario's GPC design if known (:func:`chunk_design`), else :func:`cached_design`.
    """
    return scenario_rows(base_data, [overrides], keep_steps, design=design)[0]


def scenario_rows(base_data: Mapping[str, Any], overrides: Sequence[Mapping[str, Any]],
                  keep_steps: bool = True, *,
                  design: GPCDesign | None = None) -> list[dict[str, Any]]:
    """:func:`scenario_metrics` of every override dict, in order, run in passes of
    :data:`PASS_SIZE` through :func:`gpcdrive.batchrun.batch_metrics` (the same rows).

    Examples
    --------
    >>> import gpcdrive.config as cfg
    >>> base = cfg.load(overrides=["sim.t_end=0.02", "sim.steps=[[0.005, 41.0]]"])
    >>> rows = scenario_rows(base.data, [{"sim.seed": 1}, {"sim.seed": 2}], False)
    >>> [r["sim.seed"] for r in rows], rows[0] == scenario_metrics(base.data, {"sim.seed": 1},
    ...                                                            False)
    ([1, 2], True)
    """
    out: list[dict[str, Any]] = []
    for a in range(0, len(overrides), PASS_SIZE):
        part = overrides[a:a + PASS_SIZE]
        ms = batch_metrics([_with_design(scenario_config(base_data, o), design) for o in part])
        out.extend(_row(o, m, keep_steps) for o, m in zip(part, ms, strict=True))
    return out


def batch_task(payload: Mapping[str, Any], start: int, stop: int) -> list[dict[str, Any]]:
    """Rows of scenarios ``start .. stop-1`` of a sweep payload (one executor task).

    ``payload``: ``base`` (validated config dict), ``keep_steps`` and either ``grid`` (a grid
    spec, points by index) or ``overrides`` (the chunk's override dicts, from ``offset``).
    """
    base, keep = payload["base"], payload["keep_steps"]
    if "grid" in payload:
        d = chunk_design(base, payload["grid"])
        return scenario_rows(base, [grid_point(payload["grid"], i) for i in range(start, stop)],
                             keep, design=d)
    off = payload["offset"]
    chunk = [payload["overrides"][i - off] for i in range(start, stop)]
    d = chunk_design(base, {k for o in chunk for k in o})
    return scenario_rows(base, chunk, keep, design=d)


def _slice_overrides(payload: Mapping[str, Any], start: int, stop: int) -> dict[str, Any]:
    return {**payload, "overrides": payload["overrides"][start:stop], "offset": start}


def estimate_scenario_s(c: Config) -> float:
    """Rough single-core time of one run of ``c`` (s), for the automatic chunk size."""
    s = c["sim"]
    steps = math.floor(s["t_end"] * c["control"]["fs"]) + 1
    per = SUBSTEP_S * s["substeps"] * (20.0 if s["drive"] == "foc" else 1.0)
    return SETUP_S + steps * per


def warm_up(base: Config) -> None:
    """Compile (or load) the kernels in this process before a local pool forks its workers."""
    short = {"sim.t_end": 2 * base.Ts, "sim.steps": [[0.0, base["sim"]["w0"]]],
             "sim.load_steps": []}
    ratio = float(base["sim"]["J_load_ratio"])
    for ctl in ("gpc", "pi"):
        # two plants: the second one's linear verdict loads the compiled one (sim.linear)
        for r in (ratio, ratio * 1.0078125):
            try:
                scenario_metrics(base.data, {**short, "sim.controller": ctl,
                                             "sim.J_load_ratio": r})
            except (ConfigError, ValueError):
                pass  # the real runs will report it


def precheck_values(base: Config, spec: Mapping[str, Sequence[Any]]) -> None:
    """Fail fast on bad input: every value of every key checked against its field."""
    for k, vals in spec.items():
        sec, _, key = str(k).partition(".")
        if sec not in SCHEMA or key not in SCHEMA[sec]:
            scenario_config(base.data, {k: vals[0]})  # raises the standard unknown-key error
        for v in vals:
            check_value(str(k), v, SCHEMA[sec][key])


def precheck(base: Config, scen: list[dict[str, Any]]) -> None:
    """Fail fast on bad input: every distinct (key, value) checked against its field, and the
    first and last scenario validated whole. (Each worker validates its scenario again, so a
    bad combination still raises ConfigError, from the executor.)"""
    seen: set[str] = set()
    for o in scen:
        for k, v in o.items():
            tag = json.dumps([k, v], sort_keys=True, default=str)
            if tag in seen:
                continue
            seen.add(tag)
            sec, _, key = str(k).partition(".")
            if sec not in SCHEMA or key not in SCHEMA[sec]:
                scenario_config(base.data, {k: v})  # raises the standard unknown-key error
            check_value(str(k), v, SCHEMA[sec][key])
    for o in scen[:1] + scen[-1:]:
        scenario_config(base.data, o)


def sweep_study(base: Config, spec: Mapping[str, Sequence[Any]], keep_steps: bool = False,
                chunk_size: int | None = None) -> Study:
    """The :class:`~gpcdrive.exec.Study` of a grid sweep (checked, not run).

    Parameters
    ----------
    base : Config
        The common configuration.
    spec : dict
        Grid spec ``{"section.key": [values]}`` (see :func:`grid`).
    keep_steps : bool
        Keep the per-step metric lists in the rows.
    chunk_size : int, optional
        Scenarios per task (default :func:`~gpcdrive.exec.auto_chunk_size`).
    """
    n = check_grid(spec)
    precheck_values(base, spec)
    for i in {0, n - 1}:
        scenario_config(base.data, grid_point(spec, i))
    est = max(estimate_scenario_s(scenario_config(base.data, grid_point(spec, i)))
              for i in {0, n - 1})
    cs = auto_chunk_size(n, est) if chunk_size is None else int(chunk_size)
    payload = {"base": base.data, "grid": {k: list(v) for k, v in spec.items()},
               "keep_steps": bool(keep_steps)}
    return Study("sweep", batch_task, payload, n, cs)


def run_sweep(base: Config, spec: Mapping[str, Sequence[Any]], executor: Executor,
              store_dir: str | None = None, keep_steps: bool = False,
              chunk_size: int | None = None, progress: bool = False,
              resume: bool = True) -> StudyRun:
    """Run a grid sweep on ``executor``; rows streamed to ``store_dir`` if given.

    Returns
    -------
    StudyRun
        ``.rows()`` in grid order; ``.chunk_log()`` says which worker ran what.

    Examples
    --------
    >>> import gpcdrive.config as cfg
    >>> base = cfg.load(overrides=["sim.t_end=0.02", "sim.steps=[[0.005, 41.0]]"])
    >>> run = run_sweep(base, {"gpc.Np": [300, 600]}, LocalExecutor(1))
    >>> [r["gpc.Np"] for r in run.rows()]
    [300, 600]
    """
    st = sweep_study(base, spec, keep_steps, chunk_size)
    store = ChunkStore(store_dir, st, resume=resume) if store_dir is not None else None
    if isinstance(executor, LocalExecutor) and executor.n_workers > 1:
        warm_up(base)
    return run_study(st, executor, store=store, progress=progress)


def run_batch(base: Config, overrides: Iterable[Mapping[str, Any]],
              workers: int | None = None, progress: bool = True,
              keep_steps: bool = True, executor: Executor | None = None,
              chunk_size: int | None = None) -> list[dict[str, Any]]:
    """Metrics of every scenario ``base + overrides[i]``, in order (one dict per scenario).

    Parameters
    ----------
    base : Config
        The common configuration.
    overrides : iterable of dict
        ``{"section.key": value}`` per scenario (e.g. from :func:`grid`).
    workers : int, optional
        Local worker processes (default: all cores); 1 runs in this process. Ignored when
        ``executor`` is given.
    progress : bool
        tqdm progress bar on stderr.
    keep_steps : bool
        Keep the per-step metric lists (``steps``) in the rows.
    executor : Executor, optional
        Where to run (e.g. :func:`gpcdrive.exec.make_executor` with a Dask scheduler).
    chunk_size : int, optional
        Scenarios per task (default automatic).
    """
    scen = [dict(o) for o in overrides]
    precheck(base, scen)
    est = max((estimate_scenario_s(scenario_config(base.data, o)) for o in scen[:1]),
              default=SETUP_S)
    cs = auto_chunk_size(len(scen), est) if chunk_size is None else int(chunk_size)
    st = Study("batch", batch_task, {"base": base.data, "overrides": scen,
                                     "keep_steps": bool(keep_steps)}, len(scen), cs,
               slicer=_slice_overrides)
    own = executor is None
    ex: Executor = LocalExecutor(min(LocalExecutor(workers).n_workers, max(1, len(scen)))) \
        if executor is None else executor
    try:
        if isinstance(ex, LocalExecutor) and ex.n_workers > 1:
            warm_up(base)
        run = run_study(st, ex, progress=progress)
        return list(run.rows())
    finally:
        if own:
            ex.close()
