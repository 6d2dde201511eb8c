"""The public API documents itself (issue #12 §4), in the style of python-control's
``tests/docstrings_test.py``.

For every name of ``gpcdrive.__all__`` (the lazy PEP 562 exports included) and every public
function of the main modules, the numpydoc docstring (parsed with
:mod:`numpydoc.docscrape`) has a summary, a ``Parameters`` section (``Attributes`` for
dataclass fields of a class) naming every parameter of the signature and nothing that is not
in it, a ``Returns`` section where the function returns something, and an ``Examples``
section (run by ``tests/test_docstring_examples.py``). numpydoc's own warnings (an unknown
section such as ``Example``) count as failures.
"""

from __future__ import annotations

import importlib
import inspect
import warnings

import pytest
from numpydoc.docscrape import ClassDoc, FunctionDoc

import gpcdrive

EXPORTS = sorted(n for n in gpcdrive.__all__ if not n.startswith("__"))

MAIN_MODULES: tuple[str, ...] = (
    "gpcdrive.plant.two_mass", "gpcdrive.plant.discrete", "gpcdrive.design.gpc",
    "gpcdrive.design.rst", "gpcdrive.sim.simulate", "gpcdrive.analysis.sensitivity",
    "gpcdrive.analysis.robustness", "gpcdrive.analysis.interop", "gpcdrive.codegen.c",
)
"""Modules whose every public function (defined there) is checked like an export."""


def _export(name: str) -> object:
    # through the export table (the lazy exports resolve to the same objects)
    return getattr(importlib.import_module(gpcdrive._EXPORTS[name]), name)


def _module_functions() -> list[str]:
    out = []
    for mod_name in MAIN_MODULES:
        mod = importlib.import_module(mod_name)
        for name, obj in vars(mod).items():
            if (not name.startswith("_") and inspect.isfunction(obj)
                    and obj.__module__ == mod_name):
                out.append(f"{mod_name}:{name}")
    return sorted(out)


def _names(section: list) -> set[str]:
    out = set()
    for p in section:
        for n in p.name.split(","):
            out.add(n.strip().lstrip("*"))
    return out


def _check(obj: object, label: str) -> list[str]:
    problems: list[str] = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        doc = ClassDoc(obj, config={"show_class_members": False}) if inspect.isclass(obj) \
            else FunctionDoc(obj)
    problems += [f"numpydoc: {w.message}" for w in caught]
    if not doc["Summary"]:
        problems.append("no summary line")
    if not doc["Examples"]:
        problems.append("no Examples section")
    try:
        sig = inspect.signature(obj)  # type: ignore[arg-type]
    except (TypeError, ValueError):  # a built-in exception's (*args, **kwargs)
        sig = None
    params = [] if sig is None else [p for p in sig.parameters.values()
                                     if p.name not in ("self", "cls")]
    documented = _names(doc["Parameters"])
    if inspect.isclass(obj):
        documented |= _names(doc["Attributes"])
    missing = [p.name for p in params if p.name not in documented]
    if missing:
        problems.append(f"parameters not documented: {missing}")
    if not inspect.isclass(obj) and sig is not None:
        stale = sorted(_names(doc["Parameters"]) - {p.name for p in params})
        if stale:
            problems.append(f"documented but not in the signature: {stale}")
        ret = sig.return_annotation
        returns = ret is not inspect.Signature.empty and ret not in (None, "None")
        if returns and not (doc["Returns"] or doc["Yields"]):
            problems.append("no Returns section")
    return [f"{label}: {p}" for p in problems]


def test_the_checked_sets_are_not_empty():
    assert {"simulate", "Scenario", "design_gpc", "tune", "generate_c"} <= set(EXPORTS)
    assert len(_module_functions()) >= 10


@pytest.mark.parametrize("name", EXPORTS)
def test_export_has_a_numpydoc_docstring(name):
    problems = _check(_export(name), f"gpcdrive.{name}")
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("qualname", _module_functions())
def test_main_module_function_has_a_numpydoc_docstring(qualname):
    mod_name, name = qualname.split(":")
    obj = getattr(importlib.import_module(mod_name), name)
    problems = [p for p in _check(obj, qualname) if "Examples" not in p]
    assert not problems, "\n".join(problems)


def test_the_checker_catches_an_undocumented_parameter():
    def f(a: int, b: int) -> int:
        """Add.

        Parameters
        ----------
        a : int
            First.

        Examples
        --------
        >>> f(1, 2)
        3
        """
        return a + b

    problems = _check(f, "f")
    assert any("['b']" in p for p in problems) and any("Returns" in p for p in problems)
