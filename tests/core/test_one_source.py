"""One source of truth for parameters (issue #12 §2).

Each derived configuration key is declared once, on a dataclass field
(``gpcdrive.schema.param``). The owners are listed here by hand (not taken from
``config.DECLARED``), so the test checks the derivation instead of restating it:

* the config schema's type, default, unit, range, help text equal the field's declaration
  (defaults: the dataclass default or the named constructor's value);
* the schema's defaults build objects equal to the default-constructed ones;
* a bad value gives the same message through ``Config`` and through the constructor;
* the presets hold values only, none restating a declared default.
"""

from __future__ import annotations

import dataclasses
import sys

import pytest

import gpcdrive.config as cfg
from gpcdrive.control.pi_settings import PIFilters, PITuning, tune_pi
from gpcdrive.design.gpc import GPCSettings, Scaling, t_filter
from gpcdrive.design.tune_params import TuneEffort
from gpcdrive.errors import ConfigError, ParameterError
from gpcdrive.plant.discrete import discretize
from gpcdrive.plant.machine import InductionMachineParams
from gpcdrive.plant.nonlinear import NonlinearTwoMass
from gpcdrive.plant.two_mass import TwoMassParams
from gpcdrive.schema import SPEC, to_config_value
from gpcdrive.sim.drive import FOCDrive
from gpcdrive.sim.scenario import Scenario
from gpcdrive.tuner.evaluate import OBJECTIVES, TuneProblem
from gpcdrive.tuner.spec import SearchSpace, TuneSpec, UncertaintySet

KIEL = TwoMassParams.kiel2010()
# per owning dataclass: where the configuration defaults come from (the class: its field
# defaults; an instance: a named constructor's values) and an instance to vary
OWNERS = [(KIEL, KIEL), (NonlinearTwoMass, NonlinearTwoMass(KIEL)),
          (GPCSettings, GPCSettings()),
          (Scaling.per_unit(151.8, 8.0), Scaling.per_unit(151.8, 8.0)),
          (Scenario, Scenario()), (FOCDrive, FOCDrive(NonlinearTwoMass(KIEL))),
          (InductionMachineParams.kiel_5p5kw(), InductionMachineParams.kiel_5p5kw()),
          (PITuning, PITuning()), (PIFilters, PIFilters()),
          # [tune]: the tuner's dataclasses (Field objects of design/tune_params.py)
          (UncertaintySet, UncertaintySet()), (TuneSpec, TuneSpec()),
          (SearchSpace, SearchSpace()), (TuneProblem, TuneProblem(cfg.load().data)),
          (TuneEffort, TuneEffort())]
# keys of the derived sections that no dataclass owns (choices, mismatch, rated data, fs)
# (control.w_max_rad_s is Scenario's: the simulated controller's plausibility bound)
CONFIG_ONLY = {"plant.speed_rated_rad_s", "plant.torque_rated_Nm", "control.fs",
               "gpc.scaling", "sim.controller", "sim.drive", "sim.J_load_ratio"}
DERIVED_SECTIONS = ("plant", "control", "gpc", "sim", "drive", "machine", "pi", "tune")


def _declared():
    for source, obj in OWNERS:
        for fl in dataclasses.fields(obj):
            if SPEC in fl.metadata:
                default = fl.default if isinstance(source, type) else getattr(source, fl.name)
                yield obj, fl.name, fl.metadata[SPEC], default


DECLARED = list(_declared())
IDS = [f.key for _, _, f, _ in DECLARED]


def _schema(key):
    sec, name = key.split(".")
    return cfg.SCHEMA[sec][name]


def test_every_key_of_the_derived_sections_is_declared_once():
    keys = [f.key for _, _, f, _ in DECLARED]
    assert len(keys) == len(set(keys))  # one declaration per key
    in_schema = {f"{s}.{k}" for s in DERIVED_SECTIONS for k in cfg.SCHEMA[s]}
    assert in_schema == set(keys) | CONFIG_ONLY  # nothing else hides in these sections
    assert not set(keys) & CONFIG_ONLY


@pytest.mark.parametrize("obj,name,spec,default", DECLARED, ids=IDS)
def test_schema_equals_the_field_declaration(obj, name, spec, default):
    f = _schema(spec.key)
    for attr in ("kind", "doc", "unit", "lo", "hi", "lo_open", "hi_open", "choices",
                 "optional", "min_items"):
        assert getattr(f, attr) == getattr(spec, attr), attr
    # default: the value of the owning object (dataclass default or named constructor)
    assert f.default == to_config_value(default)


