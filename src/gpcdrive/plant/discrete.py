"""ZOH discretisation (paper eq. 4) with the current loop as a dead time of d samples (eq. 5).

The discrete model is the deterministic part of the CARIMA model (eq. 1)::

    A(z^-1) y(t) = z^-d B(z^-1) u(t-1)

so the transfer function from u to y is ``z^-(d+1) B(z^-1) / A(z^-1)``: one sample from the
zero-order hold and d samples of current-loop / PWM dead time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from gpcdrive import poly
from gpcdrive.errors import ParameterError, TimebaseError
from gpcdrive.plant.expm import expm
from gpcdrive.plant.two_mass import TwoMassParams
from gpcdrive.schema import Field, check_value, to_config_value
from gpcdrive.validate import check_positive

DEAD_TIME = Field("int", 1, "current-loop / PWM dead time d of eq. (5)", "samples",
                  key="control.dead_time", lo=0, hi=1000)
"""The one declaration of the dead time d (``control.dead_time``; ``Scenario.dead_time``
holds it with :func:`gpcdrive.schema.shared`)."""


def check_dead_time(value: object, field: str = "control.dead_time") -> int:
    """Return a dead time in samples as int (an integer in :data:`DEAD_TIME`'s range), else
    raise ParameterError naming ``field``.

    Parameters
    ----------
    value : object
        The dead time as given.
    field : str
        The key or argument named in the error.

    Returns
    -------
    int
        The dead time (samples).

    Examples
    --------
    >>> check_dead_time(2.0), check_dead_time(1)
    (2, 1)
    """
    return check_value(field, to_config_value(value), DEAD_TIME)


@dataclass(frozen=True)
class DiscreteModel:
    """Discrete plant ``A(z^-1) y(t) = z^-d B(z^-1) u(t-1)`` with sampling time ``Ts``.

    Parameters
    ----------
    A : ndarray
        Monic denominator, ascending powers of z^-1.
    B : ndarray
        Numerator, ascending powers of z^-1 (``B[0]`` multiplies u(t-1-d)).
    d : int
        Dead time (samples).
    Ts : float
        Sampling time (s), always > 0.

    Examples
    --------
    >>> m = DiscreteModel(A=np.array([1.0, -0.5]), B=np.array([0.5]), d=0, Ts=0.001)
    >>> m.step_response(3).tolist()  # y(t) = 0.5 y(t-1) + 0.5 u(t-1)
    [0.0, 0.5, 0.75]
    """

    A: np.ndarray
    B: np.ndarray
    d: int
    Ts: float

    def __post_init__(self) -> None:
        A = poly.as_poly(self.A)
        if A[0] != 1.0:
            raise ParameterError("A[0]", float(A[0]), "1 (A must be monic)")
        if not np.all(np.isfinite(A)) or not np.all(np.isfinite(poly.as_poly(self.B))):
            raise ParameterError("A, B", "non-finite", "finite coefficients")
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "B", poly.as_poly(self.B))
        object.__setattr__(self, "d", check_dead_time(self.d))
        object.__setattr__(self, "Ts", check_positive("Ts", self.Ts))

    @property
    def fs(self) -> float:
        """Sampling frequency (Hz)."""
        return 1.0 / self.Ts

    @property
    def B_delayed(self) -> np.ndarray:
        """``z^-d B(z^-1)``: numerator of the model in the form A y(t) = B̄ u(t-1)."""
        return poly.shift(self.B, self.d)

    @property
    def num(self) -> np.ndarray:
        """Full numerator ``z^-(d+1) B(z^-1)`` of y/u (ascending powers of z^-1)."""
        return poly.shift(self.B, self.d + 1)

    def check_timebase(self, Ts: float) -> None:
        """Raise :class:`TimebaseError` unless ``Ts`` equals this model's sampling time."""
        if not math.isclose(Ts, self.Ts, rel_tol=1e-12, abs_tol=0.0):
            raise TimebaseError(f"sampling times differ: {Ts!r} s vs {self.Ts!r} s")

    def scaled(self, y_base: float, u_base: float) -> DiscreteModel:
        """The model in scaled units y/y_base, u/u_base (B multiplied by u_base / y_base)."""
        yb = check_positive("y_base", y_base)
        ub = check_positive("u_base", u_base)
        return DiscreteModel(self.A, self.B * (ub / yb), self.d, self.Ts)

    def with_dead_time(self, d: int) -> DiscreteModel:
        """The same model with another dead time."""
        return DiscreteModel(self.A, self.B, d, self.Ts)

    def step_response(self, n: int) -> np.ndarray:
        """Output y(0..n-1) for a unit step of u applied at t = 0 (y(0) = 0)."""
        return poly.series(self.num, poly.mul(self.A, poly.DELTA), n)

    def to_control(self) -> Any:  # control.TransferFunction (python-control is untyped)
        """python-control ``TransferFunction`` with ``dt = Ts`` (positive powers of z).

        Returns
        -------
        control.TransferFunction
            ``z^-(d+1) B / A`` as a ratio of polynomials in z.
        """
        import control  # python-control is a dependency; imported lazily: it is slow to load

        num, den = self.num, self.A
        n = max(num.size, den.size)
        return control.tf(np.pad(num, (0, n - num.size)), np.pad(den, (0, n - den.size)), self.Ts)


MAX_MODE_TS = 1e4
"""Largest |s|·Ts of a continuous mode the ZOH model accepts (beyond it exp(s·Ts) under- or
overflows and the matrix exponential loses all accuracy)."""

GAIN_PER_SAMPLE_RANGE = (1e-100, 1e100)
"""Allowed k_T·Ts/J_total (rad/s per A per sample): the GPC gains scale with its inverse."""


def check_sampling(plant: TwoMassParams, Ts: float) -> None:
    """Refuse plant/sampling combinations whose sampled model is not representable in double
    precision, naming the config keys and their values (raises :class:`ParameterError`).

    Parameters
    ----------
    plant : TwoMassParams
        The continuous plant.
    Ts : float
        Sampling time (s).

    Examples
    --------
    >>> check_sampling(TwoMassParams.kiel2010(), 1 / 3000)   # fine: |s|·Ts = 0.08
    """
    _shaft_roots_checked(plant, Ts)


def _fs_text(Ts: float) -> str:
    return f"control.fs = {1.0 / Ts:g}" if Ts > 0 else f"Ts = {Ts:g}"


def _shaft_roots_checked(plant: TwoMassParams, Ts: float) -> np.ndarray:
    """:func:`check_sampling`, returning the continuous shaft-mode roots it computed (the
    roots of ``J_d J_l s^2 + d_T J s + c_T J``, which the ZOH models reuse: one ``np.roots``
    per discretisation instead of two, the very same numbers)."""
    with np.errstate(all="ignore"):
        coeffs = np.array([plant.J_drive * plant.J_load, plant.d_T * plant.J_total,
                           plant.c_T * plant.J_total])
        s = np.roots(coeffs) if np.all(np.isfinite(coeffs)) and coeffs[0] > 0 else [np.inf]
        fastest = float(np.max(np.abs(s))) * Ts if len(s) else 0.0
        gain = plant.k_T * Ts / plant.J_total
    # the messages are formatted only when they are raised (a few µs per discretisation)
    if not math.isfinite(fastest) or fastest > MAX_MODE_TS:
        keys = (f"plant.J_drive = {plant.J_drive:g}, plant.J_load = {plant.J_load:g}, "
                f"plant.c_T = {plant.c_T:g}, plant.d_T = {plant.d_T:g}")
        raise ParameterError(f"the fastest shaft mode |s|·Ts of {keys}, {_fs_text(Ts)}",
                             float(f"{fastest:.3g}"),
                             f"|s|·Ts <= {MAX_MODE_TS:g} (beyond it the sampled model is not "
                             "representable in double precision)")
    lo, hi = GAIN_PER_SAMPLE_RANGE
    if not (lo <= gain <= hi):
        raise ParameterError(f"the gain per sample k_T·Ts/(J_drive + J_load) of plant.k_T = "
                             f"{plant.k_T:g}, {_fs_text(Ts)}, J_drive + J_load = "
                             f"{plant.J_total:g}",
                             float(f"{gain:.3g}"), f"[{lo:g}, {hi:g}] rad/s per A")
    return np.asarray(s)  # an array whenever the checks passed (the same object)


def discretize(plant: TwoMassParams, Ts: float, d: int = 1) -> DiscreteModel:
    """ZOH discretisation of ``k_T·G(s)`` (eq. 3, 4) with a dead time of ``d`` samples (eq. 5).

    A(z^-1) is built from the exact z-plane poles ``exp(s_i Ts)`` of the continuous system
    (so the integrator pole sits exactly at z = 1); B(z^-1) follows from the Markov parameters
    ``C Φ^(k-1) Γ`` of the matrix-exponential ZOH, ``z^-1 B = A · H``.

    Parameters
    ----------
    plant : TwoMassParams
        The continuous two-mass plant (input: q-current reference in A, output: motor speed
        in rad/s).
    Ts : float
        Sampling time (s), > 0.
    d : int
        Dead time in samples (>= 0), on top of the one-sample delay of the ZOH.

    Returns
    -------
    DiscreteModel
        ``A(z^-1) y(t) = z^-d B(z^-1) u(t-1)``.

    Examples
    --------
    >>> m = discretize(TwoMassParams.kiel2010(), Ts=1 / 3000, d=1)
    >>> m.A.size, m.B.size, m.d
    (4, 3, 1)
    >>> abs(float(np.sum(m.A))) < 1e-12  # A(1) = 0: the integrator pole at z = 1
    True
    >>> m.step_response(3)[:2].tolist()  # ZOH delay + one dead-time sample
    [0.0, 0.0]
    """
    Ts = check_positive("Ts", Ts)
    d = check_dead_time(d)
    s_res = _shaft_roots_checked(plant, Ts)
    Ac, Bc, Cc, _ = plant.state_space()
    n = Ac.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = Ac
    M[:n, n:] = Bc
    E = expm(M * Ts)
    Phi, Gam = E[:n, :n], E[:n, n:]
    # continuous poles: s = 0 and the roots of J_d J_l s^2 + d_T J s + c_T J (s_res above)
    z_poles = np.concatenate([[1.0 + 0j], np.exp(s_res * Ts)])
    A = np.real(np.poly(z_poles))
    # Markov parameters h_k = C Phi^(k-1) Gam, k = 1..n
    h = np.zeros(n + 1)
    x = Gam.copy()
    for k in range(1, n + 1):
        h[k] = float((Cc @ x)[0, 0])
        x = Phi @ x
    full = np.convolve(A, h)[: n + 1]  # = z^-1 B  (full[0] == 0)
    return DiscreteModel(A=A, B=full[1:], d=d, Ts=Ts)


def discretize_with_current_lag(plant: TwoMassParams, Ts: float, d: int,
                                tau_s: float) -> DiscreteModel:
    """ZOH model of ``k_T·G(s)/(1 + s τ)`` with a dead time of ``d`` samples: the current
    reference passes the dead time, then a first-order current loop of time constant ``tau_s``
    (s), then the two-mass mechanics — the linear part of ``sim.current_loop = "first_order"``.

    A(z^-1) holds the exact poles ``1, exp(s_res Ts), exp(-Ts/τ)``; B(z^-1) follows from the
    Markov parameters of the matrix-exponential ZOH, as in :func:`discretize`.

    Parameters
    ----------
    plant : TwoMassParams
        The continuous two-mass plant.
    Ts : float
        Sampling time (s).
    d : int
        Dead time (samples).
    tau_s : float
        Time constant of the current loop (s), > 0.

    Returns
    -------
    DiscreteModel
        The fourth-order model.

    Examples
    --------
    >>> m = discretize_with_current_lag(TwoMassParams.kiel2010(), 1 / 3000, 1, 3.2e-4)
    >>> m.A.size, m.B.size   # 4th order: mechanics (3) + current lag (1)
    (5, 4)
    """
    Ts = check_positive("Ts", Ts)
    d = check_dead_time(d)
    tau = check_positive("tau_s", tau_s)
    s_res = _shaft_roots_checked(plant, Ts)
    Am, Bm, Cm, _ = plant.state_space()
    n = Am.shape[0] + 1
    Ac = np.zeros((n, n))
    Ac[:-1, :-1] = Am
    Ac[:-1, -1:] = Bm          # torque k_T·i from the current state i
    Ac[-1, -1] = -1.0 / tau    # i' = (u - i) / τ
    Bc = np.zeros((n, 1))
    Bc[-1, 0] = 1.0 / tau
    Cc = np.zeros((1, n))
    Cc[0, :-1] = Cm[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = Ac
    M[:n, n:] = Bc
    E = expm(M * Ts)
    Phi, Gam = E[:n, :n], E[:n, n:]
    z_poles = np.concatenate([[1.0 + 0j], np.exp(s_res * Ts), [math.exp(-Ts / tau)]])
    A = np.real(np.poly(z_poles))
    h = np.zeros(n + 1)
    x = Gam.copy()
    for k in range(1, n + 1):
        h[k] = float((Cc @ x)[0, 0])
        x = Phi @ x
    full = np.convolve(A, h)[: n + 1]
    return DiscreteModel(A=A, B=full[1:], d=d, Ts=Ts)
