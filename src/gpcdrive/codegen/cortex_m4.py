"""The generated controller on an ARM Cortex-M4F, run in QEMU and checked against the host.

:func:`build_and_run` cross-compiles the float controller (straight-line, ``unroll=True``)
with ``arm-none-eabi-gcc -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard -O2
-ffp-contract=off`` together with a small harness, a vector table / reset handler and a linker
script for QEMU's ``mps2-an386`` board (Cortex-M4 with FPU), links newlib's semihosting
library (``--specs=rdimon.specs``) and runs it in ``qemu-system-arm -M mps2-an386
-semihosting``. The harness replays a recorded input sequence (float bit patterns compiled in)
through ``<prefix>_step_real`` and prints every output's bit pattern; the same harness and
controller compiled for the host (``cc -O2 -ffp-contract=off``, SSE single precision) must print
the same lines — bit-identical float arithmetic, no FMA contraction, same operation order.

It reports the controller's code size (``.text`` + ``.rodata`` of its object, which the
linker script gathers into one output section ``.ctl``: ``arm-none-eabi-size``) and the
instructions executed per step, counted by QEMU: with ``-singlestep -d exec,nochain`` and
``-dfilter`` on the ``.ctl`` address range each executed controller instruction logs one line;
a step begins at the entry of ``<prefix>_step_real``.
"""

from __future__ import annotations

import shutil
import struct
import subprocess
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gpcdrive.codegen.c import CCode, generate_c
from gpcdrive.codegen.verify import python_closed_loop
from gpcdrive.control.limits import I_MAX
from gpcdrive.control.rst import Y_MAX_DEFAULT
from gpcdrive.design.gpc import GPCDesign
from gpcdrive.design.rst import RST
from gpcdrive.errors import GpcdriveError
from gpcdrive.plant.two_mass import TwoMassParams

ARM_CC = "arm-none-eabi-gcc"
ARM_SIZE = "arm-none-eabi-size"
ARM_NM = "arm-none-eabi-nm"
ARM_OBJDUMP = "arm-none-eabi-objdump"
QEMU = "qemu-system-arm"
MACHINE = "mps2-an386"
M4_FLAGS = ["-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard"]
COMMON_FLAGS = ["-std=c99", "-O2", "-ffp-contract=off", "-Wall", "-Wextra", "-Werror"]
TOOLS = (ARM_CC, ARM_SIZE, ARM_NM, ARM_OBJDUMP, QEMU)

LINKER_SCRIPT = """\
/* mps2-an386 (QEMU): 4 MB code SSRAM at 0x00000000, 4 MB data SSRAM at 0x20000000 */
MEMORY
{
  CODE (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
  RAM  (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}
ENTRY(Reset_Handler)
SECTIONS
{
  .isr_vector : { KEEP(*(.isr_vector)) } > CODE
  .ctl : ALIGN(4)
  {
    __ctl_start = .;
    *ctl.o(.text .text.* .rodata .rodata.*)
    __ctl_end = .;
  } > CODE
  .text : ALIGN(4) { *(.text .text.*) *(.rodata .rodata.*) *(.glue_7) *(.glue_7t)
                     KEEP(*(.init)) KEEP(*(.fini)) } > CODE
  .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > CODE
  .ARM.exidx : { __exidx_start = .; *(.ARM.exidx*) __exidx_end = .; } > CODE
  .preinit_array : { PROVIDE_HIDDEN(__preinit_array_start = .); KEEP(*(.preinit_array))
                     PROVIDE_HIDDEN(__preinit_array_end = .); } > CODE
  .init_array : { PROVIDE_HIDDEN(__init_array_start = .); KEEP(*(.init_array*))
                  PROVIDE_HIDDEN(__init_array_end = .); } > CODE
  .fini_array : { PROVIDE_HIDDEN(__fini_array_start = .); KEEP(*(.fini_array*))
                  PROVIDE_HIDDEN(__fini_array_end = .); } > CODE
  .data : ALIGN(4) { *(.data .data.*) } > RAM
  .bss (NOLOAD) : ALIGN(4) { __bss_start__ = .; *(.bss .bss.*) *(COMMON) . = ALIGN(4);
                             __bss_end__ = .; } > RAM
  end = .;
  _end = .;
  __end__ = .;
  __stack = ORIGIN(RAM) + LENGTH(RAM);
  __StackTop = __stack;
}
"""

