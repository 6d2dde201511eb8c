"""``gpcdrive`` entry point: the command group and the registration of every command.

Commands are loaded lazily: ``gpcdrive --help`` imports no command module; running a
command imports only its own module (and what it needs).
"""

from __future__ import annotations

import importlib
import sys
from typing import Any

import click

from gpcdrive import __version__
from gpcdrive.cli import exits

COMMANDS: dict[str, str] = {
    # name: "module:attribute" (module under gpcdrive.cli); one line per command
    "design": "design:design",
    "config": "config_cmd:config_group",
    "codegen": "codegen:codegen",
    "analyze": "analyze:analyze",
    "reproduce": "reproduce:reproduce_cmd",
    "bench": "bench:bench",
    "tune": "tune:tune",
    "simulate": "simulate:simulate",
    "sweep": "sweep:sweep",
    "excite": "excite:excite",
    "identify": "identify:identify",
    "montecarlo": "montecarlo:montecarlo",
    "app": "app:app",
    # further commands register here, one line each
}

SHORT_HELP: dict[str, str] = {
    "design": "Design the GPC: model, K, R, S, closed-loop poles (or --json).",
    "config": "Show configurations and presets.",
    "codegen": "Generate the C controller (header + source).",
    "analyze": "Sensitivities (eqs. 20-22) and robustness (Fig. 6).",
    "reproduce": "Rebuild the paper's figures and tables with a claim-by-claim report.",
    "bench": "Design and per-step time vs Np on this machine.",
    "tune": "Robust auto-tuning over the J_load set.",
    "simulate": "Simulate one closed-loop run: metrics, CSV + PNG (or --json).",
    "sweep": "Batch of simulations over a parameter grid, in parallel.",
    "excite": "Excitation for identification (multisine/PRBS), --simulate.",
    "identify": "Identify the two-mass plant from experiment data (CSV).",
    "montecarlo": "Monte-Carlo robustness: failure probabilities over N drives.",
    "app": "Interactive GPC designer in the browser (local web app).",
}
"""One-line help shown by ``gpcdrive --help`` without importing the command modules."""


class LazyGroup(click.Group):
    """A click group whose commands are imported on first use.

    Its :meth:`main` reports every usage error (unknown option or command, a bad integer,
    a missing required option) as one ``error:`` line with exit code 2, and anything that
    escapes a command as one ``internal error:`` line with exit code 1 (see
    :mod:`gpcdrive.cli.exits`). The click test runner goes through the same path.
    """

    def main(self, args: Any = None, prog_name: str | None = None,
             complete_var: str | None = None, standalone_mode: bool = True,
             **extra: Any) -> Any:
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, False, **extra)
        try:
            rv = super().main(args, prog_name, complete_var, False, **extra)
        except click.exceptions.NoArgsIsHelpError as e:
            click.echo(e.ctx.get_help() if e.ctx else "")  # bare `gpcdrive`: the help
            sys.exit(exits.EXIT_OK)
        except click.UsageError as e:
            where = e.ctx.command_path if e.ctx is not None else (prog_name or "gpcdrive")
            exits.fail_bad_input(f"{where}: {e.format_message()} (see {where} --help)")
        except click.ClickException as e:
            click.echo(f"error: {exits.one_line(e.format_message())}", err=True)
            sys.exit(e.exit_code)
        except click.exceptions.Abort:
            click.echo("error: aborted", err=True)
            sys.exit(exits.EXIT_FAILED)
        except OSError as e:
            exits.fail_os(e)
        except Exception as e:  # a bug: one line, not a traceback
            exits.fail_internal(e)
        sys.exit(rv if isinstance(rv, int) else exits.EXIT_OK)

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(COMMANDS)

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        spec = COMMANDS.get(cmd_name)
        if spec is None:
            return None
        mod, attr = spec.split(":")
        cmd: click.Command = getattr(importlib.import_module(f"gpcdrive.cli.{mod}"), attr)
        return cmd


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="gpcdrive")
def cli() -> None:
    """gpcdrive: GPC speed control for drives with resonant two-mass loads.

    Design, analyse, simulate and deploy the Generalized Predictive Controller of
    Hoffmann, Thomsen, Fuchs (2010). Every command takes --config FILE / --preset NAME and
    --set section.key=value overrides; exit code 2 means bad input.
    """


def _format_commands(self: click.Group, ctx: click.Context, formatter: Any) -> None:
    rows = [(name, SHORT_HELP.get(name, "")) for name in self.list_commands(ctx)]
    if rows:
        with formatter.section("Commands"):
            formatter.write_dl(rows)


cli.format_commands = _format_commands.__get__(cli)  # type: ignore[method-assign]


def main() -> None:
    """Console-script entry point."""
    cli(prog_name="gpcdrive")
