"""The FMI 2.0 co-simulation FMU, proven with FMPy (an FMI importer nobody here wrote).

Expected values: FMPy's own validation (XML schema, variable names, model structure, start
values, units) must report no problem; outputs in FMPy must equal the Python RSTController bit
for bit in double (same generated C as the C tests, compiled with -ffp-contract=off; the
reference is the Python kernel itself).
"""

from __future__ import annotations

import math
import subprocess
import zipfile
from pathlib import Path

import fmpy  # a test dependency (the test extra): a missing FMPy fails, never skips
import numpy as np
import pytest
from click.testing import CliRunner
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu
from tooling import require_tools

import gpcdrive as g
from gpcdrive.cli.codegen import codegen
from gpcdrive.codegen.fmu import FMU_CFLAGS, build_fmu, fmu_sources
from gpcdrive.codegen.verify import plant_output, python_closed_loop

I_MAX = 8.0


@pytest.fixture(scope="module")
def design():
    m = g.discretize(g.TwoMassParams.kiel2010(), 1 / 3000, 1)
    return g.design_gpc(m, g.GPCSettings(N_p=600))


@pytest.fixture(scope="module")
def fmu_path(design, tmp_path_factory) -> Path:
    require_tools("cc")
    return build_fmu(design, tmp_path_factory.mktemp("fmu"), name="gpc", i_max_A=I_MAX,
                     w0_rad_s=40.0, w_max_rad_s=607.2)


class Slave:
    """FMU2Slave with the variables by name."""

    def __init__(self, path: Path, params: dict[str, float] | None = None) -> None:
        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=extract(str(path)),
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName="ctl")
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        if params:
            self.fmu.setReal([self.vr[k] for k in params], list(params.values()))
        self.fmu.exitInitializationMode()

    def u(self) -> float:
        return self.fmu.getReal([self.vr["i_sq_ref_A"]])[0]

    def step(self, t: float, Ts: float, y: float, w: float) -> float:
        self.fmu.setReal([self.vr["w_M_rad_s"], self.vr["w_ref_rad_s"]], [y, w])
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=Ts)
        return self.u()

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


def test_cli_writes_a_valid_fmu(tmp_path):
    require_tools("cc")
    out = tmp_path / "f"
    r = CliRunner().invoke(codegen, ["--target", "fmu", "--out", str(out), "--prefix", "spd",
                                     "--set", "gpc.Np=150", "--json"])
    assert r.exit_code == 0, r.output
    path = out / "spd.fmu"
    assert sorted(p.name for p in out.iterdir()) == ["spd.fmu"]
    assert validate_fmu(str(path)) == []
    with zipfile.ZipFile(path) as zf:
        names = set(zf.namelist())
    assert names == {"modelDescription.xml", "sources/spd.c", "sources/spd.h",
                     "sources/fmi2_spd.c", "sources/gpcdrive_fmi2.h",
                     "binaries/linux64/spd.so"}
    md = read_model_description(str(path))
    assert md.fmiVersion == "2.0" and md.coSimulation.modelIdentifier == "spd"
    assert md.modelExchange is None
    kinds = {v.name: (v.causality, v.type) for v in md.modelVariables}
    assert kinds == {"w_M_rad_s": ("input", "Real"), "w_ref_rad_s": ("input", "Real"),
                     "i_sq_ref_A": ("output", "Real"), "fault": ("output", "Boolean"),
                     "fault_count": ("output", "Integer"),
                     "w_M0_rad_s": ("parameter", "Real"), "i_sq0_A": ("parameter", "Real"),
                     "i_max_A": ("parameter", "Real")}
    starts = {v.name: v.start for v in md.modelVariables if v.causality == "parameter"}
    assert starts == {"w_M0_rad_s": "40.0", "i_sq0_A": "0.0", "i_max_A": "8.0"}  # preset
    assert float(md.defaultExperiment.stepSize) == 1 / 3000


def test_wrapper_matches_the_official_fmi2_headers(design, tmp_path):
    """Compile the wrapper against FMPy's copy of the official FMI 2.0 headers: their
    declarations (``FMI2_Export fmi2DoStepTYPE fmi2DoStep;`` …) make every signature that
    differs from the standard a compile error."""
    require_tools("cc")
    official = Path(fmpy.__file__).parent / "c-code"
    assert (official / "fmi2Functions.h").is_file()
    _, sources = fmu_sources(design, name="gpc")
    for name, text in sources.items():
        (tmp_path / name).write_text(text)
    subprocess.run(["cc", *FMU_CFLAGS, "-DGPCDRIVE_OFFICIAL_FMI2", f"-I{official}",
                    "-o", str(tmp_path / "x.so"), str(tmp_path / "gpc.c"),
                    str(tmp_path / "fmi2_gpc.c"), "-lm"], check=True)


