"""The policy's robots as an algorithm of the contract's ``decide(o, i)``: their intent is the
action Python wrote for them (``env.controlled``, which routes each robot to this or to the
scenario's algorithm).

An action is (v, omega[, grip]): the robot drives at v m/s turning at omega rad/s (the engine clips
both to the platform's limits); its gripper takes a target in reach (automatic, or when grip >
0.5) and opens over a nest (automatic) or when grip < -0.5 (explicit). Its mode says whether it
carries.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..engine.intents import RELEASE, RELEASE_OVER_NEST, TAKE, drive, grip
from ..engine.jit import jit

USES_BUS = False

POLICY = 0  # not carrying
POLICY_CARRYING = 1
GRIP_THRESHOLD = 0.5  # |grip| beyond which an explicit grip takes (> 0) or releases (< 0)


class Actions(NamedTuple):
    """What the policy's robots share: the actions for the next step."""

    actions: np.ndarray  # (N, 3) float64: v (m/s), omega (rad/s), grip (explicit pick-up only)


@jit
def decide(o, i):
    action = o.shared.actions[o.me.robot]
    i.mode = POLICY_CARRYING if o.me.n_carried > 0 else POLICY
    if not o.params.explicit:
        grip(i, TAKE | RELEASE_OVER_NEST)
    elif action[2] > GRIP_THRESHOLD:
        grip(i, TAKE)
    elif action[2] < -GRIP_THRESHOLD:
        grip(i, RELEASE)
    drive(i, action[0], action[1])
