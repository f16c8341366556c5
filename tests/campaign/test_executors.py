"""Campaigns give the same tables whatever executes them, and survive being killed."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pandas as pd
import pytest

from forage.campaign import NONDETERMINISTIC_COLUMNS, CampaignSpec, DaskExecutor, run_campaign
from forage.campaign.executors import available_cpus
from forage.cli import main

SWEEP = """
[campaign]
name = "determinism"
replicates = 2
seed = 11
[base]
duration = 240.0
targets.count = 40
recording.rate = 0.0
[grid]
robots.count = [2, 4]
targets.distribution = ["uniform", "clustered"]
"""


def deterministic(frame: pd.DataFrame) -> pd.DataFrame:
    return frame.drop(columns=[c for c in NONDETERMINISTIC_COLUMNS if c in frame.columns])


def assert_same_tables(result, reference) -> None:
    pd.testing.assert_frame_equal(deterministic(result.runs), deterministic(reference.runs))
    pd.testing.assert_frame_equal(result.targets, reference.targets)
    pd.testing.assert_frame_equal(result.summary, reference.summary)


@pytest.fixture(scope="module")
def sweep() -> CampaignSpec:
    return CampaignSpec.from_dict(tomllib.loads(SWEEP))


@pytest.fixture(scope="module")
def in_process(sweep, tmp_path_factory):
    return run_campaign(sweep, tmp_path_factory.mktemp("in_process"), workers=1, progress=False)


def test_local_processes_match_in_process(sweep, in_process, tmp_path):
    assert (in_process.runs["status"] == "ok").all() and len(in_process.runs) == 16
    two = run_campaign(sweep, tmp_path, workers=2, progress=False)
    assert two.tables.executed == 16
    assert_same_tables(two, in_process)


def test_dask_cluster_matches_in_process(sweep, in_process, tmp_path):
    pytest.importorskip("distributed")
    (tmp_path / "sweep.toml").write_text(SWEEP)
    with DaskExecutor(workers=2) as executor:
        assert len(executor.client.scheduler_info()["workers"]) == 2
        result = run_campaign(sweep, tmp_path / "own", executor=executor, progress=False)
        # The same cluster, reached from the command line as an existing one.
        address = executor.cluster.scheduler_address
        argv = [
            "campaign",
            "--config",
            str(tmp_path / "sweep.toml"),
            "--out",
            str(tmp_path / "cli"),
            "--executor",
            "dask",
            "--scheduler",
            address,
            "--quiet",
        ]
        assert main(argv) == 0
    assert result.tables.executed == 16
    assert_same_tables(result, in_process)
    from_cli = run_campaign(sweep, tmp_path / "cli", workers=1, progress=False)
    assert from_cli.tables.already_stored == 16
    assert_same_tables(from_cli, in_process)


# ------------------------------------------------------------------------------- kill and resume
RESUMABLE = """
[campaign]
name = "resumable"
replicates = 12
seed = 3
[base]
recording.rate = 0.0
robots.count = 10
targets.count = 600
arena.size = 25.0
[grid]
targets.distribution = ["uniform", "clustered"]
"""  # 48 runs of 10 robots (about 0.13 s each, 3 s on two workers): long enough that a signal sent
# once six are stored lands before the last is (with paper-scenario runs, 0.035 s, it once did not)


@pytest.fixture(scope="module")
def resumable(tmp_path_factory):
    folder = tmp_path_factory.mktemp("resumable")
    (folder / "campaign.toml").write_text(RESUMABLE)
    clean = run_campaign(folder / "campaign.toml", folder / "clean", workers=2, progress=False)
    return folder / "campaign.toml", clean


def _default_interrupt() -> None:
    """In the child before it runs forage: Ctrl-C's default action back. The tests may run with
    SIGINT ignored (a background job of a non-interactive shell, e.g. ``.ci/run &``), an ignored
    signal stays ignored across exec, and Python then installs no KeyboardInterrupt handler."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.parametrize("stop", [signal.SIGKILL, signal.SIGINT, signal.SIGTERM])
def test_killed_campaign_resumes_to_the_same_tables(resumable, tmp_path, stop):
    config, clean = resumable
    store = tmp_path / "store"
    command = [
        sys.executable,
        "-m",
        "forage",
        "campaign",
        "--config",
        str(config),
        "--out",
        str(store),
        "--workers",
        "2",
        "--quiet",
    ]
    process = subprocess.Popen(
        command,
        start_new_session=True,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_default_interrupt,
    )
    try:
        deadline = time.monotonic() + 120
        while len(list((store / "runs").glob("*.parquet"))) < 6:
            assert process.poll() is None, process.stderr.read()
            assert time.monotonic() < deadline, "the campaign stored nothing in two minutes"
            time.sleep(0.005)
        if stop == signal.SIGKILL:
            os.killpg(process.pid, signal.SIGKILL)  # the campaign and its workers, all at once
        else:  # as Ctrl-C or `kill PID` would: the campaign shuts its pool down
            os.kill(process.pid, stop)
        status = process.wait(timeout=60)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
    stored = len(list((store / "runs").glob("*.parquet")))
    assert 6 <= stored < len(clean.runs), "the campaign was not stopped part-way"
    if stop == signal.SIGINT:
        assert status == 130 and "error: interrupted" in process.stderr.read()
    if stop == signal.SIGTERM:
        assert status == 143 and "error: terminated" in process.stderr.read()
    assert not (store / "runs.parquet").exists()
    resumed = run_campaign(config, store, workers=2, progress=False)
    assert resumed.tables.already_stored == stored
    assert resumed.tables.executed == len(clean.runs) - stored
    assert resumed.runs["run_id"].is_unique and len(resumed.runs) == len(clean.runs)
    assert_same_tables(resumed, clean)
    assert sorted(p.name for p in (store / "runs").iterdir()) == sorted(
        f"{run_id}.parquet" for run_id in clean.runs["run_id"]
    )
    assert Path(store / "runs.parquet").exists()


WARM_UP = (
    "from forage.campaign.warmup import engine_cached, loop_of, warm_up_all; "
    "before = engine_cached(['ddsa', 'mmdf']); warm_up_all(['ddsa', 'mmdf']); "
    "loops = [loop_of('ddsa').stats, loop_of('mmdf').stats]; "
    "print(sum(len(s.cache_misses) for s in loops), sum(len(s.cache_hits) for s in loops), "
    "int(before), int(engine_cached(['ddsa', 'mmdf'])))"
)


@pytest.mark.skipif(available_cpus() < 2, reason="the helper process needs a second CPU")
def test_warm_up_compiles_side_by_side_and_loads_the_helpers_work(tmp_path):
    """Cold, MMDF is compiled by a helper process while this one compiles DDSA, then loaded from
    the disk cache, not compiled twice; warm, both loops come from the cache. ``engine_cached``
    (which decides the progress bar's compile note) tells the two apart."""

    def compiled_and_loaded() -> tuple[int, ...]:
        done = subprocess.run(
            [sys.executable, "-c", WARM_UP],
            env={**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)},
            capture_output=True,
            text=True,
            check=True,
            timeout=1800,  # a hang guard: two cold compiles on a busy machine can take 10 min
        )
        return tuple(int(word) for word in done.stdout.split())

    assert compiled_and_loaded() == (1, 1, False, True)
    assert compiled_and_loaded() == (0, 2, True, True)
