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

COARSE = 0.3
SQUEEZE_LEVELS = 5  # clearances tried between the flock's own and the least
LOOKAHEAD = 40  # cells followed down the wavefront when picking a waypoint


class Navigator:
    """Waypoints toward a goal around the obstacles the flock has mapped."""

    def __init__(self, shared_map: SharedMap, cell: float = COARSE):
        self.map = shared_map
        self.factor = max(int(round(cell / shared_map.cell)), 1)
        self.cell = shared_map.cell * self.factor
        self.shape = tuple(int(np.ceil(s / self.factor)) for s in shared_map.shape)
        rows, cols, weights = _grid_edges(self.shape, self.cell)
        size = self.shape[0] * self.shape[1]
        graph = coo_matrix((weights, (rows, cols)), shape=(size, size)).tocsr()
        graph.sort_indices()
        self._graph = (graph, graph.data.copy())
        self._edge_ends = (np.repeat(np.arange(size), np.diff(graph.indptr)), graph.indices)
        self._grids: dict = {}  # clearance -> (map state, blocked grid, grid version)
        self._versions = 0
        self.blocked_version = 0
        self._nearest: dict = {}  # grid version -> nearest open cell indices
        self._distances: dict = {}  # (goal cell, grid version) -> wavefront
        self._keep_out: tuple = ()
        self._clearance_key = -1
        self._coarse_clearance = None
        self._keep_out_cells = np.zeros(self.shape, dtype=bool)
        self._blocked = np.zeros(self.shape, dtype=bool)

    def set_keep_out(self, discs: tuple[tuple[tuple[float, float], float], ...]) -> None:
        """Discs (centre, radius) the flock's centre must not enter, on top of obstacles.

        The flock uses it to stay out of the goal region while exploring: entering
        it ends the run.
        """
        if discs != self._keep_out:
            self._keep_out = discs
            self._keep_out_cells = self._keep_out_mask()

    def blocked(self, inflation: float) -> np.ndarray:
        """Coarse cells within `inflation` of a mapped obstacle, or in a keep-out disc.

        `blocked_version` only changes when the coarse grid does, so the wavefront
        survives new hits on obstacles the planner already knew.
        """
        key = round(inflation, 2)
        entry = self._grids.get(key)
        if entry is None or entry[0] != (self.map.version, self._keep_out):
            coarse, clearance = self._clearance()
            blocked = coarse | (clearance < inflation) | self._keep_out_cells
            if entry is None or not np.array_equal(blocked, entry[1]):
                self._versions += 1
                entry = ((self.map.version, self._keep_out), blocked, self._versions)
            else:
                entry = ((self.map.version, self._keep_out), entry[1], entry[2])
            self._grids[key] = entry
        _, self._blocked, self.blocked_version = entry
        return self._blocked

    def _clearance(self) -> tuple[np.ndarray, np.ndarray]:
        """Coarse obstacle cells and every cell's distance to them, per map version."""
        if self._clearance_key != self.map.version:
            coarse = coarsen(self.map.obstacle, self.factor, self.shape)
            self._coarse_clearance = coarse, ndimage.distance_transform_edt(~coarse) * self.cell
            self._clearance_key = self.map.version
        return self._coarse_clearance

    def squeeze(self, start: np.ndarray, goal: np.ndarray, wanted: float, least: float) -> float:
        """The largest clearance, from `wanted` down to `least`, that still links start to goal.

        A flock too wide for the only way to its goal plans with less clearance and
        lets its robots' obstacle repulsion bend the arc through the gap.
        """
        coarse, clearance = self._clearance()
        start_cell, goal_cell = self._cell(start), self._cell(goal)
        for inflation in np.linspace(wanted, least, SQUEEZE_LEVELS):
            open_cells = ~(coarse | (clearance < inflation) | self._keep_out_cells)
            labels, _ = ndimage.label(open_cells)
            a, b = _nearest_label(labels, start_cell), _nearest_label(labels, goal_cell)
            if a and a == b:
                return float(inflation)
        return float(least)

    def _keep_out_mask(self) -> np.ndarray:
        mask = np.zeros(self.shape, dtype=bool)
        if self._keep_out:
            centres = self._centre(np.indices(self.shape).transpose(1, 2, 0))
            for centre, radius in self._keep_out:
                mask |= np.linalg.norm(centres - np.asarray(centre), axis=-1) < radius
        return mask

    def visible(self, start: np.ndarray, goal: np.ndarray, inflation: float) -> bool:
        """True when the flock's centre can go straight from start to goal."""
        blocked = self.blocked(inflation)
        return not blocked[self._cell(start)] and self._visible(start, goal, blocked)

    def waypoint(self, start: np.ndarray, goal: np.ndarray, inflation: float) -> np.ndarray:
        """Where the flock's attraction should point to reach `goal` from `start`.

        A start inside the inflated margin (the flock squeezed next to an obstacle)
        first heads for the nearest open cell; a goal inside it is planned to its
        nearest open cell.
        """
        blocked = self.blocked(inflation)
        start_cell = self._cell(start)
        if blocked[start_cell]:
            return self._centre(self._nearest_open(start_cell))
        if self._visible(start, goal, blocked):
            return np.asarray(goal, dtype=float)
        distance = self._wavefront(goal, blocked)
        cell = start_cell
        if not np.isfinite(distance[cell]):
            return np.asarray(goal, dtype=float)
        best = self._first_step(start, cell, distance, blocked)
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
        cell = self._nearest_open(self._cell(start))
        detour = float(np.linalg.norm(self._centre(cell) - start))
        return detour + float(self._wavefront(goal, blocked)[cell])

    def travel(self, start: np.ndarray, points: np.ndarray, inflation: float) -> np.ndarray:
        """Geodesic distance from `start` to each of `points` around mapped obstacles.

        Points cut off from the start get inf. One wavefront serves them all.
        """
        blocked = self.blocked(inflation)
        field = self._wavefront(start, blocked)
        ix, iy = self._cells(np.asarray(points, dtype=float))
        detour = np.linalg.norm(self._centre(self._nearest_open(self._cell(start))) - start)
        return field[ix, iy] + detour

    def reachable(self, start: np.ndarray, inflation: float) -> np.ndarray:
        """Coarse cells connected to `start` (or its nearest open cell) through open cells."""
        free = ~self.blocked(inflation)
        labels, _ = ndimage.label(free)
        label = labels[self._nearest_open(self._cell(start))]
        return labels == label if label else np.zeros(self.shape, dtype=bool)

    def open_point(self, point: np.ndarray, inflation: float) -> np.ndarray:
        """`point` itself if the flock's centre may stand there, else the nearest open cell."""
        blocked = self.blocked(inflation)
        cell = self._cell(point)
        return (
            np.asarray(point, dtype=float)
            if not blocked[cell]
            else self._centre(self._nearest_open(cell))
        )

    def _nearest_open(self, cell: tuple[int, int]) -> tuple[int, int]:
        """The open coarse cell nearest to `cell` (itself when open)."""
        if not self._blocked[cell]:
            return cell
        nearest = self._nearest.get(self.blocked_version)
        if nearest is None:
            nearest = ndimage.distance_transform_edt(
                self._blocked, return_distances=False, return_indices=True
            )
            _remember(self._nearest, self.blocked_version, nearest)
        return int(nearest[0][cell]), int(nearest[1][cell])

    def _wavefront(self, goal, blocked) -> np.ndarray:
        """Geodesic distance of every coarse cell to the goal's (nearest open) cell, cached."""
        goal_cell = self._nearest_open(self._cell(goal))
        key = (goal_cell, self.blocked_version)
        distance = self._distances.get(key)
        if distance is None:
            graph, base = self._graph
            open_cells = ~blocked.ravel()
            rows, cols = self._edge_ends
            graph.data = np.where(open_cells[rows] & open_cells[cols], base, np.inf)
            source = np.ravel_multi_index(goal_cell, self.shape)
            distance = dijkstra(graph, indices=source).reshape(self.shape)
            _remember(self._distances, key, distance)
        return distance

    def _first_step(self, start, cell, distance, blocked) -> np.ndarray:
        """The lowest downhill neighbour `start` sees, or its own cell's centre."""
        x, y = cell
        downhill = sorted(
            (distance[nx, ny], (nx, ny))
            for nx in (x - 1, x, x + 1)
            for ny in (y - 1, y, y + 1)
            if 0 <= nx < self.shape[0]
            and 0 <= ny < self.shape[1]
            and distance[nx, ny] < distance[cell]
        )
        for _, neighbour in downhill:
            centre = self._centre(neighbour)
            if self._visible(start, centre, blocked):
                return centre
        return self._centre(cell)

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
        """True when the segment a-b touches no blocked cell.

        Samples at most half a cell apart move at most one cell per axis, so also
        testing the two cells beside each diagonal move covers every cell the
        segment passes (a supercover line): no corner of a blocked cell is cut.
        """
        steps = int(np.ceil(np.linalg.norm(np.asarray(b) - a) / (0.5 * self.cell))) + 1
        t = np.linspace(0.0, 1.0, steps)
        ix, iy = self._cells(a[None, :] + t[:, None] * (np.asarray(b) - a)[None, :])
        return not (
            blocked[ix[1:], iy[1:]].any()
            or blocked[ix[1:], iy[:-1]].any()
            or blocked[ix[:-1], iy[1:]].any()
        )

    def _cells(self, points: np.ndarray):
        idx = (np.maximum(points, 0.0) / self.cell).astype(int)
        return np.minimum(idx[..., 0], self.shape[0] - 1), np.minimum(
            idx[..., 1], self.shape[1] - 1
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
    blocks = padded.reshape(shape[0], factor, shape[1], factor)
    if fraction == 0.0:
        return blocks.any(axis=(1, 3))
    return np.count_nonzero(blocks, axis=(1, 3)) > fraction * factor * factor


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


def _nearest_label(labels: np.ndarray, cell: tuple[int, int]) -> int:
    """Label of the open region at `cell`, or of the open cell nearest to it (0: none)."""
    if labels[cell]:
        return int(labels[cell])
    open_cells = np.argwhere(labels > 0)
    if len(open_cells) == 0:
        return 0
    nearest = open_cells[np.argmin(((open_cells - np.asarray(cell)) ** 2).sum(axis=1))]
    return int(labels[tuple(nearest)])


def _remember(cache: dict, key, value, size: int = 4) -> None:
    """Keep `value` under `key`, dropping the oldest entries beyond `size`."""
    cache[key] = value
    while len(cache) > size:
        del cache[next(iter(cache))]