def test_schema_defaults_build_the_default_objects():
    c = cfg.Config(cfg.validate({}))  # every key at its schema default (no preset)
    assert c.plant() == KIEL
    assert c.mechanics() == NonlinearTwoMass(KIEL)
    assert c.gpc_settings() == GPCSettings()
    # the plausibility bound's default is the drive's, resolved by Config (4 x speed_rated)
    assert c.scenario() == Scenario(w_max_rad_s=4 * c["plant"]["speed_rated_rad_s"])
    assert c.machine() == InductionMachineParams.kiel_5p5kw()
    assert c.pi_tuning() == PITuning() and c.pi_filters() == PIFilters()
    assert c.foc_drive() == FOCDrive(NonlinearTwoMass(KIEL))
    pu = c.with_overrides({"gpc.scaling": "pu"}).gpc_settings().scaling
    assert pu == Scaling.per_unit(151.8, 8.0)
    # [tune]: what `gpcdrive tune` gets is what the default-constructed tuner objects hold
    # (J_load range: analysis.ratio_min/max, whose defaults are UncertaintySet's)
    p, d = TuneProblem.from_config(c), TuneProblem(c.data)
    assert (p.uncertainty, p.spec, p.space) == (UncertaintySet(), TuneSpec(), SearchSpace())
    assert (p.n_freq, p.step_rad_s, p.hold_s, p.objective) == \
        (d.n_freq, d.step_rad_s, d.hold_s, d.objective)
    assert SearchSpace().delta_ramp_max == c["tune"]["delta_ramp_max"] == 2.0  # was 0 vs 2
    assert c.tune_effort() == TuneEffort()


def test_tune_objective_choices_are_the_tuners_objectives():
    assert set(_schema("tune.objective").choices) == set(OBJECTIVES)


def _bad_values(spec):
    """Values outside the declaration: a wrong type, and each side of the range."""
    out = [] if spec.kind == "str" and not spec.choices else ["x"]
    step = 1 if spec.kind == "int" else 0.5
    if spec.lo is not None:
        out.append(spec.lo if spec.lo_open else spec.lo - step)
    if spec.hi is not None:
        out.append(spec.hi if spec.hi_open else spec.hi + step)
    if spec.kind in ("floats", "polynomial") or spec.min_items:
        out.append([])
    if spec.kind == "pairs":
        out.append([[-1.0, 1.0]])  # a step before t = 0
    return out


BASE = cfg.load()


@pytest.mark.parametrize("obj,name,spec,default", DECLARED, ids=IDS)
def test_bad_value_same_message_via_config_and_constructor(obj, name, spec, default):
    bads = _bad_values(spec)
    assert bads or spec.kind == "str"
    for bad in bads:
        with pytest.raises(ConfigError) as via_config:
            BASE.with_overrides({spec.key: bad})
        with pytest.raises(ParameterError) as via_object:
            dataclasses.replace(obj, **{name: bad})
        assert str(via_config.value) == str(via_object.value)
        assert str(via_object.value).startswith(f"{spec.key} = {bad!r} is invalid: allowed ")


@pytest.mark.parametrize("override,build,key", [
    # rules across fields or values (one key's spec cannot state them): one message too
    ({"gpc.N1": 700}, lambda: GPCSettings(N1=700), "gpc.N1"),
    ({"gpc.Np": 50, "gpc.N1": 5, "gpc.N2": 4}, lambda: GPCSettings(N_p=50, N1=5, N2=4),
     "gpc.N2"),
    ({"gpc.delta": 0.0}, lambda: GPCSettings(delta=0.0), "gpc.delta"),
    ({"gpc.T": [1.0, -1.5]}, lambda: GPCSettings(T=(1.0, -1.5)), "gpc.T"),
    ({"gpc.T": [2.0, -0.5]}, lambda: GPCSettings(T=(2.0, -0.5)), "gpc.T"),
    ({"pi.tuning": "explicit", "pi.ki": 3.0}, lambda: PITuning("explicit", ki=3.0), "pi.kp"),
    ({"tune.Np_min": 100, "tune.Np_max": 50}, lambda: SearchSpace(Np_min=100, Np_max=50),
     "tune.Np_max"),
    ({"tune.prefilter_hz_min": 5.0, "tune.prefilter_hz_max": 1.0},
     lambda: SearchSpace(prefilter_hz_min=5.0, prefilter_hz_max=1.0), "tune.prefilter_hz_max"),
])
def test_cross_field_rules_same_message(override, build, key):
    c = BASE.with_overrides(override)  # each key alone is valid
    with pytest.raises(ParameterError) as via_object:
        build()
    section = next(iter(override)).split(".")[0]
    builder = {"pi": c.pi_tuning, "gpc": c.gpc_settings,
               "tune": lambda: TuneProblem.from_config(c)}[section]
    with pytest.raises(ParameterError) as via_config:  # the builder of the section
        builder()
    assert str(via_config.value) == str(via_object.value)
    assert str(via_object.value).startswith(f"{key} = ")


