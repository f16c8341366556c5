"""Learning to forage with evolution strategies: a tiny MLP policy, shared by every robot, trained
on forage's batched worlds with NumPy alone (OpenAI-style ES: antithetic sampling, rank-shaped
fitness, Adam), then compared with a random policy on held-out seeds.

    python examples/learn-to-forage/train.py                    # ~1 min on 2 cores
    python examples/learn-to-forage/train.py --figure docs/figures/learning_curve.png --baselines

The world is forage's own (3 robots, 40 targets in a 6 m arena, 2 simulated minutes); the policy
sees each robot's observation (``forage.env.observe``) scaled by the space's bounds and outputs
(v, omega). Pick-up and drop-off are automatic (the options' default). Training fitness is the
team's deliveries plus a small bonus per pick-up (shaping, ``pickup_reward``); everything reported
is deliveries alone.
"""

from __future__ import annotations

import argparse
import json
import time
from functools import partial
from pathlib import Path

import numpy as np
from scipy.stats import rankdata

from forage import Scenario, simulate
from forage.env import WorldBatch

HIDDEN = 16
FORWARD_BIAS = 1.0  # initial output bias of v: tanh(1) = 76 % of the cruise speed
SHAPING = {"pickup_reward": 0.2}


def make_scenario() -> Scenario:
    """The small foraging world of the example: 3 robots, 40 uniform targets, 6 m, 120 s."""
    return Scenario().replace(
        {"arena.size": 6.0, "targets.count": 40, "robots.count": 3, "duration": 120.0}
    )


class Policy:
    """A tanh MLP (D -> HIDDEN -> 2) applied to every robot, its parameters a flat vector; a
    batch of parameter vectors (P, n) drives P worlds at once."""

    def __init__(self, batch: WorldBatch):
        low, high = batch.spaces.observation_low, batch.spaces.observation_high
        self.scale = np.maximum(np.abs(low), np.abs(high)).astype(np.float64)
        self.limits = batch.spaces.action_high.astype(np.float64)
        self.d = len(low)
        self.shapes = [(self.d, HIDDEN), (HIDDEN,), (HIDDEN, 2), (2,)]
        self.size = sum(int(np.prod(s)) for s in self.shapes)

    def unpack(self, theta: np.ndarray) -> list[np.ndarray]:
        """(P, size) -> the four weight arrays, each with a leading P axis."""
        out, at = [], 0
        for shape in self.shapes:
            n = int(np.prod(shape))
            out.append(theta[:, at : at + n].reshape(len(theta), *shape))
            at += n
        return out

    def act(self, weights: list[np.ndarray], obs: np.ndarray) -> np.ndarray:
        """Actions (P, A, 2) for observations (P, A, D)."""
        w1, b1, w2, b2 = weights
        hidden = np.tanh(np.einsum("pad,pdh->pah", obs / self.scale, w1) + b1[:, None])
        return np.tanh(np.einsum("pah,pho->pao", hidden, w2) + b2[:, None]) * self.limits

    def initial(self, rng: np.random.Generator) -> np.ndarray:
        """Random weights (1 / sqrt(fan-in)); the output bias sets robots driving ahead (a policy
        that stands still finds nothing, and ES would get no signal)."""
        w1 = rng.standard_normal(self.shapes[0]) / np.sqrt(self.d)
        w2 = rng.standard_normal(self.shapes[2]) / np.sqrt(HIDDEN)
        b2 = np.array([FORWARD_BIAS, 0.0])
        return np.concatenate([w1.ravel(), np.zeros(HIDDEN), w2.ravel(), b2])


