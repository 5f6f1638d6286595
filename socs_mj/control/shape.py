"""The formations' shape dynamics, each control tick: where the virtual centre goes,
how the heading turns, how wide the formation opens and how far its span.

* Motion: the centre cruises toward its waypoint, slowed while robots lag their
  slots (and, merging, while close to the meeting point); a formation whose robots
  lag far behind re-centres on them.
* Heading: it turns toward the motion at TURN_RATE at most, so the cage does not
  spill, and no faster than its outermost slots can be followed. A slot swings at
  the turn rate times the radius, on top of the centre's motion; the turn takes at
  most TURN_SHARE of SLOT_SPEED_SHARE of a robot's top speed, and the centre slows
  to what the swing leaves. A wide formation therefore turns slower and advances
  slower while it turns, and its robots keep their slots and their spacing
  (`expansion`'s 14 robots round 110 particles had swung their tips faster than
  a robot drives, and lost their spacing in about 6% of ticks). A planar arc that
  carries particles while exploring moves only where it faces, slowing to a stop as
  its motion turns half its span off its heading, and turns there: backing up, it
  left the particles in its mouth behind.
* Sidesteps: a deformed arc slides onto its passage's midline, and a loaded arc
  steps off an obstacle inside the circle that holds its load, without turning for
  either (`ShapeDynamics._sidestep`).
* Size: the formation opens as far as its load needs and shrinks to the room the
  map leaves around its centre (a loaded arc meanwhile steps off to make that room),
  within its spacing limits; Deformation takes over where even the tightest circle
  does not fit a passage.
* Pushing: a formation carrying particles that do not follow it is shaped by
  control.pushing instead.
* Span: near the goal in Exploitation the arc opens into a pushing line
  (DELIVERY_SPAN): the robots' mean entering the goal starts the unloading
  (control.delivery), and a half circle keeps that mean well behind the particles
  it pushes.
"""

from __future__ import annotations

import math

import numpy as np

from socs_mj.config import Scenario
from socs_mj.control.deformation import Deformation
from socs_mj.control.geometry.base import FormationGeometry
from socs_mj.control.navigation.protocol import Navigator
from socs_mj.control.planning import room_for
from socs_mj.control.pushing import Pushing
from socs_mj.control.state import Formation
from socs_mj.control.walls import SweepMotion, backing, sweeping
from socs_mj.core.vec import clamp, clip_vector, largest_distance, length

LAG_SCALE = 0.3  # m: slot error that halves the flock's speed
LAG_RESET = 0.6  # m: slot error at which the formation re-centres on its robots
TURN_RATE = 0.25  # rad/s: fastest rotation of the formation
SLOT_SPEED_SHARE = 0.8  # of a robot's top speed its slot may move at; the rest corrects lags
TURN_SHARE = 0.5  # of that slot speed a turn may take, so a turning formation still advances
RADIUS_RATE = 0.05  # m/s: fastest opening or closing of the formation
DELIVERY_SPAN = math.pi  # rad: arc span while pushing the load into the goal
SPAN_RATE = 0.2  # rad/s: fastest opening or closing of the arc's span
CLEARING_RATE = 0.5  # 1/s: how fast a loaded arc steps off an obstacle inside its load's circle
CLEARING_SPEED = 0.1  # m/s: at most


def expected_load(flock: Formation, split: bool) -> int:
    """The load to open the formation for: what it cages, or for a sub-flock the cluster
    it is after, since its small arc would otherwise push the cluster ahead."""
    goal = flock.temporary_goal
    if split and goal is not None and goal.kind == "cluster":
        return max(flock.collected, goal.count)
    return flock.collected


