"""Getting out of the potential field's traps with the shared map.

Attraction straight to the goal plus repulsion from the nearest obstacle stalls in
front of concave obstacles (the L-shape of paper_fig8, for instance). The flock
therefore aims its attraction at a waypoint rather than at the goal itself:

1. On a coarse copy of the shared map, known obstacle cells are inflated by the
   flock's half-width; unknown cells count as free (the flock is optimistic and
   re-plans when it learns more).
2. If the straight segment to the goal crosses no inflated cell, the waypoint is
   the goal: pure potential-field motion.
3. Otherwise a Dijkstra wavefront from the goal (8-connected grid, searched only
   as far as the flock's cell, socs_mj.core.paths) gives the cells their travel
   cost to the goal, a navigation function with no local minima. The waypoint is
   the farthest point along its descent that the flock still sees in a straight
   line.

Squeezing. With a `least` clearance (the Clearance's `least`: what a single robot
needs), cells closer to an obstacle than the flock's half-width but farther than
`least` are not blocked but costly: up to 1 + SQUEEZE_COST times their length. A
narrow gap then costs less than a long detour, and the robots' obstacle repulsion
bends the arc through it.

Wavefronts are cached per goal cell and map state, and resume where they stopped,
so they run again only when the flock meets new obstacles on its way.
"""

from __future__ import annotations

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from scipy import ndimage

from socs_mj.control.navigation.coarse import CoarseObstacles
from socs_mj.control.navigation.lattice import (
    blocked_cells,
    coarsen,
    descend,
    disc_kernel,
    in_sight,
    step_lengths,
)
from socs_mj.control.navigation.protocol import CellGrid, Clearance, remember
from socs_mj.control.perception import SharedMap
from socs_mj.core.paths import LatticeWavefront

COARSE = 0.3
SQUEEZE_COST = 3.0  # extra cost per metre through the tightest allowed clearance
LOOKAHEAD = 40  # cells followed down the wavefront when picking a waypoint
SIGHT_EVERY = 3  # cells between line-of-sight checks along the descent
NO_GRID = np.zeros((0, 0), dtype=bool)  # the grid before the first, like none


