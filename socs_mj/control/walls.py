"""Wall sweeps: a cluster pressed against a wall, into a corner or a pocket is caged
against the wall, mouth first, before it is given up.

The arc's centre keeps its radius and more from obstacles, so an arc standing as near
a wall cluster as it may (its stand point, control.exploration) still has the cluster
beyond its mouth, and the particles fleeing its tips press into the wall: on `socs
generate walls --seed 1` the flock gave up 4 of its 6 clusters at their stand points,
having caged 1 of their 36 particles. Facing the wall, though, the arc needs only
its robots' clearance from it, not its radius, so the sweep, started at the stand
point, goes on from there:

1. close in: the arc heads for the wall along its normal at the cluster (away from
   the mapped obstacle cells within WALL_REACH of it: square to a wall, on the
   diagonal of a corner, out of a pocket), turning its mouth to it first and drifting
   sideways onto the particles, its radius held, until, facing the wall, one of its
   slots comes within a robot's radius and SLOT_GAP of a mapped obstacle: its tips
   then reach the wall (or the pocket's sides), and the particles between are
   enclosed by the robots and the wall;
2. back off: it backs away from the wall, mouth still to it, by BACK_OFF of its radius
   at BACK_SPEED of its speed, and closes its mouth behind the particles, widening
   its span as far as D_Rmax between neighbours allows (up to CLOSED_SPAN). A
   particle the robots surround follows their motion (socs_mj.sim.particles), so the
   enclosed particles come off the wall with it, and the closing tips bring them from
   the mouth into its cage;
3. normal control takes over: the goal ends with its particles caged, or, if they
   stayed behind, with the cluster given up (control.exploration).
"""

from __future__ import annotations

import math

import numpy as np

from socs_mj.control.geometry.arc import SPACING_SLACK
from socs_mj.control.perception import SharedMap
from socs_mj.control.state import Formation, TemporaryGoal, WallSweep
from socs_mj.core.cells import nearest_distances

SLOT_GAP = 0.1  # m between a robot and the mapped wall where the arc stops closing in
BACK_OFF = 1.0  # of R_F: how far the arc backs off the wall, mouth still to it
BACK_SPEED = 0.5  # of the speed, backing off: the enclosed particles must keep up
SWEEP_PATIENCE = 45.0  # s a sweep may take in all before its goal ends
FACING_FLOOR = 0.1  # of the speed the arc closes in at while still turning to the wall
SQUARE = math.cos(math.radians(10.0))  # an arc turned less off the wall's normal faces it
WALL_REACH = 1.0  # m around the cluster whose mapped obstacle cells give the wall's normal
CLOSED_SPAN = math.radians(320.0)  # the widest span backing off (robots stay apart)


def start_sweep(goal: TemporaryGoal, shared_map: SharedMap, centre, time_s: float) -> bool:
    """Sweep a cluster goal from where the flock stands (its stand point): once per
    goal, so False when it already had its sweep, or no wall faces the flock there."""
    if goal.sweep is not None:
        return False
    cells = shared_map.obstacle_points(goal.position[None], WALL_REACH)
    near = cells[np.linalg.norm(cells - goal.position, axis=1) < WALL_REACH]
    if not len(near):
        return False
    away = goal.position - near.mean(axis=0)
    distance = float(np.linalg.norm(away))
    if distance < 1e-6 or away @ (np.asarray(centre) - goal.position) <= 0.0:
        return False
    goal.sweep = WallSweep(away / distance, time_s)
    return True


def sweep_holds(goal: TemporaryGoal, time_s: float) -> bool:
    """Whether a sweep under way keeps its goal: till it is done, or out of patience."""
    sweep = goal.sweep
    return sweep is not None and sweep.phase != "done" and time_s - sweep.started < SWEEP_PATIENCE


def sweeping(flock: Formation) -> bool:
    """Whether the formation's motion is its goal's sweep's (not the planner's)."""
    goal = flock.temporary_goal
    return goal is not None and goal.sweep is not None and goal.sweep.phase != "done"


def backing(flock: Formation) -> bool:
    """Whether the formation backs off a wall: its heading is then held, mouth to it."""
    return sweeping(flock) and flock.temporary_goal.sweep.phase == "back"


class SweepMotion:
    """The sweeping formation's velocity, at the control rate, from the shared map."""

    def __init__(self, shared_map: SharedMap, robot_radius: float, d_rmax: float):
        self.map = shared_map
        self.reach = robot_radius + SLOT_GAP
        self.spacing = d_rmax - SPACING_SLACK

    def span(self, flock: Formation, span: float) -> float:
        """The span the formation opens to: `span`, or backing off a wall the widest
        its neighbours' spacing allows, up to CLOSED_SPAN (its mouth closes)."""
        if not backing(flock):
            return span
        chord = min(self.spacing / (2.0 * flock.radius), 1.0)
        return max(span, min(CLOSED_SPAN, (flock.size - 1) * 2.0 * math.asin(chord)))

    def facing(self, flock: Formation) -> np.ndarray | None:
        """Where a closing arc turns its mouth: square to the wall, not along its motion.
        Turned along it, the sideways drift onto particles fleeing along the wall held
        the heading off square, so the arc never counted as facing the wall, and closed
        in till its patience ran out, never backing off (generated `walls-3`, seed 0:
        23 particles, none caged). None when not closing in: the motion leads."""
        if not sweeping(flock) or flock.temporary_goal.sweep.phase != "close":
            return None
        return -flock.temporary_goal.sweep.normal

    def velocity(self, flock: Formation, speed: float) -> np.ndarray | None:
        """The centre's velocity for its sweep's phase, moving the sweep on as its
        phases end; None once it is done (normal control again)."""
        sweep = flock.temporary_goal.sweep
        facing = flock.heading_cosine(-sweep.normal)
        if sweep.phase == "close" and facing > SQUARE and self._at_wall(flock):
            sweep.phase, sweep.stop = "back", flock.centre.copy()
        if sweep.phase == "close":
            return _closing(flock, sweep.normal) * speed * max(facing, FACING_FLOOR)
        if np.linalg.norm(flock.centre - sweep.stop) >= BACK_OFF * flock.radius:
            sweep.phase = "done"
            return None
        return sweep.normal * BACK_SPEED * speed

    def _at_wall(self, flock: Formation) -> bool:
        """Whether a slot of the formation is within a robot and SLOT_GAP of a mapped
        obstacle."""
        if flock.slots is None:
            return False
        reach = self.reach + self.map.cell
        cells = self.map.obstacle_points(flock.slots, reach)
        if not len(cells):
            return False
        gaps = nearest_distances(flock.slots, cells, reach)
        return bool((gaps < self.reach).any())


def _closing(flock: Formation, normal: np.ndarray) -> np.ndarray:
    """The way in: square to the wall, drifting sideways onto the cluster's particles
    as they flee along it."""
    offset = flock.temporary_goal.position - flock.centre
    way = -normal + (offset - (offset @ normal) * normal) / max(flock.radius, 1e-9)
    return way / np.linalg.norm(way)
