"""Who is near whom among the particles and the robots, and the sums the particles'
behaviour takes over them (socs_mj.sim.particles), in one compiled pass.

A particle reacts to the particles within `neighbour_radius` (their mean motion and
centre, the best of their velocities), to the robots within `robot_radius` (their mean
velocity, how much they surround it), and is pushed off particles and robots closer
than their push radii. Pairs come from cell lists (socs_mj.core.cells' cells, keyed
row by row: `row_cells`), so the cost follows the pairs within reach, close to
linear in particles and robots. It is
compiled (numba) because it runs every control tick: as numpy calls, a few dozen
particles cost more in dispatch than in arithmetic, and thousands cost index arrays
of every pair.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from socs_mj.core.cells import row_cells, runs, square_bound
from socs_mj.core.vec import float_rows


@dataclass(frozen=True)
class Reach:
    """The radii and push speeds the sums use."""

    neighbour_radius: float  # particles a particle moves with
    robot_radius: float  # robots a particle follows, and is surrounded by
    particle_push_radius: float
    particle_push_speed: float
    flee_radius: float  # robots a particle flees
    flee_speed: float
    enclosure_start: float  # enclosure at which a particle starts to follow robots
    enclosure_span: float  # ... and follows them fully this much later

    @functools.cached_property
    def packed(self) -> np.ndarray:
        """The radii and speeds as the kernel takes them (built once)."""
        return np.array(
            [
                self.neighbour_radius,
                self.robot_radius,
                self.particle_push_radius,
                self.particle_push_speed,
                self.flee_radius,
                self.flee_speed,
                self.enclosure_start,
                self.enclosure_span,
            ]
        )


class SwarmSums(NamedTuple):
    """Per particle: what the PSO update blends (socs_mj.sim.particles.ParticleSwarm)."""

    best: np.ndarray  # the neighbour velocity nearest in direction to the robots' mean
    neighbour_velocity: np.ndarray  # mean over the neighbours, itself included
    neighbour_centre: np.ndarray
    robot_velocity: np.ndarray  # mean over the robots within robot_radius
    follow: np.ndarray  # 0..1: how far the robots around it surround it
    push: np.ndarray  # off particles and robots closer than their push radii


def swarm_sums(pos, vel, robot_pos, robot_vel, reach: Reach) -> SwarmSums:
    """The sums for particles at `pos` (M, dims) among robots at `robot_pos` (N, dims)."""
    out = compiled_sums(
        float_rows(pos), float_rows(vel), float_rows(robot_pos), float_rows(robot_vel), reach.packed
    )
    return SwarmSums(*out)


@njit(cache=True)
def compiled_sums(pos, vel, robot_pos, robot_vel, reach):
    """swarm_sums compiled, for kernels that blend with it (float rows, packed reach).

    Each dimension has its own inlined copy of the sums, with `d` a constant, so that
    the compiler unrolls the loops over the axes: a quarter to a third faster."""
    if pos.shape[1] == 2:
        return _sums(pos, vel, robot_pos, robot_vel, reach, 2)
    if pos.shape[1] == 3:
        return _sums(pos, vel, robot_pos, robot_vel, reach, 3)
    raise ValueError("particles move in 2D or 3D")


@njit(cache=True, inline="always")
def _sums(pos, vel, robot_pos, robot_vel, reach, d):
    m = len(pos)
    hood, robot_radius, push_radius, push_speed, flee_radius, flee_speed, start, span = reach
    robot_mean, follow, push = np.zeros((m, d)), np.zeros(m), np.zeros((m, d))
    bounds = np.empty((9, 2), dtype=np.int64)
    _robot_sums(pos, robot_pos, robot_vel, reach, bounds, robot_mean, follow, push, d)
    totals = np.zeros((m, 2 * d))  # velocities, then positions, of the neighbours
    count, top, winner = np.zeros(m), np.empty(m), np.empty(m, dtype=np.int64)
    unit = np.empty((m, d))
    for p in range(m):
        top[p], winner[p] = -np.inf, p
        speed = 0.0
        for axis in range(d):
            speed += vel[p, axis] * vel[p, axis]
        for axis in range(d):
            unit[p, axis] = vel[p, axis] / max(np.sqrt(speed), 1e-9)
    diff = np.empty(d)
    hood2, push2 = square_bound(hood), square_bound(push_radius)
    cells = row_cells(pos, max(hood, push_radius))
    order = cells[4]
    for p in range(m):
        for r in range(runs(pos, p, cells, bounds)):
            for s in range(bounds[r, 0], bounds[r, 1]):
                j = order[s]
                if j < p:
                    continue  # each pair once, from its lower index
                length2 = 0.0
                for axis in range(d):
                    diff[axis] = pos[p, axis] - pos[j, axis]
                    length2 += diff[axis] * diff[axis]
                if length2 < hood2:  # exactly when the root is below hood (square_bound)
                    for side in range(1 if j == p else 2):
                        a, b = (p, j) if side == 0 else (j, p)
                        count[a] += 1.0
                        for axis in range(d):
                            totals[a, axis] += vel[b, axis]
                            totals[a, d + axis] += pos[b, axis]
                        if follow[a] > 0.0:  # only a following particle takes the best
                            score = 0.0
                            for axis in range(d):
                                score += robot_mean[a, axis] * unit[b, axis]
                            # ties to the lower index, as an argmax over all of them would
                            if score > top[a] or (score == top[a] and b < winner[a]):
                                top[a], winner[a] = score, b
                dist = np.sqrt(length2) if length2 < push2 else push_radius  # a root if needed
                if 1e-9 < dist < push_radius:
                    scale = push_speed * (1.0 - dist / push_radius) / dist
                    for axis in range(d):
                        push[p, axis] += scale * diff[axis]
                        push[j, axis] -= scale * diff[axis]
    best, mean_vel, mean_pos = np.empty((m, d)), np.empty((m, d)), np.empty((m, d))
    for p in range(m):
        chosen = winner[p] if follow[p] > 0.0 else p
        for axis in range(d):
            best[p, axis] = vel[chosen, axis]
            mean_vel[p, axis] = totals[p, axis] / count[p]
            mean_pos[p, axis] = totals[p, d + axis] / count[p]
    return best, mean_vel, mean_pos, robot_mean, follow, push


@njit(cache=True, inline="always")
def _robot_sums(pos, robot_pos, robot_vel, reach, bounds, robot_mean, follow, push, d):
    """Per particle: the robots' mean velocity within robot_radius, how far they
    surround it (`follow`, 0..1), and the push off those closer than flee_radius.
    A robot out of both reaches is passed over on its square, without its root."""
    m = len(pos)
    _, robot_radius, _, _, flee_radius, flee_speed, start, span = reach
    robot_cells = row_cells(robot_pos, max(robot_radius, flee_radius))
    order = robot_cells[4]
    beyond = max(square_bound(robot_radius), square_bound(flee_radius))
    diff, offset = np.empty(d), np.empty(d)
    for p in range(m):
        count, dist_sum = 0, 0.0
        offset[:] = 0.0
        for r in range(runs(pos, p, robot_cells, bounds)):
            for s in range(bounds[r, 0], bounds[r, 1]):
                k = order[s]
                length2 = 0.0
                for axis in range(d):
                    diff[axis] = pos[p, axis] - robot_pos[k, axis]
                    length2 += diff[axis] * diff[axis]
                if length2 >= beyond:
                    continue
                dist = np.sqrt(length2)
                if dist < robot_radius:
                    count += 1
                    dist_sum += dist
                    for axis in range(d):
                        offset[axis] += robot_pos[k, axis]
                        robot_mean[p, axis] += robot_vel[k, axis]
                if 1e-9 < dist < flee_radius:
                    scale = flee_speed * (1.0 - dist / flee_radius) / dist
                    for axis in range(d):
                        push[p, axis] += scale * diff[axis]
        enclosure = 0.0
        if count:
            length2 = 0.0
            for axis in range(d):
                robot_mean[p, axis] /= count
                offset[axis] = offset[axis] / count - pos[p, axis]
                length2 += offset[axis] * offset[axis]
            enclosure = 1.0 - np.sqrt(length2) / max(dist_sum / count, 1e-9)
        follow[p] = min(max((enclosure - start) / span, 0.0), 1.0)
