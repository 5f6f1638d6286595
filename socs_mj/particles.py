"""Particle behaviour: PSO-like schooling and fleeing robots (the paper's section 6).

Every control tick each particle picks a desired velocity; socs_mj.physics turns
it into a force that its joint damping settles at, and contacts with robots, walls
and obstacles still act on top. Under ``motion = "pso"`` a particle, as in
Kennedy and Eberhart's update, keeps a share `inertia` of its own velocity and
moves the rest of the way toward a blend of targets, each weighted by a random
number from the episode's generator:

* the best velocity among its neighbours: the one whose direction deviates least
  from the average direction of the robots near it (the paper's definition),
* its neighbours' average motion,
* the average velocity of the robots near it,
* rest (zero velocity), so that a particle nobody disturbs settles down.

The blend is a weighted mean, so a caged particle keeps pace with its flock instead
of lagging behind it. On top come a weak cohesion toward its neighbours' centre and
pushes away from robots closer than `flee_radius`, from particles closer than two
safety radii, and from walls and obstacles it nearly touches. The result never
exceeds `max_speed`. Under ``motion = "static"`` particles only move when pushed.

Particles are part of the world, not of the controller, so they use the true
obstacle geometry.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from socs_mj.potential import clip_speed
from socs_mj.scenario import Scenario


@dataclass(frozen=True)
class SwarmGains:
    """Weights of the PSO update, per control tick."""

    inertia: float = 0.6
    best: float = 0.5
    alignment: float = 0.5
    robots: float = 1.5
    rest: float = 0.3
    cohesion: float = 0.05
    neighbour_radius: float = 1.0
    robot_radius: float = 0.8
    wall_margin: float = 0.3
    noise: float = 0.02


def obstacle_segments(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """Start and end points (E, 2) of every obstacle edge and arena wall."""
    starts, ends = [], []
    for obstacle in scenario.obstacles:
        poly = np.asarray(obstacle.polygon, dtype=float)
        starts.append(poly)
        ends.append(np.roll(poly, -1, axis=0))
    sx, sy = scenario.arena.size[:2]
    corners = np.array([[0, 0], [sx, 0], [sx, sy], [0, sy]], dtype=float)
    starts.append(corners)
    ends.append(np.roll(corners, -1, axis=0))
    return np.concatenate(starts), np.concatenate(ends)


def closest_points_on_segments(points: np.ndarray, starts: np.ndarray, ends: np.ndarray):
    """Closest point of every segment to every point: (M, E, 2) points and (M, E) distances."""
    edge = ends - starts
    length2 = np.maximum(np.einsum("ij,ij->i", edge, edge), 1e-12)
    rel = points[:, None, :] - starts[None, :, :]
    t = np.clip(np.einsum("mej,ej->me", rel, edge) / length2, 0.0, 1.0)
    closest = starts[None] + t[..., None] * edge[None]
    return closest, np.linalg.norm(points[:, None, :] - closest, axis=2)


class ParticleSwarm:
    """Desired velocities of all particles, from their state and the robots'."""

    def __init__(
        self, scenario: Scenario, rng: np.random.Generator, gains: SwarmGains | None = None
    ):
        self.params = scenario.particles
        self.gains = gains or SwarmGains()
        self.static = scenario.particles.motion == "static"
        self.rng = rng
        self.seg_start, self.seg_end = obstacle_segments(scenario)

    def velocities(self, pos, vel, robot_pos, robot_vel) -> np.ndarray:
        """(M, 2) desired velocities for this control tick."""
        if self.static or len(pos) == 0:
            return np.zeros_like(pos)
        g, p = self.gains, self.params
        pair = pos[:, None, :] - pos[None, :, :]
        dist = np.linalg.norm(pair, axis=2)
        neighbours = dist < g.neighbour_radius
        to_robot = pos[:, None, :] - robot_pos[None, :, :]
        robot_dist = np.linalg.norm(to_robot, axis=2)
        near_robots = robot_dist < g.robot_radius
        robot_mean = _masked_mean(near_robots, robot_vel)
        has_robots = near_robots.any(axis=1)
        weights = self.rng.random((len(pos), 4)) * np.array([g.best, g.alignment, g.robots, g.rest])
        weights[:, :1] *= has_robots[:, None]
        weights[:, 2:3] *= has_robots[:, None]
        targets = (
            weights[:, :1] * _best_velocity(vel, neighbours, robot_mean)
            + weights[:, 1:2] * _masked_mean(neighbours, vel)
            + weights[:, 2:3] * robot_mean
        ) / np.maximum(weights.sum(axis=1, keepdims=True), 1e-9)
        steer = (1.0 - g.inertia) * targets + g.cohesion * (_masked_mean(neighbours, pos) - pos)
        push = (
            _repulsion(to_robot, robot_dist, p.flee_radius, p.max_speed)
            + _repulsion(pair, dist, 2 * p.safety_radius, 0.5 * p.max_speed)
            + self._wall_repulsion(pos)
        )
        noise = self.rng.normal(0.0, g.noise, pos.shape)
        return clip_speed(g.inertia * vel + steer + push + noise, p.max_speed)

    def _wall_repulsion(self, pos: np.ndarray) -> np.ndarray:
        closest, dist = closest_points_on_segments(pos, self.seg_start, self.seg_end)
        return _repulsion(
            pos[:, None, :] - closest, dist, self.gains.wall_margin, self.params.max_speed
        )


def _masked_mean(mask: np.ndarray, values: np.ndarray) -> np.ndarray:
    counts = mask.sum(axis=1, keepdims=True)
    return (mask.astype(float) @ values) / np.maximum(counts, 1)


def _best_velocity(vel, neighbours, robot_mean) -> np.ndarray:
    """Per particle, the neighbour velocity closest in direction to the nearby robots' mean."""
    unit = vel / np.maximum(np.linalg.norm(vel, axis=1, keepdims=True), 1e-9)
    target = robot_mean / np.maximum(np.linalg.norm(robot_mean, axis=1, keepdims=True), 1e-9)
    alignment = np.where(neighbours, target @ unit.T, -np.inf)
    return vel[np.argmax(alignment, axis=1)]


def _repulsion(offset: np.ndarray, dist: np.ndarray, radius: float, speed: float) -> np.ndarray:
    """Sum of pushes away from everything closer than `radius`, linear in the intrusion."""
    strength = np.where((dist < radius) & (dist > 1e-9), speed * (1.0 - dist / radius), 0.0)
    return np.einsum("me,mej->mj", strength / np.maximum(dist, 1e-9), offset)
