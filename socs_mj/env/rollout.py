"""Roll out one episode without a viewer and collect what the CLI reports."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from dm_control.rl.control import PhysicsError
from tqdm import tqdm

from socs_mj.config import Scenario
from socs_mj.core.events import places
from socs_mj.core.text import error_line
from socs_mj.env.metrics import EpisodeMetrics
from socs_mj.env.modes import PolicyError
from socs_mj.env.policies import ControllerPolicy, SupervisorPolicy, factory_name
from socs_mj.env.suite import environment

BUILT_IN = {"supervisor": SupervisorPolicy, "velocity": ControllerPolicy}
"""The policy each action mode runs when none is given: the built-in model's own."""
MAX_PENETRATION_M = 0.01
"""Deeper than this in an obstacle or wall, a robot's run is a fault, not a result."""


@dataclass
class RunResult:
    """What one episode leaves behind: its summary and the trajectory pictures draw.

    A run and its replayed log (socs_mj.io.replay) both give one, so the run picture
    is drawn from either by the same code.
    """

    scenario: Scenario
    summary: dict
    metrics: EpisodeMetrics  # centre path, tracks, particles ever caged
    particles_start: np.ndarray  # (M, dims)
    particles_end: np.ndarray  # (M, dims)
    robots_end: np.ndarray  # (N, dims)
    sensed_cells: np.ndarray  # (K, dims) centres of the mapped obstacle cells
    cell: float  # their size
    interrupted: bool = False  # Ctrl-C ended the run early; summary and log cover it so far
    policy_error: str = ""  # why the outside policy failed, which ended the run early
    stuck_at: np.ndarray | None = None  # (S, 2) where the flock was found stuck
    particles_sensed: np.ndarray | None = None  # (M,) ever within R_part; None: not recorded

    @property
    def fault(self) -> str | None:
        """Why the run's physics cannot be trusted (see physics_fault), or None."""
        return self.summary.get("fault")

    @property
    def centre_path(self) -> np.ndarray:
        """(T, dims) the flock's centre (the mean of all its robots) at every tick."""
        return np.asarray(self.metrics.centre_path)

    @property
    def tracks(self) -> tuple[np.ndarray, ...]:
        """Each formation's centre path, stretch by stretch (two while split)."""
        return tuple(np.asarray(track) for track in self.metrics.tracks)


def run_episode(
    scenario: Scenario,
    seed: int | None = None,
    progress: bool = False,
    observer=None,
    explorer_factory=None,
    stop=None,
    control: str = "auto",
    policy=None,
) -> RunResult:
    """Run the scenario to its end (goal or time cap) and summarise it.

    `observer` (e.g. socs_mj.io.log.LogWriter) sees every control tick, the state
    after reset included, through `observer.on_tick(task, physics)`, and the summary
    through `observer.close(summary)`, which runs even when the run fails.
    `explorer_factory` picks the temporary goals (socs_mj.control.controller).
    `stop()`, asked after every tick (once the observer has seen it), ends the run
    there when true: a signal handler that sets a flag stops a run between ticks, so
    its log and summary end on the same state. Ctrl-C ends it too, wherever it is.
    Either way the result, marked `interrupted`, covers the run so far. A run whose
    physics breaks down ends as well, its `fault` named in the summary.
    `control` is the action mode (socs_mj.env.modes) and `policy` a factory,
    `policy(env)`, of the callable from each TimeStep to its action; a policy that
    fails (raises, or breaks the action spec) ends the run, its `policy_error` named
    in the summary. Without a policy, a mode runs the built-in model's
    (socs_mj.env.policies).
    """
    env = environment(scenario, seed, explorer_factory, control=control)
    ending = _Ending()
    act, driven = _driver(control, policy, env, ending)
    first = env.reset()  # after the policy is made: it may report its flock to the task
    task, physics = env.task, env.physics
    start = physics.particle_xy().copy()
    summary: dict | None = None
    try:
        _roll(env, first, act, observer, (progress, stop or _never), ending)
    finally:
        if observer is not None:
            try:
                summary = _final_summary(task, physics, ending, driven)
            except Exception:  # the run failed too badly to summarise; still close the log
                summary = None
            observer.close(summary)
    summary = summary or _final_summary(task, physics, ending, driven)
    cells, cell = _sensed(task)
    return RunResult(
        scenario=scenario,
        summary=summary,
        metrics=task.metrics,
        particles_start=start,
        particles_end=physics.particle_xy().copy(),
        robots_end=physics.robot_xy().copy(),
        sensed_cells=cells,
        cell=cell,
        interrupted=ending.interrupted,
        policy_error=ending.policy_error,
        stuck_at=places(task.events, "stuck"),
        particles_sensed=None if task.controller is None else task.controller.memory.ever_sensed,
    )


