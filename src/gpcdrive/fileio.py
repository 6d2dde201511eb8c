"""File input and output with the CLI's guarantees.

Output
    :func:`atomic_write` replaces one file completely or not at all. :func:`output_set`
    replaces a command's whole *set* of outputs (e.g. ``sim.csv``, ``sim.png``, ``sim.npz``)
    completely or not at all: the files are built in a hidden staging folder inside the output
    directory, then moved into place under an exclusive lock on the directory, so two commands
    writing into one directory never mix their files. Every file follows the process umask
    (never the 0600 of :func:`tempfile.mkstemp`).

Input
    :func:`read_input_text` reads a user-supplied file only if it is a regular file, at most a
    size limit, and as UTF-8 — the error names the file.

Commit protocol of :func:`output_set`: (1) every file is written into
``DIR/.gpcdrive-staging-XXXX/``; (2) a manifest ``.commit.json`` (files to place, stale names
of the set to remove) is written atomically into it; (3) the files are renamed into ``DIR``
and stale names removed; (4) the staging folder is removed. A process killed before (2) leaves
an uncommitted staging folder: the next ``output_set`` on ``DIR`` deletes it (the old set is
intact). A process killed during (3) — a few renames, microseconds — leaves a committed folder:
the next ``output_set`` on ``DIR`` completes it (the new set). Either way, after any gpcdrive
command on ``DIR`` the directory holds one complete set.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import math
import os
import shutil
import signal
import stat
import tempfile
import threading
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path
from types import FrameType

from gpcdrive.errors import InputFileError

STAGING_PREFIX = ".gpcdrive-staging-"
_MANIFEST = ".commit.json"

MAX_INPUT_BYTES = 16 * 1024 * 1024
"""Default size limit of an input file read by :func:`read_input_text` (16 MiB)."""


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _file_mode() -> int:
    return 0o666 & ~_umask()


def atomic_write(path: str | Path, data: bytes | str) -> None:
    """Write ``data`` to ``path`` via a temporary file in the same directory and a rename.

    Parameters
    ----------
    path : str or Path
        Destination; its directory must exist.
    data : bytes or str
        Content (str is written as UTF-8).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "a.txt"
    >>> atomic_write(p, "x"); p.read_text()
    'x'
    """
    path = Path(path)
    payload = data.encode("utf-8") if isinstance(data, str) else data
    if path.is_dir():
        raise IsADirectoryError(errno.EISDIR, "is a directory, not replaced by a file", str(path))
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, _file_mode())  # mkstemp creates 0600; follow the umask
        with os.fdopen(fd, "wb") as fh:
            fh.write(payload)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


class OutputSet:
    """Writer of one command's output set (use via :func:`output_set`).

    Attributes
    ----------
    directory : Path
        The final output directory.
    staging : Path
        The hidden folder the files are built in.
    """

    def __init__(self, directory: Path, staging: Path) -> None:
        self.directory = directory
        self.staging = staging
        self.names: list[str] = []

    def path(self, name: str) -> Path:
        """Staging path for the set member ``name`` (relative, may contain ``/``): write it
        yourself; it is moved to ``directory / name`` on commit."""
        rel = Path(name)
        if rel.is_absolute() or ".." in rel.parts or not rel.parts:
            raise ValueError(f"output name {name!r} must be a relative path inside --out")
        p = self.staging / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        if name not in self.names:
            self.names.append(name)
        return p

    def write(self, name: str, data: bytes | str) -> Path:
        """Write the set member ``name`` (str as UTF-8); returns its final path."""
        payload = data.encode("utf-8") if isinstance(data, str) else data
        p = self.path(name)
        try:
            with open(p, "wb") as fh:  # plain open(): mode 0666 & ~umask
                fh.write(payload)
        except OSError as e:  # name the destination, not the hidden staging file
            raise type(e)(e.errno, e.strerror, str(self.directory / name)) from None
        return self.directory / name


@contextlib.contextmanager
def output_set(directory: str | Path, members: Iterable[str] = ()) -> Iterator[OutputSet]:
    """Replace a command's set of output files in ``directory`` as a whole or not at all.

    Parameters
    ----------
    directory : str or Path
        The output directory (``--out``); created if missing.
    members : iterable of str
        Every name the command's set can contain. Names of it not written this time are
        removed on commit (so an old ``sim.npz`` does not stay beside a new ``sim.csv``).

    Yields
    ------
    OutputSet
        ``.write(name, data)`` or ``.path(name)``; nothing appears in ``directory`` until the
        ``with`` block ends without an exception.

    Raises
    ------
    OSError
        The directory cannot be created, locked or written; a destination is a directory.
        Nothing of the new set is in place then; the staging folder is removed.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> with output_set(d, ["a.txt", "b.txt"]) as out:
    ...     _ = out.write("a.txt", "new")
    >>> sorted(p.name for p in d.iterdir())
    ['a.txt']
    """
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    with _locked(d), _terminate_as_exit():
        recover(d)
        staging = Path(tempfile.mkdtemp(prefix=STAGING_PREFIX, dir=d))
        try:
            writer = OutputSet(d, staging)
            yield writer
            _commit(writer, [m for m in members if m not in writer.names])
        finally:
            shutil.rmtree(staging, ignore_errors=True)


def write_set(directory: str | Path, files: Mapping[str, bytes | str],
              members: Iterable[str] | None = None) -> list[Path]:
    """Write ``files`` (name → content) into ``directory`` as one :func:`output_set`.

    Parameters
    ----------
    directory : str or Path
        The output directory (``--out``).
    files : mapping of str to bytes or str
        The set's members written this time (str as UTF-8).
    members : iterable of str, optional
        Every name the command's set can contain (default: the names of ``files``); the ones
        not written this time are removed on commit.

    Returns
    -------
    list of Path
        The final paths, in the order of ``files``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> [p.name for p in write_set(d, {"a.txt": "x", "b.bin": b"y"})]
    ['a.txt', 'b.bin']
    """
    with output_set(directory, list(files) if members is None else members) as w:
        return [w.write(name, data) for name, data in files.items()]


def recover(directory: str | Path) -> None:
    """Finish or discard what a killed :func:`output_set` left in ``directory``.

    A staging folder with a manifest is completed (its files moved into place), one without
    is deleted. Call it only while holding the directory's lock (``output_set`` does).
    """
    d = Path(directory)
    for st in sorted(d.glob(STAGING_PREFIX + "*")):
        man = st / _MANIFEST
        if st.is_dir() and man.is_file():
            with contextlib.suppress(OSError, ValueError):
                plan = json.loads(man.read_text("utf-8"))
                _place(d, st, plan["place"], plan["remove"])
        shutil.rmtree(st, ignore_errors=True)


def _commit(w: OutputSet, stale: list[str]) -> None:
    for name in w.names:  # check every destination first: nothing moves if one cannot
        dest = w.directory / name
        if dest.is_dir() and not dest.is_symlink():
            raise IsADirectoryError(errno.EISDIR, "is a directory, cannot replace it with a "
                                    "file (nothing of the new output set was written)",
                                    str(dest))
        if not (w.staging / name).is_file():
            raise FileNotFoundError(errno.ENOENT, "output was announced but not written",
                                    str(dest))
    manifest = w.staging / _MANIFEST
    tmp = w.staging / (_MANIFEST + ".tmp")
    tmp.write_text(json.dumps({"place": w.names, "remove": stale}), "utf-8")
    os.replace(tmp, manifest)
    _place(w.directory, w.staging, w.names, stale)


def _place(d: Path, staging: Path, place: list[str], remove: list[str]) -> None:
    for name in place:
        src = staging / name
        if src.exists():
            (d / name).parent.mkdir(parents=True, exist_ok=True)
            os.replace(src, d / name)
    for name in remove:
        p = d / name
        if p.is_file() or p.is_symlink():
            p.unlink()


@contextlib.contextmanager
def _locked(d: Path) -> Iterator[None]:
    """Exclusive advisory lock (flock) on the directory itself: no lock file is left behind.
    A second command into the same directory waits until the first has committed."""
    fd = os.open(d, os.O_RDONLY | os.O_DIRECTORY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # releases the lock


@contextlib.contextmanager
def _terminate_as_exit() -> Iterator[None]:
    """While an output set is open, SIGTERM raises SystemExit so the staging folder is
    removed (SIGKILL cannot be caught: :func:`recover` cleans up after it)."""
    if threading.current_thread() is not threading.main_thread() \
            or signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL:
        yield
        return

    def _raise(signum: int, frame: FrameType | None) -> None:
        raise SystemExit(128 + signum)

    signal.signal(signal.SIGTERM, _raise)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


def read_input_text(path: str | Path, what: str, max_bytes: int = MAX_INPUT_BYTES) -> str:
    """Read a user-supplied text file: a regular file, at most ``max_bytes``, UTF-8.

    Parameters
    ----------
    path : str or Path
        The file as the user gave it.
    what : str
        The option it came from, for the message (e.g. ``"--config"``).
    max_bytes : int
        Size limit; larger files are refused without reading them.

    Returns
    -------
    str
        The decoded text.

    Raises
    ------
    InputFileError
        Missing, not a regular file (a directory, FIFO, device such as ``/dev/zero``),
        larger than ``max_bytes``, unreadable, or not UTF-8. The message names the file.

    Examples
    --------
    >>> read_input_text("/dev/zero", "--config")
    Traceback (most recent call last):
    ...
    gpcdrive.errors.InputFileError: --config '/dev/zero': not a regular file (a character device)
    """
    label = f"{what} {str(path)!r}"
    try:
        # O_NONBLOCK: opening a FIFO must not wait for a writer; fstat on the open file
        # (not the name) so the checked file is the one read
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise InputFileError(label, "cannot read (no such file)") from None
    except IsADirectoryError:
        raise InputFileError(label, "not a regular file (a directory)") from None
    except OSError as e:
        raise InputFileError(label, f"cannot open ({e.strerror})") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise InputFileError(label, f"not a regular file ({_kind(st.st_mode)})")
        if st.st_size > max_bytes:
            raise InputFileError(label, f"is {st.st_size} bytes, larger than the limit of "
                                 f"{max_bytes} bytes")
        with os.fdopen(fd, "rb", closefd=False) as fh:
            raw = fh.read(max_bytes + 1)
    except OSError as e:
        raise InputFileError(label, f"cannot read ({e.strerror})") from None
    finally:
        os.close(fd)
    if len(raw) > max_bytes:
        raise InputFileError(label, f"larger than the limit of {max_bytes} bytes")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as e:
        line = raw[: e.start].count(b"\n") + 1
        raise InputFileError(label, f"not UTF-8 text (byte 0x{raw[e.start]:02x} at line "
                             f"{line})") from None


def _kind(mode: int) -> str:
    for test, name in ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a file"


def format_number(v: float) -> str:
    """A float for a CSV cell without ``repr`` artefacts: 12 significant digits
    (``1.2000000000000002`` → ``1.2``), unless that rounding would land on or across an
    integer the value is not (``0.9999999999999`` stays as is: a pole magnitude must not
    print as 1). Non-finite: ``inf``, ``-inf``, ``nan``.

    Examples
    --------
    >>> format_number(0.1 + 1.1), format_number(1 - 1e-13), format_number(2.0)
    ('1.2', '0.9999999999999', '2')
    """
    v = float(v)
    if not math.isfinite(v):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
    s = f"{v:.12g}"
    r = float(s)
    if r != v and (math.floor(r) != math.floor(v) or r.is_integer()):
        s = repr(v)
    return s


def csv_cell(v: object) -> object:
    """A value for ``csv.writer``: floats through :func:`format_number`, ``None`` empty,
    lists as JSON (their floats formatted likewise), anything else unchanged.

    Examples
    --------
    >>> csv_cell(0.30000000000000004), csv_cell(None), csv_cell([0.1 + 0.2, 3])
    ('0.3', '', '[0.3, 3]')
    """
    if v is None:
        return ""
    if isinstance(v, bool):
        return v
    if isinstance(v, float) or (hasattr(v, "dtype") and getattr(v, "ndim", 1) == 0
                                and getattr(v.dtype, "kind", "") == "f"):
        return format_number(float(v))  # type: ignore[arg-type]
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_json_cell(x) for x in v) + "]"
    return v


def _json_cell(x: object) -> str:
    if isinstance(x, float):
        return format_number(x) if math.isfinite(x) else "null"
    if isinstance(x, list | tuple):
        return "[" + ", ".join(_json_cell(y) for y in x) + "]"
    return json.dumps(x)


SUFFIX_UNITS: tuple[tuple[str, str], ...] = (
    ("_rad_s", "rad/s"), ("_pct", "%"), ("_hz", "Hz"), ("_db", "dB"), ("_Nms", "Nm s/rad"),
    ("_Nm", "Nm"), ("_deg", "deg"), ("_rad", "rad"), ("_A", "A"), ("_s", "s"))
"""Units a column name's suffix states (``settling_time_s`` → s), longest suffix first."""


def unit_header(name: str, units: dict[str, str] | None = None) -> str:
    """A CSV header cell in the ``name [unit]`` style of ``sim.csv``: the unit from ``units``,
    else from the name's suffix (:data:`SUFFIX_UNITS`); dimensionless columns say ``[-]``
    (pass them in ``units``). A name with neither raises ``KeyError`` (a new column must
    declare its unit).

    Examples
    --------
    >>> unit_header("settling_time_s"), unit_header("ratio", {"ratio": "-"})
    ('settling_time_s [s]', 'ratio [-]')
    """
    if units and name in units:
        return f"{name} [{units[name]}]"
    for suffix, unit in SUFFIX_UNITS:
        if name.endswith(suffix):
            return f"{name} [{unit}]"
    raise KeyError(f"CSV column {name!r} has no unit")


def strip_unit(cell: str) -> str:
    """The column name of a header cell ``name [unit]`` (a cell without a unit unchanged).

    Examples
    --------
    >>> strip_unit("t_s [s]"), strip_unit("t_s")
    ('t_s', 't_s')
    """
    cell = cell.strip()
    if cell.endswith("]") and " [" in cell:
        return cell[:cell.rindex(" [")].strip()
    return cell
