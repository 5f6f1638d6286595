"""Waypoints for the 3D net on the voxel map: the planar grid planner lifted to 3D.

It implements the Navigator Protocol (control.navigation.protocol) on a coarse copy
of the voxel map; a Clearance's `least` has no use here, as the squeeze cost below
plays its part:

1. A coarse voxel is an obstacle if any fine voxel in it is; its clearance is the
   Euclidean distance transform to the nearest one. The arena's box (seabed,
   surface, side walls) is known from the start, as a depth gauge and the scenario's
   extent give it; rocks are known only once the rangefinders have hit them.
2. A voxel is blocked when its clearance is below the flock's inflation or it lies
   in a keep-out ball (the ship's region while exploring). Blocked is costly, not
   forbidden: moving through it costs 1 + SQUEEZE_COST times its length, so a net
   that drifted into the margin flows out of it along the wavefront instead of
   jumping to the nearest open voxel and back. Only voxels closer than HARD_CLEARANCE
   to an obstacle (where a robot itself would touch it) are cut out of the graph.
3. If the straight segment to the goal crosses no blocked voxel, the waypoint is
   the goal. Otherwise a Dijkstra wavefront from the goal over the 26-connected
   voxels gives a navigation function; the waypoint is the farthest voxel along its
   descent still in sight, and at least its first step.

Blocked grids and wavefronts are cached, and recomputed only when the blocked voxels
change; inflations are rounded to INFLATION_STEP so the slowly breathing net does
not make a new grid every tick.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from numba import njit
from scipy import ndimage
from scipy.sparse import coo_matrix

from socs_mj.control.navigation import coarse
from socs_mj.control.navigation.coarse import CoarseObstacles
from socs_mj.control.navigation.protocol import CellGrid, Clearance, remember
from socs_mj.control.perception import SharedMap
from socs_mj.core.paths import Wavefront, csr_edges

VOXEL = 0.2  # m: fine voxel of the shared 3D map
COARSE = 0.6  # m: the planner's voxel
HARD_CLEARANCE = 0.5  # m: a robot and a margin; closer voxels are impassable
SQUEEZE_COST = 4.0  # extra cost per metre through blocked (too narrow) voxels
IMPASSABLE_COST = 1e6  # cost factor of impassable voxels: the graph keeps its shape
UNREACHABLE = 1e5  # m: travel costs beyond this mean "cut off"
INFLATION_STEP = 0.1  # m
LOOKAHEAD = 30  # voxels followed down the wavefront when picking a waypoint
SIGHT_EVERY = 3  # voxels between line-of-sight checks along the descent
REWEIGH_SHARE = 27  # a voxel's edges and its neighbours': past 1 in 27 voxels, weigh all
NEIGHBOURS = np.array([d for d in itertools.product((-1, 0, 1), repeat=3) if any(d)])


class VoxelMap(SharedMap):
    """The shared 3D map: obstacles and free space on fine voxels, the explored volume
    on the planner's coarse ones.

    Marking a ball of R_part around every robot on fine voxels costs more than the
    physics; the explorer only ever reads the explored volume coarsened anyway.
    """

    def __init__(self, size: tuple[float, ...], max_range: float, cell: float, coarse: float):
        super().__init__(size, max_range, cell)
        self.size = np.asarray(size, dtype=float)
        self.explored_volume = SharedMap(size, max_range, cell * max(round(coarse / cell), 1))
        self.explored = self.explored_volume.explored

    def mark_explored(self, centres: np.ndarray, radius: float) -> None:
        self.explored_volume.mark_explored(centres, radius)


class VoxelNavigator(CellGrid):
    """Waypoints toward a goal around the rocks the net has mapped, in 3D."""

    def __init__(self, voxel_map: SharedMap, cell: float = COARSE):
        self.map = voxel_map
        self.factor = max(int(round(cell / voxel_map.cell)), 1)
        self.cell = voxel_map.cell * self.factor
        self.shape = tuple(int(np.ceil(s / self.factor)) for s in voxel_map.shape)
        rows, cols, weights = _grid_edges(self.shape, self.cell)
        size = int(np.prod(self.shape))
        self._base = coo_matrix((weights, (rows, cols)), shape=(size, size)).tocsr()
        self._base.sort_indices()
        indptr, indices, tails = csr_edges(self._base)
        self._csr = (indptr, indices)
        self._edge_ends = (tails, indices)
        self._keep_out: tuple = ()  # the balls `_keep_out_cells` masks
        self._keep_out_cells = np.zeros(self.shape, dtype=bool)
        self._obstacles = CoarseObstacles(voxel_map, self.factor, self.shape)
        self._clearance_version = 0  # changes with them
        centres = self.centre_of(np.indices(self.shape).transpose(1, 2, 3, 0))
        self._face_clearance = np.minimum(centres, voxel_map.size - centres).min(axis=-1)
        self._clearance = self._face_clearance
        self._grids: dict = {}  # inflation -> (clearance version, keep-out, blocked, key)
        self._fields: dict = {}  # (grid key, source voxel) -> its lazy search (core.paths)
        self._weights_by_grid: dict = {}  # grid key -> the graph's edge weights
        self._last_weighed = None  # the levels last weighed, their weights and grid key
        self._nearest: dict = {}  # grid key -> nearest open voxel of each voxel

    # ------------------------------------------------------------ interface
    def blocked(self, clearance) -> np.ndarray:
        """Coarse voxels within the inflation of a mapped obstacle, or in a keep-out ball."""
        return self.blocked_grid(Clearance.of(clearance))[0]

    def blocked_grid(self, clearance: Clearance) -> tuple[np.ndarray, bytes]:
        return self._grid(clearance.inflation, clearance.keep_out)

    def waypoint(self, start: np.ndarray, goal: np.ndarray, clearance) -> np.ndarray:
        """Where the net's attraction should point to reach `goal` from `start`."""
        c = Clearance.of(clearance)
        blocked, key = self.blocked_grid(c)
        goal = self.open_point(goal, c)
        start_cell = self.cell_of(start)
        if not blocked[start_cell] and self._visible(start, goal, blocked):
            return goal
        front = self._field(goal, blocked, key)
        field = front.cost.reshape(self.shape)  # exact below the start's cost (core.paths)
        reached = _reached(front.at(self.flat_index(start_cell)))[0]
        cell = self._descend(start_cell, field) if reached else None
        if cell is None:
            return goal
        best = self.centre_of(cell)  # one step down the wavefront, in sight or not
        for step in range(2, LOOKAHEAD + 1):
            cell = self._descend(cell, field)
            if cell is None:
                break
            if step % SIGHT_EVERY:
                continue
            centre = self.centre_of(cell)
            if not self._visible(start, centre, blocked):
                break
            best = centre
        return best

    def travel(self, start: np.ndarray, points: np.ndarray, clearance) -> np.ndarray:
        """Travel cost from `start` to each of `points` around mapped obstacles (inf: cut off)."""
        blocked, key = self.blocked_grid(Clearance.of(clearance))
        cells = self.flat_index(self.cells_of(np.asarray(points, dtype=float)))
        costs = self._field(start, blocked, key).at(cells)
        return np.where(_reached(costs), costs, np.inf)

    def reachable(self, start: np.ndarray, clearance) -> np.ndarray:
        """Voxels open at the inflation that the net's centre can reach from `start`
        (from the nearest passable voxel, if the start itself is too near an obstacle:
        a net at the surface, say)."""
        blocked, _ = self.blocked_grid(Clearance.of(clearance))
        impassable = self._impassable()
        labels, _ = ndimage.label(~impassable, structure=np.ones((3, 3, 3)))
        cell = self.cell_of(start)
        if impassable[cell] and not impassable.all():
            nearest = ndimage.distance_transform_edt(
                impassable, return_distances=False, return_indices=True
            )
            cell = tuple(int(nearest[a][cell]) for a in range(3))
        label = labels[cell]
        if not label:
            return np.zeros(self.shape, dtype=bool)
        return (labels == label) & ~blocked

    def clearance_at(self, point: np.ndarray) -> float:
        """Distance from `point` to the nearest mapped obstacle or arena face (voxel resolution).

        It reads the clearance of the last plan, without recomputing it for voxels
        mapped since: cheap enough for every control tick.
        """
        return float(self._clearance[self.cell_of(point)])

    def explored_cells(self) -> np.ndarray:
        """The explored volume, kept on the planner's coarse voxels (VoxelMap)."""
        return self.map.explored

    def uncovered(self, unexplored: np.ndarray, footprint_cells: float, cells) -> np.ndarray:
        """Unexplored voxels a net standing on each of `cells` would uncover (a box
        footprint: a ball convolution costs too much on voxels)."""
        size = 2 * int(math.ceil(footprint_cells)) + 1
        box = ndimage.uniform_filter(unexplored.astype(float), size=size, mode="constant")
        return box[tuple(cells.T)]

    # ------------------------------------------------------------ internals
    def _impassable(self) -> np.ndarray:
        return self._clearance < HARD_CLEARANCE

    def _refresh_clearance(self) -> None:
        """Clearance of every coarse voxel centre, when the map has new obstacle voxels.

        The arena's faces count exactly (`_face_clearance`); mapped obstacles at voxel
        resolution.
        """
        obstacles = self._obstacles
        if not obstacles.refresh():
            return  # new fine voxels inside known coarse ones: the same clearance
        self._clearance_version += 1
        clearance = self._face_clearance
        if obstacles.cells.any():
            edt = obstacles.distance
            clearance = np.minimum(clearance, np.maximum(edt - 0.5, 0.0) * self.cell)
        self._clearance = clearance

    def _keep_out_mask(self, balls: tuple) -> np.ndarray:
        """Voxels inside the keep-out balls (recomputed only when the balls change)."""
        if balls != self._keep_out:
            self._keep_out = balls
            centres = self.centre_of(np.indices(self.shape).reshape(3, -1).T)
            mask = np.zeros(len(centres), dtype=bool)
            for centre, radius in balls:
                mask |= np.linalg.norm(centres - np.asarray(centre), axis=1) < radius
            self._keep_out_cells = mask.reshape(self.shape)
        return self._keep_out_cells

    def _grid(self, inflation: float, keep_out: tuple) -> tuple[np.ndarray, bytes]:
        """Blocked voxels at `inflation` and a key that changes only with them."""
        self._refresh_clearance()
        step = round(max(inflation, 0.0) / INFLATION_STEP)
        entry = self._grids.get(step)
        state = (self._clearance_version, keep_out)
        if entry is not None and entry[0] == state:
            return entry[1], entry[2]
        blocked = (self._clearance < step * INFLATION_STEP) | self._keep_out_mask(keep_out)
        key = np.packbits(blocked).tobytes() + np.packbits(self._impassable()).tobytes()
        remember(self._grids, step, (state, blocked, key), size=8)
        return blocked, key

    def _weights(self, blocked: np.ndarray, key: bytes) -> np.ndarray:
        """The 26-connected voxel graph's edge weights, blocked voxels costly and
        impassable ones prohibitive (cached)."""
        weights = self._weights_by_grid.get(key)
        if weights is None:
            level = np.where(blocked.ravel(), 1.0 + SQUEEZE_COST, 1.0)
            level[self._impassable().ravel()] = IMPASSABLE_COST
            weights = self._weigh(level, key)
            remember(self._weights_by_grid, key, weights, size=2)
        return weights

    def _weigh(self, level: np.ndarray, key: bytes) -> np.ndarray:
        """The edge weights of the voxels' cost `level`. When few voxels changed level
        since the last weighing (a new rock voxel changes a handful), its weights are
        weighed again around them in place: a fresh copy costs as much as weighing all
        the edges. The grid they served is dropped (none came back in the bundled
        scenarios) with its searches, but those that settled nothing near the changed
        voxels serve the new grid as they are (Wavefront.settled_near)."""
        last = self._last_weighed
        changed = None if last is None else np.flatnonzero(level != last[0])
        if changed is not None and len(changed) * REWEIGH_SHARE < level.size:
            edges = (self._base.data, *self._edge_ends)
            weights = _reweigh_voxels(last[1], self._csr[0], *edges, level, changed)
            self._weights_by_grid.pop(last[2], None)
            for stale in [k for k in self._fields if k[0] == last[2]]:
                front = self._fields.pop(stale)
                if not front.settled_near(changed):
                    self._fields[(key, stale[1])] = front
        else:
            weights = _costlier_end(self._base.data, *self._edge_ends, level)
        self._last_weighed = (level, weights, key)
        return weights

    def _field(self, source: np.ndarray, blocked: np.ndarray, key: bytes) -> Wavefront:
        """Travel costs from the voxel of `source`, searched as far as queries need
        (core.paths), cached."""
        cell = self.cell_of(source)
        front = self._fields.get((key, cell))
        if front is None:
            front = Wavefront(*self._csr, self._weights(blocked, key), self.flat_index(cell))
            remember(self._fields, (key, cell), front, size=8)
        return front

    def nearest_open(self, cell: tuple, blocked: np.ndarray, key: bytes) -> tuple:
        """The open voxel nearest to `cell`: found by one scan when only one is nearest,
        and from scipy's transform, whose choice among equally near ones it keeps,
        when several are (a third of the asks; the transform is the costlier)."""
        if not blocked[cell]:
            return cell
        nearest = self._nearest.get(key)
        if nearest is None:
            alone = _lone_nearest_open(blocked, *cell)
            if alone[0] >= 0:
                return alone
            if blocked.all():
                return cell
            nearest = ndimage.distance_transform_edt(
                blocked, return_distances=False, return_indices=True
            )
            remember(self._nearest, key, nearest, size=4)
        return tuple(int(nearest[a][cell]) for a in range(3))

    def _descend(self, cell: tuple, field: np.ndarray) -> tuple | None:
        """The lowest of the 26 neighbours (the first in NEIGHBOURS on a tie), if it is
        lower than `cell`."""
        lowest = _lowest_neighbour(field, *cell)
        return lowest if lowest[0] >= 0 else None

    def _visible(self, a: np.ndarray, b: np.ndarray, blocked: np.ndarray) -> bool:
        """True when samples half a voxel apart along a-b touch no blocked voxel."""
        return _in_sight(np.asarray(a, dtype=float), np.asarray(b, dtype=float), self.cell, blocked)


