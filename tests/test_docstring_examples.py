"""Every docstring example in the package runs and prints what it says (issue #12 §4).

One test per module of ``src/gpcdrive`` (found with :func:`pkgutil.walk_packages`, so a new
module is picked up without editing this file); the examples are collected with
:class:`doctest.DocTestFinder` and run with ``ELLIPSIS | NORMALIZE_WHITESPACE``. A failure
shows the example, what it expected and what it got.
"""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

import gpcdrive

FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE

MODULES = sorted(m.name for m in pkgutil.walk_packages(gpcdrive.__path__, "gpcdrive."))


def test_the_walk_finds_the_package():
    # a walk that silently found nothing would make every other test here vacuous
    assert "gpcdrive.plant.two_mass" in MODULES and "gpcdrive.design.gpc" in MODULES
    assert len(MODULES) > 50


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(name)
    # exclude_empty: docstrings without examples are not tests
    tests = doctest.DocTestFinder(exclude_empty=True).find(module, name)
    examples = sum(len(t.examples) for t in tests)
    if examples == 0:
        return
    out: list[str] = []
    runner = doctest.DocTestRunner(optionflags=FLAGS)
    for t in sorted(tests, key=lambda t: t.name):
        runner.run(t, out=out.append, clear_globs=True)
    res = runner.summarize(verbose=False)
    assert res.failed == 0, f"{res.failed} of {res.attempted} examples failed:\n" + "".join(out)
