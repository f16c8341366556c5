"""The ``jit`` decorator every compiled function of forage uses (``entry`` for those Python calls).

It is ``numba.njit(cache=True)`` with one difference: the on-disk cache lives in a folder named after a
fingerprint of the compiled sources (forage's ``engine/``, ``algorithms/`` and ``env/``, and the
modules of algorithms installed from other packages) and of the Numba version.
Numba invalidates a cached function only when its *own* file changes, yet our functions inline
callees from other modules; a fingerprinted folder makes every edit start from a clean cache, so a
stale machine-code cache can never be mistaken for the current code.

The folder is ``$NUMBA_CACHE_DIR/forage-<fingerprint>`` when the user set ``NUMBA_CACHE_DIR``, else
``$XDG_CACHE_HOME/forage/numba-<fingerprint>`` (``~/.cache`` by default). Other libraries' caches are
left alone: Numba's setting is changed only for the moment our functions are decorated. Processes
compiling into the folder at once (the campaign warm-up, test workers, two shells) take turns to
save (:class:`SerialisedCache`).

Compiled code runs without Numba's reference-counting runtime (``_nrt=False``): the engine never
allocates inside compiled code (every array is allocated by the Python driver), so there is nothing
to count, and some branch patterns otherwise increment and decrement the count of every array in
reach (measured: a one-line test 2,000 times slower; see docs/performance.md).

With ``NUMBA_DISABLE_JIT=1`` the decorated functions run as plain Python (for debugging), and give
exactly the same results.

Numba is imported without SciPy, which it would otherwise import for nothing (``engine/_numba.py``).
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import os
import types
from collections.abc import Callable
from importlib.metadata import entry_points
from pathlib import Path
from typing import ClassVar, TypeVar

from filelock import FileLock

from ._numba import numba  # first: Numba without SciPy

F = TypeVar("F", bound=Callable[..., object])


_PACKAGE_ROOT = Path(__file__).resolve().parent.parent
_COMPILED_PACKAGES = ("engine", "algorithms", "env")
_ALGORITHM_GROUP = "forage.algorithms"  # algorithms.registry.GROUP (not imported: no cycle)


def _compiled_sources() -> dict[str, Path]:
    """Every source file whose compiled code lands in the cache, by its name within its package:
    forage's engine, algorithms and learning interface (``env``), and the modules (or packages) of
    the algorithms installed from other packages."""
    root = _PACKAGE_ROOT.parent
    sources = {
        str(path.relative_to(root)): path
        for package in _COMPILED_PACKAGES
        for path in (_PACKAGE_ROOT / package).rglob("*.py")
    }
    for point in entry_points(group=_ALGORITHM_GROUP):
        if point.value.split(".")[0] == "forage":
            continue
        try:
            spec = importlib.util.find_spec(point.value)
        except (ImportError, ValueError):
            continue  # the registry reports it when the algorithm is used
        if spec is None or spec.origin is None:
            continue
        origin = Path(spec.origin)
        if origin.name == "__init__.py":
            sources.update(
                (f"{point.value}/{p.relative_to(origin.parent)}", p)
                for p in origin.parent.rglob("*.py")
            )
        else:
            sources[f"{point.value}.py"] = origin
    return sources


@functools.cache
def source_fingerprint() -> str:
    """A short hash of every compiled source file (:func:`_compiled_sources`) and of the Numba
    version."""
    digest = hashlib.sha256(numba.__version__.encode())
    for name, path in sorted(_compiled_sources().items()):
        digest.update(name.encode())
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


class _FolderCheckedOnce(numba.core.caching.UserProvidedCacheLocator):
    """Numba's locator of a cache in the folder ``numba.config.CACHE_DIR`` (which :func:`_njit`
    sets), testing that a folder can be written to once per process instead of once per function
    (Numba creates and deletes a file there each time: 180 files as forage is imported)."""

    _checked: ClassVar[set[str]] = set()

    def ensure_cache_path(self) -> None:
        path = self.get_cache_path()
        if path not in self._checked:
            super().ensure_cache_path()
            self._checked.add(path)


class _CacheImpl(numba.core.caching.CompileResultCacheImpl):
    _locator_classes: ClassVar[list[type]] = [_FolderCheckedOnce]


class SerialisedCache(numba.core.caching.FunctionCache):
    """Numba's on-disk cache of a function, saving under a lock that every process shares.

    To save a new signature Numba reads the function's index, takes the first data-file number
    the index does not list, and writes both back. Two processes saving different signatures of
    one function at the same moment (a DDSA and an MMDF loop, compiled side by side) could take the
    same number, and one signature would then load the other's machine code. Loads need no lock:
    files are replaced atomically, and an index entry whose data is not written yet reads as a miss.
    """

    _impl_class = _CacheImpl

    def _save_overload(self, sig: object, data: object) -> None:
        os.makedirs(cache_dir(), exist_ok=True)
        with FileLock(os.path.join(cache_dir(), "save.lock")):
            super()._save_overload(sig, data)


def _type_calls_by_kind(dispatcher: numba.core.dispatcher.Dispatcher) -> None:
    """Make compiled calls to ``dispatcher`` compile it for the types of their arguments, not
    their values: a constant argument (``publish(..., TOPIC, ...)``, ``set_goal(..., DRIVE)``) is
    typed as its plain type (``int64``, ``bool``), as a variable would be.

    Numba types a constant at a call site as a literal (``Literal[int](3)``) and compiles the
    callee once per constant it is called with: MMDF's first run compiled ``publish`` for 8
    topics, ``log_event`` for 7 event codes, ``nearest_claimable`` for ``True`` and ``False``, 48
    of its 220 signatures (benchmarks/bench_compile.py; docs/benchmarks.md). Each is the same
    machine code but for constants LLVM folds anyway once it inlines the callee into its caller.
    ``None`` and omitted arguments keep their types (code may branch on them while compiling).
    (``get_call_template`` is the method Numba's typing of a call site asks for the callee's
    signatures; tests/engine/test_determinism.py counts the signatures compiled.)"""
    call_template = dispatcher.get_call_template

    def by_kind(args: tuple, kws: dict) -> object:
        unliteral = numba.core.types.unliteral
        return call_template(
            tuple(map(unliteral, args)), {name: unliteral(t) for name, t in kws.items()}
        )

    dispatcher.get_call_template = by_kind


def _njit(func: F, *, python_callable: bool, **options: object) -> F:
    previous = numba.config.CACHE_DIR
    numba.config.CACHE_DIR = cache_dir()
    try:
        # No C-callable wrapper either: Numba makes one for every function, for passing it as a
        # first-class function value, which forage never does (a tenth of a cold compile).
        options = {
            "_nrt": False,
            "no_cpython_wrapper": not python_callable,
            "no_cfunc_wrapper": True,
            **options,
        }
        # cache=False, then our cache in place of Numba's (``enable_caching``): Numba's would
        # locate its folder (and test-write a file there) for nothing, 180 times at import.
        dispatcher = numba.njit(nogil=True, **options)(func)
        if isinstance(dispatcher, numba.core.dispatcher.Dispatcher):  # not NUMBA_DISABLE_JIT=1
            dispatcher._cache = SerialisedCache(func)
            _type_calls_by_kind(dispatcher)
        return dispatcher  # type: ignore[no-any-return]
    finally:
        numba.config.CACHE_DIR = previous


def inlined(func: F) -> F:
    """Compile ``func`` like :func:`jit`, but inlined into each compiled caller at Numba's IR
    level: for the steps one decision is split into, which would otherwise pass their many arrays
    on every call (MMDF's decide split in four cost 15% of the paper run's CPU time; inlined, none).
    Called from Python, it runs as :func:`jit`'s functions do."""
    return _callable_from_python(_njit(func, python_callable=False, inline="always"), func)


