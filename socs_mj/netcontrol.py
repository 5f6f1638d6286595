"""The flock controller for dims = 3: the same online model, with a net instead of an arc.

NetController is socs_mj.controller.FlockController with its geometry swapped:
slots on a spherical cap (socs_mj.net) instead of an arc, a voxel map and a 3D
planner (socs_mj.voxelnav) instead of the planar grid, a heading that is a unit
vector turned at a bounded rate instead of an angle, and the cage test "inside the
convex hull of the net's robots" instead of "inside the arc's polygon". Perception,
the supervisor, temporary goals, potential fields, the depot start and delivery are
the 2D code, unchanged.

Of the flock actions (socs_mj.actions), Expansion carries over: recruits travel
from the depot through the voxel planner to gaps left on the cap, and the net
grows. Deformation and Split do not. Deformation lays the arc on a planar
ellipse narrowed to a passage probed across the heading in the plane; a net
passes between rocks by shrinking its cap to neighbours D_Rmin apart, and a
gap in a 3D wall has two widths, not one. Split and Merge weigh detours on the
planar travel map and meet on a planar cell; in open water the voxel planner
sends the whole net round a rock at little cost. Both are switched off here
whatever the scenario says.

FlockState.heading stays the yaw of the net's heading (for logs and cameras);
NetState.forward holds the full 3D direction.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from socs_mj import net
from socs_mj.controller import (
    DELIVERY_SPAN,
    PLANNING_MARGIN,
    RADIUS_RATE,
    SPAN_RATE,
    TURN_RATE,
    FlockController,
    FlockState,
    Formation,
    _clamp,
)
from socs_mj.exploration import RANDOM_CANDIDATES, RANDOM_GOAL_SCALE, Explorer, TemporaryGoal
from socs_mj.voxelnav import COARSE, VoxelMap, VoxelNavigator

VOXEL = 0.2  # m: fine voxel of the shared 3D map


@dataclass
class NetState(FlockState):
    """FlockState plus the first net's 3D heading (a unit vector)."""

    forward: np.ndarray | None = None


@dataclass
class Net(Formation):
    """A formation whose slots lie on a spherical cap facing `forward`."""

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

    def _action_flags(self):
        """Expansion carries over to the net; Deformation and Split do not (module docstring)."""
        return dataclasses.replace(self.scenario.flock, deformation=False, split=False)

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
        radius = self._nominal_radius(n)
        arena = np.asarray(s.arena.size, dtype=float)
        depot = np.asarray(s.depot.center, dtype=float)
        outward = arena / 2 - depot
        outward[2] = 0.0
        forward = outward / np.linalg.norm(outward)
        half_extent = float(np.abs(forward) @ np.asarray(s.depot.size)) / 2
        margin = radius + 2 * s.robots.radius
        centre = np.clip(depot + (half_extent + margin) * forward, margin, arena - margin)
        heading = math.atan2(forward[1], forward[0])
        flock = Net(centre, heading, radius, radius, self.span, np.arange(n), forward=forward)
        members = np.arange(n)
        flock.members = self._arc_order(members, self._layout(flock, n), self.parking[members])
        flock.caged = np.zeros(s.particles_total, dtype=bool)
        state = NetState(
            centre=centre, heading=heading, radius=radius, span=self.span, members=flock.members
        )
        state.formations = [flock]
        state.caged = flock.caged
        state.capacity = self.capacity(n)
        self._sync_state(state)
        return state

    def _sync_state(self, state: NetState | None = None) -> None:
        state = state or self.state
        super()._sync_state(state)
        state.forward = state.formations[0].forward

    def _layout(self, flock: Net, size: int) -> np.ndarray:
        """All `size` slot positions of the net's cap, gaps included."""
        return net.cap_slots(flock.centre, flock.forward, flock.radius, size, flock.span)

    @staticmethod
    def _inside(points: np.ndarray, robots: np.ndarray) -> np.ndarray:
        """Points the net's robots cage: inside their convex hull."""
        return net.inside_net(points, robots)

    # -------------------------------------------------------------- motion
    def _advance(self, flock: Net, velocity: np.ndarray, time_s: float) -> None:
        """Move the centre, turn the heading toward the motion, size the net."""
        state = self.state
        speed = float(np.linalg.norm(velocity))
        flock.centre = flock.centre + velocity * self.dt
        if state.formed and flock is state.formations[0]:
            self.travelled += speed * self.dt
            self.moving_time += self.dt
        if speed > 1e-3:
            flock.forward = net.turn_toward(flock.forward, velocity, TURN_RATE * self.dt)
            flock.heading = math.atan2(flock.forward[1], flock.forward[0])
        self._size_net(flock)

    def _size_net(self, flock: Net) -> None:
        """Open the net with its load, within the room the map leaves and the spacing
        limits; open its span into a hemisphere while delivering."""
        s = self.scenario
        n = flock.size
        lo, hi = self._radius_range(n)
        load_radius = net.radius_for_load(
            flock.collected,
            n,
            s.flock.d_rmin,
            s.flock.d_rmax,
            s.particles.safety_radius,
            s.robots.radius,
            self.span,
        )
        room = self.navigator.clearance_at(flock.centre) - s.robots.radius - PLANNING_MARGIN
        wanted_radius = min(max(load_radius, self._nominal_radius(n)), room)
        step = RADIUS_RATE * self.dt
        radius = _clamp(_clamp(wanted_radius, flock.radius - step, flock.radius + step), lo, hi)
        flock.radius = flock.along = radius
        wanted_span = DELIVERY_SPAN if self._delivering(flock) else self.span
        turn = SPAN_RATE * self.dt
        flock.span = _clamp(wanted_span, flock.span - turn, flock.span + turn)
