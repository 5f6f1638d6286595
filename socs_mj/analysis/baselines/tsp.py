"""The offline TSP baseline of the paper's section 6 (Table 2).

Offline, the flock knows every obstacle and particle before it starts. The
particles' start positions are clustered into k sites (k-means; a site is the
centre of mass of its cluster, as in the paper). Geodesic distances between the
start, the sites and the goal are those the flock itself plans with
(socs_mj.control.navigation.grid, `Navigator.path_length`): straight where the segment clears
the obstacles inflated by the flock's half-width, else the 8-connected Dijkstra
travel cost around them, here on a map that holds every obstacle and the arena's
walls. Held-Karp then gives the exact shortest open path from the start
through every site to the goal.

The flock runs that tour in the simulator: `TspExplorer` plugs into the online
controller in place of the online Explorer, so its temporary goals are the sites in
tour order while the supervisor, T_max, capacity and motion stay those of the
online model. Its map and particle memory are filled with the ground truth first.

Sites visited, for both models alike: a site counts as visited when the flock's
centre passes within `visit_radius` (the nominal arc radius R_F of the flock that
leaves the depot) of the site at any time.
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass

import numpy as np
from sklearn.cluster import KMeans
from threadpoolctl import threadpool_limits

from socs_mj.config import Scenario
from socs_mj.control.exploration import Explorer
from socs_mj.control.geometry import ArcGeometry
from socs_mj.control.navigation.grid import GridNavigator
from socs_mj.control.perception import ParticleMemory, SharedMap
from socs_mj.control.planning import Planner
from socs_mj.control.state import TemporaryGoal
from socs_mj.core.geometry import signed_distance_to_polygon
from socs_mj.env.task import initial_particles

MAX_SITES = 18  # Held-Karp keeps 2^k * k path costs: 38 MB at 18 sites
SITES_STREAM = 6  # SeedSequence key of the k-means initialisation, beside the episode seed


@dataclass(frozen=True)
class Sites:
    """The particles' start positions clustered into sites."""

    centres: np.ndarray  # (k, 2) centre of mass of each site's particles
    labels: np.ndarray  # (M,) site of each particle


def offline_sites(scenario: Scenario, seed: int, k: int) -> Sites:
    """The k sites of an episode's initial particle layout (deterministic in the seed).

    k-means runs single-threaded so that its result cannot depend on how many
    threads the machine or a sweep's worker offers.
    """
    check_site_count(scenario, k)
    points = initial_particles(scenario, seed)[:, :2]
    state = int(np.random.SeedSequence([seed, SITES_STREAM]).generate_state(1)[0])
    with threadpool_limits(1):
        model = KMeans(n_clusters=k, n_init=10, random_state=state).fit(points)
    centres = np.array([points[model.labels_ == j].mean(axis=0) for j in range(k)])
    return Sites(centres, model.labels_.astype(int))


def check_site_count(scenario: Scenario, k: int) -> None:
    """Refuse (ValueError) a site count Held-Karp or the particles cannot serve."""
    if not 1 <= k <= MAX_SITES:
        raise ValueError(f"sites: {k} is not between 1 and {MAX_SITES}")
    if k > scenario.particles_total:
        raise ValueError(f"sites: {k} sites for only {scenario.particles_total} particles")
    if scenario.dims != 2:
        raise ValueError(f"sites: the TSP baseline is planar; {scenario.name} has dims = 3")


def visit_radius(scenario: Scenario) -> float:
    """R_F of the flock leaving the depot at its nominal spacing: a site's visit radius."""
    geometry, robots = ArcGeometry(scenario), scenario.robots
    n = robots.initial or geometry.initial_size(
        robots.count, scenario.supervisor.q_min, scenario.particles_total
    )
    return geometry.nominal_radius(n)


def sites_visited(centre_path: np.ndarray, sites: Sites, radius: float) -> int:
    """Sites the flock's centre passed within `radius` of at any time."""
    path = np.asarray(centre_path, dtype=float).reshape(-1, 2)
    if len(path) == 0:
        return 0
    gaps = np.linalg.norm(path[:, None, :] - sites.centres[None, :, :], axis=2)
    return int((gaps.min(axis=0) < radius).sum())


# ------------------------------------------------------------------ the tour
def shortest_open_path(dist: np.ndarray) -> tuple[list[int], float]:
    """Held-Karp: the shortest path from city 0 through every city to the last one.

    `dist` is an (n + 2, n + 2) matrix (asymmetric allowed): city 0 is the start,
    city n + 1 the goal, 1..n the sites. Returns the sites in visiting order
    (numbered 0..n-1) and the path's length. Time O(2^n n^2), memory O(2^n n).
    """
    dist = np.asarray(dist, dtype=float)
    n = len(dist) - 2
    if n <= 0:
        return [], float(dist[0, -1])
    step = dist[1:-1, 1:-1]
    full = 1 << n
    cost = np.full((full, n), np.inf)
    parent = np.zeros((full, n), dtype=np.int64)
    cost[1 << np.arange(n), np.arange(n)] = dist[0, 1:-1]
    masks = np.arange(full)
    sizes = np.array([bin(m).count("1") for m in range(full)])
    for size in range(2, n + 1):
        layer = masks[sizes == size]
        for j in range(n):
            ends = layer[(layer >> j) & 1 == 1]
            options = cost[ends ^ (1 << j)] + step[:, j]
            best = options.argmin(axis=1)
            cost[ends, j] = options[np.arange(len(ends)), best]
            parent[ends, j] = best
    totals = cost[full - 1] + dist[1:-1, -1]
    last = int(np.argmin(totals))
    order, mask = [last], full - 1
    while len(order) < n:
        previous = int(parent[mask, order[-1]])
        mask ^= 1 << order[-1]
        order.append(previous)
    return order[::-1], float(totals[last])


