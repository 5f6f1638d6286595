"""Temporary goals: which cluster, which unexplored cell, and when a goal is done."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from socs_mj.config import load_scenario
from socs_mj.control.exploration import Explorer, report_wall_clusters
from socs_mj.control.geometry import ArcGeometry
from socs_mj.control.navigation.grid import GridNavigator
from socs_mj.control.perception import ParticleMemory, SharedMap
from socs_mj.control.planning import Planner
from socs_mj.core.events import EventLog

START = np.array([4.0, 4.0])


def make_explorer(positions: np.ndarray):
    scenario = load_scenario("paper_fig8")
    shared = SharedMap(scenario.arena.size, 3.0)
    memory = ParticleMemory(len(positions), 2.0)
    memory.position[:] = positions
    memory.known[:] = True
    planner = Planner(GridNavigator(shared), ArcGeometry(scenario), scenario)
    explorer = Explorer(scenario, np.random.default_rng(0), planner, memory)
    state = SimpleNamespace(
        centre=START.copy(),
        radius=1.0,
        collected=0,
        caged=np.zeros(len(positions), bool),
        critical_distance=100.0,
        temporary_goal=None,
    )
    return explorer, state


def group(centre, count):
    return np.asarray(centre) + 0.1 * np.arange(count)[:, None] * np.array([1.0, 0.0])


def test_a_near_cluster_beats_a_bigger_one_across_the_map():
    # 4 particles 2 m away are worth 3*4/1.5 = 8; 10 particles 14 m away 3*10/4.5 = 6.7.
    explorer, state = make_explorer(np.concatenate([group((6, 4), 4), group((18, 4), 10)]))
    goal = explorer.update(state, 0.0, 1.0, capacity=50)
    assert goal.kind == "cluster" and goal.count == 4
    np.testing.assert_allclose(goal.position, (6.15, 4.0))


def test_the_room_left_caps_a_clusters_gain():
    # Room for 50: 10 particles 5 m away (3*10/2.4 = 12.7) beat 4 at 2 m (3*4/1.5 = 7.8).
    # Room for 4: both are worth 4 particles at most, and the nearer wins (7.8 against 5.1).
    positions = np.concatenate([group((6, 4), 4), group((9, 4), 10)])
    explorer, state = make_explorer(positions)
    assert explorer.update(state, 0.0, 1.0, capacity=50).count == 10
    explorer, state = make_explorer(positions)
    assert explorer.update(state, 0.0, 1.0, capacity=4).count == 4


def test_a_lone_far_particle_is_left_for_exploring():
    explorer, state = make_explorer(group((16, 16), 1))
    goal = explorer.update(state, 0.0, 1.0, capacity=50)
    assert goal.kind == "random"
    shared = explorer.planner.map
    assert not shared.explored[shared.cells_of(goal.position[None])].any()


def test_clusters_the_flock_could_not_visit_in_time_are_skipped():
    explorer, state = make_explorer(group((6, 4), 6))
    state.critical_distance = 5.0  # 2 m there, then ~15 m to the goal: too far
    assert explorer.update(state, 0.0, 1.0, capacity=50).kind == "random"


@pytest.mark.parametrize("elapsed", [61.0])
def test_a_goal_is_given_up_after_its_patience(elapsed):
    explorer, state = make_explorer(group((12, 4), 5))
    first = explorer.update(state, 0.0, 1.0, capacity=50)
    state.temporary_goal = first
    assert explorer.update(state, 10.0, 1.0, capacity=50) is first
    later = explorer.update(state, elapsed, 1.0, capacity=50)
    assert later is not first
    assert (explorer.ignored_until[first.members] > elapsed).all()


def test_a_random_goal_gives_way_to_a_cluster_sensed_on_the_way():
    explorer, state = make_explorer(group((6, 4), 4))
    explorer.memory.known[:] = False
    state.temporary_goal = explorer.update(state, 0.0, 1.0, capacity=50)
    assert state.temporary_goal.kind == "random"
    assert explorer.update(state, 1.0, 1.0, capacity=50) is state.temporary_goal
    explorer.memory.known[:] = True  # sensed on the way: worth 3*4/1.5 = 8
    goal = explorer.update(state, 2.0, 1.0, capacity=50)
    assert goal.kind == "cluster" and goal.count == 4 and goal.chosen_at == 2.0


def explorer_by_a_wall():
    """Five particles 0.4 m from a mapped wall at x = 10, beyond the least clearance
    (1 m) the flock's centre keeps from it."""
    explorer, state = make_explorer(np.column_stack([np.full(5, 9.6), 4.0 + 0.1 * np.arange(5)]))
    shared = explorer.planner.map
    ix, iy = int(10.0 / shared.cell), int(20.0 / shared.cell)
    shared.obstacle[ix : ix + 5, :iy] = True
    shared.version += 1
    explorer.planner.least = 1.0
    return explorer, state


