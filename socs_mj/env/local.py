"""What each robot can know in `velocity` mode, and the flock when no policy names one.

Per robot: its rangefinder ranges and velocity, the NEIGHBOURS nearest robots within
communication range (taken as the rangefinder's reach: a robot knows the fellows it
could sense) and the PARTICLES nearest particles within the particle range, both as
offsets from itself, padded with zeros and masked, and the goal and depot centres
relative to itself. Shared by all: the time, Q and D.
"""

from __future__ import annotations

import collections

import numpy as np
from dm_env import specs

from socs_mj.config import Scenario
from socs_mj.control.geometry import geometry_for
from socs_mj.control.state import FlockOutcome

NEIGHBOURS = 6
PARTICLES = 8


def nearest(offsets: np.ndarray, reach: float, count: int) -> tuple[np.ndarray, np.ndarray]:
    """The `count` nearest of each row's offsets (N, M, dims) within `reach`, nearest
    first: offsets (N, count, dims) zero-padded, and their mask (N, count)."""
    n, m, dims = offsets.shape
    distance = np.sqrt((offsets * offsets).sum(axis=2))
    distance[distance > reach] = np.inf
    order = np.argsort(distance, axis=1, kind="stable")[:, :count]
    taken = np.take_along_axis(distance, order, axis=1)
    picked = np.take_along_axis(offsets, order[:, :, None], axis=1)
    mask = np.isfinite(taken).astype(np.float64)
    picked = np.where(mask[:, :, None] > 0, picked, 0.0)  # never inf * 0
    pad = count - picked.shape[1]
    if pad > 0:
        picked = np.concatenate([picked, np.zeros((n, pad, dims))], axis=1)
        mask = np.concatenate([mask, np.zeros((n, pad))], axis=1)
    return picked, mask


class LocalView:
    """The velocity mode's observation: its spec and its values."""

    def __init__(self, scenario: Scenario):
        self.scenario = scenario
        sensors = scenario.robots.sensors
        self.communication_range = sensors.obstacle_range
        self.particle_range = sensors.particle_range
        self.goal = np.asarray(scenario.goal.center, dtype=float)
        self.depot = np.asarray(scenario.depot.center, dtype=float)

    def shapes(self) -> dict[str, tuple[int, ...]]:
        n, dims = self.scenario.robots.count, self.scenario.dims
        return {
            "ranges": (n, self.scenario.robots.sensors.rays),
            "velocity": (n, dims),
            "neighbours": (n, NEIGHBOURS, dims),
            "neighbour_mask": (n, NEIGHBOURS),
            "particles": (n, PARTICLES, dims),
            "particle_mask": (n, PARTICLES),
            "goal": (n, dims),
            "depot": (n, dims),
            "time": (),
            "collected": (),
            "distance_to_goal": (),
        }

    def spec(self) -> collections.OrderedDict:
        return collections.OrderedDict(
            (key, specs.Array(shape, np.float64, name=key)) for key, shape in self.shapes().items()
        )

    def observe(self, physics, record) -> collections.OrderedDict:
        xy = physics.robot_qpos
        robots = xy[None, :, :] - xy[:, None, :]
        robots[np.arange(len(xy)), np.arange(len(xy))] = np.inf  # not its own neighbour
        neighbours, neighbour_mask = nearest(robots, self.communication_range, NEIGHBOURS)
        sensed = physics.particle_qpos[None, :, :] - xy[:, None, :]
        particles, particle_mask = nearest(sensed, self.particle_range, PARTICLES)
        return collections.OrderedDict(
            ranges=physics.range_data.copy(),
            velocity=physics.robot_qvel.copy(),
            neighbours=neighbours,
            neighbour_mask=neighbour_mask,
            particles=particles,
            particle_mask=particle_mask,
            goal=self.goal - xy,
            depot=self.depot - xy,
            time=np.array(physics.time()),
            collected=np.array(float(record.collected)),
            distance_to_goal=np.array(record.distance_to_goal),
        )


class LooseFlock:
    """The flock of velocity mode when the policy reports none: the robots out of the
    depot (all of them before any leaves), in angular order around their mean, and
    the sensed particles they enclose as its cage (Q). Its spacing is never judged."""

    transition = True

    def __init__(self, scenario: Scenario):
        self.scenario = scenario
        self.geometry = geometry_for(scenario)
        self.goal = np.asarray(scenario.goal.center, dtype=float)
        depot = scenario.depot
        self.depot_low = np.asarray(depot.center) - 0.5 * np.asarray(depot.size)
        self.depot_high = np.asarray(depot.center) + 0.5 * np.asarray(depot.size)
        self.members = np.arange(scenario.robots.count)
        self.caged = np.zeros(scenario.particles_total, dtype=bool)
        self.distance_to_goal = 0.0

    @property
    def groups(self) -> list[np.ndarray]:
        return [self.members]

    @property
    def collected(self) -> int:
        return int(self.caged.sum())

    def update(self, robot_xy: np.ndarray, particle_xy: np.ndarray) -> None:
        """The flock and its cage from the robots' positions and what they sense."""
        dims = len(self.depot_low)
        inside = (robot_xy[:, :dims] >= self.depot_low) & (robot_xy[:, :dims] <= self.depot_high)
        out = np.flatnonzero(~inside.all(axis=1))
        members = out if len(out) else np.arange(len(robot_xy))
        centre = robot_xy[members].mean(axis=0)
        angle = np.arctan2(*(robot_xy[members, :2] - centre[:2]).T[::-1])
        self.members = members[np.argsort(angle, kind="stable")]
        self.distance_to_goal = float(np.linalg.norm(self.goal - centre))
        self.caged = np.zeros(len(particle_xy), dtype=bool)
        if len(self.members) >= 3 and len(particle_xy):
            reach = self.scenario.robots.sensors.particle_range
            gaps = np.linalg.norm(particle_xy[:, None, :] - robot_xy[None, members], axis=2)
            sensed = np.flatnonzero(gaps.min(axis=1) <= reach)
            if len(sensed):
                self.caged[sensed] = self.geometry.cages(
                    particle_xy[sensed], robot_xy[self.members]
                )

    def outcome(self) -> FlockOutcome:
        return FlockOutcome((), self.collected, None, "")
