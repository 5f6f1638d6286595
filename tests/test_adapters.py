"""The optional RL adapters: Gymnasium's env checker for both modes, PettingZoo's
parallel API test, registration, and that they run the same episode as the dm_env."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test

import socs_mj.gym  # noqa: F401  (registers the environments)
from socs_mj.env.suite import load
from socs_mj.gym import env_id
from socs_mj.marl import parallel_env

SHORT = {"supervisor__t_max": 4.0, "supervisor__t_min": 2.0}


@pytest.mark.filterwarnings("ignore:.*infinity.*:UserWarning")
@pytest.mark.parametrize("control", ["supervisor", "velocity"])
def test_the_gymnasium_env_passes_check_env(control):
    env = gymnasium.make(f"socs_mj/PaperFig8-{control}-v0", **SHORT)
    check_env(env.unwrapped)


def test_every_bundled_scenario_is_registered_in_both_modes():
    assert env_id("fishnet_3d", "velocity") == "socs_mj/Fishnet_3d-velocity-v0"
    for name in ("PaperFig8", "Fishnet_3d", "SplitMerge", "Table2_7"):
        for control in ("supervisor", "velocity"):
            assert f"socs_mj/{name}-{control}-v0" in gymnasium.registry


def test_a_gymnasium_episode_is_the_dm_env_episode_of_its_seed():
    env = gymnasium.make("socs_mj/PaperFig8-supervisor-v0", **SHORT)
    env.reset(seed=5)
    total, done = 0.0, False
    while not done:
        _, reward, terminated, truncated, _ = env.step(np.array([0, 0]))
        total, done = total + reward, terminated or truncated
    assert truncated and not terminated  # 8 s cannot reach the goal: the time limit
    reference = load("paper_fig8", seed=5, control="supervisor", **SHORT)
    step, expected = reference.reset(), 0.0
    while not step.last():
        step = reference.step(np.array([0, 0]))
        expected += step.reward
    assert env.unwrapped.dm_env.task.summary(env.unwrapped.dm_env.physics) == (
        reference.task.summary(reference.physics)
    )
    assert total == expected


def test_the_pettingzoo_env_passes_the_parallel_api_test():
    parallel_api_test(parallel_env("paper_fig8", **SHORT), num_cycles=60)


def test_each_agent_commands_its_own_robot():
    env = parallel_env("paper_fig8", **SHORT)
    observations, _ = env.reset(seed=0)
    assert set(observations) == {f"robot_{i}" for i in range(11)}
    assert observations["robot_3"]["ranges"].shape == (16,)
    assert observations["robot_3"]["time"].shape == ()
    env.step({"robot_3": np.array([0.0, 0.5])})
    ctrl = env.dm_env.physics.data.ctrl.reshape(11, 2)
    np.testing.assert_array_equal(ctrl[3], [0.0, 0.5])
    assert not ctrl[np.arange(11) != 3].any()
