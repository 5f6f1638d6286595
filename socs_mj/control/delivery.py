"""Delivery: when the flock has unloaded in the goal, which ends the run.

The robots' mean entering the goal region is not yet a delivery: the flock meets the
goal mouth first, so the back half of its cage, and the particles in it, still lie
outside. Ending the run there left a fifth of what a flock collected on open floor
lying within 0.3 m of the goal's edge. So the flock holds on toward the goal's centre
until every particle it cages lies in the goal, or until it has had the time to
cross the goal at cruise speed (a cage wider than the goal never fits in it, and
time past T_max costs).
"""

from __future__ import annotations

import numpy as np

from socs_mj.config import Scenario


class Delivery:
    """Watches the flock in the goal, and says when its load is in."""

    def __init__(self, scenario: Scenario):
        goal = scenario.goal
        self.centre = np.asarray(goal.center, dtype=float)
        self.radius = goal.radius
        self.patience = 2.0 * goal.radius / scenario.flock.cruise_speed
        self.entered_at: float | None = None

    def unloaded(
        self, time_s: float, centre_in_goal: bool, caged: np.ndarray, particle_xy: np.ndarray
    ) -> bool:
        """Whether the run ends now: the flock's centre is in the goal, and so is every
        particle it cages (`caged`, a mask over `particle_xy`), or its patience is spent.
        Asked every control tick: the cage is looked at only once the centre is in."""
        if not centre_in_goal:
            self.entered_at = None
            return False
        if self.entered_at is None:
            self.entered_at = time_s
        offset = particle_xy[caged] - self.centre
        inside = (offset * offset).sum(axis=1) < self.radius**2
        return bool(inside.all()) or time_s - self.entered_at >= self.patience
