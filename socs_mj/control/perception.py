"""What the flock knows: the shared occupancy map and the particles it has sensed.

Nothing here reads ground truth. Obstacles enter the map only through rangefinder
hits: the hit cell is marked as obstacle, the cells along the ray before it as
free. Robots and particles never reach the map, because the rangefinders see
through them (their geoms have alpha 0, see models/robot.xml), so a hit is always
an obstacle or a wall surface. Particles are known only while some robot of the
flock is within R_part of them; the flock remembers where it last saw each one.
An area counts as explored once the flock has passed over it, i.e. once it has lain
within R_part of one of the flock's robots.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from socs_mj.config import Scenario
from socs_mj.core.cells import linked_labels, nearest_within
from socs_mj.core.vec import centroid, float_rows, squared_distance

CELL = 0.1
CLUSTER_EPS = 1.0
FREE_STEP = 1.0  # ray sample spacing in cells, for marking free cells
FREE_BACKLOG = 1024  # scans kept (a few MB) before their free cells are marked anyway
REACT_RANGE = 1.0  # m from a robot within which a particle that moves at all reacts to it
CONTACT_MARGIN = 0.1  # m beyond touching within which a robot may be pushing a particle


def grid_index(points: np.ndarray, cell: float, shape) -> tuple[np.ndarray, np.ndarray]:
    """Row and column of the grid cell holding each point, clipped to the grid."""
    idx = (np.maximum(points, 0.0) / cell).astype(int)
    return np.minimum(idx[..., 0], shape[0] - 1), np.minimum(idx[..., 1], shape[1] - 1)


class SharedMap:
    """Occupancy grid shared by the flock: obstacle, free and explored cells."""

    def __init__(self, size: tuple[float, ...], max_range: float, cell: float = CELL):
        """`size` has 2 or 3 extents: a planar grid or, for dims = 3, voxels."""
        self.cell = cell
        self.shape = tuple(int(np.ceil(s / cell)) for s in size)
        self._shape = np.array(self.shape)  # as the kernels take it
        self.obstacle = np.zeros(self.shape, dtype=bool)
        self._obstacle_cells = self.obstacle.reshape(-1)  # the C-ordered view kernels take
        self._free = np.zeros(self.shape, dtype=bool)
        self._unmarked: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # scans, for `free`
        self.explored = np.zeros(self.shape, dtype=bool)
        self.max_range = max_range
        self.version = 0  # bumps whenever a new obstacle cell appears
        self.added: list[tuple[int, tuple[np.ndarray, ...]]] = []  # (version, its new cells)
        self._fractions = np.arange(0.0, max_range, cell * FREE_STEP)
        self._disc_cache: dict[float, np.ndarray] = {}

    @property
    def free(self) -> np.ndarray:
        """Cells some ray has passed through. Nothing the flock decides reads them, so a
        scan's free cells are marked when they are asked for (or FREE_BACKLOG scans on)."""
        self._mark_unmarked()
        return self._free

    def cells_of(self, points: np.ndarray) -> tuple[np.ndarray, ...]:
        """Grid indices of points, one array per axis, clipped to the grid."""
        idx = (np.maximum(points, 0.0) / self.cell).astype(int)
        return tuple(np.minimum(idx[..., a], n - 1) for a, n in enumerate(self.shape))

    def cell_of(self, point: np.ndarray) -> tuple[int, ...]:
        """`cells_of` of one point, on plain floats (numpy's calls on one cost more)."""
        pairs = zip(np.asarray(point).tolist(), self.shape, strict=True)
        return tuple(min(int(max(x, 0.0) / self.cell), n - 1) for x, n in pairs)

    def cell_centres(self, *index: np.ndarray) -> np.ndarray:
        return np.stack([(i + 0.5) * self.cell for i in index], axis=-1)

    def integrate_rays(
        self, origins: np.ndarray, directions: np.ndarray, dists: np.ndarray, mark_free: bool = True
    ) -> int:
        """Add one scan: (R, dims) origins, (K, dims) unit directions, (R, K) distances.

        Free cells change nothing the controller decides, so callers may mark them at
        a lower rate (`mark_free`), and they are marked only once read (`free`).
        Returns the number of new obstacle cells.
        """
        limit = self.max_range - 1e-6
        if mark_free:
            hit = (dists >= 0.0) & (dists < limit)
            reach = np.where(hit, dists, self.max_range)
            self._unmarked.append((np.array(origins, dtype=float), np.array(directions), reach))
            if len(self._unmarked) > FREE_BACKLOG:
                self._mark_unmarked()
        dists = float_rows(dists)
        fresh = np.empty((len(self.shape), dists.size), dtype=np.int64)
        new = _mark_hits(
            float_rows(origins),
            float_rows(directions),
            dists,
            limit,
            self.cell,
            self._shape,
            self._obstacle_cells,
            fresh,
        )
        if new:
            self.version += 1
            self.added.append((self.version, tuple(fresh[:, :new].copy())))
        return new

    def _mark_unmarked(self) -> None:
        for scan in self._unmarked:
            self._mark_free(*scan)
        self._unmarked.clear()

    def _mark_free(self, origins: np.ndarray, directions: np.ndarray, reach: np.ndarray) -> None:
        samples = self._fractions
        along = samples[None, None, :] < (reach[..., None] - 0.5 * self.cell)
        offsets = directions[:, None, :] * samples[None, :, None]
        points = origins[:, None, None, :] + offsets[None]
        self._free[self.cells_of(points[along])] = True

    def mark_explored(self, centres: np.ndarray, radius: float) -> None:
        """Mark the cells within `radius` of each centre as explored (discs clipped to the
        grid), a slice per row of each disc: numpy's index arithmetic on the thousands
        of cells they cover cost most of a supervisor tick's sensing."""
        _mark_runs(
            self.explored.reshape(-1),
            self._shape,
            float_rows(centres),
            self.cell,
            self._disc_runs(radius),
        )

    def _disc_runs(self, radius: float) -> np.ndarray:
        """The cell offsets within `radius` (a disc, or a ball for voxels) as runs along
        the last axis: (K, dims + 1) leading offsets, first and last offset. Each row of
        a disc is one run, as a disc is convex."""
        if radius not in self._disc_cache:
            r = int(np.ceil(radius / self.cell))
            dims = len(self.shape)
            grid = np.mgrid[(slice(-r, r + 1),) * dims].reshape(dims, -1).T
            disc = grid[np.hypot.reduce(grid, axis=1) * self.cell <= radius]
            lead, first = np.unique(disc[:, :-1], axis=0, return_index=True)
            ends = np.r_[first[1:], len(disc)] - 1
            self._disc_cache[radius] = np.c_[lead, disc[first, -1], disc[ends, -1]]
        return self._disc_cache[radius]

    def obstacle_points(self, near: np.ndarray | None = None, reach: float = 0.0) -> np.ndarray:
        """(K, dims) centres of the obstacle cells, in grid order; with `near` (P, dims),
        only those in the box `reach` around those points (all within `reach` of one,
        and more), without scanning the whole grid."""
        if near is None:
            return self.cell_centres(*np.nonzero(self.obstacle))
        low = self.cells_of(np.asarray(near).min(axis=0, keepdims=True) - reach)
        high = self.cells_of(np.asarray(near).max(axis=0, keepdims=True) + reach)
        box = tuple(slice(lo[0], hi[0] + 1) for lo, hi in zip(low, high, strict=True))
        index = np.nonzero(self.obstacle[box])
        return self.cell_centres(*(i + b.start for i, b in zip(index, box, strict=True)))


