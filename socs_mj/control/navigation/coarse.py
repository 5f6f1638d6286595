"""The planners' coarse obstacle cells and their distance field, kept up to date.

Each new rangefinder hit used to coarsen the whole map again and, if a coarse cell
was new, run a Euclidean distance transform over the whole grid: in 3D most of the
planner's time. Obstacle cells are only ever added, though, and the map logs the
ones each version adds (SharedMap.added). A few new cells only bring some cells
nearer: each cell's distance becomes the least of its old one and those to the new
cells. scipy's transform is exact (the root of a whole number of squared cells), so
that minimum is the very value a full transform gives. The full transform still runs
when the map changed in a way it did not log, or many cells came at once.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy import ndimage

from socs_mj.control.navigation.protocol import any_blocks

MAX_NEW_CELLS = 16  # new coarse cells beyond which one full transform is cheaper


class CoarseObstacles:
    """Coarse cells (`factor` map cells a side) holding a mapped obstacle, and
    `distance`: scipy's distance transform of the others, in cells."""

    def __init__(self, shared_map, factor: int, shape: tuple[int, ...]):
        self.map, self.factor, self.shape = shared_map, factor, shape
        self.cells = np.zeros(shape, dtype=bool)
        self.distance: np.ndarray | None = None
        self._version = -1  # the map version folded in
        self._logged = 0  # entries of the map's log folded in

    def refresh(self) -> bool:
        """Fold in what the map added since; True when the coarse cells changed."""
        version, log = self.map.version, self.map.added
        if version == self._version:
            return False
        entries = log[self._logged :]
        logged = [v for v, _ in entries] == list(range(self._version + 1, version + 1))
        self._version, self._logged = version, len(log)
        if not logged or self.distance is None or not self.cells.any():
            return self._recompute()
        return self._add([cells for _, cells in entries])

    def _recompute(self) -> bool:
        cells = any_blocks(self.map.obstacle, self.factor, self.shape)
        changed = not np.array_equal(cells, self.cells)
        if changed or self.distance is None:
            self.cells = cells
            self.distance = ndimage.distance_transform_edt(~cells)
        return changed

    def _add(self, added: list[tuple[np.ndarray, ...]]) -> bool:
        lead = 3 - len(self.shape)  # a planar grid is one layer of voxels
        fine = np.zeros((3, sum(len(cells[0]) for cells in added)), dtype=np.int64)
        for axis, cells in enumerate(zip(*added, strict=True), start=lead):
            np.concatenate(cells, out=fine[axis])
        cells = self.cells.copy()
        points = _fold(cells.reshape((1,) * lead + self.shape), fine, self.factor)
        if not len(points):
            return False
        self.cells = cells
        if len(points) > MAX_NEW_CELLS:
            self.distance = ndimage.distance_transform_edt(~cells)
            return True
        self.distance = _nearer(self.distance, points)
        return True


def warm_up() -> None:
    """Compile the folding of new cells and the distance update, or load them from
    numba's cache, before a plan."""
    points = _fold(np.zeros((1, 1, 1), dtype=bool), np.zeros((3, 1), dtype=np.int64), 1)
    _nearer(np.zeros((1, 1)), points)


@njit(cache=True)
def _fold(cells, fine, factor):
    """Set the coarse `cells` (3D) holding the `fine` cells (3, n); returns those newly
    set, once each (n, 3). Compiled: a dozen numpy calls on a few dozen cells cost
    most of a plan's refresh."""
    points = np.empty((fine.shape[1], 3), dtype=np.int64)
    count = 0
    for n in range(fine.shape[1]):
        i, j, k = fine[0, n] // factor, fine[1, n] // factor, fine[2, n] // factor
        if not cells[i, j, k]:
            cells[i, j, k] = True
            points[count, 0], points[count, 1], points[count, 2] = i, j, k
            count += 1
    return points[:count]


def _nearer(distance: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Each cell's `distance`, or its distance to the nearest of `points` (cell
    indices, 3 a point: a planar grid is one layer of voxels) if less. The squared
    distances are whole numbers, so their root is the transform's bit for bit."""
    lead = (1,) * (3 - distance.ndim)
    return _nearer_voxels(distance.reshape(lead + distance.shape), points).reshape(distance.shape)


@njit(cache=True)
def _nearer_voxels(distance, points):
    """Compiled: numpy made one whole-grid array per point. The least squared distance
    of a row of cells is taken point by point along the row, which the compiler runs
    several cells at a time; whole numbers, so in any order the same least."""
    out = distance.copy()
    n0, n1, n2 = out.shape
    least = np.empty(n2, dtype=np.int64)
    for i in range(n0):
        for j in range(n1):
            least[:] = np.iinfo(np.int64).max
            for p in range(len(points)):
                a, b, c = i - points[p, 0], j - points[p, 1], points[p, 2]
                across = a * a + b * b
                for k in range(n2):
                    squared = across + (k - c) * (k - c)
                    least[k] = min(least[k], squared)
            for k in range(n2):
                out[i, j, k] = min(out[i, j, k], math.sqrt(least[k]))
    return out
