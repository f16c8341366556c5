"""The first command against the tree of 2026-12-14 (issue 25), both trees measured in one run.

    python benchmarks/bench_first_command.py                    # everything (30-60 min on 2 cores)
    python benchmarks/bench_first_command.py --only startup     # run --json and the paper runs
    python benchmarks/bench_first_command.py --old-commit ac45ef1 --cold-repeats 2
    python benchmarks/bench_first_command.py --old-commit 3e20c03 --only paper swarm --swarm-old \
        --results loop      # the loop against another commit: paper runs, 10,000 robots, both trees

The old tree (``--old-commit``, default ac45ef1, the 2026-12-14 tree) is built from this
repository's own history: ``git worktree add`` into a temporary folder, with its own virtual
environment (``pip install -e .`` as the README says), removed at the end. This tree is the one
the benchmark runs from, in the interpreter that runs it. Then, with the two trees interleaved
(the order alternating from one repeat to the next, so that a change of the machine's load falls
on both), it measures:

* ``forage reproduce`` cold: a fresh ``XDG_CACHE_HOME`` (Numba's compiled code and matplotlib's
  font cache) and a fresh output folder for each measurement, the whole command's wall time;
* ``forage reproduce`` warm: the cache the cold run left, a fresh output folder;
* ``forage run --json`` warm (the paper scenario, DDSA), the whole process, median of 5;
* the paper run in process (3 robots, 256 targets, 15 m, 60 min), DDSA and MMDF: the engine's
  time (``metrics["wall_time_s"]``) and the whole ``simulate`` call, median of 7 seeds in a
  process that has loaded its compiled code, three processes per tree;
* the machine's yardstick (``--yardstick FILE``, a script kept outside the repository that prints
  the seconds of the paper's job as a bare Numba loop), run between the trees' paper runs;
* 10,000 robots, 100,000 targets, 300 m, 600 simulated seconds, per algorithm of
  ``--swarm-algorithms``: this tree only (the goal is absolute), or with ``--swarm-old`` both
  trees, interleaved (the order alternating from one algorithm to the next).

The child processes run with Python's defaults (``PYTHONDONTWRITEBYTECODE`` removed: a newcomer's
Python writes bytecode). Goals (issue 25): reproduce cold and warm at most 0.6 x the old tree's;
warm ``run --json`` at most 0.5 x; the paper run at most 2 x the yardstick for DDSA and MMDF; 10,000
robots at least 10 x real time. The load (``/proc/loadavg``) is recorded before and after each
measurement: the machine is shared, so read the ratios, not the seconds.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from results_file import save

REPOSITORY = Path(__file__).resolve().parent.parent
OLD_COMMIT = "ac45ef1"  # the tree of 2026-12-14 (issue 25's reference)
PAPER = {"robots.count": 3, "targets.count": 256, "arena.size": 15.0, "duration": 3600.0}
SWARM = {
    "robots.count": 10_000,
    "targets.count": 100_000,
    "arena.size": 300.0,
    "duration": 600.0,
    "recording.rate": 0.0,
}
# A process that loads its compiled code, then times 7 paper runs per algorithm (seeds 0..6).
PAPER_RUNS = """
import json, statistics, sys, time
import forage
paper = json.loads(sys.argv[1])
out = {}
for algorithm in ("ddsa", "mmdf"):
    base = forage.Scenario().replace({**paper, "algorithm": algorithm})
    forage.simulate(base.replace({"duration": 10.0}))
    engine, whole = [], []
    for seed in range(7):
        started = time.perf_counter()
        result = forage.simulate(base.replace({"seed": seed}))
        whole.append(time.perf_counter() - started)
        engine.append(result.metrics["wall_time_s"])
    out[algorithm] = {"engine_s": statistics.median(engine), "simulate_s": statistics.median(whole)}
print(json.dumps(out))
"""
SWARM_RUN = """
import json, sys
import forage
scenario = forage.Scenario().replace(json.loads(sys.argv[1]))
forage.simulate(scenario.replace({"duration": 1.0}))
print(json.dumps(forage.simulate(scenario).metrics["wall_time_s"]))
"""


def load() -> float:
    """The one-minute load average."""
    return float(Path("/proc/loadavg").read_text().split()[0])


def child_env(**extra: str) -> dict[str, str]:
    """The environment of a measured process: this one's, with Python's default bytecode writing."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONDONTWRITEBYTECODE",)}
    env.pop("NUMBA_CACHE_DIR", None)  # the cache lives in XDG_CACHE_HOME, as a newcomer's does
    return {**env, **extra}


