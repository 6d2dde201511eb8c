"""The app's one adapter to :mod:`gpcdrive.config`: the controls, their ranges, config loading.

Everything the app needs from the configuration schema (kind, default, allowed range, unit,
help text of a key) and from config loading goes through this module, so a change in how
the schema is declared is one edit here.

The page's sliders need a *natural* range (the schema only bounds values, e.g. N_p up to 10^6):
:data:`CONTROLS` gives it per key, clipped to the schema's bounds; the number box next to the
slider accepts the schema's whole range.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gpcdrive import config as cfg


@dataclass(frozen=True)
class Control:
    """One control of the page.

    Attributes
    ----------
    key : str
        Config key ``section.key`` (the input's ``data-key``).
    label : str
        Symbol shown on the page.
    group : str
        Panel of the page: ``gpc``, ``plant`` or ``scenario``.
    slider : tuple (lo, hi, scale) or None
        Natural slider range (``scale`` ``"lin"`` or ``"log"``); None: no slider.
    """

    key: str
    label: str
    group: str
    slider: tuple[float, float, str] | None = None


CONTROLS: tuple[Control, ...] = (
    Control("gpc.Np", "N<sub>p</sub>", "gpc", (1, 2000, "log")),
    Control("gpc.Nu", "N<sub>u</sub>", "gpc", (1, 20, "lin")),
    Control("gpc.lam", "λ", "gpc", (1e-3, 1e4, "log")),
    Control("gpc.delta", "δ", "gpc", (1e-3, 1e3, "log")),
    Control("gpc.tau", "τ", "gpc", (0.0, 0.999, "lin")),
    Control("gpc.T_order", "T order n", "gpc", (0, 6, "lin")),
    Control("gpc.N1", "N<sub>1</sub>", "gpc", None),
    Control("plant.J_drive", "J<sub>drive</sub>", "plant", (0.003, 0.3, "log")),
    Control("plant.J_load", "J<sub>load</sub>", "plant", (0.01, 1.0, "log")),
    Control("plant.c_T", "c<sub>T</sub>", "plant", (100.0, 30000.0, "log")),
    Control("plant.d_T", "d<sub>T</sub>", "plant", (0.0, 5.0, "lin")),
    Control("plant.backlash_deg", "backlash", "plant", (0.0, 10.51, "lin")),
    Control("sim.J_load_ratio", "J<sub>load</sub> ratio", "plant", (0.25, 2.0, "lin")),
    Control("control.i_max", "i<sub>max</sub>", "scenario", (0.5, 30.0, "lin")),
    Control("sim.w0", "ω<sub>0</sub>", "scenario", (0.0, 150.0, "lin")),
    Control("sim.steps", "ref. steps", "scenario", None),
    Control("sim.load_steps", "load steps", "scenario", None),
    Control("sim.t_end", "t<sub>end</sub>", "scenario", (0.05, 2.0, "lin")),
    Control("sim.noise_std_rad_s", "speed noise σ", "scenario", (0.0, 0.5, "lin")),
    Control("sim.current_loop", "current loop", "scenario", None),
)
"""The page's controls, in display order."""


def field(key: str) -> Any:
    """The schema's declaration of ``section.key``."""
    sec, name = key.split(".", 1)
    return cfg.SCHEMA[sec][name]


def _num(x: float | None) -> float | None:
    return None if x is None else float(x)


def control_spec(ctl: Control, base: cfg.Config) -> dict[str, Any]:
    """JSON description of one control: schema range and unit, slider range, base value.

    Parameters
    ----------
    ctl : Control
    base : Config
        The configuration the page starts from (preset or ``--config`` file).

    Returns
    -------
    dict
        ``key, label, group, kind, unit, doc, allowed, min, max, min_open, max_open,
        optional, choices, value, slider`` (``slider``: ``{lo, hi, scale}`` or None).

    Examples
    --------
    >>> control_spec(CONTROLS[0], cfg.load())["max"]
    1000000.0
    """
    f = field(ctl.key)
    sec, name = ctl.key.split(".", 1)
    slider = None
    if ctl.slider is not None:
        lo, hi, scale = ctl.slider
        if f.lo is not None:
            lo = max(lo, f.lo)
        if f.hi is not None:
            hi = min(hi, f.hi)
        slider = {"lo": lo, "hi": hi, "scale": scale}
    return {
        "key": ctl.key, "label": ctl.label, "group": ctl.group, "kind": f.kind,
        "unit": f.unit, "doc": f.doc, "allowed": f.allowed(), "min": _num(f.lo),
        "max": _num(f.hi), "min_open": f.lo_open, "max_open": f.hi_open,
        "optional": f.optional, "choices": list(f.choices), "value": base[sec][name],
        "slider": slider,
    }


def read_base(path: str | Path | None) -> dict[str, Any]:
    """The raw document the app starts from: the ``--config`` file (read once, here) or the
    default preset. Raises :class:`~gpcdrive.errors.ConfigError` naming the file."""
    return cfg.load_file(path) if path is not None else cfg.load_preset("kiel2010")


def load_config(base: Mapping[str, Any], overrides: Iterable[tuple[str, str]]) -> cfg.Config:
    """Validate ``base`` with ``--set``-style overrides ``(key, text)``, parsed exactly as the
    CLI parses ``--set key=text`` (so the API and the CLI agree value for value).

    Parameters
    ----------
    base : mapping
        Raw document from :func:`read_base`.
    overrides : iterable of (str, str)
        ``("gpc.Np", "300")``; the text is TOML, or a bare string if it is not TOML.

    Returns
    -------
    Config

    Examples
    --------
    >>> load_config(read_base(None), [("gpc.Np", "300")])["gpc"]["Np"]
    300
    """
    parsed = [cfg.parse_override(f"{k}={v}") for k, v in overrides]
    return cfg.Config(cfg.validate(cfg.merge(base, parsed)))
