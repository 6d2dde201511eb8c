"""The induction-machine drive (paper Fig. 2b) as a plant object, and its simulation.

:class:`FOCDrive` = IM (:class:`~gpcdrive.plant.induction.InductionMachineParams`) + averaged
VSI (``U_dc``, ``pwm_delay``) or carrier PWM + two-mass mechanics with backlash and friction
(:class:`~gpcdrive.plant.nonlinear.NonlinearTwoMass`) + R-FOC settings. ``simulate(drive,
controller, scenario)`` (:func:`gpcdrive.sim.simulate.simulate` dispatches here) runs it under
the speed controller (GPC in RST form, or the PI baseline).

The GPC (or PI) is designed for a two-mass model whose torque constant is the machine's,
:attr:`FOCDrive.k_T` ``= 1.5 p (L_m/L_r) Ψ_R*`` (1.71 Nm/A for the defaults, the same number
``[plant]`` assumes); ``mechanics.params.k_T`` is not used by the simulated drive.

Initial state: steady state at ``scenario.w0`` as in the two-mass simulation (shaft twisted by
the initial load and friction torque, resting on the driving flank of the backlash), and — with
``start_magnetised`` (default) — the rotor flux at Ψ_R* on the α axis, i_sd = Ψ_R*/L_m,
i_sq balancing the initial torque, the current-controller integrators and the PWM buffer at the
steady-state voltage, the estimator at the true flux. Without it the machine starts
unmagnetised (zero currents and flux) and the flux loop magnetises it first.

The total current limit ``i_S,max`` is ``i_s_max`` (default ``scenario.i_max_A``):
i_sd* ∈ [0, i_S,max] and the speed controller's limitation network gets
±min(i_max_A, sqrt(i_S,max² - i_sd*²)) every period.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from gpcdrive.control import foc as f
from gpcdrive.control.pi import PI_STATE_SIZE
from gpcdrive.errors import ParameterError
from gpcdrive.plant.induction import steady_state_elec
from gpcdrive.sim import foc_kernel as fk
from gpcdrive.sim import kernels as sk
from gpcdrive.sim.drive import FOCDrive
from gpcdrive.sim.linear import linear_max_pole_magnitude
from gpcdrive.sim.result import SimulationResult
from gpcdrive.sim.scenario import Scenario
from gpcdrive.sim.sensors import SENSOR_STATE_SIZE, new_rng, pack_sensor, sensor_init
from gpcdrive.sim.setup import Controller, controller_parts, mechanics_setup

FLUX_SETTLED_REL = 0.02
"""Magnetisation counts as finished once | |ψ_r| - Ψ_R* | <= 2 % Ψ_R* (unmagnetised start)."""


@dataclass
class FOCPackedRun:
    """Packed kernel arguments of one FOC run (float64 arrays, SI units)."""

    n_steps: int
    substeps: int
    Ts: float
    x0: np.ndarray
    mp: np.ndarray
    ip: np.ndarray
    fp: np.ndarray
    fs: np.ndarray
    kind: int
    coef: np.ndarray
    cstate: np.ndarray
    sp: np.ndarray
    ss: np.ndarray
    rng: np.ndarray
    ref_k: np.ndarray
    ref_v: np.ndarray
    w0: float
    load_k: np.ndarray
    load_v: np.ndarray
    M_load0: float
    iq_ext: np.ndarray
    u_buf: np.ndarray
    U_dc: float
    carrier: bool

    def kernel_args(self) -> tuple[Any, ...]:
        """Arguments of :func:`~gpcdrive.sim.foc_kernel.run_foc` (fresh copies of all state)."""
        return (self.n_steps, self.substeps, self.x0.copy(), self.mp, self.ip, self.fp,
                self.fs.copy(), self.kind, self.coef, self.cstate.copy(), self.sp,
                self.ss.copy(), self.rng.copy(), self.ref_k, self.ref_v, self.w0, self.load_k,
                self.load_v, self.M_load0, self.iq_ext, self.u_buf.copy(), self.U_dc,
                self.carrier)

    def run(self) -> np.ndarray:
        """Run the kernel; returns the signal array ``(N_OUT, n_steps)``."""
        out = np.empty((fk.N_OUT, self.n_steps))
        fk.run_foc(*self.kernel_args(), out)  # type: ignore[call-arg]  # arity hidden by *args
        return out


def build_foc_run(drive: FOCDrive, controller: Controller | None, scenario: Scenario,
                  iq_ext: np.ndarray | None = None,
                  excitation: np.ndarray | None = None, Ts: float | None = None
                  ) -> FOCPackedRun:
    """Pack a FOC run; ``iq_ext`` (A, one value per period) replaces the speed controller by
    a given q-current reference (current-loop studies; ``controller`` may then be None and
    ``Ts`` gives the sampling time); ``excitation`` (A, one value per period from k = 0) is
    added to the speed controller's output instead (identification experiments)."""
    if controller is not None:
        kind, coef, cstate, Ts = controller_parts(controller, scenario.w_max_rad_s)
    elif iq_ext is None or Ts is None:
        raise ParameterError("controller", None, "a GPCDesign, RST or PIController (None "
                             "only with iq_ext and Ts)")
    Ts = float(Ts)
    m = drive.machine
    st = drive.foc_settings(scenario.i_max_A)
    n_sub = scenario.substeps
    ms = mechanics_setup(drive.mechanics, scenario, Ts)
    mp, ref_k, ref_v, load_k, load_v = ms.mp, ms.ref_k, ms.ref_v, ms.load_k, ms.load_v
    M_load0, w0, xm0, M_motor0, n = ms.M_load0, ms.w0, ms.x0, ms.M_motor0, ms.n_steps

    psi = st.psi_ref
    magnetised = drive.start_magnetised
    i_sq0 = M_motor0 / m.k_T(psi) if magnetised else 0.0
    i_d0 = m.magnetising_current(psi)
    if magnetised and math.hypot(i_d0, i_sq0) > st.i_s_max:
        raise ParameterError("sim.w0", w0, f"a speed whose steady start needs |i_s| <= "
                             f"i_S,max = {st.i_s_max} A (it needs "
                             f"{math.hypot(i_d0, i_sq0):.4g} A)")
    est = drive.estimator_machine
    fp = f.pack_foc(est, st, Ts)
    fs = np.zeros(f.FOC_STATE_SIZE)
    x0 = np.zeros(fk.N_X)
    x0[fk.X_WD:fk.X_TW + 1] = xm0  # [w_drive, w_load, twist]
    nd = st.pwm_delay
    u_buf = np.zeros((nd, 2))
    if magnetised:
        xe0 = steady_state_elec(m, psi, i_sq0, 0.0)
        x0[fk.X_ELEC:fk.X_ELEC + 4] = xe0
        u_dq = m.steady_state_voltage(psi, i_sq0, w0)
        if math.hypot(*u_dq) > st.U_max:
            raise ParameterError("sim.w0", w0, f"a speed whose steady start needs |u_s| <= "
                                 f"U_dc/sqrt(3) = {st.U_max:.4g} V (it needs "
                                 f"{math.hypot(*u_dq):.4g} V)")
        w_s = m.pole_pairs * w0 + m.slip_speed(psi, i_sq0)
        for j in range(nd):  # voltages already queued for periods 0..nd-1, at mid-period angle
            ang = (j + 0.5) * w_s * Ts
            cs, sn = math.cos(ang), math.sin(ang)
            u_buf[j] = (cs * u_dq[0] - sn * u_dq[1], sn * u_dq[0] + cs * u_dq[1])
        # the estimator starts in its own steady state for the true i_sd (exact if no mismatch)
        f.foc_init_steady(fp, fs, xe0, w0, u_dq, psi_hat=(est.L_m * xe0[0], est.L_m * xe0[1]))

    if iq_ext is not None:
        kind = fk.CTL_EXTERNAL
        iq = np.ascontiguousarray(iq_ext, dtype=np.float64)
        if iq.shape != (n,):
            raise ParameterError("iq_ext", f"array of shape {iq.shape}",
                                 f"shape ({n},), one value per period")
        coef = np.zeros(2)
        cstate = np.zeros(PI_STATE_SIZE)
    else:
        iq = (np.zeros(0) if excitation is None
              else np.ascontiguousarray(excitation, dtype=np.float64))
        if iq.ndim != 1 or not np.all(np.isfinite(iq)):
            raise ParameterError("excitation", f"array of shape {iq.shape}",
                                 "a 1-D array of finite values (A)")
    if kind != fk.CTL_EXTERNAL:
        lim = st.i_q_max if st.i_q_max is not None else st.i_s_max
        sk.ctl_init(kind, coef, cstate, w0, i_sq0, -lim, lim)
    sp = pack_sensor(scenario.encoder_lines, scenario.noise_std_rad_s, Ts)
    ss = np.zeros(SENSOR_STATE_SIZE)
    sensor_init(sp, ss, 0.0, w0)
    return FOCPackedRun(n, n_sub, Ts, x0, mp, m.pack(), fp, fs, kind, coef, cstate, sp, ss,
                        new_rng(scenario.seed), ref_k, ref_v, w0, load_k, load_v, M_load0, iq,
                        u_buf, st.U_dc, drive.pwm == "carrier")


