"""The action modes: exact specs before reset, dm_env's contract in every mode, the
same reward everywhere, and the two consistency checks (the built-in model driven
through `supervisor` and `velocity` mode gives the `auto` run exactly)."""

from __future__ import annotations

import re

import numpy as np
import pytest
from absl.testing import absltest
from dm_env import specs, test_utils
from scenarios import tiny

import socs_mj
from socs_mj.config import load_scenario, parse_scenario
from socs_mj.env.local import NEIGHBOURS, PARTICLES, nearest
from socs_mj.env.modes import PolicyError
from socs_mj.env.outside import CANDIDATE_FEATURES, CANDIDATES
from socs_mj.env.policies import ControllerPolicy, SupervisorPolicy
from socs_mj.env.rollout import run_episode
from socs_mj.env.suite import environment
from socs_mj.sim.physics import SocsPhysics

TINY = tiny("tiny_modes", 4, [(5.6, 2.4), (4.0, 5.0)], t_min=2.0, t_max=10.0, q_min=1)
SHORT = {"supervisor__t_max": 4.0, "supervisor__t_min": 2.0}  # a time limit of 8 s
# Long enough for the flock to choose temporary goals (5 on paper_fig8, 3 on fishnet_3d)
# before the fuzzy criterion ends them (at 151 s and 99 s), short enough to run often.
CONSISTENCY = {"supervisor__t_max": 200.0, "supervisor__t_min": 40.0}


@pytest.fixture(scope="module")
def auto_runs() -> dict:
    """The auto runs the consistency checks compare with, once per scenario."""
    return {}


def auto_run(runs: dict, name: str) -> tuple[dict, float]:
    if name not in runs:
        runs[name] = roll(make(name, **CONSISTENCY))
    return runs[name]


_PHYSICS = {}  # each scenario's model, built once: building it is the slow part


def make(name: str, control: str = "auto", seed: int = 0, **overrides):
    """A fresh environment, as socs_mj.load gives it, on the scenario's shared physics."""
    scenario = load_scenario(name, {key.replace("__", "."): v for key, v in overrides.items()})
    if name not in _PHYSICS:
        _PHYSICS[name] = SocsPhysics.from_scenario(scenario)
    return environment(scenario, seed, control=control, physics=_PHYSICS[name])


def roll(env, policy=None) -> tuple[dict, float]:
    """An episode to its end; its summary and return."""
    step, total = env.reset(), 0.0
    while not step.last():
        step = env.step() if policy is None else env.step(policy(step))
        total += step.reward
    return env.task.summary(env.physics), total


def test_supervisor_specs_are_exact_before_reset():
    env = socs_mj.load("paper_fig8", control="supervisor")
    action = env.action_spec()
    assert isinstance(action, specs.BoundedArray)
    assert (action.shape, action.dtype) == ((2,), np.int64)
    assert action.minimum.tolist() == [0, 0] and action.maximum.tolist() == [1, CANDIDATES]
    spec = env.observation_spec()
    assert spec["candidates"].shape == (CANDIDATES, len(CANDIDATE_FEATURES))
    assert spec["candidate_mask"].shape == (CANDIDATES,)
    assert spec["ranges"].shape == (11, 16) and spec["collected"].dtype == np.int64
    step = env.reset()
    for key, array_spec in spec.items():
        array_spec.validate(step.observation[key])
        assert step.observation[key].dtype == array_spec.dtype, key
    assert env.control_timestep() == pytest.approx(1.0)  # one supervisor period


@pytest.mark.parametrize("name, n, dims", [("paper_fig8", 11, 2), ("fishnet_3d", 16, 3)])
def test_velocity_specs_are_exact_before_reset(name, n, dims):
    env = make(name, "velocity")
    action = env.action_spec()
    limit = env.task.scenario.robots.max_speed
    assert (action.shape, action.dtype) == ((n, dims), np.float64)
    assert np.all(action.minimum == -limit) and np.all(action.maximum == limit)
    spec = env.observation_spec()
    assert spec["neighbours"].shape == (n, NEIGHBOURS, dims)
    assert spec["particles"].shape == (n, PARTICLES, dims)
    assert spec["goal"].shape == (n, dims) and spec["time"].shape == ()
    step = env.reset()
    for key, array_spec in spec.items():
        array_spec.validate(step.observation[key])
    goal = np.asarray(env.task.scenario.goal.center)
    np.testing.assert_allclose(
        step.observation["goal"], goal - env.physics.robot_qpos, rtol=0, atol=1e-12
    )


def test_velocity_observation_is_local():
    env = make("paper_fig8", "velocity")
    step = env.reset()
    for _ in range(20):
        step = env.step(np.tile([0.0, 0.4], (11, 1)))  # all drive north, out of the depot
    obs, sensors = step.observation, env.task.scenario.robots.sensors
    assert all(np.isfinite(value).all() for value in obs.values())
    reach = np.linalg.norm(obs["neighbours"], axis=2)
    assert np.all(reach[obs["neighbour_mask"] == 1] <= sensors.obstacle_range)
    assert np.all(obs["neighbours"][obs["neighbour_mask"] == 0] == 0)
    sensed = np.linalg.norm(obs["particles"], axis=2)
    assert np.all(sensed[obs["particle_mask"] == 1] <= sensors.particle_range)
    np.testing.assert_array_equal(obs["velocity"], env.physics.robot_qvel)


def test_velocity_actions_are_clipped_to_max_speed():
    env = make("paper_fig8", "velocity")
    env.reset()
    env.step(np.full((11, 2), 10.0))
    limit = env.task.scenario.robots.max_speed
    np.testing.assert_allclose(np.linalg.norm(env.physics.data.ctrl.reshape(11, 2), axis=1), limit)


