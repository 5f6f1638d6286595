"""Potential fields (Khatib, 1986) -> one velocity command per robot.

Each robot of the flock sums

* the flock's common velocity (the same for every robot, so the formation holds:
  the paper's equalised velocities) and the attraction to its own slot on the arc,
  which carries the attraction to the temporary or final goal;
* Khatib's repulsion ``gain (1/rho - 1/rho0) / rho^2`` from the other robots, from
  the nearest obstacle its own rangefinders detect, and from the particles inside
  the flock, each active within its own influence distance rho0.

The sum is clipped to the robot's speed limit.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from socs_mj.config import Scenario
from socs_mj.core.geometry import distances
from socs_mj.core.vec import clip_speed


@dataclass(frozen=True)
class FieldGains:
    slot: float = 1.2  # 1/s, attraction to the slot
    robot_gain: float = 0.02
    robot_influence: float = 0.25  # m of free gap between robot surfaces
    obstacle_gain: float = 0.03
    obstacle_influence: float = 0.45  # m from the robot's surface
    particle_gain: float = 0.002
    particle_influence: float = 0.08


def khatib(rho: np.ndarray, influence: float, gain: float) -> np.ndarray:
    """Magnitude of Khatib's repulsion at clearance `rho` (0 beyond `influence`)."""
    safe = np.maximum(rho, 1e-3)
    return np.where(rho < influence, gain * (1.0 / safe - 1.0 / influence) / safe**2, 0.0)


def repulsion_from(xy: np.ndarray, others: np.ndarray, contact, influence, gain) -> np.ndarray:
    """(n, 2) Khatib push of each robot away from every one of `others`.

    The clearance is the centre distance minus `contact` (the sum of the two radii);
    `contact`, `influence` and `gain` are scalars or one value per row of `others`,
    so robots and caged particles are handled in one matrix.
    """
    dist = distances(xy, others)
    rho = np.where(dist > 1e-9, dist - contact, np.inf)
    scale = khatib(rho, influence, gain) / np.maximum(dist, 1e-9)
    return xy * scale.sum(axis=1)[:, None] - scale @ others


def neighbour_repulsion(xy, robot_xy, caged_xy, robot_radius, particle_radius, gains: FieldGains):
    """(n, 2) push away from the other robots (flock or parked) and the caged particles."""
    contact, influence, gain = _neighbour_profile(
        len(robot_xy), len(caged_xy), robot_radius, particle_radius, gains
    )
    return repulsion_from(xy, np.concatenate([robot_xy, caged_xy]), contact, influence, gain)


@functools.lru_cache(maxsize=256)
def _neighbour_profile(n: int, k: int, robot_radius: float, particle_radius: float, gains):
    """Contact distance, influence and gain for n robots then k particles (cached)."""
    contact = np.r_[np.full(n, 2 * robot_radius), np.full(k, robot_radius + particle_radius)]
    influence = np.r_[np.full(n, gains.robot_influence), np.full(k, gains.particle_influence)]
    gain = np.r_[np.full(n, gains.robot_gain), np.full(k, gains.particle_gain)]
    return contact, influence, gain


def obstacle_repulsion(
    ranges: np.ndarray, directions: np.ndarray, radius: float, gains: FieldGains
):
    """(n, 2) push of each robot away from the nearest obstacle its rays see."""
    seen = np.where(ranges >= 0.0, ranges, np.inf)
    nearest = np.argmin(seen, axis=1)
    dist = np.minimum.reduce(seen, axis=1)  # the value at `nearest`
    magnitude = np.where(
        np.isfinite(dist), khatib(dist - radius, gains.obstacle_influence, gains.obstacle_gain), 0.0
    )
    return -magnitude[:, None] * directions[nearest]


PARK_STEP = 0.3  # m: largest slot error a parked robot corrects at full gain


class Commands:
    """Velocity commands from the fields for one scenario's robots and particles."""

    def __init__(self, scenario: Scenario, gains: FieldGains, directions: np.ndarray):
        self.gains = gains
        self.directions = directions
        self.robot_radius = scenario.robots.radius
        self.particle_radius = scenario.particles.radius
        self.max_speed = scenario.robots.max_speed

    def formation(self, velocity, slots, xy, robot_xy, ranges, caged_xy, gains=None):
        """A formation's robots at `xy`: the common velocity, their slots, and the
        push from other robots, the caged particles and the obstacles they see."""
        gains = gains or self.gains
        r = self.robot_radius
        command = (
            velocity
            + gains.slot * (slots - xy)
            + neighbour_repulsion(xy, robot_xy, caged_xy, r, self.particle_radius, gains)
            + obstacle_repulsion(ranges, self.directions, r, gains)
        )
        return clip_speed(command, self.max_speed)

    def parked(self, parking: np.ndarray, robot_xy: np.ndarray) -> np.ndarray:
        """Robots in the depot hold their slots (np.clip's values, without its wrapper)."""
        return self.gains.slot * np.minimum(np.maximum(parking - robot_xy, -PARK_STEP), PARK_STEP)
