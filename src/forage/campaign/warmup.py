"""Load the compiled engine of several algorithms, compiling those not in the disk cache side by side.

Each algorithm has its own compiled loop (``engine.dispatch.algorithm_of``), so their compilations are
independent: with more than one CPU they are shared out between this process and helper processes
(``python -m forage.campaign.lifeline forage.campaign.warmup NAME ...``: each dies with this
process from its first line, see :mod:`forage.campaign.lifeline`), one per further CPU, each
taking the largest remaining compilation in turn (its size estimated by the algorithm's source); the helpers write to
the disk cache while this process compiles its own share, and this process then loads the rest
from it. A cold ``forage reproduce`` waits for the busiest lane instead of the sum
(docs/benchmarks.md). When this process's first loop comes from the disk cache, the others very
likely do too: the helpers are stopped (their start-up would cost more than loading everything
here) and this process loads the rest itself; when the cache already holds as many compiled loops
as there are algorithms (:func:`engine_cached`), no helper is started at all.

A campaign names the algorithms it runs in :data:`WARM_UP_VARIABLE` before its workers start, so
that their fork server compiles only those (:func:`warm_up_for`).
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from collections.abc import Collection, Iterable, Sequence
from pathlib import Path
from typing import Any

from ..algorithms.registry import algorithm_names, get_algorithm
from ..configuration.scenario import Scenario
from ..engine import loop
from ..engine.jit import cache_dir, jit_disabled
from ..running.simulation import simulate
from . import lifeline
from .executors import available_cpus

WARM_UP_VARIABLE = "FORAGE_WARM_UP"  # comma-separated algorithm names


def warm_up_for(algorithms: Iterable[str]) -> None:
    """Name the algorithms a campaign is about to run for its workers' fork server to load."""
    os.environ[WARM_UP_VARIABLE] = ",".join(sorted(set(algorithms)))


def warm_up_list() -> list[str]:
    """The algorithms to load: those named by :func:`warm_up_for`, else every registered one."""
    named = os.environ.get(WARM_UP_VARIABLE, "")
    return [name for name in named.split(",") if name] if named else algorithm_names()


def _source_size(algorithm: str) -> int:
    """Bytes of an algorithm's source: a rough measure of how long it takes to compile."""
    spec = importlib.util.find_spec(get_algorithm(algorithm).module)
    if spec is None or spec.origin is None:
        return 0
    origin = Path(spec.origin)
    files = origin.parent.rglob("*.py") if origin.name == "__init__.py" else [origin]
    return sum(path.stat().st_size for path in files)


def lanes(algorithms: Sequence[str], count: int) -> list[list[str]]:
    """Share ``algorithms`` out into ``count`` lanes, the largest first into the lightest lane
    (longest-processing-time first); lane 0 is the heaviest."""
    shares: list[list[str]] = [[] for _ in range(max(1, count))]
    loads = [0] * len(shares)
    for algorithm in sorted(algorithms, key=_source_size, reverse=True):
        lightest = loads.index(min(loads))
        shares[lightest].append(algorithm)
        loads[lightest] += _source_size(algorithm)
    return sorted((lane for lane in shares if lane), key=lambda lane: -sum(map(_source_size, lane)))


def compile_note(algorithms: Collection[str]) -> str:
    """What a progress bar shows while the engine of ``algorithms`` compiles: what and how long
    (README: 27-46 s an algorithm on an idle CPU, side by side on several)."""
    names = ", ".join(sorted(algorithms))
    return (
        f"compiling the engine of {names} once (under a minute on an idle machine, longer on a "
        f"busy one; then cached in {cache_dir()})"
    )


def loop_of(algorithm: str) -> Any:
    """The compiled loop (a Numba dispatcher) ``forage run`` runs for ``algorithm``
    (``engine.loop.steps_for``)."""
    return loop.steps_for(get_algorithm(algorithm).load())


def engine_cached(algorithms: Collection[str]) -> bool:
    """Whether the disk cache (``engine.jit.cache_dir``) likely holds the compiled loop of every
    one of ``algorithms`` (:func:`loop_of`): a file of each, in Numba's folder for this copy of
    the source (Numba names it after the source folder's path). True when nothing is compiled
    (``NUMBA_DISABLE_JIT=1``)."""
    if jit_disabled():
        return True
    from numba.core.caching import _CacheLocator

    folder = Path(cache_dir()) / _CacheLocator.get_suitable_cache_subpath(loop.__file__)
    names = [loop_of(algorithm).py_func.__qualname__ for algorithm in algorithms]
    return all(any(folder.glob(f"loop.{name}-*.nbc")) for name in names)


def warm_up(algorithm: str) -> None:
    """Load (or compile) the engine of ``algorithm`` by simulating one tiny run of it."""
    simulate(Scenario().replace({"algorithm": algorithm, "duration": 1.0, "targets.count": 4}))


def warm_up_all(algorithms: Sequence[str]) -> None:
    """:func:`warm_up` every one of ``algorithms``, the compilations shared out between this
    process and a helper per further CPU (:func:`lanes`). A helper that fails changes nothing:
    this process compiles what it left."""
    if not algorithms:
        return
    if engine_cached(algorithms):  # nothing to compile, very likely: no helper to start
        for algorithm in algorithms:
            warm_up(algorithm)
        return
    shares = lanes(algorithms, 1 if jit_disabled() else available_cpus())
    helpers = []
    for share in shares[1:]:
        try:
            helpers.append(
                subprocess.Popen(
                    [sys.executable, "-m", lifeline.__name__, __name__, *share],
                    env=lifeline.helper_environment(),
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                )
            )
        except OSError:  # no interpreter to start (an embedded Python): compile here instead
            break
    try:
        warm_up(shares[0][0])
        compiled_here = loop_of(shares[0][0]).stats.cache_misses  # a Numba dispatcher's
        if helpers and not compiled_here:  # it came from the cache
            for helper in helpers:
                helper.terminate()
        for algorithm in shares[0][1:]:
            warm_up(algorithm)
    finally:
        for helper in helpers:
            helper.wait()
    for share in shares[1:]:
        for algorithm in share:
            warm_up(algorithm)


if __name__ == "__main__":  # a helper of the fork server, armed by lifeline: never outlives it
    for name in sys.argv[1:]:
        warm_up(name)
