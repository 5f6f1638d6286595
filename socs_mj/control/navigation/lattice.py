"""The planar grid's building blocks (socs_mj.control.navigation.grid): the lengths of
its 8-connected steps (core.paths.LatticeWavefront searches the lattice), coarsening
the shared map onto it, the flock's footprint as a kernel, and a line of sight."""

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


def step_lengths(cell: float) -> tuple[float, float]:
    """The lengths of an axial and of a diagonal step between cells of side `cell`."""
    return cell * float(np.hypot(1, 0)), cell * float(np.hypot(1, 1))


def warm_up() -> None:
    """Compile the coarse distance update and the line of sight, or load them from
    numba's cache, before an episode's first plan."""
    coarse.warm_up()
    _in_sight(0.0, 0.0, 1.0, 1.0, 1.0, np.zeros((2, 2), dtype=bool))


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
