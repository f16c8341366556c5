"""Determinism: a run depends on its scenario and seed only, and compiled code agrees exactly with
the same code run as plain Python (NUMBA_DISABLE_JIT=1); how the compiled loop is put together."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numba
import numpy as np
import pandas as pd
import pytest
from filelock import FileLock

from forage import Result, Scenario, simulate
from forage.algorithms.registry import algorithm_names, get_algorithm
from forage.engine import dispatch, loop
from forage.engine.jit import jit_disabled, source_fingerprint
from forage.engine.state import algorithm_tag
from forage.errors import ConfigError
from forage.running.assembly import assemble

SHORT = {"arena.size": 6.0, "targets.count": 40, "duration": 400.0, "robots.count": 3}
TABLES = ("targets", "robots", "trajectory", "events", "messages")


def _same(a: Result, b: Result) -> bool:
    metrics = {k: v for k, v in a.metrics.items() if k != "wall_time_s"}
    other = {k: v for k, v in b.metrics.items() if k != "wall_time_s"}
    return metrics == other and all(getattr(a, t).equals(getattr(b, t)) for t in TABLES)


@pytest.mark.parametrize("algorithm", algorithm_names())
def test_same_seed_same_run_other_seed_other_run(algorithm):
    scenario = Scenario().replace({**SHORT, "algorithm": algorithm, "seed": 5})
    assert _same(simulate(scenario), simulate(scenario))
    assert not _same(simulate(scenario), simulate(scenario.replace({"seed": 6})))


EVERY_ERROR_MODEL = {
    "noise.gps_std": 0.45,
    "noise.odometry_drift": 0.05,
    "noise.detection_probability": 0.8,
    "noise.false_detection_rate": 0.001,
    "comms.loss": 0.2,
    "comms.latency": 0.3,
    "noise.blackout_fraction": 0.1,
    "failures.rate": 0.5,
    "failures.takeover": True,
}


@pytest.mark.parametrize("algorithm", algorithm_names())
def test_compiled_and_plain_python_agree_exactly(algorithm, tmp_path):
    """Every registered algorithm, every error model on: NUMBA_DISABLE_JIT=1 gives the same tables."""
    scenario = Scenario().replace({**SHORT, **EVERY_ERROR_MODEL, "algorithm": algorithm, "seed": 3})
    compiled = simulate(scenario)
    assert compiled.metrics["delivered"] > 3  # the scenario exercises collection
    config = tmp_path / "scenario.toml"
    scenario.save(config)
    out = tmp_path / "plain"
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    subprocess.run(
        [
            sys.executable,
            "-c",
            f"import forage; forage.simulate(forage.Scenario.load({str(config)!r})).save({str(out)!r})",
        ],
        check=True,
        env=env,
        timeout=1800,
    )
    plain = Result.load(out)
    for table in TABLES:
        pd.testing.assert_frame_equal(
            getattr(plain, table), getattr(compiled, table), check_exact=True
        )
    metrics = [
        {k: v for k, v in m.items() if k != "wall_time_s"}
        for m in (plain.metrics, compiled.metrics)
    ]
    assert metrics[0] == metrics[1]


def test_a_run_calls_only_the_driver_entry_points_from_python():
    """Compiled helpers carry no CPython wrapper (engine/jit.py); Python reaching one falls back to
    an uncached twin, which would recompile in every process. A run with every model on must not."""
    code = (
        "import forage\n"
        "from forage.algorithms.registry import algorithm_names\n"
        "from forage.engine import jit\n"
        f"everything = {{**{EVERY_ERROR_MODEL!r}, 'duration': 600.0}}\n"
        "for algorithm in algorithm_names():\n"
        "    forage.simulate(forage.Scenario().replace({**everything, 'algorithm': algorithm}))\n"
        "from forage.engine.geometry import angle_between\n"
        "before = sorted(jit.called_from_python)\n"
        "angle_between(0.0, 1.0)\n"
        "print(before, sorted(jit.called_from_python))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], check=True, capture_output=True, text=True, timeout=1800
    )
    assert done.stdout.split() == ["[]", "['forage.engine.geometry.angle_between']"]


@pytest.mark.parametrize("algorithm", algorithm_names())
def test_the_loop_knows_the_algorithm_from_the_world_s_tag(algorithm):
    """engine.dispatch.algorithm_of: the record type of World.algorithm names the algorithm's module
    (an explicit identity); the compiled loop is compiled for that World alone."""
    module = get_algorithm(algorithm).load()
    scenario = Scenario().replace({"algorithm": algorithm, "duration": 1.0})
    world = assemble(scenario).world
    assert world.algorithm.dtype == algorithm_tag(module.__name__) and len(world.algorithm) == 0
    assert dispatch.algorithm_of(world) is module
    stranger = world._replace(algorithm=np.zeros(0, dtype=algorithm_tag("no.such.module")))
    with pytest.raises(ModuleNotFoundError):
        dispatch.algorithm_of(stranger)
    loop.run(world)
    if not jit_disabled():
        compiled = loop.steps_for(module).signatures  # the algorithm's own loop
        assert numba.typeof(world) in [signature[0] for signature in compiled]


@pytest.mark.skipif(jit_disabled(), reason="nothing is compiled or cached")
def test_processes_take_turns_to_save_compiled_code(tmp_path):
    """engine.jit.SerialisedCache: while another process holds the cache folder's save lock, a
    compilation waits to save, and saves once the lock is released."""
    (tmp_path / "tiny_kernel.py").write_text(
        "from forage.engine.jit import entry\n\n@entry\ndef double(x):\n    return 2 * x\n"
    )
    cache = tmp_path / "cache"
    env = {
        **os.environ,
        "NUMBA_CACHE_DIR": str(cache),
        "PYTHONPATH": os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")]),
    }
    folder = Path(cache) / f"forage-{source_fingerprint()}"
    folder.mkdir(parents=True)
    code = "import tiny_kernel; print('ready', flush=True); print(tiny_kernel.double(21))"
    with FileLock(folder / "save.lock"):
        compiling = subprocess.Popen(
            [sys.executable, "-c", code], env=env, stdout=subprocess.PIPE, text=True
        )
        assert compiling.stdout is not None
        assert compiling.stdout.readline().strip() == "ready"
        time.sleep(2.0)  # ample for compiling `double`: it is now waiting to save
        assert compiling.poll() is None
        assert not list(folder.rglob("*.nbi"))
        released = time.time()
    out, _ = compiling.communicate(timeout=900)
    assert out.strip() == "42"
    (index,) = folder.rglob("*.nbi")
    assert index.stat().st_mtime >= released - 0.1


@pytest.mark.skipif(jit_disabled(), reason="nothing is compiled")
def test_a_helper_called_with_constants_compiles_once(tmp_path):
    """engine.jit: a compiled call passing a constant (a topic, an event code, a flag) types it
    as a variable of its type, so a helper called with several constants and with a variable
    compiles one signature, not one per constant; ``None`` keeps its own type (code may branch
    on it while compiling), so it alone adds a signature."""
    (tmp_path / "constants_kernel.py").write_text(
        "from forage.engine.jit import entry, jit\n\n"
        "@jit\n"
        "def scaled(x, k, flag, extra):\n"
        "    if extra is None:\n"
        "        return x * k if flag else x\n"
        "    return x * k + extra\n\n"
        "@entry\n"
        "def total(x, k):\n"
        "    return (scaled(x, 1, True, None) + scaled(x, 2, False, None)\n"
        "            + scaled(x, k, True, None) + scaled(x, 3, True, 1.5))\n"
    )
    env = {
        **os.environ,
        "NUMBA_CACHE_DIR": str(tmp_path / "cache"),
        "PYTHONPATH": os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")]),
    }
    code = (
        "import constants_kernel as k\n"
        "print(k.total(1.0, 4))\n"
        "print(sorted(' '.join(map(str, s)) for s in k.scaled.signatures))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code],
        env=env,
        check=True,
        capture_output=True,
        text=True,
        timeout=600,
    )
    value, signatures = done.stdout.strip().splitlines()
    assert float(value) == 1.0 + 1.0 + 4.0 + 4.5
    assert signatures == "['float64 int64 bool float64', 'float64 int64 bool none']"


# A crowd whose collectors wait a lot (every target left in a claimed sector): 300 robots.
CROWD = {
    "algorithm": "mmdf",
    "robots.count": 300,
    "targets.count": 1500,
    "arena.size": 30.0,
    "duration": 600.0,
    "recording.rate": 0.2,
    "seed": 4,
    "mmdf.when_all_locked": "wait",
}
SENSING_ERRORS = {  # every error model that keeps communication perfect (where views are shared)
    "noise.gps_std": 0.2,
    "noise.odometry_drift": 0.05,
    "noise.detection_probability": 0.9,
    "noise.false_detection_rate": 0.001,
    "comms.latency": 0.5,
}


@pytest.mark.parametrize(
    "errors",
    [SENSING_ERRORS, {**SENSING_ERRORS, "comms.loss": 0.1}],
    ids=["perfect-comms", "lossy"],
)
def test_sharing_the_work_of_robots_with_the_same_view_changes_no_result(errors):
    """``mmdf.share_views`` (the locked arcs kept for a step, the log classified once for every
    waiting collector) gives the same tables as each robot doing its own work, in a crowd where
    collectors wait, claim and retry by the thousand."""
    scenario = Scenario().replace({**CROWD, **errors})
    shared = simulate(scenario)
    waiting = shared.metrics["time_by_activity_s"]["waiting"]
    assert waiting > 0.02 * 300 * 600.0  # the retries are exercised
    assert _same(shared, simulate(scenario.replace({"mmdf.share_views": False})))


def test_two_threads_give_the_same_run_as_one():
    """The threaded loop (``forage run --threads 2``: motion, contacts and neighbour lists on two
    threads) gives the same tables as the single-threaded one, in a crowd with every error model."""
    scenario = Scenario().replace(
        {
            **CROWD,
            **EVERY_ERROR_MODEL,
            "algorithm": "ddsa",
            "robots.count": 200,
            "robots.start_spacing": 0.5,  # packed, to exercise the contact passes
            "arena.size": 15.0,
            "duration": 30.0,
        }
    )
    one = simulate(scenario)
    assert one.metrics["contacts"]["total"] > 100  # the contact passes are exercised
    assert _same(one, simulate(scenario, threads=2))


def test_threads_beyond_the_cpus_are_refused():
    with pytest.raises(ConfigError, match="threads must be between 1 and"):
        simulate(Scenario().replace(SHORT), threads=0)


@pytest.mark.parametrize("algorithm", algorithm_names())
def test_the_algorithm_s_own_loop_and_the_generic_loop_agree(algorithm):
    """``loop.steps_for`` (the decision inlined, what a run uses) and ``loop.run_steps`` (the
    decision called through ``engine.dispatch``, what tools and the learning interface use) run
    a World alike: Numba's typed inlining once dropped a decide(o, i)'s observation writes in the
    latter (its detections), so that robots acted on what they had not seen."""
    scenario = Scenario().replace({"algorithm": algorithm, "duration": 900.0, "seed": 4})
    robots = []
    for own in (True, False):
        world = assemble(scenario).world
        steps = loop.steps_for(dispatch.algorithm_of(world)) if own else loop.run_steps
        with np.errstate(over="ignore"):
            loop.prepare(world)
            steps(world, 0, int(world.params[0].n_steps), *loop.rooms(world))
        robots.append(world.robots.copy())
        assert world.counters[0].delivered > 0
    differ = [f for f in robots[0].dtype.names if not np.array_equal(robots[0][f], robots[1][f])]
    assert differ == []
