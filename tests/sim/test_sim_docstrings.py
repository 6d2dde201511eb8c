"""Every public function and class of the simulation modules carries a docstring."""

import importlib
import inspect

import pytest

MODULES = ["gpcdrive.sim.kernels", "gpcdrive.sim.sensors", "gpcdrive.sim.simulate",
           "gpcdrive.sim.result", "gpcdrive.studies.batch", "gpcdrive.control.pi",
           "gpcdrive.analysis.metrics", "gpcdrive.report.timeplots", "gpcdrive.cli.simulate",
           "gpcdrive.cli.sweep"]


def public_objects(mod):
    for name, obj in vars(mod).items():
        if name.startswith("_"):
            continue
        fn = getattr(obj, "py_func", obj)  # numba dispatchers
        if (inspect.isfunction(fn) or inspect.isclass(fn)) and fn.__module__ == mod.__name__:
            yield name, fn


@pytest.mark.parametrize("modname", MODULES)
def test_public_api_documented(modname):
    mod = importlib.import_module(modname)
    assert (mod.__doc__ or "").strip(), modname
    missing = [n for n, f in public_objects(mod) if not (f.__doc__ or "").strip()]
    assert not missing, f"{modname}: undocumented {missing}"
    for n, cls in public_objects(mod):
        if inspect.isclass(cls):
            for m, meth in vars(cls).items():
                if not m.startswith("_") and inspect.isfunction(meth):
                    assert (meth.__doc__ or "").strip(), f"{modname}.{n}.{m}"
