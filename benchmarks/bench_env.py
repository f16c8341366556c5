"""The learning interface's speed: agent-steps per second of forage.env, beside VMAS on the CPU.

    python benchmarks/bench_env.py [--seconds 10] [--vmas-timeout 600] [--no-vmas]

Cases: one world of 3, 100 and 1,000 robots, and batches of 64 and 1,024 worlds of 3 robots, each
driven by uniform random actions within the limits (v, omega), every robot a policy robot (an
observation built for each, every step). forage is timed through ``WorldBatch.step`` (one compiled
call per step for the whole batch, observations and rewards included) and through its Gymnasium
and PettingZoo classes; VMAS through ``env.step`` of its ``discovery`` scenario with the same
agent and target counts and an arena of the same half-side (VMAS's ``x_semidim``, ``y_semidim``),
in the benchmark's own virtual environment (``benchmarks/.venv-vmas``: PyTorch 2.13.0 CPU and
VMAS, made on first use; never a dependency of forage). Each figure is the median of 5 repeats of
about ``--seconds`` / 5 each; forage runs on one core, PyTorch on as many threads as it takes.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from forage import Scenario
from forage.env import ForageParallelEnv, ForageVectorEnv, WorldBatch
from results_file import save

HERE = Path(__file__).resolve().parent
VMAS_VENV = HERE / ".venv-vmas"
REPEATS = 5

# (name, robots, targets, arena side in m, worlds)
CASES = [
    ("3 agents, 1 world", 3, 32, 15.0, 1),
    ("100 agents, 1 world", 100, 320, 60.0, 1),
    ("1,000 agents, 1 world", 1000, 3200, 300.0, 1),
    ("64 worlds of 3 agents", 3, 32, 15.0, 64),
    ("1,024 worlds of 3 agents", 3, 32, 15.0, 1024),
]


def scenario(robots: int, targets: int, arena: float) -> Scenario:
    return Scenario().replace(
        {"robots.count": robots, "targets.count": targets, "arena.size": arena, "duration": 36000.0}
    )


def timed_repeats(step, agent_steps_per_call: int, seconds: float) -> list[float]:
    """Agent-steps per second of ``REPEATS`` repeats of calls of ``step()``, about ``seconds`` in
    all (the number of calls per repeat from one timed call after a warm-up call)."""
    step()
    start = time.perf_counter()
    step()
    calls = max(1, int(seconds / REPEATS / (time.perf_counter() - start)))
    rates = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        for _ in range(calls):
            step()
        rates.append(calls * agent_steps_per_call / (time.perf_counter() - start))
    return rates


def forage_batch(robots, targets, arena, worlds, seconds) -> dict:
    """WorldBatch.step: the compiled core of every interface."""
    batch = WorldBatch(scenario(robots, targets, arena), worlds)
    started = time.perf_counter()
    for k in range(worlds):
        batch.reset_world(k, k)
    reset = (time.perf_counter() - started) / worlds
    rng = np.random.default_rng(0)
    low, high = batch.spaces.action_low, batch.spaces.action_high
    actions = rng.uniform(low, high, size=(16, worlds, batch.n_agents, len(low)))
    count = [0]

    def step():
        batch.step(actions[count[0] % 16])
        count[0] += 1

    rates = timed_repeats(step, worlds * robots, seconds)
    return {"agent_steps_per_s": rates, "reset_s_per_world": reset}


def forage_gymnasium(worlds, seconds) -> list[float]:
    env = ForageVectorEnv(scenario(3, 32, 15.0), worlds)
    env.reset(seed=0)
    actions = (
        np.random.default_rng(0)
        .uniform(
            env.single_action_space.low,
            env.single_action_space.high,
            size=(16, *env.action_space.shape),
        )
        .astype(np.float32)
    )
    count = [0]

    def step():
        env.step(actions[count[0] % 16])
        count[0] += 1

    return timed_repeats(step, worlds * 3, seconds)


def forage_pettingzoo(seconds) -> list[float]:
    env = ForageParallelEnv(scenario(3, 32, 15.0))
    env.reset(seed=0)
    space = env.action_space(env.possible_agents[0])
    rng = np.random.default_rng(0)
    actions = [
        {agent: rng.uniform(space.low, space.high).astype(np.float32) for agent in env.agents}
        for _ in range(16)
    ]
    count = [0]

    def step():
        env.step(actions[count[0] % 16])
        count[0] += 1

    return timed_repeats(step, 3, seconds)


def vmas_python() -> Path:
    """The Python of the benchmark's own VMAS environment, made on first use."""
    python = VMAS_VENV / "bin" / "python"
    if not python.exists():
        print(f"making {VMAS_VENV} (PyTorch CPU and VMAS) ...", flush=True)
        subprocess.run([sys.executable, "-m", "venv", str(VMAS_VENV)], check=True)
        pip = [str(python), "-m", "pip", "install", "--quiet"]
        subprocess.run([*pip, "torch==2.13.0"], check=True)
        subprocess.run([*pip, "vmas", "numpy"], check=True)
    return python


def vmas(robots, targets, arena, worlds, seconds, timeout) -> dict:
    command = [
        str(vmas_python()),
        str(HERE / "vmas_discovery.py"),
        str(robots),
        str(targets),
        str(arena / 2),
        str(worlds),
        str(seconds),
    ]
    try:
        done = subprocess.run(command, capture_output=True, text=True, timeout=timeout, check=True)
    except subprocess.TimeoutExpired:
        return {"timeout_s": timeout}
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="per case and simulator")
    parser.add_argument("--vmas-timeout", type=float, default=600.0, help="s per VMAS case")
    parser.add_argument("--no-vmas", action="store_true")
    args = parser.parse_args()
    report: dict = {"cases": {}}
    print(f"{'case':<26} {'forage':>14} {'VMAS':>14} {'ratio':>8}   (agent-steps/s, medians)")
    for name, robots, targets, arena, worlds in CASES:
        ours = forage_batch(robots, targets, arena, worlds, args.seconds)
        entry = {"robots": robots, "targets": targets, "arena_m": arena, "worlds": worlds}
        entry["forage"] = ours
        ours_median = statistics.median(ours["agent_steps_per_s"])
        theirs_text, ratio_text = "-", "-"
        if not args.no_vmas:
            theirs = vmas(robots, targets, arena, worlds, args.seconds, args.vmas_timeout)
            entry["vmas"] = theirs
            if "agent_steps_per_s" in theirs:
                theirs_median = statistics.median(theirs["agent_steps_per_s"])
                entry["ratio"] = ours_median / theirs_median
                theirs_text, ratio_text = f"{theirs_median:,.0f}", f"{entry['ratio']:,.0f}x"
            else:
                theirs_text = f"> {args.vmas_timeout:.0f} s"
        report["cases"][name] = entry
        print(f"{name:<26} {ours_median:>14,.0f} {theirs_text:>14} {ratio_text:>8}", flush=True)
    interfaces = {
        "PettingZoo ParallelEnv, 3 agents": forage_pettingzoo(args.seconds),
        "Gymnasium VectorEnv, 64 worlds of 3": forage_gymnasium(64, args.seconds),
        "Gymnasium VectorEnv, 1,024 worlds of 3": forage_gymnasium(1024, args.seconds),
    }
    report["interfaces"] = interfaces
    for name, rates in interfaces.items():
        print(f"forage through the {name}: {statistics.median(rates):,.0f} agent-steps/s")
    save("env", report)


if __name__ == "__main__":
    main()
