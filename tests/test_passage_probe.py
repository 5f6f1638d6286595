"""The deformation's passage probe (control.deformation), compiled: its points along the
line to the waypoint are numpy's, and the tightest of them is the one a full probe of
every point's sides finds, bit for bit."""

import numpy as np
import pytest

from socs_mj.control.deformation import DEAD_END, LOOKAHEAD_STEP, _free_line, _narrowest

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


def _full_sides(points, normal, steps, obstacle, cell):
    """Every point's two free sides, each probed to its first hit (the probe as it was,
    before it stopped at what can no longer be the tightest)."""
    size = np.multiply(obstacle.shape, cell)
    sides = np.full((len(points), 2), steps[-1])
    for i, point in enumerate(points):
        for side, sign in enumerate((1.0, -1.0)):
            for step in steps:
                probe = point + (step if sign > 0 else -step) * normal
                cells = tuple(
                    min(int(max(x, 0.0) / cell), n - 1)
                    for x, n in zip(probe.tolist(), obstacle.shape, strict=True)
                )
                if ((probe < 0.0) | (probe >= size)).any() or obstacle[cells]:
                    sides[i, side] = step
                    break
    return sides


@pytest.mark.parametrize("seed", range(4))
def test_the_tightest_point_is_the_first_of_the_least_width_under_the_limit(seed):
    rng = np.random.default_rng(seed)
    clearance = np.full((20, 15), 3.0)
    obstacle = rng.random((60, 45)) < 0.02 * (seed + 1)
    steps = np.arange(1, 41) * 0.1
    found = 0
    for _ in range(50):
        start = rng.uniform(0.5, ARENA - 0.5)
        angle = rng.uniform(0.0, 2.0 * np.pi)
        unit = np.array([np.cos(angle), np.sin(angle)])
        back, ahead, limit = rng.uniform(0.0, 2.0), rng.uniform(0.0, 4.0), rng.uniform(1.0, 4.0)
        line, planner = (start, unit, back, ahead), (ARENA, clearance, CELL)
        width, middle, normal = _narrowest(line, planner, (obstacle, 0.1, steps), limit)
        behind = _free_line(start, -unit, back, *planner)[::-1]
        points = np.concatenate([behind, _free_line(start, unit, ahead, *planner)])
        assert np.array_equal(normal, np.array([-unit[1], unit[0]]))
        sides = _full_sides(points, normal, steps, obstacle, 0.1)
        widths = sides.sum(axis=1)
        under = np.flatnonzero(widths < limit)
        if not len(under):
            assert width == np.inf
            continue
        tightest = under[np.argmin(widths[under])]  # the first of the least
        assert width == widths[tightest]
        shift = 0.5 * (sides[tightest, 0] - sides[tightest, 1])
        assert np.array_equal(middle, points[tightest] + shift * normal)
        found += 1
    assert found > 10
