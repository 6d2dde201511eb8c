"""Experiment data: the CSV format of ``gpcdrive identify`` and its checks at the boundary.

One header row whose names carry the units, then one row per sampling instant (uniform)::

    t_s,r_A,i_sq_ref_A,w_M_rad_s[,w_L_rad_s]

``r_A`` is the excitation added to the current reference, ``i_sq_ref_A`` the total q-current
reference given to the current loop, ``w_M_rad_s`` the measured motor speed, ``w_L_rad_s``
(optional) the load speed. Column order is free; other columns are ignored. Lines starting
with ``#`` are comments. A header cell may carry its unit in brackets as ``sim.csv`` does
(``t_s [s]``, what ``gpcdrive excite`` writes); the bracket is ignored when matching names.

Bad data raises :class:`DataError` (a ``ValueError``: exit code 2 in the CLI) with one line
naming the column, the row and what is allowed.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gpcdrive.errors import GpcdriveError
from gpcdrive.fileio import strip_unit, unit_header

COLUMNS = ("t_s", "r_A", "i_sq_ref_A", "w_M_rad_s")
"""Required columns."""
OPTIONAL_COLUMNS = ("w_L_rad_s",)
UNIFORM_RTOL = 1e-3
"""Largest accepted |Δt_k - Δt| / Δt (sampling jitter of the logger)."""


class DataError(GpcdriveError, ValueError):
    """Experiment data that cannot be identified from (names the column/row and the rule)."""


class IdentificationWarning(UserWarning):
    """The data were identified, but a check says the result may be unreliable."""


@dataclass(frozen=True)
class ExperimentData:
    """One experiment, uniformly sampled, SI units.

    Parameters
    ----------
    t_s : ndarray
        Sampling instants (s), uniform.
    r_A : ndarray
        Excitation added to the current reference (A).
    i_sq_ref_A : ndarray
        Total q-current reference (A).
    w_M_rad_s : ndarray
        Measured motor speed (rad/s).
    w_L_rad_s : ndarray or None
        Load speed (rad/s), if measured.

    Examples
    --------
    >>> t = np.arange(20) / 1000.0
    >>> d = ExperimentData(t, np.zeros(20), np.zeros(20), np.ones(20))
    >>> round(d.Ts, 6)
    0.001
    """

    t_s: np.ndarray
    r_A: np.ndarray
    i_sq_ref_A: np.ndarray
    w_M_rad_s: np.ndarray
    w_L_rad_s: np.ndarray | None = None

    def __post_init__(self) -> None:
        cols = {"t_s": self.t_s, "r_A": self.r_A, "i_sq_ref_A": self.i_sq_ref_A,
                "w_M_rad_s": self.w_M_rad_s}
        if self.w_L_rad_s is not None:
            cols["w_L_rad_s"] = self.w_L_rad_s
        n = None
        for name, v in cols.items():
            a = np.asarray(v, dtype=float)
            if a.ndim != 1:
                raise DataError(f"{name} has shape {a.shape}: allowed a 1-D column")
            if n is None:
                n = a.size
            elif a.size != n:
                raise DataError(f"{name} has {a.size} rows: allowed {n}, as t_s")
            bad = np.flatnonzero(~np.isfinite(a))
            if bad.size:
                raise DataError(f"{name} is not finite (NaN/inf) in {bad.size} row(s), first "
                                f"at data row {bad[0] + 1}: allowed finite numbers only")
            object.__setattr__(self, name, a)
        check_time(self.t_s)

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.t_s.size)

    @property
    def Ts(self) -> float:
        """Sampling time (s): the mean step of ``t_s``."""
        return float((self.t_s[-1] - self.t_s[0]) / (self.n - 1))

    @property
    def fs(self) -> float:
        """Sampling frequency (Hz)."""
        return 1.0 / self.Ts

    @property
    def duration_s(self) -> float:
        """Record length n Ts (s)."""
        return self.n * self.Ts


def check_time(t: np.ndarray) -> None:
    """Raise :class:`DataError` unless ``t`` increases with a uniform step."""
    if t.size < 16:
        raise DataError(f"t_s has {t.size} rows: allowed at least 16")
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        k = int(bad[0])
        raise DataError(f"t_s is not increasing at data row {k + 2} ({t[k]!r} -> {t[k + 1]!r}):"
                        f" allowed strictly increasing time")
    mean = (t[-1] - t[0]) / (t.size - 1)
    dev = np.abs(dt - mean) / mean
    k = int(np.argmax(dev))
    if dev[k] > UNIFORM_RTOL:
        raise DataError(f"t_s is not uniformly sampled: step {dt[k]:.6g} s at data row {k + 2}"
                        f" vs mean {mean:.6g} s: allowed within {UNIFORM_RTOL:.0e} relative")


def to_csv(data: ExperimentData) -> str:
    """CSV text of ``data`` (header with units, 12 significant digits)."""
    cols = [("t_s", data.t_s), ("r_A", data.r_A), ("i_sq_ref_A", data.i_sq_ref_A),
            ("w_M_rad_s", data.w_M_rad_s)]
    if data.w_L_rad_s is not None:
        cols.append(("w_L_rad_s", data.w_L_rad_s))
    return columns_csv(cols)


def columns_csv(cols: list[tuple[str, np.ndarray]]) -> str:
    """CSV text of named columns (header row, then ``%.12g`` values)."""
    arr = np.column_stack([c for _, c in cols])
    buf = io.StringIO()
    buf.write(",".join(unit_header(n) for n, _ in cols) + "\n")  # `t_s [s]`, as sim.csv
    np.savetxt(buf, arr, delimiter=",", fmt="%.12g")
    return buf.getvalue()


def read_csv(path: str | Path) -> ExperimentData:
    """Read and check an experiment CSV (see module docstring).

    Parameters
    ----------
    path : str or Path
        The CSV file.

    Returns
    -------
    ExperimentData

    Examples
    --------
    >>> import tempfile, os
    >>> t = np.arange(20) / 1000.0
    >>> p = os.path.join(tempfile.mkdtemp(), "d.csv")
    >>> _ = open(p, "w").write(to_csv(ExperimentData(t, t, t, t)))
    >>> read_csv(p).n
    20
    """
    cols = read_columns(path, COLUMNS, OPTIONAL_COLUMNS, "DATA")
    return ExperimentData(cols["t_s"], cols["r_A"], cols["i_sq_ref_A"], cols["w_M_rad_s"],
                          cols.get("w_L_rad_s"))


def read_excitation(path: str | Path, fs: float) -> np.ndarray:
    """r (A) per sampling period from an excitation CSV (``t_s,r_A``, e.g. ``excitation.csv``
    of ``gpcdrive excite``), checked to be uniformly sampled at ``fs`` (Hz).

    Parameters
    ----------
    path : str or Path
        The CSV file.
    fs : float
        The control's sampling frequency (Hz): the file's rate must equal it.

    Returns
    -------
    ndarray

    Examples
    --------
    >>> import tempfile, os
    >>> t = np.arange(20) / 1000.0
    >>> p = os.path.join(tempfile.mkdtemp(), "r.csv")
    >>> _ = open(p, "w").write(columns_csv([("t_s", t), ("r_A", np.ones(20))]))
    >>> read_excitation(p, 1000.0).size
    20
    """
    cols = read_columns(path, ("t_s", "r_A"), (), "--excitation")
    t, r = cols["t_s"], cols["r_A"]
    for name, v in (("t_s", t), ("r_A", r)):
        bad = np.flatnonzero(~np.isfinite(v))
        if bad.size:
            raise DataError(f"{name} is not finite in data row {bad[0] + 1}: allowed finite "
                            f"numbers only")
    check_time(t)
    rate = (t.size - 1) / (t[-1] - t[0])
    if abs(rate / fs - 1) > UNIFORM_RTOL:
        raise DataError(f"--excitation is sampled at {rate:.6g} Hz: allowed control.fs = "
                        f"{fs:g} Hz (one value per control period)")
    return r


def read_columns(path: str | Path, required: tuple[str, ...], optional: tuple[str, ...],
                 what: str) -> dict[str, np.ndarray]:
    """Named float columns of a CSV with a header row (``#`` lines skipped); errors name
    ``what`` (the file's role), the column and the row."""
    p = Path(path)
    try:
        text = p.read_text("utf-8")
    except OSError as e:
        raise DataError(f"{what} {str(p)!r}: cannot read ({e.strerror})") from None
    rows = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not rows:
        raise DataError(f"{what} {str(p)!r} is empty: allowed a header row "
                        f"{','.join(required)} and data rows")
    header = [strip_unit(h) for h in next(csv.reader([rows[0]]))]  # `t_s [s]` or `t_s`
    missing = [c for c in required if c not in header]
    if missing:
        opt = f" (optional {', '.join(optional)})" if optional else ""
        raise DataError(f"{what} {str(p)!r} lacks column(s) {', '.join(missing)}: allowed a "
                        f"header with {', '.join(required)}{opt}")
    idx = {c: header.index(c) for c in (*required, *optional) if c in header}
    vals = np.full((len(rows) - 1, len(idx)), np.nan)
    for i, row in enumerate(csv.reader(rows[1:])):
        for j, c in enumerate(idx):
            try:
                vals[i, j] = float(row[idx[c]])
            except (IndexError, ValueError):
                cell = row[idx[c]] if idx[c] < len(row) else ""
                raise DataError(f"{c} in data row {i + 1} is {cell!r}: allowed a number"
                                ) from None
    return dict(zip(idx, vals.T, strict=True))
