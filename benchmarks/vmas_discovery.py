"""VMAS's ``discovery`` scenario on the CPU, timed: run by ``bench_env.py`` inside the benchmark's
own virtual environment (PyTorch CPU and VMAS, never a dependency of forage).

    python vmas_discovery.py AGENTS TARGETS SEMIDIM NUM_ENVS SECONDS

PyTorch runs on one thread (forage too); targets do not respawn (forage's delivered targets are
gone too). Steps ``NUM_ENVS`` environments with uniform random continuous actions for about
``SECONDS`` after a few warm-up steps, in 5 repeats of equal length, and prints one JSON line: the
agent-steps per second of each repeat and the set-up time.
"""

from __future__ import annotations

import json
import sys
import time

import torch
import vmas


def main() -> None:
    agents, targets, semidim, num_envs, seconds = sys.argv[1:6]
    agents, targets, num_envs = int(agents), int(targets), int(num_envs)
    # One thread, as forage: on this machine PyTorch's second thread costs ~10 ms per operation
    # (torch.cos of 30,000 numbers: 26 us on one thread, 10 ms on two; docs/benchmarks.md).
    torch.set_num_threads(1)
    started = time.perf_counter()
    env = vmas.make_env(
        "discovery",
        num_envs=num_envs,
        device="cpu",
        continuous_actions=True,
        seed=0,
        n_agents=agents,
        n_targets=targets,
        x_semidim=float(semidim),
        y_semidim=float(semidim),
        # Discovered targets are gone, as delivered ones are in forage (VMAS's default respawns
        # every target, every step, by rejection sampling: most of its step time here).
        targets_respawn=False,
    )
    env.reset()
    setup = time.perf_counter() - started
    generator = torch.Generator().manual_seed(0)

    def actions():
        return [
            2 * torch.rand((num_envs, space.shape[0]), generator=generator) - 1
            for space in env.action_space.spaces
        ]

    for _ in range(3):
        env.step(actions())
    # one timed step tells how many make up a repeat of about SECONDS / 5
    start = time.perf_counter()
    env.step(actions())
    per_step = time.perf_counter() - start
    steps = max(1, int(float(seconds) / 5 / per_step))
    rates = []
    for _ in range(5):
        batch = [actions() for _ in range(steps)]
        start = time.perf_counter()
        for action in batch:
            env.step(action)
        rates.append(steps * num_envs * agents / (time.perf_counter() - start))
    print(
        json.dumps(
            {
                "agent_steps_per_s": rates,
                "steps_per_repeat": steps,
                "setup_s": setup,
                "torch": torch.__version__,
                "vmas": vmas.__version__,
                "threads": torch.get_num_threads(),
            }
        )
    )


if __name__ == "__main__":
    main()
