"""FMI 2.0 co-simulation FMU of the generated controller (for Simulink, PLECS, Dymola,
OpenModelica, FMPy, ...).

The FMU holds ``modelDescription.xml``, the C sources (``sources/``: the controller of
:func:`gpcdrive.codegen.c.generate_c`, the FMI wrapper of :mod:`gpcdrive.codegen.fmi2_c` and its
FMI 2.0 type header) and a shared library for this platform (``binaries/linux64/<name>.so``,
compiled here with the system C compiler, ``-ffp-contract=off``, so the double build equals the
Python controller bit for bit).

Variables::

    w_M_rad_s     input      measured motor speed (rad/s)
    w_ref_rad_s   input      speed reference (rad/s)
    i_sq_ref_A    output     limited q-current reference u(k) (A)
    fault         output     sticky fault flag of the C API (Boolean)
    fault_count   output     periods held because of a fault (Integer)
    w_M0_rad_s    parameter  steady-state speed the controller starts from (rad/s)
    i_sq0_A       parameter  steady-state output it starts from (A)
    i_max_A       parameter  symmetric output limit (A)

Sampled semantics: after the inputs are set at communication point t_k, ``doStep(t_k, Ts)``
computes u(k) from them and ``i_sq_ref_A`` holds u(k) until the next step; the communication
step size must equal the controller's Ts (``canHandleVariableCommunicationStepSize="false"``).

Usage::

    path = build_fmu(design, Path("out"), name="gpc", i_max_A=8.0, w0_rad_s=40.0)
"""

from __future__ import annotations

import hashlib
import math
import platform
import shutil
import subprocess
import sys
import tempfile
import uuid
import zipfile
from collections.abc import Mapping
from pathlib import Path
from xml.sax.saxutils import quoteattr

from gpcdrive import __version__
from gpcdrive.codegen.c import generate_c
from gpcdrive.codegen.fmi2_c import FMI2_HEADER, WRAPPER
from gpcdrive.control.limits import I_MAX
from gpcdrive.control.rst import Y_MAX_DEFAULT
from gpcdrive.design.gpc import GPCDesign
from gpcdrive.design.rst import RST
from gpcdrive.errors import GpcdriveError, ParameterError
from gpcdrive.plant.two_mass import TwoMassParams

FMU_CFLAGS = ["-std=c99", "-O2", "-fPIC", "-shared", "-fvisibility=hidden",
              "-ffp-contract=off", "-Wall", "-Wextra", "-Werror"]
# (name, value reference, type, causality, variability, initial, start, unit, description)
VARIABLES = [
    ("w_M_rad_s", 0, "Real", "input", "continuous", None, "w0", "rad/s",
     "measured motor speed"),
    ("w_ref_rad_s", 1, "Real", "input", "continuous", None, "w0", "rad/s", "speed reference"),
    ("i_sq_ref_A", 2, "Real", "output", "discrete", "calculated", None, "A",
     "limited q-current reference u(k), held between steps"),
    ("fault", 0, "Boolean", "output", "discrete", "calculated", None, None,
     "sticky fault flag: a non-finite or implausible input was seen"),
    ("fault_count", 0, "Integer", "output", "discrete", "calculated", None, None,
     "periods held because of a fault"),
    ("w_M0_rad_s", 3, "Real", "parameter", "fixed", "exact", "w0", "rad/s",
     "steady-state speed the controller starts from"),
    ("i_sq0_A", 4, "Real", "parameter", "fixed", "exact", "u0", "A",
     "steady-state output the controller starts from"),
    ("i_max_A", 5, "Real", "parameter", "fixed", "exact", "i_max", "A",
     "symmetric output limit |i_sq_ref_A| <= i_max_A"),
]


def _c_double(x: float) -> str:
    s = repr(float(x))
    return s if ("." in s or "e" in s or "n" in s) else s + ".0"


