"""Getting out of the potential field's traps with the shared map.

Attraction straight to the goal plus repulsion from the nearest obstacle stalls in
front of concave obstacles (the L-shape of paper_fig8, for instance). The flock
therefore aims its attraction at a waypoint rather than at the goal itself:

1. On a coarse copy of the shared map, known obstacle cells are inflated by the
   flock's half-width; unknown cells count as free (the flock is optimistic and
   re-plans when it learns more).
2. If the straight segment to the goal crosses no inflated cell, the waypoint is
   the goal: pure potential-field motion.
3. Otherwise a Dijkstra wavefront from the goal (8-connected grid, scipy's
   csgraph) gives every cell its geodesic distance to the goal, a navigation
   function with no local minima. The waypoint is the farthest point along its
   descent that the flock still sees in a straight line.

The wavefront is cached per goal and map version, so it runs only when the
flock meets new obstacles on its way.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from socs_mj.perception import SharedMap

COARSE = 0.25
LOOKAHEAD = 40  # cells followed down the wavefront when picking a waypoint


class Navigator:
    """Waypoints toward a goal around the obstacles the flock has mapped."""

    def __init__(self, shared_map: SharedMap, cell: float = COARSE):
        self.map = shared_map
        self.factor = max(int(round(cell / shared_map.cell)), 1)
        self.cell = shared_map.cell * self.factor
        self.shape = tuple(int(np.ceil(s / self.factor)) for s in shared_map.shape)
        self._edges = _grid_edges(self.shape, self.cell)
        self._key = None
        self._blocked_key = None
        self._blocked = np.zeros(self.shape, dtype=bool)
        self._distance = None

    def blocked(self, inflation: float) -> np.ndarray:
        """Coarse cells within `inflation` of a mapped obstacle."""
        key = (self.map.version, round(inflation, 2))
        if key != self._blocked_key:
            coarse = coarsen(self.map.obstacle, self.factor, self.shape)
            clearance = ndimage.distance_transform_edt(~coarse) * self.cell
            self._blocked = coarse | (clearance < inflation)
            self._blocked_key = key
        return self._blocked

    def waypoint(self, start: np.ndarray, goal: np.ndarray, inflation: float) -> np.ndarray:
        """Where the flock's attraction should point to reach `goal` from `start`."""
        blocked = self.blocked(inflation)
        if self._visible(start, goal, blocked):
            return np.asarray(goal, dtype=float)
        distance = self._wavefront(goal, blocked, inflation)
        cell = self._cell(start)
        if not np.isfinite(distance[cell]):
            return np.asarray(goal, dtype=float)
        best = self._centre(cell)
        for _ in range(LOOKAHEAD):
            cell = self._descend(cell, distance)
            if cell is None:
                break
            centre = self._centre(cell)
            if not self._visible(start, centre, blocked):
                break
            best = centre
        return best

    def path_length(self, start: np.ndarray, goal: np.ndarray, inflation: float) -> float:
        """Geodesic length from start to goal around mapped obstacles (inf if cut off)."""
        blocked = self.blocked(inflation)
        if self._visible(start, goal, blocked):
            return float(np.linalg.norm(np.asarray(goal) - start))
        return float(self._wavefront(goal, blocked, inflation)[self._cell(start)])

    def reachable(self, start: np.ndarray, inflation: float) -> np.ndarray:
        """Coarse cells connected to `start` through unblocked cells."""
        free = ~self.blocked(inflation)
        labels, _ = ndimage.label(free)
        label = labels[self._cell(start)]
        return labels == label if label else np.zeros(self.shape, dtype=bool)

    def _wavefront(self, goal, blocked, inflation) -> np.ndarray:
        key = (tuple(np.round(goal, 3)), self.map.version, round(inflation, 2))
        if key != self._key:
            rows, cols, weights = self._edges
            open_cells = ~blocked.ravel()
            keep = open_cells[rows] & open_cells[cols]
            size = blocked.size
            graph = coo_matrix((weights[keep], (rows[keep], cols[keep])), shape=(size, size))
            source = np.ravel_multi_index(self._cell(goal), self.shape)
            self._distance = dijkstra(graph.tocsr(), indices=source).reshape(self.shape)
            self._key = key
        return self._distance

    def _descend(self, cell, distance):
        x, y = cell
        best, best_value = None, distance[cell]
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                nx, ny = x + dx, y + dy
                if (
                    0 <= nx < self.shape[0]
                    and 0 <= ny < self.shape[1]
                    and distance[nx, ny] < best_value
                ):
                    best, best_value = (nx, ny), distance[nx, ny]
        return best

    def _visible(self, a: np.ndarray, b: np.ndarray, blocked: np.ndarray) -> bool:
        """True when the segment a-b crosses no blocked cell (ignoring a's own cell)."""
        steps = int(np.ceil(np.linalg.norm(np.asarray(b) - a) / (0.5 * self.cell))) + 1
        t = np.linspace(0.0, 1.0, steps)[1:]
        points = a[None, :] + t[:, None] * (np.asarray(b) - a)[None, :]
        ix, iy = self._cells(points)
        return not blocked[ix, iy].any()

    def _cells(self, points: np.ndarray):
        idx = np.floor(points / self.cell).astype(int)
        return (
            np.clip(idx[..., 0], 0, self.shape[0] - 1),
            np.clip(idx[..., 1], 0, self.shape[1] - 1),
        )

    def _cell(self, point) -> tuple[int, int]:
        ix, iy = self._cells(np.asarray(point, dtype=float)[None, :])
        return int(ix[0]), int(iy[0])

    def _centre(self, cell) -> np.ndarray:
        return (np.asarray(cell, dtype=float) + 0.5) * self.cell


def coarsen(
    fine: np.ndarray, factor: int, shape: tuple[int, int], fraction: float = 0.0
) -> np.ndarray:
    """Coarse cells in which more than `fraction` of the fine cells are set."""
    padded = np.zeros((shape[0] * factor, shape[1] * factor), dtype=bool)
    padded[: fine.shape[0], : fine.shape[1]] = fine
    return padded.reshape(shape[0], factor, shape[1], factor).mean(axis=(1, 3)) > fraction


def _grid_edges(shape: tuple[int, int], cell: float):
    """8-connected edges (both directions) of a grid, with their lengths in metres."""
    index = np.arange(shape[0] * shape[1]).reshape(shape)
    rows, cols, weights = [], [], []
    for dx, dy in ((1, 0), (0, 1), (1, 1), (1, -1)):
        a = index[max(0, -dx) : shape[0] - max(0, dx), max(0, -dy) : shape[1] - max(0, dy)]
        b = index[
            max(0, dx) : shape[0] + min(0, dx) or None, max(0, dy) : shape[1] + min(0, dy) or None
        ]
        a, b = a.ravel(), b.ravel()
        w = np.full(a.size, cell * np.hypot(dx, dy))
        rows += [a, b]
        cols += [b, a]
        weights += [w, w]
    return np.concatenate(rows), np.concatenate(cols), np.concatenate(weights)
