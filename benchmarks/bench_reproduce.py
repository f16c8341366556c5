"""The paper's reproduction end to end: ``forage reproduce`` (100 runs, Table I, Figures 5-8).

    python benchmarks/bench_reproduce.py [--repeats 3]

Each measurement is the wall time of the whole command in a fresh process writing into an empty
output folder (nothing stored to resume from), on every CPU. "cold" starts from an empty
compiled-code cache, so it includes compiling the engine; "warm" keeps the cache the cold run
wrote. Goals (2 cores): at most 30 s cold, at most 15 s warm. Medians of ``--repeats``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from results_file import save


def reproduce_seconds(cache: str) -> float:
    """Wall time of ``forage reproduce`` into a fresh folder, with compiled code cached in ``cache``."""
    with tempfile.TemporaryDirectory() as out:
        started = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "forage", "reproduce", "--out", str(Path(out) / "r"), "--quiet"],
            check=True,
            capture_output=True,
            env={**os.environ, "NUMBA_CACHE_DIR": cache},
        )
        return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--repeats", type=int, default=3, help="measurements per median (default 3)"
    )
    args = parser.parse_args()
    cold, warm = [], []
    for _ in range(args.repeats):
        with tempfile.TemporaryDirectory() as cache:
            cold.append(reproduce_seconds(cache))
            warm.append(reproduce_seconds(cache))
    report = {
        "reproduce": {
            "cold_median_s": statistics.median(cold),
            "warm_median_s": statistics.median(warm),
            "cold_s": cold,
            "warm_s": warm,
            "workers": os.cpu_count(),
        }
    }
    print(
        f"`forage reproduce` (100 runs, tables, figures) on {os.cpu_count()} CPUs, {args.repeats} repeats"
    )
    print(f"cold (empty compiled-code cache): median {statistics.median(cold):5.1f} s  (goal 30 s)")
    print(f"warm                            : median {statistics.median(warm):5.1f} s  (goal 15 s)")
    save("reproduce", report)


if __name__ == "__main__":
    main()
