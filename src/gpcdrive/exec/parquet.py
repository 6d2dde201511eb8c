"""A study's rows as one Parquet file (pyarrow), streamed in row groups.

A batch's rows come from its chunk store one chunk after another; :func:`write_parquet`
writes them into typed, nullable columns a row group at a time, so a 10⁶-row study never
holds more than one group in memory. Floats are float64 (exact, like the JSON-lines parts),
integers int64, flags bool, texts string, text lists ``list<string>``; any other value (a
list of numbers, a step profile) is stored as its JSON text. The file is written under a
temporary name and renamed when complete: a reader never sees half a file.

pyarrow is imported when a file is written (``pip install 'gpcdrive[parquet]'``).
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from gpcdrive.errors import ConfigError

KINDS = ("float", "int", "bool", "str", "strs", "json")
"""Column kinds: float64, int64, bool, string, list of strings, JSON text."""

GROUP_ROWS = 65536
"""Rows per Parquet row group (the memory a write holds at once)."""


def schema_kind(field_kind: str) -> str:
    """The column kind of a configuration value of ``field_kind`` (:class:`~gpcdrive.schema.Field`).

    Examples
    --------
    >>> schema_kind("float"), schema_kind("pairs")
    ('float', 'json')
    """
    return field_kind if field_kind in ("float", "int", "bool", "str") else "json"


def _cell(v: Any, kind: str, name: str) -> Any:
    if v is None:
        return None
    if kind == "float":
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise ConfigError(f"column {name} = {v!r} is invalid: allowed a number")
        return float(v)
    if kind == "int":
        if isinstance(v, float) and v.is_integer():
            return int(v)
        if isinstance(v, bool) or not isinstance(v, int):
            raise ConfigError(f"column {name} = {v!r} is invalid: allowed an integer")
        return v
    if kind == "bool":
        return bool(v)
    if kind == "str":
        return str(v)
    if kind == "strs":
        return [str(x) for x in v]
    return json.dumps(v)


def write_parquet(path: str | Path, rows: Iterable[Mapping[str, Any]],
                  columns: Sequence[tuple[str, str]], group_rows: int = GROUP_ROWS) -> int:
    """Write ``rows`` as the Parquet file ``path`` with the typed ``columns``.

    Parameters
    ----------
    path : str or Path
        The file (replaced when complete).
    rows : iterable of dict
        The rows (a missing key or None is a null cell).
    columns : sequence of (name, kind)
        Column names in order and their kinds (:data:`KINDS`).
    group_rows : int
        Rows per row group.

    Returns
    -------
    int
        Number of rows written.

    Raises
    ------
    ConfigError
        A kind not in :data:`KINDS`, or a value that does not fit its column.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> import pyarrow.parquet as pq
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "rows.parquet"
    >>> write_parquet(p, [{"a": 0.1, "b": True}, {"a": None, "b": False}],
    ...               [("a", "float"), ("b", "bool")])
    2
    >>> pq.read_table(p).to_pylist()
    [{'a': 0.1, 'b': True}, {'a': None, 'b': False}]
    """
    try:
        import pyarrow as pa  # noqa: PLC0415  (optional, heavy)
        import pyarrow.parquet as pq  # noqa: PLC0415
    except ImportError:
        raise ConfigError("--parquet is invalid here: allowed with pyarrow installed "
                          "(pip install 'gpcdrive[parquet]')") from None

    types = {"float": pa.float64(), "int": pa.int64(), "bool": pa.bool_(),
             "str": pa.string(), "strs": pa.list_(pa.string()), "json": pa.string()}
    for name, kind in columns:
        if kind not in types:
            raise ConfigError(f"column {name} kind = {kind!r} is invalid: allowed one of "
                              f"{', '.join(KINDS)}")
    if group_rows < 1:
        raise ConfigError(f"group_rows = {group_rows} is invalid: allowed an integer >= 1")
    schema = pa.schema([(name, types[kind]) for name, kind in columns])
    target = Path(path)
    tmp = target.with_name(f".{target.name}.{os.getpid()}.tmp")
    n = 0
    try:
        with pq.ParquetWriter(tmp, schema) as w:
            cols: dict[str, list[Any]] = {name: [] for name, _ in columns}
            for r in rows:
                for name, kind in columns:
                    cols[name].append(_cell(r.get(name), kind, name))
                n += 1
                if n % group_rows == 0:
                    w.write_table(pa.table(cols, schema=schema))
                    cols = {name: [] for name, _ in columns}
            if n == 0 or n % group_rows:
                w.write_table(pa.table(cols, schema=schema))
        os.replace(tmp, target)
    finally:
        tmp.unlink(missing_ok=True)
    return n
