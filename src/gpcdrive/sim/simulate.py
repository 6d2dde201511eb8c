"""The closed-loop simulation: plant + controller + scenario → packed arrays → kernel → result.

``simulate(plant, controller, scenario)`` runs the speed loop of ``scenario``
(:class:`~gpcdrive.sim.scenario.Scenario`) around

* a two-mass plant — :class:`~gpcdrive.plant.TwoMassParams` or, with backlash and friction,
  :class:`~gpcdrive.plant.nonlinear.NonlinearTwoMass` — driven through the actuator model
  ``scenario.current_loop`` (dead time, optionally a first-order current lag), or the
  induction-machine drive :class:`~gpcdrive.sim.foc_sim.FOCDrive`;
* the speed controller — a :class:`~gpcdrive.design.GPCDesign` or an
  :class:`~gpcdrive.design.RST` (run in its exact RST form) or a
  :class:`~gpcdrive.control.pi.PIController` (its gains and filters) — limited to
  ±``scenario.i_max_A`` by the limitation network; its sampling time is the run's.

The run starts in steady state at ``scenario.w0`` (see :mod:`gpcdrive.sim.setup`). The
configuration-driven entry point above this is :meth:`gpcdrive.config.Config.simulate`.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gpcdrive.errors import ParameterError
from gpcdrive.plant.nonlinear import NonlinearTwoMass
from gpcdrive.plant.two_mass import TwoMassParams
from gpcdrive.sim import kernels as sk
from gpcdrive.sim.foc_sim import FOCDrive, simulate_foc
from gpcdrive.sim.linear import linear_loop, linear_max_pole_magnitude
from gpcdrive.sim.result import SimulationResult
from gpcdrive.sim.scenario import Scenario
from gpcdrive.sim.sensors import SENSOR_STATE_SIZE, new_rng, pack_sensor
from gpcdrive.sim.setup import Controller, as_mechanics, controller_parts, mechanics_setup

Plant = TwoMassParams | NonlinearTwoMass | FOCDrive
"""What :func:`simulate` accepts as the plant."""

__all__ = ["Controller", "PackedRun", "Plant", "linear_loop", "linear_max_pole_magnitude",
           "pack_two_mass", "simulate", "scratch_signals", "simulate_two_mass",
           "time_axis"]


@dataclass
class PackedRun:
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

    def run(self, out: np.ndarray | None = None) -> np.ndarray:
        """Run the kernel; returns the signal array ``(N_SIG, n_steps)`` (``out`` if given:
        a C-contiguous float64 array of that shape, overwritten; a batch reuses one)."""
        shape = (sk.N_SIG, self.n_steps)
        if out is None:
            out = np.empty(shape)
        elif out.shape != shape or out.dtype != np.float64 or not out.flags.c_contiguous:
            raise ParameterError("out", f"array of shape {out.shape}",
                                 f"a C-contiguous float64 array of shape {shape}")
        ss = np.zeros(SENSOR_STATE_SIZE)
        ast = np.zeros(sk.act_state_size(self.ap))
        sk.run_two_mass(*self.kernel_args(), out, ss, ast)
        return out


def excitation_array(excitation: np.ndarray | None) -> np.ndarray:
    """``excitation`` as a contiguous 1-D float64 array (empty for None); raises
    :class:`ParameterError` unless 1-D and finite.

    Parameters
    ----------
    excitation : array_like or None
        Per-period excitation (A).

    Returns
    -------
    numpy.ndarray
        Contiguous float64, 1-D.
    """
    if excitation is None:
        return np.zeros(0)
    r = np.ascontiguousarray(excitation, dtype=np.float64)
    if r.ndim != 1 or not np.all(np.isfinite(r)):
        raise ParameterError("excitation", f"array of shape {r.shape}",
                             "a 1-D array of finite values (A)")
    return r


def pack_two_mass(plant: TwoMassParams | NonlinearTwoMass, controller: Controller,
                  scenario: Scenario, excitation: np.ndarray | None = None) -> PackedRun:
    """Pack the kernel arguments of a two-mass run (see module docstring); ``excitation``
    (A, one value per period from k = 0) is added to the speed controller's output
    (identification experiments).

    Parameters
    ----------
    plant : TwoMassParams or NonlinearTwoMass
        The two-mass plant (backlash and friction with NonlinearTwoMass).
    controller : GPCDesign, RST or PIController
        The speed controller.
    scenario : Scenario
        The run.
    excitation : ndarray, optional
        Added to the speed controller's output, one value per period from k = 0 (A).

    Returns
    -------
    PackedRun
        The kernel arguments; ``.run()`` runs the kernel.

    Examples
    --------
    >>> import gpcdrive as g
    >>> p = g.TwoMassParams.kiel2010()
    >>> d = g.design_gpc(g.discretize(p, Ts=1 / 3000, d=1), g.GPCSettings())
    >>> run = pack_two_mass(p, d, g.Scenario(t_end=0.1, steps=[(0.01, 45.0)]))
    >>> run.n_steps, run.run().shape
    (301, (9, 301))
    """
    mech = as_mechanics(plant)
    kind, coef, cstate, Ts = controller_parts(controller, scenario.w_max_rad_s)
    ms = mechanics_setup(mech, scenario, Ts)
    p = ms.plant
    ap = sk.act_pack(p.k_T, scenario.dead_time, scenario.current_loop == "first_order",
                     scenario.current_bandwidth_hz)
    sp = pack_sensor(scenario.encoder_lines, scenario.noise_std_rad_s, Ts)
    i_max = scenario.i_max_A
    u0 = ms.M_motor0 / p.k_T
    if abs(u0) > i_max:
        raise ParameterError("sim.w0", ms.w0, f"a speed held with |i_sq| <= control.i_max = "
                             f"{i_max} A (friction and load need {abs(u0):.4g} A)")
    sk.ctl_init(kind, coef, cstate, ms.w0, u0, -i_max, i_max)
    return PackedRun(ms.n_steps, scenario.substeps, Ts, ms.mp, ap, sp, kind, coef, cstate,
                     ms.ref_k, ms.ref_v, ms.w0, ms.load_k, ms.load_v, ms.M_load0, ms.x0, 0.0,
                     new_rng(scenario.seed), excitation_array(excitation))


def run_record(plant: Plant, scenario: Scenario) -> dict[str, dict[str, Any]]:
    """Configuration-shaped provenance of an object-level run (``SimulationResult.config``):
    the scenario's keys and the mechanics' ``[plant]`` keys.

    Parameters
    ----------
    plant : TwoMassParams, NonlinearTwoMass or FOCDrive
        The simulated plant.
    scenario : Scenario
        The run.

    Returns
    -------
    dict
        ``{section: {key: value}}`` like a configuration.
    """
    rec = scenario.record()
    mech = plant.mechanics if isinstance(plant, FOCDrive) else as_mechanics(plant)
    p = mech.params
    rec["plant"] = {"J_drive": p.J_drive, "J_load": p.J_load, "c_T": p.c_T, "d_T": p.d_T,
                    "k_T": p.k_T, "backlash_deg": mech.backlash_deg,
                    "friction_coulomb_drive_Nm": mech.friction_coulomb_drive_Nm,
                    "friction_viscous_drive_Nms": mech.friction_viscous_drive_Nms,
                    "friction_coulomb_load_Nm": mech.friction_coulomb_load_Nm,
                    "friction_viscous_load_Nms": mech.friction_viscous_load_Nms}
    return rec


_scratch = threading.local()
_axes: dict[tuple[int, float], np.ndarray] = {}
_axes_lock = threading.Lock()
AXES_CACHE_SIZE = 64


def scratch_signals(n_steps: int) -> np.ndarray:
    """This thread's scratch signal array ``(N_SIG, n_steps)``, for runs whose signals are
    read and dropped before the next run in the same thread (a batch's rows): one array per
    thread instead of a fresh 9·n_steps·8 bytes (and their page faults) per run.

    Parameters
    ----------
    n_steps : int
        Number of periods.

    Returns
    -------
    numpy.ndarray
        Overwritten by the next call in this thread.

    Examples
    --------
    >>> scratch_signals(301) is scratch_signals(301), scratch_signals(301).shape
    (True, (9, 301))
    """
    buf = getattr(_scratch, "buf", None)
    if buf is None or buf.shape[1] != n_steps:
        buf = np.empty((sk.N_SIG, n_steps))
        _scratch.buf = buf
    return buf


def time_axis(n_steps: int, Ts: float) -> np.ndarray:
    """``np.arange(n_steps) * Ts`` (s), read-only and shared per process (the same numbers).

    Parameters
    ----------
    n_steps : int
        Number of samples.
    Ts : float
        Sampling time (s).

    Returns
    -------
    numpy.ndarray
        Read-only sampling instants.

    Examples
    --------
    >>> bool((time_axis(4, 0.5) == [0.0, 0.5, 1.0, 1.5]).all())
    True
    """
    key = (int(n_steps), float(Ts))
    t = _axes.get(key)
    if t is None:
        t = np.arange(key[0]) * key[1]
        t.flags.writeable = False
        with _axes_lock:  # threads (Dask) insert and evict one at a time
            _axes[key] = t
            while len(_axes) > AXES_CACHE_SIZE:
                _axes.pop(next(iter(_axes)), None)
    return t


def simulate_two_mass(plant: TwoMassParams | NonlinearTwoMass, controller: Controller,
                      scenario: Scenario, excitation: np.ndarray | None = None
                      ) -> SimulationResult:
    """Closed-loop run of a two-mass plant (see :func:`simulate`).

    Parameters
    ----------
    plant : TwoMassParams or NonlinearTwoMass
        The two-mass plant (backlash and friction with NonlinearTwoMass).
    controller : GPCDesign, RST or PIController
        The speed controller.
    scenario : Scenario
        The run.
    excitation : ndarray, optional
        Added to the speed controller's output, one value per period from k = 0 (A).

    Returns
    -------
    SimulationResult
        The recorded signals.
    """
    run = pack_two_mass(plant, controller, scenario, excitation)
    out = run.run()
    sig = dict(zip(sk.SIGNAL_NAMES, out, strict=True))
    return SimulationResult(
        t=np.arange(run.n_steps) * run.Ts, w_ref=sig["w_ref"], w_drive=sig["w_drive"],
        w_load=sig["w_load"], w_meas=sig["w_meas"], M_shaft=sig["M_shaft"],
        i_sq_ref=sig["i_sq_ref"], twist=sig["twist"], Ts=run.Ts,
        config=run_record(plant, scenario),
        extra={"i_sq": sig["i_sq"], "M_load": sig["M_load"]},
        linear_max_pole_magnitude=linear_max_pole_magnitude(as_mechanics(plant).params,
                                                            controller, scenario),
    )


def simulate(plant: Plant, controller: Controller, scenario: Scenario | None = None, *,
             excitation: np.ndarray | None = None) -> SimulationResult:
    """Closed-loop simulation of ``plant`` under ``controller`` for ``scenario``.

    Parameters
    ----------
    plant : TwoMassParams, NonlinearTwoMass or FOCDrive
        The simulated plant (it may differ from the controller's design model: mismatch).
    controller : GPCDesign, RST or PIController
        The speed controller; its sampling time is the run's.
    scenario : Scenario, optional
        The run (default :class:`Scenario()`).
    excitation : ndarray, optional
        Added to the speed controller's output (A), one value per period from k = 0, the sum
        limited to ±i_max_A; the controller sees it only through the plant (identification).

    Returns
    -------
    SimulationResult
        Signals at the sampling instants; ``result.metrics()`` gives the step metrics.
        ``result.config`` records the scenario and plant as configuration-shaped data.

    Examples
    --------
    >>> import gpcdrive as g
    >>> plant = g.TwoMassParams.kiel2010()
    >>> design = g.design_gpc(g.discretize(plant, Ts=1 / 3000, d=1), g.GPCSettings())
    >>> r = g.simulate(plant, design, g.Scenario(t_end=0.3, w0=40.0,
    ...                                          steps=[(0.01, 50.0)], i_max_A=8.0))
    >>> r.n, float(r.w_ref[-1]), bool(r.w_drive[-1] > 45.0)   # 0.3 s: still settling
    (901, 50.0, True)
    """
    sc = Scenario() if scenario is None else scenario
    if not isinstance(sc, Scenario):
        raise ParameterError("scenario", scenario, "a Scenario")
    if isinstance(plant, FOCDrive):
        return simulate_foc(plant, controller, sc, excitation=excitation)
    return simulate_two_mass(plant, controller, sc, excitation)
