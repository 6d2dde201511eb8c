"""Runtime controllers: RST form and the paper's literal law, both with the limitation network.

The names below are imported lazily (PEP 562), so the light settings module
:mod:`gpcdrive.control.pi_settings` (the ``[pi]`` keys) can be imported without the numba
kernels of :mod:`gpcdrive.control.rst`.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {"RSTController": "gpcdrive.control.rst", "TimeDomainGPC": "gpcdrive.control.rst"}

__all__ = ["RSTController", "TimeDomainGPC"]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'gpcdrive.control' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)
