"""Particle behaviour: PSO-like schooling and fleeing robots (the paper's section 6).

Every control tick each particle picks a desired velocity; socs_mj.sim.physics turns
it into a force that its joint damping settles at, and contacts with robots, walls
and obstacles still act on top. Under ``motion = "pso"`` a particle, as in
Kennedy and Eberhart's update, keeps a share `inertia` of its own velocity and
moves the rest of the way toward a blend of targets, each weighted by a random
number from the episode's generator:

* the best velocity among its neighbours: the one whose direction deviates least
  from the average direction of the robots near it (the paper's definition),
* its neighbours' average motion,
* the average velocity of the robots near it,

(the first and the third only as far as the robots near it surround it: a particle
caged by the arc moves with the flock, one in front of its mouth does not),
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
from numba import njit

from socs_mj.config import Obstacle, Scenario
from socs_mj.core.geometry import point_in_polygon
from socs_mj.core.vec import float_rows
from socs_mj.sim.neighbours import Reach, compiled_sums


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
    robot_radius: float = 2.0
    enclosure_start: float = 0.25  # enclosure at which a particle starts to follow robots
    enclosure_span: float = 0.3  # ... and follows them fully 0.3 later
    wall_margin: float = 0.3
    noise: float = 0.02


def obstacle_segments(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """Start and end points (E, 2) of every obstacle edge (walls are handled apart)."""
    polygons = [np.asarray(obstacle.polygon, dtype=float) for obstacle in scenario.obstacles]
    if not polygons:
        return np.zeros((0, 2)), np.zeros((0, 2))
    return np.concatenate(polygons), np.concatenate([np.roll(p, -1, axis=0) for p in polygons])


def closest_points_on_segments(points: np.ndarray, starts: np.ndarray, ends: np.ndarray):
    """Closest point of every segment to every point: (M, E, 2) points and (M, E) distances."""
    edge = ends - starts
    length2 = np.maximum(np.einsum("ij,ij->i", edge, edge), 1e-12)
    rel = points[:, None, :] - starts[None, :, :]
    t = np.clip(np.einsum("mej,ej->me", rel, edge) / length2, 0.0, 1.0)
    closest = starts[None] + t[..., None] * edge[None]
    offset = points[:, None, :] - closest
    return closest, np.sqrt(np.einsum("mej,mej->me", offset, offset))


class WallField:
    """Precomputed push away from walls and obstacles, on a fine grid.

    Obstacles are static, so the push is tabulated once per scenario and looked up
    per particle: far cheaper than distances to every edge at every tick.
    """

    def __init__(self, scenario: Scenario, margin: float, speed: float, cell: float = 0.05):
        self.cell = cell
        arena = np.asarray(scenario.arena.size[:2], dtype=float)
        self.shape = np.ceil(arena / cell).astype(int)
        ix, iy = np.meshgrid(*(np.arange(n) for n in self.shape), indexing="ij")
        centres = (np.stack([ix.ravel(), iy.ravel()], axis=1) + 0.5) * cell
        push = speed * (
            np.clip(1.0 - centres / margin, 0.0, 1.0)
            - np.clip(1.0 - (arena - centres) / margin, 0.0, 1.0)
        )
        starts, ends = obstacle_segments(scenario)
        if len(starts):
            push += _nearest_edge_push(centres, starts, ends, margin, speed)
        self.push = push  # cell by cell, x-major
        self.at(np.zeros((1, 2)))  # compiles (or loads) the lookup now, not on a tick

    def at(self, pos: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """The push at each of `pos` (float rows), into `out` if given."""
        out = np.empty((len(pos), 2)) if out is None else out
        _look_up(pos, self.push, self.cell, self.shape, out)
        return out


@njit(cache=True)
def _look_up(pos, push, cell, shape, out):
    """WallField's table, read particle by particle into `out` (its numpy index
    arithmetic cost more than the reads; numba's return of a new array, more than
    filling the caller's); a position off the table reads its nearest edge cell."""
    for p in range(len(pos)):
        i = min(max(int(max(pos[p, 0], 0.0) / cell), 0), shape[0] - 1)
        j = min(max(int(max(pos[p, 1], 0.0) / cell), 0), shape[1] - 1)
        out[p, 0], out[p, 1] = push[i * shape[1] + j, 0], push[i * shape[1] + j, 1]


