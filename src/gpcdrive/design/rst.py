"""The exact RST (pole-placement) form of a GPC design (paper Fig. 4a).

The law Δu(t) = g·w(t) - F̄ y_f(t) - Γ̄ Δu_f(t-1) (eq. 10 with ``F̄ = Σ K_j F_j``,
``Γ̄ = Σ K_j Γ_j``, ``g = Σ K_j``) multiplied by T gives::

    R(z^-1) Δu(t) = g·T(z^-1) w(t) - S(z^-1) y(t),     R = T + z^-1 Γ̄,  S = F̄

R is monic; deg R = max(d + deg B, deg T), deg S = max(deg A + 1, deg T) - 1: independent of
N_p. With the plant ``A y = z^-(d+1) B u`` the closed-loop characteristic polynomial is
``P = R ΔA + z^-(d+1) B S``; the loop has integral action because S(1) = g·T(1).

With an active limit the realised increment a(t) differs from the computed one v(t); the
literal law filters the realised increments (eq. 11, Fig. 3), which in RST form reads::

    T v(t) + z^-1 Γ̄ a(t) = g·T w(t) - S y(t)

(v = a without saturation gives back R Δu = gTw - Sy).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gpcdrive import poly
from gpcdrive.plant.discrete import DiscreteModel


def closed_loop_polynomial(R: np.ndarray, S: np.ndarray, plant: DiscreteModel) -> np.ndarray:
    """``R ΔA + z^-(d+1) B S`` for the plant model ``plant`` (ascending powers of z^-1).

    Parameters
    ----------
    R, S : ndarray
        Controller polynomials in z^-1.
    plant : DiscreteModel
        The plant model.

    Returns
    -------
    numpy.ndarray
        The characteristic polynomial P; its roots are the closed-loop poles.
    """
    return poly.add(poly.mul(R, poly.DELTA, plant.A), poly.mul(plant.num, S))


@dataclass(frozen=True, eq=False)
class RST:
    """RST controller ``R Δu = g·T w - S y`` of a GPC design, SI units.

    Attributes
    ----------
    R, S, T : ndarray
        Polynomials in z^-1 (ascending powers). R and T monic.
    reference_gain : float
        g = ΣK_j (A per rad/s).
    model : DiscreteModel
        The nominal design model; defines ``Ts``.

    Examples
    --------
    >>> import gpcdrive as g
    >>> d = g.design_gpc(g.discretize(g.TwoMassParams.kiel2010(), 1 / 3000, 1),
    ...                  g.GPCSettings(N_p=150))
    >>> r = d.rst
    >>> float(r.R[0]), float(r.T[0]), r.stable, r.Ts == 1 / 3000
    (1.0, 1.0, True, True)
    """

    R: np.ndarray
    S: np.ndarray
    T: np.ndarray
    reference_gain: float
    model: DiscreteModel

    @property
    def Ts(self) -> float:
        """Sampling time (s)."""
        return self.model.Ts

    @property
    def Gamma(self) -> np.ndarray:
        """Γ̄ with ``R = T + z^-1 Γ̄``."""
        n = max(self.R.size, self.T.size + 1)
        d = np.pad(self.R, (0, n - self.R.size)) - np.pad(self.T, (0, n - self.T.size))
        return d[1:] if d.size > 1 else np.zeros(1)

    @property
    def integral_action_residual(self) -> float:
        """``(S(1) - g T(1)) / Σ|S_i|``: zero (to rounding) for a law with integral action."""
        s1 = poly.value_at_one(self.S)
        return (s1 - self.reference_gain * poly.value_at_one(self.T)) / float(
            np.sum(np.abs(self.S))
        )

    def characteristic_polynomial(self, plant: DiscreteModel | None = None) -> np.ndarray:
        """Closed-loop characteristic polynomial with ``plant`` (default: the design model)."""
        p = self.model if plant is None else plant
        self.model.check_timebase(p.Ts)
        return closed_loop_polynomial(self.R, self.S, p)

    def poles(self, plant: DiscreteModel | None = None) -> np.ndarray:
        """Closed-loop poles in the z-plane (with ``plant``, default the design model)."""
        return poly.roots_z(self.characteristic_polynomial(plant))

    def max_pole_magnitude(self, plant: DiscreteModel | None = None) -> float:
        """Largest closed-loop pole magnitude."""
        return float(np.max(np.abs(self.poles(plant))))

    def is_stable(self, plant: DiscreteModel | None = None) -> bool:
        """All closed-loop poles strictly inside the unit circle."""
        return self.max_pole_magnitude(plant) < 1.0

    @property
    def stable(self) -> bool:
        """Nominal closed loop stable."""
        return self.is_stable()

    # ---- runtime coefficients ------------------------------------------------------------
    def deviation_form(self) -> dict[str, np.ndarray | float]:
        """Coefficients of the well-conditioned increment form used by the runtime::

            v(t) = gT1·(w - y) + Σ gT̃_i Δw(t-i) - Σ S̃_i Δy(t-i)
                   - Σ_{i>=1} T_i v(t-i) - Σ_{i>=1} Γ̄_{i-1} a(t-i)

        with ``T = T(1) + Δ T̃`` and ``S = S(1) + Δ S̃``; the integral term uses
        ``g·T(1)`` for both w and y, so integral action holds exactly by construction.
        """
        T1, Tt = poly.deflate_delta(self.T)
        _, St = poly.deflate_delta(self.S)
        g = self.reference_gain
        return {
            "gT1": g * T1,
            "gTt": g * Tt,
            "St": St,
            "T": self.T,
            "Gamma": self.Gamma,
        }
