"""``gpcdrive codegen``: the designed GPC as a C99 header and source for the drive's processor."""

from __future__ import annotations

import sys

import click

from gpcdrive import __version__
from gpcdrive.cli.common import (
    EXIT_FAILED,
    atomic_write,
    config_options,
    echo_json,
    handle_errors,
    load_config,
    prepare_out_dir,
)
from gpcdrive.codegen.c import check_prefix, check_real, design_info, generate_c
from gpcdrive.errors import GpcdriveError


@click.command(short_help="Generate C99 code of the designed controller (with limitation).")
@config_options
@click.option("--out", "out_dir", required=True, metavar="DIR",
              help="Directory for <prefix>.h and <prefix>.c (created if missing).")
@click.option("--prefix", default="gpc", show_default=True,
              help="C identifier prefix of the API and the file names.")
@click.option("--float", "real", default="double", show_default=True, metavar="double|float",
              help="Working precision of the controller state and coefficients.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object on stdout.")
@click.option("--require-stable", is_flag=True,
              help="Exit 1 without writing if the nominal closed loop is unstable.")
@handle_errors
def codegen(config_path: str | None, preset: str | None, overrides: tuple[str, ...],
            out_dir: str, prefix: str, real: str, as_json: bool, require_stable: bool) -> None:
    """Generate C code of the configured GPC (RST increment form, limitation network).

    API: <prefix>_init(s, y0, u0), <prefix>_step(s, y, w) -> i_sq* (A),
    <prefix>_set_limit(s, u_max); fault flag in the <prefix>_state_t struct.
    """
    P = check_prefix(prefix)
    real = check_real(real)
    c = load_config(config_path, preset, overrides)
    d = c.design()  # warns (one line) when the nominal loop is unstable
    if require_stable and not d.rst.stable:
        click.echo(f"error: nominal closed loop is unstable (max |pole| = "
                   f"{d.rst.max_pole_magnitude():.6f}); nothing written", err=True)
        sys.exit(EXIT_FAILED)
    code = generate_c(d.rst, prefix=P, real=real, i_max_A=c["control"]["i_max"],
                      info=design_info(c, d), version=__version__)  # all before writing
    out = prepare_out_dir(out_dir)
    if out is None:  # pragma: no cover - click enforces --out
        raise GpcdriveError("--out DIR is required")
    paths = []
    for name, text in code.files().items():
        path = out / name
        atomic_write(path, text)
        paths.append(str(path))
    if as_json:
        echo_json({"files": paths, "prefix": P, "float": real, "Np": c["gpc"]["Np"],
                   "fs": c["control"]["fs"], "i_max": c["control"]["i_max"]})
    else:
        click.echo(f"wrote {', '.join(paths)} ({real}, prefix {P})")
