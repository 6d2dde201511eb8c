"""Scenario assembly: configuration → packed kernel arguments → kernel → SimulationResult.

``simulate(config)`` runs the closed loop of ``[sim]``: the configured plant (with
``sim.J_load_ratio`` applied, backlash and friction of ``[plant]``), the actuator model
``sim.current_loop``, the speed sensor (``sim.encoder_lines``, ``sim.noise_std_rad_s``,
``sim.seed``) and the controller ``sim.controller`` — the GPC in RST form (designed for the
configured, nominal plant, or the ``design`` given) or the PI baseline of ``[pi]``, both limited
to ±``control.i_max``.

The run starts in steady state at ``sim.w0``: both speeds at w0, the controller and the
actuator at the current that balances friction and the initial load torque, the shaft twisted
by that torque and resting on the driving flank of the backlash gap (so with zero torque the
first acceleration transmits at once and a deceleration opens the gap, as in Fig. 7).

Plant kernels are registered in :data:`DRIVES` by ``sim.drive``; the FOC drive module
registers ``"foc"`` into it when imported.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gpcdrive.config import Config
from gpcdrive.control import kernels as ck
from gpcdrive.control.pi import PI_STATE_SIZE, loop_delay_s, pi_pack, tune_pi
from gpcdrive.design.gpc import GPCDesign
from gpcdrive.errors import ConfigError
from gpcdrive.plant.two_mass import TwoMassParams
from gpcdrive.sim import kernels as sk
from gpcdrive.sim.mechanics import (
    MFC_D,
    MFC_L,
    MFV_D,
    MFV_L,
    MHALF_GAP,
    MW_EPS,
    pack_mechanics,
)
from gpcdrive.sim.result import SimulationResult
from gpcdrive.sim.sensors import SENSOR_STATE_SIZE, new_rng, pack_sensor

DRIVES: dict[str, Callable[[Config, GPCDesign | None], SimulationResult]] = {}
"""Simulation entry points by ``sim.drive``; ``two_mass`` is built in."""

RK4_STABLE_H_W = 2.0
"""Largest ω_res·h accepted (RK4's stability limit on the imaginary axis is 2.83)."""


@dataclass
class Scenario:
    """Packed kernel arguments of one two-mass run (all float64 arrays, SI units)."""

    n_steps: int
    substeps: int
    Ts: float
    mp: np.ndarray
    ap: np.ndarray
    sp: np.ndarray
    kind: int
    coef: np.ndarray
    cstate: np.ndarray
    ref_k: np.ndarray
    ref_v: np.ndarray
    w0: float
    load_k: np.ndarray
    load_v: np.ndarray
    M_load0: float
    x0: np.ndarray
    phi0: float
    rng: np.ndarray
    exc: np.ndarray = field(default_factory=lambda: np.zeros(0))  # added to the controller's
    # output (A), one value per period (identification experiments)

    def kernel_args(self) -> tuple[Any, ...]:
        """Arguments of :func:`gpcdrive.sim.kernels.run_two_mass` (fresh copies of the state)."""
        return (self.n_steps, self.substeps, self.Ts, self.mp, self.ap, self.sp, self.kind,
                self.coef, self.cstate.copy(), self.ref_k, self.ref_v, self.w0, self.load_k,
                self.load_v, self.M_load0, self.x0.copy(), self.phi0, self.rng.copy(),
                self.exc)


def simulated_plant(config: Config) -> TwoMassParams:
    """The plant that is simulated: ``[plant]`` with J_load × ``sim.J_load_ratio``."""
    return config.plant().with_load_ratio(config["sim"]["J_load_ratio"])


def step_indices(pairs: list[list[float]], Ts: float) -> tuple[np.ndarray, np.ndarray]:
    """Sample indices (first sampling instant at or after t) and values of a step profile."""
    k = np.array([math.ceil(t / Ts - 1e-9) for t, _ in pairs], dtype=np.int64)
    v = np.array([w for _, w in pairs], dtype=np.float64)
    return k, v


def steady_state(p: TwoMassParams, mp: np.ndarray, w0: float,
                 M_load0: float) -> tuple[np.ndarray, float]:
    """Initial state [w0, w0, twist] and motor torque (Nm) of the steady run at w0."""
    def fric(c: float, v: float) -> float:
        return c * max(-1.0, min(1.0, w0 / mp[MW_EPS])) + v * w0

    M_shaft = M_load0 + fric(mp[MFC_L], mp[MFV_L])
    M_motor = M_shaft + fric(mp[MFC_D], mp[MFV_D])
    flank = 1.0 if (M_shaft > 0 or (M_shaft == 0 and w0 >= 0)) else -1.0
    twist = flank * mp[MHALF_GAP] + M_shaft / p.c_T
    return np.array([w0, w0, twist]), M_motor


def pi_gains(config: Config) -> tuple[float, float]:
    """PI gains (k_p A s/rad, k_i A/rad) of ``[pi]`` for the configured (nominal) plant."""
    pc, s = config["pi"], config["sim"]
    bw = s["current_bandwidth_hz"] if s["current_loop"] == "first_order" else None
    t_sigma = loop_delay_s(config.Ts, config["control"]["dead_time"], bw)
    return tune_pi(config.plant(), pc["tuning"], t_sigma, a=pc["a"],
                   bandwidth_hz=pc["bandwidth_hz"], kp=pc["kp"], ki=pc["ki"])


@dataclass(frozen=True)
class MechanicsSetup:
    """What every drive model shares: plant, packed mechanics, profiles, steady start."""

    plant: TwoMassParams
    mp: np.ndarray
    ref_k: np.ndarray
    ref_v: np.ndarray
    load_k: np.ndarray
    load_v: np.ndarray
    M_load0: float
    w0: float
    x0: np.ndarray
    M_motor0: float
    n_steps: int


def mechanics_setup(config: Config) -> MechanicsSetup:
    """Simulated plant (checked against RK4's step limit), packed mechanics, reference and
    load profiles, and the steady state at ``sim.w0`` of ``config``."""
    s, pl = config["sim"], config["plant"]
    Ts = config.Ts
    p = simulated_plant(config)
    h = Ts / s["substeps"]
    if p.resonance_rad_s * h > RK4_STABLE_H_W:
        need = math.ceil(p.resonance_rad_s * Ts / RK4_STABLE_H_W)
        raise ConfigError(f"sim.substeps = {s['substeps']} is invalid: allowed >= {need} "
                          f"(resonance {p.resonance_hz:.4g} Hz needs omega*h <= "
                          f"{RK4_STABLE_H_W} for RK4)")
    mp = pack_mechanics(p, pl["backlash_deg"], pl["friction_coulomb_drive_Nm"],
                        pl["friction_viscous_drive_Nms"], pl["friction_coulomb_load_Nm"],
                        pl["friction_viscous_load_Nms"])
    ref_k, ref_v = step_indices(s["steps"], Ts)
    load_k, load_v = step_indices(s["load_steps"], Ts)
    load_steps_at_0 = load_v[load_k == 0]
    M_load0 = float(load_steps_at_0[-1]) if load_steps_at_0.size else 0.0
    w0 = s["w0"]
    x0, M_motor0 = steady_state(p, mp, w0, M_load0)
    n = int(math.floor(s["t_end"] / Ts + 1e-9)) + 1
    return MechanicsSetup(p, mp, ref_k, ref_v, load_k, load_v, M_load0, w0, x0, M_motor0, n)


def speed_controller(config: Config, design: GPCDesign | None = None
                     ) -> tuple[int, np.ndarray, np.ndarray]:
    """``(kind, coef, state)`` of the speed controller ``sim.controller``: the GPC in RST form
    (``design`` or ``config.design()``) or the PI baseline of ``[pi]`` (state not initialised:
    call :func:`gpcdrive.sim.kernels.ctl_init`)."""
    if config["sim"]["controller"] == "gpc":
        d = config.design(warn_unstable=False) if design is None else design
        d.model.check_timebase(config.Ts)
        dev = d.rst.deviation_form()
        coef = ck.rst_pack(dev["gT1"], dev["T"], dev["Gamma"], dev["St"], dev["gTt"])
        return sk.CTL_GPC, coef, np.zeros(ck.rst_state_size(coef))
    kp, ki = pi_gains(config)
    return sk.CTL_PI, pi_pack(kp, ki, config.Ts), np.zeros(PI_STATE_SIZE)


def build_scenario(config: Config, design: GPCDesign | None = None,
                   excitation: np.ndarray | None = None) -> Scenario:
    """Pack the kernel arguments of a two-mass run of ``config`` (see module docstring);
    ``excitation`` (A, one value per period from k = 0) is added to the speed controller's
    output (identification experiments)."""
    s, c = config["sim"], config["control"]
    Ts = config.Ts
    ms = mechanics_setup(config)
    p = ms.plant
    ap = sk.act_pack(p.k_T, c["dead_time"], s["current_loop"] == "first_order",
                     s["current_bandwidth_hz"])
    sp = pack_sensor(s["encoder_lines"], s["noise_std_rad_s"], Ts)
    i_max = c["i_max"]
    u0 = ms.M_motor0 / p.k_T
    if abs(u0) > i_max:
        raise ConfigError(f"sim.w0 = {ms.w0} is invalid: holding it against friction and load "
                          f"needs |i_sq| = {abs(u0):.4g} A > control.i_max = {i_max} A")
    kind, coef, cstate = speed_controller(config, design)
    sk.ctl_init(kind, coef, cstate, ms.w0, u0, -i_max, i_max)
    return Scenario(ms.n_steps, s["substeps"], Ts, ms.mp, ap, sp, kind, coef, cstate, ms.ref_k,
                    ms.ref_v, ms.w0, ms.load_k, ms.load_v, ms.M_load0, ms.x0, 0.0,
                    new_rng(s["seed"]), _excitation_array(excitation))


def _excitation_array(excitation: np.ndarray | None) -> np.ndarray:
    if excitation is None:
        return np.zeros(0)
    r = np.ascontiguousarray(excitation, dtype=np.float64)
    if r.ndim != 1 or not np.all(np.isfinite(r)):
        raise ConfigError("excitation is invalid: allowed a 1-D array of finite values (A)")
    return r


def run_scenario_arrays(sc: Scenario) -> np.ndarray:
    """Run the kernel; returns the signal array ``(N_SIG, n_steps)``."""
    out = np.empty((sk.N_SIG, sc.n_steps))
    ss = np.zeros(SENSOR_STATE_SIZE)
    ast = np.zeros(sk.act_state_size(sc.ap))
    sk.run_two_mass(*sc.kernel_args(), out, ss, ast)
    return out


def _simulate_two_mass(config: Config, design: GPCDesign | None) -> SimulationResult:
    sc = build_scenario(config, design)
    out = run_scenario_arrays(sc)
    sig = dict(zip(sk.SIGNAL_NAMES, out, strict=True))
    return SimulationResult(
        t=np.arange(sc.n_steps) * sc.Ts, w_ref=sig["w_ref"], w_drive=sig["w_drive"],
        w_load=sig["w_load"], w_meas=sig["w_meas"], M_shaft=sig["M_shaft"],
        i_sq_ref=sig["i_sq_ref"], twist=sig["twist"], Ts=sc.Ts, config=config.data,
        extra={"i_sq": sig["i_sq"], "M_load": sig["M_load"]},
    )


DRIVES["two_mass"] = _simulate_two_mass


def simulate(config: Config, design: GPCDesign | None = None) -> SimulationResult:
    """Closed-loop run of ``config`` (``design`` replaces ``config.design()`` for the GPC)."""
    drive = config["sim"]["drive"]
    if drive not in DRIVES and drive == "foc":
        try:  # the FOC module registers itself into DRIVES on import
            import gpcdrive.sim.foc_sim  # noqa: F401, PLC0415
        except ImportError:
            pass
    if drive not in DRIVES:
        raise ConfigError(f"sim.drive = {drive!r} not available (registered: "
                          f"{', '.join(sorted(DRIVES))})")
    return DRIVES[drive](config, design)