def _nearest_edge_push(centres, starts, ends, margin: float, speed: float) -> np.ndarray:
    """Push away from the nearest obstacle edge, for points within `margin` of one."""
    push = np.zeros_like(centres)
    for chunk in np.array_split(np.arange(len(centres)), max(len(centres) // 20000, 1)):
        closest, dist = closest_points_on_segments(centres[chunk], starts, ends)
        rows = np.arange(len(chunk))
        nearest = np.argmin(dist, axis=1)
        d = dist[rows, nearest]
        strength = np.where(d < margin, speed * (1.0 - d / margin), 0.0)
        away = centres[chunk] - closest[rows, nearest]
        push[chunk] = away * (strength / np.maximum(d, 1e-9))[:, None]
    return push


DEPTH_MARGIN = 1.2  # m: how far fish keep off the seabed and the surface


class RockField:
    """The push fish feel from one rock prism: off its sides within its z extent, off
    its top and bottom above and below its polygon.

    The sides' push is tabulated on a grid over the polygon's bounding box only.
    """

    def __init__(self, obstacle: Obstacle, margin: float, speed: float, cell: float = 0.05):
        polygon = np.asarray(obstacle.polygon, dtype=float)
        self.low = polygon.min(axis=0) - margin
        self.cell, self.margin, self.speed = cell, margin, speed
        self.bottom, self.top = obstacle.z
        self.shape = np.ceil((polygon.max(axis=0) + margin - self.low) / cell).astype(int) + 1
        ix, iy = np.meshgrid(*(np.arange(n) for n in self.shape), indexing="ij")
        centres = self.low + (np.stack([ix.ravel(), iy.ravel()], axis=1) + 0.5) * cell
        starts, ends = polygon, np.roll(polygon, -1, axis=0)
        self.sides = _nearest_edge_push(centres, starts, ends, margin, speed).reshape(
            *self.shape, 2
        )
        self.over = point_in_polygon(centres, polygon).reshape(*self.shape)

    @property
    def frame(self) -> list[float]:
        """Where the rock's tables lie, its z extent and push, as _add_rock_push reads them."""
        return [*self.low, self.cell, *self.shape, self.bottom, self.top, self.margin, self.speed]


@njit(cache=True)
def _add_rock_push(pos, push, frame, sides, over):
    """One RockField's table lookups (`sides` and `over` its tables, flat), fish by
    fish (a few numpy calls per rock and tick cost more than the lookups)."""
    low_x, low_y, cell, nx, ny, bottom, top, margin, speed = frame
    for p in range(len(pos)):
        ix, iy = int((pos[p, 0] - low_x) / cell), int((pos[p, 1] - low_y) / cell)
        if not (0 <= ix < nx and 0 <= iy < ny):
            continue
        key, z = ix * int(ny) + iy, pos[p, 2]
        if bottom < z < top:
            push[p, 0] += sides[key, 0]
            push[p, 1] += sides[key, 1]
        if over[key]:
            above = min(max(1.0 - (z - top) / margin, 0.0), 1.0) if z >= top else 0.0
            below = min(max(1.0 - (bottom - z) / margin, 0.0), 1.0) if z <= bottom else 0.0
            push[p, 2] += speed * (above - below)


class WaterField:
    """The push fish feel in 3D: off the side walls, the seabed, the surface and rocks.

    Fish keep DEPTH_MARGIN off the seabed and the surface, farther than off walls and
    rocks: a net can sweep no closer to them than its own radius, and fish pinned
    against the bottom would be out of any net's reach.
    """

    def __init__(self, scenario: Scenario, margin: float, speed: float):
        self.size = np.asarray(scenario.arena.size, dtype=float)
        self.margin = np.array([margin, margin, DEPTH_MARGIN])
        self.speed = speed
        rocks = [RockField(obstacle, margin, speed) for obstacle in scenario.obstacles]
        # every rock's tables end to end, so that one compiled call reads them all
        self.frames = np.array([rock.frame for rock in rocks]).reshape(len(rocks), 9)
        self.sides = np.concatenate([r.sides.reshape(-1, 2) for r in rocks] + [np.zeros((0, 2))])
        self.over = np.concatenate([r.over.ravel() for r in rocks] + [np.zeros(0, dtype=bool)])
        self.at(np.zeros((1, 3)))  # compiles (or loads) the kernels now, not on a tick

    def at(self, pos: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """The push at each of `pos` (float rows), into `out` if given."""
        out = np.empty(pos.shape) if out is None else out
        frames, sides, over = self.frames, self.sides, self.over
        _water_push(pos, self.size, self.margin, self.speed, frames, sides, over, out)
        return out


@njit(cache=True)
def _water_push(pos, size, margin, speed, frames, sides, over, push):
    """Into `push`: the push off the arena's bounds, then each rock's added in turn (the
    same adds in the same order as a call per rock, without a Python call and a
    dispatch for each)."""
    _off_bounds(pos, size, margin, speed, push)
    start = 0
    for frame in frames:
        cells = int(frame[3]) * int(frame[4])
        end = start + cells
        _add_rock_push(pos, push, frame, sides[start:end], over[start:end])
        start = end


@njit(cache=True)
def _off_bounds(pos, size, margin, speed, push):
    """Into `push`: the push off the arena's bounds, `speed` at a bound fading to none
    `margin` off it, particle by particle (as numpy calls it cost more than the
    arithmetic)."""
    for p in range(len(pos)):
        for axis in range(pos.shape[1]):
            low = min(max(1.0 - pos[p, axis] / margin[axis], 0.0), 1.0)
            high = min(max(1.0 - (size[axis] - pos[p, axis]) / margin[axis], 0.0), 1.0)
            push[p, axis] = speed * (low - high)


def wall_field(scenario: Scenario, gains: SwarmGains | None = None) -> WallField | WaterField:
    """The wall and obstacle push particles feel in `scenario` (in 3D, fish in water).

    Built once per task for all its episodes; the compiled particle tick is readied
    here too, so that no episode's first tick pays for it."""
    one, reach = np.zeros((1, 2)), Reach(1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.0, 1.0).packed
    draws, weights = np.zeros((1, 4)), np.ones(4)
    _tick(one, one, one, one, reach, one, draws, weights, one, weights, 1.0, one.copy())
    gains = gains or SwarmGains()
    if scenario.dims == 3:
        return WaterField(scenario, gains.wall_margin, scenario.particles.max_speed)
    return WallField(scenario, gains.wall_margin, scenario.particles.max_speed)


class ParticleSwarm:
    """Desired velocities of all particles, from their state and the robots'."""

    def __init__(
        self,
        scenario: Scenario,
        rng: np.random.Generator,
        gains: SwarmGains | None = None,
        walls: WallField | None = None,
    ):
        """`walls` may be shared between episodes of a scenario: it is the costly part."""
        self.params = scenario.particles
        self.gains = g = gains or SwarmGains()
        self.static = scenario.particles.motion == "static"
        self.rng = rng
        self.weight_scale = np.array([g.best, g.alignment, g.robots, g.rest])
        if walls is None and not self.static:
            walls = wall_field(scenario, g)
        self.walls = walls
        self.blend_gains = np.array([g.inertia, g.cohesion, self.params.max_speed, g.noise])
        self.reach = Reach(
            g.neighbour_radius,
            g.robot_radius,
            2 * self.params.safety_radius,
            0.5 * self.params.max_speed,
            self.params.flee_radius,
            self.params.max_speed,
            g.enclosure_start,
            g.enclosure_span,
        )
        self._scratch: tuple[np.ndarray, ...] = ()  # the draws, the noise and the walls' push

    def velocities(self, pos, vel, robot_pos, robot_vel) -> np.ndarray:
        """(M, dims) desired velocities for this control tick."""
        if self.static or len(pos) == 0:
            return np.zeros_like(pos)
        out = np.empty(np.shape(pos))
        rows = (float_rows(pos), float_rows(vel), float_rows(robot_pos), float_rows(robot_vel))
        self.forces(*rows, 1.0, out)
        return out

    def forces(self, pos, vel, robot_pos, robot_vel, damping: float, out: np.ndarray) -> None:
        """Into `out`: the force that makes each particle's joint `damping` settle at its
        desired velocity (velocities' times `damping`), from float rows (the physics' own
        views), in one compiled call with no new array. The draws come in the order
        they always came: uniform weights, then the noise (numpy's normal is its
        standard normal scaled, as the kernel scales it)."""
        if self.static or len(pos) == 0:
            out[:] = 0.0
            return
        if not self._scratch or self._scratch[1].shape != pos.shape:
            self._scratch = (np.empty((len(pos), 4)), np.empty(pos.shape), np.empty(pos.shape))
        draws, noise, walls = self._scratch
        self.rng.random(out=draws)
        self.walls.at(pos, walls)
        self.rng.standard_normal(out=noise)
        _tick(
            pos, vel, robot_pos, robot_vel, self.reach.packed, walls, draws, self.weight_scale,
            noise, self.blend_gains, damping, out,
        )  # fmt: skip


@njit(cache=True)
def _tick(pos, vel, robot_pos, robot_vel, reach, walls, draws, scale, noise, gains, factor, out):
    """The swarm sums and the blend in one compiled call: the sums' six arrays never
    come back to Python (the draws, drawn in the same order as before, need none)."""
    best, mean_vel, mean_pos, robot_mean, follow, push = compiled_sums(
        pos, vel, robot_pos, robot_vel, reach
    )
    _blend(
        pos, vel, best, mean_vel, mean_pos, robot_mean, follow, push, walls, draws, scale, noise,
        gains, factor, out,
    )  # fmt: skip


@njit(cache=True)
def _blend(
    pos, vel, best, mean_vel, mean_pos, robot_vel, follow, push, walls, draws, scale, noise, gains,
    factor, out,
):  # fmt: skip
    """The PSO update, particle by particle, into `out` times `factor`: keep `inertia` of
    the velocity and steer the rest toward the weighted mean of the best neighbour
    velocity, the neighbours' and the robots' mean velocities and rest (weighted by the
    random `draws` times `scale`, the first and third also by `follow`), plus cohesion,
    the pushes and the noise (standard normal `noise` times its deviation, added to a
    zero mean as numpy's normal does); at most max_speed. The same operations in the
    same order as the numpy expressions it replaced, so the same bits."""
    inertia, cohesion, max_speed, deviation = gains
    m, d = vel.shape
    for p in range(m):
        w0 = draws[p, 0] * scale[0] * follow[p]
        w1 = draws[p, 1] * scale[1]
        w2 = draws[p, 2] * scale[2] * follow[p]
        total = max(((w0 + w1) + w2) + draws[p, 3] * scale[3], 1e-9)
        speed2 = 0.0
        for axis in range(d):
            target = (w0 * best[p, axis] + w1 * mean_vel[p, axis] + w2 * robot_vel[p, axis]) / total
            steer = (1.0 - inertia) * target + cohesion * (mean_pos[p, axis] - pos[p, axis])
            pushed = push[p, axis] + walls[p, axis]
            jitter = 0.0 + deviation * noise[p, axis]
            out[p, axis] = inertia * vel[p, axis] + steer + pushed + jitter
            speed2 += out[p, axis] * out[p, axis]
        shrink = min(1.0, max_speed / max(np.sqrt(speed2), 1e-12))
        for axis in range(d):
            out[p, axis] = factor * (out[p, axis] * shrink)
