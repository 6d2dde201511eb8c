"""What is simulated, as objects: the run (:class:`Scenario`) and the mechanics it drives.

A closed-loop simulation combines three independent objects (like motulator's
``Simulation(model, control)``):

* a **plant** — :class:`~gpcdrive.plant.TwoMassParams` (linear shaft, no friction),
  :class:`~gpcdrive.plant.nonlinear.NonlinearTwoMass` (backlash and friction added) or
  :class:`~gpcdrive.sim.foc_sim.FOCDrive` (induction machine + inverter + R-FOC);
* a **controller** — a :class:`~gpcdrive.design.GPCDesign`, an
  :class:`~gpcdrive.design.RST` or a :class:`~gpcdrive.control.pi.PIController`;
* a **scenario** — :class:`Scenario`: duration, initial speed, reference and load steps,
  current limit, current-loop model, speed sensor, integration sub-steps.

Every field of :class:`Scenario` is declared once with its unit and range
(:func:`gpcdrive.schema.param`); the configuration's ``[sim]`` keys (and ``control.i_max``,
``control.dead_time``) are derived from these declarations.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from gpcdrive.control.limits import I_MAX, W_MAX
from gpcdrive.errors import ParameterError
from gpcdrive.plant.discrete import DEAD_TIME
from gpcdrive.schema import check_fields, param, shared, to_config_value

Pairs = tuple[tuple[float, float], ...]


@dataclass(frozen=True)
class Scenario:
    """One closed-loop run (SI units), independent of plant and controller.

    Parameters
    ----------
    t_end : float
        Simulated time (s); the run has ``floor(t_end/Ts) + 1`` samples.
    w0 : float
        Initial speed and reference (rad/s); the run starts in steady state there.
    steps : sequence of (t_s, w_rad_s)
        Reference steps from ``w0``, times in increasing order, all <= ``t_end``.
    load_steps : sequence of (t_s, M_load_Nm)
        Load-torque steps (a step at t = 0 is the initial load torque).
    i_max_A : float
        Limit ±i_max of the q-current reference i_sq* (A).
    w_max_rad_s : float or None
        Plausibility bound of the speed controller on |measured speed| and |reference|
        (rad/s): a sample beyond it is held like a non-finite one, as in the generated code.
        None: the runtime's default (:data:`gpcdrive.control.rst.Y_MAX_DEFAULT`);
        :meth:`gpcdrive.config.Config.scenario` sets ``control.w_max_rad_s`` (default
        4 × ``plant.speed_rated_rad_s``).
    dead_time : int
        Dead time d of the current loop / PWM (control periods; the paper's d = 1).
    current_loop : {"deadtime", "first_order"}
        Actuator model: pure dead time, or dead time and a first-order lag.
    current_bandwidth_hz : float
        Bandwidth of the first-order current loop (Hz).
    substeps : int
        RK4 sub-steps per control period.
    noise_std_rad_s : float
        White noise on the measured motor speed (rad/s).
    encoder_lines : int
        Encoder counts per revolution (0: ideal speed sensor).
    seed : int
        Noise seed.
    stable_tol_pct : float
        Tolerance of the stability verdict of the step metrics (%).

    Examples
    --------
    >>> sc = Scenario(t_end=2.0, w0=40.0, steps=[(0.02, 50.0), (1.02, 40.0)], i_max_A=8.0)
    >>> sc.steps
    ((0.02, 50.0), (1.02, 40.0))
    >>> sc.n_steps(1 / 3000)
    6001
    """

    t_end: float = param(0.3, "float", "simulated time", "s", key="sim.t_end", lo=0.0,
                         lo_open=True, hi=3600.0)
    w0: float = param(40.0, "float", "initial speed and reference", "rad/s", key="sim.w0")
    steps: Pairs = param(((0.01, 50.0), (0.15, 40.0)), "pairs",
                         "reference steps [[t_s, w_rad_s], ...] from w0", key="sim.steps",
                         min_items=1)
    load_steps: Pairs = param((), "pairs", "load-torque steps [[t_s, M_load_Nm], ...]",
                              key="sim.load_steps")
    i_max_A: float = shared(I_MAX)  # declared once, in control/limits.py
    w_max_rad_s: float | None = shared(W_MAX)  # declared once, in control/limits.py
    dead_time: int = shared(DEAD_TIME)  # declared once, in plant/discrete.py
    current_loop: str = param("deadtime", "str", "actuator model", key="sim.current_loop",
                              choices=("deadtime", "first_order"))
    current_bandwidth_hz: float = param(500.0, "float", "bandwidth of the first-order current "
                                        "loop", "Hz", key="sim.current_bandwidth_hz", lo=0.0,
                                        lo_open=True)
    substeps: int = param(10, "int", "integration sub-steps per control period (RK4)",
                          key="sim.substeps", lo=1, hi=10_000)
    noise_std_rad_s: float = param(0.0, "float", "white noise on the measured motor speed",
                                   "rad/s", key="sim.noise_std_rad_s", lo=0.0)
    encoder_lines: int = param(0, "int", "encoder counts per revolution as the counter sees "
                               "them (4x the lines for x4 quadrature; 0: ideal speed sensor)",
                               key="sim.encoder_lines", lo=0, hi=10_000_000)
    seed: int = param(0, "int", "noise seed", key="sim.seed", lo=0, hi=2**32 - 1)
    stable_tol_pct: float = param(10.0, "float", "stability verdict: a step window is stable "
                                  "if its |speed error| ends below this % of the step size or "
                                  "still decays (see analysis.metrics)", "%",
                                  key="sim.stable_tol_pct", lo=0.0, lo_open=True)

    def __post_init__(self) -> None:
        check_fields(self)
        for name in ("steps", "load_steps"):
            for t, _ in getattr(self, name):
                if t > self.t_end:
                    what = "reference" if name == "steps" else "load"
                    raise ParameterError(
                        f"sim.{name}", to_config_value(getattr(self, name)),
                        f"{what} steps at t <= sim.t_end = {self.t_end} s (a {what} step at "
                        f"t = {t} s lies after sim.t_end)")

    @classmethod
    def from_checked(cls, values: Mapping[str, Any],
                     computed: tuple[str, ...] = ()) -> Scenario:
        """The Scenario of ``values`` (every field) that already passed their fields' checks
        (:meth:`gpcdrive.config.Config.scenario`: the configuration validates each key
        against these very field declarations): equal to ``Scenario(**values)`` without
        checking them a second time; sequences are stored as tuples, as the checks store
        them. The fields named in ``computed`` (values not read from a validated document)
        are checked.

        Parameters
        ----------
        values : mapping
            ``{field name: value}`` of every field.
        computed : tuple of str
            Fields to check all the same.

        Returns
        -------
        Scenario
            The scenario.

        Examples
        --------
        >>> from dataclasses import asdict
        >>> v = asdict(Scenario(t_end=0.5, steps=[(0.1, 45.0)]))
        >>> Scenario.from_checked(v) == Scenario(**v)
        True
        """
        obj = object.__new__(cls)
        for name in _field_names():
            v = values[name]
            if isinstance(v, list | tuple):
                v = tuple(tuple(x) if isinstance(x, list | tuple) else x for x in v)
            object.__setattr__(obj, name, v)
        if computed:
            check_fields(obj, only=computed)
        return obj

    def replace(self, **changes: Any) -> Scenario:
        """A copy with some fields changed (validated again).

        Examples
        --------
        >>> Scenario().replace(t_end=1.0).t_end
        1.0
        """
        return Scenario(**{**asdict(self), **changes})

    def n_steps(self, Ts: float) -> int:
        """Number of samples ``floor(t_end/Ts) + 1`` at sampling time ``Ts`` (s)."""
        return int(math.floor(self.t_end / Ts + 1e-9)) + 1

    @property
    def initial_load_Nm(self) -> float:
        """Load torque at t = 0 (Nm): the last load step at t = 0, else 0."""
        at0 = [m for t, m in self.load_steps if t == 0.0]
        return float(at0[-1]) if at0 else 0.0

    def record(self) -> dict[str, dict[str, Any]]:
        """The scenario as configuration-shaped data ``{"sim": {...}, "control": {...}}``
        (what a :class:`~gpcdrive.sim.result.SimulationResult` keeps as its provenance)."""
        out: dict[str, dict[str, Any]] = {}
        for name, sec, key in _record_keys():
            v = getattr(self, name)
            tv = type(v)  # floats, ints, strs and None as they are (to_config_value's no-op)
            out.setdefault(sec, {})[key] = (v if tv is float or tv is int or tv is str
                                            or v is None else to_config_value(v))
        return out


_RECORD_KEYS: list[tuple[str, str, str]] = []
_FIELD_NAMES: list[str] = []


def _field_names() -> list[str]:
    """Every field of :class:`Scenario`, in order (computed once)."""
    if not _FIELD_NAMES:
        _FIELD_NAMES.extend(Scenario.__dataclass_fields__)
    return _FIELD_NAMES


def _record_keys() -> list[tuple[str, str, str]]:
    """``(field name, section, key)`` of every Scenario field, in field order (computed once)."""
    if not _RECORD_KEYS:
        for fl in Scenario.__dataclass_fields__.values():
            sec, key = fl.metadata["gpcdrive.spec"].key.split(".")
            _RECORD_KEYS.append((fl.name, sec, key))
    return _RECORD_KEYS


def step_indices(pairs: Pairs | list[list[float]], Ts: float) -> tuple[np.ndarray, np.ndarray]:
    """Sample indices (first sampling instant at or after t) and values of a step profile.

    Examples
    --------
    >>> k, v = step_indices(((0.02, 50.0),), 1 / 3000)
    >>> int(k[0]), float(v[0])
    (60, 50.0)
    """
    k = np.array([math.ceil(t / Ts - 1e-9) for t, _ in pairs], dtype=np.int64)
    v = np.array([w for _, w in pairs], dtype=np.float64)
    return k, v


__all__ = ["Scenario", "step_indices"]
