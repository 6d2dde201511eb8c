"""Top-level exports are the objects they name, whatever was imported before."""

import importlib
import inspect
import subprocess
import sys

import gpcdrive


def test_tune_is_the_function_even_after_the_tuner_package_is_imported():
    # the tuner lives in gpcdrive.tuner: no subpackage may shadow the export gpcdrive.tune
    importlib.import_module("gpcdrive.tuner.search")
    importlib.import_module("gpcdrive.tuner.evaluate")
    assert inspect.isfunction(gpcdrive.tune)
    assert gpcdrive.tune is importlib.import_module("gpcdrive.tuner.search").tune


def test_no_export_is_shadowed_by_a_subpackage():
    import pkgutil

    subpackages = {m.name for m in pkgutil.iter_modules(gpcdrive.__path__)}
    assert not (set(gpcdrive.__all__) & subpackages)


def test_each_export_resolves_in_a_fresh_interpreter():
    code = ("import gpcdrive, importlib\n"
            "for n in gpcdrive.__all__:\n"
            "    assert getattr(gpcdrive, n) is not None, n\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