def entry(func: F) -> F:
    """Compile ``func`` like :func:`jit`, with the wrapper that lets Python call it: for the few
    functions the Python driver calls (``engine/loop.py``)."""
    return _njit(func, python_callable=True)


#: The Python source of every :func:`phase`, by the id of its compiled dispatcher, and the
#: threaded twins made so far, by the id of their source.
_PHASE_SOURCES: dict[int, Callable[..., object]] = {}
_TWINS: dict[int, Callable[..., object]] = {}


def phase(func: F) -> F:
    """Like :func:`jit`, for a function that loops over robots with ``prange`` (or calls a phase):
    compiled as it is for the single-threaded loop, where ``prange`` is a plain ``range``, with a
    twin for the threaded one (:func:`threaded_entry`) whose loops run on Numba's threads. Each
    iteration of such a loop must touch only its own robot's state (and add to integer totals):
    the results are then the same on any number of threads."""
    dispatcher = jit(func)
    _PHASE_SOURCES[id(dispatcher)] = func
    return dispatcher


def inlined_phase(func: F) -> F:
    """Like :func:`phase`, but inlined (as :func:`inlined`) into its single-threaded callers; the
    threaded loop calls its twin. For a phase that takes the World, called once a step: a call
    passes the World's 29 arrays as their fields, some 200-300 words pushed every step."""
    dispatcher = inlined(func)
    _PHASE_SOURCES[id(dispatcher)] = func
    return dispatcher


