"""Random numbers inside compiled code, identical with and without the JIT.

Two generators, both seeded from the run's ``numpy.random.SeedSequence`` and never from global state:

* **streams**: xoshiro256** states (``(4,) uint64``, one per robot: its ``rng`` field), advanced in
  place. A robot's draws depend only on its own history, not on the other robots.
* **hash draws**: a stateless counter-based uniform from (key, a, b) with the splitmix64 finaliser,
  for decisions that must not depend on evaluation order (is message m lost for receiver r?).

Plain Python needs ``numpy.errstate(over="ignore")`` around these (uint64 arithmetic wraps by design);
the engine's driver sets it.
"""

from __future__ import annotations

import math

import numpy as np

from .jit import jit

_U11 = np.uint64(11)
_U17 = np.uint64(17)
_U45 = np.uint64(45)
_U7 = np.uint64(7)
_U64 = np.uint64(64)
_U30 = np.uint64(30)
_U27 = np.uint64(27)
_U31 = np.uint64(31)
_MUL5 = np.uint64(5)
_MUL9 = np.uint64(9)
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_KEY_B = np.uint64(0xD6E8FEB86659FD93)
_TO_UNIT = 1.0 / 9007199254740992.0  # 2**-53


def seed_streams(seed_sequence: np.random.SeedSequence, n_streams: int) -> np.ndarray:
    """Fresh xoshiro256** states, ``(n_streams, 4) uint64``, none all-zero."""
    state = seed_sequence.generate_state(4 * max(n_streams, 1), dtype=np.uint64).reshape(-1, 4)
    state[np.all(state == 0, axis=1), 0] = 1
    return state[:n_streams].copy()


@jit
def _rotl(x, k):
    return (x << k) | (x >> (_U64 - k))


@jit
def next_u64(s):
    """Advance the xoshiro256** state ``s`` ((4,) uint64) and return its next 64-bit output."""
    result = _rotl(s[1] * _MUL5, _U7) * _MUL9
    t = s[1] << _U17
    s[2] ^= s[0]
    s[3] ^= s[1]
    s[1] ^= s[2]
    s[0] ^= s[3]
    s[2] ^= t
    s[3] = _rotl(s[3], _U45)
    return result


@jit
def uniform(s):
    """A float in [0, 1) from the stream ``s``."""
    return float(next_u64(s) >> _U11) * _TO_UNIT


@jit
def normal_pair(s):
    """Two independent standard normal draws from the stream ``s`` (Box-Muller)."""
    radius = math.sqrt(-2.0 * math.log(1.0 - uniform(s)))  # 1 - u is in (0, 1]
    angle = 2.0 * math.pi * uniform(s)
    return radius * math.cos(angle), radius * math.sin(angle)


@jit
def _mix(z):
    z = (z ^ (z >> _U30)) * _MIX1
    z = (z ^ (z >> _U27)) * _MIX2
    return z ^ (z >> _U31)


@jit
def hash_uniform(key, a, b):
    """A float in [0, 1) that depends only on (key, a, b): the same whatever else has been drawn."""
    z = _mix(np.uint64(key) ^ (np.uint64(a + 1) * _GOLDEN))
    z = _mix(z ^ (np.uint64(b + 1) * _KEY_B))
    return float(z >> _U11) * _TO_UNIT