STARTUP_C = r"""/* Vector table and reset handler: mps2-an386 (Cortex-M4F), QEMU semihosting. */
#include <stdint.h>
#include <stdlib.h>

extern uint32_t __bss_start__, __bss_end__, __StackTop;
extern int main(void);
extern void initialise_monitor_handles(void);
void Reset_Handler(void);
void Fault_Handler(void);

__attribute__((section(".isr_vector"), used))
const void *const vectors[16] = {
    &__StackTop, (void *)Reset_Handler, (void *)Fault_Handler, (void *)Fault_Handler,
    (void *)Fault_Handler, (void *)Fault_Handler, (void *)Fault_Handler, 0, 0, 0, 0,
    (void *)Fault_Handler, (void *)Fault_Handler, 0, (void *)Fault_Handler,
    (void *)Fault_Handler,
};

static void semihost_exit(uint32_t reason)
{
    register uint32_t r0 __asm__("r0") = 0x18u;   /* SYS_EXIT */
    register uint32_t r1 __asm__("r1") = reason;
    __asm__ volatile("bkpt 0xAB" : : "r"(r0), "r"(r1) : "memory");
    for (;;) { }
}

/* no C++ constructors/destructors: newlib's init/fini arrays need these two symbols */
void _init(void);
void _fini(void);
void _init(void) { }
void _fini(void) { }

void Fault_Handler(void)
{
    semihost_exit(0x20023u);  /* ADP_Stopped_RunTimeErrorUnknown: QEMU exits with status 1 */
}

void Reset_Handler(void)
{
    uint32_t *p;
    /* enable CP10/CP11 (the FPU) before any floating-point instruction */
    *(volatile uint32_t *)0xE000ED88u |= (0xFu << 20);
    __asm__ volatile("dsb\n\tisb" ::: "memory");
    for (p = &__bss_start__; p < &__bss_end__; ++p) { *p = 0u; }
    initialise_monitor_handles();
    exit(main());
}
"""

HARNESS_C = r"""/* Replays the recorded inputs through @P@_step_real; prints each output's bits. */
#include <stdio.h>
#include <stdint.h>
#include <string.h>
#include "@P@.h"
#include "inputs.h"

static float from_bits(uint32_t b) { float f; memcpy(&f, &b, sizeof f); return f; }
static unsigned long to_bits(float f) { uint32_t b; memcpy(&b, &f, sizeof b); return b; }

static @P@_real_t out[N_STEPS];
static uint32_t fc[N_STEPS];

int main(void)
{
    @P@_state_t s;
    long k;
    @P@_reset(&s, (double)from_bits(Y0_BITS), (double)from_bits(U0_BITS),
              (double)from_bits(IMAX_BITS));
    for (k = 0; k < N_STEPS; ++k) {
        out[k] = @P@_step_real(&s, from_bits(in_y[k]), from_bits(in_w[k]));
        fc[k] = s.fault_count;
    }
    for (k = 0; k < N_STEPS; ++k) {
        printf("%08lx %lu\n", to_bits(out[k]), (unsigned long)fc[k]);
    }
    return 0;
}
"""


