"""Waypoints around mapped obstacles (control.navigation.grid.GridNavigator), the
coarse obstacle cells and distances the planners keep (control.navigation.coarse),
and the voxel planner's nearest open voxel."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from socs_mj.control.navigation.coarse import CoarseObstacles
from socs_mj.control.navigation.grid import GridNavigator as Navigator
from socs_mj.control.navigation.lattice import coarsen, descend, disc_kernel, in_sight
from socs_mj.control.navigation.protocol import Clearance, any_blocks
from socs_mj.control.navigation.voxel import COARSE, VOXEL, VoxelMap, VoxelNavigator
from socs_mj.control.perception import SharedMap

SIZE = (10.0, 10.0)
INFLATION = 0.4
START = np.array([5.0, 4.5])
GOAL = np.array([5.0, 8.5])


def mark_box(shared: SharedMap, x0: float, y0: float, x1: float, y1: float) -> None:
    """Mark the fine cells of the box [x0, x1] x [y0, y1] as obstacle."""
    ix0, ix1, iy0, iy1 = (int(round(v / shared.cell)) for v in (x0, x1, y0, y1))
    shared.obstacle[ix0:ix1, iy0:iy1] = True
    shared.version += 1


def u_shaped_map() -> SharedMap:
    """A cup open toward the start (south), its bottom between start and goal."""
    shared = SharedMap(SIZE, max_range=3.0)
    mark_box(shared, 3.0, 6.0, 7.0, 6.3)  # bottom of the cup, across the way
    mark_box(shared, 3.0, 3.0, 3.3, 6.3)  # west arm
    mark_box(shared, 6.7, 3.0, 7.0, 6.3)  # east arm
    return shared


def test_free_map_waypoint_is_the_goal():
    nav = Navigator(SharedMap(SIZE, max_range=3.0))
    np.testing.assert_array_equal(nav.waypoint(START, GOAL, INFLATION), GOAL)
    assert nav.path_length(START, GOAL, INFLATION) == pytest.approx(np.linalg.norm(GOAL - START))


def walk(nav: Navigator, start: np.ndarray, goal: np.ndarray, inflation=INFLATION) -> np.ndarray:
    """Points visited moving 0.2 m toward the current waypoint per iteration (8 per move)."""
    position, points = np.asarray(start, float), [np.asarray(start, float)]
    for _ in range(300):
        if np.linalg.norm(position - goal) < 0.2:
            break
        offset = nav.waypoint(position, goal, inflation) - position
        step = offset * min(1.0, 0.2 / max(np.linalg.norm(offset), 1e-12))
        points += [position + t * step for t in np.linspace(0.0, 1.0, 9)[1:]]
        position = position + step
    return np.array(points)


def test_waypoint_leads_out_of_a_u_shaped_trap():
    shared = u_shaped_map()
    nav = Navigator(shared)
    assert np.linalg.norm(nav.waypoint(START, GOAL, INFLATION) - GOAL) > 1.0
    path = walk(nav, START, GOAL)
    assert np.linalg.norm(path[-1] - GOAL) < 0.2
    assert not shared.obstacle[shared.cells_of(path)].any()
    clearance = np.linalg.norm(path[:, None] - shared.obstacle_points()[None], axis=2).min()
    assert clearance > 0.5 * INFLATION


def test_walk_toward_waypoints_stays_out_of_blocked_cells():
    nav = Navigator(u_shaped_map())
    path = walk(nav, START, GOAL)
    blocked = nav.blocked(INFLATION)
    entered = [p for p in path if blocked[nav.cell_of(p)]]
    assert not entered, entered[:3]


def test_waypoint_from_within_the_inflation_does_not_cut_through_the_obstacle():
    # 0.15 m below the bottom of the cup: inside the inflated zone, not inside the obstacle.
    shared = u_shaped_map()
    nav = Navigator(shared)
    start = np.array([5.0, 5.85])
    assert not shared.obstacle[shared.cells_of(start[None])][0]
    waypoint = nav.waypoint(start, GOAL, INFLATION)
    segment = start + np.linspace(0.0, 1.0, 200)[:, None] * (waypoint - start)
    assert not shared.obstacle[shared.cells_of(segment)].any(), waypoint
    assert np.isfinite(nav.path_length(start, GOAL, INFLATION))
    assert nav.reachable(start, INFLATION)[nav.cell_of(GOAL)]


def test_path_length_is_at_least_the_straight_line():
    nav = Navigator(u_shaped_map())
    straight = float(np.linalg.norm(GOAL - START))
    length = nav.path_length(START, GOAL, INFLATION)
    assert np.isfinite(length)
    # Out of the cup (1.5 m down to its mouth) and around an arm: far longer than 4 m.
    assert length >= straight + 3.0


def test_reachable_excludes_an_enclosed_region():
    shared = SharedMap(SIZE, max_range=3.0)
    mark_box(shared, 2.0, 2.0, 6.0, 2.3)
    mark_box(shared, 2.0, 5.7, 6.0, 6.0)
    mark_box(shared, 2.0, 2.0, 2.3, 6.0)
    mark_box(shared, 5.7, 2.0, 6.0, 6.0)
    nav = Navigator(shared)
    outside = nav.reachable(np.array([8.0, 8.0]), 0.2)
    inside = nav.reachable(np.array([4.0, 4.0]), 0.2)
    assert outside[nav.cell_of((8.0, 8.0))] and outside[nav.cell_of((0.5, 9.5))]
    assert not outside[nav.cell_of((4.0, 4.0))]
    assert inside[nav.cell_of((4.0, 4.0))] and not inside[nav.cell_of((8.0, 8.0))]
    assert not (inside & outside).any()
    assert np.isinf(nav.path_length(np.array([4.0, 4.0]), np.array([8.0, 8.0]), 0.2))


def gap_map() -> SharedMap:
    """A wall across y = 5 with a 1 m gap at x = 5 and a 2 m opening at its east end."""
    shared = SharedMap(SIZE, max_range=3.0)
    mark_box(shared, 0.0, 5.0, 4.5, 5.3)
    mark_box(shared, 5.5, 5.0, 8.0, 5.3)
    return shared


def test_a_flock_with_a_least_clearance_squeezes_through_the_gap():
    start, goal = np.array([5.0, 3.0]), np.array([5.0, 7.5])
    wide = Navigator(gap_map())  # 1 m clearance closes the 1 m gap: detour east
    assert wide.waypoint(start, goal, 1.0)[0] > 6.5
    squeezer, squeeze = Navigator(gap_map()), Clearance(1.0, least=0.3)
    detour = wide.path_length(start, goal, 1.0)
    through = squeezer.path_length(start, goal, squeeze)
    assert through < detour
    walked = walk(squeezer, start, goal, squeeze)
    assert np.linalg.norm(walked[-1] - goal) < 0.2
    assert np.abs(walked[:, 0] - 5.0).max() < 1.0  # it never went round the east end


def staircase_map(nav_factor: int, cells: int) -> SharedMap:
    """A wall of coarse cells that touch only at their corners, along x + y = 9.9 m."""
    shared = SharedMap(SIZE, max_range=3.0)
    for i in range(cells):
        j = 33 - i
        shared.obstacle[
            i * nav_factor : (i + 1) * nav_factor, j * nav_factor : (j + 1) * nav_factor
        ] = True
    shared.version += 1
    return shared


def test_no_path_slips_between_cells_that_touch_at_a_corner():
    factor = Navigator(SharedMap(SIZE, max_range=3.0)).factor
    start, goal = np.array([2.0, 2.0]), np.array([8.0, 8.0])
    closed = Navigator(staircase_map(factor, 34))  # corner to corner across the map
    assert not closed.can_reach(start, goal, 0.05)
    open_end = Navigator(staircase_map(factor, 28))  # leaves 1.8 m open at the south-east
    length = open_end.path_length(start, goal, 0.05)
    assert np.isfinite(length) and length > np.linalg.norm(goal - start) + 2.0
    walked = walk(open_end, start, goal, 0.05)
    assert np.linalg.norm(walked[-1] - goal) < 0.2
    assert walked[:, 0].max() > 8.0  # round the open end, not through the staircase


@pytest.mark.parametrize("size", [(10.0, 10.0), (6.0, 4.0, 3.0)])
def test_coarse_distances_kept_up_to_date_are_the_full_transform(size):
    """Hits a few at a time (folded in), many at once, and a direct edit of the map
    (recomputed): always the transform of the coarse cells computed afresh."""
    rng = np.random.default_rng(3)
    shared = SharedMap(size, max_range=3.0)
    shape = tuple(int(np.ceil(n / 3)) for n in shared.shape)
    obstacles = CoarseObstacles(shared, 3, shape)
    directions = rng.normal(size=(8, len(size)))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    for scan in range(30):
        if scan == 20:
            shared.obstacle[(slice(0, 5),) * len(size)] = True
            shared.version += 1
        robots = 1 + (scan % 10 == 5) * 20  # now and then many hits at once
        origins = rng.uniform(0.5, np.asarray(size) - 0.5, size=(robots, len(size)))
        shared.integrate_rays(origins, directions, rng.uniform(0.2, 2.9, (robots, 8)))
        before = obstacles.cells
        changed = obstacles.refresh()
        cells = any_blocks(shared.obstacle, 3, shape)
        assert np.array_equal(obstacles.cells, cells)
        assert changed == (not np.array_equal(before, cells))
        assert np.array_equal(obstacles.distance, ndimage.distance_transform_edt(~cells))


@pytest.mark.parametrize("footprint_cells", [0.5, 3.2, 7.9])
def test_uncovered_counts_the_disc_as_a_convolution_would(footprint_cells):
    """Counted at the asked cells only, the values are the whole-grid convolution's,
    bit for bit, at the arena's edges too."""
    nav = Navigator(SharedMap(SIZE, max_range=3.0))
    unexplored = np.random.default_rng(3).random(nav.shape) < 0.4
    cells = np.argwhere(np.ones(nav.shape, dtype=bool))
    full = ndimage.convolve(unexplored.astype(float), disc_kernel(footprint_cells), mode="constant")
    counted = nav.uncovered(unexplored, footprint_cells, cells)
    assert np.array_equal(counted, full[tuple(cells.T)])
    assert counted.max() > counted.min()


