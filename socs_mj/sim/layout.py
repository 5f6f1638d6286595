"""Where an episode starts: the robots' depot slots and the particles' initial layout."""

from __future__ import annotations

import numpy as np

from socs_mj.config import Cluster, Scenario, ScenarioError, depot_grid, free_points

MAX_ROUNDS = 200  # rounds of redraws before a cluster that cannot fit is refused


def depot_slots(scenario: Scenario) -> np.ndarray:
    """(robots.count, dims) start positions on the depot grid, frontmost first.

    The depot's front faces the arena centre, where the flock leaves to. The robots
    there leave first, so no robot of the flock has to pass one still waiting (a
    robot behind a parked one jams, and drags the flock's centre back into the depot).
    """
    grid = depot_grid(scenario.depot, scenario.robots.radius)
    centre = np.asarray(scenario.arena.size[:2]) / 2
    outward = centre - np.asarray(scenario.depot.center[:2])
    ahead = (grid[:, :2] - np.asarray(scenario.depot.center[:2])) @ outward
    order = np.lexsort((np.linalg.norm(grid[:, :2] - centre, axis=1), -np.round(ahead, 6)))
    return grid[order][: scenario.robots.count]


def _sample_cluster(scenario: Scenario, cluster: Cluster, k: int, rng) -> np.ndarray:
    """`cluster.count` free Gaussian samples; redraws are bounded so bad clusters fail loudly."""
    got = np.empty((0, scenario.dims))
    for _ in range(MAX_ROUNDS):
        need = cluster.count - len(got)
        if need == 0:
            return got
        draw = rng.normal(cluster.center, cluster.spread, size=(need, scenario.dims))
        got = np.concatenate([got, draw[free_points(draw, scenario)]])
    if len(got) < cluster.count:
        raise ScenarioError(
            scenario.source,
            f"[[particles.clusters]][{k}]",
            f"only {len(got)} of {cluster.count} particles landed in free space "
            f"after {MAX_ROUNDS} rounds of redraws; move the centre away from "
            "obstacles and walls or shrink spread",
        )
    return got


def sample_particles(scenario: Scenario, rng: np.random.Generator) -> np.ndarray:
    """(particles_total, dims) start positions: each cluster in order, then explicit points."""
    chunks = [
        _sample_cluster(scenario, c, k, rng) for k, c in enumerate(scenario.particles.clusters, 1)
    ]
    chunks.append(np.asarray(scenario.particles.points, dtype=float).reshape(-1, scenario.dims))
    return np.concatenate(chunks)
