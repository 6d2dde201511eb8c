"""Batch runs: many scenarios (a grid of config overrides) in parallel, one table of metrics.

The unit of work is :func:`scenario_metrics`, a plain top-level function of picklable
arguments (the base configuration as a dict and one ``{"section.key": value}`` override dict),
so any executor can run it; :func:`run_batch` uses a process pool over the cores (fork, the
numba kernels compiled once in the parent) with a tqdm progress bar on stderr.

GPC designs are cached per process, keyed by everything a design depends on (plant
parameters, sampling, dead time, ``[gpc]``), so a grid over plant nonlinearities, J_load ratio,
sensors or the controller's limits designs once.
"""

from __future__ import annotations

import itertools
import json
import multiprocessing as mp
import os
from collections import OrderedDict
from collections.abc import Iterable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from functools import partial
from typing import Any

from tqdm import tqdm

from gpcdrive.config import SCHEMA, Config, check_value, merge, validate
from gpcdrive.design.gpc import GPCDesign
from gpcdrive.errors import ConfigError
from gpcdrive.sim.simulate import simulate

DESIGN_CACHE_SIZE = 256
_designs: OrderedDict[str, GPCDesign] = OrderedDict()

SUMMARY_KEYS = ("overshoot_pct", "settling_time_s", "rise_time_s", "peak_shaft_torque_Nm",
                "peak_current_A", "iae", "final_speed_error", "stable",
                "run_peak_shaft_torque_Nm", "run_peak_current_A", "run_iae")


def grid(spec: Mapping[str, Sequence[Any]]) -> list[dict[str, Any]]:
    """Cartesian product of ``{"section.key": [v1, v2, ...], ...}`` as override dicts."""
    keys = list(spec)
    for k in keys:
        if not isinstance(spec[k], list | tuple) or len(spec[k]) == 0:
            raise ConfigError(f"--grid {k}: allowed a non-empty list of values")
    return [dict(zip(keys, combo, strict=True))
            for combo in itertools.product(*(spec[k] for k in keys))]


def scenario_config(base_data: Mapping[str, Any], overrides: Mapping[str, Any]) -> Config:
    """The validated config of one scenario (raises ConfigError naming the key)."""
    items = []
    for k, v in overrides.items():
        if not isinstance(k, str) or k.count(".") != 1:
            raise ConfigError(f"override {k!r} is invalid: allowed the form section.key")
        sec, key = k.split(".")
        items.append((sec, key, v))
    return Config(validate(merge(base_data, items)))


def _design_key(c: Config) -> str:
    p = c["plant"]
    return json.dumps([[p[k] for k in ("J_drive", "J_load", "c_T", "d_T", "k_T")],
                       c["control"]["fs"], c["control"]["dead_time"], c["gpc"]],
                      sort_keys=True)


def cached_design(c: Config) -> GPCDesign:
    """``c.design()`` through the per-process cache."""
    key = _design_key(c)
    d = _designs.get(key)
    if d is None:
        d = c.design(warn_unstable=False)
        _designs[key] = d
        if len(_designs) > DESIGN_CACHE_SIZE:
            _designs.popitem(last=False)
    else:
        _designs.move_to_end(key)
    return d


def scenario_metrics(base_data: Mapping[str, Any], overrides: Mapping[str, Any],
                     keep_steps: bool = True) -> dict[str, Any]:
    """Simulate one scenario; returns its overrides and metrics (one table row).

    Keys: the override keys (``"section.key"``), then :data:`SUMMARY_KEYS` (first step at
    top level, ``stable`` for the whole run) and, with ``keep_steps``, ``steps``.
    """
    c = scenario_config(base_data, overrides)
    design = cached_design(c) if c["sim"]["controller"] == "gpc" else None
    m = simulate(c, design).metrics()
    row: dict[str, Any] = dict(overrides)
    row.update({k: m[k] for k in SUMMARY_KEYS})
    if keep_steps:
        row["steps"] = m["steps"]
    return row


def _warm_up(base: Config) -> None:
    """Compile (or load) the kernels in this process before forking workers."""
    short = {"sim.t_end": 2 * base.Ts, "sim.steps": [[0.0, base["sim"]["w0"]]],
             "sim.load_steps": []}
    for ctl in ("gpc", "pi"):
        try:
            scenario_metrics(base.data, {**short, "sim.controller": ctl})
        except (ConfigError, ValueError):
            pass  # the real runs will report it


def precheck(base: Config, scen: list[dict[str, Any]]) -> None:
    """Fail fast on bad input: every distinct (key, value) checked against its field, and the
    first and last scenario validated whole. (Each worker validates its scenario fully again,
    so a bad combination still raises ConfigError, from the pool.)"""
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


def run_batch(base: Config, overrides: Iterable[Mapping[str, Any]],
              processes: int | None = None, progress: bool = True,
              keep_steps: bool = True) -> list[dict[str, Any]]:
    """Metrics of every scenario ``base + overrides[i]``, in order (one dict per scenario).

    Parameters
    ----------
    base : Config
        The common configuration.
    overrides : iterable of dict
        ``{"section.key": value}`` per scenario (e.g. from :func:`grid`).
    processes : int, optional
        Worker processes (default: all cores); 1 runs in this process.
    progress : bool
        tqdm progress bar on stderr.
    keep_steps : bool
        Keep the per-step metric lists (``steps``) in the rows.
    """
    scen = [dict(o) for o in overrides]
    precheck(base, scen)
    n_proc = (os.cpu_count() or 1) if processes is None else int(processes)
    if n_proc < 1:
        raise ConfigError(f"processes = {processes!r} is invalid: allowed an integer >= 1")
    n_proc = min(n_proc, max(1, len(scen)))
    work = partial(scenario_metrics, base.data, keep_steps=keep_steps)
    bar = None
    if progress:
        bar = tqdm(total=len(scen), unit="run", disable=None, leave=False)
    rows: list[dict[str, Any]] = []
    try:
        if n_proc == 1:
            for o in scen:
                rows.append(work(o))
                if bar is not None:
                    bar.update()
        else:
            _warm_up(base)
            chunk = max(1, min(64, len(scen) // (8 * n_proc)))
            ctx = mp.get_context("fork")
            with ProcessPoolExecutor(n_proc, mp_context=ctx) as ex:
                for row in ex.map(work, scen, chunksize=chunk):
                    rows.append(row)
                    if bar is not None:
                        bar.update()
    finally:
        if bar is not None:
            bar.close()
    return rows
