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
from numba import njit

from socs_mj.config import Scenario
from socs_mj.core.vec import float_rows


@dataclass(frozen=True)
class FieldGains:
    slot: float = 1.2  # 1/s, attraction to the slot
    robot_gain: float = 0.02
    robot_influence: float = 0.25  # m of free gap between robot surfaces
    obstacle_gain: float = 0.03
    obstacle_influence: float = 0.45  # m from the robot's surface
    particle_gain: float = 0.002
    particle_influence: float = 0.08


@njit(cache=True)
def khatib(rho: float, influence: float, gain: float) -> float:
    """Magnitude of Khatib's repulsion at clearance `rho` (0 beyond `influence`)."""
    if rho >= influence:
        return 0.0
    safe = max(rho, 1e-3)
    return gain * (1.0 / safe - 1.0 / influence) / (safe * safe)


def repulsion_from(xy: np.ndarray, others: np.ndarray, contact, influence, gain) -> np.ndarray:
    """(n, dims) Khatib push of each robot away from every one of `others`.

    The clearance is the centre distance minus `contact` (the sum of the two radii);
    `contact`, `influence` and `gain` are scalars or one value per row of `others`,
    so robots and caged particles are handled in one pass.
    """
    profile = [
        np.broadcast_to(np.asarray(v, dtype=float), len(others)) for v in (contact, influence, gain)
    ]
    push = np.zeros(np.shape(xy))
    _add_repulsion(
        float_rows(xy), float_rows(others), *(np.ascontiguousarray(v) for v in profile), push
    )
    return push


def neighbour_repulsion(xy, robot_xy, caged_xy, robot_radius, particle_radius, gains: FieldGains):
    """(n, dims) push away from the other robots (flock or parked) and the caged particles."""
    profile = _neighbour_profile(len(robot_xy), len(caged_xy), robot_radius, particle_radius, gains)
    return repulsion_from(xy, np.concatenate([robot_xy, caged_xy]), *profile)


@functools.lru_cache(maxsize=256)
def _neighbour_profile(n: int, k: int, robot_radius: float, particle_radius: float, gains):
    """Rows of contact distance, influence and gain for n robots then k particles
    (cached, read-only)."""
    profile = np.array(
        [
            np.r_[np.full(n, 2 * robot_radius), np.full(k, robot_radius + particle_radius)],
            np.r_[np.full(n, gains.robot_influence), np.full(k, gains.particle_influence)],
            np.r_[np.full(n, gains.robot_gain), np.full(k, gains.particle_gain)],
        ]
    )
    profile.flags.writeable = False
    return profile


def obstacle_repulsion(
    ranges: np.ndarray, directions: np.ndarray, radius: float, gains: FieldGains
):
    """(n, dims) push of each robot away from the nearest obstacle its rays see."""
    push = np.zeros((len(ranges), directions.shape[1]))
    _add_obstacle_push(
        float_rows(ranges),
        float_rows(directions),
        radius,
        gains.obstacle_influence,
        gains.obstacle_gain,
        push,
    )
    return push


@functools.lru_cache(maxsize=64)
def _field_row(gains: FieldGains, robot_radius: float, particle_radius: float) -> np.ndarray:
    """The gains as the formation kernel takes them (cached, read-only): slot gain, then
    contact, influence and gain off robots, off particles, off obstacles."""
    row = np.array(
        [
            gains.slot,
            2 * robot_radius,
            gains.robot_influence,
            gains.robot_gain,
            robot_radius + particle_radius,
            gains.particle_influence,
            gains.particle_gain,
            robot_radius,
            gains.obstacle_influence,
            gains.obstacle_gain,
        ]
    )
    row.flags.writeable = False
    return row


@njit(cache=True)
def _add_repulsion(xy, others, contact, influence, gain, push):
    """Add to `push` each robot's Khatib push off `others` (itself, at distance 0, not)."""
    n, d = xy.shape
    for i in range(n):
        for j in range(len(others)):
            length2 = 0.0
            for axis in range(d):
                gap = xy[i, axis] - others[j, axis]
                length2 += gap * gap
            dist = np.sqrt(length2)
            if dist <= 1e-9:
                continue
            scale = khatib(dist - contact[j], influence[j], gain[j]) / dist
            if scale != 0.0:
                for axis in range(d):
                    push[i, axis] += scale * (xy[i, axis] - others[j, axis])


