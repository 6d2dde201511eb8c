"""Configuration: one TOML schema for every command, validated in one place.

A configuration is a TOML document with the sections ``[plant] [control] [gpc] [sim] [pi]
[analysis] [drive] [machine] [tune]``. Every key is declared once below (type, default, allowed
range, unit, help text); :func:`validate` checks a whole document against it, so an error
always names ``section.key``, the value and the allowed range — with a "did you mean" for
misspelt keys. Presets are TOML files shipped in ``gpcdrive/presets``; ``--set
section.key=value`` overrides apply on top.
"""

from __future__ import annotations

import dataclasses
import difflib
import tomllib
from collections.abc import Callable, Iterable, Mapping
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gpcdrive.control.pi_settings import PIFilters, PITuning, loop_delay_s
from gpcdrive.cost import check_simulation
from gpcdrive.design.gpc import GPCDesign, GPCSettings, Scaling, design_gpc
from gpcdrive.design.tune_params import TUNE_FIELDS, TuneEffort
from gpcdrive.errors import ConfigError, ParameterError
from gpcdrive.fileio import read_input_text
from gpcdrive.plant.discrete import DiscreteModel, discretize
from gpcdrive.plant.machine import InductionMachineParams
from gpcdrive.plant.nonlinear import NonlinearTwoMass
from gpcdrive.plant.two_mass import TwoMassParams
from gpcdrive.schema import Field, fields_of, to_config_value
from gpcdrive.schema import check_value as _check_value

if TYPE_CHECKING:  # the runtime imports are lazy (numba)
    from gpcdrive.control.pi import PIController
    from gpcdrive.sim.result import SimulationResult
from gpcdrive.sim.drive import FOCDrive
from gpcdrive.sim.scenario import Scenario

# ---- field declarations --------------------------------------------------------------------


def _num(kind: str = "float", **kw: Any) -> Callable[..., Field]:
    def make(default: Any, doc: str, unit: str = "", **more: Any) -> Field:
        """A numeric :class:`Field` with the range preset of this maker."""
        return Field(kind, default, doc, unit, **{**kw, **more})

    return make


pos = _num(lo=0.0, lo_open=True)
nonneg = _num(lo=0.0)


def _int(default: Any, doc: str, lo: int, hi: int, unit: str = "", **kw: Any) -> Field:
    return Field("int", default, doc, unit, lo=lo, hi=hi, **kw)


def _choice(default: str, doc: str, *choices: str) -> Field:
    return Field("str", default, doc, choices=choices)


def _declared(*classes: Any) -> dict[str, Field]:
    """``{"section.key": Field}`` of the :func:`~gpcdrive.schema.param` fields of ``classes``
    (a class, or an instance whose values become the defaults: a named constructor)."""
    out: dict[str, Field] = {}
    for c in classes:
        for name, (key, f) in fields_of(c).items():
            default = getattr(c, name) if not isinstance(c, type) else f.default
            out[key] = dataclasses.replace(f, default=to_config_value(default))
    return out


RATED_SPEED_RAD_S = 151.8
"""Rated speed of the assumed 5.5 kW 4-pole machine (1450 rpm): ``plant.speed_rated_rad_s``
and the default per-unit speed base ``gpc.speed_base_rad_s`` (current base: ``i_max``)."""

MECHANICS_CACHE_SIZE = 256
"""Simulated mechanics (:meth:`Config.mechanics`) remembered per process, by [plant] values."""
_mechanics_cache: dict[str, NonlinearTwoMass] = {}
_SCENARIO_KEYS: list[tuple[str, str, str]] = []


def _scenario_keys() -> list[tuple[str, str, str]]:
    """``(field name, section, key)`` of every :class:`Scenario` field (computed once)."""
    if not _SCENARIO_KEYS:
        for name, (key, _) in fields_of(Scenario).items():
            sec, k = key.split(".")
            _SCENARIO_KEYS.append((name, sec, k))
    return _SCENARIO_KEYS

DECLARED: dict[str, Field] = _declared(
    TwoMassParams.kiel2010(), NonlinearTwoMass, GPCSettings, Scenario, FOCDrive,
    InductionMachineParams.kiel_5p5kw(), PITuning, PIFilters,
    Scaling.per_unit(RATED_SPEED_RAD_S, Scenario.i_max_A))
