"""Episode outcome from ground truth: the score, collection, delivery and safety.

Metrics observe the run and never steer it: the controller does not read them.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from socs_mj.config import Scenario
from socs_mj.config.reach import ReachMap, reach_map
from socs_mj.control.geometry import FormationGeometry, geometry_for
from socs_mj.control.state import FlockOutcome
from socs_mj.core.events import ACTION_KINDS, Event, EventLog
from socs_mj.core.vec import centroid, float_rows, squared_distance

CARRY_M = 1.0  # m a particle must be carried inside the flock to count as collected


@dataclass
class EpisodeMetrics:
    """Accumulated over the control ticks of one episode.

    It emits what ground truth shows into `events`: the particles collected so far
    (once a simulated second), particles entering or leaving the goal, and the
    particles the flock believed caged that left its cage.
    """

    scenario: Scenario
    seed: int
    events: EventLog = field(default_factory=EventLog)
    time_s: float = 0.0
    path_length_m: float = 0.0
    reached_goal: bool = False
    delivered: int = 0
    ever_collected: np.ndarray = field(default=None)  # carried inside the flock (CARRY_M)
    entered_at: np.ndarray = field(default=None)  # where each particle inside entered; NaN out
    robots_used: int = 0
    max_penetration_m: float = 0.0
    nonfinite: bool = False
    last_centre: np.ndarray | None = None
    centre_path: list = field(default_factory=list)
    tracks: list = field(default_factory=list)  # each formation's centre path, stretch by stretch
    open_tracks: list = field(default_factory=list)  # the tracks the current formations extend
    ticks: int = 0
    caged_before: np.ndarray | None = None  # the flock's cage at the last slow check
    particles_unreachable: int = 0  # of the particles at the start, those no robot can reach
    geometry: FormationGeometry = field(init=False, repr=False)
    spacing_ticks: int = 0  # control ticks outside transitions, once formed
    spacing_ok_ticks: int = 0  # of those, ticks with every neighbour in [D_Rmin, D_Rmax]

    def __post_init__(self):
        self.geometry = geometry_for(self.scenario)  # the shape rules the flock is held to
        m = self.scenario.particles_total
        if self.ever_collected is None:
            self.ever_collected = np.zeros(m, dtype=bool)
        if self.entered_at is None:
            self.entered_at = np.full((m, self.scenario.dims), np.nan)
        nothing = np.zeros((0, self.scenario.dims))  # compiles (or loads) them now, not on a tick
        self.in_goal(nothing)
        _centre_and_delivered(np.zeros((1, self.scenario.dims)), nothing, *self._goal)
        self.geometry.spacing_within(np.zeros((2, self.scenario.dims)), 0.0, 1.0)
        _carry(np.zeros(0, dtype=bool), nothing, nothing.copy(), np.zeros(0, dtype=bool), 1.0)

    def update(
        self,
        time_s: float,
        robot_xy: np.ndarray,
        groups: list[np.ndarray],
        particle_xy: np.ndarray,
        penetration: float,
        spacing_applies: bool = False,
        caged: np.ndarray | None = None,
    ) -> None:
        """Fold in one control tick (true positions).

        `groups` are the formations' robots in arc order (one group, or two while
        split); `spacing_applies` says whether the flock holds its formation now
        (formed, in no expansion, split or merge), so that neighbour spacing counts;
        `caged` is which particles the flock believes it cages.
        """
        if self.ticks == 0:
            reach = robot_reach(self.scenario)
            self.particles_unreachable = int((~reach.touches(particle_xy, reach.radius)).sum())
        self.time_s = time_s
        parts = [robot_xy[group] for group in groups]  # each formation's robots, read once
        flock_xy = parts[0] if len(parts) == 1 else np.concatenate(parts)
        # the centre (a new array, never changed: stored as it is) and the particles in
        # the goal, in one compiled call
        centre, delivered = _centre_and_delivered(flock_xy, float_rows(particle_xy), *self._goal)
        if self.last_centre is not None:
            # as lists of floats: math.dist walks a numpy array element by element
            self.path_length_m += math.dist(centre.tolist(), self.last_centre.tolist())
        self.last_centre = centre
        self.centre_path.append(centre)
        self._extend_tracks([centroid(xy) for xy in parts] if len(parts) > 1 else [centre])
        self.robots_used = max(self.robots_used, len(flock_xy))
        if spacing_applies:
            self.spacing_ticks += 1
            self.spacing_ok_ticks += self._spacing_ok(parts)
        slow = self.ticks % self.collect_every == 0
        if slow:
            self._collect(robot_xy, parts, particle_xy)
        self.ticks += 1
        self._deliver(delivered)
        if slow and caged is not None:
            self._watch_cage(caged)
        self.max_penetration_m = max(self.max_penetration_m, penetration)

    def _collect(self, robot_xy, parts, particle_xy) -> None:
        """Fold in the particles inside the flock now (once a simulated second); `parts`
        are each formation's robots' positions.

        A particle counts as collected once the flock has carried it CARRY_M inside
        its cage without letting it out: a cage that passes over particles which do
        not follow it has not collected them.
        """
        inside = np.zeros(len(particle_xy), dtype=bool)
        for xy in parts:
            if len(xy) >= 3 and len(particle_xy):
                inside |= self.caged_by(particle_xy, xy)
        if _carry(inside, float_rows(particle_xy), self.entered_at, self.ever_collected, CARRY_M):
            total = int(np.count_nonzero(self.ever_collected))
            self.events.emit(self.time_s, "collected", total=total)
        self.nonfinite |= not (np.isfinite(robot_xy).all() and np.isfinite(particle_xy).all())

    def _deliver(self, delivered: int) -> None:
        if delivered != self.delivered:
            kind = "delivered" if delivered > self.delivered else "escaped_goal"
            self.events.emit(self.time_s, kind, delivered=delivered, was=self.delivered)
        self.delivered = delivered

    def _watch_cage(self, caged: np.ndarray) -> None:
        """Particles the flock held at the last slow check and holds no more."""
        if self.caged_before is not None and len(self.caged_before) == len(caged):
            lost = self.caged_before & ~caged
            if lost.any():  # seldom: the indices only then
                self.events.emit(
                    self.time_s, "escaped_cage", particles=np.flatnonzero(lost).tolist()
                )
        self.caged_before = np.array(caged, dtype=bool)

    def _extend_tracks(self, centres: list[np.ndarray]) -> None:
        """A split starts one track per sub-flock and a merge one for the whole flock,
        each from the nearest end of the tracks before: the mean of a split flock's
        robots lies between its halves, often inside the obstacle they go round."""
        if len(centres) != len(self.open_tracks):
            ends = [self.tracks[i][-1] for i in self.open_tracks]
            self.open_tracks = []
            for centre in centres:
                start = min(ends, key=lambda end: float(np.linalg.norm(end - centre)), default=None)
                self.tracks.append([] if start is None else [start])
                self.open_tracks.append(len(self.tracks) - 1)
        for index, centre in zip(self.open_tracks, centres, strict=True):
            self.tracks[index].append(centre)

    def _spacing_ok(self, parts: list[np.ndarray]) -> bool:
        """Every pair of arc neighbours within [D_Rmin, D_Rmax] (the paper's connectivity),
        in each formation (`parts`: their robots' positions)."""
        flock, geometry = self.scenario.flock, self.geometry
        return all(geometry.spacing_within(xy, flock.d_rmin, flock.d_rmax) for xy in parts)

    @property
    def spacing_share(self) -> float | None:
        """Share of formation-holding ticks with all neighbours in range (None if none)."""
        return self.spacing_ok_ticks / self.spacing_ticks if self.spacing_ticks else None

    @functools.cached_property
    def collect_every(self) -> int:
        """Ticks between the slower checks (caged particles, NaNs): once a simulated second."""
        return max(int(round(self.scenario.sim.control_hz)), 1)

    def caged_by(self, points: np.ndarray, robots: np.ndarray) -> np.ndarray:
        """Points inside the flock: its arc's polygon, or in 3D its net's hull."""
        return self.geometry.cages(points, robots)

    def in_goal(self, points: np.ndarray) -> np.ndarray:
        """Points in the goal region: its disc, or in 3D the ship's ball."""
        return _within(float_rows(points), *self._goal)

    @functools.cached_property
    def _goal(self) -> tuple[np.ndarray, float]:
        goal = self.scenario.goal
        return np.asarray(goal.center, dtype=float), goal.radius**2

    def centre_in_goal(self) -> bool:
        """in_goal of the flock's centre, in plain floats: the squares summed axis by axis
        as _within sums them, so the same answer without a compiled call every tick."""
        if self.last_centre is None:
            return False
        total = 0.0
        for c, g in zip(self.last_centre.tolist(), self._goal_floats, strict=True):
            total += (c - g) * (c - g)
        return total < self._goal[1]

    @functools.cached_property
    def _goal_floats(self) -> list[float]:
        return self._goal[0].tolist()

    @property
    def gain(self) -> float:
        return self.scenario.particles.gain * self.delivered

    @property
    def penalty(self) -> float:
        return self.scenario.scoring.penalty_per_s * max(
            0.0, self.time_s - self.scenario.supervisor.t_max
        )


@functools.lru_cache(maxsize=8)
def robot_reach(scenario: Scenario) -> ReachMap:
    """Where the scenario's robots reach from the depot (for the particles no robot can
    touch): the same map for all its episodes, 4-8 ms to work out at each first tick."""
    return reach_map(scenario, scenario.robots.radius)


@njit(cache=True)
def _carry(inside, points, entered_at, ever_collected, carry):
    """Fold one slow check into where each caged particle entered (NaN once out) and
    which were carried `carry` inside; return how many are newly collected. The
    distance's squares add up axis by axis, as core.vec.norms does, so the same bits."""
    newly = 0
    for p in range(len(points)):
        if not inside[p]:
            entered_at[p, :] = np.nan
            continue
        if np.isnan(entered_at[p, 0]):
            entered_at[p, :] = points[p, :]
        if not ever_collected[p] and np.sqrt(squared_distance(points[p], entered_at[p])) >= carry:
            ever_collected[p] = True
            newly += 1
    return newly


@njit(cache=True)
def _within(points, centre, radius2):
    """Which points lie within sqrt(radius2) of centre, compiled: as numpy calls it
    cost several microseconds twice a control tick. The squares add up axis by axis,
    as the numpy row sum they replaced does, so the same bits."""
    inside = np.empty(len(points), dtype=np.bool_)
    for p in range(len(points)):
        inside[p] = squared_distance(points[p], centre) < radius2
    return inside


@njit(cache=True)
def _centre_and_delivered(flock_xy, particles, goal, radius2):
    """centroid(flock_xy), and how many particles lie within sqrt(radius2) of the goal:
    the two sums every tick folds in, in one dispatch."""
    return centroid(flock_xy), _count_within(particles, goal, radius2)


@njit(cache=True)
def _count_within(points, centre, radius2):
    """How many of the points _within finds: the count every control tick asks for."""
    count = 0
    for p in range(len(points)):
        count += squared_distance(points[p], centre) < radius2
    return count


def summary(
    metrics: EpisodeMetrics,
    outcome: FlockOutcome,
    events: Iterable[Event],
    warnings: dict[str, int],
) -> dict:
    """The run's summary.json content."""
    events = list(events)
    goals = outcome.temporary_goal_origins
    return {
        "scenario": metrics.scenario.name,
        "seed": metrics.seed,
        "finish_time_s": round(metrics.time_s, 6),
        "reached_goal": metrics.reached_goal,
        "robots_used": metrics.robots_used,
        "particles_total": metrics.scenario.particles_total,
        "particles_collected": int(metrics.ever_collected.sum()),
        "particles_caged_at_end": int(outcome.caged),
        "particles_delivered": metrics.delivered,
        "delivered_share": round(metrics.delivered / max(metrics.scenario.particles_total, 1), 6),
        "particles_unreachable": metrics.particles_unreachable,
        "gain": metrics.gain,
        "penalty": round(metrics.penalty, 6),
        "net_score": round(metrics.gain - metrics.penalty, 6),
        "temporary_goals": len(goals),
        "temporary_goal_positions": [[round(float(v), 4) for v in g] for g in goals],
        "path_length_m": round(metrics.path_length_m, 6),
        "exploit_switch_time_s": None
        if outcome.exploit_time is None
        else round(outcome.exploit_time, 6),
        "exploit_reason": outcome.exploit_reason or None,
        "actions": action_events(events),
        "stuck_events": sum(1 for event in events if event.kind == "stuck"),
        "spacing_ok_share": None
        if metrics.spacing_share is None
        else round(metrics.spacing_share, 6),
        "max_penetration_m": round(metrics.max_penetration_m, 6),
        "mujoco_warnings": warnings,
        "nonfinite": metrics.nonfinite,
    }


def action_events(events: Iterable[Event]) -> list[dict]:
    """The flock's Expansion, Deformation, Split and Merge events, in time order."""
    return [
        {"time_s": round(e.time_s, 6), "event": e.kind, **e.data}
        for e in events
        if e.kind in ACTION_KINDS
    ]
