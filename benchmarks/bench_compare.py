"""Two versions of forage side by side: the engine's run time on the paper scenario and on 1,000
robots, for each algorithm both have, measured in turns (before, after, before, after, ...) so that
a slow spell of the machine falls on both alike.

    python benchmarks/bench_compare.py --before pre-contract            # against this checkout
    python benchmarks/bench_compare.py --before v1 --after v2 --repeats 5 --no-swarm

Each version runs in its own interpreter with its ``src`` on ``PYTHONPATH`` (a revision is checked
out into a temporary folder with ``git worktree``); its compiled code is cached under its own
source fingerprint. Prints medians and the after/before ratio and writes
benchmarks/results/compare.json.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from results_file import save

ROOT = Path(__file__).resolve().parents[1]
PAPER = {"robots.count": 3, "targets.count": 256, "arena.size": 15.0, "duration": 3600.0}
SWARM = {
    "robots.count": 1000,
    "targets.count": 100_000,
    "arena.size": 300.0,
    "duration": 3600.0,
    "recording.rate": 0.0,
}

# Run in the version's interpreter: times of the runs asked for, as JSON on stdout.
PROBE = """
import json, sys
import forage
from forage.algorithms.registry import algorithm_names
algorithm, overrides, seeds = sys.argv[1], json.loads(sys.argv[2]), json.loads(sys.argv[3])
if algorithm not in algorithm_names():
    print(json.dumps(None)); sys.exit()
base = forage.Scenario().replace({**overrides, "algorithm": algorithm})
forage.simulate(base.replace({"duration": 10.0}))  # load (or compile) the engine first
print(json.dumps([forage.simulate(base.replace({"seed": s})).metrics["wall_time_s"] for s in seeds]))
"""


def _times(src: Path, algorithm: str, overrides: dict, seeds: list[int]) -> list[float] | None:
    done = subprocess.run(
        [sys.executable, "-c", PROBE, algorithm, json.dumps(overrides), json.dumps(seeds)],
        env={**os.environ, "PYTHONPATH": str(src)},
        check=True,
        capture_output=True,
        text=True,
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def _measure(
    sources: dict[str, Path], algorithm: str, overrides: dict, rounds: int, per_round: int
):
    times: dict[str, list[float]] = {name: [] for name in sources}
    for k in range(rounds):
        seeds = list(range(k * per_round, (k + 1) * per_round))
        for name, src in sources.items():
            found = _times(src, algorithm, overrides, seeds)
            if found is None:
                return None
            times[name] += found
    return {name: statistics.median(values) for name, values in times.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--before", required=True, help="a git revision")
    parser.add_argument("--after", help="a git revision (default: this checkout as it is)")
    parser.add_argument("--repeats", type=int, default=15, help="paper runs per version")
    parser.add_argument("--no-swarm", action="store_true", help="skip the 1,000-robot hour")
    parser.add_argument(
        "--algorithms", nargs="+", default=["ddsa", "mmdf", "cpfa"], help="those both versions have"
    )
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as scratch:
        sources = {}
        for name, revision in (("before", args.before), ("after", args.after)):
            if revision is None:
                sources[name] = ROOT / "src"
                continue
            folder = Path(scratch) / name
            subprocess.run(
                ["git", "-C", str(ROOT), "worktree", "add", "--detach", str(folder), revision],
                check=True,
                capture_output=True,
            )
            sources[name] = folder / "src"
        report: dict = {"before": args.before, "after": args.after or "working tree"}
        try:
            cases = [("paper", PAPER, max(1, args.repeats // 3), 3)]
            if not args.no_swarm:
                cases.append(("swarm_1000", SWARM, 2, 1))
            for case, overrides, rounds, per_round in cases:
                for algorithm in args.algorithms:
                    medians = _measure(sources, algorithm, overrides, rounds, per_round)
                    if medians is None:
                        print(f"{case:<11}{algorithm:<6} not in both versions")
                        continue
                    ratio = medians["after"] / medians["before"]
                    report[f"{case}_{algorithm}"] = {**medians, "ratio": ratio}
                    print(
                        f"{case:<11}{algorithm:<6} before {medians['before']:9.4f} s   after "
                        f"{medians['after']:9.4f} s   after/before {ratio:5.2f}",
                        flush=True,
                    )
        finally:
            for name in ("before", "after"):
                folder = Path(scratch) / name
                if folder.exists():
                    subprocess.run(
                        ["git", "-C", str(ROOT), "worktree", "remove", "--force", str(folder)],
                        check=False,
                        capture_output=True,
                    )
    save("compare", report)


if __name__ == "__main__":
    main()
