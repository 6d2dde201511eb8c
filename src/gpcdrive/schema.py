"""Parameter specifications: one declaration of type, unit, range and help text per parameter.

A parameter dataclass (:class:`~gpcdrive.plant.TwoMassParams`,
:class:`~gpcdrive.design.GPCSettings`, :class:`~gpcdrive.sim.scenario.Scenario`, ...) declares
each field with :func:`param`, which stores a :class:`Field` in the field's ``metadata``. The
same :class:`Field` then

* validates the value when the object is built (:func:`check_fields`, called from
  ``__post_init__``), and
* becomes the configuration key of that field (:mod:`gpcdrive.config` derives its TOML
  schema from the dataclasses with :func:`fields_of`),

so a range is written once and both paths report it with one message format::

    <section.key> = <value> is invalid: allowed <range>

This module sits at the bottom of the package (it imports only numpy and
:mod:`gpcdrive.errors`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from gpcdrive.errors import ParameterError

SPEC = "gpcdrive.spec"
"""Key of the :class:`Field` in a dataclass field's ``metadata``."""

MISSING = dataclasses.MISSING


@dataclass(frozen=True)
class Field:
    """The specification of one parameter (= one configuration key).

    Parameters
    ----------
    kind : str
        ``float``, ``int``, ``str`` (one of ``choices``, or free text without choices),
        ``bool``, ``floats`` (number or list of numbers),
        ``polynomial`` (list of numbers), ``pairs`` (list of [t, value] pairs).
    default : object
        Default value (the configuration's default; ``None`` for optional keys).
    doc : str
        One-line help text.
    unit : str
        SI unit, shown in the allowed range.
    lo, hi : float, optional
        Range limits; ``lo_open`` / ``hi_open`` make them strict.
    choices : tuple of str
        Allowed values of a ``str`` field.
    optional : bool
        ``None`` is allowed (unset).
    min_items : int
        Least number of pairs of a ``pairs`` field.
    key : str
        ``section.key`` of the configuration (the name in error messages); empty: not a
        configuration key.

    Examples
    --------
    >>> f = Field("float", 0.3, "simulated time", "s", lo=0.0, lo_open=True)
    >>> f.allowed()
    'a number > 0 (s)'
    """

    kind: str
    default: Any
    doc: str
    unit: str = ""
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[str, ...] = ()
    optional: bool = False
    min_items: int = 0
    key: str = ""

    def allowed(self) -> str:
        """Human-readable allowed range."""
        if self.kind == "str":
            if not self.choices:  # free text
                return "a string"
            return "one of " + ", ".join(repr(c) for c in self.choices)
        if self.kind == "bool":
            return "true or false"
        if self.kind == "pairs":
            least = f"at least {self.min_items} " if self.min_items else ""
            return f"a list of {least}[t_s, value] pairs with t_s >= 0 in increasing order"
        if self.kind == "polynomial":
            return "a list of numbers"
        what = {"int": "an integer", "float": "a number", "floats": "a number or list of numbers"}
        parts = []
        if self.lo is not None:
            parts.append(f"{'>' if self.lo_open else '>='} {self.lo:g}")
        if self.hi is not None:
            parts.append(f"{'<' if self.hi_open else '<='} {self.hi:g}")
        rng = (" " + " and ".join(parts)) if parts else ""
        unit = f" ({self.unit})" if self.unit else ""
        return f"{what[self.kind]}{rng}{unit}"

    def fail(self, value: Any, key: str | None = None) -> ParameterError:
        """The error for ``value`` (named by ``key`` or :attr:`key`)."""
        return ParameterError(key or self.key, value, self.allowed())


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _check_range(key: str, v: float, f: Field, shown: Any) -> None:
    ok = math.isfinite(v)
    if ok and f.lo is not None:
        ok = v > f.lo if f.lo_open else v >= f.lo
    if ok and f.hi is not None:
        ok = v < f.hi if f.hi_open else v <= f.hi
    if not ok:
        raise f.fail(shown, key)