@pytest.mark.parametrize(
    "control, action, message",
    [
        ("supervisor", np.zeros(3), "shape (2,)"),
        ("supervisor", np.array([2, 0]), "[0 or 1"),
        ("supervisor", np.array([0.5, 0.0]), "whole numbers"),
        ("velocity", np.zeros((11, 3)), "shape (11, 2)"),
        ("velocity", np.full((11, 2), np.nan), "finite"),
    ],
)
def test_a_broken_action_is_refused_with_its_reason(control, action, message):
    env = make("paper_fig8", control)
    env.reset()
    with pytest.raises(PolicyError, match=re.escape(message)):
        env.step(action)


def test_an_unknown_mode_is_refused():
    with pytest.raises(ValueError, match="unknown control mode 'joystick'"):
        socs_mj.load("paper_fig8", control="joystick")


CONSISTENCY_CASES = ["paper_fig8", pytest.param("fishnet_3d", marks=pytest.mark.slow)]


@pytest.mark.parametrize(
    "control, policy",
    [("supervisor", SupervisorPolicy), ("velocity", ControllerPolicy)],
    ids=["supervisor-mode-fuzzy-supervisor", "velocity-mode-built-in-controller"],
)
@pytest.mark.parametrize("name", CONSISTENCY_CASES)
def test_the_built_in_model_as_a_policy_gives_the_auto_run(name, control, policy, auto_runs):
    auto, auto_return = auto_run(auto_runs, name)
    env = make(name, control, **CONSISTENCY)
    summary, total = roll(env, policy(env))
    assert summary == auto
    assert total == pytest.approx(auto_return) and total == pytest.approx(auto["net_score"])


def test_the_consistency_run_chooses_goals_and_switches_by_the_fuzzy_criterion(auto_runs):
    """What the consistency checks compare is a run with decisions in it."""
    auto, _ = auto_run(auto_runs, "paper_fig8")
    assert auto["temporary_goals"] >= 1 and auto["exploit_reason"] == "fd_below_alpha"


def test_a_policy_that_exploits_at_once_goes_straight_home():
    env = make("paper_fig8", "supervisor", **CONSISTENCY)
    summary, total = roll(env, lambda step: np.array([1, 0]))
    assert summary["exploit_switch_time_s"] == 0.0 and summary["temporary_goals"] == 0
    assert summary["exploit_reason"] == "policy"
    assert total == pytest.approx(summary["net_score"])


def test_a_chosen_candidate_becomes_the_temporary_goal():
    env = make("paper_fig8", "supervisor", **CONSISTENCY)
    step = env.reset()
    while not step.observation["candidate_mask"].any():
        step = env.step(np.array([0, 0]))
    offered = env.task.controller.explorer.offered[-1]  # the worst offered: not its own pick
    index = int(step.observation["candidate_mask"].sum())
    env.step(np.array([0, index]))
    goal = env.task.controller.state.temporary_goal
    assert goal.kind == "cluster" and np.array_equal(goal.members, offered.members)


class _ModeContract(test_utils.EnvironmentTestMixin):
    """dm_env's interface contract on an episode short enough to end."""

    name, control = "paper_fig8", "auto"

    def make_object_under_test(self):
        return make(self.name, self.control, seed=1, **SHORT)

    def make_action_sequence(self):
        for _ in range(50):
            yield self.make_action()


def _contract(name: str, control: str) -> type:
    attributes = {"name": name, "control": control, "__doc__": _ModeContract.__doc__}
    return type(f"Contract_{name}_{control}", (_ModeContract, absltest.TestCase), attributes)


for _name in ("paper_fig8", "fishnet_3d"):
    for _control in ("auto", "supervisor", "velocity"):
        globals()[f"Contract_{_name}_{_control}"] = _contract(_name, _control)


def test_nearest_pads_and_masks_what_is_out_of_reach():
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [5.0, 0.0]])
    offsets = xy[None, :, :] - xy[:, None, :]
    offsets[np.arange(3), np.arange(3)] = np.inf  # not its own neighbour
    picked, mask = nearest(offsets, reach=2.0, count=4)
    assert picked.shape == (3, 4, 2) and np.isfinite(picked).all()
    np.testing.assert_array_equal(mask, [[1, 0, 0, 0], [1, 0, 0, 0], [0, 0, 0, 0]])
    np.testing.assert_array_equal(picked[0, 0], [1.0, 0.0])
    assert not picked[mask == 0].any()


def test_a_run_in_either_mode_without_a_policy_runs_the_built_in_model():
    scenario = parse_scenario(TINY, source="tiny.toml")
    auto = run_episode(scenario, 4).summary
    for control, policy in (("supervisor", "SupervisorPolicy"), ("velocity", "ControllerPolicy")):
        summary = run_episode(scenario, 4, control=control).summary
        assert summary.pop("control") == control
        assert summary.pop("policy") == f"socs_mj.env.policies:{policy}"
        assert summary == auto, control


def test_a_velocity_run_under_a_policy_of_ones_own_has_a_summary():
    scenario = parse_scenario(TINY, source="tiny.toml")
    north = lambda env: lambda step: np.tile([0.0, 0.3], (3, 1))  # noqa: E731
    result = run_episode(scenario, 4, control="velocity", policy=north)
    assert result.summary["reached_goal"] is False and result.summary["finish_time_s"] == 20.0
    assert result.summary["temporary_goals"] == 0 and len(result.sensed_cells) == 0
