"""Numba, imported without SciPy: ``from ._numba import numba`` (``engine/jit.py`` does, first).

Numba imports SciPy twice on its way to running a compiled function, and needs it neither time:
``import numba`` checks SciPy's version if it is installed, and the first compilation or cache load
imports ``numba.np.arraymath``, which probes for BLAS by importing ``scipy.linalg.cython_blas``
(0.2 s, a fifth of a warm ``forage run``'s start-up; docs/benchmarks.md). Both are done here while
``scipy`` cannot be imported, unless SciPy or Numba is imported already. The one effect of the
failed probe is Numba's ``_HAVE_BLAS`` being false, so that ``np.correlate`` and ``np.convolve`` in
compiled code (of any package in the process) use Numba's own inner product instead of ``np.dot``;
no forage code calls them. SciPy stays importable: compiled linear algebra imports it when it is
compiled, and forage's tables and calibration import it when they are used.
"""

from __future__ import annotations

import sys


def _import_without_scipy() -> None:
    if "numba" in sys.modules or "scipy" in sys.modules:
        return
    sys.modules["scipy"] = None  # type: ignore[assignment]  # an import of it now fails
    try:
        import numba
        from numba.core.compiler_lock import global_compiler_lock

        with global_compiler_lock:  # as Numba imports it (its warning filters)
            import numba.np.arraymath  # noqa: F401
    finally:
        del sys.modules["scipy"]


_import_without_scipy()

import numba  # noqa: E402  (imported above; bound here)

__all__ = ["numba"]