"""The keys declared by the dataclasses of the chain (one source of truth: type, unit, range,
help text in the field metadata; defaults of the paper's point from the dataclass defaults or
the named constructors ``TwoMassParams.kiel2010()``, ``InductionMachineParams.kiel_5p5kw()``)."""


def _pick(section: str, *keys: str) -> dict[str, Field]:
    """The declared fields ``section.key`` in the order given."""
    return {k: DECLARED[f"{section}.{k}"] for k in keys}


SCHEMA: dict[str, dict[str, Field]] = {
    # [plant]: TwoMassParams (+ kiel2010 values), NonlinearTwoMass; rated data: config only
    "plant": {
        **_pick("plant", "J_drive", "J_load", "c_T", "d_T", "k_T", "backlash_deg",
                "friction_coulomb_drive_Nm", "friction_viscous_drive_Nms",
                "friction_coulomb_load_Nm", "friction_viscous_load_Nms"),
        "speed_rated_rad_s": pos(RATED_SPEED_RAD_S, "rated motor speed for eq. (15) (5.5 kW "
                                 "4-pole: 1450 rpm, assumed)", "rad/s"),
        "torque_rated_Nm": pos(36.2, "rated motor torque for eq. (15) (5.5 kW / 151.8 rad/s, "
                               "assumed)", "Nm"),
    },
    # [control]: fs config only; dead_time, i_max, w_max_rad_s from Scenario
    "control": {
        "fs": pos(3000.0, "speed-control sampling frequency", "Hz", hi=1e7),
        **_pick("control", "dead_time", "i_max", "w_max_rad_s"),
    },
    # [gpc]: GPCSettings; the scaling keys build its Scaling (bases: Scaling.per_unit)
    "gpc": {
        **_pick("gpc", "Np", "Nu", "N1", "N2", "lam", "delta", "tau", "T_order", "T"),
        "scaling": _choice("si", "units the weights refer to: 'si' (rad/s, A) or 'pu'",
                           "si", "pu"),
        **_pick("gpc", "speed_base_rad_s", "current_base_A"),  # Scaling.per_unit
    },
    # [sim]: Scenario; controller, drive and J_load_ratio choose and change the objects
    "sim": {
        **_pick("sim", "t_end", "w0", "steps", "substeps"),
        "controller": _choice("gpc", "speed controller", "gpc", "pi"),
        **_pick("sim", "current_loop"),
        "drive": _choice("two_mass", "plant model: linear/nonlinear two-mass or full IM + "
                         "R-FOC drive", "two_mass", "foc"),
        **_pick("sim", "current_bandwidth_hz", "load_steps", "noise_std_rad_s",
                "encoder_lines", "seed"),
        "J_load_ratio": pos(1.0, "simulated J_load / configured J_load (the controller is "
                            "designed for the configured plant: model mismatch)"),
        **_pick("sim", "stable_tol_pct"),
    },
    # [pi]: PITuning (the rule) and PIFilters (control/pi_settings.py: no numba)
    "pi": _pick("pi", "tuning", "bandwidth_hz", "a", "kp", "ki", "lowpass_hz", "notch_hz",
                "notch_width", "notch_depth", "prefilter_hz"),
    "analysis": {
        "ratio_min": pos(0.5, "smallest J_load,real / J_load,nominal"),
        "ratio_max": pos(1.5, "largest J_load,real / J_load,nominal"),
        "ratio_points": _int(11, "points of the J_load ratio grid", 2, 10_000),
        "freq_points": _int(2000, "points of the frequency grid up to Nyquist", 16, 1_000_000),
        "param_ratio_min": pos(0.25, "lower end of the stability-boundary search for c_T, d_T, "
                               "k_T, J_drive (real / nominal)", hi=1.0),
        "param_ratio_max": _num(lo=1.0)(4.0, "upper end of the stability-boundary search for "
                                        "c_T, d_T, k_T, J_drive (real / nominal)"),
        "dead_time_max": _int(20, "largest dead time tried for the dead-time robustness", 0,
                              1000, "samples"),
    },
    # [drive]: FOCDrive (inverter, R-FOC, estimator mismatch, start)
    "drive": _pick("drive", "U_dc", "psi_ref", "i_s_max", "current_bandwidth_hz",
                   "flux_bandwidth_hz", "pwm_delay", "pwm", "delay_compensation", "decoupling",
                   "start_magnetised", "est_R_r_ratio", "est_L_m_ratio"),
    # [machine]: InductionMachineParams (+ kiel_5p5kw values)
    "machine": _pick("machine", "pole_pairs", "R_s", "R_r", "L_m", "L_ls", "L_lr"),
    # [tune]: UncertaintySet, TuneSpec, SearchSpace, TuneProblem (their Field objects) and
    # TuneEffort, declared in design/tune_params.py (the tuner sits above this module)
    "tune": {k: dataclasses.replace(f, default=to_config_value(f.default))
             for k, f in TUNE_FIELDS.items()},
    "excite": {  # identification experiment (gpcdrive excite, docs/identification.md)
        "signal": _choice("multisine", "excitation: Schroeder-phased multisine (flat "
                          "amplitude spectrum f_min_hz .. f_max_hz) or PRBS (maximum-length "
                          "sequence, clock fs/m with its -3 dB point near f_max_hz)",
                          "multisine", "prbs"),
        "period_s": pos(1.0, "period of the excitation (PRBS: the nearest 2^n - 1 clocks)",
                        "s", hi=600.0),
        "periods": _int(10, "periods of the experiment (the first is discarded as "
                        "transient)", 1, 100_000),
        "f_min_hz": pos(1.0, "lowest excited frequency (>= 1/period_s)", "Hz"),
        "f_max_hz": pos(250.0, "highest excited frequency / PRBS bandwidth (< fs/2)", "Hz"),
        "amplitude_A": pos(None, "peak of the excitation r (unset: largest that keeps "
                           "current and speed within the limits below)", "A", optional=True),
        "current_margin": Field("float", 0.8, "|i_sq*| predicted <= current_margin * "
                                "control.i_max (working-point current included)", lo=0.0,
                                lo_open=True, hi=1.0),
        "speed_band_rad_s": pos(8.0, "|w_M - sim.w0| predicted <= this", "rad/s"),
        "speed_loop_bandwidth_hz": pos(1.0, "slow PI speed loop holding the working point "
                                       "during the experiment (pi.tuning = 'bandwidth')",
                                       "Hz"),
    },
    "ident": {  # gpcdrive identify (docs/identification.md)
        "f_min_hz": pos(None, "lowest frequency of the fit (unset: lowest excited)", "Hz",
                        optional=True),
        "f_max_hz": pos(None, "highest frequency of the fit (unset: highest excited, at most "
                        "0.4 fs)", "Hz", optional=True),
        "coherence_min": Field("float", 0.5, "frequency points with a lower coherence r->w_M "
                               "are left out of the fit", lo=0.0, hi=1.0, hi_open=True),
        "dead_time": _choice("estimate", "loop delay beyond the ZOH: estimated (fractional "
                             "samples) or fixed at control.dead_time", "estimate", "config"),
        "current_lag": _choice("estimate", "first-order lag of the closed current loop in "
                               "the fitted model: estimated, or none", "estimate", "none"),
        "time_refinement": Field("bool", False, "refine the frequency-domain fit by output "
                                 "error on the time data (docs/identification.md: mixed "
                                 "effect, off by default)"),
        "validation_fraction": Field("float", 0.2, "share of the record (whole periods if "
                                     "periodic) kept out of the estimation for the NRMSE",
                                     lo=0.0, lo_open=True, hi=0.5),
        "tune_margin_pct": nonneg(10.0, "suggested tune set: each parameter range at least "
                                  "+-this around the estimate (the 95 % interval covers "
                                  "noise only, not model error)", "%", hi=90.0),
    },
    "limits": {  # cost bounds checked before big work (gpcdrive.cost)
        "max_sim_periods": _int(2_000_000, "largest control periods sim.t_end * control.fs "
                                "of one simulation (each stored: ~100-200 B)", 1, 10**15,
                                "periods"),
        "max_sim_substeps": _int(300_000_000, "largest integration steps sim.t_end * "
                                 "control.fs * sim.substeps of one simulation (~3e6-1e7 per "
                                 "s on one core)", 1, 10**18, "steps"),
        "max_tune_candidates": _int(200_000, "largest candidates of one tune run "
                                    "(tune.samples + refine and PI budgets)", 1, 10**15),
        "max_sweep_points": _int(1_000_000, "largest grid points of one sweep (product of "
                                 "the value-list lengths)", 1, 10**15, "points"),
    },
    "executor": {
        "scheduler": Field("str", "", "Dask scheduler address of the batch commands, e.g. "
                           "'tcp://10.0.0.5:8786' (empty: local process pool; --scheduler "
                           "overrides)"),
    },
    "montecarlo": {
        # each distribution: [lo, hi] uniform, or one number (fixed)
        "n": _int(1000, "plants drawn (--n overrides)", 1, 10_000_000),
        "seed": _int(0, "seed; scenario i draws from the generator seeded (seed, i)", 0,
                     2**32 - 1),
        "J_load_ratio": Field("floats", [0.5, 1.5], "J_load,real / J_load,nominal: [lo, hi] "
                              "uniform (times sim.J_load_ratio)", lo=0.0, lo_open=True),
        "c_T_ratio": Field("floats", [0.8, 1.2], "c_T,real / c_T,nominal: [lo, hi] uniform",
                           lo=0.0, lo_open=True),
        "d_T_ratio": Field("floats", [0.5, 2.0], "d_T,real / d_T,nominal: [lo, hi] uniform",
                           lo=0.0),
        "extra_dead_time_max": _int(1, "real dead time: control.dead_time + k, k uniform in "
                                    "0 .. this", 0, 100, "samples"),
        "backlash_deg": Field("floats", [0.0, 5.0], "total backlash gap: [lo, hi] uniform",
                              "deg", lo=0.0, hi=360.0, hi_open=True),
        "friction_coulomb_Nm": Field("floats", [0.0, 0.2], "Coulomb friction on each side: "
                                     "[lo, hi] uniform", "Nm", lo=0.0),
        "friction_viscous_Nms": Field("floats", [0.0, 0.005], "viscous friction on each side: "
                                      "[lo, hi] uniform", "Nm s/rad", lo=0.0),
        "noise_std_rad_s": Field("floats", [0.0, 0.05], "white noise on the measured speed: "
                                 "[lo, hi] uniform", "rad/s", lo=0.0),
    },
}
"""Every configuration key. Sections without keys are reserved for later commands."""

