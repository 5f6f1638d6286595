"""Expansion (paper 4.1.1): the flock recruits robots waiting in the depot.

Once the cage holds EXPAND_AT of C(n) and robots wait in the depot, the flock weighs
recruiting one or two of them:

* gain: the particles the larger formation could still take, C(n + k) - C(n),
  capped by the particles it can expect to find beyond the room it has left. The
  expectation is the known uncaged particles outside the goal, plus as many again
  per unit of unexplored area as it found per unit explored;
* cost: time. The recruits travel from the depot at full speed while the flock
  keeps herding; the flock recruits only when the time it has to spare before eq.
  3's critical distance is reached exceeds their trip plus FILL_TIME to use the room.

It takes two robots when the expected particles exceed what one more robot adds,
one otherwise, and none when the gain is below MIN_EXTRA_PARTICLES. With no robot
left in the depot the flock cannot grow, and a full flock then exploits (the
supervisor's capacity condition, eq. 4). Nor does a formation that pushes its load
(control.pushing) recruit: a recruit's gap is a hole in its back, and a recruit that
gets inside its tight ring is held at the centre by the ring's repulsion (generated
`static-4`: one rode there some 90 s, and ploughed the load out when it gave up and went
home).

The formation opens gaps next to its tip nearest the recruits and grows onto its
larger layout; the recruits travel through the planner and join within
JOIN_DISTANCE of their slots. The decision runs at the supervisor's rate; a recruit
joins at the control rate, the tick it reaches its slot, so it does not overshoot
the slot while waiting for the next decision.
"""

from __future__ import annotations

import math

import numpy as np

from socs_mj.config import Scenario
from socs_mj.control.geometry.base import FormationGeometry, assign_slots
from socs_mj.control.perception import ParticleMemory
from socs_mj.control.planning import Planner
from socs_mj.control.potential import FieldGains, neighbour_repulsion, obstacle_repulsion
from socs_mj.control.pushing import Pushing
from socs_mj.control.state import FlockState
from socs_mj.core.events import EventLog
from socs_mj.core.vec import clip_speed, length

EXPAND_AT = 0.7  # of C(n): load at which the flock weighs an expansion
MIN_EXTRA_PARTICLES = 2  # expected extra particles below which recruiting is not worth it
FILL_TIME = 30.0  # s the flock needs after the recruits arrive to use the room they add
DETOUR = 1.3  # travel over straight distance assumed for a recruit's trip
JOIN_DISTANCE = 0.3  # m from its slot at which a recruit joins the formation
RECRUIT_PATIENCE = 120.0  # s after which recruits still out go back to the depot
ARRIVAL = 0.5  # m from its waypoint within which a recruit slows down


def gap_slots(slots: np.ndarray, toward: np.ndarray, count: int) -> tuple[int, ...]:
    """`count` neighbouring inner slots nearest `toward`, left free for recruits.

    The tips stay taken so the mouth does not widen while the recruits arrive.
    """
    size = len(slots)
    first, last = (1, size - 1 - count) if size - 2 >= count else (0, size - count)
    starts = np.arange(first, last + 1)
    spots = np.array([slots[s : s + count].mean(axis=0) for s in starts])
    start = int(starts[np.argmin(np.linalg.norm(spots - toward, axis=1))])
    return tuple(range(start, start + count))