def random_deliveries(seeds: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Deliveries of a random policy (uniform actions within the limits, drawn every step)."""
    batch = WorldBatch(make_scenario(), len(seeds))
    low, high = batch.spaces.action_low, batch.spaces.action_high
    shape = (len(seeds), batch.n_agents, len(low))
    return batch.episodes(seeds, lambda obs: rng.uniform(low, high, size=shape))[1]


def policy_deliveries(theta: np.ndarray, seeds: np.ndarray) -> np.ndarray:
    """Deliveries of the policy with parameters ``theta`` (size,) in worlds of ``seeds``."""
    batch = WorldBatch(make_scenario(), len(seeds))
    policy = Policy(batch)
    weights = policy.unpack(np.repeat(theta[None], len(seeds), axis=0))
    return batch.episodes(seeds, lambda obs: policy.act(weights, obs))[1]


def baseline_deliveries(algorithm: str, seeds: np.ndarray) -> np.ndarray:
    """Deliveries of a scripted algorithm (``forage run``) in the worlds of ``seeds``: the same
    layouts and starts as the environment's ``reset(seed=...)``."""
    scenario = make_scenario().replace({"algorithm": algorithm, "recording.rate": 0.0})
    runs = [simulate(scenario, seed=int(seed)) for seed in seeds]
    return np.array([run.metrics["delivered"] for run in runs])


def train(
    generations: int = 60,
    pairs: int = 16,
    sigma: float = 0.1,
    learning_rate: float = 0.05,
    seed: int = 0,
    log=print,
) -> tuple[np.ndarray, list[dict]]:
    """Evolution strategies: each generation evaluates 2 * ``pairs`` perturbations of the
    parameters (antithetic pairs) in one batch of worlds sharing one seed (common random numbers),
    and moves the parameters along the rank-weighted perturbations with Adam. Returns the final
    parameters and the learning curve: per generation, the mean training fitness and deliveries
    of the population and the deliveries of the current parameters on that generation's world."""
    rng = np.random.default_rng(seed)
    population = 2 * pairs
    batch = WorldBatch(make_scenario(), population + 1, SHAPING)
    policy = Policy(batch)
    theta = policy.initial(rng)
    m = np.zeros_like(theta)
    v = np.zeros_like(theta)
    curve = []
    for generation in range(generations):
        started = time.perf_counter()
        noise = rng.standard_normal((pairs, policy.size))
        candidates = np.concatenate([theta + sigma * noise, theta - sigma * noise, theta[None]])
        weights = policy.unpack(candidates)
        world_seed = int(rng.integers(2**31))
        seeds = np.full(population + 1, world_seed)
        fitness, delivered = batch.episodes(seeds, partial(policy.act, weights))
        ranks = rankdata(fitness[:population]) / population - 0.5  # ties share their rank
        gradient = (ranks[:pairs] - ranks[pairs:]) @ noise / (population * sigma)
        m = 0.9 * m + 0.1 * gradient
        v = 0.999 * v + 0.001 * gradient**2
        step = learning_rate * (m / (1 - 0.9 ** (generation + 1)))
        theta = theta + step / (np.sqrt(v / (1 - 0.999 ** (generation + 1))) + 1e-8)
        entry = {
            "generation": generation,
            "fitness": float(fitness[:population].mean()),
            "population_delivered": float(delivered[:population].mean()),
            "delivered": int(delivered[population]),
            "seconds": time.perf_counter() - started,
        }
        curve.append(entry)
        log(
            f"generation {generation:3d}: population delivers {entry['population_delivered']:.2f}, "
            f"fitness {entry['fitness']:.2f} ({entry['seconds']:.2f} s)"
        )
    return theta, curve


def plot_curve(curve: list[dict], random_mean: float, trained_mean: float, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    generations = [c["generation"] for c in curve]
    delivered = np.array([c["population_delivered"] for c in curve])
    smooth = np.convolve(delivered, np.ones(5) / 5, mode="valid")
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    ax.plot(generations, delivered, color="0.75", label="population mean, per generation")
    ax.plot(generations[4:], smooth, color="C0", label="same, 5-generation mean")
    ax.axhline(random_mean, color="C3", linestyle="--", label=f"random policy ({random_mean:.2f})")
    ax.axhline(
        trained_mean,
        color="C2",
        linestyle=":",
        label=f"trained, held-out seeds ({trained_mean:.2f})",
    )
    ax.set_xlabel("generation (33 episodes each)")
    ax.set_ylabel("targets delivered per episode")
    ax.set_title("ES on a tiny MLP: 3 robots, 40 targets, 6 m, 120 s")
    ax.legend(fontsize=8, loc="lower right", bbox_to_anchor=(1.0, 0.06))
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--generations", type=int, default=60)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--evaluate", type=int, default=32, help="held-out seeds to compare on")
    parser.add_argument("--figure", type=Path, help="write the learning curve here (PNG)")
    parser.add_argument("--json", type=Path, help="write the curve and the comparison here")
    parser.add_argument(
        "--baselines", action="store_true", help="compare with DDSA, MMDF and CPFA on the seeds"
    )
    args = parser.parse_args()
    started = time.perf_counter()
    theta, curve = train(args.generations, seed=args.seed)
    held_out = np.arange(10_000, 10_000 + args.evaluate)
    trained = policy_deliveries(theta, held_out)
    random = random_deliveries(held_out, np.random.default_rng(args.seed))
    print(
        f"held-out seeds: trained policy delivers {trained.mean():.2f} per episode, "
        f"random policy {random.mean():.2f} ({time.perf_counter() - started:.0f} s in all)"
    )
    comparison = {"trained": trained.tolist(), "random": random.tolist()}
    if args.baselines:
        for algorithm in ("ddsa", "mmdf", "cpfa"):
            comparison[algorithm] = baseline_deliveries(algorithm, held_out).tolist()
            print(f"{algorithm}: {np.mean(comparison[algorithm]):.2f} per episode")
    if args.figure:
        plot_curve(curve, float(random.mean()), float(trained.mean()), args.figure)
    if args.json:
        args.json.write_text(
            json.dumps(
                {"curve": curve, **comparison, "seconds": time.perf_counter() - started},
                indent=1,
            )
        )


if __name__ == "__main__":
    main()
