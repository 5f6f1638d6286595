"""Deformation (paper 4.3.1, Figure 5): the arc narrows onto an ellipse through passages
narrower than the flock, keeping its cage's area, and comes back round once through.

The shared map is probed across the line to the next waypoint, from the arc's back
to LOOKAHEAD_EXTRA past its front; only where obstacles close in from both sides is
the way a passage. Where even the circle squeezed to D_Rmin spacing does not fit,
the arc is laid on an ellipse narrowed across to the passage, less DEFORM_MARGIN,
and stretched along the heading to keep the cage's area (within [D_Rmin, D_Rmax]),
and its centre slides onto the passage's midline. The planner meanwhile plans with
the clearance of the narrowest deformed arc that holds the load
(`narrowest_clearance`).

The passage is measured at the supervisor's rate, with the plans; the shape follows
it at the control rate, because the arc must react to where its centre is now (in
the passage, or near the goal, where it opens to deliver instead).

Deformation is planar: only a geometry that supports it (the arc) gets one.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from socs_mj.config import Scenario
from socs_mj.control.geometry import arc
from socs_mj.control.geometry.base import FormationGeometry
from socs_mj.control.navigation.grid import GridNavigator
from socs_mj.control.planning import PLANNING_MARGIN, clearance_for, room_for
from socs_mj.control.state import Formation, Passage
from socs_mj.core.events import EventLog
from socs_mj.core.vec import clamp

DEFORM_RATE = 0.1  # m/s: fastest change of a semi-axis while deforming
LOOKAHEAD_STEP = 0.5  # m between clearance samples ahead of a formation
LOOKAHEAD_EXTRA = 2.5  # m looked ahead beyond the formation's front for passages
DEFORM_MARGIN = 0.15  # m a deformed arc keeps inside the passage, for its robots to pass
CENTRING_RATE = 0.5  # 1/s: how fast a deformed arc closes its offset from the midline
CENTRING_SPEED = 0.1  # m/s: at most
DEAD_END = 2.0  # m short of an obstacle straight ahead where looking for passages stops
STILL = np.zeros(2)  # the centring of an arc that is not deformed (read-only, asked every tick)
STILL.flags.writeable = False


class Deformation:
    """Measures the passages ahead of the formations and lays arcs through them."""

    def __init__(
        self,
        scenario: Scenario,
        geometry: FormationGeometry,
        navigator: GridNavigator,
        events: EventLog,
    ):
        self.geometry = geometry
        self.navigator = navigator
        self.events = events
        self.robot_radius = scenario.robots.radius
        self.safety_radius = scenario.particles.safety_radius
        self.arena = np.asarray(scenario.arena.size[:2], dtype=float)
        self.dt = 1.0 / scenario.sim.control_hz
        self._probe_steps: dict[float, np.ndarray] = {}  # reach -> the sides' probe steps

    # --------------------------------------------------------------- sensing
    def measure(self, flock: Formation) -> None:
        """The narrowest passage on the way to the waypoint (None where there is none).

        The probe reaches from the arc's back, so the flock stays deformed until all
        of it is through; an obstacle on one side only is passed by shrinking the
        circle, as in the open.
        """
        last, flock.passage = flock.passage, None
        if flock.waypoint is None:
            return
        offset = flock.waypoint - flock.centre
        dist = math.hypot(*offset.tolist())
        if dist < 1e-6:
            return
        unit = offset / dist
        clear = self.robot_radius + PLANNING_MARGIN
        limit = 2.0 * (self.geometry.radius_range(flock.size)[1] + clear)
        nav = self.navigator
        width, middle, normal = _narrowest(
            (flock.centre, unit, flock.along, flock.along + LOOKAHEAD_EXTRA),
            (self.arena, nav.clearance_grid(), nav.cell),
            (nav.map.obstacle, nav.map.cell, self._steps(limit)),
            limit,
        )
        if math.isinf(width):
            flock.passage = last if flock.deformed and self._squeezed(flock) else None
            return
        flock.passage = Passage(width / 2.0 - clear, middle, normal)

    def _steps(self, reach: float) -> np.ndarray:
        """The distances a point's sides are probed at, a map cell apart up to `reach`
        (kept per reach: it changes with the formation's size only)."""
        steps = self._probe_steps.get(reach)
        if steps is None:
            cell = self.navigator.map.cell
            steps = self._probe_steps[reach] = np.arange(1, int(np.ceil(reach / cell)) + 1) * cell
        return steps

    def _squeezed(self, flock: Formation) -> bool:
        """Whether the centre stands where even the tightest circle does not fit: a
        deformed arc there is still in its passage, whatever the probe says. The probe
        runs along the line to the waypoint, and a waypoint close by or off to a side
        points it into a wall, where it finds no passage; an arc that came round there
        lost its load (narrow_passage seed 4, exploring: 10 of 29 particles)."""
        room = room_for(self.navigator.clearance_at(flock.centre), self.robot_radius)
        return room < self.geometry.radius_range(flock.size)[0]

    # --------------------------------------------------------------- shaping
    def narrowest_clearance(self, flock: Formation) -> float:
        """Clearance of the narrowest deformed arc that still holds the formation's load:
        the planner's hard limit when no path fits its circle."""
        across = arc.narrowest_across(flock.collected, flock.size, self.geometry.sizing)
        return clearance_for(across, self.robot_radius)

    def reshape(
        self, flock: Formation, wanted_radius: float, delivering: bool, caged: int, time_s: float
    ) -> bool:
        """Narrow the arc into the passage, or bring it back round; False where the
        circle fits and the arc is round, so the caller sizes the circle itself."""
        lo, hi = self.geometry.radius_range(flock.size)
        axes = None if delivering else self._axes(flock, lo)
        was_deformed = flock.deformed
        if axes is None and not was_deformed:
            return False
        across, along = axes or (wanted_radius, None)
        step = DEFORM_RATE * self.dt
        floor = self.robot_radius + 2 * self.safety_radius
        flock.radius = max(clamp(across, flock.radius - step, flock.radius + step), floor)
        target = flock.radius if along is None else along
        flock.along = max(clamp(target, flock.along - step, flock.along + step), flock.radius)
        if along is None and flock.along - flock.radius < 1e-3:
            flock.radius = flock.along = clamp(flock.radius, lo, hi)
        if flock.deformed != was_deformed:
            kind = "deformation_start" if flock.deformed else "deformation_end"
            self.events.emit(
                time_s,
                kind,
                across=round(flock.radius, 3),
                along=round(flock.along, 3),
                caged=caged,
            )
        return True

    def _axes(self, flock: Formation, circle_floor: float) -> tuple[float, float] | None:
        """(across, along) of the ellipse for the passage, or None where the circle fits."""
        passage = flock.passage
        if passage is None or passage.half_width >= circle_floor:
            return None
        across = max(passage.half_width - DEFORM_MARGIN, self.robot_radius + 2 * self.safety_radius)
        along, _ = arc.stretched_along(flock.collected, flock.size, across, self.geometry.sizing)
        return across, along

    def centring(self, flock: Formation) -> np.ndarray:
        """A deformed arc slides across onto the passage's midline: planned on coarse
        cells, its centre may pass off-centre, and its tips then catch the walls."""
        passage = flock.passage
        if not flock.deformed or passage is None:
            return STILL
        across = float((passage.middle - flock.centre) @ passage.normal)
        speed = clamp(CENTRING_RATE * across, -CENTRING_SPEED, CENTRING_SPEED)
        return speed * passage.normal


@njit(cache=True)
def _narrowest(line, planner, shared_map, limit):
    """Deformation.measure's probe, in one compiled pass: the free width across the
    points along the line (`line`: the centre, the unit vector to the waypoint, how far
    behind and ahead; _free_line's points behind, nearest last, then ahead), each the
    sum of its two sides (_side, on the map's obstacle cells up to the last of the
    probe steps: `shared_map`), and the first point of the least width under `limit`:
    (that width, the middle of its sides, the normal), the width inf where none is.
    A side stops being probed once the point's width can no longer beat the least so
    far nor `limit`, as only the tightest point's sides are read."""
    centre, unit, back, ahead = line
    obstacle, cell, steps = shared_map
    behind = _free_line(centre, -unit, back, *planner)
    front = _free_line(centre, unit, ahead, *planner)
    normal = np.array([-unit[1], unit[0]])
    least, middle = np.inf, np.empty(2)
    for i in range(len(behind) + len(front)):
        point = behind[len(behind) - 1 - i] if i < len(behind) else front[i - len(behind)]
        bound = min(limit, least)
        left = _side(point, normal, steps, 1.0, 0.0, bound, obstacle, cell)
        right = _side(point, normal, steps, -1.0, left, bound, obstacle, cell)
        width = left + right
        if width < limit and width < least:
            least = width
            shift = 0.5 * (left - right)
            middle[0], middle[1] = point[0] + shift * normal[0], point[1] + shift * normal[1]
    return least, middle, normal


@njit(cache=True)
def _side(point, normal, steps, sign, before, bound, obstacle, cell):
    """The free distance from `point` along `sign` times `normal` to the first mapped
    obstacle cell or the map's edge, up to the last of `steps` (one probe a step);
    the step where `before` and it reach `bound`, once they do: the width across
    then beats nothing, whatever lies beyond."""
    n0, n1 = obstacle.shape
    for step in steps:
        if before + step >= bound:
            return step
        along = step if sign > 0.0 else -step
        x, y = point[0] + along * normal[0], point[1] + along * normal[1]
        outside = x < 0.0 or x >= n0 * cell or y < 0.0 or y >= n1 * cell
        if (
            outside
            or obstacle[min(int(max(x, 0.0) / cell), n0 - 1), min(int(max(y, 0.0) / cell), n1 - 1)]
        ):
            return step
    return steps[-1]


@njit(cache=True)
def _free_line(start, unit, length, arena, clearance, cell):
    """Points every LOOKAHEAD_STEP from `start` along `unit` that the line passes
    through: it ends DEAD_END short of the first mapped obstacle or the arena's edge,
    since a corner the line runs into is no passage (and beyond lies an obstacle's
    unmapped inside, or nothing). The steps are np.arange(0, length + DEAD_END,
    LOOKAHEAD_STEP)'s, bit for bit; a point is blocked where the planner's
    `clearance` grid (cells of side `cell`) is under a cell, or it lies off the arena."""
    total = math.ceil((length + DEAD_END + 1e-9) / LOOKAHEAD_STEP)
    n0, n1 = clearance.shape
    points = np.empty((total, 2))
    end = length
    blocked = False
    for i in range(total):
        x, y = start[0] + i * LOOKAHEAD_STEP * unit[0], start[1] + i * LOOKAHEAD_STEP * unit[1]
        points[i, 0], points[i, 1] = x, y
        if blocked:
            continue
        outside = x < 0.0 or x >= arena[0] or y < 0.0 or y >= arena[1]
        near = clearance[min(int(max(x, 0.0) / cell), n0 - 1), min(int(max(y, 0.0) / cell), n1 - 1)]
        if outside or near < cell:
            end, blocked = i * LOOKAHEAD_STEP - DEAD_END, True
    count = 0
    while count < total and count * LOOKAHEAD_STEP <= end:
        count += 1
    return points[:count]


def warm_up() -> None:
    """Compile the passage probe's kernels, or load them from numba's cache, before
    a first plan."""
    one = np.ones(2)
    _narrowest(
        (one, one, 0.0, 0.0), (one, np.ones((1, 1)), 1.0), (np.ones((1, 1), bool), 1.0, one), 1.0
    )