def recorded_inputs(design: GPCDesign | RST, i_max_A: float, w_max_rad_s: float, y0: float,
                    n: int = 3000) -> tuple[np.ndarray, np.ndarray]:
    """A recorded input sequence ``(y, w)`` for the replay: the Python controller's closed loop
    on the design model (reference y0 → y0 + 10 → y0 rad/s, saturating at i_max; sensor noise
    0.01 rad/s; one NaN and one implausible 1e30 sample).

    Parameters
    ----------
    design : GPCDesign or RST
        The controller.
    i_max_A, w_max_rad_s : float
        Limit (A) and plausibility bound (rad/s).
    y0 : float
        Initial steady speed (rad/s).
    n : int
        Number of periods.

    Returns
    -------
    tuple of ndarray
        Measured speed and reference (rad/s).
    """
    rst = design.rst if isinstance(design, GPCDesign) else design
    w = np.full(n, y0)
    w[n // 30:] = y0 + 10.0
    w[n // 2:] = y0
    noise = np.random.default_rng(1).normal(0.0, 0.01, n)
    noise[n // 4] = np.nan
    noise[n // 3] = 1e30
    out = python_closed_loop(rst, i_max_A, rst.model, y0, w, noise, np.zeros(n),
                             y_max=w_max_rad_s)
    return out[:, 1] + noise, w


def missing_tools() -> list[str]:
    """The cross toolchain / emulator programs not on PATH (empty: all present)."""
    return [t for t in TOOLS if shutil.which(t) is None]


def _bits(x: float) -> int:
    return struct.unpack("<I", struct.pack("<f", np.float32(x)))[0]


def inputs_c(y: np.ndarray, w: np.ndarray, y0: float, u0: float,
             i_max: float) -> tuple[str, str]:
    """``inputs.h`` / ``inputs.c`` with the sequences as float32 bit patterns (exact)."""
    with np.errstate(over="ignore"):
        yb = np.asarray(y, float).astype(np.float32).view(np.uint32)
        wb = np.asarray(w, float).astype(np.float32).view(np.uint32)
    n = yb.size
    h = (f"#ifndef INPUTS_H_\n#define INPUTS_H_\n#include <stdint.h>\n#define N_STEPS {n}L\n"
         f"#define Y0_BITS 0x{_bits(y0):08x}u\n#define U0_BITS 0x{_bits(u0):08x}u\n"
         f"#define IMAX_BITS 0x{_bits(i_max):08x}u\n"
         f"extern const uint32_t in_y[{n}], in_w[{n}];\n#endif\n")

    def arr(name: str, a: np.ndarray) -> str:
        body = ",\n".join(", ".join(f"0x{v:08x}u" for v in a[i:i + 8]) for i in range(0, n, 8))
        return f"const uint32_t {name}[{n}] = {{\n{body}\n}};\n"

    return h, '#include "inputs.h"\n' + arr("in_y", yb) + arr("in_w", wb)


@dataclass
class M4Result:
    """Outcome of one Cortex-M4 build and QEMU run (see :func:`build_and_run`)."""

    target_lines: list[str]
    host_lines: list[str]
    ctl_text_bytes: int
    step_fn_bytes: int
    step_fn_insns_static: int
    insns_per_step: list[int] = field(default_factory=list)
    elf: Path | None = None

    @property
    def identical(self) -> bool:
        """Every output bit pattern (and fault count) equal on target and host."""
        return len(self.target_lines) > 0 and self.target_lines == self.host_lines

    def outputs(self) -> np.ndarray:
        """The target's outputs as float64 values."""
        b = np.array([int(ln.split()[0], 16) for ln in self.target_lines], dtype=np.uint32)
        return b.view(np.float32).astype(float)


def _run(cmd: list[str], timeout: float = 120.0, **kw: Any) -> subprocess.CompletedProcess[str]:
    return subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=timeout, **kw)


def write_sources(code: CCode, directory: Path, y: np.ndarray, w: np.ndarray, y0: float,
                  u0: float, i_max: float) -> None:
    """Write the controller, harness, inputs, startup and linker script into ``directory``."""
    directory.mkdir(parents=True, exist_ok=True)
    for name, text in code.files().items():
        (directory / name).write_text(text)
    h, c = inputs_c(y, w, y0, u0, i_max)
    (directory / "inputs.h").write_text(h)
    (directory / "inputs.c").write_text(c)
    (directory / "harness.c").write_text(HARNESS_C.replace("@P@", code.prefix))
    (directory / "startup.c").write_text(STARTUP_C)
    (directory / "mps2_an386.ld").write_text(LINKER_SCRIPT)


def build_and_run(design: GPCDesign | RST, y: np.ndarray, w: np.ndarray, *, y0: float,
                  u0: float = 0.0, i_max_A: float = I_MAX.default,
                  w_max_rad_s: float = Y_MAX_DEFAULT,
                  prefix: str = "gpc", plant: TwoMassParams | None = None,
                  directory: Path | None = None, count_steps: int = 0,
                  host_cc: str | None = None, info: Mapping[str, str] | None = None,
                  target_flags: tuple[str, ...] = ()) -> M4Result:
    """Cross-compile the float controller with a harness replaying ``y``, ``w``; run it in QEMU
    and the same harness on the host; measure size and instructions per step.

    Parameters
    ----------
    design : GPCDesign or RST
        The controller.
    y, w : ndarray
        Recorded measured speed and reference (rad/s), one entry per period (rounded to
        float32 for both builds).
    y0, u0, i_max_A : float
        Initial steady state and limit (``<prefix>_reset``).
    w_max_rad_s : float
        Plausibility bound of the generated code (rad/s).
    prefix : str
        C prefix of the controller.
    plant : TwoMassParams, optional
        Recorded in the C header.
    directory : Path, optional
        Build directory (kept); default a temporary one (removed).
    count_steps : int
        If > 0, also count the executed controller instructions of the first ``count_steps``
        steps in a second, traced QEMU run.
    host_cc : str, optional
        Host C compiler (default ``cc``).
    info : mapping, optional
        Comment-header lines of the C code.
    target_flags : tuple of str
        Extra flags for the target compiler only (e.g. to show that ``-ffp-contract=fast``
        breaks the bit identity).

    Returns
    -------
    M4Result
        Output lines of both builds, sizes, per-step instruction counts.

    Raises
    ------
    GpcdriveError
        A tool is missing (named).
    subprocess.CalledProcessError, subprocess.TimeoutExpired
        A build or run failed.
    """
    miss = missing_tools()
    cc = host_cc or shutil.which("cc") or shutil.which("gcc") or ""
    if not cc:
        miss.append("cc")
    if miss:
        raise GpcdriveError("--target cortex-m4 needs " + ", ".join(miss) + " on PATH (Debian: "
                            "gcc-arm-none-eabi, libnewlib-arm-none-eabi, qemu-system-arm, gcc)")
    code = generate_c(design, prefix=prefix, real="float", i_max_A=i_max_A,
                      w_max_rad_s=w_max_rad_s, plant=plant, info=info, unroll=True)
    if directory is None:
        with tempfile.TemporaryDirectory(prefix="gpcdrive-m4-") as tmp:
            return _build_and_run(code, Path(tmp), y, w, y0, u0, i_max_A, count_steps,
                                  cc, target_flags, keep=False)
    return _build_and_run(code, Path(directory), y, w, y0, u0, i_max_A, count_steps, cc,
                          target_flags, keep=True)


def _build_and_run(code: CCode, d: Path, y: np.ndarray, w: np.ndarray, y0: float, u0: float,
                   i_max: float, count_steps: int, host_cc: str, target_flags: tuple[str, ...],
                   keep: bool) -> M4Result:
    P = code.prefix
    write_sources(code, d, y, w, y0, u0, i_max)
    arm = [ARM_CC, *M4_FLAGS, *COMMON_FLAGS, *target_flags]
    _run([*arm, "-c", str(d / code.source_name), "-o", str(d / "ctl.o")])
    elf = d / "harness.elf"
    _run([*arm, "--specs=rdimon.specs", "-nostartfiles", "-T", str(d / "mps2_an386.ld"),
          "-o", str(elf), str(d / "startup.c"), str(d / "harness.c"), str(d / "inputs.c"),
          str(d / "ctl.o"), "-Wl,--gc-sections"])
    host = d / "harness_host"
    _run([host_cc, *COMMON_FLAGS, "-o", str(host), str(d / "harness.c"), str(d / "inputs.c"),
          str(d / code.source_name)])
    qemu = [QEMU, "-M", MACHINE, "-cpu", "cortex-m4", "-nographic", "-monitor", "none",
            "-serial", "none", "-semihosting-config", "enable=on,target=native",
            "-kernel", str(elf)]
    target = _run(qemu).stdout.splitlines()
    host_lines = _run([str(host)]).stdout.splitlines()
    size = _run([ARM_SIZE, "-A", str(elf)]).stdout
    ctl_bytes = next(int(ln.split()[1]) for ln in size.splitlines() if ln.startswith(".ctl "))
    syms = {}
    for ln in _run([ARM_NM, "-S", str(elf)]).stdout.splitlines():
        parts = ln.split()
        if len(parts) == 4:
            syms[parts[3]] = (int(parts[0], 16), int(parts[1], 16))
        elif len(parts) == 3:
            syms[parts[2]] = (int(parts[0], 16), 0)
    step_size = syms[f"{P}_step_real"][1]
    dis = _run([ARM_OBJDUMP, "-d", "--no-show-raw-insn", f"--disassemble={P}_step_real",
                str(elf)]).stdout
    body = dis.split(f"<{P}_step_real>:", 1)[1]
    n_static = sum(1 for ln in body.splitlines() if ln.strip() and ":" in ln.split("\t")[0])
    counts: list[int] = []
    if count_steps > 0:
        counts = _count_instructions(code, d, y[:count_steps], w[:count_steps], y0, u0, i_max,
                                     arm, qemu)
    return M4Result(target, host_lines, ctl_bytes, step_size, n_static, counts,
                    elf if keep else None)


def _count_instructions(code: CCode, d: Path, y: np.ndarray, w: np.ndarray, y0: float,
                        u0: float, i_max: float, arm: list[str],
                        qemu: list[str]) -> list[int]:
    """Executed controller instructions per step (QEMU exec trace filtered to ``.ctl``)."""
    c = d / "count"
    write_sources(code, c, y, w, y0, u0, i_max)
    _run([*arm, "-c", str(c / code.source_name), "-o", str(c / "ctl.o")])
    elf = c / "harness.elf"
    _run([*arm, "--specs=rdimon.specs", "-nostartfiles", "-T", str(c / "mps2_an386.ld"),
          "-o", str(elf), str(c / "startup.c"), str(c / "harness.c"), str(c / "inputs.c"),
          str(c / "ctl.o"), "-Wl,--gc-sections"])
    nm = _run([ARM_NM, str(elf)]).stdout.split()
    lo = int(nm[nm.index("__ctl_start") - 2], 16)
    hi = int(nm[nm.index("__ctl_end") - 2], 16)
    log = c / "exec.log"
    entry_c = int(next(ln.split()[0] for ln in _run([ARM_NM, str(elf)]).stdout.splitlines()
                       if ln.endswith(f" {code.prefix}_step_real")), 16) & ~1
    _run([*qemu[:-1], str(elf), "-singlestep", "-d", "exec,nochain", "-dfilter",
          f"0x{lo:x}..0x{hi - 1:x}", "-D", str(log)])
    counts: list[int] = []
    with log.open() as fh:
        for ln in fh:
            if not ln.startswith("Trace"):
                continue
            # "Trace 0: 0x7f.. [00000000/000004a0/00000000/ff200000] gpc_step_real"
            pc = int(ln.split("[", 1)[1].split("/")[1], 16)
            if pc == entry_c:
                counts.append(0)
            if counts:
                counts[-1] += 1
    return counts
