"""The `supervisor` and `velocity` action modes: the SOCS task open to outside policies.

- `supervisor`: one `env.step(action)` is one supervisor period. The action is
  `[exploit, goal]`: exploit 1 starts Exploitation (latched, as in the paper), and
  `goal` k in 1..K sets the temporary goal to the k-th of the K candidate clusters in
  the observation (0 leaves it to the built-in explorer). Everything below the
  supervisor stays the built-in model.
- `velocity`: one step is one control period. The action is one velocity per robot
  (N x dims, robots still in the depot included), its length clipped to `max_speed`.
  The observation is what each robot can know (socs_mj.env.local).

The reward is the same in every mode, the gain of newly delivered particles minus the
time penalty past T_max, summed over a step's control ticks, so returns compare.
Specs come from the scenario alone and exist before `reset()`.
"""

from __future__ import annotations

import collections
from dataclasses import replace

import dm_env
import numpy as np
from dm_control.rl import control as control_lib
from dm_env import specs

from socs_mj.control.controller import supervisor_input
from socs_mj.control.exploration import ExplorerView
from socs_mj.core.vec import clip_speed
from socs_mj.env.local import LocalView, LooseFlock
from socs_mj.env.outside import (
    CANDIDATE_FEATURES,
    CANDIDATES,
    ChoosingExplorer,
    PolicySupervisor,
    exploring_alone,
    unexplored_share,
)
from socs_mj.env.task import SocsTask

SPEED_ROUNDING = 1e-12
"""Relative excess over max_speed left unclipped: a command the built-in controller
already clipped may exceed it by rounding, and clipping it again would change its bits."""


class PolicyError(ValueError):
    """An action that breaks its spec: wrong shape, not finite, or out of range."""


class SupervisorTask(SocsTask):
    """One step per supervisor period; the policy decides between the controller's
    sensing and acting halves of the period's first tick."""

    def __init__(self, scenario, seed=None, explorer_factory=None):
        super().__init__(scenario, seed, explorer_factory or ChoosingExplorer)
        sim = scenario.sim
        self.ticks_per_step = max(int(round(sim.control_hz / sim.supervisor_hz)), 1)
        self._sensed = False
        self._offered = (np.zeros((CANDIDATES, len(CANDIDATE_FEATURES))), np.zeros(CANDIDATES))

    def new_controller(self, rng):
        controller = super().new_controller(rng)
        controller.supervisor = PolicySupervisor(controller.supervisor)
        return controller

    def initialize_episode(self, physics) -> None:
        super().initialize_episode(physics)
        self.sense(physics)

    def apply(self, action) -> None:
        """The policy's decision for the tick that the last sense() began."""
        exploit, goal = supervisor_action(action)
        self.controller.supervisor.exploit = bool(exploit)
        if isinstance(self.controller.explorer, ChoosingExplorer):
            self.controller.explorer.choose(goal)

    def sense(self, physics) -> None:
        """Begin the next tick (the period's first): what the policy decides from."""
        self.controller.sense(
            physics.time(), physics.robot_qpos, physics.range_data, physics.particle_qpos
        )
        self._sensed = True
        self._offered = self._offer(physics.time())

    def _offer(self, time_s: float):
        """The candidate clusters, as the explorer would weigh them at this tick."""
        controller, state = self.controller, self.controller.state
        features, mask = np.zeros_like(self._offered[0]), np.zeros(CANDIDATES)
        if isinstance(controller.explorer, ChoosingExplorer) and exploring_alone(state):
            flock = state.first
            view = replace(
                ExplorerView.of(flock, state.caged), critical_distance=state.critical_distance
            )
            inflation = controller.planner.inflation(flock)
            features, mask = controller.explorer.offer(view, time_s, inflation, state.capacity)
        return features, mask

    def before_step(self, action, physics) -> None:
        del action  # applied once per period, by apply()
        controller, t = self.controller, physics.time()
        if not self._sensed:
            controller.sense(t, physics.robot_qpos, physics.range_data, physics.particle_qpos)
        self._sensed = False
        self.drive(controller.command(t, physics.robot_qpos, physics.range_data), physics)

    def action_spec(self, physics):
        del physics
        return specs.BoundedArray(
            (2,), np.int64, minimum=[0, 0], maximum=[1, CANDIDATES], name="exploit_goal"
        )

    def observation_spec(self, physics) -> collections.OrderedDict:
        spec = super().observation_spec(physics)
        extra = {
            "capacity": (),
            "distance_to_temporary_goal": (),
            "unexplored": (),
            "candidates": (CANDIDATES, len(CANDIDATE_FEATURES)),
            "candidate_mask": (CANDIDATES,),
        }
        spec.update((key, specs.Array(shape, np.float64, name=key)) for key, shape in extra.items())
        return spec

    def get_observation(self, physics) -> collections.OrderedDict:
        """The auto mode's observation plus the supervisor's other inputs (C(N), the
        distance to the temporary goal, -1 when there is none), the unexplored share
        and the candidates."""
        observation = super().get_observation(physics)
        state = self.controller.state
        inputs = supervisor_input(state, physics.time(), self.scenario.arena.size)
        temporary = inputs.distance_to_temporary_goal
        observation["capacity"] = np.array(float(inputs.capacity_max))
        observation["distance_to_temporary_goal"] = np.array(
            -1.0 if temporary is None else temporary
        )
        observation["unexplored"] = np.array(unexplored_share(self.controller.navigator))
        observation["candidates"], observation["candidate_mask"] = (a.copy() for a in self._offered)
        return observation