def model_description(name: str, guid: str, Ts: float, starts: dict[str, float],
                      sources: list[str], description: str) -> str:
    """The FMI 2.0 ``modelDescription.xml`` text (co-simulation, the variables above).

    Parameters
    ----------
    name : str
        Model name and modelIdentifier (the binary is ``<name>.so``).
    guid : str
        GUID, also compiled into the binary (checked at instantiation).
    Ts : float
        Controller sampling time (s): the default experiment's step size.
    starts : dict
        Start values ``w0``, ``u0``, ``i_max``.
    sources : list of str
        Source file names compiled into the binary.
    description : str
        One line describing the model.

    Returns
    -------
    str
        The XML document.
    """
    rows = []
    outputs = []
    for i, (vname, vr, typ, caus, var, init, start, unit, doc) in enumerate(VARIABLES, 1):
        attrs = (f'name="{vname}" valueReference="{vr}" causality="{caus}" '
                 f'variability="{var}"' + (f' initial="{init}"' if init else "")
                 + f" description={quoteattr(doc)}")
        inner = f"<{typ}"
        if unit:
            inner += f' unit="{unit}"'
        if start is not None:
            inner += f' start="{starts[start]!r}"'
        inner += "/>"
        rows.append(f"    <ScalarVariable {attrs}>\n      {inner}\n    </ScalarVariable>")
        if caus == "output":
            outputs.append(i)
    files = "\n".join(f'        <File name="{f}"/>' for f in sources)
    unknowns = "\n".join(f'      <Unknown index="{i}"/>' for i in outputs)
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="{name}" guid="{guid}"
  description={quoteattr(description)} generationTool="gpcdrive {__version__}"
  variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="{name}" canHandleVariableCommunicationStepSize="false"
    canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="false" canSerializeFMUstate="false"
    providesDirectionalDerivative="false">
    <SourceFiles>
{files}
    </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
    <Unit name="rad/s"><BaseUnit s="-1" rad="1"/></Unit>
    <Unit name="A"><BaseUnit A="1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0.0" stopTime="{1000 * Ts!r}" stepSize="{Ts!r}"/>
  <ModelVariables>
{chr(10).join(rows)}
  </ModelVariables>
  <ModelStructure>
    <Outputs>
{unknowns}
    </Outputs>
    <InitialUnknowns>
{unknowns}
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""


def fmu_sources(design: GPCDesign | RST, *, name: str = "gpc", real: str = "double",
                i_max_A: float = I_MAX.default, w0_rad_s: float = 0.0, u0_A: float = 0.0,
                w_max_rad_s: float = Y_MAX_DEFAULT, plant: TwoMassParams | None = None,
                info: Mapping[str, str] | None = None) -> tuple[str, dict[str, str]]:
    """The FMU's text files: ``(modelDescription.xml, {source name: text})``.

    Parameters
    ----------
    design : GPCDesign or RST
        The designed controller.
    name : str
        C prefix, modelIdentifier and FMU file name.
    real : {"double", "float"}
        Working precision of the controller.
    i_max_A, w0_rad_s, u0_A : float
        Start values of the parameters ``i_max_A``, ``w_M0_rad_s``, ``i_sq0_A``.
    w_max_rad_s : float
        Plausibility bound on |w_M_rad_s| and |w_ref_rad_s| (rad/s).
    plant : TwoMassParams, optional
        Recorded in the C header.
    info : mapping, optional
        Comment-header lines (default :func:`gpcdrive.codegen.c.design_info`).

    Returns
    -------
    tuple
        The model description and the sources.
    """
    code = generate_c(design, prefix=name, real=real, i_max_A=i_max_A, w_max_rad_s=w_max_rad_s,
                      plant=plant, info=info)
    if not (math.isfinite(float(w0_rad_s)) and abs(float(w0_rad_s)) <= w_max_rad_s):
        raise ParameterError("sim.w0", w0_rad_s, f"a finite speed with |w0| <= w_max = "
                             f"{w_max_rad_s:g} rad/s (start value of w_M0_rad_s)")
    if not math.isfinite(float(u0_A)):
        raise ParameterError("i_sq0_A", u0_A, "a finite current (A)")
    rst = design.rst if isinstance(design, GPCDesign) else design
    digest = hashlib.sha256((code.header + code.source + repr((i_max_A, w0_rad_s, u0_A)))
                            .encode()).digest()
    guid = "{" + str(uuid.UUID(bytes=digest[:16])) + "}"
    wrapper = (WRAPPER.replace("@P@", name).replace("@GUID@", guid)
               .replace("@TS@", _c_double(rst.Ts)).replace("@W0@", _c_double(w0_rad_s))
               .replace("@U0@", _c_double(u0_A)).replace("@IMAX@", _c_double(i_max_A)))
    sources = {code.header_name: code.header, code.source_name: code.source,
               f"fmi2_{name}.c": wrapper, "gpcdrive_fmi2.h": FMI2_HEADER}
    desc = (f"GPC speed controller (RST form, limitation network, {real}), "
            f"Ts = {rst.Ts!r} s")
    md = model_description(name, guid, rst.Ts,
                           {"w0": float(w0_rad_s), "u0": float(u0_A), "i_max": float(i_max_A)},
                           [code.source_name, f"fmi2_{name}.c"], desc)
    return md, sources