def check_value(key: str, value: Any, f: Field) -> Any:
    """Validate and normalise one value against ``f``.

    Parameters
    ----------
    key : str
        ``section.key`` named in the error.
    value : object
        The value (TOML types: numbers, strings, booleans, lists).
    f : Field
        Its specification.

    Returns
    -------
    object
        The normalised value (floats as ``float``, pairs as lists of two floats, ...).

    Raises
    ------
    ParameterError
        ``"<key> = <value> is invalid: allowed <range>"``.

    Examples
    --------
    >>> check_value("sim.t_end", 2, Field("float", 0.3, "simulated time", "s", lo=0.0))
    2.0
    """
    if value is None:
        if f.optional:
            return None
        raise f.fail(value, key)
    if f.kind == "float":
        if not _is_number(value):
            raise f.fail(value, key)
        _check_range(key, float(value), f, float(value))
        return float(value)
    if f.kind == "int":
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        if not isinstance(value, int) or isinstance(value, bool):
            raise f.fail(value, key)
        _check_range(key, value, f, value)
        return value
    if f.kind == "str":
        if not isinstance(value, str) or (f.choices and value not in f.choices):
            raise f.fail(value, key)
        return value
    if f.kind == "bool":
        if not isinstance(value, bool):
            raise f.fail(value, key)
        return value
    if f.kind == "floats":
        vals = value if isinstance(value, list) else [value]
        if not vals or not all(_is_number(v) for v in vals):
            raise f.fail(value, key)
        for v in vals:
            _check_range(key, float(v), f, float(v))
        out = [float(v) for v in vals]
        return out if isinstance(value, list) else out[0]
    if f.kind == "polynomial":
        if not isinstance(value, list) or not value or not all(_is_number(v) for v in value):
            raise f.fail(value, key)
        if not all(math.isfinite(v) for v in value):
            raise f.fail(value, key)
        return [float(v) for v in value]
    if f.kind == "pairs":
        return _check_pairs(key, value, f)
    raise AssertionError(f"unknown field kind {f.kind}")  # schema bug, not user input


def _check_pairs(key: str, value: Any, f: Field) -> list[list[float]]:
    if not isinstance(value, list) or len(value) < f.min_items:
        raise f.fail(value, key)
    out: list[list[float]] = []
    last = -math.inf
    for item in value:
        if (not isinstance(item, list) or len(item) != 2
                or not all(_is_number(v) and math.isfinite(v) for v in item)
                or item[0] < 0 or item[0] < last):
            raise f.fail(value, key)
        last = item[0]
        out.append([float(item[0]), float(item[1])])
    return out


def param(default: Any, kind: str, doc: str, unit: str = "", *, key: str, **spec: Any) -> Any:
    """A dataclass field whose ``metadata`` holds its :class:`Field` (see module docstring).

    ``default`` is the dataclass default (``MISSING``: required); the configuration default
    is the same unless the owner supplies another (e.g. a named constructor's values).

    Examples
    --------
    >>> from dataclasses import dataclass
    >>> @dataclass(frozen=True)
    ... class Run:
    ...     t_end: float = param(0.3, "float", "simulated time", "s", key="sim.t_end", lo=0.0)
    >>> spec_of(Run, "t_end").allowed()
    'a number >= 0 (s)'
    """
    cfg_default = None if default is MISSING else default
    f = Field(kind, cfg_default, doc, unit, key=key, **spec)
    if isinstance(default, list | dict):
        raise TypeError("mutable default: use a tuple")
    return dataclasses.field(default=default, metadata={SPEC: f})


def shared(f: Field) -> Any:
    """A dataclass field declared by an existing :class:`Field` ``f`` (default ``f.default``):
    one declaration for a parameter that a lower-layer function checks and a higher-layer
    dataclass holds (e.g. the dead time ``control.dead_time``: ``plant.discrete.DEAD_TIME``,
    ``Scenario.dead_time``).

    Examples
    --------
    >>> from dataclasses import dataclass
    >>> D = Field("int", 1, "dead time", "samples", lo=0, hi=1000, key="control.dead_time")
    >>> @dataclass(frozen=True)
    ... class Run:
    ...     dead_time: int = shared(D)
    >>> Run().dead_time, spec_of(Run, "dead_time") is D
    (1, True)
    """
    return dataclasses.field(default=f.default, metadata={SPEC: f})


def spec_of(cls: Any, name: str) -> Field:
    """The :class:`Field` of dataclass field ``name`` of ``cls`` (class or instance)."""
    for fl in dataclasses.fields(cls):
        if fl.name == name:
            return fl.metadata[SPEC]
    raise KeyError(name)


