"""The current limit ``control.i_max``, declared once (no numba).

Every controller clips its output, the q-current reference i_sq*, to ``±i_max``; the run
(:class:`gpcdrive.sim.scenario.Scenario`), the runtime controllers, the R-FOC settings and the
C generator all check that limit against :data:`I_MAX`, so they report one message::

    control.i_max = 0.0 is invalid: allowed a number > 0 (A)
"""

from __future__ import annotations

from typing import Any

from gpcdrive.schema import Field, check_value, to_config_value

I_MAX = Field("float", 8.0, "limit of the q-current reference i_sq*", "A", key="control.i_max",
              lo=0.0, lo_open=True)
"""The declaration of the current limit (``Scenario.i_max_A`` holds it)."""

W_MAX = Field("float", None, "plausibility bound on |measured speed| and |reference| of the "
              "controller (simulated, generated, runtime): samples beyond it are held like a "
              "non-finite sample (default: 4 x plant.speed_rated_rad_s)", "rad/s",
              key="control.w_max_rad_s", lo=0.0, lo_open=True, optional=True)
"""The declaration of the speed plausibility bound (``Scenario.w_max_rad_s`` holds it; the
configuration resolves its default, :meth:`gpcdrive.config.Config.w_max_rad_s`)."""


def check_i_max(value: Any, field: str = "control.i_max") -> float:
    """``value`` as a float if a valid current limit (:data:`I_MAX`), else raise
    :class:`~gpcdrive.errors.ParameterError` naming ``field``.

    Parameters
    ----------
    value : float
        The limit (A).
    field : str
        The name in the error message.

    Returns
    -------
    float
        The limit.

    Examples
    --------
    >>> check_i_max(8)
    8.0
    """
    return check_value(field, to_config_value(value), I_MAX)


__all__ = ["I_MAX", "W_MAX", "check_i_max"]
