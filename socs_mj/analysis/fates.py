"""Where a run's particles ended: what to work on when a run delivers little.

Every particle falls in exactly one class at the end of a run:

* `delivered`: inside the goal;
* `lost_after_collection`: collected (a cage carried it 1 m) but not delivered: the
  cage let it go, or the run ended before it was in;
* `left_at_walls`: never collected and within WALL_BAND of an arena wall or an
  obstacle (in 3D also of the seabed or the surface): the arc's centre keeps its
  radius and more from walls, so its cage reaches them only with its back to the
  wall, and a flock drives fleeing particles ahead of it until something stops them;
* `never_sensed`: never collected, out in the open, and never within R_part of a
  robot: the flock did not explore where they were;
* `sensed_not_collected`: never collected, out in the open, though the flock sensed
  them.

Measured on the true geometry, as an observer would, not on the flock's map. A run
that does not record what its flock sensed (a replayed log) cannot be told apart.
"""

from __future__ import annotations

import numpy as np

from socs_mj.core.geometry import distance_to_polygon
from socs_mj.env.rollout import RunResult

WALL_BAND = 1.0  # m: particles settle 0.3 m off a wall, clusters spread 0.4-1 m
FATES = (
    "delivered",
    "lost_after_collection",
    "left_at_walls",
    "never_sensed",
    "sensed_not_collected",
)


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
    """The count of particles in each class of FATES (module docstring); ValueError for
    a run that does not record what its flock sensed."""
    if result.particles_sensed is None:
        raise ValueError("the run does not record which particles its flock sensed")
    end = np.asarray(result.particles_end, dtype=float)
    delivered = result.metrics.in_goal(end)
    lost = result.metrics.ever_collected & ~delivered
    left = ~delivered & ~lost
    at_walls = left & (distance_to_walls(result, end) < WALL_BAND)
    in_open = left & ~at_walls
    sensed = np.asarray(result.particles_sensed, dtype=bool)
    counts = (delivered, lost, at_walls, in_open & ~sensed, in_open & sensed)
    return {fate: int(mask.sum()) for fate, mask in zip(FATES, counts, strict=True)}
