"""Recording inside the loop (compiled): the target event log and trajectory samples."""

from __future__ import annotations

from .codes import SIDE_STEPPING
from .jit import jit


@jit
def log_event(c, events, step, target, kind, robot):
    """Append (step, target, EV_* kind, robot) to the event log. The caller guarantees space."""
    e = events[c.events]
    e.step = step
    e.target = target
    e.kind = kind
    e.robot = robot
    c.events += 1


@jit
def sample_trajectories(c, trajectory, robots):
    """Store every robot's true and believed pose, mode, role, load and timed action (plus
    SIDE_STEPPING while it avoids an obstacle) as the next trajectory sample."""
    s = c.samples
    if s >= trajectory.shape[0]:
        return
    for r in range(robots.shape[0]):
        rob = robots[r]
        sample = trajectory[s, r]
        sample.x = rob.x
        sample.y = rob.y
        sample.theta = rob.theta
        sample.est_x = rob.est_x
        sample.est_y = rob.est_y
        sample.mode = rob.mode
        sample.role = rob.role
        sample.carried = rob.n_carried
        sample.action = rob.action + (SIDE_STEPPING if rob.avoiding else 0)
    c.samples = s + 1
