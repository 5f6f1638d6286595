"""The planners' common interface: a `Clearance` to plan with and the `Navigator` Protocol.

A navigator holds no planning state of its own beyond caches: every query says
how far the flock's centre keeps from obstacles (`inflation`), the least clearance
it may squeeze down to (`least`), and the regions it must keep out of. The planner
(control.planning) owns those choices.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from socs_mj.control.perception import SharedMap
from socs_mj.core.vec import norms

KeepOut = tuple[tuple[tuple[float, ...], float], ...]  # (centre, radius) discs or balls


@dataclass(frozen=True)
class Clearance:
    """How a query plans: the centre's full clearance, the least it may squeeze down to
    (None: no squeezing), and the discs it must not enter."""

    inflation: float
    least: float | None = None
    keep_out: KeepOut = ()

    @property
    def hard(self) -> float:
        """The clearance below which a cell is blocked whatever the flock's width."""
        return self.inflation if self.least is None else min(self.least, self.inflation)

    @classmethod
    def of(cls, clearance: Clearance | float) -> Clearance:
        """A bare number is a full clearance with no squeezing and no keep-out."""
        return clearance if isinstance(clearance, Clearance) else cls(float(clearance))


class Navigator(Protocol):
    """What the controller, the explorer and the actions ask of a planner on the map."""

    map: SharedMap
    cell: float  # m: the planner's cell (or voxel)
    shape: tuple[int, ...]

    def waypoint(self, start: np.ndarray, goal: np.ndarray, clearance) -> np.ndarray:
        """Where the flock's attraction should point to reach `goal` from `start`."""

    def travel(self, start: np.ndarray, points: np.ndarray, clearance) -> np.ndarray:
        """Travel cost from `start` to each of `points` (inf: cut off)."""

    def reachable(self, start: np.ndarray, clearance) -> np.ndarray:
        """Cells open at the clearance that the flock's centre can reach from `start`."""

    def open_point(self, point: np.ndarray, clearance) -> np.ndarray:
        """`point` if the flock's centre may stand there, else the nearest open cell."""

    def blocked(self, clearance) -> np.ndarray:
        """Cells the flock's centre may not enter at the clearance."""

    def clearance_at(self, point: np.ndarray) -> float:
        """Distance from `point` to the nearest mapped obstacle, as of the last plan."""

    def explored_cells(self) -> np.ndarray:
        """The planner's cells that count as explored."""

    def uncovered(self, unexplored: np.ndarray, footprint_cells: float, cells) -> np.ndarray:
        """Unexplored cells a flock standing on each of `cells` (K, dims) would uncover."""

    def travel_floor(self, start: np.ndarray, points: np.ndarray) -> np.ndarray:
        """A lower bound of each `travel` cost, without a search."""


class CellGrid(ABC):
    """Cell arithmetic shared by the planar grid and the voxels (`cell`, `shape` set by
    the subclass), and the open-point rule both use."""

    cell: float
    shape: tuple[int, ...]

    def cells_of(self, points: np.ndarray) -> tuple[np.ndarray, ...]:
        """Cell indices of points, one array per axis, clipped to the grid."""
        idx = (np.maximum(points, 0.0) / self.cell).astype(int)
        return tuple(np.minimum(idx[..., a], n - 1) for a, n in enumerate(self.shape))

    def cell_of(self, point) -> tuple[int, ...]:
        """`cells_of` for one point, on plain floats (the same cell): it runs many times a
        tick, and numpy's call overhead on one point is most of its cost."""
        cell = self.cell
        return tuple(
            [
                min(int(max(x, 0.0) / cell), n - 1)
                for x, n in zip(np.asarray(point).tolist(), self.shape, strict=False)
            ]
        )

    def travel_floor(self, start: np.ndarray, points: np.ndarray) -> np.ndarray:
        """A lower bound of `travel` from `start` to each of `points`: the straight line,
        short of a cell's diagonal. The lattices' edges weigh at least their length, so
        a path costs no less than the line between the centres of the cells it joins,
        and each lies within half a diagonal of its point, once clipped to the grid as
        its cell is (a planar start cut off at the nearest open cell adds the line to
        it, which the triangle keeps above)."""
        box = np.multiply(self.shape, self.cell)
        ends = (np.minimum(np.maximum(end, 0.0), box) for end in (points, start))  # np.clip
        reach = norms(np.subtract(*ends))
        return reach - self.cell * math.sqrt(len(self.shape))

    def flat_index(self, cells) -> np.ndarray:
        """Flat indices of cells (a tuple of per-axis indices): the wavefronts' nodes."""
        return np.ravel_multi_index(cells, self.shape)

    def centre_of(self, cell) -> np.ndarray:
        return (np.asarray(cell, dtype=float) + 0.5) * self.cell

    def open_point(self, point: np.ndarray, clearance) -> np.ndarray:
        """`point` itself if the flock's centre may stand there, else the nearest open cell."""
        blocked, version = self.blocked_grid(Clearance.of(clearance))
        cell = self.cell_of(point)
        if not blocked[cell]:
            return np.asarray(point, dtype=float)
        return self.centre_of(self.nearest_open(cell, blocked, version))

    @abstractmethod
    def blocked_grid(self, clearance: Clearance) -> tuple[np.ndarray, object]:
        """Blocked cells at the full clearance and a key that changes only with them."""

    @abstractmethod
    def nearest_open(self, cell: tuple, blocked: np.ndarray, key) -> tuple:
        """The open cell of `blocked` nearest to `cell` (itself when open)."""


def any_blocks(fine: np.ndarray, factor: int, shape: tuple[int, ...]) -> np.ndarray:
    """Coarse cells (or voxels) of `shape` holding any set fine one, `factor` fine a side.

    One contiguous reduction per axis: three times faster than one over the strided
    block axes, and than listing the set cells (this runs whenever a hit is mapped).
    """
    out = np.zeros(tuple(n * factor for n in shape), dtype=bool)
    out[tuple(slice(0, n) for n in fine.shape)] = fine
    for axis, n in enumerate(shape):
        lead = out.shape[:axis]
        reduced = out.reshape(*lead, n, factor, -1).any(axis=axis + 1)
        out = reduced.reshape(*lead, n, *out.shape[axis + 1 :])
    return out


def remember(cache: dict, key, value, size: int = 4) -> None:
    """Keep `value` under `key`, dropping the oldest entries beyond `size`."""
    cache[key] = value
    while len(cache) > size:
        del cache[next(iter(cache))]