def run_record(drive: FOCDrive, scenario: Scenario) -> dict[str, dict[str, Any]]:
    """Configuration-shaped provenance of a FOC run: scenario, ``[plant]`` (with the design
    torque constant ``k_T`` of the machine), ``[drive]`` and ``[machine]``."""
    mech = drive.mechanics
    p = mech.params
    rec = scenario.record()
    rec["plant"] = {"J_drive": p.J_drive, "J_load": p.J_load, "c_T": p.c_T, "d_T": p.d_T,
                    "k_T": drive.k_T, "backlash_deg": mech.backlash_deg,
                    "friction_coulomb_drive_Nm": mech.friction_coulomb_drive_Nm,
                    "friction_viscous_drive_Nms": mech.friction_viscous_drive_Nms,
                    "friction_coulomb_load_Nm": mech.friction_coulomb_load_Nm,
                    "friction_viscous_load_Nms": mech.friction_viscous_load_Nms}
    rec.update(drive.record())
    return rec


def flux_error(t: np.ndarray, psi: np.ndarray, psi_ref: float,
               magnetised_start: bool) -> dict[str, float | None]:
    """Rotor-flux error after magnetisation: max and rms of | |ψ_r| - Ψ_R* | (Vs).

    The window starts at t = 0 for a magnetised start, else at the first sample within
    :data:`FLUX_SETTLED_REL` of Ψ_R* (``t_magnetised_s``; None and errors None if never).
    """
    err = np.abs(psi - psi_ref)
    if magnetised_start:
        k0 = 0
    else:
        idx = np.flatnonzero(err <= FLUX_SETTLED_REL * psi_ref)
        if idx.size == 0:
            return {"flux_error": None, "flux_error_rms": None, "t_magnetised_s": None}
        k0 = int(idx[0])
    e = err[k0:]
    return {"flux_error": float(np.max(e)), "flux_error_rms": float(np.sqrt(np.mean(e**2))),
            "t_magnetised_s": float(t[k0])}


