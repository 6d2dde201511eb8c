"""``gpcdrive config``: show the full, commented configuration; list presets."""

from __future__ import annotations

import click

from gpcdrive import config as cfg
from gpcdrive.cli.common import config_options, handle_errors, load_config


@click.group("config")
def config_group() -> None:
    """Show configurations and presets."""


@config_group.command("show")
@config_options
@click.option("--no-comments", is_flag=True, help="Values only.")
@handle_errors
def show(config_path: str | None, preset: str | None, overrides: tuple[str, ...],
         no_comments: bool) -> None:
    """Print the full configuration (with every default and its allowed range) as TOML."""
    c = load_config(config_path, preset, overrides)
    click.echo(c.to_toml(comments=not no_comments))


@config_group.command("list")
def list_presets() -> None:
    """List the shipped presets."""
    for name in cfg.preset_names():
        click.echo(name)