def test_nearest_open_voxel_is_the_transforms_choice():
    """Whether one voxel is nearest or several are, the nearest open voxel is the one
    scipy's transform picks."""
    rng = np.random.default_rng(5)
    nav = VoxelNavigator(VoxelMap((6.0, 4.8, 3.6), 3.0, VOXEL, COARSE))
    for trial in range(40):
        blocked = rng.random(nav.shape) < (0.9 if trial % 2 else 0.4)
        _, nearest = ndimage.distance_transform_edt(blocked, return_indices=True)
        for cell in map(tuple, np.argwhere(blocked)[:20]):
            expected = tuple(int(axis[cell]) for axis in nearest)
            assert nav.nearest_open(cell, blocked, trial.to_bytes(2, "little")) == expected


def test_a_navigator_kept_across_map_updates_answers_as_a_fresh_one():
    """Its caches (blocked grids, squeeze costs, wavefronts, nearest open cells) follow
    the map as it fills in scan by scan, and the keep-out as it moves: every answer is
    a navigator's built on the map as it stands, bit for bit."""
    rng = np.random.default_rng(7)
    shared = SharedMap(SIZE, max_range=3.0)
    kept = Navigator(shared)
    directions = rng.normal(size=(3, 2))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    points = rng.uniform(0.5, 9.5, size=(6, 2))
    for scan in range(40):  # a third of the cells blocked by the end
        origins = rng.uniform(1.0, 9.0, size=(1, 2))
        shared.integrate_rays(origins, directions, rng.uniform(0.3, 2.9, (1, 3)))
        fresh = Navigator(shared)
        keep_out = (((5.0, 5.0), 1.0),) if scan % 10 > 5 else ()
        start, goal = rng.uniform(0.5, 9.5, size=(2, 2))
        for clearance in (Clearance(0.6, 0.4, keep_out), Clearance(0.4), Clearance(0.7, 0.7)):
            for nav in (kept, fresh):  # the kept one first: its caches answer
                answers = [
                    nav.waypoint(start, goal, clearance),
                    nav.travel(start, points, clearance),
                    nav.can_reach(start, goal, clearance),
                    nav.open_point(goal, clearance),
                    nav.blocked(clearance),
                ]
                if nav is kept:
                    expected = answers
            for got, want in zip(expected, answers, strict=True):
                assert np.array_equal(got, want)


