"""The deformation's passage probe (control.deformation), compiled: its points along the
line to the waypoint and the tightest of them are numpy's, bit for bit."""

import numpy as np
import pytest

from socs_mj.control.deformation import DEAD_END, LOOKAHEAD_STEP, _free_line, _tightest

ARENA = np.array([6.0, 4.5])
CELL = 0.3


def _free_line_as_numpy(start, unit, length, clearance):
    steps = np.arange(0.0, length + DEAD_END + 1e-9, LOOKAHEAD_STEP)
    points = start + steps[:, None] * unit
    outside = ((points < 0.0) | (points >= ARENA)).any(axis=1)
    idx = (np.maximum(points, 0.0) / CELL).astype(int)
    cells = tuple(np.minimum(idx[:, a], n - 1) for a, n in enumerate(clearance.shape))
    stops = np.flatnonzero((clearance[cells] < CELL) | outside)
    end = steps[stops[0]] - DEAD_END if len(stops) else length
    return points[: np.count_nonzero(steps <= end)]


@pytest.mark.parametrize("seed", range(4))
def test_the_probes_points_stop_short_of_obstacles_and_the_arenas_edge(seed):
    rng = np.random.default_rng(seed)
    clearance = rng.uniform(0.0, 3.0, (20, 15)) * (rng.random((20, 15)) > 0.03 * seed)
    for _ in range(50):
        start = rng.uniform(0.0, ARENA)
        angle = rng.uniform(0.0, 2.0 * np.pi)
        unit = np.array([np.cos(angle), np.sin(angle)])
        length = rng.uniform(0.0, 6.0)
        got = _free_line(start, unit, length, ARENA, clearance, CELL)
        assert np.array_equal(got, _free_line_as_numpy(start, unit, length, clearance))


def test_the_tightest_point_is_the_first_of_the_least_width_under_the_limit():
    sides = np.array([[1.0, 2.0], [0.5, 1.0], [1.0, 0.5], [3.0, 3.0]])
    assert _tightest(sides, 2.0) == (1, 1.5)
    assert _tightest(sides, 1.5) == (-1, np.inf)
