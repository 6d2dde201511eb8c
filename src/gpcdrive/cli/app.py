"""``gpcdrive app``: the interactive GPC designer in the browser (a thin shell over
:mod:`gpcdrive.app.server`)."""

from __future__ import annotations

import click

from gpcdrive.app.server import serve
from gpcdrive.cli.common import handle_errors
from gpcdrive.errors import ConfigError


@click.command(short_help="Interactive GPC designer in the browser (local web app).")
@click.option("--config", "config_path", default=None, metavar="FILE",
              help="TOML configuration the page starts from (default: preset kiel2010).")
@click.option("--port", type=int, default=8050, show_default=True,
              help="TCP port (0: any free port; the printed URL says which).")
@click.option("--host", default="127.0.0.1", show_default=True,
              help="Interface to listen on (loopback only unless you say otherwise).")
@click.option("--no-browser", is_flag=True, help="Do not open the page in a browser.")
@handle_errors
def app(config_path: str | None, port: int, host: str, no_browser: bool) -> None:
    """Start the local web app: controls for the GPC, plant and scenario; step response,
    pole map with the J_load band, sensitivity Bode and key figures, updated on every change;
    tune from here, export TOML and C code. JSON API under /api/ (see docs/app.md)."""
    if not 0 <= port <= 65535:
        raise ConfigError(f"--port = {port} is invalid: allowed an integer 0..65535")
    serve(config_path, host=host, port=port, open_browser=not no_browser)
