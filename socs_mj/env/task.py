"""The SOCS dm_control task, in its `auto` mode.

In `auto` mode the environment steps itself: the task's `before_step` runs the flock
controller and the particles' behaviour, so `env.step()` takes no action (the action
spec is empty). The `supervisor` and `velocity` modes take an outside policy's
actions instead (socs_mj.env.modes). Each control step the reward is the gain of
particles newly inside the goal region (negative if some leave it) minus the time
penalty past T_max, so an episode's return is its net score. The episode ends with
discount 0 once the flock has unloaded: its centre is in the goal region, and so are
the particles it cages, or it has had the time to cross the goal at cruise speed
(socs_mj.control.delivery). The time limit of 2·T_max ends it too and counts as a
failure.

Randomness: one seed makes an `np.random.SeedSequence` per episode, spawned into
independent streams for the particle layout, the particles' motion and the
controller, so the same scenario and seed give the same run bit for bit. A seed is
any non-negative integer (2**70 too): the SeedSequence hashes it whole.
"""

from __future__ import annotations

import collections

import mujoco
import numpy as np
from dm_control.rl import control as control_lib
from dm_control.suite import base
from dm_env import specs

from socs_mj.config import Scenario
from socs_mj.control.controller import FlockController, warm_up
from socs_mj.control.delivery import Delivery
from socs_mj.control.state import FlockState
from socs_mj.core.events import EventLog
from socs_mj.env.metrics import EpisodeMetrics, summary
from socs_mj.sim.layout import depot_slots, sample_particles
from socs_mj.sim.particles import ParticleSwarm, wall_field
from socs_mj.sim.physics import SocsPhysics


def make_controller(
    scenario: Scenario, rng, explorer_factory=None, events: EventLog | None = None
) -> FlockController:
    """The flock controller, with the geometry and navigator `dims` selects.

    `explorer_factory` None keeps the controller's own explorer.
    """
    if explorer_factory is None:
        return FlockController(scenario, rng, events=events)
    return FlockController(scenario, rng, explorer_factory=explorer_factory, events=events)


