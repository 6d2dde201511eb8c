"""The import graph follows the data flow (docs/architecture.md): imports go downwards only.

Every module under ``src/gpcdrive`` is parsed with :mod:`ast`; every ``import`` — at module
level and inside functions — of a gpcdrive module is checked against the layer table below.
A lazy (function-level) import of a *lower* layer is fine (the heavy numba kernels,
python-control, matplotlib are imported where they are used, so ``gpcdrive --help`` starts
fast); a lazy import of a *higher* layer is not — except the two documented delegations of a
simulation result to the layers that compute its metrics and its figure
(:data:`ALLOWED_UPWARD`).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "gpcdrive"

LAYERS: dict[str, int] = {
    # foundations: no gpcdrive imports beyond each other
    "errors": 0, "schema": 0, "validate": 0, "poly": 0, "fileio": 0, "jsonio": 0,
    "presets": 0, "cost": 0,
    "plant": 1,
    "design": 2,
    "control": 3,
    "sim": 4,
    "analysis": 5,
    "config": 6,  # builds the objects of the layers below from a TOML document
    "batchrun": 6,  # the metrics of many runs without their signals (a batch's rows)
    "exec": 6,    # executors: beside the studies that fan out, below them
    "studies": 7, "tuner": 7, "ident": 7, "codegen": 7,
    "report": 8, "app": 8,
    "cli": 9,
}
"""Layer of each top-level module or subpackage of gpcdrive (``gpcdrive/__init__.py``, the
lazy PEP 562 export table, is the package's face and is not part of the graph)."""

FORBIDDEN: dict[str, set[str]] = {
    "sim": {"config", "analysis", "report", "tuner"},
    "analysis": {"sim", "config", "report"},
    "codegen": {"config"},
}
"""Pairs the issue names explicitly (most are implied by the layer order as well)."""

FORBIDDEN_EXCEPT: set[str] = {
    # the adapter that builds the code generators' object arguments (design, plant, limits)
    # from a Config for the CLI and the app; the generators themselves take objects
    "gpcdrive.codegen.from_config",
}

ALLOWED_UPWARD: set[tuple[str, str]] = {
    # SimulationResult.metrics() / .plot(): the python-control pattern (TimeResponseData.plot
    # → timeplot.py); the result stays a plain container, metrics and figures live above it
    ("gpcdrive.sim.result", "gpcdrive.analysis.metrics"),
    ("gpcdrive.sim.result", "gpcdrive.report.timeplots"),
}
"""Function-level upward imports that are documented delegations (docs/architecture.md)."""


def _module_name(path: Path) -> str:
    parts = path.relative_to(SRC).with_suffix("").parts
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(("gpcdrive", *parts))


def _layer_key(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else None


def _imports(path: Path) -> list[tuple[str, int, bool]]:
    """``(imported gpcdrive module, line, lazy)`` of every import in ``path``."""
    tree = ast.parse(path.read_text("utf-8"), filename=str(path))
    lazy_lines: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            for sub in ast.walk(node):
                if isinstance(sub, ast.Import | ast.ImportFrom):
                    lazy_lines.add(sub.lineno)
    out = []
    for node in ast.walk(tree):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            if node.module == "gpcdrive":  # from gpcdrive import poly / __version__
                for a in node.names:
                    if (SRC / f"{a.name}.py").exists() or (SRC / a.name).is_dir():
                        names.append(f"gpcdrive.{a.name}")
                    elif a.name != "__version__":  # a lazy export hides its layer
                        names.append(f"gpcdrive.<export {a.name}>")
            else:
                names = [node.module]
        elif isinstance(node, ast.ImportFrom) and node.level > 0:
            raise AssertionError(f"{path}:{node.lineno}: relative import; use absolute ones")
        for n in names:
            if n == "gpcdrive" or n.startswith("gpcdrive."):
                out.append((n, node.lineno, node.lineno in lazy_lines))
            elif n.split(".")[0] == "matplotlib":
                out.append((n, node.lineno, node.lineno in lazy_lines))
    return out


MODULES = sorted(p for p in SRC.rglob("*.py") if "__pycache__" not in p.parts)


def test_every_package_has_a_layer():
    tops = {_layer_key(_module_name(p)) for p in MODULES} - {None}
    assert tops <= set(LAYERS), f"add a layer for {sorted(tops - set(LAYERS))}"


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(SRC)))
def test_imports_go_downwards(path: Path):
    me = _module_name(path)
    mine = _layer_key(me)
    if mine is None:
        return  # gpcdrive/__init__.py: lazy export table (strings), checked below
    assert mine in LAYERS, f"{me}: add {mine!r} to LAYERS"
    problems = []
    for target, line, lazy in _imports(path):
        if target.split(".")[0] == "matplotlib":
            if mine not in ("report", "cli", "app"):
                problems.append(f"line {line}: {target} in a numeric module")
            continue
        theirs = _layer_key(target)
        if theirs is None or theirs == mine:
            continue
        if theirs not in LAYERS:
            problems.append(f"line {line}: {target} has no layer")
            continue
        forbidden = FORBIDDEN.get(mine, set()) if me not in FORBIDDEN_EXCEPT else set()
        bad = (LAYERS[theirs] > LAYERS[mine] or theirs in forbidden
               or (theirs == "cli" and mine != "cli"))
        if bad and lazy and (me, target) in ALLOWED_UPWARD:
            continue
        if bad:
            kind = "lazy " if lazy else ""
            problems.append(f"line {line}: {kind}import of {target} "
                            f"({theirs}, layer {LAYERS[theirs]}) from {mine} "
                            f"(layer {LAYERS[mine]})")
    assert not problems, f"{me}:\n  " + "\n  ".join(problems)


def test_the_allowed_upward_imports_are_lazy_and_still_needed():
    """Each documented delegation exists, and only inside a function (never at import)."""
    for me, target in ALLOWED_UPWARD:
        path = SRC.joinpath(*me.split(".")[1:]).with_suffix(".py")
        found = [(t, lazy) for t, _, lazy in _imports(path) if t == target]
        assert found, f"{me} no longer imports {target}: drop it from ALLOWED_UPWARD"
        assert all(lazy for _, lazy in found), f"{me} imports {target} at module level"


def test_the_checker_sees_function_level_imports(tmp_path: Path):
    """The parser finds a lazy import inside a function (so the rule could fail)."""
    f = tmp_path / "m.py"
    f.write_text("import gpcdrive.errors\n\ndef f():\n    from gpcdrive.cli import main\n")
    assert _imports(f) == [("gpcdrive.errors", 1, False), ("gpcdrive.cli", 4, True)]


def test_top_level_exports_point_at_existing_names():
    """The lazy export table of ``gpcdrive/__init__.py`` names real objects."""
    import importlib

    import gpcdrive

    for name, module in gpcdrive._EXPORTS.items():
        assert hasattr(importlib.import_module(module), name), f"{module}.{name}"
