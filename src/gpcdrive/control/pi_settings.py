"""Settings of the PI speed controller: the ``[pi]`` keys, declared once, without numba.

:class:`PITuning` (the tuning rule and its parameters) and :class:`PIFilters` (feedback
low-pass, notch, reference prefilter) declare every field with :func:`gpcdrive.schema.param`;
:mod:`gpcdrive.config` derives its ``[pi]`` section from them, and the objects validate
through the same :class:`~gpcdrive.schema.Field`, so both paths report
``pi.<key> = <value> is invalid: allowed <range>``. The runtime controller and its numba
kernels live in :mod:`gpcdrive.control.pi`, which re-exports every name of this module;
this one imports only the foundations, so ``import gpcdrive.config`` stays light.

Tuning (:meth:`PITuning.gains`, :func:`tune_pi`) on the rigid-body model ``k_T / (J_total s)``
with the small time constant ``T_sigma`` (loop delay, :func:`loop_delay_s`):

* ``symmetric_optimum``: ``k_p = J / (a k_T T_sigma)``, ``T_i = a² T_sigma``, crossover
  ``1/(a T_sigma)``, phase margin ``atan(a) - atan(1/a)`` (a = 2: 36.9°).
* ``bandwidth``: both closed-loop poles of the rigid-body loop at ``-ω_b``:
  ``k_p = 2 J ω_b / k_T``, ``k_i = J ω_b² / k_T``.
* ``explicit``: ``pi.kp``, ``pi.ki`` as given.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from gpcdrive.errors import ParameterError
from gpcdrive.plant.two_mass import TwoMassParams
from gpcdrive.schema import check_fields, param, spec_of
from gpcdrive.validate import check_positive

TUNINGS = ("bandwidth", "symmetric_optimum", "explicit")
"""The tuning rules of ``pi.tuning``."""

IDENTITY_BIQUAD = (1.0, 0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class PITuning:
    """The tuning rule of the PI on the rigid-body model (the ``[pi]`` tuning keys).

    Parameters
    ----------
    tuning : {"bandwidth", "symmetric_optimum", "explicit"}
        The rule (see the module docstring).
    bandwidth_hz : float
        ``bandwidth``: double closed-loop pole at ``-2π bandwidth_hz`` (Hz).
    a : float
        ``symmetric_optimum``: the factor a > 1 (crossover ``1/(a T_sigma)``).
    kp, ki : float, optional
        ``explicit``: the gains (A s/rad, A/rad); both required for that rule.

    Examples
    --------
    >>> kp, ki = PITuning("explicit", kp=2.0, ki=30.0).gains(TwoMassParams.kiel2010(), 5e-4)
    >>> kp, ki
    (2.0, 30.0)
    """

    tuning: str = param("bandwidth", "str", "PI tuning on the rigid-body model k_T/(J_total s)",
                        key="pi.tuning", choices=TUNINGS)
    bandwidth_hz: float = param(10.0, "float", "tuning = 'bandwidth': double closed-loop pole "
                                "at -2 pi bandwidth_hz", "Hz", key="pi.bandwidth_hz", lo=0.0,
                                lo_open=True, hi=1e6)
    a: float = param(2.0, "float", "tuning = 'symmetric_optimum': a (crossover 1/(a T_sigma), "
                     "T_i = a^2 T_sigma)", key="pi.a", lo=1.0, lo_open=True, hi=1e6)
    kp: float | None = param(None, "float", "tuning = 'explicit': proportional gain",
                             "A s/rad", key="pi.kp", lo=0.0, lo_open=True, optional=True)
    ki: float | None = param(None, "float", "tuning = 'explicit': integral gain", "A/rad",
                             key="pi.ki", lo=0.0, optional=True)

    def __post_init__(self) -> None:
        check_fields(self)
        if self.tuning == "explicit" and (self.kp is None or self.ki is None):
            # cross-field rule (the spec of one key cannot say it), same message format
            f = spec_of(self, "kp" if self.kp is None else "ki")
            raise ParameterError(f.key, None, f"{f.allowed()} when pi.tuning = 'explicit' "
                                 "(set pi.kp and pi.ki)")

    def gains(self, plant: TwoMassParams, T_sigma_s: float) -> tuple[float, float]:
        """PI gains ``(k_p [A s/rad], k_i [A/rad])`` for ``plant`` and the loop delay
        ``T_sigma_s`` (s; :func:`loop_delay_s`).

        Parameters
        ----------
        plant : TwoMassParams
            The design plant (its ``J_total`` and ``k_T``).
        T_sigma_s : float
            Small time constant of the loop (s; used by ``symmetric_optimum``).

        Returns
        -------
        tuple of float
            ``(k_p, k_i)``.

        Examples
        --------
        >>> p = TwoMassParams.kiel2010()
        >>> kp, ki = PITuning(bandwidth_hz=10.0).gains(p, 5e-4)
        >>> round(kp * p.k_T / (2 * p.J_total), 6) == round(2 * math.pi * 10.0, 6)
        True
        """
        J, kT = plant.J_total, plant.k_T
        if self.tuning == "symmetric_optimum":
            Ts_ = check_positive("T_sigma", T_sigma_s)
            kp_ = J / (self.a * kT * Ts_)
            return kp_, kp_ / (self.a * self.a * Ts_)
        if self.tuning == "bandwidth":
            wb = 2.0 * math.pi * self.bandwidth_hz
            return 2.0 * J * wb / kT, J * wb * wb / kT
        assert self.kp is not None and self.ki is not None  # explicit: __post_init__
        return float(self.kp), float(self.ki)


def loop_delay_s(Ts: float, dead_time: int, current_bandwidth_hz: float | None = None) -> float:
    """Small time constant T_sigma (s): ZOH half sample + d samples dead time (+ current lag).

    Examples
    --------
    >>> loop_delay_s(1e-3, 1)
    0.0015
    """
    t = (dead_time + 0.5) * Ts
    if current_bandwidth_hz is not None:
        t += 1.0 / (2.0 * math.pi * current_bandwidth_hz)
    return t


def tune_pi(plant: TwoMassParams, method: str, T_sigma_s: float, a: float = PITuning.a,
            bandwidth_hz: float = PITuning.bandwidth_hz, kp: float | None = None,
            ki: float | None = None) -> tuple[float, float]:
    """PI gains ``(k_p [A s/rad], k_i [A/rad])`` on the rigid-body model k_T/(J_total s):
    ``PITuning(method, bandwidth_hz, a, kp, ki).gains(plant, T_sigma_s)`` (defaults: the
    declared ones of :class:`PITuning`).

    Examples
    --------
    >>> tune_pi(TwoMassParams.kiel2010(), "explicit", 5e-4, kp=2.0, ki=30.0)
    (2.0, 30.0)
    """
    return PITuning(method, bandwidth_hz, a, kp, ki).gains(plant, T_sigma_s)


@dataclass(frozen=True)
class PIFilters:
    """Filters of the PI law; a value of 0 switches a filter off (the default: all off).

    Parameters
    ----------
    lowpass_hz : float
        Corner of the first-order low-pass on the speed feedback (Hz); discretised with the
        matched pole ``a = exp(-2π f Ts)``: ``y_f(k) = a y_f(k-1) + (1 - a) y(k)``.
    notch_hz : float
        Centre of the notch on the speed feedback (Hz): ``(s² + 2 ζ_z ω s + ω²) /
        (s² + 2 ζ_p ω s + ω²)``, Tustin with pre-warping at ω (exact centre frequency).
    notch_width : float
        ζ_p of the notch (> 0; larger: wider).
    notch_depth : float
        ζ_z / ζ_p in [0, 1): the notch's gain at its centre (0: infinitely deep).
    prefilter_hz : float
        Corner of the first-order reference prefilter (Hz), matched pole like the low-pass.

    Examples
    --------
    >>> PIFilters(lowpass_hz=200.0).active
    True
    """

    lowpass_hz: float = param(0.0, "float", "first-order low-pass on the speed feedback "
                              "(0: off)", "Hz", key="pi.lowpass_hz", lo=0.0)
    notch_hz: float = param(0.0, "float", "notch on the speed feedback, centre (0: off)", "Hz",
                            key="pi.notch_hz", lo=0.0)
    notch_width: float = param(0.3, "float", "notch: pole damping zeta_p (wider for larger)",
                               key="pi.notch_width", lo=0.0, lo_open=True)
    notch_depth: float = param(0.1, "float", "notch: gain at the centre (zeta_z / zeta_p)",
                               key="pi.notch_depth", lo=0.0, hi=1.0, hi_open=True)
    prefilter_hz: float = param(0.0, "float", "first-order reference prefilter (0: off)", "Hz",
                                key="pi.prefilter_hz", lo=0.0)

    def __post_init__(self) -> None:
        check_fields(self)

    @property
    def active(self) -> bool:
        """Any filter on."""
        return self.lowpass_hz > 0.0 or self.notch_hz > 0.0 or self.prefilter_hz > 0.0

    def check_nyquist(self, Ts: float) -> None:
        """Raise :class:`ParameterError` if a corner is not below the Nyquist frequency
        (a rule of the sampling time, which is not a field)."""
        f_nyq = 0.5 / Ts
        for name in ("lowpass_hz", "notch_hz", "prefilter_hz"):
            v = getattr(self, name)
            if v >= f_nyq:
                raise ParameterError(f"pi.{name}", v, f"a number < Nyquist = {f_nyq:g} Hz "
                                     "(0: off)")

    def biquads(self, Ts: float) -> tuple[tuple[float, ...], tuple[float, ...],
                                          tuple[float, ...]]:
        """``(low-pass, notch, prefilter)`` as biquads ``(b0, b1, b2, a1, a2)`` of
        ``(b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2)``; identity where off."""
        self.check_nyquist(Ts)
        return (first_order_lowpass(self.lowpass_hz, Ts),
                notch_biquad(self.notch_hz, self.notch_width, self.notch_depth, Ts),
                first_order_lowpass(self.prefilter_hz, Ts))


def first_order_lowpass(f_hz: float, Ts: float) -> tuple[float, ...]:
    """Matched-pole first-order low-pass of unit DC gain as a biquad (identity for f = 0)."""
    if f_hz <= 0.0:
        return IDENTITY_BIQUAD
    a = math.exp(-2.0 * math.pi * f_hz * Ts)
    return (1.0 - a, 0.0, 0.0, -a, 0.0)


def notch_biquad(f_hz: float, zeta_p: float, depth: float, Ts: float) -> tuple[float, ...]:
    """Notch ``(s² + 2 depth·ζ_p ω s + ω²)/(s² + 2 ζ_p ω s + ω²)``, Tustin pre-warped at ω
    (unit DC and Nyquist gain, gain ``depth`` at f); identity for f = 0."""
    if f_hz <= 0.0:
        return IDENTITY_BIQUAD
    w = 2.0 * math.pi * f_hz
    c = w / math.tan(0.5 * w * Ts)  # pre-warped bilinear constant 2/Ts'
    zz, zp = depth * zeta_p, zeta_p
    w2, c2 = w * w, c * c
    a0 = c2 + 2.0 * zp * w * c + w2
    b0 = (c2 + 2.0 * zz * w * c + w2) / a0
    b1 = 2.0 * (w2 - c2) / a0
    b2 = (c2 - 2.0 * zz * w * c + w2) / a0
    a1 = b1
    a2 = (c2 - 2.0 * zp * w * c + w2) / a0
    return (b0, b1, b2, a1, a2)


__all__ = ["IDENTITY_BIQUAD", "TUNINGS", "PIFilters", "PITuning", "first_order_lowpass",
           "loop_delay_s", "notch_biquad", "tune_pi"]
