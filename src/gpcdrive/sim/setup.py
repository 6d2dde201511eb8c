"""What every drive model's simulation shares: the speed controller as kernel arrays, the
packed mechanics, the reference and load profiles and the steady start at ``w0``.

The run starts in steady state at ``scenario.w0``: both speeds at w0, the controller and the
actuator at the current that balances friction and the initial load torque, the shaft twisted
by that torque and resting on the driving flank of the backlash gap (so with zero torque the
first acceleration transmits at once and a deceleration opens the gap, as in Fig. 7).
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from typing import Any, Union

import numpy as np

from gpcdrive.control import kernels as ck
from gpcdrive.control.pi import PIController
from gpcdrive.control.rst import Y_MAX_DEFAULT, check_y_max, state_bound
from gpcdrive.design.gpc import GPCDesign
from gpcdrive.design.rst import RST
from gpcdrive.errors import ParameterError
from gpcdrive.plant.nonlinear import NonlinearTwoMass
from gpcdrive.plant.two_mass import TwoMassParams
from gpcdrive.sim import kernels as sk
from gpcdrive.sim.mechanics import MFC_D, MFC_L, MFV_D, MFV_L, MHALF_GAP, MW_EPS, pack_mechanics
from gpcdrive.sim.scenario import Scenario, step_indices

Controller = Union[GPCDesign, RST, PIController]  # noqa: UP007  (a runtime alias)
"""What :func:`gpcdrive.sim.simulate.simulate` accepts as the speed controller."""

RK4_STABLE_H_W = 2.0
"""Largest ω_res·h accepted (RK4's stability limit on the imaginary axis is 2.83)."""


def as_mechanics(plant: TwoMassParams | NonlinearTwoMass) -> NonlinearTwoMass:
    """``plant`` as a :class:`NonlinearTwoMass` (a bare TwoMassParams: no backlash/friction)."""
    if isinstance(plant, NonlinearTwoMass):
        return plant
    if isinstance(plant, TwoMassParams):
        return NonlinearTwoMass(plant)
    raise ParameterError("plant", plant, "a TwoMassParams, NonlinearTwoMass or FOCDrive")


RST_COEF_CACHE_SIZE = 256
"""Packed RST coefficients remembered per process (per RST object): a batch that runs one
design on many scenarios packs its deviation form once."""
_rst_coef_cache: dict[int, tuple[RST, np.ndarray, float]] = {}
_rst_coef_lock = threading.Lock()


def controller_parts(controller: Controller, y_max: float | None = None
                     ) -> tuple[int, np.ndarray, np.ndarray, float]:
    """``(kind, coef, state, Ts)`` of a speed controller for the kernels: a GPC design or an
    RST in its deviation form (RST kernel), or a PI controller (PI kernel; its gains and
    filters, not its running state). The state is not initialised: call
    :func:`gpcdrive.sim.kernels.ctl_init`. ``y_max`` is the RST runtime's plausibility bound
    on |y| and |w| (rad/s; ``Scenario.w_max_rad_s``), checked as
    :class:`~gpcdrive.control.rst.RSTController` checks it; None: its default
    :data:`~gpcdrive.control.rst.Y_MAX_DEFAULT`.

    Examples
    --------
    >>> from gpcdrive.control.pi import PIController
    >>> kind, coef, state, Ts = controller_parts(PIController(2.0, 30.0, 1 / 3000))
    >>> kind == sk.CTL_PI, Ts == 1 / 3000
    (True, True)
    """
    if isinstance(controller, GPCDesign):
        controller = controller.rst
    if isinstance(controller, RST):
        hit = _rst_coef_cache.get(id(controller))
        if hit is not None and hit[0] is controller:  # same object, not a recycled id
            coef, per_rad_s = hit[1].copy(), hit[2]
        else:
            dev = controller.deviation_form()
            coef = ck.rst_pack(float(dev["gT1"]), np.asarray(dev["T"]), np.asarray(dev["Gamma"]),
                               np.asarray(dev["St"]), np.asarray(dev["gTt"]))
            per_rad_s = state_bound(controller, 1.0, 0.0)
            with _rst_coef_lock:
                _rst_coef_cache[id(controller)] = (controller, coef.copy(), per_rad_s)
                while len(_rst_coef_cache) > RST_COEF_CACHE_SIZE:
                    _rst_coef_cache.pop(next(iter(_rst_coef_cache)))
        # the bound of the deployed runtime (coefficient layout: control.kernels, y_max at 5)
        coef[5] = check_y_max(Y_MAX_DEFAULT if y_max is None else y_max, per_rad_s)
        return sk.CTL_GPC, coef, np.zeros(ck.rst_state_size(coef)), controller.Ts
    if isinstance(controller, PIController):
        return sk.CTL_PI, controller.coef, np.zeros_like(controller.state), controller.Ts
    raise ParameterError("controller", controller, "a GPCDesign, RST or PIController")


def check_rk4_step(p: TwoMassParams, Ts: float, substeps: int) -> None:
    """Raise :class:`ParameterError` (``sim.substeps``) if ω_res·h exceeds RK4's limit."""
    h = Ts / substeps
    if p.resonance_rad_s * h > RK4_STABLE_H_W:
        need = math.ceil(p.resonance_rad_s * Ts / RK4_STABLE_H_W)
        raise ParameterError("sim.substeps", substeps,
                             f">= {need} (resonance {p.resonance_hz:.4g} Hz needs omega*h <= "
                             f"{RK4_STABLE_H_W} for RK4)")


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


SETUP_CACHE_SIZE = 256
"""Mechanics set-ups remembered per process (per mechanics object and run profile): a batch
over seeds, noise, sensors or limits packs its mechanics and profiles once. The arrays of a
:class:`MechanicsSetup` are shared by the runs built from it: the kernels only read them
(the initial state ``x0`` is copied for every run)."""
_setups: dict[tuple[Any, ...], tuple[NonlinearTwoMass, MechanicsSetup]] = {}
_profiles: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]] = {}
_setups_lock = threading.Lock()


