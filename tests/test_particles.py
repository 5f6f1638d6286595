"""Particle behaviour on hand-made states (socs_mj.sim.particles.ParticleSwarm)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from socs_mj.config import parse_scenario
from socs_mj.sim.neighbours import Reach, swarm_sums
from socs_mj.sim.particles import ParticleSwarm

MAX_SPEED = 0.3
FLEE = 0.8


def scenario(motion: str = "pso"):
    return parse_scenario(
        f"""
name = "swarm"
[arena]
size = [10.0, 10.0]
[robots]
count = 2
[depot]
center = [8.5, 1.0]
size = [1.5, 1.0]
[goal]
center = [2.0, 8.0]
radius = 1.0
[particles]
motion = "{motion}"
max_speed = {MAX_SPEED}
flee_radius = {FLEE}
[[particles.clusters]]
center = [3.0, 3.0]
count = 4
spread = 0.5
[[obstacles]]
polygon = [[6.0, 6.0], [7.0, 6.0], [7.0, 7.0], [6.0, 7.0]]
""",
        source="swarm.toml",
    )


def swarm(seed: int = 0, motion: str = "pso") -> ParticleSwarm:
    return ParticleSwarm(scenario(motion), np.random.default_rng(seed))


FAR_ROBOT = np.array([[9.0, 9.0]])
STILL = np.zeros((1, 2))


def one(swarm_: ParticleSwarm, pos, robots=FAR_ROBOT, robot_vel=None) -> np.ndarray:
    """Desired velocity of a single particle at rest at `pos`."""
    robots = np.asarray(robots, float)
    robot_vel = np.zeros_like(robots) if robot_vel is None else np.asarray(robot_vel, float)
    return swarm_.velocities(np.array([pos], float), np.zeros((1, 2)), robots, robot_vel)[0]


def test_speed_never_exceeds_the_limit():
    rng = np.random.default_rng(7)
    s = swarm(1)
    for _ in range(20):
        pos = rng.uniform([0.2, 0.2], [5.5, 9.8], size=(40, 2))
        vel = rng.normal(0.0, 2.0, size=(40, 2))
        robots = rng.uniform(0.2, 9.8, size=(6, 2))
        robot_vel = rng.normal(0.0, 1.0, size=(6, 2))
        out = s.velocities(pos, vel, robots, robot_vel)
        assert out.shape == (40, 2)
        assert np.isfinite(out).all()
        assert np.linalg.norm(out, axis=1).max() <= MAX_SPEED * (1 + 1e-9)


@pytest.mark.parametrize("angle", np.linspace(0.0, 2 * math.pi, 8, endpoint=False))
def test_particle_flees_a_close_robot(angle):
    particle = np.array([3.0, 3.0])
    toward = np.array([math.cos(angle), math.sin(angle)])
    velocity = one(swarm(2), particle, robots=[particle + 0.3 * toward])
    assert velocity @ -toward > 0.05


def test_particle_out_of_flee_radius_barely_moves():
    velocity = one(swarm(2), [3.0, 3.0], robots=[[3.0 + FLEE + 0.5, 3.0]])
    assert np.linalg.norm(velocity) < 0.1


@pytest.mark.parametrize(
    ("pos", "away"),
    [
        ([0.1, 5.0], [1, 0]),  # west wall
        ([9.9, 5.0], [-1, 0]),  # east wall
        ([5.0, 0.1], [0, 1]),  # south wall
        ([3.0, 9.9], [0, -1]),  # north wall
        ([5.85, 6.5], [-1, 0]),  # west face of the obstacle
        ([6.5, 7.15], [0, 1]),  # north face of the obstacle
    ],
)
def test_particle_moves_away_from_walls_and_obstacles(pos, away):
    velocity = one(swarm(3), pos)
    assert velocity @ np.asarray(away, float) > 0.05


def test_static_particles_do_not_move_by_themselves():
    s = swarm(4, motion="static")
    pos = np.array([[3.0, 3.0], [0.05, 5.0], [5.9, 6.5]])
    vel = np.array([[0.2, 0.0], [0.0, 0.1], [0.0, 0.0]])
    out = s.velocities(pos, vel, np.array([[3.1, 3.0]]), np.array([[0.5, 0.0]]))
    np.testing.assert_array_equal(out, np.zeros_like(pos))


def test_same_seed_same_velocities_different_seed_different():
    rng = np.random.default_rng(11)
    pos = rng.uniform(2.0, 4.0, size=(12, 2))
    vel = rng.normal(0.0, 0.1, size=(12, 2))
    robots = np.array([[3.0, 3.0], [3.5, 2.5]])
    robot_vel = np.array([[0.2, 0.1], [0.2, 0.0]])
    a, b, c = swarm(5), swarm(5), swarm(6)
    for _ in range(3):
        va = a.velocities(pos, vel, robots, robot_vel)
        vb = b.velocities(pos, vel, robots, robot_vel)
        vc = c.velocities(pos, vel, robots, robot_vel)
        np.testing.assert_array_equal(va, vb)
        assert not np.allclose(va, vc)


def _crowd(rng, m: int, n: int, dims: int, side: float):
    """Particles and robots scattered densely enough that most have neighbours."""
    pos, robots = rng.uniform(0.0, side, (m, dims)), rng.uniform(0.0, side, (n, dims))
    return pos, rng.normal(0.0, 0.2, (m, dims)), robots, rng.normal(0.0, 0.3, (n, dims))


REACH = Reach(1.0, 2.0, 0.3, 0.15, FLEE, MAX_SPEED, 0.25, 0.3)


def _direct_sums(pos, vel, robots, robot_vel, reach: Reach):
    """The sums from every pair's distance: what the cell lists must find."""
    d = pos.shape[1]
    gap = pos[:, None] - np.concatenate([pos, robots])[None]
    dist = np.linalg.norm(gap, axis=2)
    particle_dist, robot_dist = dist[:, : len(pos)], dist[:, len(pos) :]
    close = particle_dist < reach.neighbour_radius
    count = close.sum(axis=1, keepdims=True)
    near = robot_dist < reach.robot_radius
    safe = np.maximum(near.sum(axis=1, keepdims=True), 1)
    robot_mean = near @ robot_vel / safe
    offset = near @ robots / safe - pos
    mean_dist = (near * robot_dist).sum(axis=1) / safe[:, 0]
    ratio = np.linalg.norm(offset, axis=1) / np.maximum(mean_dist, 1e-9)
    enclosure = np.where(near.any(axis=1), 1 - ratio, 0.0)
    follow = np.clip((enclosure - reach.enclosure_start) / reach.enclosure_span, 0.0, 1.0)
    unit = vel / np.linalg.norm(vel, axis=1, keepdims=True)
    score = np.where(close, robot_mean @ unit.T, -np.inf)
    best = np.where((follow > 0)[:, None], vel[np.argmax(score, axis=1)], vel)
    radius = np.r_[np.full(len(pos), reach.particle_push_radius), np.full(len(robots), FLEE)]
    speed = np.r_[np.full(len(pos), reach.particle_push_speed), np.full(len(robots), MAX_SPEED)]
    inside = (dist < radius) & (dist > 1e-9)
    scale = np.where(inside, speed * (1 - dist / radius) / np.maximum(dist, 1e-9), 0.0)
    push = np.einsum("mk,mkd->md", scale, gap)
    means = close @ np.concatenate([vel, pos], axis=1) / count
    return best, means[:, :d], means[:, d:], robot_mean, follow, push


