"""The ``jit`` decorator every compiled function of forage uses.

It is ``numba.njit(cache=True)`` with one difference: the on-disk cache lives in a folder named after a
fingerprint of forage's compiled sources (``engine/`` and ``algorithms/``) and of the Numba version.
Numba invalidates a cached function only when its *own* file changes, yet our functions inline
callees from other modules; a fingerprinted folder makes every edit start from a clean cache, so a
stale machine-code cache can never be mistaken for the current code.

The folder is ``$NUMBA_CACHE_DIR/forage-<fingerprint>`` when the user set ``NUMBA_CACHE_DIR``, else
``$XDG_CACHE_HOME/forage/numba-<fingerprint>`` (``~/.cache`` by default). Other libraries' caches are
left alone: Numba's setting is changed only for the moment our functions are decorated.

Compiled code runs without Numba's reference-counting runtime (``_nrt=False``): the engine never
allocates inside compiled code (every array is allocated by the Python driver), so there is nothing
to count, and some branch patterns otherwise increment and decrement the count of every array in
reach (measured: a one-line test 2,000 times slower; see docs/architecture.md).

With ``NUMBA_DISABLE_JIT=1`` the decorated functions run as plain Python (for debugging), and give
exactly the same results.
"""

from __future__ import annotations

import functools
import hashlib
import os
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

import numba

F = TypeVar("F", bound=Callable[..., object])

_PACKAGE_ROOT = Path(__file__).resolve().parent.parent
_COMPILED_PACKAGES = ("engine", "algorithms")


@functools.cache
def source_fingerprint() -> str:
    """A short hash of every compiled source file of forage and of the Numba version."""
    digest = hashlib.sha256(numba.__version__.encode())
    for package in _COMPILED_PACKAGES:
        for path in sorted((_PACKAGE_ROOT / package).glob("*.py")):
            digest.update(path.name.encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


@functools.cache
def cache_dir() -> str:
    """The folder holding forage's compiled-code cache."""
    user_dir = os.environ.get("NUMBA_CACHE_DIR")
    if user_dir:
        return str(Path(user_dir) / f"forage-{source_fingerprint()}")
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return str(base / "forage" / f"numba-{source_fingerprint()}")


def jit(func: F) -> F:
    """Compile ``func`` in nopython mode, without the runtime, cached in forage's cache folder."""
    previous = numba.config.CACHE_DIR
    numba.config.CACHE_DIR = cache_dir()
    try:
        return numba.njit(cache=True, nogil=True, _nrt=False)(func)  # type: ignore[no-any-return]
    finally:
        numba.config.CACHE_DIR = previous


def jit_disabled() -> bool:
    """True when ``NUMBA_DISABLE_JIT=1``: compiled functions are running as plain Python."""
    return bool(numba.config.DISABLE_JIT)
