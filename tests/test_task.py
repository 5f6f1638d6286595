"""The dm_control task: load(), observations and specs, overrides, rewards and episode ends."""

from __future__ import annotations

import collections
import dataclasses

import dm_env
import numpy as np
import pytest
from absl.testing import absltest
from dm_control.rl import control
from dm_env import test_utils
from scenarios import tiny as tiny_toml

import socs_mj
from socs_mj.config import Obstacle, ScenarioError, parse_scenario
from socs_mj.control.geometry import ArcGeometry
from socs_mj.env.task import environment

OBSERVATION_KEYS = [
    "robot_position",
    "robot_velocity",
    "in_flock",
    "ranges",
    "collected",
    "distance_to_goal",
    "critical_distance",
    "fd",
    "behaviour",
    "time",
]

# 8 x 8 m, 3 robots, static particles just in front of the depot (one already in the goal).
TINY_POINTS = [(5.6, 2.4), (5.3, 2.6), (4.0, 5.0)]

# The same arena with the goal inside a closed ring of four bars: it cannot be reached.
# The loader refuses such a file (socs_mj.config.reach), so the ring is added after it.
WALLED = tiny_toml(
    "walled", 1, [(5.6, 2.4)], t_min=2.0, t_max=10.0, q_min=1, goal=(4.0, 5.5), goal_radius=0.8
)
RING = [
    [(2.8, 4.3), (5.2, 4.3), (5.2, 4.5), (2.8, 4.5)],
    [(2.8, 6.5), (5.2, 6.5), (5.2, 6.7), (2.8, 6.7)],
    [(2.8, 4.3), (3.0, 4.3), (3.0, 6.7), (2.8, 6.7)],
    [(5.0, 4.3), (5.2, 4.3), (5.2, 6.7), (5.0, 6.7)],
]


def walled():
    """The walled arena as the loader would build it if it let the ring through."""
    scenario = parse_scenario(WALLED, source="walled.toml")
    ring = tuple(Obstacle(polygon=tuple(bar)) for bar in RING)
    return dataclasses.replace(scenario, obstacles=ring)


def tiny(t_max: float = 10.0, t_min: float = 5.0):
    text = tiny_toml("tiny", 1, TINY_POINTS, t_min=t_min, t_max=t_max, q_min=2)
    return parse_scenario(text, source="tiny.toml")


def run_to_end(env) -> tuple[list[dm_env.TimeStep], float]:
    """Reset and step until the last step; the steps after the first and the summed reward."""
    step = env.reset()
    steps = []
    while not step.last():
        step = env.step()
        steps.append(step)
    return steps, sum(s.reward for s in steps)


@pytest.fixture(scope="module")
def fig8():
    return socs_mj.load("paper_fig8", seed=3)


def test_load_gives_a_dm_control_environment(fig8):
    assert isinstance(fig8, control.Environment)
    assert fig8.task.seed == 3
    first = fig8.reset()
    assert first.first()
    step = fig8.step()
    assert step.mid() and step.discount == 1.0
    assert np.isfinite(step.reward)
    assert fig8.physics.time() == pytest.approx(1.0 / fig8.task.scenario.sim.control_hz)


def test_observation_names_shapes_and_spec(fig8):
    fig8.reset()
    observation = fig8.step().observation
    assert isinstance(observation, collections.OrderedDict)
    assert list(observation) == OBSERVATION_KEYS
    n, k = 11, 16
    assert observation["robot_position"].shape == (n, 2)
    assert observation["robot_velocity"].shape == (n, 2)
    assert observation["in_flock"].shape == (n,)
    assert observation["ranges"].shape == (n, k)
    for key in OBSERVATION_KEYS[4:]:
        assert observation[key].shape == (), key
    np.testing.assert_array_equal(observation["robot_position"], fig8.physics.robot_xy())
    assert set(np.unique(observation["in_flock"])) <= {0.0, 1.0}
    scenario = fig8.task.scenario
    n0 = scenario.robots.initial or ArcGeometry(scenario).initial_size(
        n, scenario.supervisor.q_min, scenario.particles_total
    )
    assert observation["in_flock"].sum() == n0
    assert float(observation["time"]) == pytest.approx(fig8.physics.time())
    spec = fig8.observation_spec()
    assert list(spec) == OBSERVATION_KEYS
    for key, array_spec in spec.items():
        array_spec.validate(observation[key])
        assert array_spec.dtype == observation[key].dtype, key


