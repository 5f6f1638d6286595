"""When the flock acts: the decision rules of Expansion (paper 4.1.1) and of Split
and Merge (4.3.2). The controller (socs_mj.control.controller) carries them out.

Expansion. Once the cage holds EXPAND_AT of C(n) and robots wait in the depot, the
flock weighs recruiting one or two of them:

* gain: the particles the larger arc could still take, C(n + k) - C(n), capped by
  the particles it can expect to find beyond the room it has left. The expectation
  is the known uncaged particles outside the goal, plus as many again per unit of
  unexplored area as it found per unit explored;
* cost: time. The recruits travel from the depot at full speed while the flock keeps
  herding; the flock recruits only when the time it has to spare before eq. 3's
  critical distance is reached exceeds their trip plus FILL_TIME to use the room.

It takes two robots when the expected particles exceed what one more robot adds,
one otherwise, and none when the gain is below MIN_EXTRA_PARTICLES. With no robot
left in the depot the flock cannot grow, and a full flock then exploits (the
supervisor's capacity condition, eq. 4).

Split. Two dense clusters (at least SPLIT_MIN_CLUSTER particles each) that lie apart
are visited faster by two half-flocks than by the whole flock in turn: the split
takes max(t_a, t_b) plus half the way between them to meet again, the whole flock
min(t_a, t_b) plus all of it (t: geodesic travel around known obstacles, so a
cluster behind an obstacle costs the detour). The flock splits when that saves at
least 1 - SPLIT_SAVING of the travel, the trip to both clusters and on to the goal
fits within the critical distance D_C (eq. 3), a half-flock's capacity C(n/2) holds
either cluster, and it cages few enough particles (SPLIT_MAX_LOAD of a half's
capacity) to share them without spilling. Merge: each sub-flock keeps its cluster
until it is done, then both head for the open point between them and become one
arc when they meet.
"""

from __future__ import annotations

import math

import numpy as np

from socs_mj.control.exploration import TemporaryGoal
from socs_mj.control.geometry.arc import MIN_FLOCK

EXPAND_AT = 0.7  # of C(n): load at which the flock weighs an expansion
MIN_EXTRA_PARTICLES = 2  # expected extra particles below which recruiting is not worth it
FILL_TIME = 30.0  # s the flock needs after the recruits arrive to use the room they add
DETOUR = 1.3  # travel over straight distance assumed for a recruit's trip
JOIN_DISTANCE = 0.3  # m from its slot at which a recruit joins the arc
RECRUIT_PATIENCE = 120.0  # s after which recruits still out go back to the depot

SPLIT_MIN_CLUSTER = 8  # particles: a cluster worth a sub-flock of its own
SPLIT_SAVING = 0.85  # split when it takes at most this share of the whole flock's travel
SPLIT_MAX_LOAD = 0.5  # of the smaller half's capacity: a heavier cage is not split
SPLIT_CANDIDATES = 4  # largest clusters weighed in pairs
MERGE_REACH = 1.6  # of the two radii's sum: centres this close merge
MERGE_PATIENCE = 90.0  # s of heading for each other after which sub-flocks merge anyway


# -------------------------------------------------------------- expansion
def plan_expansion(controller, robot_xy: np.ndarray) -> list[int]:
    """Robots to recruit from the depot now (module docstring); empty for none."""
    state = controller.state
    flock = state.formations[0]
    parked = parked_robots(controller)
    n = flock.size
    capacity = controller.capacity(n)
    if not parked or state.collected < EXPAND_AT * capacity:
        return []
    room = capacity - state.collected
    expected = expected_particles(controller) - room
    one_more = controller.capacity(n + 1) - capacity
    count = 2 if len(parked) >= 2 and expected > one_more else 1
    extra = min(controller.capacity(n + count) - capacity, expected)
    if extra < MIN_EXTRA_PARTICLES:
        return []
    distance = np.linalg.norm(robot_xy[parked] - flock.centre, axis=1)
    recruits = [parked[i] for i in np.argsort(distance, kind="stable")[:count]]
    trip = DETOUR * float(np.sort(distance)[count - 1]) / controller.scenario.robots.max_speed
    spare = (state.critical_distance - state.distance_to_goal) / controller._mean_speed()
    return recruits if spare > trip + FILL_TIME else []


def parked_robots(controller) -> list[int]:
    """Robots in the depot: neither in a formation nor on their way to one."""
    state = controller.state
    busy = set(state.members.tolist()) | set(state.recruits)
    return [i for i in range(controller.scenario.robots.count) if i not in busy]


def expected_particles(controller) -> float:
    """Particles the flock can still expect to collect: the known uncaged ones
    outside the goal, and the unexplored area at the density found so far."""
    memory, state = controller.memory, controller.state
    goal = controller.scenario.goal
    outside = np.linalg.norm(memory.position - controller.goal, axis=1) > goal.radius
    known = memory.known & outside
    explored = float(controller.map.explored.mean())
    found = int(known.sum())
    unseen = found * (1.0 - explored) / max(explored, 0.05)
    return float((known & ~state.caged).sum()) + unseen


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


