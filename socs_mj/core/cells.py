"""Cell lists: points sorted into the cells of a grid at least as wide as a reach,
so that the points within that reach of any point lie in its own cell or the adjacent
ones. Compiled (numba) for the queries that run every control tick (the particles'
neighbours, the flock's sensing of particles, the clusters of what it sensed), whose
cost then follows the pairs within reach, close to linear in the points rather than
their product.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from socs_mj.core.vec import float_rows, squared_distance

MAX_CELLS = 1 << 22  # a grid with more cells (points strewn far apart) gets wider ones
SCAN_OTHERS = 24  # up to this many others, scanning them all beats building a cell list


def nearest_distances(points: np.ndarray, others: np.ndarray, reach: float) -> np.ndarray:
    """(P,) distance from each point to the nearest of `others` within `reach`; inf
    where none is that near."""
    return nearest_within(float_rows(points), float_rows(others), reach)


@njit(cache=True)
def grid(points, reach):
    """A cell list: the grid's origin, cell width and shape, where each cell's run of
    points starts, and the points ordered by cell (cells at least `reach` wide)."""
    low, cell, shape, cells = _grid_frame(points, reach)
    n, d = points.shape
    keys = np.empty(n, dtype=np.int64)
    for p in range(n):
        key = 0
        for axis in range(d):
            key = key * shape[axis] + int((points[p, axis] - low[axis]) / cell)
        keys[p] = key
    starts, order = _sort_by_cell(keys, cells)
    return low, cell, shape, starts, order


@njit(cache=True, inline="always")
def _grid_frame(points, reach):
    """The grid's origin, cell width, shape and cell count: cells `reach` wide, or
    wider while they would number more than MAX_CELLS."""
    n, d = points.shape
    low, high = np.full(d, np.inf), np.full(d, -np.inf)
    for p in range(n):
        for axis in range(d):
            low[axis] = min(low[axis], points[p, axis])
            high[axis] = max(high[axis], points[p, axis])
    shape, cell, cells = np.ones(d, dtype=np.int64), reach, 1
    while n:
        cells = 1
        for axis in range(d):
            shape[axis] = int((high[axis] - low[axis]) / cell) + 1
            cells *= shape[axis]
        if cells <= MAX_CELLS:
            break
        cell *= 2.0
    return low, cell, shape, cells


@njit(cache=True, inline="always")
def _sort_by_cell(keys, cells):
    """Where each cell's run of points starts, and the points ordered by cell: a
    counting sort, each cell's points in index order."""
    starts = np.zeros(cells + 1, dtype=np.int64)
    for key in keys:
        starts[key + 1] += 1
    for key in range(cells):
        starts[key + 1] += starts[key]
    order, filled = np.empty(len(keys), dtype=np.int64), starts[:-1].copy()
    for p in range(len(keys)):
        order[filled[keys[p]]] = p
        filled[keys[p]] += 1
    return starts, order


@njit(cache=True)
def row_cells(points, reach):
    """grid's cells (the same origin, width and shape), keyed row by row:
    the first axis fastest, the order in which near visits the cells around
    a point. The cells of a row then lie side by side, so the three of them around a
    point are one run of points (`runs`), read straight off, not nine cells copied out
    one by one: a third of the particles' sums (socs_mj.sim.neighbours) went into
    finding the neighbours."""
    low, cell, shape, cells = _grid_frame(points, reach)
    n, d = points.shape
    keys = np.empty(n, dtype=np.int64)
    for p in range(n):
        key = 0
        for axis in range(d - 1, -1, -1):
            key = key * shape[axis] + int((points[p, axis] - low[axis]) / cell)
        keys[p] = key
    starts, order = _sort_by_cell(keys, cells)
    return low, cell, shape, starts, order


@njit(cache=True, inline="always")
def _cell_of(points, row, low, cell, shape):
    """The cell of points[row] in a grid (its x, y and z, z 0 in the plane) and the
    grid's depth (1 in the plane); inlined where the neighbours are looked for."""
    depth, z = 1, 0
    if len(low) == 3:
        depth, z = shape[2], int(np.floor((points[row, 2] - low[2]) / cell))
    y = int(np.floor((points[row, 1] - low[1]) / cell))
    x = int(np.floor((points[row, 0] - low[0]) / cell))
    return x, y, z, depth


