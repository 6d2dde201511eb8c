"""JSON conversion shared by the CLI and the app: numpy values to plain JSON types.

One serialisation for ``--json`` output and the app's ``/api/`` responses, so both print the
same text for the same object.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np


def jsonable(x: Any) -> Any:
    """Convert numpy values/arrays (and complex numbers as [re, im]) to JSON types.

    Non-finite floats become ``None`` (JSON ``null``).

    Parameters
    ----------
    x : any
        A dict, list, tuple, numpy array or scalar (nested freely).

    Returns
    -------
    any
        The same structure made of dict, list, str, int, float, bool and None.

    Examples
    --------
    >>> jsonable({"a": np.array([1.0, np.inf]), "z": 1 + 2j})
    {'a': [1.0, None], 'z': [1.0, 2.0]}
    """
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, complex | np.complexfloating):
        return [float(x.real), float(x.imag)]
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, float | np.floating):
        v = float(x)
        return v if math.isfinite(v) else None
    return x


def dumps(obj: Any) -> str:
    """The one-line JSON text of ``obj`` (as ``--json`` prints it, without the newline).

    Parameters
    ----------
    obj : any
        Anything :func:`jsonable` accepts.

    Returns
    -------
    str
        Compact JSON; never contains NaN or Infinity.

    Examples
    --------
    >>> dumps({"x": np.float64(0.5)})
    '{"x": 0.5}'
    """
    return json.dumps(jsonable(obj), allow_nan=False)
