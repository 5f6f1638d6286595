"""Exploration: choosing the flock's temporary goals (the paper's section 4.1).

The sensed, uncaged particles are clustered (chains of particles within 1 m of each
other, as DBSCAN with one sample would: socs_mj.control.perception); the cluster with
the largest gain becomes the temporary goal. With no cluster worth
it, a random reachable cell the flock has not explored becomes the goal. A goal is
kept until it is reached, emptied, given up on, or drifts next to the final goal,
which exploring must not enter (the run would end); a random goal also gives way to
the first cluster worth a goal that the flock senses on its way.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from socs_mj.config import Scenario
from socs_mj.control.perception import ParticleMemory
from socs_mj.control.planning import Planner
from socs_mj.control.pushing import left_behind
from socs_mj.control.state import FlockState, Formation, TemporaryGoal
from socs_mj.control.walls import start_sweep, sweep_holds
from socs_mj.core.events import EventLog
from socs_mj.core.vec import centroid, length, norms

REACHED_FRACTION = 0.5  # of R_F: temporary goal reached
SWEEP_START = 1.0  # of R_F from a wall cluster's stand point: its sweep starts
CLUSTER_TRAVEL_SCALE = 4.0  # m: travel that halves a cluster's gain when choosing one
MIN_CLUSTER_GAIN = 2.0  # particles at hand: a cluster worth less is not a goal
GOAL_PATIENCE = 60.0  # s: a temporary goal not reached by then is given up
IGNORE_LEFTOVERS = 60.0  # s: particles a finished goal left uncaged are not chased again
RANDOM_GOAL_SCALE = 4.0  # m: travel that halves a random temporary goal's appeal
RANDOM_CANDIDATES = 32  # random cells weighed when choosing a random temporary goal
AIM_THROUGH = 0.5  # of R_F: how far beyond a cluster's centroid the flock aims
AVOID_RADIUS = 2.0  # m around a goal the flock got stuck at, kept away from
OUT_OF_REACH = 0.5  # of R_F: a school this far beyond its stand point lies where the
# net's centre cannot stand (in 3D)
WALL_CLUSTER = 0.2  # of R_F: in the plane, a cluster this far beyond its stand point is
# against a wall: an arc standing that far short of it drives it along the wall
WAYS_ON = ((False, False), (True, False), (True, True))  # the planner's (squeezed,
# past_depot) clearances a random goal is looked for under, in turn
MARGIN = 1e-9  # relative and absolute: a travel floor's cut (_hopeful), far above the
# rounding of a search's sums (~1e-12 over the longest path of a large arena)


@dataclass(frozen=True)
class ExplorerView:
    """What the explorer reads of one formation, with the whole flock's cage."""

    temporary_goal: TemporaryGoal | None
    centre: np.ndarray
    radius: float
    collected: int
    critical_distance: float
    caged: np.ndarray

    @classmethod
    def of(cls, flock: Formation, caged: np.ndarray) -> ExplorerView:
        return cls(
            flock.temporary_goal,
            flock.centre,
            flock.radius,
            flock.collected,
            flock.critical_distance,
            caged,
        )


def aim_point(goal: TemporaryGoal, centre: np.ndarray, radius: float) -> np.ndarray:
    """Where a formation at `centre` aims for `goal`: a cluster is aimed through, not at.

    Particles flee the arc's back, so aiming the centre at a cluster's centroid stalls
    the flock behind it, while aiming AIM_THROUGH of a radius beyond lets the cage pass
    over it.
    """
    if goal.kind != "cluster":
        return goal.position
    offset = goal.position - centre
    return goal.position + AIM_THROUGH * radius * offset / max(length(offset), 1e-9)


def announce_goal(goal: TemporaryGoal, state: FlockState, events: EventLog, time_s: float):
    """Record a new temporary goal in the flock's list and as an event."""
    goals = state.temporary_goals
    goals.append(goal)
    events.emit(
        time_s,
        "temporary_goal",
        kind=goal.kind,
        x=float(goal.position[0]),
        y=float(goal.position[1]),
        count=goal.count,
        origin=[float(v) for v in goal.origin],
        index=len(goals) - 1,
    )


def report_wall_clusters(explorer, events: EventLog, time_s: float) -> None:
    """Log each cluster out of the formation's reach that the explorer swept against
    its wall (`wall_sweep`) or gave up on, and why, since it was last asked."""
    gave_up = {"reason": "formation_cannot_fit"}
    for kind, clusters, extra in (
        ("wall_sweep", explorer.swept, {}),
        ("given_up", explorer.given_up, gave_up),
    ):
        for where, left in clusters:
            x, y = (float(v) for v in where[:2])
            events.emit(time_s, kind, x=x, y=y, particles=left, **extra)
        clusters.clear()


