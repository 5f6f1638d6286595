"""The planar grid's building blocks (socs_mj.control.navigation.grid): its 8-connected
graph, coarsening the shared map onto it, the flock's footprint as a kernel, and a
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
    padded = np.zeros((shape[0] * factor, shape[1] * factor), dtype=bool)
    padded[: fine.shape[0], : fine.shape[1]] = fine
    blocks = padded.reshape(shape[0], factor, shape[1], factor)
    return np.count_nonzero(blocks, axis=(1, 3)) > fraction * factor * factor


def grid_edges(shape: tuple[int, int], cell: float):
    """8-connected edges (both directions) of a grid, with their lengths in metres and
    the two cells each one passes beside. A diagonal step is open only when both are:
    a path cutting the corner between two blocked cells is one no straight line (the
    waypoint's line of sight) can follow, and a flock planned through it stands still."""
    index = np.arange(shape[0] * shape[1]).reshape(shape)
    rows, cols, weights, side_a, side_b = [], [], [], [], []
    for dx, dy in ((1, 0), (0, 1), (1, 1), (1, -1)):
        a = index[max(0, -dx) : shape[0] - max(0, dx), max(0, -dy) : shape[1] - max(0, dy)]
        b = index[
            max(0, dx) : shape[0] + min(0, dx) or None, max(0, dy) : shape[1] + min(0, dy) or None
        ]
        a, b = a.ravel(), b.ravel()
        w = np.full(a.size, cell * np.hypot(dx, dy))
        ax, ay = np.unravel_index(a, shape)
        beside = (
            np.ravel_multi_index((ax + dx, ay), shape),
            np.ravel_multi_index((ax, ay + dy), shape),
        )
        rows += [a, b]
        cols += [b, a]
        weights += [w, w]
        side_a += [beside[0], beside[0]]
        side_b += [beside[1], beside[1]]
    edges = rows, cols, weights, side_a, side_b
    rows, cols, weights, side_a, side_b = (np.concatenate(e) for e in edges)
    return rows, cols, weights, (side_a, side_b)


def open_edge_weights(base, ends, sides, blocked: np.ndarray, cost: np.ndarray) -> np.ndarray:
    """Edge lengths (`base`) times the costlier end's squeeze `cost`; inf for an edge
    that leaves the open cells or passes beside a blocked one (`ends`, `sides`: the
    cells of each edge, in the graph's order). Compiled: a large arena's grid has a
    hundred thousand edges, weighed again whenever the map gains an obstacle cell."""
    blocked = np.ascontiguousarray(blocked).ravel()
    cost = np.ascontiguousarray(cost, dtype=float).ravel()
    return _open_edge_weights(base, ends[0], ends[1], sides[0], sides[1], blocked, cost)


@njit(cache=True)
def _open_edge_weights(base, rows, cols, side_a, side_b, blocked, cost):
    weights = np.empty(len(base))
    for e in range(len(base)):
        a, b = rows[e], cols[e]
        if blocked[a] or blocked[b] or blocked[side_a[e]] or blocked[side_b[e]]:
            weights[e] = np.inf
        else:
            weights[e] = base[e] * max(cost[a], cost[b])
    return weights


def warm_up() -> None:
    """Compile the edge weights, the coarse distance update and the line of sight, or
    load them from numba's cache, before an episode's first plan."""
    coarse.warm_up()
    one, edge = np.zeros(1, dtype=np.int64), np.ones(1)
    _open_edge_weights(edge, one, one, one, one, np.zeros(1, dtype=bool), edge)
    _in_sight(0.0, 0.0, 1.0, 1.0, 1.0, np.zeros((2, 2), dtype=bool))


def sides_in_graph_order(graph, rows, cols, sides) -> tuple[np.ndarray, np.ndarray]:
    """The edges' side cells in the order of the CSR graph's data."""
    order = np.lexsort((cols, rows))  # CSR with sorted indices: by row, then column
    return sides[0][order], sides[1][order]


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


def disc_kernel(radius_cells: float) -> np.ndarray:
    r = int(np.ceil(radius_cells))
    x, y = np.mgrid[-r : r + 1, -r : r + 1]
    return (x * x + y * y <= radius_cells * radius_cells).astype(float)
