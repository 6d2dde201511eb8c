"""Speed-sensor models: encoder quantisation, white noise (numba, shared by every kernel).

The controller sees only the measured motor speed ``w_meas`` (rad/s)::

    w_meas(k) = (Q(phi(k)) - Q(phi(k-1))) / Ts + n(k)      (encoder, lines > 0)
    w_meas(k) = w_drive(k) + n(k)                            (ideal sensor, lines = 0)

``Q(phi) = res·floor(phi/res)`` with ``res = 2π / lines`` (rad): ``lines`` are counts per
revolution as the counter sees them (give 4 × the line count for x4 quadrature decoding).
``n(k)`` is Gaussian white noise of standard deviation ``noise_std`` (rad/s) from a
self-contained splitmix64 generator (Box–Muller), so a run is reproducible from its seed and
every scenario of a parallel batch owns its generator state (a uint64 array of length
:data:`RNG_STATE_SIZE` = 1, the splitmix64 counter).

Parameters are packed in a float64 array (:func:`pack_sensor`); the sensor's running state (the
last encoder count) is a float64 array of length :data:`SENSOR_STATE_SIZE`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# packed sensor parameters
SP_LINES, SP_RES, SP_NOISE, SP_TS = range(4)
N_SENSOR = 4
# sensor state
SS_COUNT = 0  # last encoder count floor(phi/res)
SENSOR_STATE_SIZE = 1
# rng state: [splitmix64 counter] (uint64)
RNG_STATE_SIZE = 1

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_INV_2_53 = 1.0 / 9007199254740992.0


def pack_sensor(encoder_lines: int, noise_std_rad_s: float, Ts: float) -> np.ndarray:
    """Packed sensor parameters: encoder counts per revolution (0: ideal), noise std (rad/s)."""
    lines = int(encoder_lines)
    res = 2.0 * math.pi / lines if lines > 0 else 0.0
    return np.array([lines, res, float(noise_std_rad_s), float(Ts)], dtype=np.float64)


def new_rng(seed: int) -> np.ndarray:
    """Generator state for ``seed`` (splitmix64 counter)."""
    return np.array([int(seed) & (2**64 - 1)], dtype=np.uint64)


@njit(cache=True)
def rng_next(rng):
    """Next 64-bit output of splitmix64 (Steele, Lea, Flood 2014); advances ``rng``."""
    x = rng[0] + _GOLDEN
    rng[0] = x
    z = (x ^ (x >> np.uint64(30))) * _MIX1
    z = (z ^ (z >> np.uint64(27))) * _MIX2
    return z ^ (z >> np.uint64(31))


@njit(cache=True)
def rng_uniform(rng):
    """Uniform number in [0, 1) with 53 random bits."""
    return (rng_next(rng) >> np.uint64(11)) * _INV_2_53


@njit(cache=True)
def rng_normal(rng):
    """Standard normal number (Box–Muller, one of the pair; two uniforms per call)."""
    u1 = 1.0 - rng_uniform(rng)  # (0, 1]
    u2 = rng_uniform(rng)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


@njit(cache=True)
def encoder_count(phi, res):
    """Encoder count floor(phi / res) of the motor angle phi (rad) as float."""
    return math.floor(phi / res)


@njit(cache=True)
def sensor_init(sp, ss, phi0, w0):
    """Start as if the motor had turned at w0 (rad/s) before t = 0 and stands at phi0 (rad)."""
    if sp[SP_LINES] > 0.0:
        ss[SS_COUNT] = encoder_count(phi0 - w0 * sp[SP_TS], sp[SP_RES])
    else:
        ss[SS_COUNT] = 0.0


@njit(cache=True, inline="always")
def measure_speed(sp, ss, rng, w_drive, phi):
    """Measured motor speed (rad/s) at a sampling instant from speed w_drive and angle phi."""
    if sp[SP_LINES] > 0.0:
        c = encoder_count(phi, sp[SP_RES])
        w = (c - ss[SS_COUNT]) * sp[SP_RES] / sp[SP_TS]
        ss[SS_COUNT] = c
    else:
        w = w_drive
    if sp[SP_NOISE] > 0.0:
        w += sp[SP_NOISE] * rng_normal(rng)
    return w
