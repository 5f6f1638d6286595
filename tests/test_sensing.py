"""Rangefinders against analytic ray casts, the shared map and particle sensing."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from socs_mj.config import parse_scenario
from socs_mj.control.perception import ParticleMemory, SharedMap
from socs_mj.core.geometry import distance_to_polygon, signed_distance_to_polygon
from socs_mj.sim.physics import SocsPhysics

RANGE = 3.0
RAYS = 16
ARENA = (6.0, 6.0)
SQUARE = [(3.5, 3.0), (4.5, 3.0), (4.5, 4.0), (3.5, 4.0)]
SCENARIO = f"""
name = "sensing"
[arena]
size = [{ARENA[0]}, {ARENA[1]}]
[robots]
count = 2
[robots.sensors]
obstacle_range = {RANGE}
particle_range = 2.0
rays = {RAYS}
[depot]
center = [5.0, 0.8]
size = [1.5, 1.0]
[goal]
center = [1.5, 5.0]
radius = 0.8
[particles]
motion = "static"
[[particles.points]]
position = [0.5, 0.5]
[[particles.points]]
position = [0.5, 1.0]
[[obstacles]]
polygon = {[list(v) for v in SQUARE]}
"""

ANGLES = 2 * np.pi * np.arange(RAYS) / RAYS
DIRECTIONS = np.stack([np.cos(ANGLES), np.sin(ANGLES)], axis=1)


def surfaces() -> list[tuple[np.ndarray, np.ndarray]]:
    """Every segment a ray can hit: the square's edges and the arena walls' inner faces."""
    sx, sy = ARENA
    corners = [(0, 0), (sx, 0), (sx, sy), (0, sy)]
    segments = []
    for poly in (SQUARE, corners):
        for k in range(len(poly)):
            segments.append((np.array(poly[k], float), np.array(poly[(k + 1) % len(poly)], float)))
    return segments


def ray_distance(origin: np.ndarray, direction: np.ndarray) -> float:
    """Distance from `origin` along `direction` to the nearest surface (inf if none)."""
    best = math.inf
    for a, b in surfaces():
        edge = b - a
        matrix = np.array([direction, -edge]).T
        if abs(np.linalg.det(matrix)) < 1e-12:
            continue
        t, u = np.linalg.solve(matrix, a - origin)
        if t > 1e-9 and -1e-12 <= u <= 1 + 1e-12:
            best = min(best, t)
    return best


def surface_distance(points: np.ndarray) -> np.ndarray:
    """Distance from each point to the nearest obstacle or wall surface."""
    sx, sy = ARENA
    walls = np.minimum.reduce([points[:, 0], sx - points[:, 0], points[:, 1], sy - points[:, 1]])
    return np.minimum(distance_to_polygon(points, SQUARE), np.abs(walls))


@pytest.fixture(scope="module")
def physics() -> SocsPhysics:
    return SocsPhysics.from_scenario(parse_scenario(SCENARIO, source="sensing.toml"))


def place(physics: SocsPhysics, robots, particles) -> np.ndarray:
    """Put robots and particles at rest at the given positions; return the new ranges."""
    physics.data.qvel[:] = 0.0
    physics.data.ctrl[:] = 0.0
    physics.robot_qpos[:] = robots
    physics.particle_qpos[:] = particles
    mujoco.mj_forward(physics.model.ptr, physics.data.ptr)
    return physics.ranges().copy()


def assert_matches_geometry(ranges: np.ndarray, robot_xy: np.ndarray, atol: float = 1e-4):
    """Each ray reads the analytic distance to the nearest surface, or 'no hit' beyond range."""
    for i, origin in enumerate(robot_xy):
        for k, direction in enumerate(DIRECTIONS):
            expected = ray_distance(origin, direction)
            reading = ranges[i, k]
            if expected < RANGE - 1e-3:
                assert reading == pytest.approx(expected, abs=atol), (i, k, origin)
            elif expected > RANGE + 1e-3:
                assert reading == -1.0 or reading >= RANGE - 1e-9, (i, k, origin, reading)


FAR_PARTICLES = [[0.5, 0.5], [0.5, 1.0]]
POSITIONS = [
    [[2.0, 2.0], [1.0, 4.5]],
    [[2.8, 3.5], [5.3, 3.5]],
    [[4.0, 2.2], [4.0, 5.0]],
    [[0.6, 0.6], [5.4, 5.4]],
]


@pytest.mark.parametrize("robots", POSITIONS)
def test_rangefinders_match_analytic_distances(physics, robots):
    ranges = place(physics, robots, FAR_PARTICLES)
    assert ranges.shape == (2, RAYS)
    assert_matches_geometry(ranges, np.asarray(robots, float))
    # The layouts make both kinds of ray occur: hits and rays that see nothing in range.
    hits = (ranges >= 0) & (ranges < RANGE - 1e-6)
    assert hits.any() and (~hits).any()


def test_particles_and_robots_are_transparent_to_rays(physics):
    # Robot 0 at (2, 3.5): ray 0 (east) to the square, ray 4 (north) and 8 (west) to walls.
    # Robot 1 sits on ray 8, particles on rays 0 and 4.
    robots = [[2.0, 3.5], [1.2, 3.5]]
    particles = [[2.7, 3.5], [2.0, 4.3]]
    ranges = place(physics, robots, particles)
    assert ranges[0, 0] == pytest.approx(1.5, abs=1e-4)
    assert ranges[0, 4] == pytest.approx(2.5, abs=1e-4)
    assert ranges[0, 8] == pytest.approx(2.0, abs=1e-4)
    assert ranges[1, 0] == pytest.approx(2.3, abs=1e-4)  # through robot 0 and a particle
    assert_matches_geometry(ranges, np.asarray(robots, float))


def integrated_map(physics) -> tuple[SharedMap, list[tuple[np.ndarray, np.ndarray]]]:
    """A map built from the scans at every layout of POSITIONS, and those scans."""
    shared = SharedMap(ARENA, RANGE)
    scans = []
    for robots in POSITIONS:
        ranges = place(physics, robots, FAR_PARTICLES)
        shared.integrate_rays(np.asarray(robots, float), DIRECTIONS, ranges)
        scans.append((np.asarray(robots, float), ranges))
    return shared, scans


def test_shared_map_marks_obstacles_only_on_surfaces(physics):
    shared, _ = integrated_map(physics)
    obstacle = shared.obstacle_points()
    assert len(obstacle) > 0
    assert surface_distance(obstacle).max() <= shared.cell + 1e-9
    # The square itself was hit, not only the walls.
    assert (distance_to_polygon(obstacle, SQUARE) <= shared.cell).sum() >= 3


def test_shared_map_marks_free_cells_along_rays(physics):
    shared, scans = integrated_map(physics)
    centres = shared.cell_centres(*np.indices(shared.shape)).reshape(-1, 2)
    checked = 0
    for origins, ranges in scans:
        for i, origin in enumerate(origins):
            for k, direction in enumerate(DIRECTIONS):
                reach = ranges[i, k] if 0 <= ranges[i, k] < RANGE - 1e-6 else RANGE
                offset = centres - origin
                along = offset @ direction
                across = np.abs(offset[:, 0] * direction[1] - offset[:, 1] * direction[0])
                # Cells the ray runs through near their centre, clear of both ends.
                crossed = (along > 0.15) & (along < reach - 0.15) & (across < shared.cell / 10)
                ix, iy = shared.cells_of(centres[crossed])
                assert shared.free[ix, iy].all(), (i, k, origin)
                checked += int(crossed.sum())
    assert checked > 200
    free = shared.cell_centres(*np.nonzero(shared.free))
    assert (signed_distance_to_polygon(free, SQUARE) > -shared.cell).all()


def test_shared_map_ignores_particles_and_robots_in_front_of_rays(physics):
    robots = [[2.0, 3.5], [1.2, 3.5]]
    particles = [[2.7, 3.5], [2.0, 4.3]]
    ranges = place(physics, robots, particles)
    shared = SharedMap(ARENA, RANGE)
    shared.integrate_rays(np.asarray(robots, float), DIRECTIONS, ranges)
    obstacle = shared.obstacle_points()
    assert len(obstacle)
    for thing in [*particles, robots[1]]:
        assert np.linalg.norm(obstacle - thing, axis=1).min() > 0.3
    assert shared.free[shared.cells_of(np.asarray(particles))].all()


def test_particle_memory_senses_only_within_range():
    memory = ParticleMemory(4, sensing_range=2.0)
    robots = np.array([[0.0, 0.0], [10.0, 0.0]])
    particles = np.array([[1.9, 0.0], [0.0, -2.1], [12.0, 1.0], [5.0, 5.0]])
    sensed = memory.sense(robots, particles)
    np.testing.assert_array_equal(sensed, [True, False, False, False])
    np.testing.assert_array_equal(memory.known, [True, False, False, False])
    np.testing.assert_array_equal(memory.position[0], particles[0])
    np.testing.assert_array_equal(memory.position[1:], 0.0)
    # A robot coming closer senses the others; the far one stays unknown.
    moved = np.array([[0.0, -0.5], [11.0, 0.5]])
    sensed = memory.sense(moved, particles)
    np.testing.assert_array_equal(sensed, [True, True, True, False])
    np.testing.assert_array_equal(memory.known, [True, True, True, False])


def test_particles_a_robot_outside_the_flock_pushes_do_not_count_as_moving_on_their_own():
    """A recruit ploughing through a static load knocks its particles about; taken for
    their own speed, they made the flock let its load go (generated `static-4`)."""
    flock_robot, recruit = [0.0, 0.0], [0.6, 0.0]
    before = np.array([[0.75, -0.1], [0.8, 0.0], [0.75, 0.1]])  # touching the recruit
    after = before + [0.1, 0.0]  # 0.5 m/s in one 0.2 s tick
    speeds = []
    for every_robot in (None, np.array([flock_robot, recruit])):
        memory = ParticleMemory(3, sensing_range=2.0, dt=0.2, contact=0.31)
        for particles in (before, after):
            memory.sense(np.array([flock_robot]), particles, every_robot)
        speeds.append(memory.top_speed)
    assert speeds[0] == pytest.approx(0.5)  # the flock's robots alone: taken as their own
    assert speeds[1] == 0.0


def test_step_computes_sensors_at_the_latest_position(physics):
    # Robot 0 drives east along y = 3.5 toward the square's west face (x = 3.5).
    place(physics, [[1.0, 3.5], [1.0, 1.0]], FAR_PARTICLES)
    physics.robot_ctrl[:] = [[0.5, 0.0], [0.0, 0.0]]
    start = physics.robot_qpos[0, 0]
    for _ in range(5):
        physics.step(10)
        xy = physics.robot_qpos.copy()
        assert physics.ranges()[0, 0] == pytest.approx(3.5 - xy[0, 0], abs=1e-3)
        assert_matches_geometry(physics.ranges(), xy, atol=1e-3)
    assert physics.robot_qpos[0, 0] - start > 0.15  # it really moved


def _within(cells: np.ndarray, points: np.ndarray, reach: float) -> np.ndarray:
    gaps = np.linalg.norm(cells[:, None] - points[None], axis=2).min(axis=1)
    return cells[gaps <= reach]


def test_obstacle_points_near_some_points_are_every_cell_within_reach():
    """A wall sweep asks for the obstacle cells near its slots every control tick; the
    box it gets must hold every cell within reach, in the whole grid's order."""
    shared = SharedMap((6.0, 5.0), max_range=3.0)
    rng = np.random.default_rng(1)
    shared.obstacle[rng.random(shared.shape) < 0.05] = True
    shared.obstacle[0, :] = True
    for _ in range(50):
        points = rng.uniform(-0.5, 6.5, (int(rng.integers(1, 5)), 2))
        reach = float(rng.uniform(0.0, 2.0))
        every, boxed = shared.obstacle_points(), shared.obstacle_points(points, reach)
        np.testing.assert_array_equal(_within(boxed, points, reach), _within(every, points, reach))
    assert len(shared.obstacle_points(np.array([[3.0, 2.5]]), 0.5)) < len(every) / 10


def test_a_points_cell_is_the_one_cells_of_gives():
    """SharedMap.cell_of, on plain floats, off the map's edges too."""
    shared = SharedMap((4.0, 3.0), max_range=3.0)
    for point in np.random.default_rng(0).uniform(-0.5, 4.5, size=(200, 2)):
        assert shared.cell_of(point) == tuple(int(a[0]) for a in shared.cells_of(point[None]))


def test_kept_clusters_follow_the_memory_and_the_exclusion():
    """ParticleMemory.clusters keeps its last clusters for the same particles at the
    same places, and only for them."""
    memory = ParticleMemory(3, sensing_range=2.0)
    memory.known[:] = True
    memory.position[:] = [[0.0, 0.0], [0.5, 0.0], [5.0, 5.0]]
    none = np.zeros(3, dtype=bool)
    assert [c.count for c in memory.clusters(none)] == [2, 1]
    assert [c.count for c in memory.clusters(none)] == [2, 1]
    memory.position[2] = [0.9, 0.0]  # joins the others
    clusters = memory.clusters(none)
    assert [c.count for c in clusters] == [3]
    assert np.array_equal(clusters[0].centre, memory.position.mean(axis=0))
    assert [c.count for c in memory.clusters(np.array([False, False, True]))] == [2]
