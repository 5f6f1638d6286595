"""The built-in model as outside policies: references for the action modes, and the
checks that the modes change nothing but where the decisions come from.

A policy is a callable from a dm_env TimeStep to an action; a factory makes one for an
environment (`factory(env) -> policy`), which is what `socs run --policy` loads.
"""

from __future__ import annotations

import importlib

import numpy as np

from socs_mj.control.supervisor import Behaviour, SupervisorInput, make_supervisor
from socs_mj.core.text import error_line
from socs_mj.env.task import make_controller


class SupervisorPolicy:
    """The scenario's own supervisor (fuzzy, crisp or rules) deciding from the
    `supervisor` mode's observation; it leaves the temporary goals to the explorer."""

    def __init__(self, env):
        scenario = env.task.scenario
        self.supervisor = make_supervisor(scenario.supervisor)
        self.arena_diagonal = float(np.hypot(*scenario.arena.size[:2]))

    def __call__(self, timestep) -> np.ndarray:
        if timestep.first():
            self.supervisor.reset()
        decision = self.supervisor.decide(self.inputs(timestep.observation))
        return np.array([int(decision.behaviour == Behaviour.EXPLOITATION), 0])

    def inputs(self, observation) -> SupervisorInput:
        """The SupervisorInput the observation carries."""
        temporary = float(observation["distance_to_temporary_goal"])
        return SupervisorInput(
            time_s=float(observation["time"]),
            distance_to_goal=float(observation["distance_to_goal"]),
            critical_distance=float(observation["critical_distance"]),
            collected=int(observation["collected"]),
            capacity_max=float(observation["capacity"]),
            distance_to_temporary_goal=None if temporary < 0 else temporary,
            arena_diagonal=self.arena_diagonal,
        )


class ControllerPolicy:
    """The built-in flock controller as a `velocity` mode policy.

    It reads the true positions and every rangefinder, as the controller does in
    `auto`, so it is a reference, not a decentralised policy. It lends its controller
    to the task (`flock_source`), so the summary and the log show its formations.
    """

    def __init__(self, env):
        self.env = env
        self.controller = None
        env.task.flock_source = self

    def begin(self, task, rng: np.random.Generator):
        """A new episode's controller, on the episode's controller stream."""
        self.controller = make_controller(task.scenario, rng, task.explorer_factory, task.events)
        return self.controller

    def __call__(self, timestep) -> np.ndarray:
        del timestep  # it senses the physics itself
        physics = self.env.physics
        return self.controller.tick(
            physics.time(), physics.robot_qpos, physics.range_data, physics.particle_qpos
        )


def factory_name(factory) -> str:
    """`module:name` of a policy factory, as a summary records what drove its run."""
    return f"{factory.__module__}:{factory.__qualname__}"


def factory_named(spec: str):
    """The policy factory `module:name` names, or ValueError saying why there is none."""
    module_name, colon, attribute = spec.partition(":")
    if not colon or not module_name or not attribute:
        raise ValueError(f"{spec!r} is not MODULE:FACTORY, e.g. my_policy:make")
    try:
        module = importlib.import_module(module_name)
    except Exception as error:
        raise ValueError(f"cannot import {module_name!r}: {error_line(error)}") from error
    factory = getattr(module, attribute, None)
    if not callable(factory):
        raise ValueError(f"{module_name!r} has no callable {attribute!r}")
    return factory