@dataclass(frozen=True)
class ParticleCluster:
    """A group of sensed, uncollected particles: a candidate temporary goal."""

    centre: np.ndarray
    count: int
    members: np.ndarray  # particle ids


class ParticleMemory:
    """Last sensed position of every particle the flock has seen, and how fast particles
    move on their own.

    `top_speed` is the fastest that particles near a robot, yet untouched, have been
    seen to move (the 90th percentile of one tick's speeds, at its highest so far):
    particles that cannot outrun the flock do not follow it, and must be pushed.
    `watched` counts the ticks it rests on.
    """

    def __init__(
        self,
        count: int,
        sensing_range: float,
        dims: int = 2,
        dt: float = 0.2,
        contact: float = 0.0,
    ):
        """`dt`: the time between two `sense` calls; `contact`: the centre distance
        within which a robot touches a particle (its speed then is not its own)."""
        self.position = np.zeros((count, dims))
        self.known = np.zeros(count, dtype=bool)
        self.ever_sensed = np.zeros(count, dtype=bool)  # for the run's record, not decisions
        self.range = sensing_range
        self.dt = dt
        self.contact = contact
        self.top_speed = 0.0
        self.watched = 0
        self._last_sensed = np.zeros(count, dtype=bool)
        self._clusters: tuple[bytes, list] = (b"", [])  # the last clusters, by particles

    @classmethod
    def for_scenario(cls, scenario: Scenario) -> ParticleMemory:
        """The memory of a scenario's flock: its sensing range and control period, and
        the contact distance of its robots and particles."""
        s = scenario
        return cls(
            s.particles_total,
            s.robots.sensors.particle_range,
            s.dims,
            dt=1.0 / s.sim.control_hz,
            contact=s.robots.radius + s.particles.radius + CONTACT_MARGIN,
        )

    def sense(
        self, robot_xy: np.ndarray, particle_xy: np.ndarray, every_robot: np.ndarray | None = None
    ) -> np.ndarray:
        """Update from the particles within R_part of any robot; returns the sensed mask.

        A remembered particle whose last position is in range but which is no
        longer seen there has moved away; it is forgotten until sensed again. The
        particles' speeds are folded in on the way (`top_speed`): those sensed twice
        in a row that a robot is near enough to stir (REACT_RANGE) but that no robot
        touches, of the flock or of `every_robot` (default: the flock's). A recruit
        is not of the flock yet, but the particles it pushes do not move on their
        own: generated `static-4`'s recruit, ploughing out through a pushed load,
        knocked particles at 0.44 m/s, and the flock took its static load for one
        that follows it, and let it go.
        """
        sensed = np.empty(len(particle_xy), dtype=bool)
        memory = (self.position, self.known, self.ever_sensed, self._last_sensed)
        robots = float_rows(robot_xy)
        touching = robots if every_robot is None else float_rows(every_robot)
        watched, step = _fold_sensing(
            float_rows(particle_xy), robots, touching, self.range, self.contact, memory, sensed
        )
        self._last_sensed = sensed
        if watched >= 3:
            self.watched += 1
            self.top_speed = max(self.top_speed, step / self.dt)
        return sensed

    def clusters(self, exclude: np.ndarray) -> list[ParticleCluster]:
        """Clusters of known particles outside `exclude` (e.g. those already caged),
        their centres in one compiled pass (_run_means) rather than a centroid call
        and a split per cluster. The same particles at the same places give the same
        clusters, kept from the last call (half the supervisor ticks of paper_fig8:
        remembered particles no robot senses stay where they were seen)."""
        ids = np.flatnonzero(self.known & ~exclude)
        if len(ids) == 0:
            return []
        points = self.position[ids]
        key = ids.tobytes() + points.tobytes()
        if self._clusters[0] != key:
            self._clusters = key, self._cluster(ids, points)
        return list(self._clusters[1])

    def _cluster(self, ids: np.ndarray, points: np.ndarray) -> list[ParticleCluster]:
        labels = linked_labels(points, CLUSTER_EPS)
        order = np.argsort(labels, kind="stable")  # each cluster's members in index order
        members = ids[order]
        cuts = [0, *(np.flatnonzero(np.diff(labels[order])) + 1).tolist(), len(members)]
        centres = np.empty((len(cuts) - 1, self.position.shape[1]))
        _run_means(self.position, members, np.array(cuts), centres)
        return [
            ParticleCluster(centre, end - start, members[start:end])
            for centre, start, end in zip(centres, cuts[:-1], cuts[1:], strict=True)
        ]


