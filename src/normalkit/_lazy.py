"""Package attributes imported when first used (PEP 562), so importing a package stays cheap: the command line's
parser reads ``normalkit.generate.options`` and ``normalkit.batch.options`` without loading NumPy or Dask."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any


def lazy(package: str, where: dict[str, str], names: list[str]) -> tuple[Callable[[str], Any], Callable[[], list]]:
    """``(__getattr__, __dir__)`` for ``package``: each name of ``where`` comes from its submodule on first use
    (and is kept in the package's namespace); ``names`` is what ``dir()`` lists."""

    def getattr_(name: str) -> Any:
        if name in where:
            value = getattr(importlib.import_module(f".{where[name]}", package), name)
            setattr(importlib.import_module(package), name, value)
            return value
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def dir_() -> list:
        return sorted(names)

    return getattr_, dir_
