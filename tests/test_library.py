"""Tests of the library itself: lint, and every public function/class documented."""

import importlib
import inspect
import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest

import gpcdrive

ROOT = Path(__file__).resolve().parents[1]


def test_ruff_clean():
    paths = [str(ROOT / p) for p in ("src", "tests", "benchmarks", "examples")
             if (ROOT / p).exists()]
    r = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", *paths],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr


def _modules():
    for m in pkgutil.walk_packages(gpcdrive.__path__, "gpcdrive."):
        yield importlib.import_module(m.name)


@pytest.mark.parametrize("module", list(_modules()), ids=lambda m: m.__name__)
def test_public_api_documented(module):
    assert module.__doc__, f"{module.__name__} has no module docstring"
    missing = []
    for name, obj in vars(module).items():
        if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
            continue
        if inspect.isclass(obj) or inspect.isfunction(obj) or hasattr(obj, "py_func"):
            if not inspect.getdoc(obj):
                missing.append(name)
            if inspect.isclass(obj):
                for mname, meth in vars(obj).items():
                    if (not mname.startswith("_") and inspect.isfunction(meth)
                            and not inspect.getdoc(meth)):
                        missing.append(f"{name}.{mname}")
    assert not missing, f"{module.__name__}: undocumented {missing}"
