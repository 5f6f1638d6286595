"""One control tick of the online SOCS model: perception -> supervisor -> formation
-> potential fields -> velocity commands.

The flock is anonymous and leaderless: its shared state (the formations' virtual
centres, headings and shapes, the map, the particle memory) is what the robots agree
on by communication, and every robot runs the same rule on it. The controller sees
the world only through the robots' own positions and velocities, their
rangefinders and the particles within R_part (socs_mj.control.perception).

Life of a run:

* Depot start: the n0 robots nearest the workspace (socs_mj.control.geometry.arc gives n0)
  take slots on an arc just outside the depot, mouth toward the workspace, while
  the others stay parked. The flock waits until its slots are filled.
* Exploration: temporary goals from socs_mj.control.exploration, clusters of sensed
  particles first, random unexplored cells otherwise.
* Exploitation, when the supervisor says so: the final goal.
* Motion: each formation's centre moves toward a waypoint (socs_mj.control.navigation.grid) at
  cruise speed, slowed while its robots lag their slots; the heading turns toward
  the motion at a bounded rate so the cage does not spill; the shape opens with the
  load; each robot follows potential fields (socs_mj.control.potential).
* Actions (socs_mj.control.actions decides when): Expansion recruits parked robots into gaps
  the arc opens for them; Deformation lays the arc on an ellipse through passages
  narrower than the flock; Split makes two sub-flocks, one per dense cluster, which
  Merge again into one arc.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from socs_mj.config import Flock, Scenario
from socs_mj.control import actions
from socs_mj.control.exploration import Explorer, TemporaryGoal
from socs_mj.control.geometry import arc as formation
from socs_mj.control.navigation.grid import Navigator
from socs_mj.control.perception import ParticleMemory, SharedMap
from socs_mj.control.potential import (
    FieldGains,
    neighbour_repulsion,
    obstacle_repulsion,
)
from socs_mj.control.supervisor import Behaviour, SupervisorInput, make_supervisor
from socs_mj.core.events import EventLog
from socs_mj.core.geometry import point_in_polygon
from socs_mj.core.rays import ray_directions
from socs_mj.core.vec import clamp, clip_speed
from socs_mj.sim.layout import depot_slots

FORMED_ERROR = 0.25  # m: slot error under which a formation counts as formed (settled)
LAG_SCALE = 0.3  # m: slot error that halves the flock's speed
TURN_RATE = 0.25  # rad/s: fastest rotation of the arc
RADIUS_RATE = 0.05  # m/s: fastest opening or closing of the arc
DEFORM_RATE = 0.1  # m/s: fastest change of a semi-axis while deforming
AIM_THROUGH = 0.5  # of R_F: how far beyond a cluster's centroid the flock aims
PLANNING_MARGIN = 0.15  # m: clearance the planner keeps beyond the arc's robots
DELIVERY_SPAN = math.pi  # rad: arc span while pushing the load into the goal
SPAN_RATE = 0.2  # rad/s: fastest opening or closing of the arc's span
MIN_SPEED_SHARE = 0.5  # of cruise speed: the lowest v̄ eq. 3 assumes
PARK_STEP = 0.3  # m: largest slot error a parked robot corrects at full gain
LAG_RESET = 0.6  # m: slot error at which the formation re-centres on its robots
LOOKAHEAD_STEP = 0.5  # m between clearance samples ahead of a formation
LOOKAHEAD_EXTRA = 2.5  # m looked ahead beyond the formation's front for passages
DEFORM_MARGIN = 0.15  # m a deformed arc keeps inside the passage, for its robots to pass
CENTRING_RATE = 0.5  # 1/s: how fast a deformed arc closes its offset from the midline
CENTRING_SPEED = 0.1  # m/s: at most
DEAD_END = 2.0  # m short of an obstacle straight ahead where looking for passages stops
SPACING_SLACK = 0.05  # m the widest arc's slots stay under D_Rmax: robots lag their slots
RECRUIT_MARGIN = 0.15  # m: clearance a travelling recruit keeps from mapped obstacles


@dataclass
class Formation:
    """One arc of robots and what it cages: the flock, or one of two sub-flocks.

    The arc lies on an ellipse with semi-axis `along` on the heading and `radius`
    across it; undeformed, the two are equal and the arc is circular.
    """

    centre: np.ndarray
    heading: float
    radius: float  # half-width across the heading: R_F when undeformed
    along: float  # semi-axis on the heading
    span: float
    members: np.ndarray  # robot indices in arc order (gaps left out)
    gaps: tuple[int, ...] = ()  # slot indices kept free for arriving recruits
    temporary_goal: TemporaryGoal | None = None
    caged: np.ndarray | None = None  # bool per particle id, inside this arc
    collected: int = 0
    waypoint: np.ndarray | None = None
    slots: np.ndarray | None = None  # where its members should be now
    merging: bool = False  # a sub-flock heading for the merge point
    settled: bool = True  # False from a split or merge until its robots reach their slots
    critical_distance: float = 0.0  # the flock's D_C, for the explorer
    passage: float = math.inf  # m of half-width the passage ahead leaves the arc
    passage_middle: np.ndarray | None = None  # a point on its midline, where narrowest
    passage_normal: np.ndarray | None = None  # unit vector across it

    @property
    def size(self) -> int:
        """Robots the arc is laid out for, recruits still on their way included."""
        return len(self.members) + len(self.gaps)

    @property
    def deformed(self) -> bool:
        return self.along > self.radius + 1e-6


@dataclass(frozen=True)
class FlockOutcome:
    """What a run's summary reports of the flock's own decisions (a log rebuilds it)."""

    temporary_goal_origins: tuple[np.ndarray, ...]  # where each goal was when chosen
    caged: int  # Q at the end
    exploit_time: float | None
    exploit_reason: str


@dataclass
class FlockState:
    """What the flock agrees on; exposed for observations, metrics and logs.

    `centre`, `heading`, `radius`, `span` and `temporary_goal` are those of the first
    formation; `members`, `caged` and `collected` cover all of them.
    """

    centre: np.ndarray
    heading: float
    radius: float
    span: float  # current arc span (rad): the configured one, opened while delivering
    members: np.ndarray  # robot indices in arc order, formation after formation
    behaviour: Behaviour = Behaviour.EXPLORATION
    formed: bool = False
    temporary_goal: TemporaryGoal | None = None
    temporary_goals: list[TemporaryGoal] = field(default_factory=list)
    collected: int = 0
    caged: np.ndarray | None = None  # bool per particle id (sensed inside an arc)
    distance_to_goal: float = 0.0
    critical_distance: float = 0.0
    fd: float = 1.0
    capacity: int = 0
    exploit_time: float | None = None
    exploit_reason: str = ""
    formations: list[Formation] = field(default_factory=list)
    recruits: list[int] = field(default_factory=list)  # robots on their way to join
    along: float = 0.0  # first formation's semi-axis on the heading

    @property
    def transition(self) -> bool:
        """Forming, expanding, splitting or merging: spacing rules are suspended."""
        return (
            not self.formed
            or bool(self.recruits)
            or len(self.formations) > 1
            or not all(f.settled for f in self.formations)
        )

    @property
    def groups(self) -> list[np.ndarray]:
        """Each formation's robots in arc order."""
        return [f.members for f in self.formations]

    def outcome(self) -> FlockOutcome:
        return FlockOutcome(
            tuple(goal.origin for goal in self.temporary_goals),
            self.collected,
            self.exploit_time,
            self.exploit_reason,
        )


