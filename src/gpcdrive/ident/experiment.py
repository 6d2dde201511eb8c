"""Simulated identification experiments: the closed loop with an excitation, no hardware.

The configured drive (``sim.drive``: two-mass with the actuator ``sim.current_loop``, or the
induction machine with R-FOC, PWM delay and current loops) runs at the working point
``sim.w0`` held by a slow PI speed loop (``pi.tuning = 'bandwidth'`` at
``excite.speed_loop_bandwidth_hz``, on the configured plant); the excitation r is added to the
PI's output every period (the sum limited to the current limit) for ``excite.periods`` whole
periods. Friction, backlash, load steps and speed-sensor noise/encoder of the configuration
apply. What is recorded is what a drive's logger would see: r, the total i_sq*, the measured
motor speed and the true load speed.
"""

from __future__ import annotations

import numpy as np

from gpcdrive.config import Config
from gpcdrive.ident.dataio import ExperimentData
from gpcdrive.ident.excitation import Excitation
from gpcdrive.sim.simulate import simulate


def experiment_config(config: Config, n_samples: int) -> Config:
    """``config`` set up for an experiment of ``n_samples`` periods: slow PI speed loop at
    ``excite.speed_loop_bandwidth_hz``, constant reference ``sim.w0``, ``sim.t_end`` covering
    the samples."""
    s = config["sim"]
    return config.with_overrides({
        "sim.controller": "pi", "pi.tuning": "bandwidth",
        "pi.bandwidth_hz": config["excite"]["speed_loop_bandwidth_hz"],
        "sim.steps": [[0.0, s["w0"]]], "sim.t_end": (n_samples - 1) / config["control"]["fs"],
    })


def run_experiment(config: Config, excitation: Excitation | np.ndarray) -> ExperimentData:
    """Simulate the experiment of ``config`` with ``excitation`` (see module docstring).

    Parameters
    ----------
    config : Config
        The drive (``[plant]`` is the true plant, ``sim.J_load_ratio`` applies), ``sim.w0``,
        ``[excite]`` for the speed loop.
    excitation : Excitation or ndarray
        The designed excitation, or r (A) per sampling period.

    Returns
    -------
    ExperimentData

    Examples
    --------
    >>> from gpcdrive import config
    >>> from gpcdrive.ident.excitation import design_excitation
    >>> c = config.load(overrides=["excite.periods=2", "excite.period_s=0.1",
    ...                            "excite.f_min_hz=10"])
    >>> d = run_experiment(c, design_excitation(c))
    >>> d.n
    600
    """
    r = excitation.r if isinstance(excitation, Excitation) else np.asarray(excitation, float)
    ec = experiment_config(config, r.size)
    i_ref, w_m, w_l = _closed_loop(ec, r)
    n = r.size
    t = np.arange(n) / ec["control"]["fs"]
    return ExperimentData(t, r.copy(), i_ref[:n].copy(), w_m[:n].copy(), w_l[:n].copy())


def _closed_loop(ec: Config, r: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(i_sq*, measured motor speed, load speed) of the run of ``ec`` with excitation r."""
    res = simulate(ec.simulated_plant(), ec.controller(), ec.scenario(), excitation=r)
    return res.i_sq_ref, res.w_meas, res.w_load