@pytest.mark.parametrize("dims", [2, 3])
@pytest.mark.parametrize("shift", [0.0, 0.37])
def test_the_swarm_sums_are_those_of_every_pair(dims, shift):
    """The cell lists miss no pair within reach, wherever the grid's cells fall."""
    rng = np.random.default_rng(dims)
    pos, vel, robots, robot_vel = _crowd(rng, 300, 12, dims, 8.0 if dims == 2 else 5.0)
    pos, robots = pos + shift, robots + shift
    sums = swarm_sums(pos, vel, robots, robot_vel, REACH)
    best, velocity, centre, robot_mean, follow, push = _direct_sums(
        pos, vel, robots, robot_vel, REACH
    )
    assert 0.1 < (follow > 0).mean() < 0.9  # both kinds of particle occur
    np.testing.assert_array_equal(sums.best, best)
    assert (best[follow > 0] != vel[follow > 0]).any()  # some follow a neighbour's velocity
    for got, want in zip(
        (sums.neighbour_velocity, sums.neighbour_centre, sums.robot_velocity, sums.follow),
        (velocity, centre, robot_mean, follow),
        strict=True,
    ):
        np.testing.assert_allclose(got, want, atol=1e-12)
    np.testing.assert_allclose(sums.push, push, atol=1e-12)


def test_a_particle_strewn_far_off_leaves_the_others_sums_alone():
    """One point a million cells away widens the grid's cells instead of allocating
    them all; the sums stay those of every pair."""
    rng = np.random.default_rng(9)
    pos, vel, robots, robot_vel = _crowd(rng, 200, 6, 2, 6.0)
    pos[0] = [1e6, 1e6]
    sums = swarm_sums(pos, vel, robots, robot_vel, REACH)
    want = _direct_sums(pos, vel, robots, robot_vel, REACH)
    np.testing.assert_allclose(sums.neighbour_centre, want[2], atol=1e-9)
    np.testing.assert_allclose(sums.push, want[5], atol=1e-12)
    assert len(np.unique(sums.neighbour_centre[1:, 0])) > 100  # real neighbourhoods


def test_forces_are_the_damping_times_the_velocities_bit_for_bit():
    """The physics' forces (ParticleSwarm.forces, written in place) and the desired
    velocities come from the same draws and the same kernel."""
    rng = np.random.default_rng(4)
    pos, vel, robots, robot_vel = _crowd(rng, 40, 3, 2, 6.0)
    a, b = swarm(seed=7), swarm(seed=7)
    force = np.full(pos.shape, np.nan)
    for _ in range(3):
        want = 2.5 * a.velocities(pos, vel, robots, robot_vel)
        b.forces(pos, vel, robots, robot_vel, 2.5, force)
        np.testing.assert_array_equal(force, want)


def test_the_row_keyed_cells_find_the_sums_of_every_pair_in_3d_off_the_grid():
    """Particles far outside the robots' cells (negative cell indices) and a lone robot."""
    rng = np.random.default_rng(11)
    pos, vel, robots, robot_vel = _crowd(rng, 120, 1, 3, 4.0)
    robots = robots + 20.0
    sums = swarm_sums(pos, vel, robots, robot_vel, REACH)
    want = _direct_sums(pos, vel, robots, robot_vel, REACH)
    np.testing.assert_allclose(sums.neighbour_velocity, want[1], atol=1e-12)
    np.testing.assert_allclose(sums.push, want[5], atol=1e-12)
    assert not sums.follow.any()
