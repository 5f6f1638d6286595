"""Detours: a formation's robot that an obstacle cuts off from its slot goes round it.

Slot attraction pulls a robot straight at its slot, so an obstacle between the two
holds it in a potential-field minimum behind the obstacle, and the formation, which
re-centres on robots that lag far behind (control.shape), stops with it: a rock by
the depot's exit held one flock there for a whole run (`socs generate clutter
--seed 13`). At the supervisor's rate, a robot more than LAG_RESET from its slot with
no straight way to it on the map is given the planner's waypoint round the obstacle,
as a travelling recruit is. It steers for that waypoint instead of its slot, and its
lag does not count toward the formation's.
"""

from __future__ import annotations

import numpy as np

from socs_mj.control.planning import Planner
from socs_mj.control.shape import LAG_RESET
from socs_mj.control.state import Formation
from socs_mj.core.vec import largest_distance, norms


class Detours:
    """Waypoints round obstacles for the robots cut off from their slots."""

    def __init__(self, planner: Planner):
        self.planner = planner
        self.waypoints: dict[int, np.ndarray] = {}  # robot -> waypoint, from the last plan

    def plan(self, formations: list[Formation], robot_xy: np.ndarray) -> None:
        """Route each cut-off robot on its own clearance (Planner.route), as recruits are."""
        self.waypoints = {}
        for flock in formations:
            if flock.slots is None or len(flock.slots) != len(flock.members):
                continue
            if largest_distance(flock.slots, robot_xy, flock.members) <= LAG_RESET:
                continue  # none is far (the norms' largest, bit for bit): most plans
            far = norms(flock.slots - robot_xy[flock.members]) > LAG_RESET
            for robot, slot in zip(flock.members[far], flock.slots[far], strict=True):
                waypoint = self.planner.route(robot_xy[robot], slot)  # the slot, in sight
                if not np.array_equal(waypoint, slot):
                    self.waypoints[int(robot)] = waypoint

    def on_detour(self, flock: Formation) -> np.ndarray | None:
        """Which of the formation's robots are on a detour (None: none is)."""
        if not self.waypoints:
            return None
        mask = np.array([int(robot) in self.waypoints for robot in flock.members])
        return mask if mask.any() else None

    def targets(self, flock: Formation) -> np.ndarray:
        """The formation's slots, with each detouring robot's waypoint for its slot."""
        on_detour = self.on_detour(flock)
        if on_detour is None:
            return flock.slots
        targets = np.array(flock.slots, dtype=float)
        for index in np.flatnonzero(on_detour):
            targets[index] = self.waypoints[int(flock.members[index])]
        return targets
