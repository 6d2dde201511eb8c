"""The model that is fitted: eq. (3) behind a zero-order hold and a loop delay.

From the sampled q-current reference i_sq*(k) (held over each period) to the motor speed
sampled at the period start, the two-mass plant ``k_T G(s)`` of eq. (3) gives exactly
``H_zoh(z) = C (z I - Φ)^-1 Γ`` (Φ = e^{A Ts}, Γ = ∫ e^{A t} B dt), which equals
``z^-1 B(z^-1)/A(z^-1)`` of :func:`gpcdrive.plant.discrete.discretize`. The current loop and
PWM add a delay τ (s) and, optionally, a first-order lag τ_c (s) of the closed current
loop: ``H(e^{jωTs}) = H_zoh(e^{jωTs}) e^{-jωτ} / (1 + jωτ_c)``; with τ = d Ts, τ_c = 0 this is
the design model ``z^-(d+1) B/A`` exactly (the lag factor is the continuous one, accurate
well below Nyquist).

Fit parameters (:data:`PARAM_NAMES`) are taken in logarithms (all positive; relative
uncertainty) except delay and lag, in samples.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm
from scipy.signal import lfilter

from gpcdrive.plant.discrete import discretize
from gpcdrive.plant.two_mass import TwoMassParams

PARAM_NAMES = ("J_drive", "J_load", "c_T", "d_T", "delay_s", "lag_s")
"""Fitted parameters: inertias (kg m²), stiffness (Nm/rad), damping (Nm s/rad), delay (s),
current-loop lag (s)."""

D_T_FLOOR = 1e-9
"""Smallest d_T the fit represents (Nm s/rad): the log parametrisation needs d_T > 0."""


def zoh_frf(plant: TwoMassParams, f_hz: np.ndarray, Ts: float, delay_s: float = 0.0,
            lag_s: float = 0.0) -> np.ndarray:
    """Frequency response i_sq* → sampled motor speed ((rad/s)/A) of ``plant`` behind a ZOH
    and a delay.

    Parameters
    ----------
    plant : TwoMassParams
        Two-mass plant with k_T.
    f_hz : ndarray
        Frequencies (Hz), 0 < f < 1/(2 Ts).
    Ts : float
        Sampling time (s).
    delay_s : float
        Loop delay beyond the ZOH (s); ``d Ts`` reproduces the design model.
    lag_s : float
        Time constant of a first-order current-loop lag (s); 0: none.

    Returns
    -------
    ndarray
        Complex response at ``f_hz``.

    Examples
    --------
    >>> p = TwoMassParams.kiel2010()
    >>> H = zoh_frf(p, np.array([1.0]), 1 / 3000)
    >>> round(float(abs(H[0]) * p.J_total * 2 * np.pi / p.k_T), 2)   # rigid body at 1 Hz
    1.0
    """
    return frf_of(plant.J_drive, plant.J_load, plant.c_T, plant.d_T, plant.k_T, f_hz, Ts,
                  delay_s, lag_s, plant)


def frf_of(J_drive: float, J_load: float, c_T: float, d_T: float, k_T: float,
           f_hz: np.ndarray, Ts: float, delay_s: float = 0.0, lag_s: float = 0.0,
           plant: TwoMassParams | None = None) -> np.ndarray:
    """:func:`zoh_frf` from the bare parameters (the fit's inner loop: no object built).

    Partial fractions of eq. (3), ``k_T G(s) = k_T/(J s) + Σ r_i/(s - p_i)`` over the roots
    p_i of ``J_drive J_load s² + d_T J s + c_T J``, each pole discretised exactly behind the
    ZOH: ``r (e^{p Ts} - 1)/p / (z - e^{p Ts})`` (``r Ts/(z - 1)`` for p = 0). A (nearly)
    double root falls back to the matrix exponential.
    """
    f = np.asarray(f_hz, dtype=float)
    z = np.exp(2j * np.pi * f * Ts)
    J = J_drive + J_load
    a2, a1, a0 = J_drive * J_load, d_T * J, c_T * J
    sq = np.sqrt(complex(a1 * a1 - 4 * a2 * a0))
    p1, p2 = (-a1 + sq) / (2 * a2), (-a1 - sq) / (2 * a2)
    simple = (abs(p1 - p2) > 1e-6 * max(abs(p1), abs(p2))
              and min(abs(p1), abs(p2)) * Ts > 1e-9)
    if simple:  # distinct poles, none at 0 but the rigid-body one
        H = k_T / J * Ts / (z - 1.0)
        for pa, pb in ((p1, p2), (p2, p1)):
            r = k_T * (J_load * pa * pa + d_T * pa + c_T) / (pa * a2 * (pa - pb))
            e = np.exp(pa * Ts)
            H = H + r * (e - 1) / pa / (z - e)
        return H * np.exp(-2j * np.pi * f * delay_s) / (1 + 2j * np.pi * f * lag_s)
    if plant is None:
        plant = TwoMassParams(J_drive, J_load, c_T, d_T, k_T)
    Ac, Bc, Cc, _ = plant.state_space()
    lam, V = np.linalg.eig(Ac)
    if np.linalg.cond(V) < 1e8:
        # modal form: H(z) = sum_i res_i (e^{l_i Ts} - 1)/l_i / (z - e^{l_i Ts}), exact ZOH
        res = (Cc @ V)[0] * np.linalg.solve(V, Bc)[:, 0]
        e = np.exp(lam * Ts)
        small = np.abs(lam * Ts) < 1e-8
        g = np.where(small, Ts * (1 + 0.5 * lam * Ts), (e - 1) / np.where(small, 1, lam))
        H = np.sum((res * g)[None, :] / (z[:, None] - e[None, :]), axis=1)
    else:  # (nearly) repeated eigenvalues: matrix exponential and a solve per frequency
        n = Ac.shape[0]
        M = np.zeros((n + 1, n + 1))
        M[:n, :n] = Ac
        M[:n, n:] = Bc
        E = expm(M * Ts)
        Phi, Gam = E[:n, :n], E[:n, n]
        mats = z[:, None, None] * np.eye(n) - Phi[None, :, :]
        x = np.linalg.solve(mats, np.broadcast_to(Gam.astype(complex), (f.size, n))[..., None])
        H = Cc[0] @ x[..., 0].T
    return H * np.exp(-2j * np.pi * f * delay_s) / (1 + 2j * np.pi * f * lag_s)


def plant_of(theta: np.ndarray, k_T: float) -> tuple[TwoMassParams, float, float]:
    """``(TwoMassParams, delay, lag)`` of the fit vector ``[ln J_drive, ln J_load, ln c_T,
    ln d_T, delay/Ts, lag/Ts]`` (delay and lag returned in samples; multiply by Ts)."""
    Jd, Jl, c, d = np.exp(theta[:4])
    return (TwoMassParams(float(Jd), float(Jl), float(c), float(d), k_T), float(theta[4]),
            float(theta[5]))


def theta_of(plant: TwoMassParams, delay_samples: float, lag_samples: float = 0.0
             ) -> np.ndarray:
    """Inverse of :func:`plant_of`."""
    return np.array([math.log(plant.J_drive), math.log(plant.J_load), math.log(plant.c_T),
                     math.log(max(plant.d_T, D_T_FLOOR)), delay_samples, lag_samples])


def simulate_output(plant: TwoMassParams, delay_s: float, Ts: float, u: np.ndarray,
                    lag_s: float = 0.0) -> np.ndarray:
    """Speed deviation (rad/s) of the fitted model driven by ``u`` (A, deviation from its
    first sample): ``z^-1 B/A`` of the ZOH model, the delay split into whole samples and a
    linear interpolation of the input for the fraction (exact for τ = d Ts), the lag as the
    pole-matched first-order filter ``(1 - a)/(1 - a z^-1)``, ``a = exp(-Ts/τ_c)``."""
    m = discretize(plant, Ts, 0)
    num, den = m.num, m.A
    q = delay_s / Ts
    k = int(math.floor(q))
    a = q - k
    du = np.asarray(u, dtype=float) - float(u[0])
    shifted = np.concatenate([np.zeros(k + 1), du])[: du.size + 1]
    ud = (1 - a) * shifted[1:] + a * shifted[:-1]
    if lag_s > 0:
        p = math.exp(-Ts / lag_s)
        ud = lfilter([1 - p], [1, -p], ud)
    return lfilter(num, den, ud)
