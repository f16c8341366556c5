"""Where a cold compile goes: every compiled function and signature of one algorithm's first run.

    python benchmarks/bench_compile.py                       # DDSA and MMDF, once each
    python benchmarks/bench_compile.py --repeats 2 --top 25
    python benchmarks/bench_compile.py --tree /tmp/old --tree .   # two trees, interleaved
    python benchmarks/bench_compile.py --tree /tmp/old --tree . --reproduce   # and the first command

Each measurement is a fresh interpreter with a fresh, empty compiled cache (its own
``XDG_CACHE_HOME``; ``NUMBA_CACHE_DIR`` unset) running ``forage.simulate(duration=1.0,
algorithm=...)``, with a listener on Numba's ``numba:compile`` events (one per function and
signature compiled, nested as callees compile inside their callers) and ``numba:llvm_lock`` events
(LLVM optimising and emitting code). It prints, per algorithm: the process's wall time, the time
inside top-level compilations, the LLVM time, the number of functions and of signatures compiled,
the functions compiled for more than one signature (with the argument positions whose types
differ), and the largest costs of a function alone (its own time, without its callees'
compilations). ``--tree DIR`` measures the source in ``DIR/src`` instead of this tree's (by
``PYTHONPATH``), so that two versions are measured in one session, interleaved. ``--reproduce``
also times a cold ``forage reproduce --out DIR --quiet`` (the whole command, fresh cache and folder;
its campaign warm-up compiles DDSA and MMDF side by side) after each repeat's compilations.

Each measurement's summary goes to ``benchmarks/results/compile.json`` (``--json FILE`` also
writes every compilation's record). Times are wall-clock seconds on this machine at the moment;
the load average is printed beside them. Figures to read, not assertions.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from results_file import save

#: Run in the fresh interpreter: the algorithm's first run, with a listener on compile events.
#: Prints one JSON line: the compilations (function, signature, inclusive and own seconds) and
#: the LLVM seconds.
CHILD = r"""
import json, sys, time
from numba.core import event

compiles, stack, llvm = [], [], [0.0, None]

class Listener(event.Listener):
    def on_start(self, ev):
        if ev.kind == "numba:llvm_lock":
            llvm[1] = time.perf_counter()
            return
        stack.append([time.perf_counter(), 0.0])

    def on_end(self, ev):
        now = time.perf_counter()
        if ev.kind == "numba:llvm_lock":
            llvm[0] += now - llvm[1]
            return
        started, callees = stack.pop()
        spent = now - started
        if stack:
            stack[-1][1] += spent
        py = ev.data["dispatcher"].py_func
        compiles.append({
            "function": f"{py.__module__}.{py.__qualname__}",
            "args": [str(a) for a in ev.data["args"]],
            "seconds": spent,
            "own_seconds": spent - callees,
            "top": not stack,
        })

