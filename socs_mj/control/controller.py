"""One control tick of the online SOCS model.

`FlockController.tick` reads top to bottom:

1. sense: rangefinder hits into the shared map, particles within R_part into memory;
2. map (supervisor rate): what the formations cage, what the flock has explored;
3. supervise: Q, D and D_C (eq. 2-4) into the supervisor, Exploration or Exploitation;
4. act: temporary goals, then the actions that change the flock's make-up (Split and
   Merge, Expansion), each from this one place;
5. plan: waypoints for the formations and the recruits (socs_mj.control.planning),
   and the passages ahead (Deformation);
6. shape (control rate): each formation's centre, heading, size and span
   (socs_mj.control.shape);
7. commands: potential fields for the formations' robots (socs_mj.control.potential),
   recruits toward their gaps (they join there), parked robots holding their slots.

Steps 2-5 run at the supervisor's rate, which is all their decisions need; sensing,
shape and commands at the control rate. The controller sees the world only through
the robots' own positions and velocities, their rangefinders and the particles within
R_part. 2D and 3D differ only in the geometry (the arc or the net,
socs_mj.control.geometry) and the navigator (grid or voxels) it is given.

Life of a run: the n0 robots nearest the workspace take slots just outside the depot,
mouth toward the workspace, while the others stay parked; the flock waits until its
slots are filled, explores temporary goals (socs_mj.control.exploration) and, when
the supervisor says so, heads for the final goal.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from socs_mj.config import Scenario
from socs_mj.control import deformation, perception
from socs_mj.control.actions.expansion import Expansion
from socs_mj.control.actions.split_merge import SplitMerge
from socs_mj.control.deformation import Deformation
from socs_mj.control.detours import Detours
from socs_mj.control.exploration import (
    Explorer,
    ExplorerView,
    aim_point,
    announce_goal,
    report_wall_clusters,
)
from socs_mj.control.geometry import FormationGeometry, arc, geometry_for
from socs_mj.control.navigation import Navigator, lattice, navigator_for, voxel
from socs_mj.control.odometer import Odometer
from socs_mj.control.perception import ParticleMemory
from socs_mj.control.planning import Planner
from socs_mj.control.potential import Commands, FieldGains
from socs_mj.control.pushing import Pushing
from socs_mj.control.shape import ShapeDynamics, expected_load
from socs_mj.control.state import FlockState, Formation
from socs_mj.control.stuck import StuckWatch
from socs_mj.control.supervisor import Behaviour, SupervisorInput, make_supervisor
from socs_mj.core import paths
from socs_mj.core.cells import linked_labels, nearest_distances
from socs_mj.core.events import EventLog
from socs_mj.core.geometry import point_in_polygon
from socs_mj.core.rays import ray_directions
from socs_mj.core.vec import centroid, clip_vector, largest_distance, length
from socs_mj.sim.layout import depot_slots

FORMED_ERROR = 0.25  # m: slot error under which a formation counts as formed (settled)
FORM_PATIENCE = 30.0  # s after which a flock that has not formed moves off as it stands


def warm_up(scenario: Scenario) -> None:
    """Ready the controller's compiled kernels (numba) once per process, so that no
    episode's first tick pays for loading them."""
    (voxel if scenario.dims == 3 else lattice).warm_up()  # the navigator's edge weights
    paths.warm_up()
    perception.warm_up()
    geometry_for(scenario).neighbour_gaps(np.zeros((2, scenario.dims)))  # the spacing rule's
    one, row = np.zeros((1, scenario.dims)), np.zeros(1, dtype=np.int64)
    largest_distance(one, one, row), clip_vector(one[0], 1.0), centroid(one)  # every tick's shape
    if scenario.dims == 2:
        deformation.warm_up()
        arc.arc_slots(one[0], 0.0, 1.0, 2, 1.0)
    nearest_distances(one, one, 1.0)
    linked_labels(one, 1.0)
    point_in_polygon(one[:, :2], [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    directions = ray_directions(scenario.robots.sensors.rays, scenario.dims)
    Commands(scenario, FieldGains(), directions).warm_up()


class FlockController:
    """The paper's online model for one flock, ticking at the control rate."""

    def __init__(
        self,
        scenario: Scenario,
        rng: np.random.Generator,
        geometry: FormationGeometry | None = None,
        navigator: Navigator | None = None,
        gains: FieldGains | None = None,
        explorer_factory=Explorer,
        events: EventLog | None = None,
    ):
        """`geometry` and `navigator` default to those `dims` selects.
        `explorer_factory(scenario, rng, planner, memory)` makes what picks the
        temporary goals (control.exploration.Explorer's interface): an offline
        planner plugs in here."""
        s = self.scenario = scenario
        self.rng = rng
        self.geometry = geometry or geometry_for(scenario)
        self.navigator = navigator or navigator_for(scenario)
        self.map = self.navigator.map
        self.gains = gains or FieldGains()
        self.events = EventLog() if events is None else events
        self.supervisor_every = max(int(round(s.sim.control_hz / s.sim.supervisor_hz)), 1)
        self.ray_directions = ray_directions(s.robots.sensors.rays, s.dims)
        self.commands = Commands(s, self.gains, self.ray_directions)
        self.parking = depot_slots(s)
        self.goal = np.asarray(s.goal.center, dtype=float)
        self.arena = s.arena.size
        self.supervisor = make_supervisor(s.supervisor)
        self.memory = ParticleMemory.for_scenario(s)
        self._build_actions(explorer_factory)
        self.ticks = 0
        self.slow = True  # whether the tick under way runs the supervisor's steps
        self.state = self._initial_state()
        self.planner.begin(self.state.first)
        self.slots = np.concatenate([self.geometry.slots(f) for f in self.state.formations])

    def _build_actions(self, explorer_factory) -> None:
        """The planner, the explorer and the actions this scenario and geometry allow."""
        s, geometry = self.scenario, self.geometry
        deforms = s.flock.deformation and geometry.supports_deformation
        self.deformation = (
            Deformation(s, geometry, self.navigator, self.events) if deforms else None
        )
        squeeze = self.deformation.narrowest_clearance if deforms else None
        self.planner = Planner(self.navigator, geometry, s, squeeze)
        self.explorer = explorer_factory(s, self.rng, self.planner, self.memory)
        self.odometer = Odometer(s.flock.cruise_speed, 1.0 / s.sim.control_hz)
        self.pushing = Pushing(s, geometry, self.memory) if geometry.supports_pushing else None
        self.shape = ShapeDynamics(s, geometry, self.navigator, self.deformation, self.pushing)
        self.stuck = StuckWatch(self.events)
        self.detours = Detours(self.planner)
        recruiting = (self.gains, self.ray_directions, self.pushing)
        self.expansion = (
            Expansion(s, geometry, self.planner, self.memory, self.events, *recruiting)
            if s.flock.expansion
            else None
        )
        splits = s.flock.split and geometry.supports_split and self.explorer.splits
        self.split_merge = (
            SplitMerge(s, geometry, self.planner, self.explorer, self.events) if splits else None
        )

    def initial_flock_size(self) -> int:
        robots = self.scenario.robots
        if robots.initial is not None:
            return robots.initial
        s = self.scenario
        return self.geometry.initial_size(robots.count, s.supervisor.q_min, s.particles_total)

    def _initial_state(self) -> FlockState:
        n = self.initial_flock_size()
        flock = self.geometry.leaving_depot(self.scenario, n, self.parking)
        flock.caged = np.zeros(self.scenario.particles_total, dtype=bool)
        return FlockState([flock], caged=flock.caged, capacity=self.geometry.capacity(n))

    # ------------------------------------------------------------------ tick
    def tick(self, time_s: float, robot_xy, ranges, particle_xy) -> np.ndarray:
        """Velocity commands (N, dims) for all robots, from this tick's sensing."""
        self.sense(time_s, robot_xy, ranges, particle_xy)
        return self.command(time_s, robot_xy, ranges)

    def sense(self, time_s: float, robot_xy, ranges, particle_xy) -> None:
        """A tick's first half: sensing, and the map and the supervisor's inputs at its
        rate. An outside supervisor (socs_mj.env.outside) decides between the halves."""
        state = self.state
        self.slow = self.ticks % self.supervisor_every == 0
        self.ticks += 1
        members = state.members
        xy = robot_xy[members]
        self.map.integrate_rays(xy, self.ray_directions, ranges[members], mark_free=self.slow)
        sensed = self.memory.sense(xy, particle_xy, robot_xy)
        if self.slow:
            self._update_cage(robot_xy, sensed)
            self.map.mark_explored(xy, self.scenario.robots.sensors.particle_range)
            if not state.formed:
                self._form(time_s)
            self._measure(time_s, robot_xy)

    def command(self, time_s: float, robot_xy, ranges) -> np.ndarray:
        """A tick's second half: decide (Exploitation may start), act and plan at the
        supervisor's rate, then every robot's velocity command."""
        state = self.state
        if self.slow:
            decision = self.supervisor.decide(supervisor_input(state, time_s, self.arena))
            state.fd = decision.fd
            if decision.behaviour == Behaviour.EXPLOITATION and state.exploring:
                self._start_exploitation(time_s, decision.reason)
            if state.formed:
                self._act(time_s, robot_xy)
            self._plan(time_s, robot_xy)
        velocities = [self._shape(flock, time_s, robot_xy) for flock in state.formations]
        command = self._commands(robot_xy, ranges, velocities)
        if state.recruits:
            self.expansion.commands(state, time_s, robot_xy, ranges, command)
        self.slots = state.slots
        return command

    def _update_cage(self, robot_xy: np.ndarray, sensed: np.ndarray) -> None:
        """Which sensed particles each formation encloses (Q is their union)."""
        state = self.state
        ids = np.flatnonzero(sensed)
        for flock in state.formations:
            flock.caged = np.zeros(len(state.caged), dtype=bool)
            if len(ids) and len(flock.members) >= 3:
                flock.caged[ids] = self.geometry.cages(
                    self.memory.position[ids], robot_xy[flock.members]
                )
            flock.collected = int(np.count_nonzero(flock.caged))
        cages = [f.caged for f in state.formations]  # the union of one: a copy of it
        state.caged = cages[0].copy() if len(cages) == 1 else np.logical_or.reduce(cages)
        state.collected = int(np.count_nonzero(state.caged))

    def _form(self, time_s: float) -> None:
        """The first formation leaves room for itself: its centre moves out of what the
        map shows crowding its circle; a slot the robots still cannot reach after
        FORM_PATIENCE does not hold the flock back any longer."""
        flock = self.state.first
        flock.centre = self.planner.fit(flock)
        if time_s >= FORM_PATIENCE:
            self.state.formed = True
            self.events.emit(time_s, "formed", robots=int(len(flock.members)), late=True)

    def _measure(self, time_s: float, robot_xy: np.ndarray) -> None:
        """Q, D and D_C (eq. 2-4) and the capacity: what the supervisor decides from."""
        state, s = self.state, self.scenario
        state.distance_to_goal = length(self.goal - centroid(robot_xy[state.members]))
        state.critical_distance = self.odometer.mean_speed() * (s.supervisor.t_max - time_s)
        state.capacity = self.geometry.capacity(state.flock_size())

    def _start_exploitation(self, time_s: float, reason: str) -> None:
        """Exploitation is latched: every formation drops its goal (sub-flocks merge)."""
        state = self.state
        state.behaviour = Behaviour.EXPLOITATION
        state.exploit_time, state.exploit_reason = time_s, reason
        for flock in state.formations:
            flock.temporary_goal = None
            flock.merging = len(state.formations) > 1
        self.events.emit(time_s, "behaviour", behaviour="exploitation", reason=reason)

    def _act(self, time_s: float, robot_xy: np.ndarray) -> None:
        """Temporary goals, then the actions that may change the flock's make-up."""
        state = self.state
        if len(state.formations) > 1:
            self.split_merge.steer(state, time_s)
            if self.split_merge.ready(state, time_s):
                self.split_merge.join(state, time_s, robot_xy)
            return
        if not state.exploring:
            return
        self._update_temporary_goal(time_s)
        if not state.exploring:
            return
        if self.split_merge is not None and self.split_merge.try_split(state, time_s, robot_xy):
            return
        if self.expansion is not None and not state.recruits:
            self.expansion.consider(state, time_s, robot_xy, self.odometer.mean_speed())

    def _update_temporary_goal(self, time_s: float) -> None:
        state = self.state
        flock = state.first
        flock.critical_distance = state.critical_distance
        view = ExplorerView.of(flock, state.caged)
        goal = self.explorer.update(view, time_s, self.planner.inflation(flock), state.capacity)
        report_wall_clusters(self.explorer, self.events, time_s)
        if goal is None:
            self._start_exploitation(time_s, "explored")
        elif goal is not flock.temporary_goal:
            flock.temporary_goal = goal
            announce_goal(goal, state, self.events, time_s)

    def _plan(self, time_s: float, robot_xy: np.ndarray) -> None:
        """Waypoints for the recruits and the formations, and the passages ahead; a
        flock that makes no progress gets out (control.stuck)."""
        state = self.state
        if state.recruits:
            self.expansion.plan_routes(state, robot_xy)
        self.detours.plan(state.formations, robot_xy)
        parked = self.parking[state.parked(self.scenario.robots.count)]
        for flock in reversed(state.formations):  # the first last: its clearance stays
            self.planner.keep_out_for(flock, state.exploring, parked)
            target = self._target(flock)
            if flock is state.first and self.stuck.watch(time_s, state, target, self.explorer):
                target = self._target(flock)
            flock.waypoint = None if target is None else self.planner.waypoint(flock, target)
            if self.deformation is not None:
                self.deformation.measure(flock)

    def _target(self, flock: Formation) -> np.ndarray | None:
        """The merge point, the final goal, or the temporary goal (control.exploration's
        aim_point); a pushing blade aims its robots' mean at the goal (control.pushing)."""
        if flock.merging:
            return self.split_merge.merge_point(self.state.formations)
        if not self.state.exploring:
            return self.pushing.aim(flock, self.goal) if self.shape.pushes(flock) else self.goal
        goal = flock.temporary_goal
        return None if goal is None else aim_point(goal, flock.centre, flock.radius)

    def _shape(self, flock: Formation, time_s: float, robot_xy: np.ndarray) -> np.ndarray:
        """Move, turn and size one formation; its common velocity for the commands."""
        state, on_detour = self.state, self.detours.on_detour(flock)
        lag = self.shape.lag(flock, robot_xy, state.formed, on_detour)
        if not state.formed and lag < FORMED_ERROR:
            state.formed = True
            self.events.emit(time_s, "formed", robots=int(len(flock.members)))
        if not flock.settled and lag < FORMED_ERROR:
            flock.settled = True
        exploiting, squeeze = not state.exploring, self.stuck.squeezing(time_s)
        velocity = self.shape.velocity(flock, lag, exploiting) if state.formed else 0 * flock.centre
        load = expected_load(flock, len(state.formations) > 1)
        velocity = self.shape.advance(
            flock, velocity, exploiting, load, state.collected, time_s, squeeze, lag
        )
        if state.formed and flock is state.first:
            self.odometer.advance(math.hypot(*velocity.tolist()))
        flock.slots = self.geometry.slots(flock)
        return velocity

    def _commands(self, robot_xy, ranges, velocities) -> np.ndarray:
        """Potential fields for the formations' robots; parked robots hold their slots.
        A pushing formation holds its tight slots against its load instead of dodging."""
        command = self.commands.parked(self.parking, robot_xy)
        for flock, velocity in zip(self.state.formations, velocities, strict=True):
            pushing = self.shape.pushes(flock)
            self.commands.formation(
                command,
                flock.members,
                velocity,
                self.detours.targets(flock),
                robot_xy,
                ranges,
                self.memory.position,
                flock.caged[: 0 if pushing else None],
                self.pushing.gains(self.gains) if pushing else None,
            )
        return command


def supervisor_input(state: FlockState, time_s: float, arena_size) -> SupervisorInput:
    """What the supervisor decides from: the flock's Q, D and D_C (eq. 2-4), its
    capacity, and how far its temporary goal is."""
    goal = state.temporary_goal
    return SupervisorInput(
        time_s=time_s,
        distance_to_goal=state.distance_to_goal,
        critical_distance=state.critical_distance,
        collected=state.collected,
        capacity_max=state.capacity,
        distance_to_temporary_goal=None if goal is None else length(goal.position - state.centre),
        arena_diagonal=arena_diagonal(tuple(arena_size)),
    )


@functools.lru_cache(maxsize=8)
def arena_diagonal(arena_size: tuple[float, ...]) -> float:
    """The arena's diagonal in the plane, worked out once per arena: every decision's."""
    return float(np.hypot(*arena_size[:2]))