@pytest.mark.parametrize("dims", [2, 3])
def test_no_travel_falls_below_its_floor(dims):
    """Navigator.travel_floor, which spares the explorer the searches to clusters not
    worth a goal, lies under every travel cost: squeezed or not, from a start in a
    blocked cell, to points off the grid."""
    rng = np.random.default_rng(11)
    if dims == 2:
        shared = SharedMap(SIZE, max_range=3.0)
        nav, clearances = Navigator(shared), (Clearance(0.6, 0.3, (((5.0, 5.0), 1.0),)), 0.2)
    else:
        shared = VoxelMap((12.0, 8.0, 8.0), 3.0, VOXEL, COARSE)
        nav, clearances = VoxelNavigator(shared), (Clearance(0.6, 0.3), 0.2)
    size = np.multiply(shared.shape, shared.cell)
    directions = rng.normal(size=(6, dims))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    checked = 0
    for scan in range(30):
        if scan % dims == 0:  # the voxels' fewer, as each hit closes more of them
            origins = rng.uniform(0.5, size - 0.5, size=(1, dims))
            shared.integrate_rays(origins, directions, rng.uniform(0.3, 2.9, (1, 6)))
        start = rng.uniform(0.8, size - 0.8)
        points = rng.uniform(-1.0, size + 1.0, size=(12, dims))
        for clearance in clearances:
            travel = nav.travel(start, points, clearance)
            assert (travel >= nav.travel_floor(start, points)).all()
            checked += np.isfinite(travel).sum()
    assert checked > 150  # of 720: most of the plane, a share of the volume, reached


