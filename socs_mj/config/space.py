"""Free-space tests shared by validation and the initial layout (socs_mj.sim.layout),
so a position a file may name is exactly one a sampled position may take."""

from __future__ import annotations

import math

import numpy as np

from socs_mj.config.schema import DEPOT_SPACING, Arena, Depot, Obstacle, Scenario
from socs_mj.core import geometry


def z_overlaps(obstacle: Obstacle, lo: float, hi: float) -> bool:
    """Whether the z interval [lo, hi] meets the obstacle's prism (always, in 2D)."""
    return obstacle.z is None or (lo < obstacle.z[1] and obstacle.z[0] < hi)


def inside_arena(points: np.ndarray, arena: Arena, margin: float = 0.0) -> np.ndarray:
    """Points (M, dims) at least `margin` inside every wall."""
    size = np.asarray(arena.size)
    return np.all((points >= margin) & (points <= size - margin), axis=1)


def hits_obstacle(points: np.ndarray, obstacle: Obstacle, margin: float) -> np.ndarray:
    """Points (M, dims) inside the obstacle or closer than `margin` to it (z extent in 3D)."""
    near = geometry.signed_distance_to_polygon(points[:, :2], obstacle.polygon) < margin
    if obstacle.z is not None:
        z = points[:, 2]
        near &= (z > obstacle.z[0] - margin) & (z < obstacle.z[1] + margin)
    return near


def _depot_axis_slots(size: float, radius: float) -> int:
    """Slots along one depot side of length `size`."""
    spacing = DEPOT_SPACING * radius
    return math.floor((size - 2 * radius) / spacing + 1e-9) + 1 if size >= 2 * radius else 0


def depot_capacity(depot: Depot, radius: float) -> int:
    """How many slots depot_grid has, counted without laying them out (a tiny radius
    would make billions)."""
    return math.prod(_depot_axis_slots(s, radius) for s in depot.size[:2])


def depot_grid(depot: Depot, radius: float) -> np.ndarray:
    """Every robot slot of the depot: a centred xy grid, spacing DEPOT_SPACING * radius."""
    spacing = DEPOT_SPACING * radius
    axes = []
    for c, s in zip(depot.center[:2], depot.size[:2], strict=True):
        n = _depot_axis_slots(s, radius)
        axes.append(c + spacing * (np.arange(n) - (n - 1) / 2))
    xs, ys = np.meshgrid(*axes, indexing="xy")
    slots = np.column_stack([xs.ravel(), ys.ravel()])
    if len(depot.center) == 3:
        slots = np.column_stack([slots, np.full(len(slots), depot.center[2])])
    return slots


def free_points(points: np.ndarray, scenario: Scenario) -> np.ndarray:
    """Points (M, dims) a particle may start at: off the walls and clear of every obstacle."""
    radius = scenario.particles.radius
    ok = inside_arena(points, scenario.arena, radius)
    for obstacle in scenario.obstacles:
        ok &= ~hits_obstacle(points, obstacle, radius)
    return ok
