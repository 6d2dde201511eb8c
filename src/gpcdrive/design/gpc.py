"""The GPC law of the paper (eqs. 6-10) for the CARIMA model with T-filter (eqs. 1, 2, 19).

Prediction (eq. 6) with the Diophantine equations::

    T = E_j ΔA + z^-j F_j                 (deg E_j = j - 1)
    E_j z^-d B = G_j T + z^-j Γ_j          (deg G_j = j - 1)
    ŷ(t+j|t) = G_j Δu(t+j-1) + F_j y_f(t) + Γ_j Δu_f(t-1),   y_f = y/T, Δu_f = Δu/T

The forced part ``G_j`` holds the step-response coefficients ``g_0 … g_{j-1}`` of
``z^-d B / A`` (independent of T). The cost (eq. 9) with constant reference w over the horizon
gives ``Δu(t) = Kᵀ (w - f)`` (eq. 10), f the free response.

Nothing here builds an Np×Np matrix: ``F_j`` and ``Γ_j`` have closed forms in the impulse
responses of T/ΔA and z^-d B/ΔA, so ``S = Σ K_j F_j`` and ``Γ̄ = Σ K_j Γ_j`` are short
convolutions of ``n`` dot products of length Np — O(Np·n) work. For ``N_u > 1`` the
``N_u×N_u`` normal matrix costs O(Np·N_u²).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike

from gpcdrive import poly
from gpcdrive.design.rst import RST
from gpcdrive.errors import ParameterError, UnstableDesignWarning
from gpcdrive.plant.discrete import DiscreteModel
from gpcdrive.schema import check_fields, check_param, param, spec_of, to_config_value

MAX_HORIZON = 1_000_000


def _key(name: str) -> str:
    """The configuration key of field ``name`` of :class:`GPCSettings` (``gpc.<key>``)."""
    return spec_of(GPCSettings, name).key


def t_filter(tau: float, order: int) -> np.ndarray:
    """The T-filter of eq. (19): ``(1 - τ z^-1)^n``; ``τ`` and ``n`` are checked against
    the declarations of ``GPCSettings.tau`` and ``GPCSettings.T_order`` (``gpc.tau``,
    ``gpc.T_order``).

    Parameters
    ----------
    tau : float
        Filter pole τ, ``0 <= τ < 1``.
    order : int
        Filter order n (``gpc.T_order``).

    Returns
    -------
    numpy.ndarray
        ``T(z^-1)``, ascending powers of z^-1, monic.

    Examples
    --------
    >>> t_filter(0.5, 2).tolist()
    [1.0, -1.0, 0.25]
    """
    t = check_param(GPCSettings, "tau", tau)
    n = check_param(GPCSettings, "T_order", order)
    return poly.mul(*([[1.0, -t]] * n)) if n else np.array([1.0])


def _check_T(T: ArrayLike) -> np.ndarray:
    """Monic and stable: the rules of ``gpc.T`` its declaration (a list of numbers) cannot
    state."""
    Tp = poly.as_poly(T)
    if Tp[0] != 1.0:
        raise ParameterError("gpc.T", list(map(float, Tp)), "a monic polynomial (T[0] = 1)")
    r = poly.roots_z(Tp)
    if r.size and np.max(np.abs(r)) >= 1.0:
        raise ParameterError(
            "gpc.T", list(map(float, Tp)), "a stable polynomial (all roots |z| < 1)"
        )
    return Tp


def _weights(name: str, value: float | tuple[float, ...], n: int, what: str) -> np.ndarray:
    """A weight sequence of length ``n`` from a validated scalar or sequence (the values'
    ranges are checked by ``GPCSettings``; the length depends on the model's dead time)."""
    w = np.asarray(value, dtype=float)
    if w.ndim == 0:
        return np.full(n, float(w))
    if w.size != n:
        key = _key(name)
        raise ParameterError(key, w.tolist(), f"a number or a list of {n} numbers ({what})")
    return w


@dataclass(frozen=True)
class Scaling:
    """Signal scaling for the design: weights act on ``y / y_base`` and ``u / u_base``.

    ``Scaling()`` (SI, both bases 1) is the default: δ multiplies (rad/s)² and λ multiplies A².
    ``Scaling.per_unit(speed_base, current_base)`` designs in per-unit. The designed controller
    (K, R, S, reference gain) is always returned in SI units.

    Parameters
    ----------
    y_base : float
        Base speed (rad/s), > 0 (``gpc.speed_base_rad_s``).
    u_base : float
        Base current (A), > 0 (``gpc.current_base_A``).

    Examples
    --------
    >>> Scaling(), Scaling.per_unit(100.0, 10.0)
    (Scaling(y_base=1.0, u_base=1.0), Scaling(y_base=100.0, u_base=10.0))
    """

    y_base: float = param(1.0, "float", "base speed for scaling = 'pu'", "rad/s",
                          key="gpc.speed_base_rad_s", lo=0.0, lo_open=True)
    u_base: float = param(1.0, "float", "base current for scaling = 'pu'", "A",
                          key="gpc.current_base_A", lo=0.0, lo_open=True)

    def __post_init__(self) -> None:
        check_fields(self)

    @classmethod
    def per_unit(cls, speed_base_rad_s: float, current_base_A: float) -> Scaling:
        """Per-unit scaling with base speed (rad/s) and base current (A)."""
        return cls(speed_base_rad_s, current_base_A)

    @property
    def gain(self) -> float:
        """Factor u_base / y_base that maps controller gains from scaled to SI."""
        return self.u_base / self.y_base


@dataclass(frozen=True)
class GPCSettings:
    """GPC tuning parameters (paper Table I).

    Parameters
    ----------
    N_p : int
        Prediction horizon (samples).
    N_u : int
        Control horizon, ``1 <= N_u <= N2 - N1 + 1``.
    lam : float or sequence
        Control weighting λ(j), j = 1..N_u (> 0), in units of the (scaled) u squared.
    delta : float or sequence
        Command weighting δ(j), j = N1..N2 (> 0; a sequence may hold zeros).
    T : sequence, optional
        Filter polynomial (monic, stable). Default ``(1 - tau z^-1)^T_order``.
    tau, T_order : float, int
        Parameters of eq. (19) when ``T`` is not given.
    N1, N2 : int, optional
        Cost horizons; default ``N1 = max(d, 1)`` (eq. 12), ``N2 = N_p`` (eq. 13).
    scaling : Scaling
        Signal scaling the weights refer to (default SI).

    Examples
    --------
    >>> s = GPCSettings(N_p=150)
    >>> s.N_p, s.N_u, s.horizons(1)  # N1 = max(d, 1), N2 = N_p
    (150, 1, (1, 150))
    """

    N_p: int = param(600, "int", "prediction horizon N_p", "samples", key="gpc.Np", lo=1,
                     hi=MAX_HORIZON)
    N_u: int = param(1, "int", "control horizon N_u (1 <= Nu <= N2 - N1 + 1)", "samples",
                     key="gpc.Nu", lo=1, hi=MAX_HORIZON)
    lam: float | tuple[float, ...] = param(20.0, "floats", "control weighting lambda (scalar "
                                           "or Nu values)", "(scaled u)^-2", key="gpc.lam",
                                           lo=0.0, lo_open=True)
    delta: float | tuple[float, ...] = param(0.4, "floats", "command weighting delta (scalar "
                                             "or N2-N1+1 values)", "(scaled y)^-2",
                                             key="gpc.delta", lo=0.0)
    tau: float = param(0.97, "float", "T-filter root of eq. (19)", key="gpc.tau", lo=0.0,
                       hi=1.0, hi_open=True)
    T_order: int = param(2, "int", "T-filter order n of eq. (19)", key="gpc.T_order", lo=0,
                         hi=20)
    T: tuple[float, ...] | None = param(None, "polynomial", "explicit monic stable T(z^-1) "
                                        "coefficients (overrides tau, T_order)", key="gpc.T",
                                        optional=True)
    N1: int | None = param(None, "int", "minimum cost horizon (default max(d, 1), eq. 12)",
                           "samples", key="gpc.N1", lo=1, hi=MAX_HORIZON, optional=True)
    N2: int | None = param(None, "int", "maximum cost horizon (default Np, eq. 13)", "samples",
                           key="gpc.N2", lo=1, hi=MAX_HORIZON, optional=True)
    scaling: Scaling = field(default_factory=Scaling)

    def __post_init__(self) -> None:
        check_fields(self)  # every field against its declaration (type, range)
        # rules across fields or values that one key's declaration cannot state, in the
        # same message format naming the key (the lengths of lam and delta depend on the
        # model's dead time: checked by design_gpc)
        if self.N1 is not None and self.N1 > self.N_p:
            raise ParameterError("gpc.N1", self.N1,
                                 f"an integer in [1, gpc.Np = {self.N_p}] (samples)")
        if self.N2 is not None:
            lo = "1" if self.N1 is None else f"gpc.N1 = {self.N1}"
            if not (self.N1 or 1) <= self.N2 <= self.N_p:
                raise ParameterError("gpc.N2", self.N2,
                                     f"an integer in [{lo}, gpc.Np = {self.N_p}] (samples)")
        if not np.any(np.asarray(self.delta) > 0.0):
            raise ParameterError("gpc.delta", to_config_value(self.delta),
                                 "a number > 0, or a list of numbers >= 0 with at least one "
                                 "> 0")
        Tp = t_filter(self.tau, self.T_order) if self.T is None else _check_T(self.T)
        object.__setattr__(self, "T", tuple(float(c) for c in Tp))

    def horizons(self, d: int) -> tuple[int, int]:
        """``(N1, N2)`` for a model with dead time ``d``, validated."""
        N1 = self.N1 if self.N1 is not None else max(d, 1)
        if N1 > self.N_p:
            raise ParameterError("gpc.Np", self.N_p, f"an integer >= N1 = {N1}")
        N2 = self.N2 if self.N2 is not None else self.N_p
        if N2 < N1:
            raise ParameterError("gpc.N2", N2, f"an integer in [N1 = {N1}, Np = {self.N_p}]")
        if self.N_u > N2 - N1 + 1:
            raise ParameterError("gpc.Nu", self.N_u,
                                 f"an integer in [1, N2 - N1 + 1 = {N2 - N1 + 1}]")
        return N1, N2

    def replace(self, **changes: object) -> GPCSettings:
        """A copy with some fields changed (validated again)."""
        vals = {k: getattr(self, k) for k in self.__dataclass_fields__}
        if ("tau" in changes or "T_order" in changes) and "T" not in changes:
            vals["T"] = None
        vals.update(changes)
        return GPCSettings(**vals)


@dataclass(frozen=True, eq=False)
class GPCDesign:
    """A designed GPC: the gain vector K of eq. (10) and everything the runtime needs.

    All gains are in SI units (u in A, y and w in rad/s) whatever the design scaling.

    Attributes
    ----------
    model : DiscreteModel
        The design model (SI units).
    settings : GPCSettings
    N1, N2 : int
        Cost horizons used.
    T : ndarray
        Filter polynomial.
    g : ndarray
        Step-response coefficients g_0 … g_{N2-1} of ``z^-d B/A`` in SI (rad/s per A).
    K : ndarray
        Gain vector (N2 - N1 + 1,), Δu(t) = Kᵀ(w - f), SI (A per rad/s).
    S : ndarray
        ``Σ K_j F_j``: the polynomial multiplying y in the RST form (SI).
    Gamma : ndarray
        ``Σ K_j Γ_j``: the polynomial multiplying Δu_f(t-1) in the free response.

    Examples
    --------
    >>> from gpcdrive import TwoMassParams, discretize
    >>> d = design_gpc(discretize(TwoMassParams.kiel2010(), 1 / 3000, 1), GPCSettings(N_p=150))
    >>> d.K.shape == (d.N2 - d.N1 + 1,), d.g.size == d.N2
    (True, True)
    """

    model: DiscreteModel
    settings: GPCSettings
    N1: int
    N2: int
    T: np.ndarray
    g: np.ndarray
    K: np.ndarray
    S: np.ndarray
    Gamma: np.ndarray

    @property
    def reference_gain(self) -> float:
        """ΣK_j: gain on the (constant) reference w."""
        return float(np.sum(self.K))

    @property
    def Ts(self) -> float:
        """Sampling time (s)."""
        return self.model.Ts

    @property
    def R(self) -> np.ndarray:
        """``R = T + z^-1 Γ̄`` (monic): the polynomial multiplying Δu in the RST form."""
        return poly.add(self.T, poly.shift(self.Gamma, 1))

    @cached_property
    def rst(self) -> RST:
        """The exact RST form of this design (paper Fig. 4a)."""
        return RST(R=self.R, S=self.S, T=self.T, reference_gain=self.reference_gain,
                   model=self.model)

    def free_response_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """``(F, Γ)``: rows ``F_j``, ``Γ_j`` for j = N1..N2 (the literal law needs them).

        This is O(Np·n) memory; the design itself never forms them.
        """
        m = _Series.of(self.model, self.T, self.N2)
        return m.F_rows(self.N1, self.N2), m.Gamma_rows(self.N1, self.N2)


@dataclass(frozen=True)
class _Series:
    """Impulse responses behind the closed forms of F_j and Γ_j."""

    At: np.ndarray  # ΔA
    Bbar: np.ndarray  # z^-d B
    T: np.ndarray
    h: np.ndarray  # series of T / ΔA
    p: np.ndarray  # series of z^-d B / ΔA (step response of z^-d B / A)
    nF: int
    nG: int

    @classmethod
    def of(cls, model: DiscreteModel, T: np.ndarray, N2: int) -> _Series:
        At = poly.mul(model.A, poly.DELTA)
        Bbar = model.B_delayed
        nF = max(At.size - 1, T.size - 1, 1)
        nG = max(Bbar.size - 1, T.size - 1, 1)
        n = N2 + max(nF, nG) + 1
        return cls(At, Bbar, T, poly.series(T, At, n), poly.series(Bbar, At, n), nF, nG)

    @staticmethod
    def _shifted_dots(K: np.ndarray, x: np.ndarray, N1: int, n: int) -> np.ndarray:
        """c_s = Σ_j K_j x_{j+s}, s = 0..n-1, j = N1..N1+len(K)-1."""
        N = K.size
        return np.array([K @ x[N1 + s : N1 + s + N] for s in range(n)])

    def S_Gamma(self, K: np.ndarray, N1: int) -> tuple[np.ndarray, np.ndarray]:
        """``Σ K_j F_j`` and ``Σ K_j Γ_j`` in O(Np·n)."""
        ch = self._shifted_dots(K, self.h, N1, max(self.nF, self.nG))
        cp = self._shifted_dots(K, self.p, N1, self.nG)
        S = np.convolve(self.At, ch[: self.nF])[: self.nF]
        G = (np.convolve(self.T, cp)[: self.nG]
             - np.convolve(self.Bbar, ch[: self.nG])[: self.nG])
        return S, G

    def _rows(self, N1: int, N2: int, n: int, terms: list[tuple[np.ndarray, np.ndarray]]
              ) -> np.ndarray:
        j = np.arange(N1, N2 + 1)[:, None]
        k = np.arange(n)[None, :]
        out = np.zeros((j.size, n))
        for coeffs, x in terms:
            for i, c in enumerate(coeffs):
                if c != 0.0:
                    out += np.where(k >= i, c * x[np.maximum(j + k - i, 0)], 0.0)
        return out

    def F_rows(self, N1: int, N2: int) -> np.ndarray:
        """F_{j,k} = Σ_{i<=k} (ΔA)_i h_{j+k-i}."""
        return self._rows(N1, N2, self.nF, [(self.At, self.h)])

    def Gamma_rows(self, N1: int, N2: int) -> np.ndarray:
        """Γ_{j,k} = Σ_{i<=k} T_i p_{j+k-i} - Σ_{i<=k} B̄_i h_{j+k-i}."""
        return self._rows(N1, N2, self.nG, [(self.T, self.p), (-self.Bbar, self.h)])


def prediction_matrix(g: np.ndarray, N1: int, N2: int, N_u: int) -> np.ndarray:
    """Forced-response matrix: row j (= N1..N2), column k (= 0..N_u-1) holds g_{j-1-k}.

    Parameters
    ----------
    g : ndarray
        Step-response coefficients g_0, g_1, ... (at least N2 of them).
    N1, N2 : int
        Cost horizons.
    N_u : int
        Control horizon.

    Returns
    -------
    numpy.ndarray
        Shape ``(N2 - N1 + 1, N_u)``.
    """
    j = np.arange(N1, N2 + 1)[:, None]
    k = np.arange(N_u)[None, :]
    idx = j - 1 - k
    return np.where(idx >= 0, g[np.maximum(idx, 0)], 0.0)


def gain_vector(g: np.ndarray, N1: int, N2: int, N_u: int, delta: np.ndarray,
                lam: np.ndarray) -> np.ndarray:
    """First row of ``(GᵀδG + λ)^-1 Gᵀδ``: the receding-horizon gain K of eq. (10).

    Parameters
    ----------
    g : ndarray
        Step-response coefficients g_0, g_1, ... (at least N2 of them).
    N1, N2 : int
        Cost horizons.
    N_u : int
        Control horizon.
    delta : ndarray
        Command weights δ(j), j = N1..N2.
    lam : ndarray
        Control weights λ(j), j = 1..N_u.

    Returns
    -------
    numpy.ndarray
        K, shape ``(N2 - N1 + 1,)``.
    """
    if N_u == 1:
        gc = g[N1 - 1 : N2]
        return delta * gc / (float(np.sum(delta * gc * gc)) + lam[0])
    G = prediction_matrix(g, N1, N2, N_u)
    M = G.T @ (delta[:, None] * G) + np.diag(lam)
    x = np.linalg.solve(M.T, np.eye(N_u)[0])
    return (G @ x) * delta


def design_gpc(model: DiscreteModel, settings: GPCSettings | None = None, *,
               warn_unstable: bool = True) -> GPCDesign:
    """Design the GPC of eq. (10) for ``model`` and compute its exact RST form.

    Warns with :class:`UnstableDesignWarning` when the nominal closed loop is unstable.

    Parameters
    ----------
    model : DiscreteModel
        The design model (SI units).
    settings : GPCSettings, optional
        Tuning parameters (default: the paper's, ``GPCSettings()``).
    warn_unstable : bool
        Warn when the nominal closed loop is unstable.

    Returns
    -------
    GPCDesign
        The gain vector K, the free-response terms and the exact RST form ``.rst``.

    Examples
    --------
    >>> from gpcdrive import TwoMassParams, discretize
    >>> d = design_gpc(discretize(TwoMassParams.kiel2010(), 1 / 3000, 1), GPCSettings(N_p=150))
    >>> d.rst.stable, bool(d.rst.max_pole_magnitude() < 1.0)
    (True, True)
    """
    s = settings if settings is not None else GPCSettings()
    N1, N2 = s.horizons(model.d)
    N = N2 - N1 + 1
    delta = _weights("delta", s.delta, N, f"j = N1..N2 = {N1}..{N2}")
    lam = _weights("lam", s.lam, s.N_u, f"j = 1..Nu = {s.N_u}")
    T = np.asarray(s.T, dtype=float)
    scaled = model.scaled(s.scaling.y_base, s.scaling.u_base)
    ser = _Series.of(scaled, T, N2)
    g_scaled = ser.p[:N2]
    if not np.any(g_scaled[N1 - 1 : N2]):  # the horizon ends before Δu(t) shows in y
        nz = np.flatnonzero(ser.p[: N2 + model.d + 8])
        need = f"an integer >= {int(nz[0]) + 1}" if nz.size else "a longer horizon"
        raise ParameterError("gpc.N2" if s.N2 is not None else "gpc.Np", N2,
                             f"{need} (the horizon must reach past the dead time d = "
                             f"{model.d} and the hold: otherwise every gain is zero)")
    K = gain_vector(g_scaled, N1, N2, s.N_u, delta, lam)
    S, Gam = ser.S_Gamma(K, N1)
    kk = s.scaling.gain
    des = GPCDesign(
        model=model, settings=s, N1=N1, N2=N2, T=T,
        g=g_scaled / kk, K=K * kk, S=S * kk, Gamma=Gam,
    )
    if warn_unstable and not des.rst.stable:
        warnings.warn(
            f"nominal closed loop is unstable: max |pole| = {des.rst.max_pole_magnitude():.6f}",
            UnstableDesignWarning, stacklevel=2,
        )
    return des
