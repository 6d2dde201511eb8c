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

Glitches: a measurement or reference that is not finite or beyond the plausibility bound
``y_max`` (|y| > y_max, rad/s) is not used: the state is held and the output kept (fault flag
and counter). The realised output is clamped to the limits before it enters the state. So the
state stays within :func:`state_bound`, cannot overflow, and the controller is back on its
normal recursion in the first period with a plausible sample (docs/codegen.md).
"""

from __future__ import annotations

import math

import numpy as np
from numba.core.errors import TypingError

from gpcdrive import poly
from gpcdrive.control import kernels as k
from gpcdrive.control.limits import I_MAX, check_i_max
from gpcdrive.design.gpc import GPCDesign
from gpcdrive.design.rst import RST
from gpcdrive.errors import ParameterError


def _check_limits(u_max: float, u_min: float | None) -> tuple[float, float]:
    hi = check_i_max(u_max)
    lo = -hi if u_min is None else float(u_min)
    if not (math.isfinite(lo) and lo < hi):
        raise ParameterError("u_min", u_min, f"a finite number < u_max = {hi}")
    return lo, hi


Y_MAX_DEFAULT = k.Y_MAX_DEFAULT
# largest admissible worst-case state magnitude: far below overflow in float (3.4e38) too
_STATE_LIMIT = 1e30


def inverse_T_l1(T: np.ndarray) -> float:
    """``||1/T||₁``, the l1 norm of the impulse response of 1/T(z^-1) (T monic, stable).

    Parameters
    ----------
    T : ndarray
        Monic polynomial in z^-1 with its roots inside the unit circle.

    Returns
    -------
    float
        Σ |h_i| of the impulse response h of 1/T (truncated where ρ^n < e^-60).

    Examples
    --------
    >>> round(inverse_T_l1(np.array([1.0, -0.5])), 12)   # Σ 0.5^i
    2.0
    """
    T = np.asarray(T, float)
    if T.size == 1:
        return 1.0 / abs(T[0])
    rho = float(np.max(np.abs(np.roots(T))))
    if not rho < 1.0:
        raise ParameterError("T", list(T), "a stable T polynomial (roots inside |z| < 1)")
    decay = -math.log(rho) if rho > 0.0 else math.inf  # rho = 0: 1/T is a finite series
    n = int(min(2_000_000, 60.0 / max(decay, 1e-12) + 10 * T.size))
    h = poly.series([1.0], T, n)
    return float(np.sum(np.abs(h)))


def state_bound(rst: RST, y_max: float, u_abs_max: float) -> float:
    """Worst-case |v| of the RST increment recursion for |y|, |w| <= y_max (rad/s) and
    realised outputs |u| <= u_abs_max (A); every other state entry is smaller (A or rad/s).

    From ``T v = gT1 (w - y) - S̃ Δy + gT̃ Δw - z^-1 Γ̄ a`` with |w - y|, |Δy|, |Δw| <= 2 y_max
    and |a| <= 2 u_abs_max: ``|v| <= ||1/T||₁ (2 y_max (|gT1| + Σ|S̃| + Σ|gT̃|) + 2 u_abs_max
    Σ|Γ̄|)``.

    Parameters
    ----------
    rst : RST
        The controller.
    y_max : float
        Plausibility bound on |y| and |w| (rad/s).
    u_abs_max : float
        Bound on |u| (A).

    Returns
    -------
    float
        The bound on |v| (A).

    Examples
    --------
    >>> import gpcdrive as g
    >>> d = g.design_gpc(g.discretize(g.TwoMassParams.kiel2010(), 1 / 3000, 1),
    ...                  g.GPCSettings(N_p=150))
    >>> state_bound(d.rst, 1e4, 8.0) < 1e12
    True
    """
    dev = rst.deviation_form()
    s_in = (abs(float(dev["gT1"])) + float(np.sum(np.abs(dev["St"])))
            + float(np.sum(np.abs(dev["gTt"]))))
    s_a = float(np.sum(np.abs(dev["Gamma"])))
    return inverse_T_l1(np.asarray(dev["T"], float)) * (2.0 * y_max * s_in
                                                        + 2.0 * u_abs_max * s_a)


def check_y_max(y_max: object, per_rad_s: float) -> float:
    """A plausibility bound y_max (rad/s): finite, > 0, and small enough that the worst-case
    state (``per_rad_s`` A per rad/s of bound) stays below 1e30 (no overflow, in float too).

    Parameters
    ----------
    y_max : float
        The bound to check (rad/s).
    per_rad_s : float
        Worst-case state magnitude per rad/s of bound (e.g. ``state_bound(rst, 1.0, 0.0)``).

    Returns
    -------
    float
        ``y_max`` as a float.
    """
    try:
        b = float(y_max)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        b = math.nan
    top = _STATE_LIMIT / per_rad_s if per_rad_s > 0 else math.inf
    if isinstance(y_max, bool) or not (math.isfinite(b) and 0 < b <= top):
        raise ParameterError("control.w_max_rad_s", y_max,
                             f"a number in (0, {top:.3g}] rad/s (plausibility bound on the "
                             "measured speed and the reference)")
    return b


def _not_numbers(field: str, value: object) -> ParameterError:
    """The one-line error for a runtime call with non-numeric arguments (instead of numba's
    multi-line TypingError); raised only after the kernel refused them (no cost per step)."""
    return ParameterError(field, value, "real numbers (float or int; rad/s for y and w, A for "
                                        "u_realised)")


class _Runtime:
    """Shared Python interface of the two runtime forms."""

    _state: np.ndarray
    y_max: float

    def __init__(self, u_max: float, u_min: float | None, y0: float, u0: float) -> None:
        self._limits = _check_limits(u_max, u_min)
        self.reset(y0, u0)

    def reset(self, y0: float = 0.0, u0: float = 0.0) -> None:
        """Bumpless (re)start in steady state at speed y0 with output u0; clears the fault.

        y0 must be finite with |y0| <= ``y_max``; u0 finite (it is clipped to the limits).
        """
        lo, hi = self._limits
        try:
            y0f, u0f = float(y0), float(u0)
        except (TypeError, ValueError):
            raise ParameterError("y0, u0", (y0, u0), "finite numbers") from None
        if not abs(y0f) <= self.y_max:
            raise ParameterError("y0", y0, f"a finite speed with |y0| <= y_max = {self.y_max:g}"
                                 " rad/s (the plausibility bound)")
        if not math.isfinite(u0f):
            raise ParameterError("u0", u0, "a finite number (A)")
        self._init(y0f, min(max(u0f, lo), hi), lo, hi)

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

    def step(self, y: float, w: float) -> float:
        """compute → limit → update; returns the limited output (A)."""
        raise NotImplementedError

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
    y_max : float
        Plausibility bound on |y| and |w| (rad/s); samples beyond it (or not finite) are held
        like a fault. Default :data:`Y_MAX_DEFAULT` (1e4 rad/s); ``Config`` users get
        ``control.w_max_rad_s`` (default 4 × ``plant.speed_rated_rad_s``).

    Examples
    --------
    >>> import gpcdrive as g
    >>> d = g.design_gpc(g.discretize(g.TwoMassParams.kiel2010(), 1 / 3000, 1),
    ...                  g.GPCSettings(N_p=150))
    >>> c = RSTController(d, u_max=8.0, y0=40.0)
    >>> c.step(1e300, 40.0) == 0.0 and c.fault     # implausible sample: held, flagged
    True
    >>> c.step(40.0, 40.0)                          # and back on the normal recursion
    0.0
    """

    def __init__(self, design: GPCDesign | RST, u_max: float = I_MAX.default,
                 u_min: float | None = None,
                 y0: float = 0.0, u0: float = 0.0, y_max: float = Y_MAX_DEFAULT) -> None:
        rst = design.rst if isinstance(design, GPCDesign) else design
        self.rst = rst
        self.y_max = check_y_max(y_max, state_bound(rst, 1.0, 0.0))
        dev = rst.deviation_form()
        T, G, St, gTt = (np.asarray(dev[n], float) for n in ("T", "Gamma", "St", "gTt"))
        self.coef = k.rst_pack(float(dev["gT1"]), T, G, St, gTt, self.y_max)
        self._state = np.zeros(k.rst_state_size(self.coef))
        super().__init__(u_max, u_min, y0, u0)

    def _init(self, y0: float, u0: float, lo: float, hi: float) -> None:
        k.rst_init(self.coef, self._state, y0, u0, lo, hi)

    def compute(self, y: float, w: float) -> float:
        """Requested output for measurement y (rad/s) and reference w (rad/s), not limited."""
        try:
            return k.rst_compute(self.coef, self._state, y, w)
        except TypingError:
            raise _not_numbers("y, w", (y, w)) from None

    def update(self, u_realised: float) -> None:
        """Record the output actually applied in this period."""
        try:
            k.rst_update(self.coef, self._state, u_realised)
        except TypingError:
            raise _not_numbers("u_realised", u_realised) from None

    def step(self, y: float, w: float) -> float:
        """compute → limit → update; returns the limited output (A)."""
        try:
            return k.rst_step(self.coef, self._state, y, w)
        except TypingError:
            raise _not_numbers("y, w", (y, w)) from None