@njit(cache=True, inline="always")
def runs(points, row, cells, bounds):
    """Write into `bounds` where each run of the cells around points[row] begins and ends in
    the cells' order (row_cells); return how many runs. Their points come in the order
    near finds them, the order the sums add in."""
    low, cell, shape, starts, _ = cells
    x, y, z, depth = _cell_of(points, row, low, cell, shape)
    first, last = max(x - 1, 0), min(x + 1, shape[0] - 1)
    count = 0
    if first > last:
        return 0
    for k in range(max(z - 1, 0), min(z + 2, depth)):
        for j in range(max(y - 1, 0), min(y + 2, shape[1])):
            line = (k * shape[1] + j) * shape[0]
            bounds[count, 0], bounds[count, 1] = starts[line + first], starts[line + last + 1]
            count += 1
    return count


@njit(cache=True)
def near(points, row, grid, found):
    """Write into `found` the points of `grid` (2D or 3D) in the cells around
    points[row]; return how many. The cells come first axis fastest, the order the
    callers' sums add in; the point's own cell is worked out once, not per neighbour
    cell, as this runs for every point at every control tick."""
    low, cell, shape, starts, order = grid
    x, y, z, depth = _cell_of(points, row, low, cell, shape)
    count = 0
    for k in range(max(z - 1, 0), min(z + 2, depth)):
        for j in range(max(y - 1, 0), min(y + 2, shape[1])):
            for i in range(max(x - 1, 0), min(x + 2, shape[0])):
                key = (i * shape[1] + j) * depth + k
                for s in range(starts[key], starts[key + 1]):
                    found[count] = order[s]
                    count += 1
    return count


@njit(cache=True)
def square_bound(reach):
    """The least square whose root is not below `reach`: a root is below `reach` exactly
    when its square is below this bound (the rounded root never decreases as the square
    grows), so that a kernel can test the squares and take the roots of the pairs it
    keeps only."""
    if not reach > 0.0:
        return 0.0 if reach <= 0.0 else reach  # no root is below it; NaN: none compares
    bound = reach * reach
    while bound > 0.0 and np.sqrt(bound) >= reach:
        bound = np.nextafter(bound, 0.0)
    while np.sqrt(bound) < reach:
        bound = np.nextafter(bound, np.inf)
    return bound


@njit(cache=True)
def nearest_within(points, others, reach):
    """nearest_distances compiled, for kernels that sense with it (float rows only)."""
    if len(others) > SCAN_OTHERS:
        return _nearest_in_cells(points, others, reach)
    nearest = np.full(len(points), np.inf)
    for p in range(len(points)):
        least = np.inf
        for k in range(len(others)):
            least = min(least, squared_distance(points[p], others[k]))
        dist = np.sqrt(least)  # the least root is the root of the least square
        if dist < reach:
            nearest[p] = dist
    return nearest


@njit(cache=True)
def _nearest_in_cells(points, others, reach):
    nearest = np.full(len(points), np.inf)
    cells = grid(others, reach)
    found = np.empty(len(others), dtype=np.int64)
    for p in range(len(points)):
        for s in range(near(points, p, cells, found)):
            dist = np.sqrt(squared_distance(points[p], others[found[s]]))
            if dist < reach and dist < nearest[p]:
                nearest[p] = dist
    return nearest


def linked_labels(points: np.ndarray, reach: float) -> np.ndarray:
    """Label of each point: points within `reach` of each other share one, and so,
    transitively, do their chains; labels 0, 1, ... in the order of each group's
    lowest index (scipy's connected components of the pairs a k-d tree finds)."""
    return _linked_labels(np.ascontiguousarray(points, dtype=float), reach)


@njit(cache=True)
def _linked_labels(points, reach):
    n, d = points.shape
    parent = np.arange(n)
    cells = grid(points, reach)
    found = np.empty(n, dtype=np.int64)
    for p in range(n):
        for s in range(near(points, p, cells, found)):
            j = found[s]
            if j <= p:
                continue  # each pair once, from its lower index
            length2 = 0.0
            for axis in range(d):
                gap = points[p, axis] - points[j, axis]
                length2 += gap * gap
            if length2 <= reach * reach:
                a, b = _root(parent, p), _root(parent, j)
                parent[max(a, b)] = min(a, b)
    labels, named = np.empty(n, dtype=np.int64), np.full(n, -1)
    count = 0
    for p in range(n):
        root = _root(parent, p)
        if named[root] < 0:
            named[root] = count
            count += 1
        labels[p] = named[root]
    return labels


@njit(cache=True)
def _root(parent, node):
    """The root of `node`'s tree, halving the path on the way."""
    while parent[node] != node:
        parent[node] = parent[parent[node]]
        node = parent[node]
    return node