def _sensed(task) -> tuple[np.ndarray, float]:
    """The mapped obstacle cells and their size; none without a controller to map them
    (velocity mode under a policy of one's own)."""
    if task.controller is None:
        return np.zeros((0, task.scenario.dims)), 1.0
    return task.controller.map.obstacle_points(), task.controller.map.cell


@dataclass
class _Ending:
    """How a run ended early, if it did: interrupted, or a physics error's message."""

    interrupted: bool = False
    physics_error: str = ""
    policy_error: str = ""


def _never() -> bool:
    return False


def _roll(env, first, act, observer, watch, ending: _Ending) -> None:
    """Step until the episode ends, `stop()`, Ctrl-C, a physics error or a failed
    policy (`act`, None in auto mode); `watch` is (progress bar shown, stop)."""
    task, physics = env.task, env.physics
    progress, stop = watch
    limit = 2 * task.scenario.supervisor.t_max
    try:
        if observer is not None:
            observer.on_tick(task, physics)
            if act is not None:
                env.on_tick = observer.on_tick  # a step may take several ticks
        if ending.policy_error:
            return
        step = first
        with tqdm(total=round(limit), unit="sim s", disable=not progress, leave=False) as bar:
            while not stop():
                step = env.step() if act is None else env.step(act(step))
                if observer is not None and act is None:
                    observer.on_tick(task, physics)
                if step.last():
                    return
                bar.update(round(physics.time()) - bar.n)
        ending.interrupted = True
    except KeyboardInterrupt:
        ending.interrupted = True
    except PhysicsError as error:
        ending.physics_error = str(error).splitlines()[0] if str(error) else "PhysicsError"
    except PolicyError as error:
        ending.policy_error = str(error).splitlines()[0] if str(error) else "PolicyError"


def _driver(control: str, policy, env, ending: _Ending) -> tuple:
    """The mode's acting policy (None in auto, or if making it failed: `ending` says
    why), and what drove the run for its summary (nothing in auto)."""
    if control == "auto":
        return None, {}
    policy = policy or BUILT_IN[control]
    driven = {"control": control, "policy": factory_name(policy)}
    try:
        return acting(policy, env), driven
    except PolicyError as error:
        ending.policy_error = str(error)
        return None, driven


def acting(policy, env):
    """The policy `policy(env)` makes, whose every failure is a PolicyError naming it."""
    try:
        act = policy(env)
    except Exception as error:
        raise PolicyError(f"making the policy failed: {error_line(error)}") from error

    def checked(step):
        try:
            return act(step)
        except Exception as error:
            raise PolicyError(f"the policy raised {error_line(error)}") from error

    return checked


def physics_fault(summary: dict, physics_error: str = "") -> str | None:
    """Why a run's physics cannot be trusted, or None: MuJoCo gave up on its state,
    a position became non-finite, or a robot sank deeper than MAX_PENETRATION_M into
    an obstacle or wall."""
    if physics_error:
        return f"the physics became invalid: {physics_error}"
    if summary.get("nonfinite"):
        return "a robot or particle position became non-finite"
    depth = summary.get("max_penetration_m") or 0.0
    if depth > MAX_PENETRATION_M:
        return (
            f"a robot penetrated an obstacle or wall by {depth:.3g} m "
            f"(more than {MAX_PENETRATION_M:g} m)"
        )
    return None


def _final_summary(task, physics, ending: _Ending, driven: dict) -> dict:
    summary = {**task.summary(physics), **driven}
    if ending.interrupted:
        summary["interrupted"] = True
    if ending.policy_error:
        summary["policy_error"] = ending.policy_error
    fault = physics_fault(summary, ending.physics_error)
    if fault:
        summary["fault"] = fault
    return summary
