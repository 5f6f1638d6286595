"""Reachability: where a disc (a ball in 3D) of a given radius can go from the depot.

The arena is rasterised into square cells of side h = radius / 2. A cell is free when
its centre lies at least `radius - h/2` from every obstacle and wall (exact polygon
distances, computed only near each obstacle), and the free cells are flood-filled,
8-connected, from the free cells inside the depot's box. A straight gap at least
2 * radius wide therefore always passes (the band of centres within h/2 of its midline
is an 8-connected chain), and one narrower than about 1.3 * radius never does. The
cell grows past radius / 2 only in arenas of over MAX_CELLS cells a layer (a 40 m
arena at radius 0.15 is 0.3 M cells), where the test loosens.

3D is the planar footprint at each obstacle's z extent: z is cut into layers at the
levels where a ball's centre starts or stops meeting an obstacle's prism (z0 - radius,
z1 + radius), and the surface and seabed (radius, Z - radius); each layer is a planar
grid of the prisms its z range meets, and the ball moves up or down between
neighbouring layers where both are free. Treating the prism inflated by the radius as
a box (not rounded at its top edges) errs on the side of refusing a passage skimming
a rock's rim by less than a radius.

The loader refuses (check_reachable) a goal that overlaps the depot's box and a goal
no single robot can reach from the depot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from socs_mj.config.reader import fmt
from socs_mj.config.schema import Obstacle, Scenario, ScenarioError
from socs_mj.core import geometry

CELLS_PER_RADIUS = 2
MAX_CELLS = 4_000_000  # per layer; beyond this the cell grows with the arena
_EIGHT_IN_PLANE = np.zeros((3, 3, 3), dtype=bool)
_EIGHT_IN_PLANE[1] = True
_EIGHT_IN_PLANE[0, 1, 1] = _EIGHT_IN_PLANE[2, 1, 1] = True  # straight up and down


@dataclass(frozen=True, eq=False)
class ReachMap:
    """Free and reachable cells for one radius, as (layers, ny, nx) boolean grids.

    Cell (k, j, i) has its centre at ((i + 0.5) h, (j + 0.5) h) and spans the z range
    `layers[k]` (a single level when both ends are equal; (0, 0) in 2D).
    """

    radius: float
    cell: float
    layers: tuple[tuple[float, float], ...]
    free: np.ndarray
    reachable: np.ndarray

    def touches(self, points: np.ndarray, distance: float) -> np.ndarray:
        """Which points (M, dims) have a reachable cell centre within `distance` of them.

        Half a cell's diagonal is added, so a point between cell centres is not missed.
        """
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        limit = distance + self.cell / math.sqrt(2)
        return np.array([self._near(p, limit) for p in pts], dtype=bool)

    def _near(self, point: np.ndarray, limit: float) -> bool:
        """Whether a reachable cell centre lies within `limit` of the point (z ranges in 3D)."""
        ny, nx = self.reachable.shape[1:]
        lo = np.maximum(np.floor((point[:2] - limit) / self.cell).astype(int), 0)
        hi = np.minimum(np.ceil((point[:2] + limit) / self.cell).astype(int), (nx, ny))
        xs = (np.arange(lo[0], hi[0]) + 0.5) * self.cell - point[0]
        ys = (np.arange(lo[1], hi[1]) + 0.5) * self.cell - point[1]
        planar2 = ys[:, None] ** 2 + xs[None, :] ** 2
        z = point[2] if len(point) == 3 else 0.0
        for k, (z_lo, z_hi) in enumerate(self.layers):
            dz = max(0.0, z_lo - z, z - z_hi)
            window = self.reachable[k, lo[1] : hi[1], lo[0] : hi[0]]
            if (window & (planar2 + dz**2 <= limit**2)).any():
                return True
        return False


def _cell_size(scenario: Scenario, radius: float) -> float:
    """radius / CELLS_PER_RADIUS, unless that makes a layer larger than MAX_CELLS."""
    width, height = scenario.arena.size[:2]
    return max(radius / CELLS_PER_RADIUS, math.sqrt(width * height / MAX_CELLS))


def _obstacle_block(obstacle: Obstacle, cell: float, clear: float, shape) -> tuple:
    """(rows, cols, mask): the cells of the obstacle's window closer than `clear` to it."""
    xmin, ymin, xmax, ymax = geometry.polygon_bounds(obstacle.polygon)
    ny, nx = shape
    i0, i1 = max(0, math.floor((xmin - clear) / cell)), min(nx, math.ceil((xmax + clear) / cell))
    j0, j1 = max(0, math.floor((ymin - clear) / cell)), min(ny, math.ceil((ymax + clear) / cell))
    xs, ys = (np.arange(i0, i1) + 0.5) * cell, (np.arange(j0, j1) + 0.5) * cell
    centres = np.stack(np.meshgrid(xs, ys, indexing="xy"), axis=-1)
    mask = geometry.signed_distance_to_polygon(centres, obstacle.polygon) < clear
    return slice(j0, j1), slice(i0, i1), mask


