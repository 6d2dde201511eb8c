"""How the CLI ends on an error: one line on stderr and an exit code (no traceback).

- bad input (:class:`~gpcdrive.errors.GpcdriveError`, click usage errors): ``error: ...``,
  exit 2;
- an operating-system error (a file that cannot be read or written): ``error: PATH: reason``,
  exit 1;
- anything else is a bug: ``internal error: Type: message — please report it ...``, exit 1;
  with ``GPCDRIVE_DEBUG=1`` the traceback is printed before that line.

Kept free of numpy and the library so that ``gpcdrive --help`` stays fast.
"""

from __future__ import annotations

import contextlib
import errno
import os
import sys
import traceback
from typing import NoReturn

import click

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2

REPORT_HINT = "please report it with the command line (GPCDRIVE_DEBUG=1 shows the traceback)"


def one_line(text: object) -> str:
    """``text`` with every run of whitespace (newlines included) collapsed to one space."""
    return " ".join(str(text).split())


def fail_bad_input(message: object) -> NoReturn:
    """Print ``error: message`` on stderr and exit 2."""
    click.echo(f"error: {one_line(message)}", err=True)
    sys.exit(EXIT_BAD_INPUT)


def fail_os(exc: OSError) -> NoReturn:
    """Print ``error: PATH: reason`` for an OS error on stderr and exit 1 (a closed stdout
    pipe, e.g. ``gpcdrive sweep --json | head``, exits 1 quietly)."""
    if exc.errno == errno.EPIPE:
        with contextlib.suppress(OSError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        sys.exit(EXIT_FAILED)
    _debug_traceback()
    path = exc.filename if exc.filename is not None else ""
    where = f"{path}: " if path else ""
    if getattr(exc, "filename2", None):
        where = f"{exc.filename} -> {exc.filename2}: "
    reason = exc.strerror or one_line(exc) or type(exc).__name__
    click.echo(f"error: {where}{one_line(reason)}", err=True)
    sys.exit(EXIT_FAILED)


def fail_internal(exc: BaseException) -> NoReturn:
    """Print the one-line internal-error report on stderr and exit 1."""
    _debug_traceback()
    click.echo(f"internal error: {type(exc).__name__}: {one_line(exc)} — {REPORT_HINT}",
               err=True)
    sys.exit(EXIT_FAILED)


def debug() -> bool:
    """True when ``GPCDRIVE_DEBUG=1`` asks for tracebacks."""
    return os.environ.get("GPCDRIVE_DEBUG", "") not in ("", "0")


def _debug_traceback() -> None:
    if debug():
        traceback.print_exc(file=sys.stderr)
