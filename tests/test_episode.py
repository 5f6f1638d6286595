"""Whole episodes on the reference workspace, checked on their outcome."""

from __future__ import annotations

import statistics

import numpy as np
import pytest

from socs_mj.analysis.sweep import Run, execute
from socs_mj.config import load_scenario
from socs_mj.core import geometry
from socs_mj.env.rollout import run_episode
from socs_mj.env.task import environment


def distance_to_true_obstacles(scenario, points: np.ndarray) -> np.ndarray:
    """Distance from each point to the nearest obstacle or wall (0 inside an obstacle)."""
    sx, sy = scenario.arena.size[:2]
    walls = np.stack([points[:, 0], sx - points[:, 0], points[:, 1], sy - points[:, 1]], 1)
    best = np.abs(walls).min(axis=1)
    for obstacle in scenario.obstacles:
        signed = geometry.signed_distance_to_polygon(points, obstacle.polygon)
        best = np.minimum(best, np.maximum(signed, 0.0))
    return best


@pytest.fixture(scope="module")
def fig8_run():
    scenario = load_scenario("paper_fig8")
    env = environment(scenario, 0)
    step = env.reset()
    while not step.last():
        step = env.step()
    return scenario, env, env.task.summary(env.physics)


def test_fig8_reaches_the_goal_with_a_load(fig8_run):
    scenario, env, summary = fig8_run
    assert summary["reached_goal"]
    assert summary["finish_time_s"] < 2 * scenario.supervisor.t_max
    # Delivered is what lies in the goal disc at the end, counted here from the positions
    # (a property of every run, not one seed's count).
    offset = env.physics.particle_xy() - np.asarray(scenario.goal.center)
    inside = int(((offset * offset).sum(axis=1) < scenario.goal.radius**2).sum())
    assert summary["particles_delivered"] == inside > 0
    assert summary["particles_delivered"] <= summary["particles_total"] == 64
    assert summary["gain"] == 3 * summary["particles_delivered"]
    assert summary["net_score"] == pytest.approx(summary["gain"] - summary["penalty"])
    assert summary["robots_used"] == len(env.task.controller.state.members)
    assert summary["temporary_goals"] >= 1
    assert summary["exploit_switch_time_s"] is not None


def test_fig8_is_physically_clean(fig8_run):
    _, _, summary = fig8_run
    assert summary["mujoco_warnings"] == {}
    assert not summary["nonfinite"]
    assert summary["max_penetration_m"] <= 0.01


def test_fig8_maps_only_real_obstacles(fig8_run):
    scenario, env, _ = fig8_run
    shared = env.task.controller.map
    cells = shared.obstacle_points()
    assert len(cells) > 100  # it did sense the obstacles and walls
    # A mapped cell's centre lies within one cell (its diagonal) of a real surface.
    assert distance_to_true_obstacles(scenario, cells).max() <= shared.cell * np.sqrt(2)
    # Free cells come from rays that passed through them: none lies deep inside an obstacle.
    free = shared.cell_centres(*np.nonzero(shared.free))
    for obstacle in scenario.obstacles:
        depth = -geometry.signed_distance_to_polygon(free, obstacle.polygon)
        assert depth.max() <= shared.cell * np.sqrt(2)


@pytest.mark.parametrize("kind", ["crisp", "rules"])
def test_other_supervisors_finish_the_task(kind):
    summary = run_episode(load_scenario("paper_fig8", {"supervisor.kind": kind}), 0).summary
    assert summary["reached_goal"]
    assert summary["particles_delivered"] > 10
    assert summary["mujoco_warnings"] == {}


@pytest.mark.slow
def test_fig8_beats_the_paper_over_ten_seeds():
    """The paper's Figure 9 run delivered 37 of 64 particles for a net 105 points."""
    scenario = load_scenario("paper_fig8")
    runs = execute([Run(scenario, seed) for seed in range(10)], jobs=2)
    assert all(run["reached_goal"] for run in runs)
    assert statistics.median(run["particles_delivered"] for run in runs) >= 37
    assert statistics.median(run["net_score"] for run in runs) >= 105
    assert max(run["max_penetration_m"] for run in runs) <= 0.01
    assert all(run["mujoco_warnings"] == {} and not run["nonfinite"] for run in runs)
