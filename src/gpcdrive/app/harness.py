"""Start ``gpcdrive app`` in a subprocess and drive it with headless Chromium (tests, benchmark).

:func:`running_app` starts the real command on 127.0.0.1 and a free port, waits (bounded) for
its start-up line and stops it on exit; :func:`launch_chromium` starts the system Chromium
through Playwright with flags that keep it from calling home.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

CHROMIUM = os.environ.get("GPCDRIVE_CHROMIUM", "/usr/bin/chromium")
"""The browser the tests drive (Debian's ``chromium``; browser downloads are not used)."""

CHROMIUM_ARGS = ("--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run",
                 "--disable-default-apps", "--disable-extensions", "--metrics-recording-only",
                 "--disable-features=Translate,OptimizationHints,MediaRouter")
"""Headless Chromium flags: no sandbox (containers), no background network traffic."""

_URL = re.compile(r"serving (http://\S+)")


def chromium_path() -> str | None:
    """Path of the Chromium executable, or None if it is not installed."""
    p = Path(CHROMIUM)
    if p.is_file() and os.access(p, os.X_OK):
        return str(p)
    return shutil.which("chromium")


@contextlib.contextmanager
def running_app(*args: str, timeout_s: float = 60.0) -> Iterator[dict[str, Any]]:
    """Run ``gpcdrive app --host 127.0.0.1 --port 0 --no-browser *args`` in a subprocess.

    Parameters
    ----------
    *args : str
        Further command-line arguments (e.g. ``"--config", "my.toml"``).
    timeout_s : float
        Longest wait for the start-up line (s); the process is killed after it.

    Yields
    ------
    dict
        ``url`` (ends in ``/``), ``process`` (the Popen), ``output`` (list of the lines it
        printed, filled while it runs).

    Examples
    --------
    >>> with running_app() as app:                                     # doctest: +SKIP
    ...     urllib.request.urlopen(app["url"] + "api/design").status
    200
    """
    cmd = [sys.executable, "-c", "from gpcdrive.cli.main import main; main()", "app",
           "--host", "127.0.0.1", "--port", "0", "--no-browser", *args]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            bufsize=1)
    lines: list[str] = []
    found = threading.Event()
    url: list[str] = []

    def reader() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            lines.append(line.rstrip("\n"))
            m = _URL.search(line)
            if m and not url:
                url.append(m.group(1))
                found.set()
        found.set()

    th = threading.Thread(target=reader, daemon=True)
    th.start()
    try:
        t0 = time.monotonic()
        while not found.wait(0.1):
            if time.monotonic() - t0 > timeout_s:
                raise TimeoutError(f"gpcdrive app did not start within {timeout_s} s: "
                                   + " / ".join(lines[-5:]))
        if not url:
            raise RuntimeError("gpcdrive app exited: " + " / ".join(lines[-5:]))
        yield {"url": url[0], "process": proc, "output": lines}
    finally:
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(5)
        th.join(5)


def launch_chromium(playwright: Any, executable: str | None = None) -> Any:
    """Launch headless Chromium through Playwright (``playwright.chromium.launch``).

    Parameters
    ----------
    playwright : Playwright
        From ``playwright.sync_api.sync_playwright()``.
    executable : str, optional
        Browser executable (default :func:`chromium_path`).

    Returns
    -------
    Browser
    """
    return playwright.chromium.launch(executable_path=executable or chromium_path(),
                                      headless=True, args=list(CHROMIUM_ARGS))
