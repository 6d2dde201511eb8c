"""Exceptions of gpcdrive.

All exceptions subclass a built-in so callers can catch them generically; the CLI turns
:class:`GpcdriveError` subclasses into a one-line message and exit code 2.
"""

from __future__ import annotations


class GpcdriveError(Exception):
    """Base class of all gpcdrive errors."""


class ParameterError(GpcdriveError, ValueError):
    """An input value is outside its allowed range.

    The message always names the field, the offending value and the allowed range.
    """

    def __init__(self, field: str, value: object, allowed: str) -> None:
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field} = {value!r} is invalid: allowed {allowed}")


class ConfigError(GpcdriveError, ValueError):
    """A configuration file or override cannot be read or does not fit the schema."""


class TimebaseError(GpcdriveError, ValueError):
    """Discrete objects with different sampling times were combined."""


class UnstableDesignWarning(UserWarning):
    """The nominal closed loop of a design is unstable."""
