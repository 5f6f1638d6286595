"""A cluster pressed against a wall is swept off it (control.walls), not given up."""

from __future__ import annotations

import numpy as np

from socs_mj.config import parse_scenario
from socs_mj.control.state import TemporaryGoal
from socs_mj.control.walls import SQUARE, start_sweep
from socs_mj.env.rollout import run_episode
from socs_mj.env.task import environment

# One cluster 0.3 m off the north wall, out of reach of any stand point of the arc's
# centre; nine robots set out (an arc of the size the `walls` workspaces form),
# every controller key at its default.
AGAINST_THE_WALL = """
name = "a_cluster_against_the_wall"
[arena]
size = [12.0, 12.0]
[robots]
count = 10
initial = 9
[depot]
center = [10.5, 1.2]
size = [2.5, 1.8]
[goal]
center = [2.0, 2.0]
radius = 1.5
[supervisor]
t_max = 300.0
[[particles.clusters]]
center = [6.0, 11.7]
count = 10
spread = 0.6
"""


def test_a_cluster_against_a_wall_is_caged_off_it():
    """Valued and reached from its stand point alone, the cluster was given up twice
    and 2 of its 10 particles delivered."""
    result = run_episode(parse_scenario(AGAINST_THE_WALL), seed=0)
    assert result.summary["particles_delivered"] >= 5
    assert "wall_sweep" in [event.kind for event in result.metrics.events]


def test_a_sweep_heads_square_to_the_wall_it_finds_on_the_map():
    """The sweep's normal comes from the mapped wall, not from where the flock stood."""
    env = environment(parse_scenario(AGAINST_THE_WALL), seed=0)
    env.reset()
    shared = env.task.controller.map
    shared.obstacle[:, -1] = True  # the north wall, as the rangefinders map it
    goal = TemporaryGoal(np.array([6.0, 11.6]), "cluster", np.arange(10), 0.0, 10)
    assert start_sweep(goal, shared, np.array([7.0, 10.0]), 0.0)
    np.testing.assert_allclose(goal.sweep.normal, [0.0, -1.0], atol=0.05)
    assert not start_sweep(goal, shared, np.array([7.0, 10.0]), 1.0)  # once per goal


def test_no_sweep_without_a_wall_or_from_beyond_it():
    """Only a wall between the cluster and no flock: beyond it the flock sees the
    cluster from the wrong side."""
    env = environment(parse_scenario(AGAINST_THE_WALL), seed=0)
    env.reset()
    shared = env.task.controller.map
    shared.obstacle[:] = False
    goal = TemporaryGoal(np.array([6.0, 6.0]), "cluster", np.arange(10), 0.0, 10)
    assert not start_sweep(goal, shared, np.array([6.0, 4.0]), 0.0)
    shared.obstacle[:, int(6.5 / shared.cell)] = True  # a wall on the flock's side
    assert not start_sweep(goal, shared, np.array([6.0, 7.5]), 0.0)


def test_a_closing_arc_turns_its_mouth_square_to_the_wall_though_it_drifts_sideways():
    """The sweep closes in only till, facing the wall, its tips reach it; an arc turned
    along its motion, which drifts sideways onto a cluster off to one side, never
    faced it, closed in till its patience ran out, and never backed off."""
    env = environment(parse_scenario(AGAINST_THE_WALL), seed=0)
    env.reset()
    controller = env.task.controller
    shape, geometry = controller.shape, controller.geometry
    flock = geometry.new_formation(np.array([4.0, 9.0]), np.array([1.0, 0.0]), 1.0, np.arange(9))
    goal = TemporaryGoal(np.array([6.5, 11.7]), "cluster", np.arange(10), 0.0, 10)
    flock.temporary_goal = goal
    controller.map.obstacle[:, -1] = True  # the north wall, as the rangefinders map it
    assert start_sweep(goal, controller.map, flock.centre, 0.0)
    for _ in range(45):  # 9 s at 5 Hz: the turn to the wall takes about 8 s
        flock.slots = geometry.slots(flock)
        shape.advance(flock, shape.velocity(flock, 0.0, False), False, 0, 0, 0.0)
    assert goal.sweep.phase == "close"  # not at the wall yet: 2 m off it
    facing = np.array([np.cos(flock.heading), np.sin(flock.heading)]) @ -goal.sweep.normal
    assert facing > SQUARE
    assert flock.centre[0] > 4.5  # it drifted toward the cluster all the same