# ---- validation ------------------------------------------------------------------------------


def check_value(key: str, value: Any, f: Field) -> Any:
    """Validate and normalise one value (:func:`gpcdrive.schema.check_value`); raise
    :class:`ConfigError` naming ``key``, the value and the allowed range."""
    try:
        return _check_value(key, value, f)
    except ParameterError as e:
        raise ConfigError(str(e)) from None


def _suggest(word: str, options: Iterable[str]) -> str:
    m = difflib.get_close_matches(word, list(options), n=1, cutoff=0.6)
    return f" (did you mean {m[0]!r}?)" if m else ""


def validate(doc: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """Check a whole document against :data:`SCHEMA`; return it complete with defaults."""
    out: dict[str, dict[str, Any]] = {s: {k: f.default for k, f in fs.items()}
                                      for s, fs in SCHEMA.items()}
    for sec, body in doc.items():
        if sec not in SCHEMA:
            raise ConfigError(f"unknown config section [{sec}]{_suggest(sec, SCHEMA)}; "
                              f"allowed: {', '.join(SCHEMA)}")
        if not isinstance(body, Mapping):
            raise ConfigError(f"[{sec}] must be a table of keys, got {body!r}")
        for k, v in body.items():
            if k not in SCHEMA[sec]:
                hint = _suggest(k, SCHEMA[sec])
                hint = hint.replace("'", f"'{sec}.", 1) if hint else ""
                raise ConfigError(f"unknown config key {sec}.{k}{hint}")
            out[sec][k] = check_value(f"{sec}.{k}", v, SCHEMA[sec][k])
    _cross_checks(out)
    return out


def validate_overrides(data: Mapping[str, Mapping[str, Any]],
                       overrides: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """``validate(merge(data, overrides))`` for an already validated ``data``, checking only
    the changed keys and the cross-field rules (the fast path of batch runs: same result,
    same errors).

    Examples
    --------
    >>> base = validate({})
    >>> validate_overrides(base, {"gpc.Np": 300})["gpc"]["Np"]
    300
    """
    checked: dict[str, Any] = {}
    for k, v in overrides.items():
        sec, _, key = str(k).partition(".")
        if sec not in SCHEMA or key not in SCHEMA[sec] or "." in key:
            return validate(merge(data, [(sec, key, v)]))  # raises the standard error
        checked[f"{sec}.{key}"] = check_value(f"{sec}.{key}", v, SCHEMA[sec][key])
    out = apply_overrides(data, checked)
    _cross_checks(out)
    return out


def apply_overrides(data: Mapping[str, Mapping[str, Any]],
                    overrides: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """``data`` with the values ``{"section.key": value}`` set, **not checked**: for values
    already checked (:func:`validate_overrides`) or known to be valid (a Monte-Carlo draw
    inside a box whose corners were validated). The sections an override touches are copied;
    the others are shared with ``data`` (documents are never modified in place).

    Examples
    --------
    >>> base = validate({})
    >>> out = apply_overrides(base, {"gpc.Np": 300})
    >>> out["gpc"]["Np"], base["gpc"]["Np"], out["plant"] is base["plant"]
    (300, 600, True)
    """
    out: dict[str, dict[str, Any]] = dict(data)  # type: ignore[arg-type]  # read-only
    copied: set[str] = set()
    for k, v in overrides.items():
        sec, _, key = k.partition(".")
        if sec not in copied:
            out[sec] = dict(data[sec])
            copied.add(sec)
        out[sec][key] = v
    return out


def _cross_checks(c: dict[str, dict[str, Any]]) -> None:
    s = c["sim"]
    for key, name in (("steps", "reference"), ("load_steps", "load")):
        for t, _ in s[key]:
            if t > s["t_end"]:
                raise ConfigError(f"sim.{key} = {s[key]!r} is invalid: allowed {name} steps "
                                  f"at t <= sim.t_end = {s['t_end']} s (a {name} step at "
                                  f"t = {t} s lies after sim.t_end)")  # == Scenario's
    a = c["analysis"]
    if a["ratio_min"] >= a["ratio_max"]:
        raise ConfigError(f"analysis.ratio_min = {a['ratio_min']} is invalid: allowed a "
                          f"number < analysis.ratio_max = {a['ratio_max']}")


# ---- reading ---------------------------------------------------------------------------------


def preset_names() -> list[str]:
    """Names of the shipped presets."""
    files = resources.files("gpcdrive.presets").iterdir()
    return sorted(p.name[:-5] for p in files if p.name.endswith(".toml"))


def preset_description(name: str) -> str:
    """The first sentence of a shipped preset's leading comment (its one-line description)."""
    if name not in preset_names():
        raise ConfigError(f"unknown preset {name!r}{_suggest(name, preset_names())}; "
                          f"allowed: {', '.join(preset_names())}")
    text = resources.files("gpcdrive.presets").joinpath(f"{name}.toml").read_text("utf-8")
    words: list[str] = []
    for line in text.splitlines():
        if not line.startswith("#"):
            break
        words += line.lstrip("#").split()
    sentence = " ".join(words)
    for i, ch in enumerate(sentence):  # end at the first full stop outside parentheses
        if ch == "." and sentence[:i].count("(") == sentence[:i].count(")") and (
                i + 1 == len(sentence) or sentence[i + 1] == " "):
            return sentence[: i + 1]
    return sentence


def load_preset(name: str) -> dict[str, Any]:
    """The raw TOML document of a shipped preset."""
    if name not in preset_names():
        raise ConfigError(f"unknown preset {name!r}{_suggest(name, preset_names())}; "
                          f"allowed: {', '.join(preset_names())}")
    text = resources.files("gpcdrive.presets").joinpath(f"{name}.toml").read_text("utf-8")
    return tomllib.loads(text)


def load_file(path: str | Path, what: str = "--config") -> dict[str, Any]:
    """Read a TOML file (raw, not validated): a regular UTF-8 file within the size limit of
    :func:`gpcdrive.fileio.read_input_text` (a FIFO or ``/dev/zero`` is refused, not read)."""
    p = Path(path)
    text = read_input_text(p, what)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{what} {str(p)!r}: malformed TOML ({e})") from None


def parse_override(text: str) -> tuple[str, str, Any]:
    """Parse ``section.key=value``; the value is TOML, or a bare string if not TOML."""
    if "=" not in text:
        raise ConfigError(f"--set {text!r} is invalid: allowed the form section.key=value")
    lhs, rhs = text.split("=", 1)
    parts = lhs.strip().split(".")
    if len(parts) != 2 or not all(parts):
        raise ConfigError(f"--set {text!r} is invalid: allowed the form section.key=value")
    if any(ch in rhs for ch in "\n\r\x00"):
        raise ConfigError(f"--set {lhs.strip()}: the value contains a line break or NUL: "
                          "allowed one line (a TOML value or a bare string)")
    rhs = rhs.strip()
    try:
        value = tomllib.loads(f"v = {rhs}")["v"]
    except tomllib.TOMLDecodeError:
        value = rhs
    return parts[0], parts[1], value


def merge(base: Mapping[str, Any], overrides: Iterable[tuple[str, str, Any]]) -> dict[str, Any]:
    """Apply overrides ``(section, key, value)`` to a raw document (copy)."""
    doc: dict[str, Any] = {s: dict(b) if isinstance(b, Mapping) else b for s, b in base.items()}
    for sec, key, value in overrides:
        body = doc.setdefault(sec, {})
        if not isinstance(body, dict):
            raise ConfigError(f"[{sec}] must be a table of keys, got {body!r}")
        body[key] = value
    return doc


def load(path: str | Path | None = None, preset: str | None = None,
         overrides: Iterable[str] = ()) -> Config:
    """Load and validate a configuration: file (or preset, default ``kiel2010``) + overrides."""
    if path is not None and preset is not None:
        raise ConfigError("--config and --preset are mutually exclusive: give one")
    raw = load_file(path) if path is not None else load_preset(
        "kiel2010" if preset is None else preset)
    return Config(validate(merge(raw, [parse_override(o) for o in overrides])))


# ---- the validated configuration -------------------------------------------------------------


class Config:
    """A validated configuration with builders for the objects of the chain."""

    def __init__(self, data: dict[str, dict[str, Any]]) -> None:
        self.data = data

    def __getitem__(self, section: str) -> dict[str, Any]:
        return self.data[section]

    def with_overrides(self, overrides: Mapping[str, Any]) -> Config:
        """A new validated config with ``{"section.key": value}`` changes."""
        items = []
        for k, v in overrides.items():
            sec, key = k.split(".", 1)
            items.append((sec, key, v))
        return Config(validate(merge(self.data, items)))

    def to_toml(self, comments: bool = True) -> str:
        """The full configuration as TOML text, each key with its help as a comment."""
        lines: list[str] = []
        for sec, fields_ in SCHEMA.items():
            if not fields_:
                continue
            lines.append(f"[{sec}]")
            for key, f in fields_.items():
                v = self.data[sec][key]
                if comments:
                    allowed = f.allowed()  # states the unit once (in the range if there)
                    unit = f" [{f.unit}]" if f.unit and f"({f.unit})" not in allowed else ""
                    lines.append(f"# {f.doc}{unit}; allowed {allowed}")
                if v is None:
                    lines.append(f"# {key} =  (unset: default)")
                else:
                    lines.append(f"{key} = {_toml_value(v)}")
            lines.append("")
        return "\n".join(lines)

    # ---- builders of the chain's objects
    def plant(self) -> TwoMassParams:
        """:class:`~gpcdrive.plant.TwoMassParams` of ``[plant]``."""
        p = self["plant"]
        return TwoMassParams(p["J_drive"], p["J_load"], p["c_T"], p["d_T"], p["k_T"])

    @property
    def Ts(self) -> float:
        """Sampling time 1/fs (s)."""
        return 1.0 / self["control"]["fs"]

    def model(self, plant: TwoMassParams | None = None) -> DiscreteModel:
        """Design model (ZOH + dead time) of ``[plant]`` or of ``plant``."""
        return discretize(plant or self.plant(), self.Ts, self["control"]["dead_time"])

    def gpc_settings(self) -> GPCSettings:
        """:class:`~gpcdrive.design.GPCSettings` of ``[gpc]``."""
        g = self["gpc"]
        scaling = (Scaling.per_unit(g["speed_base_rad_s"], g["current_base_A"])
                   if g["scaling"] == "pu" else Scaling())
        return GPCSettings(
            N_p=g["Np"], N_u=g["Nu"], lam=g["lam"], delta=g["delta"], tau=g["tau"],
            T_order=g["T_order"], T=g["T"], N1=g["N1"], N2=g["N2"], scaling=scaling,
        )

    def design(self, warn_unstable: bool = True) -> GPCDesign:
        """The GPC design of this configuration."""
        return design_gpc(self.model(), self.gpc_settings(), warn_unstable=warn_unstable)

    def mechanics(self) -> NonlinearTwoMass:
        """The simulated mechanics: ``[plant]`` with its backlash and friction and J_load ×
        ``sim.J_load_ratio`` (the controller is designed for :meth:`plant`: model mismatch).

        Examples
        --------
        >>> m = load(overrides=["plant.backlash_deg=2.52", "sim.J_load_ratio=1.5"]).mechanics()
        >>> m.backlash_deg, round(m.params.J_load / 0.12887, 6)
        (2.52, 1.5)
        """
        p = self["plant"]
        # the same frozen object for the same [plant] values and J_load ratio (a batch builds
        # and validates it once, not once per scenario); repr tells 0.0 from -0.0 and 1 from 1.0
        ratio = self["sim"]["J_load_ratio"]
        key = repr((tuple(p.items()), ratio))
        hit = _mechanics_cache.get(key)
        if hit is not None:
            return hit
        m = NonlinearTwoMass(self.plant().with_load_ratio(ratio), p["backlash_deg"],
                             p["friction_coulomb_drive_Nm"],
                             p["friction_viscous_drive_Nms"], p["friction_coulomb_load_Nm"],
                             p["friction_viscous_load_Nms"])
        _mechanics_cache[key] = m
        while len(_mechanics_cache) > MECHANICS_CACHE_SIZE:
            _mechanics_cache.pop(next(iter(_mechanics_cache)), None)
        return m

    def machine(self) -> InductionMachineParams:
        """:class:`~gpcdrive.plant.machine.InductionMachineParams` of ``[machine]``."""
        m = self["machine"]
        return InductionMachineParams(m["pole_pairs"], m["R_s"], m["R_r"], m["L_m"], m["L_ls"],
                                      m["L_lr"])

    def foc_drive(self) -> FOCDrive:
        """:class:`~gpcdrive.sim.drive.FOCDrive` of ``[drive]``, ``[machine]`` and
        :meth:`mechanics`.

        Examples
        --------
        >>> round(load().foc_drive().k_T, 6)   # the same 1.71 Nm/A [plant] assumes
        1.71
        """
        d = self["drive"]
        keys = [k for k in FOCDrive.__dataclass_fields__ if k not in ("mechanics", "machine")]
        return FOCDrive(self.mechanics(), self.machine(), **{k: d[k] for k in keys})

    def simulated_plant(self) -> NonlinearTwoMass | FOCDrive:
        """The plant object ``sim.drive`` selects: :meth:`mechanics` or :meth:`foc_drive`."""
        return self.foc_drive() if self["sim"]["drive"] == "foc" else self.mechanics()

    def design_config(self) -> Config:
        """The configuration the speed controller is designed from: for ``sim.drive = "foc"``
        ``plant.k_T`` is the machine's ``1.5 p (L_m/L_r) Ψ_R*`` (``plant.k_T`` is not read in
        FOC mode), otherwise this configuration itself.

        Examples
        --------
        >>> c = load(overrides=["sim.drive='foc'", "machine.L_lr=0.03"])
        >>> round(c.design_config()["plant"]["k_T"], 6)   # 1.5 * 2 * 0.2 / 0.23 * 0.6
        1.565217
        """
        if self["sim"]["drive"] != "foc":
            return self
        return self.with_overrides({"plant.k_T": self.machine().k_T(self["drive"]["psi_ref"])})

    def scenario(self) -> Scenario:
        """:class:`~gpcdrive.sim.scenario.Scenario` of ``[sim]``, ``control.i_max`` and
        ``control.dead_time``.

        Examples
        --------
        >>> sc = load(overrides=["sim.t_end=0.5", "sim.steps=[[0.1, 45.0]]"]).scenario()
        >>> sc.t_end, sc.steps, sc.i_max_A
        (0.5, ((0.1, 45.0),), 8.0)
        """
        data = self.data
        values = {name: data[sec][key] for name, sec, key in _scenario_keys()}
        values["w_max_rad_s"] = self.w_max_rad_s()  # the deployed bound, default resolved
        # the document's values passed these very fields' checks (validate): not again
        return Scenario.from_checked(values, computed=("w_max_rad_s",))

    def w_max_rad_s(self) -> float:
        """The speed plausibility bound ``control.w_max_rad_s`` (rad/s), default 4 ×
        ``plant.speed_rated_rad_s``: the bound of the simulated controller
        (:meth:`scenario`), the generated C code, the FMU and the runtime built from here.

        Examples
        --------
        >>> round(load().w_max_rad_s(), 6)
        607.2
        >>> load(overrides=["control.w_max_rad_s=300"]).scenario().w_max_rad_s
        300.0
        """
        v = self["control"].get("w_max_rad_s")
        return float(v) if v is not None else 4.0 * float(self["plant"]["speed_rated_rad_s"])

    def pi_gains(self) -> tuple[float, float]:
        """PI gains (k_p A s/rad, k_i A/rad) of ``[pi]`` for the configured (nominal) plant.

        Examples
        --------
        >>> kp, ki = load(overrides=["pi.tuning='explicit'", "pi.kp=2.0", "pi.ki=30.0"]
        ...               ).pi_gains()
        >>> kp, ki
        (2.0, 30.0)
        """
        s = self["sim"]
        bw = s["current_bandwidth_hz"] if s["current_loop"] == "first_order" else None
        t_sigma = loop_delay_s(self.Ts, self["control"]["dead_time"], bw)
        return self.pi_tuning().gains(self.plant(), t_sigma)

    def pi_tuning(self) -> PITuning:
        """:class:`~gpcdrive.control.pi_settings.PITuning` of ``[pi]``."""
        return PITuning(**{k: self["pi"][k] for k in fields_of(PITuning)})

    def pi_filters(self) -> PIFilters:
        """:class:`~gpcdrive.control.pi_settings.PIFilters` of ``[pi]``."""
        return PIFilters(**{k: self["pi"][k] for k in fields_of(PIFilters)})

    def tune_effort(self) -> TuneEffort:
        """:class:`~gpcdrive.design.tune_params.TuneEffort` of ``[tune]`` (the effort keys)."""
        return TuneEffort(**{k: self["tune"][k] for k in fields_of(TuneEffort)})

    def pi_controller(self) -> PIController:  # lazy: numba
        """The PI baseline of ``[pi]`` (gains of :meth:`pi_gains`, filters, ±control.i_max).

        Examples
        --------
        >>> load().pi_controller().Ts == 1 / 3000
        True
        """
        from gpcdrive.control.pi import PIController  # noqa: PLC0415  (numba)

        kp, ki = self.pi_gains()
        return PIController(kp, ki, self.Ts, u_max=self["control"]["i_max"],
                            filters=self.pi_filters())

    def controller(self, design: GPCDesign | None = None) -> GPCDesign | PIController:
        """The speed controller ``sim.controller`` of :meth:`design_config`: the GPC design
        (``design`` if given, checked against ``Ts``) or :meth:`pi_controller`.

        Examples
        --------
        >>> type(load(overrides=["sim.controller='pi'"]).controller()).__name__
        'PIController'
        """
        dc = self.design_config()
        if self["sim"]["controller"] == "gpc":
            d = dc.design(warn_unstable=False) if design is None else design
            d.model.check_timebase(self.Ts)
            return d
        return dc.pi_controller()

    def simulate(self, design: GPCDesign | None = None) -> SimulationResult:
        """The closed-loop run of ``[sim]`` (``design`` replaces :meth:`design` for the GPC).

        The config-driven entry point: ``simulate(self.simulated_plant(),
        self.controller(design), self.scenario())`` of the object API
        (:func:`gpcdrive.sim.simulate.simulate`); the result records this configuration
        (for the FOC drive: :meth:`design_config`).

        Examples
        --------
        >>> c = load(overrides=["sim.t_end=0.05", "sim.steps=[[0.01, 41.0]]"])
        >>> c.simulate().n
        151
        """
        from gpcdrive.sim.simulate import simulate  # noqa: PLC0415  (numba kernels)

        check_simulation(self)  # refuse runs beyond [limits] before any work
        r = simulate(self.simulated_plant(), self.controller(design), self.scenario())
        r.config = self.design_config().data
        return r

    def metrics(self, design: GPCDesign | None = None) -> dict[str, Any]:
        """``self.simulate(design).metrics()``, the same dict, computed without keeping the
        signals (a batch's row; see :func:`gpcdrive.batchrun.batch_metrics`).

        Examples
        --------
        >>> c = load(overrides=["sim.t_end=0.2", "sim.steps=[[0.01, 41.0]]"])
        >>> c.metrics() == c.simulate().metrics()
        True
        """
        from gpcdrive.batchrun import batch_metrics  # noqa: PLC0415  (numba kernels)

        return batch_metrics([(self, design)])[0]


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, float):
        return repr(v)
    return str(v)
