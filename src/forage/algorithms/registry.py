"""Which algorithms exist: the ``forage.algorithms`` entry-point group, checked against the contract.

Built-in algorithms and third-party ones register alike, by an entry point in their package's
``pyproject.toml``::

    [project.entry-points."forage.algorithms"]
    random-walk = "forage_random_walk"     # name = module (or package) path

so that ``pip install`` of a package makes ``forage run --algorithm random-walk`` work. An algorithm
is imported and checked (:func:`~forage.algorithms.contract.check_module`) when it is first needed;
one that breaks the contract is an error naming what is wrong. Listing the names imports nothing.
"""

from __future__ import annotations

import importlib
import re
from dataclasses import dataclass
from functools import cache
from importlib.metadata import entry_points
from types import ModuleType

from ..errors import ConfigError
from .contract import check_module

GROUP = "forage.algorithms"
NAME_PATTERN = re.compile(r"^[a-z][a-z0-9_-]*$")

_added: dict[str, str] = {}  # registered in this process (tests, notebooks): name -> module


@cache
def _installed() -> dict[str, str]:
    """The entry points of the group: name -> module path."""
    return {point.name: point.value for point in entry_points(group=GROUP)}


def _modules() -> dict[str, str]:
    return {**_installed(), **_added}


@dataclass(frozen=True)
class AlgorithmInfo:
    """A registered algorithm: its name and the path of its module."""

    name: str
    module: str

    def load(self) -> ModuleType:
        """The algorithm's module, imported and checked against the contract (once)."""
        return _load(self.name, self.module)


@cache
def _load(name: str, module_path: str) -> ModuleType:
    try:
        module = importlib.import_module(module_path)
    except Exception as exc:  # a plugin may fail in any way: only the scenarios naming it fail
        reason = str(exc) if isinstance(exc, ImportError) else f"{type(exc).__name__}: {exc}"
        raise ConfigError(f"algorithm {name!r}: cannot import {module_path} ({reason})") from None
    check_module(name, module)
    return module


def algorithm_names() -> list[str]:
    """Every registered algorithm's name, sorted."""
    return sorted(_modules())


def get_algorithm(name: str) -> AlgorithmInfo:
    """The registered algorithm ``name``; an unknown name lists the known ones."""
    modules = _modules()
    if name not in modules:
        raise ConfigError(f"unknown algorithm {name!r} (known: {', '.join(algorithm_names())})")
    return AlgorithmInfo(name, modules[name])


def register(name: str, module_path: str) -> AlgorithmInfo:
    """Register algorithm ``name`` (module ``module_path``) in this process, as an installed
    entry point would, and check it against the contract. For tests and notebooks; a package
    registers through its entry point."""
    if not NAME_PATTERN.match(name):
        raise ConfigError(f"algorithm name {name!r}: use lower-case letters, digits, '-' and '_'")
    if name in _modules() and _modules()[name] != module_path:
        raise ConfigError(f"algorithm {name!r} is already registered ({_modules()[name]})")
    taken = {module: other for other, module in _modules().items() if other != name}
    if module_path in taken:
        raise ConfigError(f"{module_path} is already registered as {taken[module_path]!r}")
    _added[name] = module_path
    info = AlgorithmInfo(name, module_path)
    try:
        info.load()
    except ConfigError:
        del _added[name]
        raise
    return info


def unregister(name: str) -> None:
    """Forget an algorithm :func:`register` added (tests)."""
    _added.pop(name, None)