def test_action_spec_is_empty_and_step_accepts_an_empty_action(fig8):
    spec = fig8.action_spec()
    assert spec.shape == (0,)
    fig8.reset()
    assert fig8.step(np.zeros(0)).mid()


def test_overrides_by_keyword_and_by_mapping():
    by_keyword = socs_mj.load("paper_fig8", supervisor__alpha=0.3)
    assert by_keyword.task.scenario.supervisor.alpha == 0.3
    by_mapping = socs_mj.load("paper_fig8", overrides={"supervisor.alpha": 0.3, "seed": 5})
    assert by_mapping.task.scenario.supervisor.alpha == 0.3
    assert by_mapping.task.seed == 5


@pytest.mark.parametrize(
    "kwargs",
    [
        {"supervisor__alpha": 3.0},
        {"overrides": {"supervisor.alpha": "high"}},
        {"overrides": {"flock.no_such_key": 1}},
        {"robots__count": 0},
    ],
)
def test_bad_override_raises_scenario_error(kwargs):
    with pytest.raises(ScenarioError):
        socs_mj.load("paper_fig8", **kwargs)


def test_episode_reaching_the_goal_returns_its_net_score():
    scenario = tiny(t_max=10.0)
    env = environment(scenario, seed=1)
    steps, total = run_to_end(env)
    summary = env.task.summary(env.physics)
    assert summary["reached_goal"] is True
    assert steps[-1].discount == 0.0
    assert all(s.discount == 1.0 for s in steps[:-1])
    assert env.physics.time() < 2 * scenario.supervisor.t_max
    assert total == pytest.approx(summary["net_score"], abs=1e-9)
    assert summary["net_score"] == pytest.approx(summary["gain"] - summary["penalty"], abs=1e-9)
    assert summary["gain"] == 3.0 * summary["particles_delivered"]
    assert summary["mujoco_warnings"] == {}


def test_time_cap_ends_an_episode_that_cannot_reach_the_goal():
    scenario = walled()
    env = environment(scenario, seed=1)
    steps, total = run_to_end(env)
    summary = env.task.summary(env.physics)
    t_max = scenario.supervisor.t_max
    assert summary["reached_goal"] is False
    assert steps[-1].last() and steps[-1].discount == 1.0
    assert len(steps) == round(2 * t_max * scenario.sim.control_hz)
    assert summary["finish_time_s"] == pytest.approx(2 * t_max)
    assert summary["penalty"] == pytest.approx(scenario.scoring.penalty_per_s * t_max)
    assert total == pytest.approx(summary["net_score"], abs=1e-9)


def test_every_depot_the_loader_accepts_can_start_an_episode():
    # 4 robots of radius 0.15 in a 0.7 x 0.7 m depot: the loader's grid (spacing 2.5 r)
    # has 2 x 2 slots, so the scenario is valid and the robots must start apart.
    text = tiny_toml("tiny", 1, TINY_POINTS, t_min=5.0, t_max=10.0, q_min=2)
    text = text.replace("count = 3", "count = 4")
    text = text.replace("size = [1.5, 1.0]", "size = [0.7, 0.7]")
    scenario = parse_scenario(text, source="small_depot.toml")
    env = environment(scenario, seed=1)
    env.reset()
    xy = env.physics.robot_xy()
    gaps = np.linalg.norm(xy[:, None] - xy[None], axis=2)[np.triu_indices(4, 1)]
    assert gaps.min() >= 2 * scenario.robots.radius
    assert env.step().mid()


class TinyEnvironmentTest(test_utils.EnvironmentTestMixin, absltest.TestCase):
    """dm_env's interface contract, on an episode short enough to end (time limit 4 s)."""

    def make_object_under_test(self):
        return environment(tiny(t_max=2.0, t_min=1.0), seed=2)

    def make_action_sequence(self):
        for _ in range(50):
            yield self.make_action()
