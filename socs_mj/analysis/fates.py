"""Where a run's particles ended: what to work on when a run delivers little.

Every particle falls in exactly one class at the end of a run:

* `delivered`: inside the goal;
* `lost_after_collection`: collected (a cage carried it 1 m) but not delivered: the
  cage let it go, or the run ended before it was in;
* `left_at_walls`: never collected and within WALL_BAND of an arena wall or an
  obstacle (in 3D also of the seabed or the surface): a flock drives fleeing
  particles ahead of it until something stops them, and the arc cannot get behind
  them there;
* `left_in_open`: never collected, out in the open.

Measured on the true geometry, as an observer would, not on the flock's map.
"""

from __future__ import annotations

import numpy as np

from socs_mj.core.geometry import distance_to_polygon
from socs_mj.env.rollout import RunResult

WALL_BAND = 0.5  # m: particles settle 0.3 m off a wall (the swarm's wall margin)
FATES = ("delivered", "lost_after_collection", "left_at_walls", "left_in_open")


def distance_to_walls(result: RunResult, points: np.ndarray) -> np.ndarray:
    """Each point's distance to the nearest arena wall, obstacle (rock) or, in 3D, the
    seabed or the surface."""
    size = np.asarray(result.scenario.arena.size, dtype=float)
    nearest = np.minimum(points, size - points).min(axis=1)
    for obstacle in result.scenario.obstacles:
        gap = distance_to_polygon(points[:, :2], obstacle.polygon)
        if obstacle.z is not None:  # a rock: beside it, or above its top
            gap = np.maximum(gap, points[:, 2] - obstacle.z[1])
        nearest = np.minimum(nearest, gap)
    return nearest


def particle_fates(result: RunResult) -> dict[str, int]:
    """The count of particles in each class of FATES (module docstring)."""
    end = np.asarray(result.particles_end, dtype=float)
    delivered = result.metrics.in_goal(end)
    collected = result.metrics.ever_collected & ~delivered
    left = ~delivered & ~collected
    at_walls = left & (distance_to_walls(result, end) < WALL_BAND)
    counts = (delivered, collected, at_walls, left & ~at_walls)
    return {fate: int(mask.sum()) for fate, mask in zip(FATES, counts, strict=True)}