class Tree:
    """A forage tree and the interpreter of its virtual environment."""

    def __init__(self, name: str, root: Path, python: Path) -> None:
        self.name, self.root, self.python = name, root, python
        self.forage = [str(python), "-m", "forage"]

    def timed(self, argv: list[str], env: dict[str, str], cwd: Path) -> float:
        """Wall time of one whole command (it must succeed)."""
        started = time.perf_counter()
        done = subprocess.run(argv, env=env, cwd=cwd, capture_output=True, text=True)
        elapsed = time.perf_counter() - started
        if done.returncode != 0:
            raise SystemExit(f"{self.name}: {' '.join(argv)} failed:\n{done.stderr[-2000:]}")
        return elapsed

    def output(self, code: str, argument: str, env: dict[str, str]) -> Any:
        """The JSON a Python snippet prints, run by this tree's interpreter."""
        done = subprocess.run(
            [str(self.python), "-c", code, argument],
            env=env,
            cwd=self.root,
            capture_output=True,
            text=True,
        )
        if done.returncode != 0:
            raise SystemExit(f"{self.name}: snippet failed:\n{done.stderr[-2000:]}")
        return json.loads(done.stdout.strip().splitlines()[-1])


def build_old(commit: str, folder: Path) -> Tree:
    """The tree at ``commit`` in ``folder``, installed in its own virtual environment."""
    root = folder / "old"
    subprocess.run(
        ["git", "-C", str(REPOSITORY), "worktree", "add", "--detach", str(root), commit],
        check=True,
        capture_output=True,
    )
    subprocess.run([sys.executable, "-m", "venv", str(root / ".venv")], check=True)
    python = root / ".venv" / "bin" / "python"
    subprocess.run(
        [str(python), "-m", "pip", "install", "-q", "-e", str(root)],
        check=True,
        capture_output=True,
    )
    return Tree(f"{commit} (2026-12-14)" if commit == OLD_COMMIT else commit, root, python)


def alternating(trees: list[Tree], repeats: int) -> Iterator[Tree]:
    """Each tree ``repeats`` times, their order alternating from one repeat to the next."""
    for repeat in range(repeats):
        yield from trees if repeat % 2 == 0 else trees[::-1]


def bench_reproduce(trees: list[Tree], repeats: int, scratch: Path) -> dict[str, Any]:
    """Cold then warm ``forage reproduce`` per tree and repeat, each with its own cache."""
    cold: dict[str, list[float]] = {tree.name: [] for tree in trees}
    warm: dict[str, list[float]] = {tree.name: [] for tree in trees}
    caches: dict[str, Path] = {}
    loads = []

    for tree in alternating(trees, repeats):
        folder = Path(tempfile.mkdtemp(dir=scratch))
        caches[tree.name] = folder / "cache"
        env = child_env(XDG_CACHE_HOME=str(caches[tree.name]))
        argv = [*tree.forage, "reproduce", "--quiet", "--out"]
        loads.append(load())
        cold[tree.name].append(tree.timed([*argv, str(folder / "cold")], env, folder))
        warm[tree.name].append(tree.timed([*argv, str(folder / "warm")], env, folder))
        loads.append(load())
        print(
            f"  reproduce, {tree.name}: cold {cold[tree.name][-1]:.1f} s, "
            f"warm {warm[tree.name][-1]:.1f} s (load {loads[-2]:.1f}-{loads[-1]:.1f})",
            flush=True,
        )
    return {"cold_s": cold, "warm_s": warm, "load": loads, "caches": caches}


def bench_run_json(
    trees: list[Tree], repeats: int, scratch: Path, caches: dict[str, Path]
) -> dict[str, Any]:
    """Warm ``forage run --json`` (the whole process), in the caches a reproduction left, or in
    new ones after one run that fills them."""
    for tree in trees:
        if tree.name not in caches:
            caches[tree.name] = Path(tempfile.mkdtemp(dir=scratch))
        env = child_env(XDG_CACHE_HOME=str(caches[tree.name]))
        tree.timed([*tree.forage, "run", "--json"], env, caches[tree.name])  # compile or load
    loads = [load()]
    figures: dict[str, list[float]] = {tree.name: [] for tree in trees}
    for tree in alternating(trees, repeats):
        env = child_env(XDG_CACHE_HOME=str(caches[tree.name]))
        figures[tree.name].append(
            tree.timed([*tree.forage, "run", "--json"], env, caches[tree.name])
        )
    loads.append(load())
    return {"whole_process_s": figures, "load": loads}