class SocsTask(base.Task):
    """Online SOCS: explore, collect, shepherd to the goal."""

    def __init__(self, scenario: Scenario, seed: int | None = None, explorer_factory=None):
        self.scenario = scenario
        self.explorer_factory = explorer_factory
        self.seed = scenario.seed if seed is None else int(seed)
        self.episode = -1
        self.controller: FlockController | None = None
        self.swarm: ParticleSwarm | None = None
        self.metrics: EpisodeMetrics | None = None
        self.events = EventLog()  # the episode's: the controller and the metrics emit into it
        self.walls = wall_field(scenario) if scenario.particles.motion == "pso" else None
        warm_up(scenario)
        self._reward = 0.0
        self._unloaded = False
        super().__init__(random=legacy_random(self.seed))

    # ------------------------------------------------------------ episode
    def initialize_episode(self, physics: SocsPhysics) -> None:
        self.episode += 1
        layout, motion, control_rng = episode_streams(self.seed, self.episode)
        scenario = self.scenario
        physics.robot_qpos[:] = depot_slots(scenario)
        physics.particle_qpos[:] = sample_particles(scenario, layout)
        physics.data.qvel[:] = 0.0
        physics.data.ctrl[:] = 0.0
        physics.data.qfrc_applied[:] = 0.0
        mujoco.mj_forward(physics.model.ptr, physics.data.ptr)
        self.events = EventLog()
        self.controller = self.new_controller(control_rng)
        self.swarm = ParticleSwarm(scenario, motion, walls=self.walls)
        self.metrics = EpisodeMetrics(scenario, self.seed, self.events)
        self.delivery = Delivery(scenario)
        self._delivered_before = 0
        self._reward = 0.0
        self._observe(physics)

    def new_controller(self, rng: np.random.Generator) -> FlockController | None:
        """The episode's flock controller (the modes adapt it, or drive without one)."""
        return make_controller(self.scenario, rng, self.explorer_factory, self.events)

    @property
    def record(self) -> FlockState:
        """What the flock agrees on, which observations, metrics and summary read."""
        return self.controller.state

    def before_step(self, action, physics: SocsPhysics) -> None:
        del action  # the flock is autonomous
        command = self.controller.tick(
            physics.time(),
            physics.robot_qpos,
            physics.range_data,
            physics.particle_qpos,
        )
        self.drive(command, physics)

    def drive(self, command: np.ndarray, physics: SocsPhysics) -> None:
        """The robots' velocity commands, and the particles' reply to the robots."""
        physics.set_robot_velocity(command)
        self.swarm.forces(
            physics.particle_qpos,
            physics.particle_qvel,
            physics.robot_qpos,
            physics.robot_qvel,
            physics.particle_damping,
            physics.particle_force,
        )

    def after_step(self, physics: SocsPhysics) -> None:
        self._observe(physics)
        metrics = self.metrics
        newly = metrics.delivered - self._delivered_before
        self._delivered_before = metrics.delivered
        t, t_max = physics.time(), self.scenario.supervisor.t_max
        late = max(0.0, t - max(t_max, t - self.control_timestep))
        self._reward = (
            self.scenario.particles.gain * newly - self.scenario.scoring.penalty_per_s * late
        )

    def _observe(self, physics: SocsPhysics) -> None:
        metrics, state, t = self.metrics, self.record, physics.time()
        metrics.update(
            t,
            physics.robot_qpos,
            state.groups,
            physics.particle_qpos,
            physics.robot_penetration(),
            spacing_applies=not state.transition,
            caged=state.caged,
        )
        metrics.reached_goal = metrics.centre_in_goal()
        self._unloaded = self.delivery.unloaded(
            t, metrics.reached_goal, state.caged, physics.particle_qpos
        )

    @property
    def control_timestep(self) -> float:
        return 1.0 / self.scenario.sim.control_hz

    # --------------------------------------------------------------- specs
    def action_spec(self, physics):
        return specs.BoundedArray((0,), np.float64, np.zeros(0), np.zeros(0), name="none")

    def observation_spec(self, physics: SocsPhysics) -> collections.OrderedDict:
        """The specs of get_observation, from the scenario alone: a fresh environment
        has them before its first reset, as dm_control's suite environments do."""
        del physics
        n, dims = self.scenario.robots.count, self.scenario.dims
        shapes = {
            "robot_position": ((n, dims), np.float64),
            "robot_velocity": ((n, dims), np.float64),
            "in_flock": ((n,), np.float64),
            "ranges": ((n, self.scenario.robots.sensors.rays), np.float64),
            "collected": ((), np.int64),
            "distance_to_goal": ((), np.float64),
            "critical_distance": ((), np.float64),
            "fd": ((), np.float64),
            "behaviour": ((), np.int64),
            "time": ((), np.float64),
        }
        return collections.OrderedDict(
            (key, specs.Array(shape, dtype, name=key)) for key, (shape, dtype) in shapes.items()
        )

    def get_observation(self, physics: SocsPhysics) -> collections.OrderedDict:
        state = self.record
        in_flock = np.zeros(self.scenario.robots.count)
        in_flock[state.members] = 1.0
        return collections.OrderedDict(
            robot_position=physics.robot_qpos.copy(),
            robot_velocity=physics.robot_qvel.copy(),
            in_flock=in_flock,
            ranges=physics.range_data.copy(),
            collected=np.array(state.collected, dtype=np.int64),
            distance_to_goal=np.array(state.distance_to_goal),
            critical_distance=np.array(state.critical_distance),
            fd=np.array(state.fd),
            behaviour=np.array(int(state.behaviour), dtype=np.int64),
            time=np.array(physics.time()),
        )

    def get_reward(self, physics) -> float:
        return self._reward

    def get_termination(self, physics):
        return 0.0 if self._unloaded else None

    def summary(self, physics: SocsPhysics) -> dict:
        outcome = self.record.outcome()
        return summary(self.metrics, outcome, self.events, physics.warnings())


def legacy_random(seed: int) -> np.random.RandomState:
    """dm_control's `task.random`, which takes 32-bit seeds only: seeded from the
    SeedSequence of `seed`, so any non-negative integer is a seed (nothing here draws
    from it; the episode's own streams are episode_streams)."""
    return np.random.RandomState(np.random.SeedSequence(seed).generate_state(1)[0])


def episode_streams(seed: int, episode: int = 0) -> tuple[np.random.Generator, ...]:
    """The episode's independent generators: particle layout, particle motion, controller."""
    return tuple(np.random.default_rng(s) for s in np.random.SeedSequence([seed, episode]).spawn(3))


def initial_particles(scenario: Scenario, seed: int, episode: int = 0) -> np.ndarray:
    """Where the particles start in an episode: what an offline planner knows beforehand."""
    return sample_particles(scenario, episode_streams(seed, episode)[0])


def environment(
    scenario: Scenario,
    seed: int | None = None,
    explorer_factory=None,
    physics: SocsPhysics | None = None,
) -> control_lib.Environment:
    """The `auto` mode Environment of an already loaded scenario (socs_mj.env.suite
    has the others); `explorer_factory` as in socs_mj.control.controller.FlockController.
    `physics`, the scenario's, saves building its model again (the slow part), as
    every reset re-initialises it."""
    task = SocsTask(scenario, seed, explorer_factory)
    return SocsEnvironment(
        physics or SocsPhysics.from_scenario(scenario),
        task,
        time_limit=2 * scenario.supervisor.t_max,
        n_sub_steps=scenario.sim.steps_per_control,
    )


NO_ACTION = np.zeros(0)
NO_ACTION.flags.writeable = False  # the one empty action every auto step passes on


class SocsEnvironment(control_lib.Environment):
    """An Environment whose `step()` needs no action: the flock drives itself."""

    def step(self, action=None):
        return super().step(NO_ACTION if action is None else action)