class ShapeDynamics:
    """Moves, turns and sizes a formation at the control rate."""

    def __init__(
        self,
        scenario: Scenario,
        geometry: FormationGeometry,
        navigator: Navigator,
        deformation: Deformation | None,
        pushing: Pushing | None,
    ):
        self.geometry = geometry
        self.navigator = navigator
        self.deformation = deformation
        self.pushing = pushing
        self.dt = 1.0 / scenario.sim.control_hz
        self.cruise_speed = scenario.flock.cruise_speed
        self.slot_speed = SLOT_SPEED_SHARE * scenario.robots.max_speed
        self.robot_radius = scenario.robots.radius
        self.goal = np.asarray(scenario.goal.center, dtype=float)
        self.goal_radius = scenario.goal.radius
        self.sweep = SweepMotion(navigator.map, scenario.robots.radius, scenario.flock.d_rmax)

    def lag(
        self, flock: Formation, robot_xy: np.ndarray, formed: bool, skip: np.ndarray | None = None
    ) -> float:
        """The largest slot error of the formation's robots (rows `flock.members` of
        `robot_xy`; `skip`: a mask of them not counted, those on a detour); a formed
        formation whose robots lag too far behind re-centres on them."""
        slots, members = flock.slots, flock.members
        if slots is None or len(slots) != len(members):
            slots = self.geometry.slots(flock)
        if skip is not None:
            if skip.all():
                return 0.0
            slots, members = slots[~skip], members[~skip]
        lag = largest_distance(slots, robot_xy, members)
        if formed and lag > LAG_RESET:
            flock.centre = flock.centre + (robot_xy[members] - slots).mean(axis=0)
        return lag

    def velocity(self, flock: Formation, lag: float, exploiting: bool) -> np.ndarray:
        """Cruise toward the waypoint, slowing while robots lag their slots; a wall
        sweep (control.walls) moves the formation itself. In plain floats on the 2- or
        3-vector: numpy's scalar products cost a microsecond each."""
        speed = self.cruise_speed / (1.0 + lag / LAG_SCALE)
        swept = self.sweep.velocity(flock, speed) if sweeping(flock) else None
        if swept is not None:
            return swept
        if flock.waypoint is None:
            return np.zeros_like(flock.centre)
        offset = [
            w - c for w, c in zip(flock.waypoint.tolist(), flock.centre.tolist(), strict=True)
        ]
        dist = math.hypot(*offset)
        if self.pushes(flock):
            speed *= self.pushing.speed_share(flock, self.delivering(flock, exploiting))
        if flock.merging:
            speed *= min(1.0, dist / max(flock.radius, 1e-9))
        scale = max(dist, 1e-9)
        return np.array([speed * o / scale for o in offset])

    def _sidestep(self, flock: Formation, exploiting: bool) -> np.ndarray:
        """The steps off the planned motion that the heading does not turn for: a
        deformed arc sliding onto its passage's midline (Deformation.centring) and a
        loaded arc stepping off an obstacle (`_clearing`). Turning for them turned a
        deformed arc across its passage, where its tip caught a wall and fell 0.8 m
        behind its slot (`narrow_passage`, seed 1, probed: its spacing kept on 95.4%
        of ticks). A wall sweep and a formation with no waypoint hold their line. The
        step comes on top of the speed the turn left, by at most CLEARING_SPEED."""
        if flock.waypoint is None or sweeping(flock):
            return 0 * flock.centre
        step = 0 * flock.centre if self.delivering(flock, exploiting) else self._clearing(flock)
        if self.deformation is not None:
            step = step + self.deformation.centring(flock)
        return step

    def _clearing(self, flock: Formation) -> np.ndarray:
        """A loaded arc by an obstacle that its load's circle does not clear steps
        away from it, up the map's clearance, as fast as it falls short. Shrinking
        to the room there alone squeezed its load out (generated `clutter-10`, seed 1:
        50 caged, 27 lost by one rock at 290-320 s); not shrinking pressed its robots
        against the rock and off their spacing. A deformed arc, one at a passage (which
        Deformation centres) and a merging one (which meets its other half) do not. A
        pushing formation's tight ring steps off by the same circle, which is wider
        than the ring; so measured (`static` neutral). Planar only: an arc's geometry
        is the one that supports pushing."""
        zero = 0 * flock.centre
        if not (flock.collected and self.geometry.supports_pushing):
            return zero
        if flock.merging or flock.deformed or flock.passage is not None:
            return zero
        short = self._holding(flock.collected, flock.size) - self._room(flock)
        if short <= 0.0:
            return zero
        navigator = self.navigator
        x, y = flock.centre.tolist()
        cell = navigator.cell
        ascent = (
            navigator.clearance_at(np.array([x + cell, y]))
            - navigator.clearance_at(np.array([x - cell, y])),
            navigator.clearance_at(np.array([x, y + cell]))
            - navigator.clearance_at(np.array([x, y - cell])),
        )
        steepness = math.hypot(*ascent)
        if steepness < 1e-9:
            return zero
        speed = min(CLEARING_RATE * short, CLEARING_SPEED) / steepness
        return np.array([speed * ascent[0], speed * ascent[1]])

    def _room(self, flock: Formation) -> float:
        """The widest the formation may open where its centre stands, by the map."""
        return room_for(self.navigator.clearance_at(flock.centre), self.robot_radius)

    def _holding(self, load: int, n: int) -> float:
        """The radius a formation of n opens to for `load`: what holds it, at least nominal."""
        return max(self.geometry.load_radius(load, n), self.geometry.nominal_radius(n))

    def advance(
        self,
        flock: Formation,
        velocity: np.ndarray,
        exploiting: bool,
        load: int,
        caged: int,
        time_s: float,
        squeeze: bool = False,
        lag: float = 0.0,
    ) -> np.ndarray:
        """Turn the heading, move the virtual centre, size the formation and its span
        (`squeeze`: to its tightest circle, to get unstuck; `lag`: its robots' largest
        slot error, which slows a loaded arc's turn); returns the velocity the
        centre moved at, slowed by the turn (the robots' common velocity). A wall sweep
        holds the size; closing in, it turns square to the wall (SweepMotion.facing),
        and backing off it holds the heading."""
        if math.hypot(*velocity.tolist()) > 1e-3 and not backing(flock):
            velocity = self._turn(flock, velocity, self.sweep.facing(flock), lag)
            if flock.collected and flock.forward is None:
                velocity = velocity * self._ahead_of_load(flock, velocity)
        velocity = velocity + self._sidestep(flock, exploiting)
        dt = self.dt
        flock.centre = np.array(
            [c + v * dt for c, v in zip(flock.centre.tolist(), velocity.tolist(), strict=True)]
        )
        if self.pushes(flock):
            self.pushing.reshape(flock, self.delivering(flock, exploiting), self.dt)
            return velocity
        if not sweeping(flock):
            self._size(flock, load, exploiting, caged, time_s, squeeze)
        wanted_span = DELIVERY_SPAN if self.delivering(flock, exploiting) else self.geometry.span
        wanted_span = self.sweep.span(flock, wanted_span)
        turn = SPAN_RATE * self.dt
        flock.span = clamp(wanted_span, flock.span - turn, flock.span + turn)
        return velocity

    def _turn(
        self,
        flock: Formation,
        velocity: np.ndarray,
        toward: np.ndarray | None = None,
        lag: float = 0.0,
    ) -> np.ndarray:
        """Turn toward the motion (or `toward`) as fast as the outermost slots can be
        followed, and slow the centre by what the turn's swing takes of the slots' speed.

        The swing is measured at the radius, the formation's half-width: an arc
        deformed along its heading is in a passage, and turning it at the rate its
        length allows would press it into the passage's walls. A loaded arc also
        turns slower while its robots lag (`lag`, their largest slot error), as its
        centre moves slower: its robots touch the particles, and a turn drags its tips
        through the load, which holds them back (`expansion`, seed 2: a tip 0.3-0.4 m
        behind its slot, and a gap of 1.03 m against D_Rmax = 0.9). A net's fish flee
        it untouched, and waiting so cost `reef_3d` its chases."""
        turn_rate = min(TURN_RATE, TURN_SHARE * self.slot_speed / max(flock.radius, 1e-9))
        if flock.collected and self.geometry.supports_pushing:
            turn_rate /= 1.0 + lag / LAG_SCALE
        heading = velocity if toward is None else toward
        swing = self.geometry.turn(flock, heading, turn_rate * self.dt) / self.dt * flock.radius
        return clip_vector(velocity, max(self.slot_speed - swing, 0.0))

    @staticmethod
    def _ahead_of_load(flock: Formation, velocity: np.ndarray) -> float:
        """The share of its speed a loaded arc moves at: all of it straight ahead, none
        at half its span off its heading or more, linear in the cosine between. Its
        particles follow the robots only as far as the robots surround them, so an arc
        backing up (its heading lagging a waypoint behind it) left those in its mouth:
        generated `rooms-12`, seed 1, lost 27 of 30 so. Stopping already where the
        motion turns sideways cost a wide flock, which turns slowly, its time to
        explore (`large`). It holds in Exploitation too: the flock then turns for the
        goal, often further than a right angle, and turning as it moved let its load
        out by the mouth (`wall_capture.py --pockets`, `pocket32`, seed 5: 9 caged, 3
        delivered; 7 so)."""
        stop = math.cos(0.5 * flock.span)
        cosine = flock.heading_cosine(velocity) / math.hypot(*velocity.tolist())
        return clamp((cosine - stop) / (1.0 - stop), 0.0, 1.0)

    def _size(self, flock: Formation, load: int, exploiting: bool, caged: int, time_s, squeeze):
        """Open with the load, shrink to the room there is (or deform, where it must)."""
        geometry, n = self.geometry, flock.size
        wanted_radius = min(self._holding(load, n), self._room(flock))
        if squeeze:
            wanted_radius = 0.0  # the radius range's floor: the tightest circle
        if self.deformation is not None and self.deformation.reshape(
            flock, wanted_radius, self.delivering(flock, exploiting), caged, time_s
        ):
            return
        lo, hi = geometry.radius_range(n)
        step = RADIUS_RATE * self.dt
        radius = clamp(wanted_radius, flock.radius - step, flock.radius + step)
        flock.radius = flock.along = clamp(radius, lo, hi)

    def pushes(self, flock: Formation) -> bool:
        return self.pushing is not None and self.pushing.pushes(flock)

    def delivering(self, flock: Formation, exploiting: bool) -> bool:
        """Near the goal in Exploitation: the arc opens into a pushing line."""
        if not exploiting:  # exploring: no distance to measure, twice a tick
            return False
        return length(flock.centre - self.goal) < self.goal_radius + 2 * flock.radius
