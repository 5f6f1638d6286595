"""One control tick of the online SOCS model: perception -> supervisor -> formation
-> potential fields -> velocity commands.

The flock is anonymous and leaderless: its shared state (the formation's virtual
centre, heading and radius, the map, the particle memory) is what the robots agree
on by communication, and every robot runs the same rule on it. The controller sees
the world only through the robots' own positions and velocities, their
rangefinders and the particles within R_part (socs_mj.perception).

Life of a run:

* Depot start: the n0 robots nearest the workspace (socs_mj.formation gives n0)
  take slots on an arc just outside the depot, mouth toward the workspace, while
  the others stay parked. The flock waits until its slots are filled.
* Exploration: temporary goals from socs_mj.exploration, clusters of sensed
  particles first, random unexplored cells otherwise.
* Exploitation, when the supervisor says so: the final goal.
* Motion: the centre moves toward a waypoint (socs_mj.navigation) at cruise speed,
  slowed while the robots lag their slots; the heading turns toward the motion at a
  bounded rate so the cage does not spill; the radius opens with the load; each
  robot follows potential fields (socs_mj.potential).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from socs_mj import formation
from socs_mj.exploration import Explorer, TemporaryGoal
from socs_mj.geometry import point_in_polygon
from socs_mj.navigation import Navigator
from socs_mj.perception import ParticleMemory, SharedMap
from socs_mj.potential import (
    FieldGains,
    clip_speed,
    neighbour_repulsion,
    obstacle_repulsion,
)
from socs_mj.scenario import Scenario, depot_slots
from socs_mj.supervisor import Behaviour, SupervisorInput, make_supervisor
from socs_mj.world import ray_directions

FORMED_ERROR = 0.25  # m: slot error under which the flock leaves the depot
LAG_SCALE = 0.3  # m: slot error that halves the flock's speed
TURN_RATE = 0.25  # rad/s: fastest rotation of the arc
RADIUS_RATE = 0.05  # m/s: fastest opening or closing of the arc
AIM_THROUGH = 0.5  # of R_F: how far beyond a cluster's centroid the flock aims
PLANNING_MARGIN = 0.15  # m: clearance the planner keeps beyond the arc's robots
DELIVERY_SPAN = math.pi  # rad: arc span while pushing the load into the goal
SPAN_RATE = 0.2  # rad/s: fastest opening or closing of the arc's span
MIN_SPEED_SHARE = 0.5  # of cruise speed: the lowest v̄ eq. 3 assumes
PARK_STEP = 0.3  # m: largest slot error a parked robot corrects at full gain
LAG_RESET = 0.6  # m: slot error at which the formation re-centres on its robots


@dataclass
class FlockState:
    """What the flock agrees on; exposed for observations, metrics and logs."""

    centre: np.ndarray
    heading: float
    radius: float
    span: float  # current arc span (rad): the configured one, opened while delivering
    members: np.ndarray  # robot indices in arc order
    behaviour: Behaviour = Behaviour.EXPLORATION
    formed: bool = False
    temporary_goal: TemporaryGoal | None = None
    temporary_goals: list[TemporaryGoal] = field(default_factory=list)
    collected: int = 0
    caged: np.ndarray | None = None  # bool per particle id (sensed inside the arc)
    distance_to_goal: float = 0.0
    critical_distance: float = 0.0
    fd: float = 1.0
    capacity: int = 0
    exploit_time: float | None = None
    exploit_reason: str = ""
    events: list[tuple[float, str, dict]] = field(default_factory=list)


class FlockController:
    """The paper's online model for one flock, ticking at the control rate."""

    def __init__(
        self,
        scenario: Scenario,
        rng: np.random.Generator,
        gains: FieldGains | None = None,
        explorer_factory=Explorer,
    ):
        """`explorer_factory(scenario, rng, map, navigator, memory)` makes what picks the
        temporary goals (socs_mj.exploration.Explorer's interface): an offline planner
        plugs in here."""
        self.scenario = scenario
        self.rng = rng
        self.gains = gains or FieldGains()
        self.dt = 1.0 / scenario.sim.control_hz
        self.supervisor_every = max(
            int(round(scenario.sim.control_hz / scenario.sim.supervisor_hz)), 1
        )
        self.span = math.radians(scenario.flock.arc_span_deg)
        self.ray_directions = ray_directions(scenario)
        self.parking = depot_slots(scenario)
        self.goal = np.asarray(scenario.goal.center, dtype=float)
        self.supervisor = make_supervisor(scenario.supervisor)
        self.map, self.navigator = self._mapping()
        self.memory = ParticleMemory(
            scenario.particles_total, scenario.robots.sensors.particle_range, scenario.dims
        )
        self.explorer = explorer_factory(scenario, rng, self.map, self.navigator, self.memory)
        self.ticks = 0
        self.waypoint: np.ndarray | None = None
        self.travelled = 0.0  # m the formation's centre has covered since it formed
        self.moving_time = 0.0  # s since it formed
        self.state = self._initial_state()
        self.navigator.least = self._least_clearance(len(self.state.members))
        self.slots = self._slots()  # where the robots should be now (kept between ticks)

    # ----------------------------------------------------------------- set-up
    def _mapping(self) -> tuple[SharedMap, Navigator]:
        """The shared map and the planner on it (socs_mj.netcontrol makes 3D ones)."""
        shared_map = SharedMap(
            self.scenario.arena.size, self.scenario.robots.sensors.obstacle_range
        )
        return shared_map, Navigator(shared_map)

    def initial_flock_size(self) -> int:
        s = self.scenario
        if s.robots.initial is not None:
            return s.robots.initial
        return formation.initial_flock_size(
            s.robots.count,
            s.supervisor.q_min,
            s.flock.d_rmax,
            s.particles.safety_radius,
            s.robots.radius,
            self.span,
        )

    @functools.cache  # noqa: B019 - one controller per episode, a few flock sizes
    def capacity(self, n: int) -> int:
        s = self.scenario
        return formation.capacity(
            n, s.flock.d_rmax, s.particles.safety_radius, s.robots.radius, self.span
        )

    @functools.cache  # noqa: B019 - one controller per episode, a few flock sizes
    def _radius_range(self, n: int) -> tuple[float, float]:
        f = self.scenario.flock
        return formation.arc_radius(n, f.d_rmin, self.span), formation.arc_radius(
            n, f.d_rmax, self.span
        )

    @functools.cache  # noqa: B019 - one controller per episode, a few flock sizes
    def _nominal_radius(self, n: int) -> float:
        f = self.scenario.flock
        return formation.arc_radius(n, 0.5 * (f.d_rmin + f.d_rmax), self.span)

    def _initial_state(self) -> FlockState:
        n = self.initial_flock_size()
        members = np.arange(n)
        radius = self._nominal_radius(n)
        arena = np.asarray(self.scenario.arena.size[:2], dtype=float)
        depot = np.asarray(self.scenario.depot.center[:2], dtype=float)
        outward = arena / 2 - depot
        heading = math.atan2(outward[1], outward[0])
        unit = outward / np.linalg.norm(outward)
        half_extent = float(np.abs(unit) @ np.asarray(self.scenario.depot.size[:2])) / 2
        margin = radius + 2 * self.scenario.robots.radius
        centre = np.clip(depot + (half_extent + margin) * unit, margin, arena - margin)
        slots = formation.arc_slots(centre, heading, radius, n, self.span)
        _, order = linear_sum_assignment(
            np.linalg.norm(self.parking[members][:, None, :] - slots[None, :, :], axis=2)
        )
        arc_order = members[np.argsort(order)]
        state = FlockState(
            centre=centre, heading=heading, radius=radius, span=self.span, members=arc_order
        )
        state.caged = np.zeros(self.scenario.particles_total, dtype=bool)
        state.capacity = self.capacity(n)
        return state

    # ------------------------------------------------------------------ tick
    def tick(self, time_s: float, robot_xy, ranges, particle_xy) -> np.ndarray:
        """Velocity commands (N, 2) for all robots, from this tick's sensing.

        Mapping obstacles, sensing particles and the potential fields run every tick;
        free and explored cells, the cage count Q, the supervisor and the planner at
        the supervisor's rate, which is all their decisions need.
        """
        members = self.state.members
        xy = robot_xy[members]
        slow = self.ticks % self.supervisor_every == 0
        self.map.integrate_rays(xy, self.ray_directions, ranges[members], mark_free=slow)
        sensed = self.memory.sense(xy, particle_xy)
        if slow:
            self._update_cage(xy, sensed)
            self.map.mark_explored(xy, self.scenario.robots.sensors.particle_range)
            self._supervise(time_s, xy)
            self._plan()
        self.ticks += 1
        command = self._park_idle(robot_xy)
        command[members] = self._flock_commands(time_s, robot_xy, ranges)
        return command

    def _update_cage(self, xy: np.ndarray, sensed: np.ndarray) -> None:
        state = self.state
        caged = np.zeros_like(state.caged)
        ids = np.flatnonzero(sensed)
        if len(ids) and len(xy) >= 3:
            caged[ids] = point_in_polygon(self.memory.position[ids], xy)
        state.caged = caged
        state.collected = int(caged.sum())

    # ------------------------------------------------------------ supervisor
    def _supervise(self, time_s: float, xy: np.ndarray) -> None:
        state = self.state
        s = self.scenario
        state.distance_to_goal = float(np.linalg.norm(self.goal - xy.mean(axis=0)))
        state.critical_distance = self._mean_speed() * (s.supervisor.t_max - time_s)
        decision = self.supervisor.decide(
            SupervisorInput(
                time_s=time_s,
                distance_to_goal=state.distance_to_goal,
                critical_distance=state.critical_distance,
                collected=state.collected,
                capacity_max=self.capacity(len(state.members)),
                distance_to_temporary_goal=self._temporary_goal_distance(),
                arena_diagonal=float(np.hypot(*s.arena.size[:2])),
            )
        )
        state.fd = decision.fd
        if (
            decision.behaviour == Behaviour.EXPLOITATION
            and state.behaviour != Behaviour.EXPLOITATION
        ):
            self._start_exploitation(time_s, decision.reason)
        if state.behaviour == Behaviour.EXPLORATION and state.formed:
            self._update_temporary_goal(time_s)

    def _mean_speed(self) -> float:
        """v̄ of eq. 3: the formation's mean speed since it left the depot, bounded
        by [MIN_SPEED_SHARE, 1] times the cruise speed (its intended pace)."""
        cruise = self.scenario.flock.cruise_speed
        if self.moving_time <= 0.0:
            return cruise
        return _clamp(self.travelled / self.moving_time, MIN_SPEED_SHARE * cruise, cruise)

    def _start_exploitation(self, time_s: float, reason: str) -> None:
        state = self.state
        state.behaviour = Behaviour.EXPLOITATION
        state.exploit_time = time_s
        state.exploit_reason = reason
        state.temporary_goal = None
        state.events.append((time_s, "behaviour", {"behaviour": "exploitation", "reason": reason}))

    def _temporary_goal_distance(self) -> float | None:
        goal = self.state.temporary_goal
        return None if goal is None else float(np.linalg.norm(goal.position - self.state.centre))

    def _update_temporary_goal(self, time_s: float) -> None:
        state = self.state
        goal = self.explorer.update(
            state, time_s, self._inflation(), self.capacity(len(state.members))
        )
        if goal is None:
            self._start_exploitation(time_s, "explored")
        elif goal is not state.temporary_goal:
            state.temporary_goal = goal
            state.temporary_goals.append(goal)
            event = {"kind": goal.kind, "x": float(goal.position[0]), "y": float(goal.position[1])}
            state.events.append((time_s, "temporary_goal", {**event, "count": goal.count}))

    # ---------------------------------------------------------------- motion
    def _target(self) -> np.ndarray | None:
        """The final goal, or the temporary one; a cluster is aimed through, not at.

        Particles flee the arc's back, so aiming the centre at a cluster's centroid
        stalls the flock behind it; aiming half a radius beyond lets the cage pass
        over the cluster.
        """
        state = self.state
        if state.behaviour == Behaviour.EXPLOITATION:
            return self.goal
        goal = state.temporary_goal
        if goal is None:
            return None
        if goal.kind != "cluster":
            return goal.position
        offset = goal.position - state.centre
        return goal.position + AIM_THROUGH * state.radius * offset / max(
            np.linalg.norm(offset), 1e-9
        )

    def _flock_commands(self, time_s: float, robot_xy, ranges) -> np.ndarray:
        state = self.state
        s = self.scenario
        members = state.members
        xy = robot_xy[members]
        slots = self.slots if len(self.slots) == len(members) else self._slots()
        lag = float(np.sqrt(((slots - xy) ** 2).sum(axis=1).max()))
        if state.formed and lag > LAG_RESET:
            state.centre = state.centre + (xy - slots).mean(axis=0)
        if not state.formed and lag < FORMED_ERROR:
            state.formed = True
            state.events.append((time_s, "formed", {"robots": int(len(members))}))
        velocity = self._flock_velocity(lag) if state.formed else np.zeros_like(state.centre)
        self._advance(velocity)
        self.slots = self._slots()
        caged_xy = self.memory.position[state.caged]
        radius = s.robots.radius
        command = (
            velocity
            + self.gains.slot * (self.slots - xy)
            + neighbour_repulsion(xy, robot_xy, caged_xy, radius, s.particles.radius, self.gains)
            + obstacle_repulsion(ranges[members], self.ray_directions, radius, self.gains)
        )
        return clip_speed(command, s.robots.max_speed)

    def _slots(self) -> np.ndarray:
        state = self.state
        return formation.arc_slots(
            state.centre, state.heading, state.radius, len(state.members), state.span
        )

    def _least_clearance(self, n: int) -> float:
        """Clearance of the flock squeezed to its tightest arc (neighbours D_Rmin apart)."""
        return self._radius_range(n)[0] + self.scenario.robots.radius + PLANNING_MARGIN

    def _inflation(self) -> float:
        """Clearance the flock's centre needs from obstacles: the arc and its robots."""
        return self.state.radius + self.scenario.robots.radius + PLANNING_MARGIN

    def _plan(self) -> None:
        """Refresh the waypoint at the supervisor's rate: planning is the slow part."""
        state = self.state
        exploring = state.behaviour == Behaviour.EXPLORATION
        keep_out = self.scenario.goal.radius + state.radius
        self.navigator.set_keep_out(((tuple(self.goal), keep_out),) if exploring else ())
        target = self._target()
        self.waypoint = (
            None
            if target is None
            else self.navigator.waypoint(state.centre, target, self._inflation())
        )

    def _flock_velocity(self, lag: float) -> np.ndarray:
        """Cruise toward the waypoint, slowing while robots lag their slots."""
        state = self.state
        if self.waypoint is None:
            return np.zeros_like(state.centre)
        offset = self.waypoint - state.centre
        dist = math.hypot(*offset)
        speed = self.scenario.flock.cruise_speed / (1.0 + lag / LAG_SCALE)
        return speed * offset / max(dist, 1e-9)

    def _advance(self, velocity: np.ndarray) -> None:
        """Move the virtual centre, turn the heading toward the motion, size the arc."""
        state = self.state
        state.centre = state.centre + velocity * self.dt
        if state.formed:
            self.travelled += math.hypot(*velocity) * self.dt
            self.moving_time += self.dt
        speed = math.hypot(*velocity)
        if speed > 1e-3:
            wanted = math.atan2(velocity[1], velocity[0])
            turn = (wanted - state.heading + math.pi) % (2 * math.pi) - math.pi
            state.heading += _clamp(turn, -TURN_RATE * self.dt, TURN_RATE * self.dt)
        n = len(state.members)
        lo, hi = self._radius_range(n)
        f, p = self.scenario.flock, self.scenario.particles
        load_radius = formation.radius_for_load(
            state.collected,
            n,
            f.d_rmin,
            f.d_rmax,
            p.safety_radius,
            self.scenario.robots.radius,
            self.span,
        )
        clearance = self.navigator.clearance_at(state.centre)
        room = clearance - self.scenario.robots.radius - PLANNING_MARGIN
        wanted_radius = min(max(load_radius, self._nominal_radius(n)), room)
        step = RADIUS_RATE * self.dt
        state.radius = _clamp(wanted_radius, state.radius - step, state.radius + step)
        wanted_span = DELIVERY_SPAN if self._delivering() else self.span
        turn = SPAN_RATE * self.dt
        state.span = _clamp(wanted_span, state.span - turn, state.span + turn)
        state.radius = _clamp(state.radius, lo, hi)

    def _delivering(self) -> bool:
        """Near the goal in Exploitation, the arc opens into a pushing line (DELIVERY_SPAN).

        The run ends when the robots' mean enters the goal; a half circle keeps that
        mean well behind the particles it pushes, so they are inside by then.
        """
        state = self.state
        reach = self.scenario.goal.radius + 2 * state.radius
        return state.behaviour == Behaviour.EXPLOITATION and (
            np.linalg.norm(state.centre - self.goal) < reach
        )

    def _park_idle(self, robot_xy: np.ndarray) -> np.ndarray:
        """Parked robots hold their depot slots."""
        return self.gains.slot * np.clip(self.parking - robot_xy, -PARK_STEP, PARK_STEP)


def _clamp(value: float, lo: float, hi: float) -> float:
    """Scalar clip: np.clip costs microseconds per call on Python floats."""
    return float(min(max(value, lo), hi))