def platform_dir() -> str:
    """FMI 2.0 binary folder name of this machine (only ``linux64`` is built)."""
    if sys.platform.startswith("linux") and platform.machine() in ("x86_64", "AMD64"):
        return "linux64"
    raise GpcdriveError(f"--target fmu builds binaries for linux64 only (this machine: "
                        f"{sys.platform} {platform.machine()})")


def build_fmu(design: GPCDesign | RST, out_dir: Path, *, name: str = "gpc",
              real: str = "double", i_max_A: float = I_MAX.default, w0_rad_s: float = 0.0,
              u0_A: float = 0.0, w_max_rad_s: float = Y_MAX_DEFAULT,
              plant: TwoMassParams | None = None, info: Mapping[str, str] | None = None,
              cc: str | None = None) -> Path:
    """Compile and zip the FMU; returns ``out_dir/<name>.fmu`` (written atomically).

    Parameters
    ----------
    design, name, real, i_max_A, w0_rad_s, u0_A, w_max_rad_s, plant, info
        See :func:`fmu_sources`.
    out_dir : Path
        Existing directory for the ``.fmu``.
    cc : str, optional
        C compiler (default ``cc`` on PATH).

    Returns
    -------
    Path
        The FMU file.

    Raises
    ------
    GpcdriveError
        No C compiler, or not a linux64 machine.
    subprocess.CalledProcessError
        The compiler failed (its output attached).
    """
    plat = platform_dir()
    cc = cc or shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        raise GpcdriveError("--target fmu needs a C compiler: `cc` is not on PATH")
    md, sources = fmu_sources(design, name=name, real=real, i_max_A=i_max_A,
                              w0_rad_s=w0_rad_s, u0_A=u0_A, w_max_rad_s=w_max_rad_s,
                              plant=plant, info=info)
    out_dir = Path(out_dir)
    target = out_dir / f"{name}.fmu"
    with tempfile.TemporaryDirectory(prefix=".gpcdrive-fmu-", dir=out_dir) as tmp:
        t = Path(tmp)
        src = t / "sources"
        src.mkdir()
        for fname, text in sources.items():
            (src / fname).write_text(text)
        lib = t / "binaries" / plat / f"{name}.so"
        lib.parent.mkdir(parents=True)
        subprocess.run([cc, *FMU_CFLAGS, "-o", str(lib), str(src / f"{name}.c"),
                        str(src / f"fmi2_{name}.c"), "-lm"],
                       check=True, capture_output=True, text=True)
        tmp_fmu = t / "out.fmu"
        with zipfile.ZipFile(tmp_fmu, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.writestr("modelDescription.xml", md)
            for fname in sorted(sources):
                zf.write(src / fname, f"sources/{fname}")
            zf.write(lib, f"binaries/{plat}/{name}.so")
        tmp_fmu.replace(target)
    return target
