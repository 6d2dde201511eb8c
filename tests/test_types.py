"""``mypy src`` reports no errors with the configuration of pyproject.toml (issue #12 §5).

The configuration (``[tool.mypy]``) checks every module with ``disallow_untyped_defs``; the
numba kernel modules are exempt from the definition checks by one override that says why.
mypy comes with the test extra: a missing mypy is a failure, not a skip.
"""

from __future__ import annotations

import ast
import os
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# a cache outside the tree (kept between runs: a warm run takes seconds, a cold one ~30 s)
CACHE = Path(tempfile.gettempdir()) / f"gpcdrive-mypy-cache-{os.getuid()}"


def test_mypy_src_has_no_errors():
    r = subprocess.run([sys.executable, "-m", "mypy", "--cache-dir", str(CACHE),
                        "--config-file", str(ROOT / "pyproject.toml"), "src"],
                       cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "Success: no issues found" in r.stdout, r.stdout


def test_the_strict_checks_are_on_and_the_kernel_exemption_is_said_once():
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text("utf-8"))["tool"]["mypy"]
    assert cfg["check_untyped_defs"] and cfg["disallow_incomplete_defs"]
    assert cfg["disallow_untyped_defs"]
    exempt = [o for o in cfg.get("overrides", []) if o.get("disallow_untyped_defs") is False]
    assert len(exempt) == 1, exempt
    # the exempt modules are numba kernel modules: every function they define without
    # annotations is an @njit kernel (plain Python helpers there are annotated all the same)
    for mod in exempt[0]["module"]:
        path = (ROOT / "src" / Path(*mod.split("."))).with_suffix(".py")
        tree = ast.parse(path.read_text("utf-8"))
        kernels = 0
        for node in tree.body:
            if not isinstance(node, ast.FunctionDef):
                continue
            jit = any("njit" in ast.unparse(d) for d in node.decorator_list)
            kernels += jit
            args = [*node.args.posonlyargs, *node.args.args, *node.args.kwonlyargs]
            typed = node.returns is not None and all(a.annotation is not None for a in args)
            assert jit or typed, f"{mod}.{node.name}: not a kernel, annotate it"
        assert kernels > 0, f"{mod} has no @njit kernel: drop it from the override"
