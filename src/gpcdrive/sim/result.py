"""SimulationResult: the named, SI-unit time series of one closed-loop run.

Arrays (all sampled at ``t_k = k Ts``): ``t`` (s), ``w_ref``, ``w_drive``, ``w_load``,
``w_meas`` (rad/s), ``M_shaft`` (Nm), ``i_sq_ref`` (A), ``twist`` (rad); drive-specific
signals go to ``extra`` (the two-mass kernel adds ``i_sq`` (A) and ``M_load`` (Nm); the FOC
drive adds stator currents, flux …). Compute here, plot in :mod:`gpcdrive.report.timeplots`.
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gpcdrive.fileio import atomic_write

CORE_SIGNALS = ("t", "w_ref", "w_drive", "w_load", "w_meas", "M_shaft", "i_sq_ref", "twist")
UNITS = {"t": "s", "w_ref": "rad/s", "w_drive": "rad/s", "w_load": "rad/s", "w_meas": "rad/s",
         "M_shaft": "Nm", "i_sq_ref": "A", "twist": "rad", "i_sq": "A", "M_load": "Nm",
         # the FOC drive's extra signals (sim.foc_kernel.OUT_NAMES)
         "M_motor": "Nm", "i_sd_ref": "A", "i_sq_limit": "A", "i_sd": "A", "i_sd_est": "A",
         "i_sq_est": "A", "i_s_peak": "A", "psi_R": "Vs", "psi_R_est": "Vs", "theta": "rad",
         "theta_est": "rad", "u_sd": "V", "u_sq": "V", "u_saturated": "0/1"}
"""Unit of every signal a simulation records (the CSV header is ``name [unit]``)."""


@dataclass(eq=False)
class SimulationResult:
    """Time series of one run (SI units) with its sampling time and configuration.

    Parameters
    ----------
    t : ndarray
        Sampling instants (s), one per control period.
    w_ref : ndarray
        Speed reference (rad/s).
    w_drive, w_load : ndarray
        True motor-side and load-side speeds (rad/s).
    w_meas : ndarray
        Measured motor speed the controller saw (rad/s).
    M_shaft : ndarray
        Shaft torque (Nm).
    i_sq_ref : ndarray
        q-current reference, the controller's limited output (A).
    twist : ndarray
        Shaft twist angle (rad).
    Ts : float
        Sampling time (s).
    config : dict
        The run's settings (``config["sim"]`` holds ``steps`` and ``w0`` for the metrics).
    extra : dict of ndarray
        Further signals of the run (e.g. the FOC's), each with ``t``'s length last.
    linear_max_pole_magnitude : float, optional
        Largest closed-loop pole magnitude of the simulated loop's linear part.

    Examples
    --------
    >>> import gpcdrive as g
    >>> plant = g.TwoMassParams.kiel2010()
    >>> d = g.design_gpc(g.discretize(plant, 1 / 3000, 1), g.GPCSettings(N_p=150))
    >>> r = g.simulate(plant, d, g.Scenario(t_end=0.1, w0=40.0, steps=[(0.01, 41.0)]))
    >>> r.t.size == r.w_drive.size == r.i_sq_ref.size, r.Ts == 1 / 3000
    (True, True)
    """

    t: np.ndarray
    w_ref: np.ndarray
    w_drive: np.ndarray
    w_load: np.ndarray
    w_meas: np.ndarray
    M_shaft: np.ndarray
    i_sq_ref: np.ndarray
    twist: np.ndarray
    Ts: float
    config: dict[str, Any] = field(default_factory=dict)
    extra: dict[str, np.ndarray] = field(default_factory=dict)
    linear_max_pole_magnitude: float | None = None
    """Largest closed-loop pole magnitude of the simulated loop's linear part (see
    :func:`gpcdrive.sim.simulate.linear_loop`); None if unknown. The run verdict
    (:mod:`gpcdrive.analysis.verdict`) requires it < 1."""

    def __post_init__(self) -> None:
        n = np.asarray(self.t).size
        for name in CORE_SIGNALS:
            a = np.asarray(getattr(self, name), dtype=np.float64)
            if a.shape != (n,):
                raise ValueError(f"SimulationResult.{name} has shape {a.shape}, "
                                 f"should be ({n},) like t")
            setattr(self, name, a)
        for name, a in self.extra.items():
            if np.asarray(a).shape[-1:] != (n,):
                raise ValueError(f"SimulationResult.extra[{name!r}] has shape "
                                 f"{np.asarray(a).shape}, should end in {n}")

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.t.size)

    def columns(self) -> dict[str, np.ndarray]:
        """All 1-D signals by name: the core ones, then ``extra``."""
        cols = {name: getattr(self, name) for name in CORE_SIGNALS}
        for name, a in self.extra.items():
            a = np.asarray(a)
            if a.ndim == 1:
                cols[name] = a
            else:
                for i, row in enumerate(a.reshape(-1, self.n)):
                    cols[f"{name}_{i}"] = row
        return cols

    def csv_text(self) -> str:
        """CSV text: one header line ``name [unit]`` per column, then one row per sample."""
        cols = self.columns()
        header = ",".join(f"{k} [{UNITS[k]}]" if k in UNITS else k for k in cols)
        buf = io.StringIO()
        np.savetxt(buf, np.column_stack(list(cols.values())), delimiter=",", fmt="%.10g",
                   header=header, comments="")
        return buf.getvalue()

    def to_csv(self, path: str | Path) -> Path:
        """Write :meth:`csv_text` to ``path`` (atomically); returns the path."""
        p = Path(path)
        atomic_write(p, self.csv_text().encode())
        return p

    def npz_bytes(self) -> bytes:
        """NPZ archive of every signal plus ``Ts`` and the configuration (as JSON text)."""
        buf = io.BytesIO()
        arrays = {name: getattr(self, name) for name in CORE_SIGNALS}
        arrays.update({f"extra__{k}": np.asarray(v) for k, v in self.extra.items()})
        if self.linear_max_pole_magnitude is not None:
            arrays["linear_max_pole_magnitude"] = np.float64(self.linear_max_pole_magnitude)
        np.savez(buf, Ts=np.float64(self.Ts), config_json=np.array(json.dumps(self.config)),
                 **arrays)
        return buf.getvalue()

    def to_npz(self, path: str | Path) -> Path:
        """Write :meth:`npz_bytes` to ``path`` (atomically); returns the path."""
        p = Path(path)
        atomic_write(p, self.npz_bytes())
        return p

    @classmethod
    def from_npz(cls, path: str | Path) -> SimulationResult:
        """Read a result written by :meth:`to_npz`."""
        with np.load(path, allow_pickle=False) as z:
            kw = {name: z[name] for name in CORE_SIGNALS}
            extra = {k[len("extra__"):]: z[k] for k in z.files if k.startswith("extra__")}
            lin = (float(z["linear_max_pole_magnitude"])
                   if "linear_max_pole_magnitude" in z.files else None)
            return cls(**kw, Ts=float(z["Ts"]), config=json.loads(str(z["config_json"])),
                       extra=extra, linear_max_pole_magnitude=lin)

    def metrics(self) -> dict[str, Any]:
        """Step metrics, see :func:`gpcdrive.analysis.metrics.run_metrics`."""
        # delegated upwards like plot(): metrics are a function of a result (analysis layer,
        # above sim); the import is deferred so that sim does not depend on analysis
        from gpcdrive.analysis.metrics import run_metrics  # noqa: PLC0415

        tol = self.config.get("sim", {}).get("stable_tol_pct", 10.0)
        return run_metrics(self, stable_tol_pct=tol)

    def plot(self, **kwargs: Any) -> Any:  # matplotlib.figure.Figure (sim/ never imports it)
        """Fig. 7-style figure (speed, i_sq*, shaft torque); see report.timeplots."""
        # lazy: numeric modules do not import matplotlib
        from gpcdrive.report.timeplots import plot_time_response  # noqa: PLC0415

        return plot_time_response(self, **kwargs)