def bench_paper(
    trees: list[Tree], repeats: int, caches: dict[str, Path], yardstick: Path | None
) -> dict[str, Any]:
    """The paper run in process per tree (three processes each), the yardstick between them."""
    runs: dict[str, list[dict]] = {tree.name: [] for tree in trees}
    sticks: list[float] = []
    loads = [load()]
    for tree in alternating(trees, repeats):
        env = child_env(XDG_CACHE_HOME=str(caches[tree.name]))
        runs[tree.name].append(tree.output(PAPER_RUNS, json.dumps(PAPER), env))
        if yardstick is not None:
            done = subprocess.run(
                [sys.executable, str(yardstick)], capture_output=True, text=True, check=True
            )
            sticks.append(float(done.stdout.split()[-1]))
    loads.append(load())
    return {"runs": runs, "yardstick_s": sticks, "load": loads}


def bench_swarm(
    trees: list[Tree], algorithms: list[str], caches: dict[str, Path]
) -> dict[str, Any]:
    """10,000 robots for 600 s per algorithm and tree, one run each (the engine's time), the
    trees' order alternating from one algorithm to the next; keyed by algorithm, then tree."""
    out: dict[str, Any] = {algorithm: {} for algorithm in algorithms}
    for k, algorithm in enumerate(algorithms):
        for tree in trees if k % 2 == 0 else trees[::-1]:
            before = load()
            seconds = tree.output(
                SWARM_RUN,
                json.dumps({**SWARM, "algorithm": algorithm}),
                child_env(XDG_CACHE_HOME=str(caches[tree.name])),
            )
            out[algorithm][tree.name] = {
                "engine_s": seconds,
                "x_real_time": SWARM["duration"] / seconds,
                "load": [before, load()],
            }
            print(f"  10,000 robots, {algorithm}, {tree.name}: {seconds:.1f} s", flush=True)
    return out


def median(values: list[float]) -> float:
    return statistics.median(values) if values else float("nan")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--old-commit", default=OLD_COMMIT, help="the reference tree's commit")
    parser.add_argument("--cold-repeats", type=int, default=2, help="reproduce pairs per tree")
    parser.add_argument("--json-repeats", type=int, default=5, help="run --json per tree")
    parser.add_argument("--paper-repeats", type=int, default=3, help="paper-run processes per tree")
    parser.add_argument(
        "--yardstick",
        type=Path,
        metavar="FILE",
        help="the machine's yardstick script, which prints seconds (none: no yardstick)",
    )
    parser.add_argument(
        "--swarm-algorithms",
        nargs="*",
        default=["ddsa", "mmdf", "cpfa"],
        help="algorithms of the 10,000-robot runs (none: skip them)",
    )
    parser.add_argument(
        "--only",
        nargs="*",
        choices=("reproduce", "startup", "paper", "swarm"),
        help="sections (default: all); startup is run --json and paper; paper is the paper runs "
        "in process and the yardstick",
    )
    parser.add_argument(
        "--swarm-old",
        action="store_true",
        help="the 10,000-robot runs of the old tree too, interleaved with this tree's",
    )
    parser.add_argument(
        "--results",
        default="first_command",
        help="the figures' file, benchmarks/results/NAME.json (default first_command)",
    )
    args = parser.parse_args()
    sections = set(args.only or ("reproduce", "startup", "swarm"))
    if "startup" in sections:
        sections.add("paper")
    yardstick = args.yardstick
    if yardstick is not None and not yardstick.is_file():
        parser.error(f"--yardstick: no such file {yardstick}")
    report: dict[str, Any] = {"load_at_start": load(), "uptime": _uptime()}
    with tempfile.TemporaryDirectory(prefix="forage-bench-") as scratch_name:
        scratch = Path(scratch_name)
        new = Tree("this tree", REPOSITORY, Path(sys.executable))
        compared = sections & {"reproduce", "startup", "paper"} or (
            "swarm" in sections and args.swarm_old
        )
        old = build_old(args.old_commit, scratch) if compared else None
        trees = [old, new] if old is not None else [new]
        try:
            caches: dict[str, Path] = {}
            if "reproduce" in sections:
                print("forage reproduce, cold and warm, interleaved", flush=True)
                report["reproduce"] = bench_reproduce(trees, args.cold_repeats, scratch)
                caches = report["reproduce"].pop("caches")
            if "startup" in sections:
                print("warm forage run --json, interleaved", flush=True)
                report["run_json"] = bench_run_json(trees, args.json_repeats, scratch, caches)
            for tree in trees:  # a tree's first process compiles, untimed, into its own cache
                caches.setdefault(tree.name, Path(tempfile.mkdtemp(dir=scratch)))
            if "paper" in sections:
                print("the paper run in process, and the yardstick", flush=True)
                report["paper"] = bench_paper(trees, args.paper_repeats, caches, yardstick)
            if "swarm" in sections and args.swarm_algorithms:
                print("10,000 robots, 600 s", flush=True)
                swarm_trees = trees if args.swarm_old else [new]
                report["swarm_10k"] = bench_swarm(swarm_trees, args.swarm_algorithms, caches)
        finally:
            if old is not None:
                subprocess.run(
                    ["git", "-C", str(REPOSITORY), "worktree", "remove", "--force", str(old.root)],
                    check=False,
                    capture_output=True,
                )
    report["load_at_end"] = load()
    print_report(report, old.name if old else None, new.name)
    stamp = {
        key: report.pop(key) for key in ("load_at_start", "load_at_end", "uptime") if key in report
    }
    stamp["old_commit"] = args.old_commit
    save(args.results, {name: {**figures, "run": stamp} for name, figures in report.items()})