@njit(cache=True)
def _run_means(points, members, cuts, means):
    """Into row g of `means`: the centroid of the rows members[cuts[g]:cuts[g + 1]] of
    `points`."""
    for g in range(len(means)):
        means[g] = centroid(points[members[cuts[g] : cuts[g + 1]]])


@njit(cache=True)
def linear_quantile(values: np.ndarray, q: float) -> float:
    """np.quantile(values, q) bit for bit (its default, linear method), without the
    tens of microseconds its generality costs on a few values every control tick
    (compiled: even its own sort and indexing cost microseconds)."""
    ordered = np.sort(values)
    virtual = (len(ordered) - 1) * q
    below = math.floor(virtual)
    gamma = virtual - below
    a, b = ordered[below], ordered[min(below + 1, len(ordered) - 1)]
    diff = b - a
    return float(b - diff * (1 - gamma) if gamma >= 0.5 else a + diff * gamma)


@njit(cache=True)
def _mark_runs(flat, shape, centres, cell, runs):
    """Set the cells of every run (leading offsets, then the first and last offset on the
    last axis) around each centre's cell, each axis clipped to the grid, in the
    C-ordered `flat` view of the grid: one slice per run."""
    dims = len(shape)
    last = shape[dims - 1] - 1
    own = np.empty(dims, dtype=np.int64)
    for c in range(len(centres)):
        for a in range(dims):
            own[a] = min(int(max(centres[c, a], 0.0) / cell), shape[a] - 1)
        for r in range(len(runs)):
            base = 0
            for a in range(dims - 1):
                base = base * shape[a] + min(max(own[a] + runs[r, a], 0), shape[a] - 1)
            base *= shape[dims - 1]
            lo = min(max(own[dims - 1] + runs[r, dims - 1], 0), last)
            hi = min(max(own[dims - 1] + runs[r, dims], 0), last)
            flat[base + lo : base + hi + 1] = True


