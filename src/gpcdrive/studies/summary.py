"""The summaries the CLI prints as JSON, as library functions (CLI, app and report share them)."""

from __future__ import annotations

from typing import Any

import numpy as np

from gpcdrive.config import Config
from gpcdrive.design.gpc import GPCDesign


def design_summary(c: Config, d: GPCDesign) -> dict[str, Any]:
    """The JSON object of ``gpcdrive design --json``."""
    p = c.plant()
    rst = d.rst
    poles = rst.poles()
    tcs = p.time_constants(c["plant"]["speed_rated_rad_s"], c["plant"]["torque_rated_Nm"])
    return {
        "resonance_hz": p.resonance_hz,
        "antiresonance_hz": p.antiresonance_hz,
        "resonance_damping": p.resonance_damping,
        "time_constants_s": tcs,
        "Np_min": p.n_p_min(d.Ts, c["plant"]["speed_rated_rad_s"], c["plant"]["torque_rated_Nm"]),
        "Ts": d.Ts,
        "d": d.model.d,
        "N1": d.N1,
        "N2": d.N2,
        "Nu": d.settings.N_u,
        "A": d.model.A,
        "B": d.model.B,
        "T": d.T,
        "K": d.K,
        "reference_gain": d.reference_gain,
        "R": rst.R,
        "S": rst.S,
        "closed_loop_poles": [[float(z.real), float(z.imag)] for z in poles],
        "max_pole_magnitude": float(np.max(np.abs(poles))),
        "stable": bool(np.max(np.abs(poles)) < 1.0),
        "integral_action_residual": rst.integral_action_residual,
    }