class FlockController:
    """The paper's online model for one flock, ticking at the control rate."""

    state_type = FlockState
    spacing_slack = SPACING_SLACK

    def __init__(
        self,
        scenario: Scenario,
        rng: np.random.Generator,
        gains: FieldGains | None = None,
        explorer_factory=Explorer,
        events: EventLog | None = None,
    ):
        """`explorer_factory(scenario, rng, map, navigator, memory)` makes what picks the
        temporary goals (socs_mj.control.exploration.Explorer's interface): an offline planner
        plugs in here."""
        self.scenario = scenario
        self.rng = rng
        self.events = EventLog() if events is None else events
        self.gains = gains or FieldGains()
        self.dt = 1.0 / scenario.sim.control_hz
        self.supervisor_every = max(
            int(round(scenario.sim.control_hz / scenario.sim.supervisor_hz)), 1
        )
        self.span = math.radians(scenario.flock.arc_span_deg)
        self.flags = self._action_flags()
        self.ray_directions = ray_directions(scenario.robots.sensors.rays, scenario.dims)
        self.parking = depot_slots(scenario)
        self.goal = np.asarray(scenario.goal.center, dtype=float)
        self.supervisor = make_supervisor(scenario.supervisor)
        self.map, self.navigator = self._mapping()
        self.memory = ParticleMemory(
            scenario.particles_total, scenario.robots.sensors.particle_range, scenario.dims
        )
        self.explorer = explorer_factory(scenario, rng, self.map, self.navigator, self.memory)
        self.ticks = 0
        self.travelled = 0.0  # m the formation's centre has covered since it formed
        self.moving_time = 0.0  # s since it formed
        self.recruit_waypoints: dict[int, np.ndarray] = {}
        self.recruit_since = 0.0
        self.merge_since: float | None = None
        self.merge_target: np.ndarray | None = None
        self.state = self._initial_state()
        self.navigator.least = self._least_clearance(self.state.formations[0])
        self.slots = self._all_slots()  # where the members should be now (kept between ticks)

    # ----------------------------------------------------------------- set-up
    def _action_flags(self) -> Flock:
        """The [flock] switches of the actions this controller may take."""
        return self.scenario.flock

    def _mapping(self) -> tuple[SharedMap, Navigator]:
        """The shared map and the planner on it (socs_mj.control.netcontrol makes 3D ones)."""
        shared_map = SharedMap(
            self.scenario.arena.size, self.scenario.robots.sensors.obstacle_range
        )
        return shared_map, Navigator(shared_map)

    def initial_flock_size(self) -> int:
        s = self.scenario
        if s.robots.initial is not None:
            return s.robots.initial
        return formation.smallest_flock(s.robots.count, s.supervisor.q_min, self.capacity)

    @functools.cache  # noqa: B019 - one controller per episode, a few flock sizes
    def capacity(self, n: int) -> int:
        s = self.scenario
        return formation.capacity(
            n, s.flock.d_rmax, s.particles.safety_radius, s.robots.radius, self.span
        )

    def _spacing_radius(self, n: int, spacing: float) -> float:
        """Radius of the shape at which its n robots stand `spacing` apart."""
        return formation.arc_radius(n, spacing, self.span)

    def _load_radius(self, load: int, n: int) -> float:
        """Smallest radius whose cage holds `load`, within the spacing limits."""
        f, p, r = self.scenario.flock, self.scenario.particles, self.scenario.robots.radius
        return formation.radius_for_load(load, n, f.d_rmin, f.d_rmax, p.safety_radius, r, self.span)

    @functools.cache  # noqa: B019 - one controller per episode, a few flock sizes
    def _radius_range(self, n: int) -> tuple[float, float]:
        """Radii with neighbours D_Rmin apart and `spacing_slack` short of D_Rmax."""
        f = self.scenario.flock
        return self._spacing_radius(n, f.d_rmin), self._spacing_radius(
            n, f.d_rmax - self.spacing_slack
        )

    @functools.cache  # noqa: B019 - one controller per episode, a few flock sizes
    def _nominal_radius(self, n: int) -> float:
        f = self.scenario.flock
        return self._spacing_radius(n, 0.5 * (f.d_rmin + f.d_rmax))

    def _initial_state(self) -> FlockState:
        """The flock just outside the depot, its mouth toward the workspace's middle
        (level in 3D: the net starts at the depot's depth)."""
        s = self.scenario
        n = self.initial_flock_size()
        members = np.arange(n)
        radius = self._nominal_radius(n)
        arena = np.asarray(s.arena.size, dtype=float)
        depot = np.asarray(s.depot.center, dtype=float)
        outward = arena / 2 - depot
        outward[2:] = 0.0
        unit = outward / np.linalg.norm(outward)
        half_extent = float(np.abs(unit) @ np.asarray(s.depot.size)) / 2
        margin = radius + 2 * s.robots.radius
        centre = np.clip(depot + (half_extent + margin) * unit, margin, arena - margin)
        flock = self._formation(centre, outward, radius, members)
        flock.members = self._arc_order(members, self._layout(flock, n), self.parking[members])
        flock.caged = np.zeros(s.particles_total, dtype=bool)
        state = self.state_type(
            centre=centre,
            heading=flock.heading,
            radius=radius,
            span=self.span,
            members=flock.members,
        )
        state.formations = [flock]
        state.caged = flock.caged
        state.capacity = self.capacity(n)
        self._sync_state(state)
        return state

    def _formation(self, centre, facing: np.ndarray, radius: float, members) -> Formation:
        """A circular formation at `centre`, its mouth toward `facing`."""
        heading = math.atan2(facing[1], facing[0])
        return Formation(centre, heading, radius, radius, self.span, members)

    @staticmethod
    def _arc_order(robots: np.ndarray, slots: np.ndarray, positions: np.ndarray) -> np.ndarray:
        """`robots` in the order of the `slots` that cost them least travel to take."""
        _, order = linear_sum_assignment(
            np.linalg.norm(positions[:, None, :] - slots[None, :, :], axis=2)
        )
        return robots[np.argsort(order)]

    def _sync_state(self, state: FlockState | None = None) -> None:
        """Refresh the flock-wide view of the formations (logs, metrics, observations)."""
        state = state or self.state
        first = state.formations[0]
        state.centre, state.heading, state.radius = first.centre, first.heading, first.radius
        state.span, state.along, state.temporary_goal = (
            first.span,
            first.along,
            first.temporary_goal,
        )
        state.members = np.concatenate([f.members for f in state.formations])

    # ------------------------------------------------------------------ tick
    def tick(self, time_s: float, robot_xy, ranges, particle_xy) -> np.ndarray:
        """Velocity commands (N, 2) for all robots, from this tick's sensing.

        Mapping obstacles, sensing particles and the potential fields run every tick;
        free and explored cells, the cage count Q, the supervisor, the actions and the
        planner at the supervisor's rate, which is all their decisions need.
        """
        members = self.state.members
        xy = robot_xy[members]
        slow = self.ticks % self.supervisor_every == 0
        self.map.integrate_rays(xy, self.ray_directions, ranges[members], mark_free=slow)
        sensed = self.memory.sense(xy, particle_xy)
        if slow:
            self._update_cage(robot_xy, sensed)
            self.map.mark_explored(xy, self.scenario.robots.sensors.particle_range)
            self._supervise(time_s, robot_xy)
            self._plan(robot_xy)
        self.ticks += 1
        command = self._park_idle(robot_xy)
        for flock in self.state.formations:
            command[flock.members] = self._flock_commands(flock, time_s, robot_xy, ranges)
        if self.state.recruits:
            self._recruit_commands(time_s, robot_xy, ranges, command)
        self._sync_state()
        self.slots = np.concatenate([flock.slots for flock in self.state.formations])
        return command

    def _update_cage(self, robot_xy: np.ndarray, sensed: np.ndarray) -> None:
        state = self.state
        ids = np.flatnonzero(sensed)
        for flock in state.formations:
            flock.caged = np.zeros_like(state.caged)
            if len(ids) and len(flock.members) >= 3:
                flock.caged[ids] = self._inside(self.memory.position[ids], robot_xy[flock.members])
            flock.collected = int(flock.caged.sum())
        state.caged = np.logical_or.reduce([f.caged for f in state.formations])
        state.collected = int(state.caged.sum())

    @staticmethod
    def _inside(points: np.ndarray, robots: np.ndarray) -> np.ndarray:
        """Points the formation's robots cage: inside the polygon of their arc."""
        return point_in_polygon(points, robots)

    # ------------------------------------------------------------ supervisor
    def _supervise(self, time_s: float, robot_xy: np.ndarray) -> None:
        state = self.state
        s = self.scenario
        state.distance_to_goal = float(
            np.linalg.norm(self.goal - robot_xy[state.members].mean(axis=0))
        )
        state.critical_distance = self._mean_speed() * (s.supervisor.t_max - time_s)
        state.capacity = self.capacity(self._flock_size())
        decision = self.supervisor.decide(
            SupervisorInput(
                time_s=time_s,
                distance_to_goal=state.distance_to_goal,
                critical_distance=state.critical_distance,
                collected=state.collected,
                capacity_max=state.capacity,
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
        if state.formed:
            self._act(time_s, robot_xy)

    def _flock_size(self) -> int:
        """Robots of the whole flock, those on their way to join included."""
        return sum(f.size for f in self.state.formations)

    def _act(self, time_s: float, robot_xy: np.ndarray) -> None:
        """Temporary goals, then the actions that may change the flock's make-up."""
        state = self.state
        exploring = state.behaviour == Behaviour.EXPLORATION
        if len(state.formations) > 1:
            self._steer_split(time_s)
            if actions.ready_to_merge(self, time_s):
                self._merge(time_s, robot_xy)
            return
        if not exploring:
            return
        self._update_temporary_goal(time_s)
        if state.behaviour != Behaviour.EXPLORATION:
            return
        flags = self.flags
        if flags.split:
            plan = actions.plan_split(self, time_s)
            if plan is not None:
                self._split(time_s, robot_xy, *plan)
                return
        if flags.expansion and not state.recruits:
            recruits = actions.plan_expansion(self, robot_xy)
            if recruits:
                self._start_expansion(time_s, robot_xy, recruits)

    def _mean_speed(self) -> float:
        """v̄ of eq. 3: the formation's mean speed since it left the depot, bounded
        by [MIN_SPEED_SHARE, 1] times the cruise speed (its intended pace)."""
        cruise = self.scenario.flock.cruise_speed
        if self.moving_time <= 0.0:
            return cruise
        return clamp(self.travelled / self.moving_time, MIN_SPEED_SHARE * cruise, cruise)

    def _start_exploitation(self, time_s: float, reason: str) -> None:
        state = self.state
        state.behaviour = Behaviour.EXPLOITATION
        state.exploit_time = time_s
        state.exploit_reason = reason
        for flock in state.formations:
            flock.temporary_goal = None
            flock.merging = len(state.formations) > 1
        self.events.emit(time_s, "behaviour", behaviour="exploitation", reason=reason)

    def explorer_view(self, flock: Formation) -> _ExplorerView:
        """One formation as the explorer reads it, with the whole flock's cage."""
        return _ExplorerView(
            flock.temporary_goal,
            flock.centre,
            flock.radius,
            flock.collected,
            flock.critical_distance,
            self.state.caged,
        )

    def _temporary_goal_distance(self) -> float | None:
        goal = self.state.temporary_goal
        return None if goal is None else float(np.linalg.norm(goal.position - self.state.centre))

    def _update_temporary_goal(self, time_s: float) -> None:
        state = self.state
        flock = state.formations[0]
        flock.critical_distance = state.critical_distance
        goal = self.explorer.update(
            self.explorer_view(flock), time_s, self._inflation(flock), state.capacity
        )
        if goal is None:
            self._start_exploitation(time_s, "explored")
        elif goal is not flock.temporary_goal:
            flock.temporary_goal = goal
            self._announce_goal(time_s, goal)
        self._sync_state()

    def _announce_goal(self, time_s: float, goal: TemporaryGoal) -> None:
        goals = self.state.temporary_goals
        goals.append(goal)
        self.events.emit(
            time_s,
            "temporary_goal",
            kind=goal.kind,
            x=float(goal.position[0]),
            y=float(goal.position[1]),
            count=goal.count,
            origin=[float(v) for v in goal.origin],
            index=len(goals) - 1,
        )

    # ------------------------------------------------------------- expansion
    def _start_expansion(self, time_s: float, robot_xy: np.ndarray, recruits: list[int]) -> None:
        """Open gaps in the arc nearest the recruits; the arc grows to its new size."""
        state = self.state
        flock = state.formations[0]
        size = flock.size + len(recruits)
        slots = self._layout(flock, size)
        toward = robot_xy[recruits].mean(axis=0)
        flock.gaps = actions.gap_slots(slots, toward, len(recruits))
        state.recruits = self._arc_order(
            np.asarray(recruits), slots[list(flock.gaps)], robot_xy[recruits]
        ).tolist()
        self.recruit_since = time_s
        self.events.emit(time_s, "expansion_start", recruits=list(state.recruits), robots=size)

    def _recruit_commands(self, time_s, robot_xy, ranges, command) -> None:
        """Recruits head for their gap slots around known obstacles and join on arrival."""
        state = self.state
        flock = state.formations[0]
        targets = self._layout(flock, flock.size)[list(flock.gaps)]
        s = self.scenario
        for robot, target in zip(list(state.recruits), targets, strict=True):
            aim = self.recruit_waypoints.get(robot, target)
            offset = aim - robot_xy[robot]
            dist = max(math.hypot(*offset), 1e-9)
            velocity = s.robots.max_speed * offset / dist * min(1.0, dist / 0.5)
            push = neighbour_repulsion(
                robot_xy[robot][None],
                robot_xy,
                robot_xy[:0],
                s.robots.radius,
                s.particles.radius,
                self.gains,
            ) + obstacle_repulsion(
                ranges[robot][None], self.ray_directions, s.robots.radius, self.gains
            )
            command[robot] = clip_speed(velocity[None] + push, s.robots.max_speed)[0]
            if np.linalg.norm(target - robot_xy[robot]) < actions.JOIN_DISTANCE:
                self._join(time_s, robot)
        if state.recruits and time_s - self.recruit_since > actions.RECRUIT_PATIENCE:
            self._abandon_recruits(time_s)

    def _join(self, time_s: float, robot: int) -> None:
        state = self.state
        flock = state.formations[0]
        index = state.recruits.index(robot)
        gap = flock.gaps[index]
        order = self._slot_order(flock)
        order[gap] = robot
        flock.gaps = flock.gaps[:index] + flock.gaps[index + 1 :]
        state.recruits.pop(index)
        flock.members = np.array([r for r in order if r >= 0])
        flock.slots = self._slots(flock)
        self.recruit_waypoints.pop(robot, None)
        self.events.emit(time_s, "recruit_joined", robot=int(robot))
        if not state.recruits:
            self.events.emit(time_s, "expansion_end", robots=len(flock.members))
        self._sync_state()

    def _abandon_recruits(self, time_s: float) -> None:
        """Recruits that could not reach the flock in time go back to the depot."""
        state = self.state
        flock = state.formations[0]
        left = list(state.recruits)
        order = [r for r in self._slot_order(flock) if r != -1]
        flock.gaps = ()
        flock.members = np.array(order)
        flock.slots = self._slots(flock)
        state.recruits = []
        self.recruit_waypoints.clear()
        self.events.emit(time_s, "expansion_end", abandoned=left)

    @staticmethod
    def _slot_order(flock: Formation) -> np.ndarray:
        """Robot per slot index of the arc, -1 in the gaps."""
        order = np.full(flock.size, -1)
        taken = [i for i in range(flock.size) if i not in flock.gaps]
        order[taken] = flock.members
        return order

    # --------------------------------------------------------- split / merge
    def _split(self, time_s, robot_xy, goal_a: TemporaryGoal, goal_b: TemporaryGoal) -> None:
        """Two sub-flocks, each half of the arc toward the cluster on its side."""
        state = self.state
        whole = state.formations[0]
        subs = []
        for members, goal in actions.split_members(whole, robot_xy, goal_a, goal_b):
            n = len(members)
            centre = robot_xy[members].mean(axis=0)
            offset = goal.position - centre
            sub = self._formation(centre, offset, self._nominal_radius(n), members)
            sub.members = self._arc_order(members, self._layout(sub, n), robot_xy[members])
            sub.caged = np.zeros_like(state.caged)
            sub.temporary_goal, sub.settled = goal, False
            subs.append(sub)
            self._announce_goal(time_s, goal)
        state.formations = subs
        self._sync_state()
        sizes = [len(sub.members) for sub in subs]
        self.events.emit(time_s, "split", robots=sizes, caged=state.collected)

    def _steer_split(self, time_s: float) -> None:
        """Each sub-flock keeps its cluster until it is done, then heads to merge."""
        state = self.state
        for sub in state.formations:
            sub.critical_distance = state.critical_distance
            goal = sub.temporary_goal
            if goal is not None and not self.explorer.keep(
                goal, self.explorer_view(sub), time_s, self._inflation(sub)
            ):
                sub.temporary_goal = None
            sub.merging = sub.temporary_goal is None

    def _merge(self, time_s: float, robot_xy: np.ndarray) -> None:
        """One arc again around both sub-flocks' loads, robots in their new slot order."""
        state = self.state
        subs = state.formations
        members = np.concatenate([sub.members for sub in subs])
        weights = np.array([len(sub.members) for sub in subs], dtype=float)
        centre = np.average([sub.centre for sub in subs], axis=0, weights=weights)
        heading = actions.merge_heading(centre, self)
        n = len(members)
        radius = max(self._nominal_radius(n), min(sub.radius for sub in subs))
        whole = Formation(centre, heading, radius, radius, self.span, members)
        whole.members = self._arc_order(members, self._layout(whole, n), robot_xy[members])
        whole.caged, whole.collected = state.caged, state.collected
        whole.settled = False
        state.formations = [whole]
        self.merge_since = self.merge_target = None
        self._sync_state()
        self.events.emit(time_s, "merge", robots=n, caged=state.collected)

    # ---------------------------------------------------------------- motion
    def _target(self, flock: Formation) -> np.ndarray | None:
        """The final goal, the merge point, or the temporary goal; a cluster is aimed
        through, not at.

        Particles flee the arc's back, so aiming the centre at a cluster's centroid
        stalls the flock behind it; aiming half a radius beyond lets the cage pass
        over the cluster.
        """
        state = self.state
        if flock.merging:
            return actions.merge_point(self, state.formations)
        if state.behaviour == Behaviour.EXPLOITATION:
            return self.goal
        goal = flock.temporary_goal
        if goal is None:
            return None
        if goal.kind != "cluster":
            return goal.position
        offset = goal.position - flock.centre
        return goal.position + AIM_THROUGH * flock.radius * offset / max(
            np.linalg.norm(offset), 1e-9
        )

    def _flock_commands(self, flock: Formation, time_s: float, robot_xy, ranges) -> np.ndarray:
        state = self.state
        s = self.scenario
        members = flock.members
        xy = robot_xy[members]
        slots = (
            flock.slots
            if flock.slots is not None and len(flock.slots) == len(members)
            else (self._slots(flock))
        )
        lag = float(np.sqrt(((slots - xy) ** 2).sum(axis=1).max()))
        if state.formed and lag > LAG_RESET:
            flock.centre = flock.centre + (xy - slots).mean(axis=0)
        if not state.formed and lag < FORMED_ERROR:
            state.formed = True
            self.events.emit(time_s, "formed", robots=int(len(members)))
        if not flock.settled and lag < FORMED_ERROR:
            flock.settled = True
        velocity = self._flock_velocity(flock, lag) if state.formed else np.zeros_like(flock.centre)
        self._advance(flock, velocity, time_s)
        flock.slots = self._slots(flock)
        caged_xy = self.memory.position[flock.caged]
        radius = s.robots.radius
        command = (
            velocity
            + self.gains.slot * (flock.slots - xy)
            + neighbour_repulsion(xy, robot_xy, caged_xy, radius, s.particles.radius, self.gains)
            + obstacle_repulsion(ranges[members], self.ray_directions, radius, self.gains)
        )
        return clip_speed(command, s.robots.max_speed)

    def _layout(self, flock: Formation, size: int) -> np.ndarray:
        """All `size` slot positions of the formation's arc, gaps included."""
        return formation.shape_slots(
            flock.centre, flock.heading, flock.along, flock.radius, size, flock.span
        )

    def _slots(self, flock: Formation) -> np.ndarray:
        slots = self._layout(flock, flock.size)
        if flock.gaps:
            slots = np.delete(slots, list(flock.gaps), axis=0)
        return slots

    def _all_slots(self) -> np.ndarray:
        return np.concatenate([self._slots(f) for f in self.state.formations])

    def _least_clearance(self, flock: Formation) -> float:
        """Clearance of the formation squeezed to its tightest circle (neighbours D_Rmin
        apart): the planner's hard limit."""
        return self.clearance_for(self._radius_range(flock.size)[0])

    def _deformed_clearance(self, flock: Formation) -> float:
        """Clearance of the narrowest deformed arc that still holds the formation's load:
        the hard limit when no path fits its circle."""
        f, p, r = self.scenario.flock, self.scenario.particles, self.scenario.robots.radius
        across = formation.narrowest_across(
            flock.collected, flock.size, f.d_rmin, f.d_rmax, p.safety_radius, r, self.span
        )
        return self.clearance_for(across)

    def _inflation(self, flock: Formation) -> float:
        """Clearance a formation's centre needs from obstacles: the arc and its robots."""
        return self.clearance_for(flock.radius)

    def clearance_for(self, radius: float) -> float:
        """Clearance from obstacles the centre of an arc of `radius` plans with."""
        return radius + self.scenario.robots.radius + PLANNING_MARGIN

    def _plan(self, robot_xy: np.ndarray) -> None:
        """Refresh the waypoints at the supervisor's rate: planning is the slow part."""
        state = self.state
        exploring = state.behaviour == Behaviour.EXPLORATION
        if state.recruits:
            self._plan_recruits(robot_xy)
        for flock in reversed(state.formations):  # the first last: its settings stay
            keep_out = self.scenario.goal.radius + flock.radius
            self.navigator.set_keep_out(((tuple(self.goal), keep_out),) if exploring else ())
            target = self._target(flock)
            flock.waypoint = None if target is None else self._waypoint(flock, target)
            if self.flags.deformation:
                self._measure_passage(flock)

    def _waypoint(self, flock: Formation, target: np.ndarray) -> np.ndarray:
        """Plan for the formation's circle; if no path fits it and the flock may
        deform, plan for its narrowest deformed arc instead."""
        nav, inflation = self.navigator, self._inflation(flock)
        nav.least = self._least_clearance(flock)
        if self.flags.deformation and not nav.can_reach(flock.centre, target, inflation):
            nav.least = min(nav.least, round(self._deformed_clearance(flock), 1))
        return nav.waypoint(flock.centre, target, inflation)

    def _plan_recruits(self, robot_xy: np.ndarray) -> None:
        flock = self.state.formations[0]
        targets = self._layout(flock, flock.size)[list(flock.gaps)]
        clearance = self.scenario.robots.radius + RECRUIT_MARGIN
        self.navigator.set_keep_out(())
        self.navigator.least = None
        for robot, target in zip(self.state.recruits, targets, strict=True):
            self.recruit_waypoints[robot] = self.navigator.waypoint(
                robot_xy[robot], target, clearance
            )

    def _flock_velocity(self, flock: Formation, lag: float) -> np.ndarray:
        """Cruise toward the waypoint, slowing while robots lag their slots."""
        if flock.waypoint is None:
            return np.zeros_like(flock.centre)
        offset = flock.waypoint - flock.centre
        dist = math.hypot(*offset)
        speed = self.scenario.flock.cruise_speed / (1.0 + lag / LAG_SCALE)
        if flock.merging:
            speed *= min(1.0, dist / max(flock.radius, 1e-9))
        return speed * offset / max(dist, 1e-9) + self._centring(flock)

    def _centring(self, flock: Formation) -> np.ndarray:
        """A deformed arc slides across onto the passage's midline: planned on coarse
        cells, its centre may pass off-centre, and its tips then catch the walls."""
        if not flock.deformed or flock.passage_middle is None:
            return np.zeros_like(flock.centre)
        across = float((flock.passage_middle - flock.centre) @ flock.passage_normal)
        speed = clamp(CENTRING_RATE * across, -CENTRING_SPEED, CENTRING_SPEED)
        return speed * flock.passage_normal

    def _advance(self, flock: Formation, velocity: np.ndarray, time_s: float) -> None:
        """Move the virtual centre, turn the heading toward the motion, size the arc."""
        state = self.state
        flock.centre = flock.centre + velocity * self.dt
        speed = math.hypot(*velocity)
        if state.formed and flock is state.formations[0]:
            self.travelled += speed * self.dt
            self.moving_time += self.dt
        if speed > 1e-3:
            self._turn(flock, velocity)
        self._shape(flock, time_s)
        wanted_span = DELIVERY_SPAN if self._delivering(flock) else self.span
        turn = SPAN_RATE * self.dt
        flock.span = clamp(wanted_span, flock.span - turn, flock.span + turn)

    def _turn(self, flock: Formation, velocity: np.ndarray) -> None:
        """Turn the heading toward the motion, at TURN_RATE at most."""
        wanted = math.atan2(velocity[1], velocity[0])
        turn = (wanted - flock.heading + math.pi) % (2 * math.pi) - math.pi
        flock.heading += clamp(turn, -TURN_RATE * self.dt, TURN_RATE * self.dt)

    def _shape(self, flock: Formation, time_s: float) -> None:
        """Open the arc with the load, shrink it to the room it has, deform if it must.

        The circle shrinks with the clearance around its centre, down to neighbours
        D_Rmin apart. Where even that circle does not fit the passage, a flock that may
        deform lays its arc on an ellipse narrowed to the passage and stretched along
        the heading to keep its cage's area (Figure 5), within the spacing limits, and
        restores the circle once through.
        """
        n = flock.size
        lo, hi = self._radius_range(n)
        p, r = self.scenario.particles, self.scenario.robots.radius
        holding = self._load_radius(self._expected_load(flock), n)
        room = self.navigator.clearance_at(flock.centre) - r - PLANNING_MARGIN
        wanted_radius = min(max(holding, self._nominal_radius(n)), room)
        deformed = self._deformed_axes(flock, lo)
        was_deformed = flock.deformed
        if deformed is None and not was_deformed:
            step = RADIUS_RATE * self.dt
            radius = clamp(wanted_radius, flock.radius - step, flock.radius + step)
            flock.radius = flock.along = clamp(radius, lo, hi)
            return
        across, along = deformed or (wanted_radius, None)
        step = DEFORM_RATE * self.dt
        floor = r + 2 * p.safety_radius
        flock.radius = max(clamp(across, flock.radius - step, flock.radius + step), floor)
        target = flock.radius if along is None else along
        flock.along = max(clamp(target, flock.along - step, flock.along + step), flock.radius)
        if along is None and flock.along - flock.radius < 1e-3:
            flock.radius = flock.along = clamp(flock.radius, lo, hi)
        self._deformation_events(flock, was_deformed, time_s)

    def _expected_load(self, flock: Formation) -> int:
        """The load to open the arc for: what it cages, or for a sub-flock the cluster
        it is after, since its small arc would otherwise push the cluster ahead."""
        goal = flock.temporary_goal
        if len(self.state.formations) > 1 and goal is not None and goal.kind == "cluster":
            return max(flock.collected, goal.count)
        return flock.collected

    def _deformed_axes(self, flock: Formation, circle_floor: float) -> tuple[float, float] | None:
        """(across, along) of the ellipse for the passage, or None where the circle fits."""
        f, p, r = self.scenario.flock, self.scenario.particles, self.scenario.robots.radius
        if not self.flags.deformation or flock.passage >= circle_floor or self._delivering(flock):
            return None
        across = max(flock.passage - DEFORM_MARGIN, r + 2 * p.safety_radius)
        along, _ = formation.stretched_along(
            flock.collected, flock.size, across, f.d_rmin, f.d_rmax, p.safety_radius, r, self.span
        )
        return across, along

    def _deformation_events(self, flock: Formation, was_deformed: bool, time_s: float) -> None:
        if flock.deformed != was_deformed:
            kind = "deformation_start" if flock.deformed else "deformation_end"
            detail = {
                "across": round(flock.radius, 3),
                "along": round(flock.along, 3),
                "caged": self.state.collected,
            }
            self.events.emit(time_s, kind, **detail)

    def _measure_passage(self, flock: Formation) -> None:
        """The room the passage ahead leaves the arc's half-width (inf where there is
        none), and its midline, which a deformed arc keeps its centre on.

        The map is probed across the line to the waypoint, from the arc's back to
        LOOKAHEAD_EXTRA beyond its front, so the flock stays deformed until all of it
        is through; only where obstacles close in from both sides is the way
        narrower than the widest arc. An obstacle on one side only is passed by
        shrinking the circle, as in the open.
        """
        flock.passage, flock.passage_middle = math.inf, None
        if flock.waypoint is None:
            return
        offset = flock.waypoint - flock.centre
        dist = math.hypot(*offset)
        if dist < 1e-6:
            return
        unit = offset / dist
        points = np.concatenate(
            [
                self._free_line(flock.centre, -unit, flock.along)[::-1],
                self._free_line(flock.centre, unit, flock.along + LOOKAHEAD_EXTRA),
            ]
        )
        clear = self.scenario.robots.radius + PLANNING_MARGIN
        widest = self._radius_range(flock.size)[1] + clear
        normal = np.array([-unit[1], unit[0]])
        sides = self.map.free_sides(points, np.broadcast_to(normal, points.shape), 2.0 * widest)
        width = sides.sum(axis=1)
        narrow = width < 2.0 * widest
        if not narrow.any():
            return
        tightest = int(np.flatnonzero(narrow)[np.argmin(width[narrow])])
        flock.passage = float(width[tightest]) / 2.0 - clear
        shift = 0.5 * (sides[tightest, 0] - sides[tightest, 1])
        flock.passage_middle = points[tightest] + shift * normal
        flock.passage_normal = normal

    def _free_line(self, start: np.ndarray, unit: np.ndarray, length: float) -> np.ndarray:
        """Points every LOOKAHEAD_STEP from `start` along `unit` that the line passes
        through: it ends DEAD_END short of the first mapped obstacle or the arena's
        edge, since a corner the line runs into is no passage (and beyond lies an
        obstacle's unmapped inside, or nothing)."""
        steps = np.arange(0.0, length + DEAD_END + 1e-9, LOOKAHEAD_STEP)
        points = start[None, :] + steps[:, None] * unit[None, :]
        size = np.asarray(self.scenario.arena.size[:2])
        outside = ((points < 0.0) | (points >= size)).any(axis=1)
        blocked = (self.navigator.clearance_of(points) < self.navigator.cell) | outside
        end = steps[int(blocked.argmax())] - DEAD_END if blocked.any() else length
        return points[steps <= end]

    def _delivering(self, flock: Formation) -> bool:
        """Near the goal in Exploitation, the arc opens into a pushing line (DELIVERY_SPAN).

        The run ends when the robots' mean enters the goal; a half circle keeps that
        mean well behind the particles it pushes, so they are inside by then.
        """
        reach = self.scenario.goal.radius + 2 * flock.radius
        return self.state.behaviour == Behaviour.EXPLOITATION and (
            np.linalg.norm(flock.centre - self.goal) < reach
        )

    def _park_idle(self, robot_xy: np.ndarray) -> np.ndarray:
        """Parked robots hold their depot slots."""
        return self.gains.slot * np.clip(self.parking - robot_xy, -PARK_STEP, PARK_STEP)


@dataclass(frozen=True)
class _ExplorerView:
    """What the explorer reads of one formation, with the whole flock's cage."""

    temporary_goal: TemporaryGoal | None
    centre: np.ndarray
    radius: float
    collected: int
    critical_distance: float
    caged: np.ndarray
