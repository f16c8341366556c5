"""Determinism: a run depends on its scenario and seed only, and compiled code agrees exactly with
the same code run as plain Python (NUMBA_DISABLE_JIT=1)."""

from __future__ import annotations

import os
import subprocess
import sys

import pandas as pd
import pytest

from forage import Result, Scenario, simulate

SHORT = {"arena.size": 6.0, "targets.count": 40, "duration": 400.0, "robots.count": 3}
TABLES = ("targets", "robots", "trajectory", "events", "messages")


def _same(a: Result, b: Result) -> bool:
    metrics = {k: v for k, v in a.metrics.items() if k != "wall_time_s"}
    other = {k: v for k, v in b.metrics.items() if k != "wall_time_s"}
    return metrics == other and all(getattr(a, t).equals(getattr(b, t)) for t in TABLES)


@pytest.mark.parametrize("algorithm", ["ddsa", "mmdf"])
def test_same_seed_same_run_other_seed_other_run(algorithm):
    scenario = Scenario().replace({**SHORT, "algorithm": algorithm, "seed": 5})
    assert _same(simulate(scenario), simulate(scenario))
    assert not _same(simulate(scenario), simulate(scenario.replace({"seed": 6})))


@pytest.mark.parametrize("algorithm", ["ddsa", "mmdf"])
def test_compiled_and_plain_python_agree_exactly(algorithm, tmp_path):
    scenario = Scenario().replace({**SHORT, "algorithm": algorithm, "seed": 3, "comms.loss": 0.2})
    compiled = simulate(scenario)
    assert compiled.metrics["delivered"] > 5  # the scenario exercises collection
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
        timeout=600,
    )
    plain = Result.load(out)
    for table in TABLES:
        pd.testing.assert_frame_equal(
            getattr(plain, table), getattr(compiled, table), check_exact=True
        )
    assert _same(plain, compiled)
