"""Exceptions of gpcdrive.

All exceptions subclass a built-in so callers can catch them generically; the CLI turns
:class:`GpcdriveError` subclasses into a one-line message and exit code 2 (bad input). Any
other exception reaching the CLI is a bug: exit 1 and an "internal error" line.

Every class here pickles and unpickles to an equal exception (same type, message and
attributes): they cross process boundaries (process pools, Dask workers). A subclass whose
``__init__`` takes other arguments than the message records them in ``_init_args``.
"""

from __future__ import annotations

from typing import Any


class GpcdriveError(Exception):
    """Base class of all gpcdrive errors (bad input: exit code 2 in the CLI).

    Examples
    --------
    >>> import pickle
    >>> e = pickle.loads(pickle.dumps(ParameterError("gpc.Np", 0, "integer in [1, 5000]")))
    >>> (e.field, str(e))
    ('gpc.Np', 'gpc.Np = 0 is invalid: allowed integer in [1, 5000]')
    """

    _init_args: tuple[Any, ...] | None = None

    def __reduce__(self) -> tuple[Any, ...]:
        args = self._init_args if self._init_args is not None else self.args
        state = {k: v for k, v in self.__dict__.items() if k != "_init_args"}
        return (type(self), args, state or None)


class ParameterError(GpcdriveError, ValueError):
    """An input value is outside its allowed range.

    The message always names the field, the offending value and the allowed range.

    Parameters
    ----------
    field : str
        The config key or argument, e.g. ``"gpc.Np"``.
    value : object
        The offending value (shown with ``repr``).
    allowed : str
        The allowed range in words, e.g. ``"integer in [1, 5000]"``.

    Examples
    --------
    >>> e = ParameterError("gpc.Np", 0, "integer in [1, 5000]")
    >>> isinstance(e, ValueError), str(e)
    (True, 'gpc.Np = 0 is invalid: allowed integer in [1, 5000]')
    """

    def __init__(self, field: str, value: object, allowed: str) -> None:
        self._init_args = (field, value, allowed)
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field} = {value!r} is invalid: allowed {allowed}")


class ConfigError(GpcdriveError, ValueError):
    """A configuration file or override cannot be read or does not fit the schema.

    Examples
    --------
    >>> from gpcdrive import config
    >>> try:
    ...     config.load(overrides=["gpc.no_such_key=1"])
    ... except ConfigError as e:
    ...     print(type(e).__name__, isinstance(e, ValueError))
    ConfigError True
    """


class InputFileError(ConfigError):
    """An input file (``--config``, ``--grid-file``, ``config show FILE``) cannot be used.

    Parameters
    ----------
    path : str
        The file as given.
    reason : str
        Why, in words (not a regular file, too large, not UTF-8, ...).
    """

    def __init__(self, path: str, reason: str) -> None:
        self._init_args = (path, reason)
        self.path = path
        self.reason = reason
        super().__init__(f"{path}: {reason}")


class CostLimitError(GpcdriveError, ValueError):
    """The requested work exceeds a configured bound (``[limits]``).

    Parameters
    ----------
    what : str
        The work and the keys that set it, e.g. ``"simulation steps (sim.t_end·control.fs
        ·sim.substeps)"``.
    cost : float
        The estimated amount.
    limit_key : str
        The ``[limits]`` key bounding it, e.g. ``"limits.max_sim_steps"``.
    limit : float
        Its value.
    """

    def __init__(self, what: str, cost: float, limit_key: str, limit: float) -> None:
        self._init_args = (what, cost, limit_key, limit)
        self.what = what
        self.cost = cost
        self.limit_key = limit_key
        self.limit = limit
        super().__init__(f"{what} = {cost:.4g} exceeds {limit_key} = {limit:.4g} (lower "
                         f"the keys, or raise the limit with --set {limit_key}=...)")


class TimebaseError(GpcdriveError, ValueError):
    """Discrete objects with different sampling times were combined."""


class UnstableDesignWarning(UserWarning):
    """The nominal closed loop of a design is unstable.

    Issued by :func:`gpcdrive.design.gpc.design_gpc` (``warn_unstable=True``) with the
    largest closed-loop pole magnitude in the message.

    Examples
    --------
    >>> import warnings
    >>> with warnings.catch_warnings():
    ...     warnings.simplefilter("error", UnstableDesignWarning)
    ...     try:
    ...         warnings.warn("max |z| = 1.2", UnstableDesignWarning, stacklevel=2)
    ...     except UnstableDesignWarning as w:
    ...         print(w)
    max |z| = 1.2
    """