def _grid_edges(shape: tuple[int, int, int], cell: float):
    """26-connected edges (both directions) of a voxel grid, with their lengths in metres."""
    index = np.arange(np.prod(shape)).reshape(shape)
    rows, cols, weights = [], [], []
    for offset in NEIGHBOURS[len(NEIGHBOURS) // 2 :]:  # one of each opposite pair
        src = tuple(slice(max(0, -d), n - max(0, d)) for d, n in zip(offset, shape, strict=True))
        dst = tuple(slice(max(0, d), n + min(0, d)) for d, n in zip(offset, shape, strict=True))
        a, b = index[src].ravel(), index[dst].ravel()
        w = np.full(a.size, cell * float(np.linalg.norm(offset)))
        rows += [a, b]
        cols += [b, a]
        weights += [w, w]
    return np.concatenate(rows), np.concatenate(cols), np.concatenate(weights)


def warm_up() -> None:
    """Compile the edge weights, the coarse distance update, the nearest open voxel, the
    descent and the line of sight, or load them from numba's cache, before a plan."""
    coarse.warm_up()
    one = np.zeros(1, dtype=np.int64)
    _costlier_end(np.ones(1), one, one, np.ones(1))
    _reweigh_voxels(np.ones(1), np.zeros(2, dtype=np.int64), np.ones(1), one, one, np.ones(1), one)
    nothing = np.zeros((1, 1, 1), dtype=bool)
    _lone_nearest_open(nothing, 0, 0, 0)
    _in_sight(np.zeros(3), np.ones(3), 1.0, nothing)
    _lowest_neighbour(np.zeros((1, 1, 1)), 0, 0, 0)


@njit(cache=True)
def _lone_nearest_open(blocked, x, y, z):
    """The open voxel nearest to (x, y, z) if no other is as near, else (-1, -1, -1)."""
    least, count, found = -1, 0, (-1, -1, -1)
    n0, n1, n2 = blocked.shape
    for i in range(n0):
        for j in range(n1):
            for k in range(n2):
                if blocked[i, j, k]:
                    continue
                squared = (i - x) ** 2 + (j - y) ** 2 + (k - z) ** 2
                if least < 0 or squared < least:
                    least, count, found = squared, 1, (i, j, k)
                elif squared == least:
                    count += 1
    return found if count == 1 else (-1, -1, -1)


@njit(cache=True)
def _lowest_neighbour(field, x, y, z):
    """Compiled, as the descent asks it a few dozen times a plan: the lowest neighbour
    of (x, y, z) if lower than it, else (-1, -1, -1)."""
    found, lowest = (-1, -1, -1), np.inf
    n0, n1, n2 = field.shape
    for step in NEIGHBOURS:
        i, j, k = x + step[0], y + step[1], z + step[2]
        inside = 0 <= i < n0 and 0 <= j < n1 and 0 <= k < n2
        if inside and (found[0] < 0 or field[i, j, k] < lowest):
            found, lowest = (i, j, k), field[i, j, k]
    return found if lowest < field[x, y, z] else (-1, -1, -1)


@njit(cache=True)
def _in_sight(a, b, cell, blocked):
    """Compiled: the samples are np.linspace(0, 1, steps)'s along a-b, bit for bit."""
    step = b - a
    length = math.sqrt(step[0] * step[0] + step[1] * step[1] + step[2] * step[2])
    last = math.ceil(length / (0.5 * cell))
    n0, n1, n2 = blocked.shape
    for i in range(last + 1):
        t = 0.0 if not i else 1.0 if i == last else i * (1.0 / last)
        x = min(int(max(a[0] + t * step[0], 0.0) / cell), n0 - 1)
        y = min(int(max(a[1] + t * step[1], 0.0) / cell), n1 - 1)
        z = min(int(max(a[2] + t * step[2], 0.0) / cell), n2 - 1)
        if blocked[x, y, z]:
            return False
    return True


def _reached(costs: np.ndarray) -> np.ndarray:
    """Costs within UNREACHABLE: a path through an impassable voxel is no path."""
    return costs <= UNREACHABLE


@njit(cache=True)
def _costlier_end(lengths, rows, cols, level):
    """Each edge's length times the costlier level of its two ends (compiled: a voxel
    grid has close to a million edges, weighed again with every new obstacle voxel)."""
    weights = np.empty(len(lengths))
    for e in range(len(lengths)):
        weights[e] = lengths[e] * max(level[rows[e]], level[cols[e]])
    return weights


@njit(cache=True)
def _reweigh_voxels(weights, indptr, lengths, rows, cols, level, changed):
    """`_costlier_end` again on the edges out of the `changed` voxels and into them."""
    for voxel in changed:
        for out in range(indptr[voxel], indptr[voxel + 1]):
            weights[out] = lengths[out] * max(level[rows[out]], level[cols[out]])
            near = cols[out]
            for e in range(indptr[near], indptr[near + 1]):
                if cols[e] == voxel:
                    weights[e] = lengths[e] * max(level[rows[e]], level[cols[e]])
    return weights
