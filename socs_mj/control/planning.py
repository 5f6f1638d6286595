"""Planning: waypoints for the formations and the recruits on the shared map, and the
clearances they plan with.

A formation's centre keeps its own radius, a robot's radius and PLANNING_MARGIN from
mapped obstacles. Where no path fits that, it may squeeze down to the clearance of
its tightest circle (neighbours D_Rmin apart), and a flock that can deform further
down to its narrowest deformed arc that still holds its load (`squeeze`). While
exploring, the goal region is a keep-out zone: entering it would end the run.

The Planner owns that state: the least clearance and the keep-out of its last plan.
Route queries between plans (the explorer weighing goals, the split rule weighing
clusters) are answered under the same clearance, so they see the flock's way as it
last planned it.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from socs_mj.config import Scenario
from socs_mj.control.geometry import arc, geometry_for
from socs_mj.control.geometry.base import FormationGeometry
from socs_mj.control.navigation import grid, voxel
from socs_mj.control.navigation.protocol import Clearance, KeepOut, Navigator
from socs_mj.control.state import Formation

PLANNING_MARGIN = 0.15  # m: clearance the planner keeps beyond the formation's robots
RECRUIT_MARGIN = 0.15  # m: clearance a travelling recruit keeps from mapped obstacles


def clearance_for(radius: float, robot_radius: float) -> float:
    """Clearance from obstacles the centre of a formation of `radius` plans with."""
    return radius + robot_radius + PLANNING_MARGIN


def room_for(clearance: float, robot_radius: float) -> float:
    """The widest radius a formation may open to where its centre has `clearance` from
    mapped obstacles: clearance_for's inverse."""
    return clearance - robot_radius - PLANNING_MARGIN


def narrowest_way(scenario: Scenario) -> float:
    """The narrowest gap the flock can pass at all, plus a planner cell each side (the
    planner measures clearances on its cells): twice the least clearance of an empty
    deformed arc in the plane (about 2 m for the default robots, as measured with doors);
    in 3D, where the voxel planner cuts off only what lies within its hard clearance of
    a rock, twice that."""
    geometry = geometry_for(scenario)
    if not geometry.supports_deformation:
        return 2.0 * (voxel.HARD_CLEARANCE + voxel.COARSE)
    across = arc.narrowest_across(0, scenario.robots.count, geometry.sizing)
    return 2.0 * (clearance_for(across, scenario.robots.radius) + grid.COARSE)