def test_closed_loop_in_fmpy_is_bit_identical_to_python(design, fmu_path):
    """FMU2Slave against the design model's difference equation (the C harness plant):
    reference 40 -> 50 -> 40 rad/s (saturating), load step, sensor noise, one NaN sample, one
    implausible 1e30 sample."""
    rst = design.rst
    n = 3000
    w = np.full(n, 40.0)
    w[100:] = 50.0
    w[n // 2:] = 40.0
    noise = np.random.default_rng(3).normal(0.0, 0.01, n)
    noise[700], noise[900] = math.nan, 1e30
    dist = np.zeros(n)
    dist[n // 3:] = 4.0
    ref = python_closed_loop(rst, I_MAX, rst.model, 40.0, w, noise, dist, y_max=607.2)
    s = Slave(fmu_path, {"w_M0_rad_s": 40.0, "i_sq0_A": 0.0, "i_max_A": I_MAX})
    A, num = [float(a) for a in rst.model.A], [float(b) for b in rst.model.num]
    yh, uh = [40.0] * 64, [0.0] * 64
    u = np.empty(n)
    for t in range(n):
        y = plant_output(A, num, yh, uh)
        u[t] = s.step(t * rst.Ts, rst.Ts, y + noise[t], w[t])
        yh = [y] + yh[:-1]
        uh = [u[t] + dist[t]] + uh[:-1]
    fault = s.fmu.getBoolean([s.vr["fault"]])[0]
    count = s.fmu.getInteger([s.vr["fault_count"]])[0]
    s.close()
    np.testing.assert_array_equal(u, ref[:, 0])
    assert np.any(np.abs(u) >= I_MAX)  # the limitation network was active
    assert fault and count == 2        # the NaN and the implausible sample


def test_sampled_semantics_parameters_and_step_size(design, fmu_path):
    """i_sq_ref_A after initialisation is the clipped start output; after doStep(t_k, Ts) it
    holds u(k) computed from the inputs set at t_k; the step must equal Ts."""
    Ts = design.rst.Ts
    s = Slave(fmu_path, {"w_M0_rad_s": 30.0, "i_sq0_A": 2.0, "i_max_A": 1.5})
    py = g.RSTController(design, u_max=1.5, y0=30.0, u0=2.0, y_max=607.2)
    assert s.u() == py.u == 1.5
    for k, (y, w) in enumerate([(30.0, 30.0), (30.1, 31.0), (29.9, 31.0)]):
        assert s.step(k * Ts, Ts, y, w) == py.step(y, w)
        assert s.u() == py.u  # held until the next doStep
    with pytest.raises(FMICallException):
        s.fmu.doStep(currentCommunicationPoint=3 * Ts, communicationStepSize=2 * Ts)
    s.close()
    with pytest.raises(FMICallException):  # a limit that is not > 0 is refused
        Slave(fmu_path, {"i_max_A": -1.0})


def test_simulate_fmu_open_loop_matches_python(design, fmu_path):
    """fmpy.simulate_fmu (the importer's own master algorithm, inputs from a table): the
    result row at t_{k+1} is u(k) of the Python controller on the same inputs."""
    Ts = design.rst.Ts
    n = 1500
    t = np.arange(n) * Ts
    y = 40.0 + np.cumsum(np.random.default_rng(0).normal(0.0, 0.02, n))
    w = np.where(t > 0.01, 50.0, 40.0)
    sig = np.zeros(n, dtype=[("time", float), ("w_M_rad_s", float), ("w_ref_rad_s", float)])
    sig["time"], sig["w_M_rad_s"], sig["w_ref_rad_s"] = t, y, w
    res = simulate_fmu(str(fmu_path), start_time=0.0, stop_time=(n - 1) * Ts, step_size=Ts,
                       output_interval=Ts, input=sig, output=["i_sq_ref_A", "fault"])
    ref = g.RSTController(design, I_MAX, y0=40.0, y_max=607.2).run(y, w)
    assert len(res) == n
    np.testing.assert_array_equal(res["i_sq_ref_A"][1:], ref[:-1])
    assert res["i_sq_ref_A"][0] == 0.0 and not np.any(res["fault"])
