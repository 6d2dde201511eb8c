"""The per-scenario fast paths of issue #15 item 2 give the same answers as the full checks.

* ``schema.check_fields`` checks values already in stored form (float, int, str, bool,
  tuples of floats) without the normalisation round trip: for every declared configuration
  field and a set of probe values (in range, on and beyond the bounds, -0.0, nan, inf, wrong
  types), building an object with that value stores the same value, or raises the same
  message, as ``check_value`` (the reference: the configuration path).
* ``studies.batch.chunk_design`` hands a chunk the very design object ``cached_design``
  returns for each of its scenarios, and nothing when a key of the chunk changes the design.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import gpcdrive.config as cfg
from gpcdrive.errors import ParameterError
from gpcdrive.schema import SPEC, check_fields, check_value, to_config_value
from gpcdrive.studies.batch import (
    DESIGN_KEYS,
    batch_task,
    cached_design,
    chunk_design,
    grid_point,
    scenario_config,
    scenario_metrics,
)

NAN, INF = math.nan, math.inf


def _probes(f) -> list:
    if f.kind in ("float", "int"):
        edges = [x for x in (f.lo, f.hi) if x is not None]
        near = [e + d for e in edges for d in (-1.0, -1e-9, 0.0, 1e-9, 1.0)]
        vals = [0.0, -0.0, 1.0, -1.0, 2.5, 1e300, NAN, INF, -INF, *near]
        ints = [0, 1, -1, 3, 10**6, *[int(e) for e in edges if math.isfinite(e)]]
        return [*vals, *ints, True, "1", np.float64(2.0), None]
    if f.kind == "str":
        return [*f.choices, "no-such-choice", "", 1, None]
    if f.kind == "bool":
        return [True, False, 0, 1, "true", None]
    if f.kind == "floats":
        return [(), (1.0,), (0.0, 2.0), (-1.0,), (NAN,), (INF,), (1, 2.0), (1e-9, 5.0), 1.0,
                [1.0, 2.0], None]
    if f.kind == "pairs":
        return [(), ((0.0, 1.0),), ((0.1, 1.0), (0.05, 2.0)), ((0.1, 1.0), (0.1, -2.0)),
                ((-0.1, 1.0),), ((0.0, NAN),), ((INF, 1.0),), ((0.0, 1.0, 2.0),), ((0, 1),),
                ([0.0, 1.0],), ((0.0, 1.0), (0.5, 3.0), (0.2, 1.0)), None]
    return []


def _outcome(fn):
    try:
        return "ok", fn()
    except ParameterError as e:
        return "error", str(e)


def _stored(v):
    if isinstance(v, list):
        return tuple(tuple(x) if isinstance(x, list) else x for x in v)
    return v


def _same(a, b) -> bool:
    """Equal, and of the same types element by element (nan equals nan, -0.0 is not 0.0)."""
    if type(a) is not type(b):
        return False
    if isinstance(a, tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float):
        return (math.isnan(a) and math.isnan(b)) or (a == b and
                                                     math.copysign(1, a) == math.copysign(1, b))
    return a == b


@pytest.mark.parametrize("sec", sorted(cfg.SCHEMA))
def test_check_fields_equals_check_value(sec):
    n = 0
    for key, f in cfg.SCHEMA[sec].items():
        if f.kind not in ("float", "int", "str", "bool", "floats", "pairs"):
            continue
        f = dataclasses.replace(f, key=f"{sec}.{key}")

        @dataclasses.dataclass(frozen=True)
        class Probe:
            v: object = dataclasses.field(metadata={SPEC: f})

            def __post_init__(self):
                check_fields(self)

        for v in _probes(f):
            ref = _outcome(lambda v=v, f=f: _stored(check_value(f.key, to_config_value(v), f)))
            got = _outcome(lambda v=v, P=Probe: P(v).v)
            assert got[0] == ref[0], (f.key, v, got, ref)
            if ref[0] == "ok":
                assert _same(got[1], ref[1]), (f.key, v, got, ref)
            else:
                assert got[1] == ref[1], (f.key, v)
            n += 1
    assert n > 0 or sec not in ("plant", "sim", "control")


BASE = cfg.load(overrides=["sim.t_end=0.02", "sim.steps=[[0.005, 41.0]]"])


def test_chunk_design_is_the_scenarios_design():
    grid = {"plant.backlash_deg": [0.0, 1.0], "sim.noise_std_rad_s": [0.0, 0.01]}
    d = chunk_design(BASE.data, grid)
    assert d is not None
    for o in ({"plant.backlash_deg": 1.0}, {"sim.noise_std_rad_s": 0.01}):
        assert cached_design(scenario_config(BASE.data, o)) is d
    for k in DESIGN_KEYS | {"gpc.Np"}:
        assert chunk_design(BASE.data, [k]) is None
    pi = BASE.with_overrides({"sim.controller": "pi"})
    assert chunk_design(pi.data, grid) is None


def test_batch_rows_equal_rows_without_the_chunk_design():
    grid = {"plant.backlash_deg": [0.0, 2.52], "gpc.Np": [300, 600]}
    over = [{"plant.backlash_deg": 2.52, "sim.seed": s} for s in (0, 1)]
    got = batch_task({"base": BASE.data, "grid": grid, "keep_steps": True}, 0, 4)
    got += batch_task({"base": BASE.data, "overrides": over, "keep_steps": True, "offset": 0},
                      0, 2)
    ref = [scenario_metrics(BASE.data, grid_point(grid, i)) for i in range(4)]
    ref += [scenario_metrics(BASE.data, o) for o in over]
    assert repr(got) == repr(ref)
