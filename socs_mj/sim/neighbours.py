"""Who is near whom among the particles and the robots, for the particles' behaviour.

A particle reacts to the particles within `neighbour_radius` (their mean motion, the
best of their velocities), to the robots within `robot_radius` (their mean velocity,
how much they surround it) and is pushed off particles and robots closer than their
push radii (socs_mj.sim.particles). Two ways give the same sums:

* `DenseNeighbourhood`: one distance matrix to every particle and robot, and matrix
  products over it. Fastest for a few dozen particles, but quadratic in them: 2,000
  particles take hundreds of milliseconds a tick.
* `SparseNeighbourhood`: k-d trees (scipy's cKDTree) list only the pairs within
  reach, and the sums run over those pairs: close to linear in particles and robots.

`neighbourhood` picks by size. The two agree to rounding (tests/test_particles.py); the
dense one is kept for the scenes it is faster on, and since it is what the bundled
tasks' golden runs were recorded with. Rows are gathered with `take`, the same values
as indexing with an index array, and ten times faster on tens of thousands of pairs.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from socs_mj.core.geometry import distances

DENSE_MAX_PARTICLES = 128  # measured: the sparse sums win above about 120 particles


def neighbourhood(pos, robot_pos, neighbour_radius: float, reach: tuple[float, float]):
    """The faster neighbourhood for this many particles; `reach` is the farthest a
    particle, then a robot, acts on a particle (its push, or the robots' radius)."""
    if len(pos) <= DENSE_MAX_PARTICLES:
        return DenseNeighbourhood(pos, robot_pos, neighbour_radius)
    return SparseNeighbourhood(pos, robot_pos, neighbour_radius, reach)


class DenseNeighbourhood:
    """Every pair, through one (M, M + N) distance matrix (one matrix product)."""

    def __init__(self, pos, robot_pos, neighbour_radius: float):
        self.pos, self.robot_pos = pos, robot_pos
        m = len(pos)
        self.others = np.concatenate([pos, robot_pos])
        self.dist_all = distances(pos, self.others)
        self.robot_dist = self.dist_all[:, m:]
        self.neighbours = (self.dist_all[:, :m] < neighbour_radius).astype(float)

    def mean(self, values: np.ndarray) -> np.ndarray:
        """Mean of `values` over each particle's neighbours (itself included)."""
        return (self.neighbours @ values) / self.neighbours.sum(axis=1, keepdims=True)

    def robots(self, robot_vel, radius: float):
        """Mean velocity of the robots within `radius` of each particle, and how much
        they surround it, from 0 (all on one side) to 1.

        The enclosure is one minus the length of the mean offset to those robots over
        their mean distance: 1 at the centre of a ring, about 0.6 inside a 240-degree
        arc, near 0 in front of the arc's mouth. One matrix product gives both.
        """
        pos, robot_pos, robot_dist = self.pos, self.robot_pos, self.robot_dist
        d = pos.shape[1]
        near = (robot_dist < radius).astype(float)
        sums = near @ np.concatenate([robot_pos, robot_vel, np.ones((len(robot_pos), 1))], axis=1)
        count = sums[:, 2 * d :]
        safe = np.maximum(count, 1.0)
        mean_offset = sums[:, :d] / safe - pos
        mean_dist = (near * robot_dist).sum(axis=1) / safe[:, 0]
        ratio = np.sqrt((mean_offset * mean_offset).sum(axis=1)) / np.maximum(mean_dist, 1e-9)
        return sums[:, d : 2 * d] / safe, np.where(count[:, 0] > 0, 1.0 - ratio, 0.0)

    def best(self, vel, robot_mean, following) -> np.ndarray:
        """Per following particle, the neighbour velocity closest in direction to the
        nearby robots' mean (the paper's "best" velocity); the others keep their own."""
        best = vel.copy()
        rows = np.flatnonzero(following)
        if len(rows):
            unit = vel / np.maximum(np.sqrt((vel * vel).sum(axis=1)), 1e-9)[:, None]
            alignment = np.where(self.neighbours[rows] > 0, robot_mean[rows] @ unit.T, -np.inf)
            best[rows] = vel[np.argmax(alignment, axis=1)]
        return best

    def push(self, radius: np.ndarray, speed: np.ndarray) -> np.ndarray:
        """(M, dims) pushes away from the particles, then the robots, closer than their
        `radius` (one value per particle, then per robot): linear in the intrusion, up
        to their `speed`; the sum of scale * (a - b) is written as two matrix products."""
        dist, others = self.dist_all, self.others
        intrusion = np.maximum(1.0 - dist / radius, 0.0)
        scale = np.where(dist > 1e-9, speed * intrusion / np.maximum(dist, 1e-9), 0.0)
        return self.pos * scale.sum(axis=1)[:, None] - scale @ others


class SparseNeighbourhood:
    """Only the pairs within reach, from k-d trees, summed pair by pair."""

    def __init__(self, pos, robot_pos, neighbour_radius: float, reach: tuple[float, float]):
        self.pos, self.robot_pos = pos, robot_pos
        self.others = np.concatenate([pos, robot_pos])  # what `push` pushes from
        tree = cKDTree(pos)
        lower = tree.query_pairs(max(neighbour_radius, reach[0]), output_type="ndarray")
        first, second = lower[:, 0], lower[:, 1]
        d = _lengths(pos.take(first, axis=0) - pos.take(second, axis=0))
        self.i = np.concatenate([first, second])  # both directions
        self.j = np.concatenate([second, first])
        self.d = np.concatenate([d, d])
        self.close = self.d < neighbour_radius
        near = tree.sparse_distance_matrix(cKDTree(robot_pos), reach[1], output_type="ndarray")
        self.ri, self.rk, self.rd = near["i"], near["j"], near["v"]

    def _sum(self, rows: np.ndarray, values: np.ndarray) -> np.ndarray:
        """Per particle, the sum of the `values` of its pairs (`rows`: their particle)."""
        m = len(self.pos)
        columns = [np.bincount(rows, values[:, c], m) for c in range(values.shape[1])]
        return np.stack(columns, axis=1) if columns else np.zeros((m, 0))

    def mean(self, values: np.ndarray) -> np.ndarray:
        i, j = self.i[self.close], self.j[self.close]
        count = 1.0 + np.bincount(i, minlength=len(self.pos))
        return (values + self._sum(i, values.take(j, axis=0))) / count[:, None]

    def robots(self, robot_vel, radius: float):
        """As DenseNeighbourhood.robots, over the robot pairs within `radius`."""
        inside = self.rd < radius
        i, k, dist = self.ri[inside], self.rk[inside], self.rd[inside]
        d = self.pos.shape[1]
        near = [self.robot_pos.take(k, axis=0), robot_vel.take(k, axis=0), dist[:, None]]
        sums = self._sum(i, np.concatenate(near, 1))
        count = np.bincount(i, minlength=len(self.pos))[:, None].astype(float)
        safe = np.maximum(count, 1.0)
        mean_offset = sums[:, :d] / safe - self.pos
        ratio = _lengths(mean_offset) / np.maximum(sums[:, 2 * d] / safe[:, 0], 1e-9)
        return sums[:, d : 2 * d] / safe, np.where(count[:, 0] > 0, 1.0 - ratio, 0.0)

    def best(self, vel, robot_mean, following) -> np.ndarray:
        """As DenseNeighbourhood.best: among itself and its neighbours, ties to the
        lowest index."""
        best = vel.copy()
        rows = np.flatnonzero(following)
        if not len(rows):
            return best
        unit = vel / np.maximum(_lengths(vel), 1e-9)[:, None]
        keep = self.close & following[self.i]
        i = np.concatenate([rows, self.i[keep]])
        j = np.concatenate([rows, self.j[keep]])
        score = np.einsum("ij,ij->i", robot_mean.take(i, axis=0), unit.take(j, axis=0))
        top = np.full(len(vel), -np.inf)
        np.maximum.at(top, i, score)
        winner = score == top[i]
        choice = np.full(len(vel), len(vel))
        np.minimum.at(choice, i[winner], j[winner])
        best[rows] = vel.take(choice[rows], axis=0)
        return best

    def push(self, radius: np.ndarray, speed: np.ndarray) -> np.ndarray:
        """As DenseNeighbourhood.push, over the pairs within reach."""
        m = len(self.pos)
        rows = np.concatenate([self.i, self.ri])
        cols = np.concatenate([self.j, m + self.rk])
        dist = np.concatenate([self.d, self.rd])
        inside = (dist < radius[cols]) & (dist > 1e-9)
        rows, cols, dist = rows[inside], cols[inside], dist[inside]
        scale = speed[cols] * (1.0 - dist / radius[cols]) / dist
        others = self.others.take(cols, axis=0)
        total = np.bincount(rows, scale, m)
        return self.pos * total[:, None] - self._sum(rows, scale[:, None] * others)


def _lengths(vectors: np.ndarray) -> np.ndarray:
    """Row lengths: einsum, several times faster than a sum over a short last axis."""
    return np.sqrt(np.einsum("ij,ij->i", vectors, vectors))
