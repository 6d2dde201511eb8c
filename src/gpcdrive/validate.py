"""Validators of single values at the API boundary: each raises
:class:`~gpcdrive.errors.ParameterError` naming the field, the value and the allowed range."""

from __future__ import annotations

import math
import operator

from gpcdrive.errors import ParameterError


def as_float(field: str, value: object) -> float:
    """``value`` as a finite float (booleans rejected)."""
    if isinstance(value, bool):
        raise ParameterError(field, value, "a finite number")
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ParameterError(field, value, "a finite number") from None
    if not math.isfinite(v):
        raise ParameterError(field, value, "a finite number")
    return v


def check_positive(field: str, value: float) -> float:
    """``value`` as float if finite and > 0."""
    v = as_float(field, value)
    if not v > 0.0:
        raise ParameterError(field, value, "a finite number > 0")
    return v


def check_nonnegative(field: str, value: float) -> float:
    """``value`` as float if finite and >= 0."""
    v = as_float(field, value)
    if not v >= 0.0:
        raise ParameterError(field, value, "a finite number >= 0")
    return v


def check_int(field: str, value: object, lo: int, hi: int, unit: str = "") -> int:
    """``value`` as int if an integer (or integral float) in [lo, hi]."""
    allowed = f"an integer in [{lo}, {hi}]" + (f" ({unit})" if unit else "")
    if isinstance(value, bool):
        raise ParameterError(field, value, allowed)
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    try:
        v = operator.index(value)  # type: ignore[arg-type]
    except TypeError:
        raise ParameterError(field, value, allowed) from None
    if not lo <= v <= hi:
        raise ParameterError(field, value, allowed)
    return v