def _walls(scenario: Scenario, cell: float, clear: float, shape) -> np.ndarray:
    """Cells whose centre is closer than `clear` to a wall."""
    ny, nx = shape
    width, height = scenario.arena.size[:2]
    xs, ys = (np.arange(nx) + 0.5) * cell, (np.arange(ny) + 0.5) * cell
    bad_x = (xs < clear) | (xs > width - clear)
    bad_y = (ys < clear) | (ys > height - clear)
    return bad_y[:, None] | bad_x[None, :]


def _layers(scenario: Scenario, radius: float) -> list[tuple[float, float, frozenset[int]]]:
    """z ranges with the obstacles each meets, consecutive equal sets merged; 2D: one layer."""
    if scenario.dims == 2:
        return [(0.0, 0.0, frozenset(range(len(scenario.obstacles))))]
    top = scenario.arena.size[2] - radius
    if top < radius:
        return []
    levels = {radius, top}
    for o in scenario.obstacles:
        levels |= {v for v in (o.z[0] - radius, o.z[1] + radius) if radius < v < top}
    levels = sorted(levels)
    spans = [(v, v) for v in levels] + list(zip(levels, levels[1:], strict=False))
    layers: list[tuple[float, float, frozenset[int]]] = []
    for lo, hi in sorted(spans):
        meets = frozenset(
            k
            for k, o in enumerate(scenario.obstacles)
            if o.z[0] - radius < hi and lo < o.z[1] + radius
        )
        if layers and layers[-1][2] == meets:
            layers[-1] = (layers[-1][0], hi, meets)
        else:
            layers.append((lo, hi, meets))
    return layers


def _depot_cells(scenario: Scenario, cell: float, layers, shape) -> np.ndarray:
    """Cells whose centre lies in the depot's box (and whose z range meets it, in 3D)."""
    ny, nx = shape
    lo = np.subtract(scenario.depot.center, np.divide(scenario.depot.size, 2))
    hi = np.add(scenario.depot.center, np.divide(scenario.depot.size, 2))
    xs, ys = (np.arange(nx) + 0.5) * cell, (np.arange(ny) + 0.5) * cell
    plane = ((ys >= lo[1]) & (ys <= hi[1]))[:, None] & ((xs >= lo[0]) & (xs <= hi[0]))[None, :]
    if scenario.dims == 2:
        return plane[None]
    in_z = np.array([z0 <= hi[2] and lo[2] <= z1 for z0, z1, _ in layers], dtype=bool)
    return in_z[:, None, None] & plane[None]


