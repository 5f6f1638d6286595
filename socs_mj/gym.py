"""Gymnasium adapter of the `supervisor` and `velocity` modes (`pip install socs-mj[rl]`).

Importing this module registers `socs_mj/<Scenario>-<mode>-v0` for every bundled
scenario (`PaperFig8` for paper_fig8, `Fishnet_3d` for fishnet_3d, `Table2_7`):

    import gymnasium, socs_mj.gym
    env = gymnasium.make("socs_mj/PaperFig8-supervisor-v0", supervisor__t_max=200.0)

Observations are the dm_env observation as a `Dict` of `Box`es, actions a
`MultiDiscrete([2, K + 1])` (supervisor) or a `Box` of one velocity per robot. An
episode that reaches the goal is `terminated`; one that hits the time limit of 2·T_max
is `truncated`. `reset(seed=s)` starts episode 0 of seed s, the same run as
`socs run --seed s`'s episode.
"""

from __future__ import annotations

import gymnasium
import numpy as np
from dm_env import specs
from gymnasium import spaces

from socs_mj.config import scenario_names
from socs_mj.env.suite import load

MODES = ("supervisor", "velocity")


def box(spec: specs.Array) -> spaces.Box:
    """The Box of a dm_env array spec: its bounds if it has them, else the dtype's."""
    if isinstance(spec, specs.BoundedArray):
        low, high = spec.minimum, spec.maximum
    elif np.issubdtype(spec.dtype, np.integer):
        low, high = np.iinfo(spec.dtype).min, np.iinfo(spec.dtype).max
    else:
        low, high = -np.inf, np.inf
    return spaces.Box(
        np.broadcast_to(low, spec.shape).astype(spec.dtype),
        np.broadcast_to(high, spec.shape).astype(spec.dtype),
        spec.shape,
        spec.dtype,
    )


def action_space(spec: specs.BoundedArray) -> spaces.Space:
    """Integer actions (the supervisor's) are MultiDiscrete, velocities a Box."""
    if np.issubdtype(spec.dtype, np.integer):
        return spaces.MultiDiscrete(spec.maximum - spec.minimum + 1, start=spec.minimum)
    return box(spec)


class SocsEnv(gymnasium.Env):
    """One SOCS scenario in `supervisor` or `velocity` mode, as a Gymnasium Env."""

    metadata = {"render_modes": []}

    def __init__(self, scenario: str = "paper_fig8", control: str = "supervisor", **overrides):
        if control not in MODES:
            raise ValueError(f"a Gymnasium env is in mode {' or '.join(MODES)}, not {control!r}")
        self.dm_env = load(scenario, control=control, **overrides)
        spec = self.dm_env.observation_spec()
        self.observation_space = spaces.Dict({key: box(s) for key, s in spec.items()})
        self.action_space = action_space(self.dm_env.action_spec())

    def reset(self, *, seed: int | None = None, options=None):
        super().reset(seed=seed)
        if seed is not None:
            self.dm_env.task.seed, self.dm_env.task.episode = int(seed), -1
        return dict(self.dm_env.reset().observation), {}

    def step(self, action):
        step = self.dm_env.step(action)
        terminated = step.last() and step.discount == 0.0
        truncated = step.last() and not terminated
        return dict(step.observation), float(step.reward), terminated, truncated, {}


def env_id(scenario: str, control: str) -> str:
    """socs_mj/<Scenario>-<mode>-v0, the scenario's name in CamelCase (an underscore
    stays before a digit: table2_7 is Table2_7)."""
    parts = scenario.split("_")
    camel = parts[0].capitalize() + "".join(
        f"_{part}" if part[:1].isdigit() else part.capitalize() for part in parts[1:]
    )
    return f"socs_mj/{camel}-{control}-v0"


def register_all() -> None:
    """Every bundled scenario in both modes, once."""
    for scenario in scenario_names():
        for control in MODES:
            name = env_id(scenario, control)
            if name not in gymnasium.registry:
                gymnasium.register(
                    name, entry_point=SocsEnv, kwargs={"scenario": scenario, "control": control}
                )


register_all()
