"""The flock controller for dims = 3: the same online model, with a net instead of an arc.

NetController is socs_mj.control.controller.FlockController with its geometry swapped:
slots on a spherical cap (socs_mj.control.geometry.net) instead of an arc, a voxel map and a 3D
planner (socs_mj.control.navigation.voxel) instead of the planar grid, a heading that is a unit
vector turned at a bounded rate instead of an angle, and the cage test "inside the
convex hull of the net's robots" instead of "inside the arc's polygon". Perception,
the supervisor, temporary goals, potential fields, the depot start and delivery are
the 2D code, unchanged.

Of the flock actions (socs_mj.control.actions), Expansion carries over: recruits travel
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

from socs_mj.control.controller import (
    TURN_RATE,
    FlockController,
    FlockState,
    Formation,
)
from socs_mj.control.exploration import Explorer
from socs_mj.control.geometry import net
from socs_mj.control.navigation.voxel import COARSE, VoxelMap, VoxelNavigator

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
    """Temporary goals in 3D: particle clusters as in 2D, random goals among unexplored
    voxels, scored with a box footprint."""

    def _explored_cells(self) -> np.ndarray:
        return (
            self.map.explored
        )  # kept on the planner's coarse voxels (socs_mj.control.navigation.voxel)

    @staticmethod
    def _uncovered(unexplored: np.ndarray, footprint_cells: float) -> np.ndarray:
        size = 2 * int(math.ceil(footprint_cells)) + 1
        return ndimage.uniform_filter(unexplored.astype(float), size=size, mode="constant")


class NetController(FlockController):
    """The online SOCS model for a fishing net of robots in 3D."""

    state_type = NetState
    spacing_slack = 0.0  # the cap's spacing is read nearest-neighbour (socs_mj.env.metrics)

    def __init__(self, scenario, rng, gains=None, explorer_factory=NetExplorer, events=None):
        super().__init__(scenario, rng, gains, explorer_factory, events)

    def _action_flags(self):
        """Expansion carries over to the net; Deformation and Split do not (module docstring)."""
        return dataclasses.replace(self.scenario.flock, deformation=False, split=False)

    def _mapping(self) -> tuple[VoxelMap, VoxelNavigator]:
        voxels = VoxelMap(
            self.scenario.arena.size, self.scenario.robots.sensors.obstacle_range, VOXEL, COARSE
        )
        return voxels, VoxelNavigator(voxels, COARSE)

    # ----------------------------------------------------------- geometry
    @functools.cache  # noqa: B019 - one controller per episode, a few net sizes
    def capacity(self, n: int) -> int:
        s = self.scenario
        return net.capacity(
            n, s.flock.d_rmax, s.particles.safety_radius, s.robots.radius, self.span
        )

    def _spacing_radius(self, n: int, spacing: float) -> float:
        return net.net_radius(n, spacing, self.span)

    def _load_radius(self, load: int, n: int) -> float:
        f, p, r = self.scenario.flock, self.scenario.particles, self.scenario.robots.radius
        return net.radius_for_load(load, n, f.d_rmin, f.d_rmax, p.safety_radius, r, self.span)

    def _formation(self, centre, facing: np.ndarray, radius: float, members) -> Net:
        forward = facing / np.linalg.norm(facing)
        heading = math.atan2(forward[1], forward[0])
        return Net(centre, heading, radius, radius, self.span, members, forward=forward)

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
    def _turn(self, flock: Net, velocity: np.ndarray) -> None:
        """Turn the 3D heading toward the motion at TURN_RATE at most; `heading` keeps
        its yaw."""
        flock.forward = net.turn_toward(flock.forward, velocity, TURN_RATE * self.dt)
        flock.heading = math.atan2(flock.forward[1], flock.forward[0])
