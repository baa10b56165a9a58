"""The API page (docs/api.md) is what docs/make_api.py writes from the docstrings now, every public name has a
docstring, and every example in them runs and prints what it says (doctest)."""

from __future__ import annotations

import doctest
import importlib.util
import inspect
from pathlib import Path

import pytest

import normalkit
from normalkit.ops import OPERATIONS

DOCS = Path(__file__).parent.parent / "docs"


def _make_api():
    spec = importlib.util.spec_from_file_location("make_api", DOCS / "make_api.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _public():
    for name in normalkit.__all__:
        if not name.startswith("__"):
            yield name, getattr(normalkit, name)
    for op in OPERATIONS.values():
        yield f"ops.{op.name}", op.function


def test_the_api_page_is_current():
    assert (DOCS / "api.md").read_text(encoding="utf-8") == _make_api().render(), \
        "docs/api.md is stale: run .venv/bin/python docs/make_api.py"


def test_dir_lists_the_lazy_api():
    assert set(normalkit.__all__) <= set(dir(normalkit))
    assert "normals_from_height" in dir(normalkit) and callable(normalkit.ops.generate)


@pytest.mark.parametrize("name, obj", list(_public()), ids=[n for n, _ in _public()])
def test_every_public_name_is_documented_and_its_examples_run(name, obj):
    assert inspect.getdoc(obj), name
    finder, runner = doctest.DocTestFinder(recurse=False), doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    for test in finder.find(obj, name, globs=dict(vars(inspect.getmodule(obj)))):
        runner.run(test)
    assert runner.failures == 0, f"{name}: {runner.failures} example(s) failed"