class VelocityTask(SocsTask):
    """One step per control period; the policy commands every robot's velocity.

    Without the built-in controller the flock is `LooseFlock` (the robots out of the
    depot), unless a policy brings its own controller (`flock_source`, see
    socs_mj.env.policies.ControllerPolicy), whose formations, map and goals the
    summary and the log then show.
    """

    ticks_per_step = 1

    def __init__(self, scenario, seed=None, explorer_factory=None):
        super().__init__(scenario, seed, explorer_factory)
        self.flock_source = None
        self.local = LocalView(scenario)
        self._record = None
        self._command = np.zeros((scenario.robots.count, scenario.dims))

    def new_controller(self, rng):
        """The source's controller, whose state is the flock; else none, and LooseFlock."""
        controller = None if self.flock_source is None else self.flock_source.begin(self, rng)
        self._record = LooseFlock(self.scenario) if controller is None else controller.state
        return controller

    @property
    def record(self):
        return self._record

    def _observe(self, physics) -> None:
        if isinstance(self._record, LooseFlock):
            self._record.update(physics.robot_qpos, physics.particle_qpos)
        super()._observe(physics)

    def apply(self, action) -> None:
        robots = self.scenario.robots
        self._command = velocity_action(action, self._command.shape, robots.max_speed)

    def sense(self, physics) -> None:
        del physics  # each robot senses anew in get_observation

    def before_step(self, action, physics) -> None:
        del action  # the command apply() checked
        self.drive(self._command, physics)

    def action_spec(self, physics):
        del physics
        limit = self.scenario.robots.max_speed
        return specs.BoundedArray(
            self._command.shape, np.float64, -limit, limit, name="robot_velocity"
        )

    def observation_spec(self, physics) -> collections.OrderedDict:
        del physics
        return self.local.spec()

    def get_observation(self, physics) -> collections.OrderedDict:
        return self.local.observe(physics, self._record)


def supervisor_action(action) -> tuple[int, int]:
    """(exploit, goal) from a supervisor-mode action, or a PolicyError saying why not."""
    array = np.asarray(action)
    if array.shape != (2,):
        raise PolicyError(f"a supervisor action has shape (2,) [exploit, goal], not {array.shape}")
    if not np.issubdtype(array.dtype, np.number) or not np.isfinite(array).all():
        raise PolicyError(f"a supervisor action must be two finite numbers, not {array!r}")
    if not np.array_equal(array, np.round(array)):
        raise PolicyError(f"a supervisor action must be whole numbers, not {array.tolist()}")
    exploit, goal = (int(v) for v in array)
    if exploit not in (0, 1) or not 0 <= goal <= CANDIDATES:
        raise PolicyError(f"a supervisor action is [0 or 1, 0..{CANDIDATES}], not {array.tolist()}")
    return exploit, goal


def velocity_action(action, shape: tuple[int, ...], max_speed: float) -> np.ndarray:
    """The velocity command of a velocity-mode action, each no longer than `max_speed`."""
    array = np.asarray(action)
    if array.shape != shape:
        raise PolicyError(f"a velocity action has shape {shape}, not {array.shape}")
    if not np.issubdtype(array.dtype, np.number) or not np.isfinite(array).all():
        raise PolicyError("a velocity action must be finite numbers")
    velocity = array.astype(np.float64)
    speed = np.sqrt((velocity * velocity).sum(axis=-1))
    over = speed > max_speed * (1.0 + SPEED_ROUNDING)
    velocity[over] = clip_speed(velocity[over], max_speed)
    return velocity


class ModeEnvironment(control_lib.Environment):
    """An Environment whose step() is the task's `ticks_per_step` control ticks.

    `on_tick(task, physics)`, when set, sees every tick, as a run's observers do. It
    counts the ticks against the time limit itself, as dm_control counts steps.
    """

    on_tick = None

    def __init__(self, physics, task, time_limit: float, n_sub_steps: int):
        super().__init__(physics, task, time_limit=time_limit, n_sub_steps=n_sub_steps)
        self._sub_steps = n_sub_steps
        self._tick_limit = time_limit / (physics.timestep() * n_sub_steps)
        self._ticks = 0
        self._ended = True  # a fresh environment's first step() is a reset()

    def reset(self) -> dm_env.TimeStep:
        self._ticks, self._ended = 0, False
        return super().reset()

    def step(self, action) -> dm_env.TimeStep:
        if self._ended:
            return self.reset()
        task, physics = self.task, self.physics
        task.apply(action)
        reward, discount = 0.0, None
        for _ in range(task.ticks_per_step):
            task.before_step(action, physics)
            physics.step(self._sub_steps)
            task.after_step(physics)
            reward += task.get_reward(physics)
            self._ticks += 1
            over = self._ticks >= self._tick_limit
            discount = 1.0 if over else task.get_termination(physics)
            if self.on_tick is not None:
                self.on_tick(task, physics)
            if discount is not None:
                break
        if discount is None:
            task.sense(physics)
            return dm_env.transition(reward, task.get_observation(physics))
        self._ended = True
        return dm_env.truncation(reward, task.get_observation(physics), discount)

    def control_timestep(self) -> float:
        """The interval between actions: a supervisor period, or a control period."""
        return super().control_timestep() * self.task.ticks_per_step


TASKS = {"supervisor": SupervisorTask, "velocity": VelocityTask}


def mode_environment(control: str, physics, scenario, seed, explorer_factory):
    """The Environment of `control` mode (see socs_mj.env.task.environment)."""
    task = TASKS[control](scenario, seed, explorer_factory)
    return ModeEnvironment(
        physics,
        task,
        time_limit=2 * scenario.supervisor.t_max,
        n_sub_steps=scenario.sim.steps_per_control,
    )
