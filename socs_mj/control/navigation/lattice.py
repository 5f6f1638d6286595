"""The planar grid's building blocks (socs_mj.control.navigation.grid): the lengths of
its 8-connected steps (core.paths.LatticeWavefront searches the lattice), coarsening
the shared map onto it, its blocked cells, the flock's footprint as a kernel, and a
line of sight."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from socs_mj.control.navigation import coarse
from socs_mj.control.navigation.protocol import any_blocks


def coarsen(
    fine: np.ndarray, factor: int, shape: tuple[int, int], fraction: float = 0.0
) -> np.ndarray:
    """Coarse cells in which more than `fraction` of the fine cells are set."""
    if fraction == 0.0:
        return any_blocks(fine, factor, shape)
    return _set_per_block(fine, factor, shape[0], shape[1]) > fraction * factor * factor


@njit(cache=True)
def _set_per_block(fine, factor, n0, n1):
    """How many fine cells are set in each coarse one (`factor` a side; those past the
    fine grid's edge count as unset), compiled: numpy's count over the blocks of the
    explored map cost a tenth of a millisecond each time a random goal is looked for."""
    counts = np.zeros((n0, n1), dtype=np.int64)
    rows, cols = fine.shape
    for i in range(rows):
        row = counts[i // factor]
        for block in range(n1):
            for j in range(block * factor, min(block * factor + factor, cols)):
                row[block] += fine[i, j]
    return counts


def step_lengths(cell: float) -> tuple[float, float]:
    """The lengths of an axial and of a diagonal step between cells of side `cell`."""
    return float(cell), cell * float(np.hypot(1, 1))


@njit(cache=True)
def blocked_cells(coarse, clearance, inflation, keep_out, last):
    """coarse | (clearance < inflation) | keep_out, the cells a clearance blocks, and
    whether they are `last`'s (a grid of the same shape) in one pass: three numpy
    passes, their arrays and an np.array_equal cost a few times more, whenever the map
    changes the grid of each clearance asked for."""
    blocked = np.empty(coarse.shape, dtype=np.bool_)
    for i in range(coarse.shape[0]):
        for j in range(coarse.shape[1]):
            blocked[i, j] = coarse[i, j] | (clearance[i, j] < inflation) | keep_out[i, j]
    if last.shape != coarse.shape:
        return blocked, False
    differ = False
    for i in range(coarse.shape[0]):
        for j in range(coarse.shape[1]):
            differ |= blocked[i, j] != last[i, j]
    return blocked, not differ


def warm_up() -> None:
    """Compile the coarse distance update and the line of sight, or load them from
    numba's cache, before an episode's first plan."""
    coarse.warm_up()
    nothing = np.zeros((2, 2), dtype=bool)
    blocked_cells(nothing, np.zeros((2, 2)), 1.0, nothing, nothing)
    coarsen(nothing, 1, (2, 2), 0.5)
    _in_sight(0.0, 0.0, 1.0, 1.0, 1.0, nothing)
    descend(np.zeros(2), (0, 0), np.zeros((2, 2)), nothing, nothing, 1.0, 1, 1)


def in_sight(a, b, cell: float, blocked: np.ndarray) -> bool:
    """True when the segment a-b touches no blocked cell (of side `cell`).

    Samples at most half a cell apart move at most one cell per axis, so also
    testing the two cells beside each diagonal move covers every cell the segment
    passes (a supercover line): no corner of a blocked cell is cut. Compiled: it runs
    a few times a plan, and numpy's calls on a few dozen samples cost most of it.
    """
    return _in_sight(float(a[0]), float(a[1]), float(b[0]), float(b[1]), cell, blocked)


@njit(cache=True)
def _in_sight(ax, ay, bx, by, cell, blocked):
    """The samples are np.linspace(0, 1, steps)'s along the segment, bit for bit."""
    dx, dy = bx - ax, by - ay
    last = math.ceil(math.sqrt(dx * dx + dy * dy) / (0.5 * cell))
    n0, n1 = blocked.shape
    px = py = 0
    for i in range(last + 1):
        t = 0.0 if not i else 1.0 if i == last else i * (1.0 / last)
        x = min(int(max(ax + t * dx, 0.0) / cell), n0 - 1)
        y = min(int(max(ay + t * dy, 0.0) / cell), n1 - 1)
        if i and (blocked[x, y] or blocked[x, py] or blocked[px, y]):
            return False
        px, py = x, y
    return True


def descend(start, cell, distance, hard, sight, size: float, lookahead: int, every: int):
    """The waypoint down the wavefront `distance` from `start` in `cell` (cells of side
    `size`): the farthest cell centre along the descent, within `lookahead` cells, that
    `start` still sees past the `sight` grid, tested every `every` cells (lines of sight
    are the costly part); at least the lowest downhill neighbour it sees past `hard`,
    or its own cell's centre. The descent steps to the lowest of the 3 x 3 cells
    around, the first in row order on a tie, while that is lower. Compiled: it runs
    every plan, and numpy's calls on 3 x 3 windows cost most of it."""
    x, y = _descend(
        float(start[0]), float(start[1]), *cell, distance, hard, sight, size, lookahead, every
    )
    return np.array([x, y])


@njit(cache=True)
def _descend(sx, sy, x, y, distance, hard, sight, size, lookahead, every):
    n0, n1 = distance.shape
    best_x, best_y = (x + 0.5) * size, (y + 0.5) * size
    order = np.empty((9, 2), dtype=np.int64)  # downhill neighbours, lowest first
    count = 0
    for i in range(max(x - 1, 0), min(x + 2, n0)):
        for j in range(max(y - 1, 0), min(y + 2, n1)):
            if distance[i, j] < distance[x, y]:
                place = count  # after those as low: row order on a tie, as sorted() does
                while place and distance[order[place - 1, 0], order[place - 1, 1]] > distance[i, j]:
                    order[place] = order[place - 1]
                    place -= 1
                order[place, 0], order[place, 1] = i, j
                count += 1
    for k in range(count):
        cx, cy = (order[k, 0] + 0.5) * size, (order[k, 1] + 0.5) * size
        if _in_sight(sx, sy, cx, cy, size, hard):
            best_x, best_y = cx, cy
            break
    for step in range(1, lookahead + 1):
        lowest_i, lowest_j = -1, -1
        for i in range(max(x - 1, 0), min(x + 2, n0)):
            for j in range(max(y - 1, 0), min(y + 2, n1)):
                if lowest_i < 0 or distance[i, j] < distance[lowest_i, lowest_j]:
                    lowest_i, lowest_j = i, j
        if not distance[lowest_i, lowest_j] < distance[x, y]:
            break
        x, y = lowest_i, lowest_j
        if step % every:
            continue
        cx, cy = (x + 0.5) * size, (y + 0.5) * size
        if not _in_sight(sx, sy, cx, cy, size, sight):
            break
        best_x, best_y = cx, cy
    return best_x, best_y


def disc_kernel(radius_cells: float) -> np.ndarray:
    r = int(np.ceil(radius_cells))
    x, y = np.mgrid[-r : r + 1, -r : r + 1]
    return (x * x + y * y <= radius_cells * radius_cells).astype(float)
