"""The flock controller for dims = 3: the same online model, with a net instead of an arc.

NetController is socs_mj.controller.FlockController with its geometry swapped:
slots on a spherical cap (socs_mj.net) instead of an arc, a voxel map and a 3D
planner (socs_mj.voxelnav) instead of the planar grid, a heading that is a unit
vector turned at a bounded rate instead of an angle, and the cage test "inside the
convex hull of the net's robots" instead of "inside the arc's polygon". Perception,
the supervisor, temporary goals, potential fields, the depot start and delivery are
the 2D code, unchanged.

FlockState.heading stays the yaw of the net's heading (for logs and cameras);
NetState.forward holds the full 3D direction.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.optimize import linear_sum_assignment

from socs_mj import net
from socs_mj.controller import (
    DELIVERY_SPAN,
    PLANNING_MARGIN,
    RADIUS_RATE,
    SPAN_RATE,
    TURN_RATE,
    FlockController,
    FlockState,
    _clamp,
)
from socs_mj.exploration import RANDOM_CANDIDATES, RANDOM_GOAL_SCALE, Explorer, TemporaryGoal
from socs_mj.voxelnav import COARSE, VoxelMap, VoxelNavigator

VOXEL = 0.2  # m: fine voxel of the shared 3D map


@dataclass
class NetState(FlockState):
    """FlockState plus the net's 3D heading (a unit vector)."""

    forward: np.ndarray | None = None


class NetExplorer(Explorer):
    """Temporary goals in 3D: particle clusters as in 2D, random goals among unexplored voxels."""

    def _random_goal(self, state, time_s: float, inflation: float) -> TemporaryGoal | None:
        """A random reachable, unexplored voxel; the one that would uncover the most
        unexplored volume per metre travelled wins (as in 2D, with a box footprint)."""
        nav = self.navigator
        reachable = nav.reachable(state.centre, inflation)
        unexplored = reachable & ~self.map.explored
        candidates = np.argwhere(unexplored)
        if len(candidates) == 0:
            return None
        count = min(RANDOM_CANDIDATES, len(candidates))
        picks = candidates[self.rng.choice(len(candidates), count, replace=False)]
        footprint = state.radius + self.scenario.robots.sensors.particle_range
        size = 2 * int(math.ceil(footprint / nav.cell)) + 1
        uncovered = ndimage.uniform_filter(unexplored.astype(float), size=size, mode="constant")
        centres = (picks + 0.5) * nav.cell
        travel = nav.travel(state.centre, centres, inflation)
        score = uncovered[tuple(picks.T)] / (travel + RANDOM_GOAL_SCALE)
        best = int(np.argmax(score))
        return TemporaryGoal(centres[best], "random", np.zeros(0, dtype=int), time_s, 0)