@njit(cache=True)
def _add_obstacle_push(ranges, directions, radius, influence, gain, push):
    """Add to `push` each robot's push off the nearest hit of its rays (-1: no hit)."""
    for i in range(len(ranges)):
        nearest, dist = -1, np.inf
        for k in range(ranges.shape[1]):
            if 0.0 <= ranges[i, k] < dist:
                nearest, dist = k, ranges[i, k]
        if nearest >= 0:
            magnitude = khatib(dist - radius, influence, gain)
            for axis in range(directions.shape[1]):
                push[i, axis] -= magnitude * directions[nearest, axis]


@njit(cache=True)
def _formation_commands(
    command, members, velocity, slots, robot_xy, ranges, directions, particles, caged, field, top
):
    """Rows `members` of `command`: the common velocity, the slot attraction and the
    pushes off the other robots, the `caged` particles and the nearest obstacle, each
    row clipped to `top` (core.vec.clip_speed). One call, gathering the rows itself,
    instead of a dozen numpy calls around the sums; the robots' pushes then the caged
    particles' are added in the order one pass over both added them."""
    n, d = len(members), robot_xy.shape[1]
    xy = robot_xy[members]
    caged_xy = particles[np.flatnonzero(caged)]
    m, k = len(robot_xy), len(caged_xy)
    push = np.zeros((n, d))
    _add_repulsion(
        xy, robot_xy, np.full(m, field[1]), np.full(m, field[2]), np.full(m, field[3]), push
    )
    _add_repulsion(
        xy, caged_xy, np.full(k, field[4]), np.full(k, field[5]), np.full(k, field[6]), push
    )
    _add_obstacle_push(ranges[members], directions, field[7], field[8], field[9], push)
    for i in range(n):
        length2 = 0.0
        for axis in range(d):
            push[i, axis] += velocity[axis] + field[0] * (slots[i, axis] - xy[i, axis])
            length2 += push[i, axis] * push[i, axis]
        scale = min(1.0, top / max(np.sqrt(length2), 1e-12))
        for axis in range(d):
            command[members[i], axis] = push[i, axis] * scale


PARK_STEP = 0.3  # m: largest slot error a parked robot corrects at full gain


class Commands:
    """Velocity commands from the fields for one scenario's robots and particles."""

    def __init__(self, scenario: Scenario, gains: FieldGains, directions: np.ndarray):
        self.gains = gains
        self.directions = float_rows(directions)
        self.robot_radius = scenario.robots.radius
        self.particle_radius = scenario.particles.radius
        self.max_speed = scenario.robots.max_speed
        self.field = _field_row(gains, self.robot_radius, self.particle_radius)

    def formation(
        self, command, members, velocity, slots, robot_xy, ranges, particles, caged, gains=None
    ) -> None:
        """Rows `members` of `command`: a formation's robots' common velocity, their
        slots, and the push from the other robots, the `caged` particles (a mask of
        `particles`) and the obstacles they see."""
        r = self.robot_radius
        field = self.field if gains is None else _field_row(gains, r, self.particle_radius)
        _formation_commands(
            command,
            members,
            float_rows(velocity),
            float_rows(slots),
            float_rows(robot_xy),
            float_rows(ranges),
            self.directions,
            particles,
            caged,
            field,
            self.max_speed,
        )

    def warm_up(self) -> None:
        """Compile the fields, or load them from numba's cache, before an episode's
        first tick: the parked robots' and a formation's commands, and a recruit's pushes
        (actions.expansion)."""
        one, none = np.zeros((1, self.directions.shape[1])), -np.ones((1, len(self.directions)))
        self.formation(
            self.parked(one, one), np.zeros(1, dtype=int), one[0], one, one, none, one,
            np.zeros(1, dtype=bool),
        )  # fmt: skip
        neighbour_repulsion(one, one, one[:0], self.robot_radius, self.particle_radius, self.gains)
        obstacle_repulsion(none, self.directions, self.robot_radius, self.gains)

    def parked(self, parking: np.ndarray, robot_xy: np.ndarray) -> np.ndarray:
        """Robots in the depot hold their slots."""
        robot_xy = float_rows(robot_xy)
        command = np.empty(robot_xy.shape)
        _parked_commands(float_rows(parking), robot_xy, self.gains.slot, command)
        return command


@njit(cache=True)
def _parked_commands(parking, robot_xy, slot_gain, command):
    """Each robot's slot attraction, its error clipped to PARK_STEP (np.clip's values),
    into `command`, compiled: every robot's command starts from it every control tick."""
    n, d = robot_xy.shape
    for i in range(n):
        for axis in range(d):
            error = min(max(parking[i, axis] - robot_xy[i, axis], -PARK_STEP), PARK_STEP)
            command[i, axis] = slot_gain * error
