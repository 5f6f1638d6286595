"""Particle behaviour on hand-made states (socs_mj.sim.particles.ParticleSwarm)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from socs_mj.config import parse_scenario
from socs_mj.sim import neighbours
from socs_mj.sim.neighbours import DenseNeighbourhood, SparseNeighbourhood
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


@pytest.mark.parametrize("dims", [2, 3])
def test_the_sparse_neighbourhood_gives_the_dense_ones_sums(dims):
    rng = np.random.default_rng(dims)
    pos, vel, robots, robot_vel = _crowd(rng, 300, 12, dims, 8.0 if dims == 2 else 5.0)
    radius = np.r_[np.full(300, 0.3), np.full(12, FLEE)]
    speed = np.r_[np.full(300, 0.15), np.full(12, MAX_SPEED)]
    dense = DenseNeighbourhood(pos, robots, 1.0)
    sparse = SparseNeighbourhood(pos, robots, 1.0, (0.3, 2.0))
    (mean_d, enclosed_d), (mean_s, enclosed_s) = (
        dense.robots(robot_vel, 2.0),
        sparse.robots(robot_vel, 2.0),
    )
    np.testing.assert_allclose(mean_s, mean_d, atol=1e-12)
    np.testing.assert_allclose(enclosed_s, enclosed_d, atol=1e-12)
    assert 0.1 < (enclosed_d > 0.25).mean() < 0.9  # both kinds of particle occur
    values = np.concatenate([vel, pos], axis=1)
    np.testing.assert_allclose(sparse.mean(values), dense.mean(values), atol=1e-12)
    following = enclosed_d > 0.25
    best = dense.best(vel, mean_d, following)
    np.testing.assert_array_equal(sparse.best(vel, mean_d, following), best)
    assert (best[following] != vel[following]).any()  # some follow a neighbour's velocity
    np.testing.assert_allclose(sparse.push(radius, speed), dense.push(radius, speed), atol=1e-8)


def test_a_large_swarm_moves_as_the_dense_sums_would_move_it(monkeypatch):
    rng = np.random.default_rng(7)
    pos, vel, robots, robot_vel = _crowd(rng, 2 * neighbours.DENSE_MAX_PARTICLES, 6, 2, 6.0)
    pos += 2.0  # inside the arena, clear of its walls' push
    large = swarm(8).velocities(pos, vel, robots, robot_vel)
    monkeypatch.setattr(neighbours, "DENSE_MAX_PARTICLES", len(pos))
    np.testing.assert_allclose(large, swarm(8).velocities(pos, vel, robots, robot_vel), atol=1e-8)