class NetController(FlockController):
    """The online SOCS model for a fishing net of robots in 3D."""

    def __init__(self, scenario, rng, gains=None, explorer_factory=NetExplorer):
        super().__init__(scenario, rng, gains, explorer_factory)

    def _mapping(self) -> tuple[VoxelMap, VoxelNavigator]:
        voxels = VoxelMap(
            self.scenario.arena.size, self.scenario.robots.sensors.obstacle_range, VOXEL, COARSE
        )
        return voxels, VoxelNavigator(voxels, COARSE)

    # ----------------------------------------------------------- geometry
    def initial_flock_size(self) -> int:
        s = self.scenario
        if s.robots.initial is not None:
            return s.robots.initial
        return net.initial_net_size(
            s.robots.count,
            s.supervisor.q_min,
            s.flock.d_rmax,
            s.particles.safety_radius,
            s.robots.radius,
            self.span,
        )

    @functools.cache  # noqa: B019 - one controller per episode, a few net sizes
    def capacity(self, n: int) -> int:
        s = self.scenario
        return net.capacity(
            n, s.flock.d_rmax, s.particles.safety_radius, s.robots.radius, self.span
        )

    @functools.cache  # noqa: B019 - one controller per episode, a few net sizes
    def _radius_range(self, n: int) -> tuple[float, float]:
        f = self.scenario.flock
        return net.net_radius(n, f.d_rmin, self.span), net.net_radius(n, f.d_rmax, self.span)

    @functools.cache  # noqa: B019 - one controller per episode, a few net sizes
    def _nominal_radius(self, n: int) -> float:
        f = self.scenario.flock
        return net.net_radius(n, 0.5 * (f.d_rmin + f.d_rmax), self.span)

    def _initial_state(self) -> NetState:
        """The net just outside the depot, at the depot's depth, mouth toward the workspace."""
        s = self.scenario
        n = self.initial_flock_size()
        members = np.arange(n)
        radius = self._nominal_radius(n)
        arena = np.asarray(s.arena.size, dtype=float)
        depot = np.asarray(s.depot.center, dtype=float)
        outward = arena / 2 - depot
        outward[2] = 0.0
        forward = outward / np.linalg.norm(outward)
        half_extent = float(np.abs(forward) @ np.asarray(s.depot.size)) / 2
        margin = radius + 2 * s.robots.radius
        centre = np.clip(depot + (half_extent + margin) * forward, margin, arena - margin)
        slots = net.cap_slots(centre, forward, radius, n, self.span)
        _, order = linear_sum_assignment(
            np.linalg.norm(self.parking[members][:, None, :] - slots[None, :, :], axis=2)
        )
        state = NetState(
            centre=centre,
            heading=math.atan2(forward[1], forward[0]),
            radius=radius,
            span=self.span,
            members=members[np.argsort(order)],
            forward=forward,
        )
        state.caged = np.zeros(s.particles_total, dtype=bool)
        state.capacity = self.capacity(n)
        return state

    def _slots(self) -> np.ndarray:
        state = self.state
        return net.cap_slots(
            state.centre, state.forward, state.radius, len(state.members), state.span
        )

    def _update_cage(self, xy: np.ndarray, sensed: np.ndarray) -> None:
        state = self.state
        caged = np.zeros_like(state.caged)
        ids = np.flatnonzero(sensed)
        if len(ids):
            caged[ids] = net.inside_net(self.memory.position[ids], xy)
        state.caged = caged
        state.collected = int(caged.sum())

    # -------------------------------------------------------------- motion
    def _advance(self, velocity: np.ndarray) -> None:
        """Move the centre, turn the heading toward the motion, size the net."""
        state = self.state
        speed = float(np.linalg.norm(velocity))
        state.centre = state.centre + velocity * self.dt
        if state.formed:
            self.travelled += speed * self.dt
            self.moving_time += self.dt
        if speed > 1e-3:
            state.forward = net.turn_toward(state.forward, velocity, TURN_RATE * self.dt)
            state.heading = math.atan2(state.forward[1], state.forward[0])
        self._size_net()

    def _size_net(self) -> None:
        """Open the net with its load, within the room the map leaves and the spacing
        limits; open its span into a hemisphere while delivering."""
        state, s = self.state, self.scenario
        n = len(state.members)
        lo, hi = self._radius_range(n)
        load_radius = net.radius_for_load(
            state.collected,
            n,
            s.flock.d_rmin,
            s.flock.d_rmax,
            s.particles.safety_radius,
            s.robots.radius,
            self.span,
        )
        room = self.navigator.clearance_at(state.centre) - s.robots.radius - PLANNING_MARGIN
        wanted_radius = min(max(load_radius, self._nominal_radius(n)), room)
        step = RADIUS_RATE * self.dt
        state.radius = _clamp(
            _clamp(wanted_radius, state.radius - step, state.radius + step), lo, hi
        )
        wanted_span = DELIVERY_SPAN if self._delivering() else self.span
        turn = SPAN_RATE * self.dt
        state.span = _clamp(wanted_span, state.span - turn, state.span + turn)