def mechanics_setup(mech: NonlinearTwoMass, scenario: Scenario, Ts: float) -> MechanicsSetup:
    """Packed mechanics of ``mech`` (checked against RK4's step limit), the reference and load
    profiles and the steady state at ``scenario.w0``, for sampling time ``Ts`` (s); the same
    object again for the same mechanics object and profile (:data:`SETUP_CACHE_SIZE`)."""
    # repr: values equal as numbers but not as bits (0.0 and -0.0) give different set-ups
    profile = repr((scenario.steps, scenario.load_steps, float(Ts)))
    key = (id(mech), profile, repr((scenario.w0, scenario.t_end)), scenario.substeps)
    hit = _setups.get(key)
    if hit is not None and hit[0] is mech:  # the same object, not a recycled id
        return hit[1]
    prof = _profiles.get(profile)  # the profiles alone (a Monte-Carlo: every plant new)
    if prof is None:
        prof = _profile_arrays(scenario, Ts)
        with _setups_lock:
            _profiles[profile] = prof
            while len(_profiles) > SETUP_CACHE_SIZE:
                _profiles.pop(next(iter(_profiles)), None)
    ms = _mechanics_setup(mech, scenario, Ts, prof)
    with _setups_lock:
        _setups[key] = (mech, ms)
        while len(_setups) > SETUP_CACHE_SIZE:
            _setups.pop(next(iter(_setups)), None)
    return ms


def _profile_arrays(scenario: Scenario, Ts: float) -> tuple[np.ndarray, np.ndarray,
                                                             np.ndarray, np.ndarray, float]:
    """Sample indices and values of the reference and load profiles, and the load torque at
    t = 0 (Nm)."""
    ref_k, ref_v = step_indices(scenario.steps, Ts)
    load_k, load_v = step_indices(scenario.load_steps, Ts)
    load_steps_at_0 = load_v[load_k == 0]
    M_load0 = float(load_steps_at_0[-1]) if load_steps_at_0.size else 0.0
    return ref_k, ref_v, load_k, load_v, M_load0


def _mechanics_setup(mech: NonlinearTwoMass, scenario: Scenario, Ts: float,
                     profiles: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]
                     ) -> MechanicsSetup:
    """:func:`mechanics_setup`, computed (``profiles``: :func:`_profile_arrays`)."""
    p = mech.params
    check_rk4_step(p, Ts, scenario.substeps)
    mp = pack_mechanics(p, mech.backlash_deg, mech.friction_coulomb_drive_Nm,
                        mech.friction_viscous_drive_Nms, mech.friction_coulomb_load_Nm,
                        mech.friction_viscous_load_Nms)
    ref_k, ref_v, load_k, load_v, M_load0 = profiles
    w0 = scenario.w0
    x0, M_motor0 = steady_state(p, mp, w0, M_load0)
    return MechanicsSetup(p, mp, ref_k, ref_v, load_k, load_v, M_load0, w0, x0, M_motor0,
                          scenario.n_steps(Ts))