class TimeDomainGPC(_Runtime):
    """The paper's literal law (eq. 10) with the limitation network (eq. 11); O(N_p) per period.

    Same interface as :class:`RSTController`; the RST form is the same law, so both give the
    same outputs up to rounding (amplified by the law's conditioning: ~1e-9 A here).

    Parameters
    ----------
    design : GPCDesign
        The designed controller (its gain vector K and free-response terms).
    u_max : float
        Output limit i_sq,max (A); the output is limited to [u_min, u_max].
    u_min : float, optional
        Lower limit (default ``-u_max``).
    y0, u0 : float
        Initial steady state: speed (rad/s) and output (A).
    y_max : float
        Plausibility bound on |y| and |w| (rad/s), as for :class:`RSTController`.

    Examples
    --------
    >>> import gpcdrive as g
    >>> d = g.design_gpc(g.discretize(g.TwoMassParams.kiel2010(), 1 / 3000, 1),
    ...                  g.GPCSettings(N_p=150))
    >>> lit, rst = TimeDomainGPC(d, y0=40.0), RSTController(d, y0=40.0)
    >>> u = [(lit.step(y, 41.0), rst.step(y, 41.0)) for y in (40.0, 40.01, 40.05, 40.1)]
    >>> max(abs(a - b) for a, b in u) < 1e-6
    True
    """

    def __init__(self, design: GPCDesign, u_max: float = I_MAX.default, u_min: float | None = None,
                 y0: float = 0.0, u0: float = 0.0, y_max: float = Y_MAX_DEFAULT) -> None:
        self.design = design
        self.F, self.Gm = design.free_response_matrices()
        self.K = np.ascontiguousarray(design.K)
        self.T = np.ascontiguousarray(design.T)
        # |y_f| <= ||1/T||₁ y_max, |f_j| <= Σ_k |F_jk| max|y_f| + (Δu_f terms, bounded by u),
        # |v| <= Σ|K_j| (y_max + |f_j|)
        L = inverse_T_l1(self.T)
        per_rad_s = float(np.abs(self.K) @ (1.0 + L * np.sum(np.abs(self.F), axis=1)))
        self.y_max = check_y_max(y_max, per_rad_s)
        self._state = np.zeros(k.td_state_size(self.F, self.Gm, self.T))
        super().__init__(u_max, u_min, y0, u0)

    def _init(self, y0: float, u0: float, lo: float, hi: float) -> None:
        k.td_init(self.T, self.F, self.Gm, self._state, y0, u0, lo, hi, self.y_max)

    def compute(self, y: float, w: float) -> float:
        """Requested output, not limited."""
        try:
            return k.td_compute(self.K, self.F, self.Gm, self.T, self._state, y, w)
        except TypingError:
            raise _not_numbers("y, w", (y, w)) from None

    def update(self, u_realised: float) -> None:
        """Record the output actually applied in this period."""
        try:
            k.td_update(self.F, self.Gm, self.T, self._state, u_realised)
        except TypingError:
            raise _not_numbers("u_realised", u_realised) from None

    def step(self, y: float, w: float) -> float:
        """compute → limit → update; returns the limited output (A)."""
        try:
            return k.td_step(self.K, self.F, self.Gm, self.T, self._state, y, w)
        except TypingError:
            raise _not_numbers("y, w", (y, w)) from None