@pytest.mark.parametrize("size", [(200, 200), (31, 17)])
def test_coarse_cells_count_their_set_fine_cells_as_numpy_did(size):
    """coarsen's compiled count over the blocks, past the fine grid's edge too."""
    rng = np.random.default_rng(2)
    fine = rng.random(size) < 0.4
    shape = tuple(-(-n // 3) for n in size)
    padded = np.zeros((shape[0] * 3, shape[1] * 3), dtype=bool)
    padded[: size[0], : size[1]] = fine
    counts = np.count_nonzero(padded.reshape(shape[0], 3, shape[1], 3), axis=(1, 3))
    for fraction in (0.0, 0.2, 0.5, 0.9):
        assert np.array_equal(coarsen(fine, 3, shape, fraction), counts > fraction * 9)


def _descend_as_numpy(start, cell, distance, hard, sight, size, lookahead, every):
    """The descent as GridNavigator.waypoint walked it with numpy before it was compiled."""

    def centre(c):
        return (np.asarray(c, dtype=float) + 0.5) * size

    x, y = cell
    downhill = sorted(
        (distance[i, j], (i, j))
        for i in range(max(x - 1, 0), min(x + 2, distance.shape[0]))
        for j in range(max(y - 1, 0), min(y + 2, distance.shape[1]))
        if distance[i, j] < distance[cell]
    )
    sees = [c for _, c in downhill if in_sight(start, centre(c), size, hard)]
    best = centre(sees[0] if sees else cell)
    for step in range(1, lookahead + 1):
        x0, y0 = max(cell[0] - 1, 0), max(cell[1] - 1, 0)
        window = distance[x0 : cell[0] + 2, y0 : cell[1] + 2]
        dx, dy = divmod(int(np.argmin(window)), window.shape[1])
        if not window[dx, dy] < distance[cell]:
            break
        cell = (x0 + dx, y0 + dy)
        if step % every == 0:
            if not in_sight(start, centre(cell), size, sight):
                break
            best = centre(cell)
    return best


@pytest.mark.parametrize("seed", range(5))
def test_the_compiled_descent_is_numpys(seed):
    """Ties (whole-number costs, from a goal cell), cut-off cells (inf) and blocked
    lines of sight."""
    rng = np.random.default_rng(seed)
    goal = rng.integers(0, 15, 2)
    distance = np.abs(np.indices((15, 15)) - goal[:, None, None]).sum(axis=0).astype(float)
    distance[rng.random(distance.shape) < 0.1] = np.inf
    hard = rng.random(distance.shape) < 0.05 * seed
    sight = hard | (rng.random(distance.shape) < 0.05)
    for cell in map(tuple, rng.integers(0, 15, (20, 2))):
        start = (np.asarray(cell) + rng.random(2)) * 0.3
        args = start, cell, distance, hard, sight, 0.3, 12, 2
        assert np.array_equal(descend(*args), _descend_as_numpy(*args))
