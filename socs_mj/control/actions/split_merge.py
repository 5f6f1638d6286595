"""Split and Merge (paper 4.3.2): two sub-flocks for two dense clusters, one arc again after.

Split. Two dense clusters (at least SPLIT_MIN_CLUSTER particles each) that lie apart
are visited faster by two half-flocks than by the whole flock in turn: the split
takes max(t_a, t_b) plus half the way between them to meet again, the whole flock
min(t_a, t_b) plus all of it (t: geodesic travel around known obstacles, so a
cluster behind an obstacle costs the detour). The flock splits when that saves at
least 1 - SPLIT_SAVING of the travel, the trip to both clusters and on to the goal
fits within the critical distance D_C (eq. 3), a half-flock's capacity C(n/2) holds
either cluster, and it cages few enough particles (SPLIT_MAX_LOAD of a half's
capacity) to share them without spilling.

Merge. Each sub-flock keeps its cluster until it is done, then both head for the
open cell on their way to the goal that minimises the later arrival plus the way
on; they become one arc there, within MERGE_REACH of their radii's sum, or after
MERGE_PATIENCE.

Both weigh detours on the planar map: only a geometry that supports splitting (the
arc) gets a SplitMerge.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from socs_mj.config import Scenario
from socs_mj.control.exploration import Explorer, ExplorerView, announce_goal
from socs_mj.control.geometry.base import MIN_FLOCK, FormationGeometry, assign_slots
from socs_mj.control.planning import Planner
from socs_mj.control.state import FlockState, Formation, TemporaryGoal
from socs_mj.control.walls import sweeping
from socs_mj.core.events import EventLog

SPLIT_MIN_CLUSTER = 8  # particles: a cluster worth a sub-flock of its own
SPLIT_SAVING = 0.85  # split when it takes at most this share of the whole flock's travel
SPLIT_MAX_LOAD = 0.5  # of the smaller half's capacity: a heavier cage is not split
SPLIT_CANDIDATES = 4  # largest clusters weighed in pairs
MERGE_REACH = 1.6  # of the two radii's sum: centres this close merge
MERGE_PATIENCE = 90.0  # s of heading for each other after which sub-flocks merge anyway


def split_members(flock: Formation, robot_xy: np.ndarray, goal_a, goal_b):
    """The arc's two halves, each paired with the goal on its side."""
    n = len(flock.members)
    halves = flock.members[: n // 2], flock.members[n // 2 :]
    centres = [robot_xy[h].mean(axis=0) for h in halves]

    def cost(first, second):
        return np.linalg.norm(centres[0] - first.position) + np.linalg.norm(
            centres[1] - second.position
        )

    goals = (goal_a, goal_b) if cost(goal_a, goal_b) <= cost(goal_b, goal_a) else (goal_b, goal_a)
    return list(zip(halves, goals, strict=True))


@dataclass
class MergeState:
    """Where the sub-flocks meet (chosen once per merge) and since when they head there."""

    target: np.ndarray | None = None
    since: float | None = None


class SplitMerge:
    """Decides when to split, steers the sub-flocks, and merges them again."""

    def __init__(
        self,
        scenario: Scenario,
        geometry: FormationGeometry,
        planner: Planner,
        explorer: Explorer,
        events: EventLog,
    ):
        self.geometry = geometry
        self.planner = planner
        self.explorer = explorer
        self.events = events
        self.goal = np.asarray(scenario.goal.center, dtype=float)
        self.merge = MergeState()

    # ----------------------------------------------------------------- split
    def plan(self, state: FlockState, time_s: float) -> tuple[TemporaryGoal, ...] | None:
        """The two cluster goals to split toward now (module docstring), or None."""
        flock = state.first
        n = len(flock.members)
        busy = state.recruits or not flock.settled or flock.deformed or sweeping(flock)
        if busy or n < 2 * MIN_FLOCK:
            return None
        if state.collected > SPLIT_MAX_LOAD * self.geometry.capacity(n // 2):
            return None
        clusters = self._candidates(state, flock, time_s)
        if len(clusters) < 2:
            return None
        best = self._best_pair(state, flock, clusters, n)
        if best is None:
            return None
        return tuple(
            TemporaryGoal(c.centre.copy(), "cluster", c.members, time_s, c.count) for c in best
        )

    def _candidates(self, state: FlockState, flock: Formation, time_s: float) -> list:
        view = ExplorerView.of(flock, state.caged)
        clusters = self.explorer.open_clusters(view, time_s)
        clusters = [c for c in clusters if c.count >= SPLIT_MIN_CLUSTER]
        clusters.sort(key=lambda c: -c.count)
        return clusters[:SPLIT_CANDIDATES]

    def _best_pair(self, state: FlockState, flock: Formation, clusters, n: int):
        """The pair of clusters a split saves most on, if it saves enough."""
        planner, geometry = self.planner, self.geometry
        inflation = planner.clearance_for(geometry.nominal_radius(n // 2))
        centres = np.array([planner.open_point(c.centre, inflation) for c in clusters])
        start = planner.travel(flock.centre, centres, inflation)
        apart = geometry.nominal_radius(n) * 2
        onward = np.linalg.norm(centres - self.goal, axis=1)
        half_capacity = geometry.capacity(n // 2)
        best, best_share = None, SPLIT_SAVING
        for i in range(len(clusters)):
            between = planner.travel(centres[i], centres, inflation)
            for j in range(i + 1, len(clusters)):
                t_a, t_b, t_ab = start[i], start[j], between[j]
                if not np.isfinite([t_a, t_b, t_ab]).all() or t_ab < apart:
                    continue
                if max(t_a, t_b) + t_ab + min(onward[i], onward[j]) > state.critical_distance:
                    continue  # no time left to take both clusters home
                if max(clusters[i].count, clusters[j].count) > half_capacity:
                    continue  # a half-flock too small to cage its cluster
                share = (max(t_a, t_b) + 0.5 * t_ab) / (min(t_a, t_b) + t_ab)
                if share <= best_share:
                    best, best_share = (clusters[i], clusters[j]), share
        return best

    def try_split(self, state: FlockState, time_s: float, robot_xy: np.ndarray) -> bool:
        """Split now if the rules say so; True when the flock split."""
        plan = self.plan(state, time_s)
        if plan is None:
            return False
        self.split(state, time_s, robot_xy, *plan)
        return True

    def split(self, state: FlockState, time_s: float, robot_xy, goal_a, goal_b) -> None:
        """Two sub-flocks, each half of the arc toward the cluster on its side."""
        subs = []
        for members, goal in split_members(state.first, robot_xy, goal_a, goal_b):
            n = len(members)
            centre = robot_xy[members].mean(axis=0)
            offset = goal.position - centre
            sub = self.geometry.new_formation(
                centre, offset, self.geometry.nominal_radius(n), members
            )
            sub.members = assign_slots(members, self.geometry.layout(sub, n), robot_xy[members])
            sub.caged = np.zeros_like(state.caged)
            sub.temporary_goal, sub.settled = goal, False
            subs.append(sub)
            announce_goal(goal, state, self.events, time_s)
        state.formations = subs
        sizes = [len(sub.members) for sub in subs]
        self.events.emit(time_s, "split", robots=sizes, caged=state.collected)

    # ----------------------------------------------------------------- merge
    def steer(self, state: FlockState, time_s: float) -> None:
        """Each sub-flock keeps its cluster until it is done, then heads to merge."""
        for sub in state.formations:
            sub.critical_distance = state.critical_distance
            goal = sub.temporary_goal
            if goal is not None and not self.explorer.keep(
                goal, ExplorerView.of(sub, state.caged), time_s, self.planner.inflation(sub)
            ):
                sub.temporary_goal = None
            sub.merging = sub.temporary_goal is None

    def ready(self, state: FlockState, time_s: float) -> bool:
        """Both sub-flocks done with their clusters and met, or heading to meet too long."""
        subs = state.formations
        if not all(sub.merging for sub in subs):
            self.merge = MergeState()
            return False
        if self.merge.since is None:
            self.merge.since = time_s
        a, b = subs
        close = np.linalg.norm(a.centre - b.centre) < MERGE_REACH * (a.radius + b.radius)
        return close or time_s - self.merge.since > MERGE_PATIENCE

    def merge_point(self, subs: list[Formation]) -> np.ndarray:
        """Where sub-flocks meet: on their way to the final goal, with room for the whole arc.

        The open cell that minimises the later sub-flock's arrival plus the way on to
        the goal. Meeting halfway between them instead turns both arcs round, and a
        turning arc spills its load through the mouth. Chosen once per merge, then kept.
        """
        if self.merge.target is None:
            self.merge.target = self._meeting_cell(subs)
        return self.merge.target

    def _meeting_cell(self, subs: list[Formation]) -> np.ndarray:
        planner = self.planner
        nav = planner.navigator
        n = sum(len(sub.members) for sub in subs)
        inflation = planner.clearance_for(self.geometry.nominal_radius(n))
        cells = (np.indices(nav.shape).reshape(2, -1).T + 0.5) * nav.cell
        arrival = np.max([planner.travel(sub.centre, cells, inflation) for sub in subs], axis=0)
        onward = planner.travel(self.goal, cells, inflation)
        cost = np.where(planner.blocked(inflation).ravel(), np.inf, arrival + onward)
        if not np.isfinite(cost).any():
            middle = np.mean([sub.centre for sub in subs], axis=0)
            return planner.open_point(middle, inflation)
        return cells[int(np.argmin(cost))]

    def join(self, state: FlockState, time_s: float, robot_xy: np.ndarray) -> None:
        """One arc again around both sub-flocks' loads, facing the final goal (it turns to
        its next goal from there), robots in their new slot order."""
        subs = state.formations
        members = np.concatenate([sub.members for sub in subs])
        weights = np.array([len(sub.members) for sub in subs], dtype=float)
        centre = np.average([sub.centre for sub in subs], axis=0, weights=weights)
        n = len(members)
        radius = max(self.geometry.nominal_radius(n), min(sub.radius for sub in subs))
        whole = self.geometry.new_formation(centre, self.goal - centre, radius, members)
        whole.members = assign_slots(members, self.geometry.layout(whole, n), robot_xy[members])
        whole.caged, whole.collected = state.caged, state.collected
        whole.settled = False
        state.formations = [whole]
        self.merge = MergeState()
        self.events.emit(time_s, "merge", robots=n, caged=state.collected)