def reach_map(scenario: Scenario, radius: float) -> ReachMap:
    """Where a disc (ball) of `radius` can be, and which of those it can reach from the depot."""
    from scipy import ndimage  # here, so that `socs --help` does not wait for it

    cell = _cell_size(scenario, radius)
    clear = max(radius - cell / 2, 0.0)
    shape = tuple(max(1, math.ceil(s / cell)) for s in scenario.arena.size[1::-1])
    walls = _walls(scenario, cell, clear, shape)
    layers = _layers(scenario, radius)
    blocks = [_obstacle_block(o, cell, clear, shape) for o in scenario.obstacles]
    free = np.zeros((len(layers), *shape), dtype=bool)
    for k, (_, _, meets) in enumerate(layers):
        blocked = walls.copy()
        for rows, cols, mask in (blocks[m] for m in meets):
            blocked[rows, cols] |= mask
        free[k] = ~blocked
    labels, _ = ndimage.label(free, structure=_EIGHT_IN_PLANE)
    seeds = np.unique(labels[free & _depot_cells(scenario, cell, layers, shape)])
    reachable = np.isin(labels, seeds[seeds > 0])
    spans = tuple((lo, hi) for lo, hi, _ in layers)
    return ReachMap(radius=radius, cell=cell, layers=spans, free=free, reachable=reachable)


def reachable_cells(scenario: Scenario, radius: float) -> np.ndarray:
    """(layers, ny, nx) cells a disc (ball) of `radius` reaches from the depot; see ReachMap."""
    return reach_map(scenario, radius).reachable


def goal_reachable(scenario: Scenario, radius: float) -> bool:
    """Whether a disc (ball) of `radius` can bring its centre into the goal region."""
    goal = scenario.goal
    return bool(reach_map(scenario, radius).touches(np.asarray(goal.center), goal.radius)[0])


def reachable_points(scenario: Scenario, points: np.ndarray, radius: float) -> np.ndarray:
    """Which points (M, dims) a disc (ball) of `radius` from the depot can touch."""
    return reach_map(scenario, radius).touches(points, radius)


def unreachable_particles(scenario: Scenario, positions: np.ndarray) -> np.ndarray:
    """Which particle positions (M, dims) no robot can touch: none can ever collect them."""
    return ~reachable_points(scenario, positions, scenario.robots.radius)


def _goal_meets_depot(scenario: Scenario) -> bool:
    """Whether the goal's disc (ball) overlaps the depot's box; touching is allowed."""
    centre = np.asarray(scenario.goal.center)
    half = np.divide(scenario.depot.size, 2)
    nearest = np.clip(
        centre, np.subtract(scenario.depot.center, half), scenario.depot.center + half
    )
    return float(np.linalg.norm(centre - nearest)) < scenario.goal.radius


def check_reachable(scenario: Scenario) -> None:
    """Refuse a scenario no run could finish: a goal on the depot, or out of a robot's reach."""
    source, goal, radius = scenario.source, scenario.goal, scenario.robots.radius
    if _goal_meets_depot(scenario):
        lo = np.subtract(scenario.depot.center, np.divide(scenario.depot.size, 2))
        hi = np.add(scenario.depot.center, np.divide(scenario.depot.size, 2))
        reason = f"goal (radius {goal.radius:g}) overlaps the depot {fmt(lo)} to {fmt(hi)}"
        raise ScenarioError(source, "[goal] center", reason)
    rmap = reach_map(scenario, radius)
    if not rmap.reachable.any():
        reason = (
            f"no room in the depot for a robot of radius {radius:g} clear of the walls and "
            "obstacles (and, in 3D, of the seabed and the surface)"
        )
        raise ScenarioError(source, "[depot] center", reason)
    if not rmap.touches(np.asarray(goal.center), goal.radius)[0]:
        reason = (
            f"goal {fmt(goal.center)} cannot be reached from the depot by a robot of radius "
            f"{radius:g}: walls or obstacles close every way, or leave gaps narrower than "
            f"{2 * radius:g} m"
        )
        raise ScenarioError(source, "[goal] center", reason)