def test_functions_check_through_the_declaration():
    # t_filter, tune_pi, discretize keep no range of their own: the config path's text
    for fn, key, bad in [(lambda: t_filter(1.0, 2), "gpc.tau", 1.0),
                         (lambda: t_filter(0.5, 21), "gpc.T_order", 21),
                         (lambda: tune_pi(KIEL, "symmetric_optimum", 1e-3, a=1.0), "pi.a", 1.0),
                         (lambda: tune_pi(KIEL, "bandwidth", 1e-3, bandwidth_hz=0.0),
                          "pi.bandwidth_hz", 0.0),
                         (lambda: tune_pi(KIEL, "pid", 1e-3), "pi.tuning", "pid"),
                         (lambda: discretize(KIEL, 1 / 3000, 1001), "control.dead_time", 1001)]:
        with pytest.raises(ParameterError) as e:
            fn()
        with pytest.raises(ConfigError) as c:
            BASE.with_overrides({key: bad})
        assert str(e.value) == str(c.value)


@pytest.mark.parametrize("name", cfg.preset_names())
def test_presets_hold_values_only(name):
    raw = cfg.load_preset(name)
    cfg.validate(raw)  # every key is a schema key
    for sec, body in raw.items():
        for key, value in body.items():
            # a value equal to the declared default would be a second copy of it
            assert value != cfg.SCHEMA[sec][key].default, f"{name}: {sec}.{key}"


def test_config_stays_light():
    # the [pi] section comes from control/pi_settings.py, not the numba module control/pi.py
    import subprocess

    code = "import sys, gpcdrive.config\nprint('numba' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=60).stdout.strip()
    assert out == "False"


def test_foc_drive_and_foc_settings_share_one_declaration():
    # the R-FOC settings (control layer) declare the [drive] keys the drive object holds
    from gpcdrive.control.foc_settings import FOCSettings
    from gpcdrive.schema import spec_of

    shared = ["U_dc", "psi_ref", "current_bandwidth_hz", "flux_bandwidth_hz", "pwm_delay",
              "delay_compensation", "decoupling"]
    for name in shared:
        assert spec_of(FOCDrive, name) is spec_of(FOCSettings, name)
        assert getattr(FOCSettings(), name) == getattr(FOCDrive(NonlinearTwoMass(KIEL)), name)
    s_max = spec_of(FOCDrive, "i_s_max")  # optional on the drive (None: control.i_max)
    assert s_max == dataclasses.replace(spec_of(FOCSettings, "i_s_max"), default=None,
                                        optional=True)
    for name, bad in [("U_dc", 0.0), ("pwm_delay", 5), ("i_s_max", -1.0)]:
        with pytest.raises(ParameterError) as via_settings:
            FOCSettings(**{name: bad})
        with pytest.raises(ConfigError) as via_config:
            BASE.with_overrides({f"drive.{name}": bad})
        assert str(via_settings.value) == str(via_config.value)


def test_current_limit_declared_once():
    # control.i_max: one Field for the run, the runtime controllers, FOC and the C generator
    from gpcdrive.codegen.c import generate_c
    from gpcdrive.control.foc_settings import FOCSettings
    from gpcdrive.control.limits import I_MAX
    from gpcdrive.control.pi import PIController
    from gpcdrive.schema import spec_of

    assert spec_of(Scenario, "i_max_A") is I_MAX
    with pytest.raises(ConfigError) as via_config:
        BASE.with_overrides({"control.i_max": 0.0})
    design = BASE.design(warn_unstable=False)
    for build in (lambda: PIController(1.0, 1.0, 1 / 3000, u_max=0.0),
                  lambda: Scenario(i_max_A=0.0), lambda: FOCSettings(i_q_max=0.0),
                  lambda: generate_c(design, i_max_A=0.0)):
        with pytest.raises(ParameterError) as via_object:
            build()
        assert str(via_object.value) == str(via_config.value)
