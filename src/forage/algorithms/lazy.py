"""A package algorithm whose names load on first use (MMDF's and CPFA's packages): the package is
the contract's algorithm module, its names those of one of its modules, imported when one is first
asked for. Importing a light part of it alone (the type of its shared state, as the compiled-code
cache does for every algorithm whose variant of the loop it lists) then imports nothing more."""

from __future__ import annotations

from collections.abc import Callable
from importlib import import_module
from typing import Any


def names_of(
    package: str, module: str = ".algorithm"
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """The ``__getattr__`` and ``__dir__`` of ``package`` that take its names from ``module``
    (relative to it), importing that module on the first use of a name."""

    def getattr_(name: str) -> Any:
        source = import_module(module, package)
        try:
            return getattr(source, name)
        except AttributeError:
            raise AttributeError(f"module {package!r} has no attribute {name!r}") from None

    def dir_() -> list[str]:
        own = vars(import_module(package))
        return sorted(set(own) | set(dir(import_module(module, package))))

    return getattr_, dir_
