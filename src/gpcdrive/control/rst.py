"""Real-time GPC controllers with the a-posteriori limitation network (eq. 11, Fig. 3).

:class:`RSTController` runs the exact RST form: a fixed number of multiply-adds per period,
independent of N_p. :class:`TimeDomainGPC` runs the paper's law literally — the free response
over the whole horizon every period, O(N_p·n) — and is the reference the RST form is checked
against. Both call the numba kernels of :mod:`gpcdrive.control.kernels`, which the simulation
kernels call too.

Usage::

    ctl = RSTController(design, u_max=8.0, y0=40.0)
    u = ctl.step(y_measured, w)            # compute, limit to ±u_max, update

    u_req = ctl.compute(y_measured, w)     # or: apply your own limit …
    ctl.update(u_applied)                  # … and feed back what was realised
"""

from __future__ import annotations

import math

import numpy as np

from gpcdrive.control import kernels as k
from gpcdrive.design.gpc import GPCDesign
from gpcdrive.design.rst import RST
from gpcdrive.errors import ParameterError


def _check_limits(u_max: float, u_min: float | None) -> tuple[float, float]:
    try:
        hi = float(u_max)
    except (TypeError, ValueError):
        raise ParameterError("control.i_max", u_max, "a finite number > 0 (A)") from None
    if not (math.isfinite(hi) and hi > 0):
        raise ParameterError("control.i_max", u_max, "a finite number > 0 (A)")
    lo = -hi if u_min is None else float(u_min)
    if not (math.isfinite(lo) and lo < hi):
        raise ParameterError("u_min", u_min, f"a finite number < u_max = {hi}")
    return lo, hi


class _Runtime:
    """Shared Python interface of the two runtime forms."""

    _state: np.ndarray

    def __init__(self, u_max: float, u_min: float | None, y0: float, u0: float) -> None:
        self._limits = _check_limits(u_max, u_min)
        self.reset(y0, u0)

    def reset(self, y0: float = 0.0, u0: float = 0.0) -> None:
        """Bumpless (re)start in steady state at speed y0 with output u0; clears the fault."""
        lo, hi = self._limits
        if not (math.isfinite(y0) and math.isfinite(u0)):
            raise ParameterError("y0, u0", (y0, u0), "finite numbers")
        self._init(float(y0), min(max(float(u0), lo), hi), lo, hi)

    def set_limit(self, u_max: float, u_min: float | None = None) -> None:
        """Change the output limit to [u_min, u_max] (default symmetric ±u_max)."""
        lo, hi = _check_limits(u_max, u_min)
        self._limits = (lo, hi)
        self._state[k.U_LO] = lo
        self._state[k.U_HI] = hi

    @property
    def u(self) -> float:
        """Last realised output u(t-1) (A)."""
        return float(self._state[k.U_PREV])

    @property
    def fault(self) -> bool:
        """True once a non-finite measurement, reference or output was seen (until reset)."""
        return bool(self._state[k.FAULT])

    @property
    def fault_count(self) -> int:
        """Number of periods held because of a fault."""
        return int(self._state[k.FAULT_COUNT])

    @property
    def limits(self) -> tuple[float, float]:
        """Output limits (u_min, u_max) (A)."""
        return self._limits

    @property
    def state(self) -> np.ndarray:
        """The running state array (a view; for the simulation kernels)."""
        return self._state

    def run(self, y: np.ndarray, w: np.ndarray) -> np.ndarray:
        """Step through the measurement/reference sequences, returning the outputs."""
        y = np.asarray(y, dtype=float)
        w = np.broadcast_to(np.asarray(w, dtype=float), y.shape)
        return np.array([self.step(yi, wi) for yi, wi in zip(y, w, strict=True)])

    def _init(self, y0: float, u0: float, lo: float, hi: float) -> None:
        raise NotImplementedError


class RSTController(_Runtime):
    """The GPC in exact RST form with the limitation network; cost per period independent of N_p.

    Parameters
    ----------
    design : GPCDesign or RST
        The designed controller.
    u_max : float
        Output limit i_sq,max (A); the output is limited to [u_min, u_max].
    u_min : float, optional
        Lower limit (default ``-u_max``).
    y0, u0 : float
        Initial steady state: speed (rad/s) and output (A).
    """

    def __init__(self, design: GPCDesign | RST, u_max: float = 8.0, u_min: float | None = None,
                 y0: float = 0.0, u0: float = 0.0) -> None:
        rst = design.rst if isinstance(design, GPCDesign) else design
        self.rst = rst
        dev = rst.deviation_form()
        self.coef = k.rst_pack(dev["gT1"], dev["T"], dev["Gamma"], dev["St"], dev["gTt"])
        self._state = np.zeros(k.rst_state_size(self.coef))
        super().__init__(u_max, u_min, y0, u0)

    def _init(self, y0: float, u0: float, lo: float, hi: float) -> None:
        k.rst_init(self.coef, self._state, y0, u0, lo, hi)

    def compute(self, y: float, w: float) -> float:
        """Requested output for measurement y (rad/s) and reference w (rad/s), not limited."""
        return k.rst_compute(self.coef, self._state, y, w)

    def update(self, u_realised: float) -> None:
        """Record the output actually applied in this period."""
        k.rst_update(self.coef, self._state, u_realised)

    def step(self, y: float, w: float) -> float:
        """compute → limit → update; returns the limited output (A)."""
        return k.rst_step(self.coef, self._state, y, w)


class TimeDomainGPC(_Runtime):
    """The paper's literal law (eq. 10) with the limitation network (eq. 11); O(N_p) per period.

    Same parameters and interface as :class:`RSTController`.
    """

    def __init__(self, design: GPCDesign, u_max: float = 8.0, u_min: float | None = None,
                 y0: float = 0.0, u0: float = 0.0) -> None:
        self.design = design
        self.F, self.Gm = design.free_response_matrices()
        self.K = np.ascontiguousarray(design.K)
        self.T = np.ascontiguousarray(design.T)
        self._state = np.zeros(k.td_state_size(self.F, self.Gm, self.T))
        super().__init__(u_max, u_min, y0, u0)

    def _init(self, y0: float, u0: float, lo: float, hi: float) -> None:
        k.td_init(self.T, self.F, self.Gm, self._state, y0, u0, lo, hi)

    def compute(self, y: float, w: float) -> float:
        """Requested output, not limited."""
        return k.td_compute(self.K, self.F, self.Gm, self.T, self._state, y, w)

    def update(self, u_realised: float) -> None:
        """Record the output actually applied in this period."""
        k.td_update(self.F, self.Gm, self.T, self._state, u_realised)

    def step(self, y: float, w: float) -> float:
        """compute → limit → update; returns the limited output (A)."""
        return k.td_step(self.K, self.F, self.Gm, self.T, self._state, y, w)