def brute_force_open_path(dist: np.ndarray) -> tuple[list[int], float]:
    """Every visiting order tried: the reference Held-Karp is tested against."""
    dist = np.asarray(dist, dtype=float)
    n = len(dist) - 2
    best, best_order = math.inf, []
    for order in itertools.permutations(range(1, n + 1)):
        stops = (0, *order, n + 1)
        length = float(sum(dist[a, b] for a, b in itertools.pairwise(stops)))
        if length < best:
            best, best_order = length, [city - 1 for city in order]
    return best_order, best


def known_map(scenario: Scenario, shared_map: SharedMap | None = None) -> SharedMap:
    """A map holding every obstacle and the arena's walls, as if all were sensed."""
    grid = shared_map or SharedMap(scenario.arena.size, scenario.robots.sensors.obstacle_range)
    ix, iy = np.indices(grid.shape)
    centres = grid.cell_centres(ix, iy)
    touched = 0.5 * math.sqrt(2.0) * grid.cell  # a cell the polygon reaches into
    for obstacle in scenario.obstacles:
        grid.obstacle |= signed_distance_to_polygon(centres, obstacle.polygon) < touched
    grid.obstacle[[0, -1], :] = True
    grid.obstacle[:, [0, -1]] = True
    grid.version += 1
    return grid


def city_distances(navigator: GridNavigator, cities: np.ndarray, inflation: float) -> np.ndarray:
    """Geodesic travel cost between every pair of cities.

    Straight-line where the flock's centre can go straight, else around the
    obstacles on the grid (one wavefront per city, row by row).
    """
    return np.array([[navigator.path_length(a, b, inflation) for b in cities] for a in cities])


@dataclass(frozen=True)
class Tour:
    order: list[int]  # site indices in visiting order
    length_m: float  # planned geodesic length, start to goal


def plan_tour(scenario: Scenario, sites: Sites, start: np.ndarray, inflation: float) -> Tour:
    """The exact shortest open tour start -> every site -> goal, around known obstacles."""
    navigator = GridNavigator(known_map(scenario))
    goal = np.asarray(scenario.goal.center[:2], dtype=float)
    cities = np.vstack([start, sites.centres, goal])
    cities = np.array([navigator.open_point(city, inflation) for city in cities])
    dist = city_distances(navigator, cities, inflation)
    # A site the flock cannot get to (or back from) is left out of the tour.
    reachable = np.flatnonzero(np.isfinite(dist[0, 1:-1]) & np.isfinite(dist[1:-1, -1]))
    keep = np.concatenate([[0], reachable + 1, [len(cities) - 1]])
    order, length = shortest_open_path(dist[np.ix_(keep, keep)])
    return Tour([int(reachable[i]) for i in order], length)


# ----------------------------------------------------------- in the simulator
class TspExplorer(Explorer):
    """Temporary goals that are the offline tour's sites, in order.

    The tour is planned at the first update, from where the formed flock stands and
    with the clearance it needs then. A site is done as an online cluster goal is:
    reached, emptied, given up on after the same patience, or next to the final goal;
    when the last is done, None sends the flock to Exploitation. The flock does not
    split: sub-flocks sent after clusters would leave the tour.
    """

    splits = False
    sites: Sites
    tour: Tour | None = None  # planned at the first update
    pending: list[int]  # sites of the tour still to visit

    def know_everything(self, sites: Sites, start_xy: np.ndarray) -> None:
        """The offline flock's knowledge: the sites, every obstacle and every particle."""
        self.sites = sites
        known_map(self.scenario, self.planner.map)
        self.memory.position[:] = start_xy[:, :2]
        self.memory.known[:] = True
        self.pending = []

    def update(self, state, time_s: float, inflation: float, capacity: int) -> TemporaryGoal | None:
        """The current site while it lasts, else the next one in tour order; None: done."""
        if self.tour is None:
            self.tour = plan_tour(self.scenario, self.sites, state.centre, inflation)
            self.pending = list(self.tour.order)
        current = state.temporary_goal
        if current is not None and self.keep(current, state, time_s, inflation):
            return current
        while self.pending:
            site = self.pending.pop(0)
            members = np.flatnonzero(self.sites.labels == site)
            goal = TemporaryGoal(
                self.sites.centres[site].copy(), "cluster", members, time_s, len(members)
            )
            if self.keep(goal, state, time_s, inflation):
                return goal
        return None


def tsp_explorer_factory(scenario: Scenario, seed: int, k: int):
    """An explorer factory (control.controller.FlockController) running the offline tour."""
    return functools.partial(
        _tour_explorer,
        sites=offline_sites(scenario, seed, k),
        start_xy=initial_particles(scenario, seed),
    )


def _tour_explorer(scenario, rng, planner: Planner, memory: ParticleMemory, sites, start_xy):
    explorer = TspExplorer(scenario, rng, planner, memory)
    explorer.know_everything(sites, start_xy)
    return explorer