class GridNavigator(CellGrid):
    """Waypoints toward a goal around the obstacles the flock has mapped, in the plane.

    Every query takes a Clearance (or a bare inflation in metres: no squeezing, no
    keep-out).
    """

    def __init__(self, shared_map: SharedMap, cell: float = COARSE):
        self.map = shared_map
        self.factor = max(int(round(cell / shared_map.cell)), 1)
        self.cell = shared_map.cell * self.factor
        self.shape = tuple(int(np.ceil(s / self.factor)) for s in shared_map.shape)
        self._lengths = step_lengths(self.cell)
        self._keep_out: tuple = ()  # the discs `_keep_out_cells` masks
        self._keep_out_cells = np.zeros(self.shape, dtype=bool)
        self._centres = self.centre_of(np.indices(self.shape).transpose(1, 2, 0))  # of the cells
        self._obstacles = CoarseObstacles(shared_map, self.factor, self.shape)
        self._clearance_version = 0  # changes with the coarse obstacle grid
        self._coarse_clearance = None
        self._grids: dict = {}  # clearance -> (map state, blocked grid, grid version)
        self._versions = 0
        self._nearest: dict = {}  # grid version -> nearest open cell indices
        self._wavefronts: dict = {}  # wavefront key -> its lazy search (core.paths)
        self._costs: dict = {}  # map state and clearances -> each cell's squeeze cost

    def cell_of(self, point) -> tuple[int, int]:
        """CellGrid.cell_of written out for the plane's two axes (the same cell): the
        formation's room is looked up every control tick (clearance_at)."""
        x, y = (point.tolist() if isinstance(point, np.ndarray) else point)[:2]
        (n0, n1), cell = self.shape, self.cell
        return min(int(max(x, 0.0) / cell), n0 - 1), min(int(max(y, 0.0) / cell), n1 - 1)

    def blocked(self, clearance) -> np.ndarray:
        """Coarse cells within the inflation of a mapped obstacle, or in a keep-out disc."""
        return self.blocked_grid(Clearance.of(clearance))[0]

    def blocked_grid(self, clearance: Clearance) -> tuple[np.ndarray, int]:
        return self._grid(clearance.inflation, clearance.keep_out)

    def visible(self, start: np.ndarray, goal: np.ndarray, clearance) -> bool:
        """True when the flock's centre can go straight from start to goal."""
        blocked = self.blocked(clearance)
        return not blocked[self.cell_of(start)] and self._visible(start, goal, blocked)

    def waypoint(self, start: np.ndarray, goal: np.ndarray, clearance) -> np.ndarray:
        """Where the flock's attraction should point to reach `goal` from `start`.

        A start inside the blocked margin first heads for the nearest open cell; a
        goal inside it is planned to its nearest open cell. Inside a squeeze the line
        of sight is judged with the least clearance.
        """
        c = Clearance.of(clearance)
        full, _ = self._grid(c.inflation, c.keep_out)
        hard, hard_version = self._grid(c.hard, c.keep_out)
        start_cell = self.cell_of(start)
        if hard[start_cell]:
            return self.centre_of(self.nearest_open(start_cell, hard, hard_version))
        if not full[start_cell] and self._visible(start, goal, full):
            return np.asarray(goal, dtype=float)
        front = self._wavefront(goal, c)
        if not np.isfinite(front.at(self.flat_index(start_cell))[0]):
            return self._towards(start, start_cell, goal, c)
        distance = front.cost.reshape(self.shape)  # exact below the start's cost (paths)
        sight = hard if full[start_cell] else full
        return descend(start, start_cell, distance, hard, sight, self.cell, LOOKAHEAD, SIGHT_EVERY)

    def _towards(self, start, start_cell, goal, clearance: Clearance) -> np.ndarray:
        """Where to head for a goal cut off from the start: the reachable cell nearest to
        it (the goal itself once there), not straight at it into what cuts it off."""
        field = self._wavefront(start, clearance).full().reshape(self.shape)
        ix, iy = np.nonzero(np.isfinite(field))
        if not len(ix):
            return np.asarray(goal, dtype=float)
        centres = self.centre_of(np.stack([ix, iy], axis=1))
        nearest = int(np.argmin(np.linalg.norm(centres - goal, axis=1)))
        if (ix[nearest], iy[nearest]) == start_cell:
            return np.asarray(goal, dtype=float)
        return self.waypoint(start, centres[nearest], clearance)

    def can_reach(self, start: np.ndarray, goal: np.ndarray, clearance) -> bool:
        """Whether a path to `goal` exists (the wavefront `waypoint` plans on)."""
        c = Clearance.of(clearance)
        if self.visible(start, goal, c):
            return True
        hard, version = self._grid(c.hard, c.keep_out)
        start_cell = self.nearest_open(self.cell_of(start), hard, version)
        return bool(np.isfinite(self._wavefront(goal, c).at(self.flat_index(start_cell))[0]))

    def path_length(self, start: np.ndarray, goal: np.ndarray, clearance) -> float:
        """Travel cost from start to goal around mapped obstacles (inf if cut off)."""
        if self.visible(start, goal, clearance):
            return float(np.linalg.norm(np.asarray(goal) - start))
        return float(self.travel(start, np.asarray(goal, dtype=float)[None], clearance)[0])

    def travel(self, start: np.ndarray, points: np.ndarray, clearance) -> np.ndarray:
        """Travel cost from `start` to each of `points` around mapped obstacles.

        Points cut off from the start get inf. One wavefront serves them all.
        """
        c = Clearance.of(clearance)
        hard, version = self._grid(c.hard, c.keep_out)
        open_start = self.nearest_open(self.cell_of(start), hard, version)
        cells = self.flat_index(self.cells_of(np.asarray(points, dtype=float)))
        front = self._wavefront(start, c)
        return front.at(cells) + np.linalg.norm(self.centre_of(open_start) - start)

    def reachable(self, start: np.ndarray, clearance) -> np.ndarray:
        """Cells open at the inflation that the flock's centre can reach from `start`."""
        c = Clearance.of(clearance)
        hard, version = self._grid(c.hard, c.keep_out)
        labels, _ = ndimage.label(~hard)
        label = labels[self.nearest_open(self.cell_of(start), hard, version)]
        if not label:
            return np.zeros(self.shape, dtype=bool)
        return (labels == label) & ~self.blocked(c)

    def clearance_at(self, point: np.ndarray) -> float:
        """Distance from `point` to the nearest mapped obstacle (cell resolution).

        It reads the clearance field of the last plan, without recomputing it for
        obstacle cells mapped since: cheap enough for every control tick.
        """
        if self._coarse_clearance is None:
            self._clearance()
        return float(self._coarse_clearance[1][self.cell_of(point)])

    def clearance_grid(self) -> np.ndarray:
        """Every cell's `clearance_at`; 0 in mapped obstacle cells."""
        if self._coarse_clearance is None:
            self._clearance()
        return self._coarse_clearance[1]

    def explored_cells(self) -> np.ndarray:
        """The planner's cells that count as explored: half their map cells are."""
        return coarsen(self.map.explored, self.factor, self.shape, fraction=0.5)

    def uncovered(self, unexplored: np.ndarray, footprint_cells: float, cells) -> np.ndarray:
        """Unexplored cells a flock standing on each of `cells` would uncover (its
        disc): counted at those cells only, where a convolution of the whole grid cost
        tens of milliseconds on large arenas."""
        kernel = disc_kernel(footprint_cells).astype(bool)
        r = kernel.shape[0] // 2
        windows = sliding_window_view(np.pad(unexplored, r), kernel.shape)[tuple(cells.T)]
        return np.count_nonzero(windows & kernel, axis=(1, 2)).astype(float)

    def _grid(self, inflation: float, keep_out: tuple) -> tuple[np.ndarray, int]:
        """Blocked grid at `inflation` and its version (new only when its cells change).

        One entry per inflation, holding the keep-out it was last asked with: the
        planner moves its keep-out rarely, and a cache hit must mean the same cells.
        """
        key = round(inflation, 2)
        entry = self._grids.get(key)
        self._clearance()
        state = (self._clearance_version, keep_out)
        if entry is None or entry[0] != state:
            coarse, clearance = self._coarse_clearance
            last = NO_GRID if entry is None else entry[1]
            blocked, same = blocked_cells(
                coarse, clearance, inflation, self._keep_out_mask(keep_out), last
            )
            if not same:
                self._versions += 1
                entry = (state, blocked, self._versions)
            else:
                entry = (state, entry[1], entry[2])
            self._grids[key] = entry
        return entry[1], entry[2]

    def _clearance(self) -> tuple[np.ndarray, np.ndarray]:
        """Coarse obstacle cells and every cell's distance to them.

        Recomputed only when a new hit changes the coarse grid, not for every fine
        cell mapped inside an obstacle cell it already knew. (Measured from the fine
        map instead, gaps look up to two coarse cells wider; flocks then plan closer
        to obstacles, and paper_fig8 measured worse.)
        """
        obstacles = self._obstacles
        if obstacles.refresh() or self._coarse_clearance is None:
            self._coarse_clearance = obstacles.cells, obstacles.distance * self.cell
            self._clearance_version += 1
        return self._coarse_clearance

    def _keep_out_mask(self, keep_out: tuple) -> np.ndarray:
        """Cells inside the keep-out discs (recomputed only when the discs change, as the
        formation's radius does)."""
        if keep_out != self._keep_out:
            self._keep_out = keep_out
            mask = np.zeros(self.shape, dtype=bool)
            for centre, radius in keep_out:
                mask |= np.linalg.norm(self._centres - np.asarray(centre), axis=-1) < radius
            self._keep_out_cells = mask
        return self._keep_out_cells

    def nearest_open(self, cell, blocked: np.ndarray, version: int) -> tuple[int, int]:
        """The open cell of `blocked` nearest to `cell` (itself when open)."""
        if not blocked[cell]:
            return cell
        nearest = self._nearest.get(version)
        if nearest is None:
            nearest = ndimage.distance_transform_edt(
                blocked, return_distances=False, return_indices=True
            )
            remember(self._nearest, version, nearest)
        return int(nearest[0][cell]), int(nearest[1][cell])

    def _wavefront(self, goal, clearance: Clearance) -> LatticeWavefront:
        """Travel costs of the coarse cells to the goal's (nearest open) cell, searched
        as far as queries need (core.paths), cached."""
        inflation, hard_clearance = clearance.inflation, clearance.hard
        hard, version = self._grid(hard_clearance, clearance.keep_out)
        goal_cell = self.nearest_open(self.cell_of(goal), hard, version)
        key = (goal_cell, version, self._clearance_version, round(inflation, 2))
        front = self._wavefronts.get(key)
        if front is None:
            cost = self._squeeze_cost(inflation, hard_clearance)
            front = LatticeWavefront(hard, cost, self._lengths, self.flat_index(goal_cell))
            remember(self._wavefronts, key, front)
        return front

    def _squeeze_cost(self, inflation: float, least: float) -> np.ndarray:
        """Cost factor per cell: 1 with the full clearance, up to 1 + SQUEEZE_COST at
        `least`. Cached: it changes with the map and the clearances, not with the goal,
        and the explorer asks for wavefronts from many cells of one map."""
        _, clearance = self._clearance()
        key = (self._clearance_version, inflation, least)
        cost = self._costs.get(key)
        if cost is None:
            if inflation <= least:
                cost = np.ones(self.shape)
            else:
                tight = (inflation - clearance) / (inflation - least)  # clipped to [0, 1]:
                tight = np.minimum(np.maximum(tight, 0.0), 1.0)  # np.clip's values, no NaN
                cost = 1.0 + SQUEEZE_COST * tight
            remember(self._costs, key, cost)
        return cost

    def _visible(self, a: np.ndarray, b: np.ndarray, blocked: np.ndarray) -> bool:
        """True when the segment a-b touches no blocked cell (lattice.in_sight)."""
        return in_sight(a, b, self.cell, blocked)