class Explorer:
    """Temporary goals from what the flock knows: its map and its particle memory.

    It plans through the flock's Planner, so its travel costs see the way as the
    flock last planned it.
    """

    splits = True  # the flock may split toward two of its open clusters (actions.split_merge)

    def __init__(
        self,
        scenario: Scenario,
        rng: np.random.Generator,
        planner: Planner,
        memory: ParticleMemory,
    ):
        self.scenario = scenario
        self.rng = rng
        self.planner = planner
        self.navigator = planner.navigator
        self.memory = memory
        self.goal = np.asarray(scenario.goal.center, dtype=float)
        self.ignored_until = np.zeros(len(memory.known))
        self.avoided: list[tuple[np.ndarray, float]] = []  # (where, until when)
        self.given_up: list[tuple[np.ndarray, int]] = []  # (where, particles left) not fitting
        self.swept: list[tuple[np.ndarray, int]] = []  # (where, particles left) swept
        self.out_of_reach = WALL_CLUSTER if scenario.dims == 2 else OUT_OF_REACH

    def update(self, state, time_s: float, inflation: float, capacity: int) -> TemporaryGoal | None:
        """The current temporary goal while it lasts, else the next; None: all explored.

        `state` is the formation's ExplorerView; `inflation` the clearance its centre
        keeps from obstacles; `capacity` the flock's C(n). A random goal gives way to a
        cluster worth a goal as soon as one is sensed: a flock keeping its way to
        unexplored area passed the clusters it sensed and scattered them, often into
        a wall.
        """
        current = state.temporary_goal
        if current is not None and self.keep(current, state, time_s, inflation):
            if current.kind != "random":
                return current
            return self._cluster_goal(state, time_s, capacity, inflation) or current
        goal = self._cluster_goal(state, time_s, capacity, inflation)
        return goal or self._random_goal(state, time_s, inflation)

    def _cluster_goal(self, state, time_s: float, capacity: int, inflation: float):
        """The best open cluster worth a goal (_best_cluster), or None."""
        clusters = self.open_clusters(state, time_s)
        if not clusters:
            return None
        return self._best_cluster(clusters, state, time_s, capacity, inflation)

    def keep(self, goal: TemporaryGoal, state, time_s: float, inflation: float) -> bool:
        """Whether `goal` still holds (it then follows its particles); when it does
        not, the particles it left uncaged are let be for IGNORE_LEFTOVERS, as they
        scatter from a cage. Particles that stay put (static or slow ones, which the
        flock pushes) are left where they are, so the flock comes back for them. A
        cluster out of reach of its stand point is swept against its wall as the
        flock comes near (_starts_sweep), and given up only if that left it."""
        if (
            sweep_holds(goal, time_s)
            or self._starts_sweep(goal, state, time_s)
            or not self._done(goal, state, time_s, inflation)
        ):
            self._follow(goal, state)
            return True
        left = goal.members[~state.caged[goal.members]]
        if goal.kind == "cluster" and len(left) and self._out_of_reach(goal, state):
            self.give_up(goal, left)
        elif not left_behind(self.memory, self.scenario.flock.cruise_speed):
            self.ignored_until[left] = time_s + IGNORE_LEFTOVERS
        return False

    def _starts_sweep(self, goal: TemporaryGoal, state, time_s: float) -> bool:
        """Whether the flock starts sweeping a cluster beyond its stand point off its
        wall: once it comes within SWEEP_START of a radius of that point, not once it
        stands there. Its particles flee the arc along the wall, and the stand point
        goes with them, so the flock chased them into a corner instead (the `wall`
        cluster of benchmarks/wall_capture.py, seed 0: 4 m west, 2 of 20 delivered).
        Once per goal (control.walls)."""
        if goal.kind != "cluster" or goal.sweep is not None:
            return False
        left = goal.members[~state.caged[goal.members]]
        if not len(left) or not self._sweeps(state, len(left)):
            return False
        near = length(self.stand_point(goal.position) - state.centre) < SWEEP_START * state.radius
        if not near or not self._out_of_reach(goal, state):
            return False
        if not start_sweep(goal, self.planner.map, state.centre, time_s):
            return False
        self.swept.append((goal.position.copy(), len(left)))
        return True

    def stand_point(self, point: np.ndarray) -> np.ndarray:
        """Where the flock's centre comes nearest to `point`: itself, or for a point
        within the last plan's least clearance of an obstacle (a cluster pressed
        against a wall or deep in a pocket) the nearest cell it may squeeze into."""
        least = self.planner.least
        return self.planner.open_point(point, least) if least else np.asarray(point)

    def _out_of_reach(self, goal: TemporaryGoal, state) -> bool:
        """Whether the cluster lies beyond where the flock's centre can stand."""
        beyond = length(goal.position - self.stand_point(goal.position))
        return beyond > self.out_of_reach * state.radius

    def give_up(self, goal: TemporaryGoal, left: np.ndarray) -> None:
        """Let be for good the particles a cluster goal out of the formation's reach left
        uncaged: they rest against the wall, and coming back only costs time."""
        self.ignored_until[left] = np.inf
        self.given_up.append((goal.position.copy(), len(left)))

    def avoid(self, goal: TemporaryGoal, until: float) -> None:
        """Keep away from a goal the flock got stuck at: its particles, the particles
        around it and its area, until `until`."""
        position = np.asarray(goal.position, dtype=float)
        self.avoided.append((position, until))
        near = np.linalg.norm(self.memory.position - position, axis=1) < AVOID_RADIUS
        near[goal.members] = True
        self.ignored_until[near] = np.maximum(self.ignored_until[near], until)

    def _avoided_cells(self, time_s: float) -> np.ndarray:
        """The planner's cells within AVOID_RADIUS of an area still kept away from."""
        nav = self.navigator
        mask = np.zeros(nav.shape, dtype=bool)
        active = [where for where, until in self.avoided if until > time_s]
        if active:
            centres = (np.indices(nav.shape).reshape(len(nav.shape), -1).T + 0.5) * nav.cell
            for where in active:
                near = np.linalg.norm(centres - where, axis=1) < AVOID_RADIUS
                mask |= near.reshape(nav.shape)
        return mask

    def open_clusters(self, state, time_s: float) -> list:
        """Clusters of known particles not caged, not next to the goal, not let be."""
        near_goal = (
            norms(self.memory.position - self.goal) < self.scenario.goal.radius + state.radius
        )
        ignored = self.ignored_until > time_s
        return self.memory.clusters(exclude=state.caged | near_goal | ignored)

    def _follow(self, goal: TemporaryGoal, state) -> None:
        """A cluster goal moves with its particles that are still known and uncaged."""
        if goal.kind == "cluster":
            alive = goal.members[self.memory.known[goal.members] & ~state.caged[goal.members]]
            if len(alive):  # a sweep holds its goal after it caged them all
                goal.position = centroid(self.memory.position[alive])  # mean(axis=0)

    def _done(self, goal: TemporaryGoal, state, time_s: float, inflation: float) -> bool:
        """Reached, emptied, given up on, drifted next to the final goal, or found to lie
        inside an obstacle (a random goal picked in what was not yet mapped as rock)."""
        if time_s - goal.chosen_at > GOAL_PATIENCE:
            return True
        shared_map = self.planner.map
        if shared_map.obstacle[shared_map.cell_of(goal.position)]:
            return True
        if self._reached(goal, state):
            return True
        if length(goal.position - self.goal) < self.scenario.goal.radius + state.radius:
            return True
        if goal.kind == "cluster":
            members = goal.members
            return not (self.memory.known[members] & ~state.caged[members]).any()
        return False

    def _sweeps(self, state, left: int) -> bool:
        """Whether the flock may sweep the `left` particles of its cluster off the wall:
        not particles that stay put, which would not follow it off (`static`
        workspaces lost half their delivered share to sweeps), nor while it carries
        as many as it could win, since a mouth turned to the wall and widened may let
        the load out (generated `large-3` lost all 86 it carried). Sweeps are planar:
        a net has no mouth to turn to a wall."""
        if self.scenario.dims != 2 or state.collected >= left:
            return False
        return not left_behind(self.memory, self.scenario.flock.cruise_speed)

    def _reached(self, goal: TemporaryGoal, state) -> bool:
        """Whether the formation's centre stands at the goal's stand point."""
        stand = self.stand_point(goal.position)
        return length(stand - state.centre) < REACHED_FRACTION * state.radius

    def _best_cluster(
        self, clusters, state, time_s: float, capacity: int, inflation: float
    ) -> TemporaryGoal | None:
        """The cluster with the largest gain, as the flock would see it on arrival.

        Its gain is G_p times the particles the flock still has room for, discounted
        by the travel around known obstacles: ``gain / (1 + travel /
        CLUSTER_TRAVEL_SCALE)``. Without the
        discount a remembered cluster across the map outbids the one at hand and the
        flock shuttles between them (the paper's Exploitation likewise turns to
        "the closest dense area"). A cluster worth less than MIN_CLUSTER_GAIN
        particles at hand is left for later: exploring pays more. So is one the flock
        could not visit and still reach the goal within the critical distance D_C.

        Only the clusters that could be worth a goal are weighed (_hopeful): most
        supervisor ticks none is, and the travel search to them is then not run.
        """
        gain = self.scenario.particles.gain
        centres, stands = self._stands(clusters)
        hopeful = self._hopeful(clusters, centres, stands, state, capacity)
        if not len(hopeful):
            return None
        picked, at = [clusters[i] for i in hopeful], (centres[hopeful], stands[hopeful])
        value, _ = self._values(picked, *at, state, capacity, inflation)
        pick = int(np.argmax(value))
        if value[pick] < gain * MIN_CLUSTER_GAIN:
            return None
        best = picked[pick]
        return TemporaryGoal(best.centre.copy(), "cluster", best.members, time_s, best.count)

    def _hopeful(self, clusters, centres, stands, state, capacity: int) -> np.ndarray:
        """Indices of the clusters whose value may reach MIN_CLUSTER_GAIN particles at hand
        and that lie within D_C, weighed on a floor of their travel
        (Navigator.travel_floor) instead of the travel. A value falls as the travel
        grows, through each rounded operation too, so a cluster left out has a value
        under it (the best one, the first of its value, is kept) or lies beyond D_C.
        The floor is cut by MARGIN: the search's sums round below the lengths they add."""
        gain = self.scenario.particles.gain
        if gain <= 0.0:  # every value is 0 then, and the first cluster is picked
            return np.arange(len(clusters))
        floor = self.navigator.travel_floor(state.centre, stands)
        floor = np.maximum(floor * (1.0 - MARGIN) - MARGIN, 0.0)
        onward = norms(centres - self.goal)
        room = max(capacity - state.collected, 1)
        counts = np.minimum([cluster.count for cluster in clusters], room)
        best = gain * counts / (1.0 + floor / CLUSTER_TRAVEL_SCALE)
        in_time = floor + onward <= state.critical_distance
        return np.flatnonzero((best >= gain * MIN_CLUSTER_GAIN) & in_time)

    def cluster_values(
        self, clusters, state, capacity: int, inflation: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Each cluster's value as _best_cluster weighs it (0 beyond D_C), and its travel
        in metres: an outside policy choosing among the clusters sees what the explorer
        sees (socs_mj.env.outside)."""
        centres, stands = self._stands(clusters)
        return self._values(clusters, centres, stands, state, capacity, inflation)

    def _stands(self, clusters) -> tuple[np.ndarray, np.ndarray]:
        """The clusters' centres and their stand points."""
        centres = np.array([cluster.centre for cluster in clusters])
        return centres, np.array([self.stand_point(centre) for centre in centres])

    def _values(self, clusters, centres, stands, state, capacity: int, inflation: float):
        """cluster_values from the clusters' centres and stand points."""
        room = max(capacity - state.collected, 1)
        travel = self.planner.travel(state.centre, stands, inflation)
        onward = np.linalg.norm(centres - self.goal, axis=1)
        counts = np.minimum([cluster.count for cluster in clusters], room)
        value = self.scenario.particles.gain * counts / (1.0 + travel / CLUSTER_TRAVEL_SCALE)
        value[travel + onward > state.critical_distance] = 0.0
        return value, travel

    def _random_goal(self, state, time_s: float, inflation: float) -> TemporaryGoal | None:
        """A random temporary goal in an unexplored, reachable area.

        Candidates are drawn at random among the reachable unexplored cells; the one
        that would uncover the most unexplored area per metre travelled (around the
        obstacles it knows) wins, so the flock sweeps the workspace instead of
        zigzagging across it. Where no unexplored cell is reachable as the flock last
        planned, the cells it could reach squeezed to its narrowest shape count, and
        then those past the robots parked in the depot: a flock formed in a narrow
        spot, or penned in by the depot's robots and the rocks beside it, would
        otherwise take the spot for the whole workspace, and stop exploring.
        """
        nav = self.navigator
        for way in WAYS_ON:
            unexplored = self.planner.reachable(state.centre, inflation, *way)
            unexplored &= ~nav.explored_cells() & ~self._avoided_cells(time_s)
            candidates = np.argwhere(unexplored)
            if len(candidates):
                break
        else:
            return None
        self.planner.past_depot = way[1]
        count = min(RANDOM_CANDIDATES, len(candidates))
        picks = candidates[self.rng.choice(len(candidates), count, replace=False)]
        footprint = state.radius + self.scenario.robots.sensors.particle_range
        uncovered = nav.uncovered(unexplored, footprint / nav.cell, picks)
        centres = (picks + 0.5) * nav.cell
        travel = self.planner.travel(state.centre, centres, inflation, *way)
        score = uncovered / (travel + RANDOM_GOAL_SCALE)
        best = int(np.argmax(score))
        return TemporaryGoal(centres[best], "random", np.zeros(0, dtype=int), time_s, 0)