_FIELDS: dict[type, tuple[tuple[str, str, Field], ...]] = {}
"""``(attribute name, config key, Field)`` of the :func:`param` fields per dataclass, computed
once per class (``dataclasses.fields`` walks the class on every call: ~7 µs per object built)."""


def _param_fields(cls: Any) -> tuple[tuple[str, str, Field], ...]:
    t = cls if isinstance(cls, type) else type(cls)
    out = _FIELDS.get(t)
    if out is None:
        out = tuple((fl.name, fl.metadata[SPEC].key, fl.metadata[SPEC])
                    for fl in dataclasses.fields(t) if SPEC in fl.metadata)
        _FIELDS[t] = out
    return out


def fields_of(cls: Any) -> dict[str, tuple[str, Field]]:
    """``{attribute name: (config key, Field)}`` of every :func:`param` field of ``cls``."""
    return {name: (key, f) for name, key, f in _param_fields(cls)}


def check_param(cls: Any, name: str, value: Any, *, required: bool = False) -> Any:
    """Validate one value against the :class:`Field` of field ``name`` of ``cls`` (the same
    check and message as building ``cls``); ``required``: ``None`` is refused even if the
    field is optional (an argument that must be set where it is used).

    Examples
    --------
    >>> from gpcdrive.control.pi_settings import PITuning
    >>> check_param(PITuning, "kp", 2)
    2.0
    >>> check_param(PITuning, "kp", 0.0)
    Traceback (most recent call last):
    ...
    gpcdrive.errors.ParameterError: pi.kp = 0.0 is invalid: allowed a number > 0 (A s/rad)
    """
    f = spec_of(cls, name)
    if required and f.optional:
        f = dataclasses.replace(f, optional=False)
    return check_value(f.key, to_config_value(value), f)


def to_config_value(v: Any) -> Any:
    """A field value in configuration (TOML) form: tuples and arrays become lists
    (recursively), numpy scalars Python numbers."""
    if isinstance(v, np.ndarray):
        return to_config_value(v.tolist())
    if isinstance(v, tuple | list):  # plain floats as they are (no call per number)
        return [x if type(x) is float else to_config_value(x) for x in v]
    if isinstance(v, np.generic):
        return v.item()
    return v


def _normal_ok(v: tuple, f: Field) -> bool:
    """True if ``v`` is a "floats" or "pairs" value in stored form (tuples of floats) that
    :func:`check_value` accepts; False sends it through :func:`check_value` (its message)."""
    if f.kind == "floats":
        if not v:
            return False
        for x in v:
            if type(x) is not float:
                return False
            try:
                _check_range(f.key, x, f, x)
            except ParameterError:
                return False
        return True
    if len(v) < f.min_items:
        return False
    last = -math.inf
    for item in v:
        if type(item) is not tuple or len(item) != 2:
            return False
        a, b = item
        if (type(a) is not float or type(b) is not float or not math.isfinite(a)
                or not math.isfinite(b) or a < 0 or a < last):
            return False
        last = a
    return True


def check_fields(obj: Any, only: tuple[str, ...] | None = None) -> None:
    """Validate (and normalise in place) every :func:`param` field of the frozen dataclass
    ``obj`` against its :class:`Field`; sequences are stored as tuples. Raises
    :class:`~gpcdrive.errors.ParameterError` naming the configuration key."""
    for name, key, f in _param_fields(obj):
        if only is not None and name not in only:
            continue
        v = getattr(obj, name)
        kind, tv = f.kind, type(v)
        # fast paths, the same checks as check_value for values already in normal form
        # (a float for "float", an int for "int", ...): the value stays the very object
        if (tv is float and kind == "float") or (tv is int and kind == "int"):
            _check_range(key, v, f, v)
            continue
        if tv is str and kind == "str":
            if f.choices and v not in f.choices:
                raise f.fail(v, key)
            continue
        if tv is bool and kind == "bool":
            continue
        if tv is tuple and kind in ("floats", "pairs") and _normal_ok(v, f):
            continue  # stored as tuples of floats already and valid: check_value keeps them
        out = check_value(key, to_config_value(v), f)
        if isinstance(out, list):
            out = tuple(tuple(x) if isinstance(x, list) else x for x in out)
        object.__setattr__(obj, name, out)