listener = Listener()
event.register("numba:compile", listener)
event.register("numba:llvm_lock", listener)
import forage
forage.simulate(duration=1.0, algorithm=sys.argv[1])
print(json.dumps({"compiles": compiles, "llvm_s": llvm[0]}))
"""


def _cold(arguments: list[str], tree: Path | None) -> tuple[str, float, float]:
    """Run ``python ARGUMENTS`` with a fresh, empty cache (and ``tree``'s source): its output,
    wall seconds and the load average as it started."""
    with tempfile.TemporaryDirectory() as cache:
        env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
        env["XDG_CACHE_HOME"] = cache
        if tree is not None:
            env["PYTHONPATH"] = str(tree.resolve() / "src")
        load = os.getloadavg()[0]
        started = time.perf_counter()
        done = subprocess.run(
            [sys.executable, *arguments], check=True, env=env, capture_output=True, text=True
        )
        return done.stdout, time.perf_counter() - started, load


def measure(algorithm: str, tree: Path | None) -> dict:
    """One cold first run of ``algorithm`` in a fresh process and cache (of ``tree``'s source)."""
    out, wall, load = _cold(["-c", CHILD, algorithm], tree)
    result = json.loads(out.strip().splitlines()[-1])
    result.update(wall_s=wall, load=load, algorithm=algorithm, tree=str(tree or "."))
    return result


def measure_reproduce(tree: Path | None) -> dict:
    """A cold ``forage reproduce --out DIR --quiet``: the whole command, fresh cache and folder."""
    with tempfile.TemporaryDirectory() as folder:
        arguments = ["-m", "forage", "reproduce", "--out", f"{folder}/out", "--quiet"]
        _, wall, load = _cold(arguments, tree)
    print(f"\nforage reproduce, cold ({tree or '.'}), load {load:.1f}: {wall:.1f} s")
    return {"algorithm": "reproduce", "tree": str(tree or "."), "wall_s": wall, "load": load}


def _differing(signatures: list[list[str]]) -> str:
    """The argument positions whose types differ between ``signatures``, with the types (cut)."""
    parts = []
    for k in range(max(map(len, signatures))):
        kinds = sorted({s[k] if k < len(s) else "-" for s in signatures})
        if len(kinds) > 1:
            parts.append(f"arg {k}: " + " | ".join(t[:60] for t in kinds))
    return "; ".join(parts) or "same types (recompiled)"


def summary(result: dict) -> dict:
    """A measurement's figures without its list of compilations."""
    figures = {k: v for k, v in result.items() if k != "compiles"}
    compiles = result.get("compiles")
    if compiles is not None:
        counts: dict[str, int] = {}
        for c in compiles:
            counts[c["function"]] = counts.get(c["function"], 0) + 1
        figures.update(
            compile_s=sum(c["seconds"] for c in compiles if c["top"]),
            functions=len(counts),
            signatures=len(compiles),
            several_signatures={f: n for f, n in sorted(counts.items()) if n > 1},
        )
    return figures


def report(result: dict, top: int) -> None:
    """Print one measurement."""
    compiles = result["compiles"]
    by_function: dict[str, list[dict]] = {}
    for c in compiles:
        by_function.setdefault(c["function"], []).append(c)
    compiling = sum(c["seconds"] for c in compiles if c["top"])
    print(
        f"\n{result['algorithm'].upper()} ({result['tree']}), load {result['load']:.1f}: "
        f"{result['wall_s']:.1f} s in all, {compiling:.1f} s compiling "
        f"({result['llvm_s']:.1f} s in LLVM); {len(by_function)} functions, "
        f"{len(compiles)} signatures"
    )
    several = {f: cs for f, cs in by_function.items() if len(cs) > 1}
    for function, cs in sorted(several.items()):
        own = sum(c["own_seconds"] for c in cs)
        print(f"  {len(cs)} signatures, {own:5.2f} s own: {function}")
        print(f"      {_differing([c['args'] for c in cs])}")
    ranked = sorted(by_function.items(), key=lambda item: -sum(c["own_seconds"] for c in item[1]))
    print(f"  largest own times (of {len(by_function)}):")
    for function, cs in ranked[:top]:
        own = sum(c["own_seconds"] for c in cs)
        print(f"    {own:5.2f} s  {function}" + (f" ({len(cs)} signatures)" if len(cs) > 1 else ""))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--algorithms", nargs="+", default=["ddsa", "mmdf"])
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--tree", type=Path, action="append", help="a tree whose src/ to measure")
    parser.add_argument("--top", type=int, default=12, help="functions listed by own time")
    parser.add_argument("--reproduce", action="store_true", help="also a cold forage reproduce")
    parser.add_argument("--json", type=Path, help="also write every measurement here")
    args = parser.parse_args()
    trees = args.tree or [None]
    results = []
    for _ in range(args.repeats):
        for algorithm in args.algorithms:
            for tree in trees:
                result = measure(algorithm, tree)
                report(result, args.top)
                results.append(result)
        if args.reproduce:
            results.extend(measure_reproduce(tree) for tree in trees)
    print("\nsummary (wall s of the whole process; compile s; functions / signatures; load)")
    figures = [summary(result) for result in results]
    for f in figures:
        counts = (
            f"{f['compile_s']:6.1f}  {f['functions']:4d} / {f['signatures']:4d}"
            if "compile_s" in f
            else f"{'':6}  {'':4}   {'':4}"
        )
        print(f"  {f['algorithm']:<9} {f['tree']:<24} {f['wall_s']:6.1f} {counts}  {f['load']:.1f}")
    save("compile", {"cold": figures})
    if args.json:
        args.json.write_text(json.dumps(results))


if __name__ == "__main__":
    main()