# ---------------------------------------------------------- split / merge
def plan_split(controller, time_s: float) -> tuple[TemporaryGoal, TemporaryGoal] | None:
    """The two cluster goals to split toward now (module docstring), or None."""
    state = controller.state
    flock = state.formations[0]
    n = len(flock.members)
    if state.recruits or not flock.settled or flock.deformed or n < 2 * MIN_FLOCK:
        return None
    if state.collected > SPLIT_MAX_LOAD * controller.capacity(n // 2):
        return None
    clusters = _split_candidates(controller, flock, time_s)
    if len(clusters) < 2:
        return None
    best = _best_pair(controller, flock, clusters, n)
    if best is None:
        return None
    return tuple(
        TemporaryGoal(c.centre.copy(), "cluster", c.members, time_s, c.count) for c in best
    )


def _split_candidates(controller, flock, time_s: float) -> list:
    explorer = controller.explorer
    if not getattr(explorer, "splits", False):  # e.g. the offline tour: no splitting
        return []
    view = controller.explorer_view(flock)
    clusters = [c for c in explorer.open_clusters(view, time_s) if c.count >= SPLIT_MIN_CLUSTER]
    clusters.sort(key=lambda c: -c.count)
    return clusters[:SPLIT_CANDIDATES]


def _best_pair(controller, flock, clusters, n: int):
    """The pair of clusters a split saves most on, if it saves enough."""
    nav = controller.navigator
    half = controller._nominal_radius(n // 2)
    inflation = controller.clearance_for(half)
    centres = np.array([nav.open_point(c.centre, inflation) for c in clusters])
    start = nav.travel(flock.centre, centres, inflation)
    apart = controller._nominal_radius(n) * 2
    onward = np.linalg.norm(centres - controller.goal, axis=1)
    half_capacity = controller.capacity(n // 2)
    critical = controller.state.critical_distance
    best, best_share = None, SPLIT_SAVING
    for i in range(len(clusters)):
        between = nav.travel(centres[i], centres, inflation)
        for j in range(i + 1, len(clusters)):
            t_a, t_b, t_ab = start[i], start[j], between[j]
            if not np.isfinite([t_a, t_b, t_ab]).all() or t_ab < apart:
                continue
            if max(t_a, t_b) + t_ab + min(onward[i], onward[j]) > critical:
                continue  # no time left to take both clusters home
            if max(clusters[i].count, clusters[j].count) > half_capacity:
                continue  # a half-flock too small to cage its cluster
            share = (max(t_a, t_b) + 0.5 * t_ab) / (min(t_a, t_b) + t_ab)
            if share <= best_share:
                best, best_share = (clusters[i], clusters[j]), share
    return best


def split_members(flock, robot_xy: np.ndarray, goal_a, goal_b):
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


def merge_point(controller, subs) -> np.ndarray:
    """Where sub-flocks meet: on their way to the final goal, with room for the whole arc.

    The open cell that minimises the later sub-flock's arrival plus the way on to the
    goal. Meeting halfway between them instead turns both arcs round, and a turning
    arc spills its load through the mouth. Chosen once per merge, then kept.
    """
    if controller.merge_target is not None:
        return controller.merge_target
    nav = controller.navigator
    n = sum(len(sub.members) for sub in subs)
    inflation = controller.clearance_for(controller._nominal_radius(n))
    cells = (np.indices(nav.shape).reshape(2, -1).T + 0.5) * nav.cell
    arrival = np.max([nav.travel(sub.centre, cells, inflation) for sub in subs], axis=0)
    onward = nav.travel(controller.goal, cells, inflation)
    cost = np.where(nav.blocked(inflation).ravel(), np.inf, arrival + onward)
    if not np.isfinite(cost).any():
        middle = np.mean([sub.centre for sub in subs], axis=0)
        controller.merge_target = nav.open_point(middle, inflation)
    else:
        controller.merge_target = cells[int(np.argmin(cost))]
    return controller.merge_target


def ready_to_merge(controller, time_s: float) -> bool:
    """Both sub-flocks done with their clusters and met, or heading to meet too long."""
    subs = controller.state.formations
    if not all(sub.merging for sub in subs):
        controller.merge_since = controller.merge_target = None
        return False
    if controller.merge_since is None:
        controller.merge_since = time_s
    a, b = subs
    close = np.linalg.norm(a.centre - b.centre) < MERGE_REACH * (a.radius + b.radius)
    return close or time_s - controller.merge_since > MERGE_PATIENCE


def merge_heading(centre: np.ndarray, controller) -> float:
    """The merged arc faces the final goal; it turns to its next goal from there."""
    offset = controller.goal - centre
    return math.atan2(offset[1], offset[0])