def test_a_cluster_pressed_against_a_wall_is_a_goal():
    # Its own cell is inside the hard margin, so its travel was inf: it never had a value.
    explorer, state = explorer_by_a_wall()
    goal = explorer.update(state, 0.0, 1.5, capacity=50)
    assert goal.kind == "cluster" and goal.count == 5
    stand = explorer.stand_point(goal.position)
    assert 8.8 < stand[0] < 9.1  # as near the wall as the least clearance lets it


def test_a_wall_cluster_left_uncaged_at_its_stand_point_is_swept_then_given_up_for_good():
    explorer, state = explorer_by_a_wall()
    goal = state.temporary_goal = explorer.update(state, 0.0, 1.5, capacity=50)
    state.centre = explorer.stand_point(goal.position)
    assert explorer.update(state, 5.0, 1.5, capacity=50) is goal  # swept (control.walls)
    np.testing.assert_allclose(goal.sweep.normal, [-1.0, 0.0], atol=0.05)  # off the wall
    goal.sweep.phase = "done"  # and it left them all uncaged
    assert explorer.update(state, 30.0, 1.5, capacity=50) is not goal
    assert np.isinf(explorer.ignored_until[goal.members]).all()
    events = EventLog()
    report_wall_clusters(explorer, events, 30.0)
    sweep, event = list(events)
    assert sweep.kind == "wall_sweep" and sweep.data["particles"] == 5
    assert event.kind == "given_up" and event.data["particles"] == 5
    assert event.data["reason"] == "formation_cannot_fit"
    np.testing.assert_allclose([event.data["x"], event.data["y"]], goal.position)
    assert explorer.given_up == [] and explorer.swept == []


def test_a_wall_cluster_is_swept_from_a_radius_off_its_stand_point():
    """Its particles flee the arc along the wall, and its stand point goes with them:
    swept only from the stand point, the cluster was chased along the wall into a
    corner (benchmarks/wall_capture.py's `wall` cluster, seed 0: 2 of 20 delivered)."""
    explorer, state = explorer_by_a_wall()
    goal = state.temporary_goal = explorer.update(state, 0.0, 1.5, capacity=50)
    stand = explorer.stand_point(goal.position)
    state.centre = stand - np.array([1.5, 0.0])  # 1.5 radii off: not yet
    assert explorer.update(state, 5.0, 1.5, capacity=50) is goal and goal.sweep is None
    state.centre = stand - np.array([0.8, 0.0])  # not at the stand point (0.5 radii)
    assert explorer.update(state, 6.0, 1.5, capacity=50) is goal
    assert goal.sweep is not None and goal.sweep.phase == "close"


def test_a_cluster_a_fifth_of_a_radius_past_its_stand_point_is_a_wall_cluster():
    """0.3 radii beyond where the centre may stand, an arc moving along the wall has
    the cluster level with its flank, not in its mouth, and drives it ahead."""
    explorer, state = explorer_by_a_wall()
    explorer.memory.position[:, 0] = 9.3
    goal = state.temporary_goal = explorer.update(state, 0.0, 1.5, capacity=50)
    state.centre = explorer.stand_point(goal.position)
    assert 0.2 < np.linalg.norm(goal.position - state.centre) < 0.5
    assert explorer.update(state, 5.0, 1.5, capacity=50) is goal
    assert goal.sweep is not None


def test_a_loaded_flock_gives_a_wall_cluster_up_instead_of_sweeping_it():
    """Mouth turned to the wall and widened, a sweep lets a load out (generated
    `large-3` lost all 86 particles it carried)."""
    explorer, state = explorer_by_a_wall()
    goal = state.temporary_goal = explorer.update(state, 0.0, 1.5, capacity=50)
    state.centre = explorer.stand_point(goal.position)
    state.collected = 12
    assert explorer.update(state, 5.0, 1.5, capacity=50) is not goal
    assert goal.sweep is None
    assert np.isinf(explorer.ignored_until[goal.members]).all()


def test_a_cluster_the_flock_stands_on_is_let_be_only_for_a_while():
    explorer, state = make_explorer(group((6, 4), 4))
    goal = state.temporary_goal = explorer.update(state, 0.0, 1.0, capacity=50)
    state.centre = goal.position.copy()
    explorer.update(state, 5.0, 1.0, capacity=50)
    assert (explorer.ignored_until[goal.members] == 5.0 + 60.0).all()
    assert explorer.given_up == []