def copy_of(func: Callable[..., object], suffix: str, **names: object) -> types.FunctionType:
    """A copy of the plain function ``func`` named ``<name>_<suffix>`` (so that the disk cache
    keeps the compilations apart) whose globals are its own with ``names`` in place: a compiled
    caller of the copy calls (or inlines) what ``names`` give instead of what ``func`` calls."""
    func = getattr(func, "py_func", func)
    copy = types.FunctionType(
        func.__code__,
        {**func.__globals__, **names},
        f"{func.__name__}_{suffix}",
        func.__defaults__,
        func.__closure__,
    )
    copy.__qualname__ = f"{func.__qualname__}_{suffix}"
    copy.__doc__ = func.__doc__
    copy.__module__ = func.__module__
    return copy


def _threaded_twin(func: Callable[..., object], *, python_callable: bool) -> Callable[..., object]:
    """``func`` compiled with Numba's runtime (which the threads' scheduling needs) and, if it has
    ``prange`` loops, the parallel transformation, calling the twins of the phases it calls. It
    is a copy of ``func`` named ``<name>_threaded`` (so that the disk cache keeps the two
    compilations apart) whose globals name those twins in place of the phases."""
    if id(func) in _TWINS:
        return _TWINS[id(func)]
    copy = copy_of(func, "threaded")
    names = copy.__globals__
    parallel = "prange" in func.__code__.co_names  # (else it only calls twins)
    twin = _njit(copy, python_callable=python_callable, parallel=parallel, _nrt=True)
    _TWINS[id(func)] = twin  # before its callees' twins, which may call it back
    for name in func.__code__.co_names:
        source = _PHASE_SOURCES.get(id(names.get(name)))
        if source is not None:
            names[name] = _threaded_twin(source, python_callable=False)
    return twin


def threaded_entry(func: F) -> F:
    """The threaded twin of the entry ``func`` (see :func:`entry` and :func:`phase`): the phases it
    calls run their ``prange`` loops on Numba's threads (``numba.set_num_threads``); everything
    else runs as in ``func``. Made on its first call (when every module it reaches is complete),
    and compiled then."""

    @functools.wraps(func)
    def call(*args: object) -> object:
        return _threaded_twin(func, python_callable=True)(*args)

    return call  # type: ignore[return-value]


def batch_entry(func: F) -> F:
    """Like :func:`entry`, with Numba's reference-counting runtime: for the few functions that
    take a ``numba.typed.List`` of Worlds (``forage.env``: many worlds stepped in one call), which
    needs it. They only index the list and hand each World to runtime-free code."""
    return _njit(func, python_callable=True, _nrt=True)


#: Names of the compiled functions that Python code has called through :func:`jit`'s fallback
#: (tests do; a simulation must not, see tests/engine/test_determinism.py).
called_from_python: set[str] = set()


def jit(func: F) -> F:
    """Compile ``func`` in nopython mode, without the runtime, cached in forage's cache folder,
    for calls from compiled code only.

    Numba builds a CPython wrapper for every compiled function unless told not to; skipping the
    wrappers of the ~110 functions only compiled code calls cuts the cold compile by a quarter
    (docs/benchmarks.md). Called from Python anyway (a test probing a helper), the function runs
    through a second, wrapped compilation of the same source, held in memory only (a wrapper-less
    machine-code entry called from Python would crash the interpreter); the disk cache only ever
    holds the wrapper-less one.
    """
    return _callable_from_python(_njit(func, python_callable=False), func)


def _callable_from_python(dispatcher: F, func: Callable[..., object]) -> F:
    """``dispatcher`` (wrapper-less) with Python calls sent to a wrapped twin of ``func`` (see
    :func:`jit`)."""
    if not isinstance(dispatcher, numba.core.dispatcher.Dispatcher):  # NUMBA_DISABLE_JIT=1
        return dispatcher
    wrapped: list[Callable[..., object]] = []

    def wrapped_twin(*args: object, **kwargs: object) -> Callable[..., object]:
        if not wrapped:
            called_from_python.add(f"{func.__module__}.{func.__qualname__}")
            wrapped.append(numba.njit(nogil=True, _nrt=False)(func))
        return wrapped[0]

    # A Python call reaches Numba's C dispatcher, which looks up its table of wrapped entry points
    # and otherwise calls ``_compile_for_args`` for one and calls that: keeping the table empty
    # sends every Python call to the twin. (Both are private Numba methods, stable for years;
    # tests/engine/test_determinism.py fails if they change.) Compiled callers use ``overloads`` instead.
    dispatcher._insert = lambda *args, **kwargs: None  # type: ignore[attr-defined]
    dispatcher._compile_for_args = wrapped_twin  # type: ignore[attr-defined]
    return dispatcher


def jit_disabled() -> bool:
    """True when ``NUMBA_DISABLE_JIT=1``: compiled functions are running as plain Python."""
    return bool(numba.config.DISABLE_JIT)
