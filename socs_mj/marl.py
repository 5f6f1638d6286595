"""PettingZoo adapter of the `velocity` mode: one agent per robot (`pip install
socs-mj[rl]`).

    from socs_mj.marl import parallel_env
    env = parallel_env("paper_fig8", supervisor__t_max=200.0)
    observations, infos = env.reset(seed=0)

Agent `robot_i` observes row i of the velocity mode's per-robot observation (its
ranges, velocity, neighbours, particles, goal and depot) and the shared time, Q and D,
and commands robot i's velocity. The reward is the team's, the same for every agent
(an episode's return is the net score). An agent left out of `actions` stands still.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from socs_mj.env.suite import load
from socs_mj.gym import box


class SocsParallelEnv(ParallelEnv):
    """A SOCS scenario's robots as the agents of a PettingZoo ParallelEnv."""

    metadata = {"name": "socs_mj_velocity_v0", "render_modes": []}

    def __init__(self, scenario: str = "paper_fig8", **overrides):
        self.dm_env = load(scenario, control="velocity", **overrides)
        n = self.dm_env.task.scenario.robots.count
        self.possible_agents = [f"robot_{i}" for i in range(n)]
        self.agents = []
        spec = self.dm_env.observation_spec()
        self.shared = [key for key, s in spec.items() if s.shape == ()]
        single = {
            key: box(s.replace(shape=s.shape[1:]) if s.shape else s) for key, s in spec.items()
        }
        self._observation_space = spaces.Dict(single)
        self._action_space = box(
            self.dm_env.action_spec().replace(shape=(spec["velocity"].shape[1],))
        )

    def observation_space(self, agent: str) -> spaces.Space:
        return self._observation_space

    def action_space(self, agent: str) -> spaces.Space:
        return self._action_space

    def reset(self, seed: int | None = None, options=None):
        if seed is not None:
            self.dm_env.task.seed, self.dm_env.task.episode = int(seed), -1
        self.agents = list(self.possible_agents)
        observation = self.dm_env.reset().observation
        return self._split(observation), {agent: {} for agent in self.agents}

    def step(self, actions: dict):
        command = np.zeros(self.dm_env.action_spec().shape)
        for agent, velocity in actions.items():
            command[self.possible_agents.index(agent)] = velocity
        step = self.dm_env.step(command)
        agents = self.agents
        terminated = step.last() and step.discount == 0.0
        truncated = step.last() and not terminated
        observations = self._split(step.observation)
        rewards = {agent: float(step.reward) for agent in agents}
        terminations = {agent: terminated for agent in agents}
        truncations = {agent: truncated for agent in agents}
        infos = {agent: {} for agent in agents}
        if step.last():
            self.agents = []
        return observations, rewards, terminations, truncations, infos

    def _split(self, observation) -> dict:
        """Each agent's row of the per-robot arrays, with the shared values."""
        return {
            agent: {
                key: value if key in self.shared else value[i] for key, value in observation.items()
            }
            for i, agent in enumerate(self.agents)
        }


def parallel_env(scenario: str = "paper_fig8", **overrides) -> SocsParallelEnv:
    """PettingZoo's conventional constructor."""
    return SocsParallelEnv(scenario, **overrides)
