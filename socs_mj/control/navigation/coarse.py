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
        coarse = tuple(np.concatenate(axis) // self.factor for axis in zip(*added, strict=True))
        fresh = ~self.cells[coarse]
        if not fresh.any():
            return False
        flat = np.unique(np.ravel_multi_index(tuple(axis[fresh] for axis in coarse), self.shape))
        points = np.stack(np.unravel_index(flat, self.shape), axis=1)
        cells = self.cells.copy()
        cells.flat[flat] = True
        self.cells = cells
        if len(points) > MAX_NEW_CELLS:
            self.distance = ndimage.distance_transform_edt(~cells)
            return True
        self.distance = _nearer(self.distance, points)
        return True


def warm_up() -> None:
    """Compile the distance update, or load it from numba's cache, before a plan."""
    _nearer(np.zeros((1, 1)), np.zeros((1, 2), dtype=np.int64))


def _nearer(distance: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Each cell's `distance`, or its distance to the nearest of `points` (cell
    indices) if less. The squared distances are whole numbers, so their root is the
    transform's bit for bit. A planar grid is one layer of voxels."""
    lead = (1,) * (3 - distance.ndim)
    padded = np.zeros((len(points), 3), dtype=np.int64)
    padded[:, len(lead) :] = points
    return _nearer_voxels(distance.reshape(lead + distance.shape), padded).reshape(distance.shape)


@njit(cache=True)
def _nearer_voxels(distance, points):
    """Compiled: numpy made one whole-grid array per point."""
    out = distance.copy()
    n0, n1, n2 = out.shape
    for i in range(n0):
        for j in range(n1):
            for k in range(n2):
                least = -1
                for p in range(len(points)):
                    a, b, c = i - points[p, 0], j - points[p, 1], k - points[p, 2]
                    squared = a * a + b * b + c * c
                    if least < 0 or squared < least:
                        least = squared
                out[i, j, k] = min(out[i, j, k], math.sqrt(least))
    return out