def simulate_foc(drive: FOCDrive, controller: Controller, scenario: Scenario, *,
                 excitation: np.ndarray | None = None) -> FOCResult:
    """Closed-loop run of the IM drive (see module docstring); signals of
    :data:`gpcdrive.sim.foc_kernel.OUT_NAMES` beyond the core ones go to ``extra``.

    The linear half of the verdict is that of the two-mass model with the machine's k_T and
    the scenario's dead time (the current loops are not in the linear model)."""
    run = build_foc_run(drive, controller, scenario, excitation=excitation)
    out = run.run()
    sig = dict(zip(fk.OUT_NAMES, out, strict=True))
    core = ("w_ref", "w_drive", "w_load", "w_meas", "M_shaft", "i_sq_ref", "twist")
    extra = {k: v for k, v in sig.items() if k not in core}
    # linear part: the mechanics with the machine's k_T; the closed PI current loops as a
    # first-order lag of their designed bandwidth after the scenario's dead time (sim.linear)
    lin = linear_max_pole_magnitude(
        drive.mechanics.params.replace(k_T=drive.k_T), controller,
        scenario.replace(current_loop="first_order",
                         current_bandwidth_hz=drive.current_bandwidth_hz))
    return FOCResult(
        t=np.arange(run.n_steps) * run.Ts, Ts=run.Ts, config=run_record(drive, scenario),
        extra=extra, linear_max_pole_magnitude=lin, **{k: sig[k] for k in core})


def foc_metrics(result: SimulationResult) -> dict[str, Any]:
    """The FOC-only metrics of a result holding ``extra["i_s_peak"]`` and ``extra["psi_R"]``
    (e.g. one read back with ``SimulationResult.from_npz``): ``peak_stator_current_A`` (max
    |i_s| over all RK4 sub-steps), ``flux_error`` / ``flux_error_rms`` / ``t_magnetised_s``
    (see :func:`flux_error`) and ``k_T_design`` (Nm/A)."""
    drive = result.config.get("drive", {})
    m: dict[str, Any] = {"peak_stator_current_A": float(np.max(result.extra["i_s_peak"]))}
    m.update(flux_error(result.t, np.asarray(result.extra["psi_R"]),
                        drive.get("psi_ref", 0.6), drive.get("start_magnetised", True)))
    m["k_T_design"] = result.config.get("plant", {}).get("k_T")
    return m


class FOCResult(SimulationResult):
    """:class:`SimulationResult` of the FOC drive; :meth:`metrics` adds :func:`foc_metrics`."""

    def metrics(self) -> dict[str, Any]:
        """Metrics of :func:`~gpcdrive.analysis.metrics.run_metrics` plus the FOC ones."""
        return {**super().metrics(), **foc_metrics(self)}

