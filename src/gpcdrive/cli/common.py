"""Shared CLI machinery: config options, error handling, JSON output, atomic file writes.

Exit codes: 0 ok, 1 computed but failed (e.g. ``--require-stable`` on an unstable design), an
operating-system error (one line naming the path) or an internal error (a bug: one line
asking to report it), 2 bad input (one line on stderr naming the field and the allowed range).
Never a traceback (unless ``GPCDRIVE_DEBUG=1``).

A command's files are written through :func:`output_set` (``with output_set(out, NAMES) as
w: w.write(name, data)``): the set is replaced as a whole or not at all.
"""

from __future__ import annotations

import functools
import tempfile
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import click

from gpcdrive import config as cfg
from gpcdrive.cli.exits import (  # noqa: F401 (EXIT_* re-exported for the commands)
    EXIT_BAD_INPUT,
    EXIT_FAILED,
    EXIT_OK,
    fail_bad_input,
    fail_internal,
    fail_os,
)
from gpcdrive.errors import GpcdriveError
from gpcdrive.fileio import atomic_write, output_set, write_set  # noqa: F401 (re-exported)
from gpcdrive.jsonio import dumps, jsonable  # noqa: F401 (jsonable re-exported)


def config_options(f: Callable[..., Any]) -> Callable[..., Any]:
    """``--config FILE``, ``--preset NAME``, ``--set section.key=value`` (repeatable)."""
    f = click.option("--set", "overrides", multiple=True, metavar="SECTION.KEY=VALUE",
                     help="Override one config value (repeatable), e.g. --set gpc.Np=200.")(f)
    f = click.option("--preset", default=None, metavar="NAME",
                     help="Shipped preset (default kiel2010); see `gpcdrive config list`.")(f)
    f = click.option("--config", "config_path", default=None, metavar="FILE",
                     help="TOML configuration file.")(f)
    return f


def output_options(f: Callable[..., Any]) -> Callable[..., Any]:
    """``--json``, ``--out DIR``, ``--quiet``."""
    f = click.option("--quiet", is_flag=True, help="No progress bars or summaries.")(f)
    f = click.option("--out", "out_dir", default=None, metavar="DIR",
                     help="Directory for figures and data files.")(f)
    f = click.option("--json", "as_json", is_flag=True,
                     help="Print one JSON object on stdout.")(f)
    return f


def load_config(config_path: str | None, preset: str | None,
                overrides: tuple[str, ...]) -> cfg.Config:
    """Load and validate the configuration given by the common options."""
    return cfg.load(config_path, preset, overrides)


def handle_errors(f: Callable[..., Any]) -> Callable[..., Any]:
    """Run a command; turn its failures into one line on stderr and an exit code.

    ``GpcdriveError`` (bad input) → ``error: ...``, exit 2, warnings dropped; ``OSError`` →
    ``error: PATH: reason``, exit 1; click's own exceptions pass through (usage errors are
    formatted by the group); any other exception is a bug → ``internal error: ...``, exit 1.
    Warnings raised during the command are printed once each as ``warning: ...``.
    """

    @functools.wraps(f)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                return f(*args, **kwargs)
            except GpcdriveError as e:
                caught.clear()
                fail_bad_input(e)
            except (click.exceptions.ClickException, click.exceptions.Exit,
                    click.exceptions.Abort):
                raise
            except OSError as e:
                _flush_warnings(caught)
                caught.clear()
                fail_os(e)
            except Exception as e:  # a bug, not bad input
                caught.clear()
                fail_internal(e)
            finally:
                _flush_warnings(caught)

    return wrapper


def _flush_warnings(caught: list[warnings.WarningMessage]) -> None:
    seen = set()
    for w in caught:
        msg = f"warning: {w.message}"
        if msg not in seen:
            seen.add(msg)
            click.echo(msg, err=True)


def echo_json(obj: Any) -> None:
    """Print one JSON object on stdout."""
    click.echo(dumps(obj))


def prepare_out_dir(out_dir: str | None) -> Path | None:
    """Create ``out_dir`` (if given) and check it is writable; error names ``--out``."""
    if out_dir is None:
        return None
    p = Path(out_dir)
    try:
        p.mkdir(parents=True, exist_ok=True)
        probe = tempfile.NamedTemporaryFile(dir=p, prefix=".gpcdrive-probe-", delete=True)
        probe.close()
    except OSError as e:
        raise GpcdriveError(
            f"--out {out_dir!r} is not a writable directory ({e.strerror})"
        ) from None
    return p
