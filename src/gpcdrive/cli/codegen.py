"""``gpcdrive codegen``: the designed GPC as C99 source, as an FMI 2.0 co-simulation FMU, or
cross-compiled for an ARM Cortex-M4F and proven in QEMU against the host float build."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import click

from gpcdrive.cli.common import (
    EXIT_FAILED,
    config_options,
    echo_json,
    handle_errors,
    load_config,
    output_set,
    prepare_out_dir,
)
from gpcdrive.codegen.c import check_prefix, check_real, generate_c
from gpcdrive.codegen.from_config import codegen_args, w_max_rad_s  # noqa: F401 (re-exported)
from gpcdrive.config import Config
from gpcdrive.errors import GpcdriveError, ParameterError

TARGETS = ("c", "fmu", "cortex-m4")
# Cortex-M4 replay: steps of the recorded closed loop, and steps traced for the count
M4_STEPS = 3000
M4_COUNT_STEPS = 40


@click.command(short_help="Generate the controller: C99, an FMI 2.0 FMU, or Cortex-M4F.")
@config_options
@click.option("--out", "out_dir", required=True, metavar="DIR",
              help="Output directory (created if missing).")
@click.option("--target", default="c", show_default=True, metavar="c|fmu|cortex-m4",
              help="c: <prefix>.h/.c; fmu: DIR/<prefix>.fmu (FMI 2.0 co-simulation, "
                   "linux64); cortex-m4: cross-compile, run in QEMU, compare with the host.")
@click.option("--prefix", default="gpc", show_default=True,
              help="C identifier prefix of the API and the file names (FMU model name).")
@click.option("--float", "real", default=None, metavar="double|float",
              help="Working precision (default double; cortex-m4: float only).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object on stdout.")
@click.option("--require-stable", is_flag=True,
              help="Exit 1 without writing if the nominal closed loop is unstable.")
@handle_errors
def codegen(config_path: str | None, preset: str | None, overrides: tuple[str, ...],
            out_dir: str, target: str, prefix: str, real: str | None, as_json: bool,
            require_stable: bool) -> None:
    """Generate the configured GPC (RST increment form, limitation network, plausibility
    bound control.w_max_rad_s).

    C API: <prefix>_init(s, y0, u0), <prefix>_step(s, y, w) -> i_sq* (A),
    <prefix>_set_limit(s, u_max); fault flag in the <prefix>_state_t struct.
    """
    if target not in TARGETS:
        raise ParameterError("--target", target, "one of 'c', 'fmu', 'cortex-m4'")
    P = check_prefix(prefix)
    if target == "cortex-m4":
        if real not in (None, "float"):
            raise ParameterError("--float", real, "'float' for --target cortex-m4 (FPv4-SP)")
        real = "float"
    real = check_real(real or "double")
    c = load_config(config_path, preset, overrides)
    args = codegen_args(c)  # warns (one line) when the nominal loop is unstable
    rst = args["design"].rst
    if require_stable and not rst.stable:
        click.echo(f"error: nominal closed loop is unstable (max |pole| = "
                   f"{rst.max_pole_magnitude():.6f}); nothing written", err=True)
        sys.exit(EXIT_FAILED)
    info: dict[str, Any] = {"target": target, "prefix": P, "float": real, "Np": c["gpc"]["Np"],
                            "fs": c["control"]["fs"], "i_max": args["i_max_A"],
                            "w_max_rad_s": args["w_max_rad_s"]}
    if target == "c":
        code = generate_c(prefix=P, real=real, **args)  # all before writing
        out = _out(out_dir)
        files = code.files()
        with output_set(out, [f"{P}.h", f"{P}.c", *files]) as w:  # both files or neither
            paths = [str(w.write(name, text)) for name, text in files.items()]
        info["files"] = paths
        msg = f"wrote {', '.join(paths)} ({real}, prefix {P})"
    elif target == "fmu":
        from gpcdrive.codegen.fmu import build_fmu

        out = _out(out_dir)
        with output_set(out, [f"{P}.fmu"]) as w:
            built = build_fmu(name=P, real=real, out_dir=w.staging,
                              w0_rad_s=float(c["sim"]["w0"]), **args)
            w.path(built.name)  # built in the staging folder: placed on commit
        path = out / built.name
        info["files"] = [str(path)]
        msg = f"wrote {path} (FMI 2.0 co-simulation, {real}, linux64)"
    else:
        info.update(_cortex_m4(c, args, P, _out(out_dir)))
        if not info["bit_identical"]:
            click.echo(f"error: Cortex-M4 outputs differ from the host float build "
                       f"(see {info['files'][-1]})", err=True)
            sys.exit(EXIT_FAILED)
        msg = (f"Cortex-M4F in QEMU ({info['steps']} steps): bit-identical to the host float "
               f"build; controller .text {info['ctl_text_bytes']} B, step function "
               f"{info['step_fn_bytes']} B, {info['insns_per_step_max']} instructions per step "
               f"(QEMU count); wrote {info['files'][-1]}")
    if as_json:
        echo_json(info)
    else:
        click.echo(msg)


def _out(out_dir: str) -> Path:
    out = prepare_out_dir(out_dir)
    if out is None:  # pragma: no cover - click enforces --out
        raise GpcdriveError("--out DIR is required")
    return out


def _cortex_m4(c: Config, args: dict[str, Any], P: str, out: Path) -> dict[str, Any]:
    from gpcdrive.codegen.cortex_m4 import build_and_run, recorded_inputs

    y0 = float(c["sim"]["w0"])
    y, w = recorded_inputs(args["design"], args["i_max_A"], args["w_max_rad_s"], y0, M4_STEPS)
    keep = [f"{P}.h", f"{P}.c", "harness.c", "inputs.h", "inputs.c", "startup.c",
            "mps2_an386.ld", "harness.elf"]
    with output_set(out, [*keep, "cortex_m4.json"]) as ws:
        tmp = ws.staging / ".m4-build"  # removed with the staging folder, even after a kill
        tmp.mkdir()
        r = build_and_run(args["design"], y, w, y0=y0, i_max_A=args["i_max_A"],
                          w_max_rad_s=args["w_max_rad_s"], prefix=P, plant=args["plant"],
                          info=args["info"],
                          directory=Path(tmp), count_steps=M4_COUNT_STEPS)
        files = [str(ws.write(name, (Path(tmp) / name).read_bytes())) for name in keep]
        ins = r.insns_per_step
        report: dict[str, Any] = {"steps": len(r.target_lines), "bit_identical": r.identical,
                  "ctl_text_bytes": r.ctl_text_bytes, "step_fn_bytes": r.step_fn_bytes,
                  "insns_per_step_max": max(ins) if ins else None,
                  "insns_per_step_min": min(ins) if ins else None,
                  "step_fn_insns_static": r.step_fn_insns_static,
                  "counted_steps": len(ins), "machine": "mps2-an386 (QEMU)"}
        files.append(str(ws.write("cortex_m4.json", json.dumps(report, indent=2) + "\n")))
    report["files"] = files
    return report