def _uptime() -> str:
    done = subprocess.run(["uptime"], capture_output=True, text=True, check=False)
    return done.stdout.strip()


def print_report(report: dict[str, Any], old: str | None, new: str) -> None:
    """The figures, medians and the ratios against the old tree and the yardstick."""
    print(f"\nload at start {report['load_at_start']:.1f}, at end {report['load_at_end']:.1f}")

    def line(what: str, figures: dict[str, list[float]], goal: str) -> None:
        mine = median(figures[new])
        if old is None:
            print(f"{what:<34}{mine:>9.2f} s")
            return
        theirs = median(figures[old])
        print(f"{what:<34}{theirs:>9.2f} s{mine:>9.2f} s{mine / theirs:>8.2f} x   (goal {goal})")

    if old is not None:
        print(f"{'':<34}{'old tree':>11}{'this tree':>11}{'ratio':>9}")
    if "reproduce" in report:
        line("forage reproduce, cold", report["reproduce"]["cold_s"], "<= 0.6 x")
        line("forage reproduce, warm", report["reproduce"]["warm_s"], "<= 0.6 x")
    if "run_json" in report:
        line("forage run --json, warm, whole", report["run_json"]["whole_process_s"], "<= 0.5 x")
    if "paper" in report:
        stick = median(report["paper"]["yardstick_s"])
        print(f"yardstick (median of {len(report['paper']['yardstick_s'])}): {stick:.4f} s")
        for algorithm in ("ddsa", "mmdf"):
            for key in ("engine_s", "simulate_s"):
                figures = {
                    name: [run[algorithm][key] for run in runs]
                    for name, runs in report["paper"]["runs"].items()
                }
                line(f"paper run, {algorithm.upper()}, {key[:-2]}", figures, "")
                mine = median(figures[new])
                print(f"{'':<34}this tree: {mine / stick:.2f} x the yardstick (goal <= 2 x)")
    for algorithm, rows in report.get("swarm_10k", {}).items():
        for name, row in rows.items():
            print(
                f"10,000 robots, 600 s, {algorithm.upper():<5}, {name}: {row['engine_s']:.1f} s, "
                f"{row['x_real_time']:.1f} x real time (goal >= 10 x)"
            )
        if old is not None and old in rows and new in rows:
            ratio = rows[new]["engine_s"] / rows[old]["engine_s"]
            print(f"{'':<34}this tree / old: {ratio:.2f}")


if __name__ == "__main__":
    main()