@njit(cache=True)
def _mark_hits(origins, directions, dists, limit, cell, shape, obstacle, fresh):
    """Mark the cells the rays hit (distances in [0, `limit`)) in the C-ordered flat
    view of the obstacle grid; returns how many were not marked yet, left in the
    first columns of `fresh` (dims, rays) in ray order (a new cell two rays hit,
    twice), as SharedMap.added logs them. A count, not a new array: numba's return of
    one costs more than most scans' marking."""
    dims = len(shape)
    index = np.empty(dists.size, dtype=np.int64)
    new = 0
    for i in range(dists.shape[0]):
        for k in range(dists.shape[1]):
            dist = dists[i, k]
            if not (dist >= 0.0 and dist < limit):
                continue
            flat = 0
            for a in range(dims):
                point = origins[i, a] + directions[k, a] * dist
                fresh[a, new] = min(int(max(point, 0.0) / cell), shape[a] - 1)
                flat = flat * shape[a] + fresh[a, new]
            if not obstacle[flat]:
                index[new] = flat
                new += 1
    obstacle[index[:new]] = True
    return new


@njit(cache=True)
def _fold_sensing(particle_xy, robot_xy, every_robot, reach, contact, memory, sensed):
    """One tick's sensing, particle by particle, into the memory's arrays (`memory`:
    its positions, known, ever sensed and last sensed); returns how many particles were
    watched for their speed and the 90th percentile of how far they moved since the
    last tick (NaN under three). One pass instead of some thirty numpy calls on a few
    dozen particles, and no second call for the percentile."""
    position, known, ever, last = memory
    nearest = nearest_within(particle_xy, robot_xy, reach)
    steps = np.empty(len(nearest))
    watched = 0
    for p in range(len(nearest)):
        seen = nearest[p] < reach
        sensed[p] = seen
        stirred = seen and last[p] and contact < nearest[p] < REACT_RANGE
        if stirred and not _touches(particle_xy[p], every_robot, contact):
            steps[watched] = np.sqrt(squared_distance(particle_xy[p], position[p]))
            watched += 1
        if seen:
            position[p] = particle_xy[p]
            known[p] = ever[p] = True
        elif known[p]:
            for r in range(len(robot_xy)):
                if np.sqrt(squared_distance(position[p], robot_xy[r])) < 0.8 * reach:
                    known[p] = False
                    break
    return watched, linear_quantile(steps[:watched], 0.9) if watched >= 3 else np.nan


@njit(cache=True)
def _touches(point, robots, contact):
    """Whether a robot is within `contact` of `point`: asked only of the few particles
    a flock's robot stirs, not of every particle against every robot each tick."""
    least = np.inf
    for r in range(len(robots)):
        least = min(least, squared_distance(point, robots[r]))
    return np.sqrt(least) < contact


def warm_up() -> None:
    """Compile the map's and the memory's kernels, or load them from numba's cache,
    before a first scan."""
    grid, one = SharedMap((CELL, CELL), 1.0), np.zeros((1, 2))
    grid.integrate_rays(one, np.ones((1, 2)), np.zeros((1, 1)), mark_free=False)
    grid.mark_explored(one, CELL)
    memory = ParticleMemory(1, 1.0)
    memory.sense(one, one)  # the particle is at the robot: known
    memory.clusters(np.zeros(1, dtype=bool))
