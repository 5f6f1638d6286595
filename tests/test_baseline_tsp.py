"""The offline TSP baseline: exact tours, geodesic distances, sites, and its episode."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scenarios import tiny

from socs_mj.analysis.baselines import tsp
from socs_mj.config import load_scenario, parse_scenario
from socs_mj.control.navigation.grid import GridNavigator as Navigator
from socs_mj.env.rollout import run_episode
from socs_mj.env.task import initial_particles

WALL = ((0.0, 3.8), (2.4, 3.8), (2.4, 4.2), (0.0, 4.2))
POINTS = [(1.5, 1.5), (1.8, 1.6), (1.5, 6.5), (1.7, 6.3), (6.5, 6.5), (6.3, 6.7)]


def walled(t_max: float = 120.0):
    """Three pairs of static particles; a wall from the left edge cuts the two on the left."""
    text = tiny(
        "tiny_tsp", 0, POINTS, t_min=40.0, t_max=t_max, q_min=1, goal=(4.0, 4.0),
        goal_radius=0.7, obstacles=[WALL],
    )  # fmt: skip
    return parse_scenario(text, "tiny_tsp.toml")


def path_length(dist, order) -> float:
    stops = [0, *[site + 1 for site in order], len(dist) - 1]
    return float(sum(dist[a, b] for a, b in itertools.pairwise(stops)))


def random_cities(rng, n: int, symmetric: bool) -> np.ndarray:
    if symmetric:
        points = rng.uniform(0, 10, size=(n + 2, 2))
        return np.linalg.norm(points[:, None] - points[None], axis=2)
    dist = rng.uniform(1, 10, size=(n + 2, n + 2))
    np.fill_diagonal(dist, 0.0)
    return dist


@pytest.mark.parametrize("n", range(8))
@pytest.mark.parametrize("symmetric", [True, False])
def test_held_karp_agrees_with_brute_force(n, symmetric):
    rng = np.random.default_rng(100 * n + symmetric)
    for _ in range(5):
        dist = random_cities(rng, n, symmetric)
        order, length = tsp.shortest_open_path(dist)
        best_order, best = tsp.brute_force_open_path(dist)
        assert sorted(order) == list(range(n))
        assert length == pytest.approx(best, rel=1e-12)
        assert path_length(dist, order) == pytest.approx(length, rel=1e-12)
        assert path_length(dist, best_order) == pytest.approx(best, rel=1e-12)


def test_held_karp_with_ties_and_integer_distances():
    rng = np.random.default_rng(7)
    for _ in range(10):
        dist = rng.integers(1, 4, size=(8, 8)).astype(float)
        order, length = tsp.shortest_open_path(dist)
        assert length == tsp.brute_force_open_path(dist)[1]
        assert path_length(dist, order) == length


def test_held_karp_on_16_sites_beats_every_order_it_is_shown():
    rng = np.random.default_rng(16)
    dist = random_cities(rng, 16, symmetric=True)
    order, length = tsp.shortest_open_path(dist)
    assert sorted(order) == list(range(16))
    assert path_length(dist, order) == pytest.approx(length)
    tries = [rng.permutation(16) for _ in range(2000)] + [np.arange(16)]
    assert all(length <= path_length(dist, list(p)) + 1e-9 for p in tries)


def test_sites_on_a_line_are_visited_in_order():
    xs = np.array([0.0, 5.0, 3.0, 1.0, 4.0, 2.0, 6.0])  # start 0, goal 6, sites shuffled
    dist = np.abs(xs[:, None] - xs[None])
    order, length = tsp.shortest_open_path(dist)
    assert [xs[site + 1] for site in order] == [1.0, 2.0, 3.0, 4.0, 5.0]
    assert length == 6.0


def test_the_known_map_holds_every_obstacle_and_the_walls():
    scenario = walled()
    grid = tsp.known_map(scenario)
    cell = grid.cell
    assert grid.obstacle[int(1.0 / cell), int(4.0 / cell)]  # inside the wall
    assert not grid.obstacle[int(1.0 / cell), int(5.0 / cell)]
    assert grid.obstacle[0].all() and grid.obstacle[:, -1].all()


def test_distances_go_around_obstacles():
    scenario = walled()
    navigator = Navigator(tsp.known_map(scenario))
    below, above = np.array([1.5, 2.5]), np.array([1.5, 5.5])
    dist = tsp.city_distances(navigator, np.array([below, above]), inflation=0.6)
    straight = float(np.linalg.norm(above - below))
    assert dist[0, 1] > straight + 1.0  # round the end of the wall, not through it
    assert dist[0, 1] == pytest.approx(dist[1, 0], rel=0.05)
    assert np.diag(dist).tolist() == [0.0, 0.0]


def test_distances_in_the_open_are_straight_lines():
    scenario = walled()
    navigator = Navigator(tsp.known_map(scenario))
    cities = np.array([[4.0, 1.5], [6.5, 3.0], [5.5, 6.5]])
    dist = tsp.city_distances(navigator, cities, inflation=0.6)
    np.testing.assert_allclose(dist, np.linalg.norm(cities[:, None] - cities[None], axis=2))


def test_sites_are_the_centres_of_mass_of_their_particles():
    scenario = walled()
    sites = tsp.offline_sites(scenario, 0, 3)
    points = initial_particles(scenario, 0)
    for j, centre in enumerate(sites.centres):
        np.testing.assert_allclose(centre, points[sites.labels == j].mean(axis=0))
    pairs = {frozenset(np.flatnonzero(sites.labels == j)) for j in range(3)}
    assert pairs == {frozenset({0, 1}), frozenset({2, 3}), frozenset({4, 5})}


def test_sites_depend_on_the_seed_only():
    from socs_mj.config import load_scenario

    scenario = load_scenario("paper_fig8")
    a, b = tsp.offline_sites(scenario, 3, 6), tsp.offline_sites(scenario, 3, 6)
    np.testing.assert_array_equal(a.centres, b.centres)
    assert not np.allclose(a.centres, tsp.offline_sites(scenario, 4, 6).centres)


@pytest.mark.parametrize("k", [0, 7, tsp.MAX_SITES + 1])
def test_impossible_site_counts_are_refused(k):
    with pytest.raises(ValueError, match="sites"):
        tsp.offline_sites(walled(), 0, k)


def test_sites_visited_counts_the_sites_the_centre_came_near():
    sites = tsp.Sites(np.array([[0.0, 0.0], [5.0, 0.0], [9.0, 9.0]]), np.zeros(0, dtype=int))
    path = np.array([[0.3, 0.0], [2.0, 0.0], [4.0, 0.0]])
    assert tsp.sites_visited(path, sites, radius=0.5) == 1
    assert tsp.sites_visited(path, sites, radius=1.5) == 2
    assert tsp.sites_visited(np.zeros((0, 2)), sites, radius=1.5) == 0


def test_the_offline_flock_knows_every_obstacle_and_particle_from_the_start():
    from socs_mj.control.controller import FlockController

    scenario = walled()
    factory = tsp.tsp_explorer_factory(scenario, 0, 3)
    controller = FlockController(scenario, np.random.default_rng(0), explorer_factory=factory)
    np.testing.assert_array_equal(controller.map.obstacle, tsp.known_map(scenario).obstacle)
    assert controller.memory.known.all()
    np.testing.assert_array_equal(controller.memory.position, initial_particles(scenario, 0))
    online = FlockController(scenario, np.random.default_rng(0))
    assert not online.map.obstacle.any() and not online.memory.known.any()


def test_the_flock_runs_the_tour_in_order():
    scenario = walled()
    sites = tsp.offline_sites(scenario, 0, 3)
    result = run_episode(scenario, 0, explorer_factory=tsp.tsp_explorer_factory(scenario, 0, 3))
    goals = np.array(result.summary["temporary_goal_positions"])
    tour = tsp.plan_tour(scenario, sites, result.centre_path[0], inflation=0.8)
    assert len(goals) == 3
    np.testing.assert_allclose(goals, np.round(sites.centres[tour.order], 4))
    assert result.summary["exploit_reason"] is not None
    visited = tsp.sites_visited(result.centre_path, sites, tsp.visit_radius(scenario))
    assert visited >= 2
    again = run_episode(scenario, 0, explorer_factory=tsp.tsp_explorer_factory(scenario, 0, 3))
    assert again.summary == result.summary


def test_the_offline_flock_keeps_to_its_tour_instead_of_splitting():
    scenario = load_scenario("split_merge")  # made for the online flock to split
    factory = tsp.tsp_explorer_factory(scenario, 0, 2)
    summary = run_episode(scenario, 0, explorer_factory=factory).summary
    assert not [event for event in summary["actions"] if event["event"] == "split"]
    assert summary["temporary_goals"] == 2


@pytest.mark.slow
@pytest.mark.parametrize(("name", "sites", "paper"), [
    ("table2_11", 11, 28), ("table2_10", 10, 31), ("table2_7", 7, 26),
])  # fmt: skip
def test_table2_online_medians_reach_the_papers(name, sites, paper):
    """The paper's online model collected 28 of 63, 31 of 60 and 26 of 61 (Table 2)."""
    from statistics import median

    from socs_mj.analysis.compare import comparison_runs
    from socs_mj.analysis.sweep import execute
    from socs_mj.config import load_scenario

    scenario = load_scenario(name)
    assert (scenario.particles_total, len(scenario.particles.clusters)) == (
        {11: 63, 10: 60, 7: 61}[sites],
        sites,
    )
    rows = execute(comparison_runs([scenario], [sites], range(10)), jobs=2)
    online = [row for row in rows if row["model"] == "online"]
    tsp_rows = [row for row in rows if row["model"] == "tsp"]
    assert median(row["particles_collected"] for row in online) >= paper
    assert all(row["mujoco_warnings"] == {} and not row["nonfinite"] for row in rows)
    assert all(1 <= row["sites_visited"] <= sites for row in tsp_rows)