class Planner:
    """Waypoints and route queries on the flock's navigator, under one clearance state."""

    def __init__(
        self,
        navigator: Navigator,
        geometry: FormationGeometry,
        scenario: Scenario,
        squeeze: Callable[[Formation], float] | None = None,
    ):
        """`squeeze(flock)`: the clearance of the narrowest shape the formation can take
        through a passage (control.deformation), or None for a flock that cannot deform."""
        self.navigator = navigator
        self.geometry = geometry
        self.robot_radius = scenario.robots.radius
        self.goal = np.asarray(scenario.goal.center, dtype=float)
        self.goal_radius = scenario.goal.radius
        self.squeeze = squeeze
        self.least: float | None = None  # the hard clearance of the last plan
        self.keep_out: KeepOut = ()  # the regions the last plan kept out of
        self.formation: Formation | None = None  # the formation the last plan was for
        self.depot_keep_out: KeepOut = ()  # the parked robots' discs, in the last keep-out
        self._depot: tuple = ()  # their reach and the parked robots' slots, as bytes
        self.past_depot = False  # the explorer's goal lies past them: plans leave them out
        self.traps: KeepOut = ()  # where the flock got stuck for good (control.stuck)

    @property
    def map(self):
        """The shared map the navigator plans on."""
        return self.navigator.map

    # ------------------------------------------------------------ clearances
    def clearance_for(self, radius: float) -> float:
        return clearance_for(radius, self.robot_radius)

    def inflation(self, flock: Formation) -> float:
        """Clearance a formation's centre needs from obstacles: the arc and its robots."""
        return self.clearance_for(flock.radius)

    def least_clearance(self, flock: Formation) -> float:
        """Clearance of the formation squeezed to its tightest circle (neighbours D_Rmin
        apart): the planner's hard limit."""
        return self.clearance_for(self.geometry.radius_range(flock.size)[0])

    def clearance(
        self, inflation: float, squeezed: bool = False, past_depot: bool = False
    ) -> Clearance:
        """A query's clearance: `inflation`, under the last plan's squeeze and keep-out;
        `squeezed`, under the narrowest shape the last planned formation can take;
        `past_depot`, without the parked robots' discs."""
        least = self.narrowest() if squeezed else self.least
        keep_out = self.keep_out
        if past_depot:
            keep_out = tuple(disc for disc in keep_out if disc not in self.depot_keep_out)
        return Clearance(inflation, least, keep_out)

    def narrowest(self) -> float | None:
        """The least clearance the last planned formation can squeeze down to: its
        narrowest deformed arc, or its tightest circle if that is narrower or it
        cannot deform (None before any plan)."""
        flock = self.formation
        return self.least if flock is None else self._narrowest_for(flock)

    def _narrowest_for(self, flock: Formation) -> float:
        least = self.least_clearance(flock)
        return least if self.squeeze is None else min(least, round(self.squeeze(flock), 1))

    # ----------------------------------------------------- route queries
    def travel(self, start: np.ndarray, points: np.ndarray, inflation: float, *way) -> np.ndarray:
        """Travel costs; `way`: `clearance`'s squeezed and past_depot."""
        return self.navigator.travel(start, points, self.clearance(inflation, *way))

    def reachable(self, start: np.ndarray, inflation: float, *way) -> np.ndarray:
        return self.navigator.reachable(start, self.clearance(inflation, *way))

    def open_point(self, point: np.ndarray, inflation: float) -> np.ndarray:
        return self.navigator.open_point(point, self.clearance(inflation))

    def blocked(self, inflation: float) -> np.ndarray:
        return self.navigator.blocked(self.clearance(inflation))

    # ----------------------------------------------------------------- plans
    def begin(self, flock: Formation) -> None:
        """The state before the first plan: the starting formation's hard limit."""
        self.least = self.least_clearance(flock)

    def keep_out_for(self, flock: Formation, exploring: bool, parked: np.ndarray) -> None:
        """While exploring, the formation's centre keeps out of the goal region; always,
        out of reach of the robots parked in the depot, which its robots would jam
        against (no rangefinder maps a robot), unless the explorer found the way on
        only past them (`past_depot`), and out of the `traps` the stuck watch set.
        Rounded, so the keep-out, and the grids it shapes, change only when the
        formation's size does. An unchanged keep-out is kept as the very tuple it
        was, and so are the depot's discs: the navigator's caches compare it whole on
        every query, which is one identity test then, not a test of each disc's
        floats."""
        self.formation = flock
        goal = ((tuple(self.goal), self.goal_radius + flock.radius),) if exploring else ()
        reach = round(flock.radius + 2 * self.robot_radius, 1)
        depot = (reach, parked.tobytes())
        if depot != self._depot:
            self._depot = depot
            self.depot_keep_out = tuple((tuple(p), reach) for p in parked)
        keep_out = goal + (() if self.past_depot else self.depot_keep_out) + self.traps
        if keep_out != self.keep_out:
            self.keep_out = keep_out

    def waypoint(self, flock: Formation, target: np.ndarray) -> np.ndarray:
        """Plan for the formation's circle; if no path fits it and the flock may
        deform, plan for its narrowest deformed arc instead."""
        inflation = self.inflation(flock)
        self.least = self.least_clearance(flock)
        if self.squeeze is not None and not self.navigator.can_reach(
            flock.centre, target, self.clearance(inflation)
        ):
            self.least = self._narrowest_for(flock)
        return self.navigator.waypoint(flock.centre, target, self.clearance(inflation))

    def fit(self, flock: Formation) -> np.ndarray:
        """Where a formation's centre fits its tightest circle on the map: where it is,
        or the nearest open cell (a depot exit an obstacle crowds, say)."""
        least = self.least_clearance(flock)
        cells = self.map.obstacle_points()
        if not len(cells) or np.linalg.norm(cells - flock.centre, axis=1).min() >= least:
            return flock.centre
        return self.navigator.open_point(flock.centre, self.clearance(least))

    def route(self, start: np.ndarray, target: np.ndarray) -> np.ndarray:
        """A lone robot's waypoint (a recruit's): its own clearance, no keep-out. It
        leaves the last plan's clearance as it was: the explorer's queries that follow
        ask about the formation's way, not the robot's."""
        clearance = Clearance(self.robot_radius + RECRUIT_MARGIN)
        return self.navigator.waypoint(start, target, clearance)