class Expansion:
    """Decides when to recruit, and brings the recruits into the first formation."""

    def __init__(
        self,
        scenario: Scenario,
        geometry: FormationGeometry,
        planner: Planner,
        memory: ParticleMemory,
        events: EventLog,
        gains: FieldGains,
        ray_directions: np.ndarray,
        pushing: Pushing | None = None,
    ):
        """`pushing` tells whether the formation pushes its load (None: it never does)."""
        self.scenario = scenario
        self.pushing = pushing
        self.geometry = geometry
        self.planner = planner
        self.memory = memory
        self.events = events
        self.gains = gains
        self.ray_directions = ray_directions
        self.goal = np.asarray(scenario.goal.center, dtype=float)
        self.waypoints: dict[int, np.ndarray] = {}  # each recruit's, from the last plan
        self.since = 0.0  # when the current expansion started

    # ----------------------------------------------------------------- rules
    def plan(self, state: FlockState, robot_xy: np.ndarray, mean_speed: float) -> list[int]:
        """Robots to recruit from the depot now (module docstring); empty for none."""
        flock, capacity = state.first, self.geometry.capacity
        if self.pushing is not None and self.pushing.pushes(flock):
            return []
        parked = state.parked(self.scenario.robots.count)
        n = flock.size
        now = capacity(n)
        if not parked or state.collected < EXPAND_AT * now:
            return []
        expected = self.expected_particles(state) - (now - state.collected)
        one_more = capacity(n + 1) - now
        count = 2 if len(parked) >= 2 and expected > one_more else 1
        extra = min(capacity(n + count) - now, expected)
        if extra < MIN_EXTRA_PARTICLES:
            return []
        distance = np.linalg.norm(robot_xy[parked] - flock.centre, axis=1)
        recruits = [parked[i] for i in np.argsort(distance, kind="stable")[:count]]
        trip = DETOUR * float(np.sort(distance)[count - 1]) / self.scenario.robots.max_speed
        spare = (state.critical_distance - state.distance_to_goal) / mean_speed
        return recruits if spare > trip + FILL_TIME else []

    def expected_particles(self, state: FlockState) -> float:
        """Particles the flock can still expect to collect: the known uncaged ones
        outside the goal, and the unexplored area at the density found so far."""
        memory = self.memory
        outside = np.linalg.norm(memory.position - self.goal, axis=1) > self.scenario.goal.radius
        known = memory.known & outside
        explored = float(self.planner.map.explored.mean())
        found = int(known.sum())
        unseen = found * (1.0 - explored) / max(explored, 0.05)
        return float((known & ~state.caged).sum()) + unseen

    # -------------------------------------------------------------- executor
    def consider(self, state: FlockState, time_s: float, robot_xy, mean_speed: float) -> None:
        """Start an expansion if the rules ask for one."""
        recruits = self.plan(state, robot_xy, mean_speed)
        if recruits:
            self.start(state, time_s, robot_xy, recruits)

    def start(self, state: FlockState, time_s: float, robot_xy, recruits: list[int]) -> None:
        """Open gaps in the formation nearest the recruits; it grows to its new size."""
        flock = state.first
        size = flock.size + len(recruits)
        slots = self.geometry.layout(flock, size)
        toward = robot_xy[recruits].mean(axis=0)
        flock.gaps = gap_slots(slots, toward, len(recruits))
        state.recruits = assign_slots(
            np.asarray(recruits), slots[list(flock.gaps)], robot_xy[recruits]
        ).tolist()
        self.since = time_s
        self.events.emit(time_s, "expansion_start", recruits=list(state.recruits), robots=size)

    def plan_routes(self, state: FlockState, robot_xy: np.ndarray) -> None:
        """Each recruit's waypoint to its gap, around known obstacles (supervisor rate)."""
        for robot, target in zip(state.recruits, self._targets(state), strict=True):
            self.waypoints[robot] = self.planner.route(robot_xy[robot], target)

    def commands(self, state: FlockState, time_s: float, robot_xy, ranges, command) -> None:
        """Recruits head for their gap slots and join on arrival; too slow, they go home."""
        for robot, target in zip(list(state.recruits), self._targets(state), strict=True):
            command[robot] = self._command(robot, target, robot_xy, ranges)
            if length(target - robot_xy[robot]) < JOIN_DISTANCE:
                self._join(state, time_s, robot)
        if state.recruits and time_s - self.since > RECRUIT_PATIENCE:
            self._abandon(state, time_s)

    def _targets(self, state: FlockState) -> np.ndarray:
        flock = state.first
        return self.geometry.layout(flock, flock.size)[list(flock.gaps)]

    def _command(self, robot: int, target, robot_xy, ranges) -> np.ndarray:
        """Full speed toward the waypoint, easing in, pushed off robots and obstacles."""
        robots, particles = self.scenario.robots, self.scenario.particles
        aim = self.waypoints.get(robot, target)
        offset = aim - robot_xy[robot]
        dist = max(math.hypot(*offset), 1e-9)
        velocity = robots.max_speed * offset / dist * min(1.0, dist / ARRIVAL)
        push = neighbour_repulsion(
            robot_xy[robot][None],
            robot_xy,
            robot_xy[:0],
            robots.radius,
            particles.radius,
            self.gains,
        ) + obstacle_repulsion(ranges[robot][None], self.ray_directions, robots.radius, self.gains)
        return clip_speed(velocity[None] + push, robots.max_speed)[0]

    def _join(self, state: FlockState, time_s: float, robot: int) -> None:
        flock = state.first
        index = state.recruits.index(robot)
        order = flock.slot_order()
        order[flock.gaps[index]] = robot
        flock.gaps = flock.gaps[:index] + flock.gaps[index + 1 :]
        state.recruits.pop(index)
        flock.members = np.array([r for r in order if r >= 0])
        flock.slots = self.geometry.slots(flock)
        self.waypoints.pop(robot, None)
        self.events.emit(time_s, "recruit_joined", robot=int(robot))
        if not state.recruits:
            self.events.emit(time_s, "expansion_end", robots=len(flock.members))

    def _abandon(self, state: FlockState, time_s: float) -> None:
        """Recruits that could not reach the flock in time go back to the depot."""
        flock = state.first
        left = list(state.recruits)
        flock.members = np.array([r for r in flock.slot_order() if r != -1])
        flock.gaps = ()
        flock.slots = self.geometry.slots(flock)
        state.recruits = []
        self.waypoints.clear()
        self.events.emit(time_s, "expansion_end", abandoned=left)
