"""Campaign throughput: runs per second in this process, on local worker processes and on Dask.

    /work/venv/bin/python benchmarks/bench_campaign.py [--runs 60] [--repeats 3]

Every configuration runs the same campaign of paper-scenario runs (3 robots, 256 uniform targets,
15 m arena, one simulated hour, DDSA and MMDF paired) into a fresh store, ``--repeats`` times, and
the table quotes the median wall time of the whole ``run_campaign`` call (start-up of the workers,
simulation, storing every run, building the tables). "dask, running cluster" reuses one cluster
started beforehand, so its figure leaves the cluster's start-up out; "dask, new cluster" starts one
per campaign, as ``forage campaign --executor dask`` does.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import forage
from forage.campaign import (
    CampaignSpec,
    DaskExecutor,
    Executor,
    make_executor,
    run_campaign,
)
from results_file import save


def paper_campaign(runs: int) -> CampaignSpec:
    """``runs`` paper-scenario runs: ``runs / 2`` paired replicates of DDSA and MMDF."""
    return CampaignSpec.from_dict(
        {
            "campaign": {"name": "bench", "replicates": max(1, runs // 2), "seed": 1},
        }
    )


def median_seconds(spec: CampaignSpec, executor: Callable[[], Executor], repeats: int) -> float:
    """Median wall time (s) of ``repeats`` runs of the campaign, each into a fresh store."""
    times = []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as folder:
            start = time.perf_counter()
            result = run_campaign(spec, Path(folder), executor=executor(), progress=False)
            times.append(time.perf_counter() - start)
            assert result.tables.executed == len(result.runs) and result.tables.failed == 0
    return statistics.median(times)


def _warm_up() -> None:
    """Load the compiled engine of both algorithms in this process."""
    for algorithm in ("ddsa", "mmdf"):
        forage.simulate(forage.Scenario().replace({"duration": 60.0, "algorithm": algorithm}))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=60, help="runs per campaign (default: 60)")
    parser.add_argument("--repeats", type=int, default=3, help="campaigns per configuration")
    args = parser.parse_args()
    spec = paper_campaign(args.runs)
    runs = spec.runs()
    _warm_up()

    start = time.perf_counter()
    with DaskExecutor(workers=2) as running:
        cluster_start = time.perf_counter() - start
        running.client.run(_warm_up)
        configurations: dict[str, Callable[[], Executor]] = {
            "local, 1 worker (in-process)": lambda: make_executor("local", 1),
            "local, 2 worker processes": lambda: make_executor("local", 2),
            "dask, new cluster of 2 workers": lambda: make_executor("dask", 2),
            "dask, running cluster of 2": lambda: running,
        }
        medians = {
            name: median_seconds(spec, new, args.repeats) for name, new in configurations.items()
        }

    one, two = medians["local, 1 worker (in-process)"], medians["local, 2 worker processes"]
    print(
        f"{len(runs)} paper-scenario runs, median of {args.repeats}; "
        f"a Dask cluster of 2 workers starts in {cluster_start:.2f} s"
    )
    print(
        f"{'configuration':<32} {'wall s':>8} {'runs/s':>8} {'vs 1 worker':>12} {'vs local 2':>11}"
    )
    for name, seconds in medians.items():
        print(
            f"{name:<32} {seconds:8.2f} {len(runs) / seconds:8.1f} {one / seconds:11.2f}x "
            f"{seconds / two:10.2f}x"
        )
    save(
        "campaign",
        {
            "throughput": {
                "runs": len(runs),
                "repeats": args.repeats,
                "dask_cluster_start_s": cluster_start,
                "configurations": {
                    name: {"median_s": seconds, "runs_per_s": len(runs) / seconds}
                    for name, seconds in medians.items()
                },
            }
        },
    )


if __name__ == "__main__":
    main()
