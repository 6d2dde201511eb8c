"""``gpcdrive config``: show the full, commented configuration; list presets."""

from __future__ import annotations

import click

from gpcdrive import config as cfg
from gpcdrive.cli.common import config_options, handle_errors, load_config
from gpcdrive.errors import ConfigError


@click.group("config")
def config_group() -> None:
    """Show configurations and presets."""


@config_group.command("show")
@click.argument("file", required=False, metavar="[FILE]")
@config_options
@click.option("--no-comments", is_flag=True, help="Values only.")
@handle_errors
def show(file: str | None, config_path: str | None, preset: str | None,
         overrides: tuple[str, ...], no_comments: bool) -> None:
    """Print the full configuration (every default, its unit and allowed range) as TOML.

    FILE (same as --config FILE) is a TOML configuration; without it the preset is shown.
    """
    if file is not None and config_path is not None:
        raise ConfigError("config show: give FILE or --config FILE, not both")
    c = load_config(file if file is not None else config_path, preset, overrides)
    click.echo(c.to_toml(comments=not no_comments))


@config_group.command("list")
@handle_errors
def list_presets() -> None:
    """List the shipped presets, one line each: name and what it is."""
    names = cfg.preset_names()
    width = max(len(n) for n in names)
    for name in names:
        click.echo(f"{name:<{width}}  {cfg.preset_description(name)}")
