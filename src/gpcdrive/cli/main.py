"""``gpcdrive`` entry point: the command group and the registration of every command."""

from __future__ import annotations

import click

from gpcdrive import __version__
from gpcdrive.cli.analyze import analyze
from gpcdrive.cli.bench import bench
from gpcdrive.cli.codegen import codegen
from gpcdrive.cli.config_cmd import config_group
from gpcdrive.cli.design import design
from gpcdrive.cli.reproduce import reproduce_cmd
from gpcdrive.cli.simulate import simulate
from gpcdrive.cli.sweep import sweep
from gpcdrive.cli.tune import tune


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="gpcdrive")
def cli() -> None:
    """gpcdrive: GPC speed control for drives with resonant two-mass loads.

    Design, analyse, simulate and deploy the Generalized Predictive Controller of
    Hoffmann, Thomsen, Fuchs (2010). Every command takes --config FILE / --preset NAME and
    --set section.key=value overrides; exit code 2 means bad input.
    """


cli.add_command(design)
cli.add_command(config_group)
cli.add_command(codegen)
cli.add_command(analyze)
cli.add_command(reproduce_cmd)
cli.add_command(bench)
cli.add_command(tune)
cli.add_command(simulate)
cli.add_command(sweep)
# further commands register here, one line each


def main() -> None:
    """Console-script entry point."""
    cli(prog_name="gpcdrive")
