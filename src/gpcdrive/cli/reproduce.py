"""``gpcdrive reproduce --out DIR``: the paper's figures, tables and claims in one command.

All numbers are computed first; the files are then written into a staging folder inside DIR
and moved into DIR only when everything succeeded (one output set, see
:func:`gpcdrive.fileio.output_set`), so a failed or killed run leaves no partial report and
no temporary folder (a killed run's is removed by the next command on DIR).
"""

from __future__ import annotations

import json
from pathlib import Path

import click
from tqdm import tqdm

from gpcdrive.cli.common import (
    config_options,
    echo_json,
    handle_errors,
    jsonable,
    load_config,
    prepare_out_dir,
    write_set,
)
from gpcdrive.report.reproduce import STAGES, Reproduction, reproduce


def write_reproduction(rep: Reproduction, out: Path) -> list[Path]:
    """Write PNGs, summary.json and report.html into ``out`` as one output set: all of them
    replace the previous run's files or none do (:func:`gpcdrive.fileio.output_set`)."""
    files: dict[str, bytes | str] = dict(rep.pngs)
    files["summary.json"] = json.dumps(jsonable(rep.summary), indent=2, allow_nan=False) + "\n"
    files["report.html"] = rep.html
    return write_set(out, files)


@click.command("reproduce",
               short_help="Rebuild the paper's figures, tables and claims: report.html.")
@config_options
@click.option("--out", "out_dir", default="gpcdrive-reproduce", show_default=True,
              metavar="DIR", help="Directory for the figures, report.html and summary.json.")
@click.option("--json", "as_json", is_flag=True, help="Print summary.json on stdout too.")
@click.option("--quiet", is_flag=True, help="No progress bar.")
@handle_errors
def reproduce_cmd(config_path: str | None, preset: str | None, overrides: tuple[str, ...],
                  out_dir: str, as_json: bool, quiet: bool) -> None:
    """Rebuild the paper's Figs. 4, 6-9, Table II and the GPC/PI comparison with a report."""
    c = load_config(config_path, preset, overrides)
    out = prepare_out_dir(out_dir)
    assert out is not None  # out_dir has a default
    with tqdm(total=len(STAGES), desc="reproduce", unit="part", disable=quiet,
              leave=False) as bar:
        def tick(name: str) -> None:
            bar.set_postfix_str(name)
            bar.update()

        rep = reproduce(c, tick)
    files = write_reproduction(rep, out)
    if as_json:
        echo_json(rep.summary)
    elif not quiet:
        verdicts = [cl["verdict"] for cl in rep.summary["claims"]]
        click.echo(f"wrote {len(files)} files to {out} in {rep.summary['wall_time_s']:.1f} s")
        click.echo(f"claims: {verdicts.count('reproduced')} reproduced, "
                   f"{verdicts.count('partly reproduced')} partly, "
                   f"{verdicts.count('not reproduced')} not reproduced — see "
                   f"{out / 'report.html'}")
