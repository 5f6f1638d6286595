"""Roll out one episode without a viewer and collect what the CLI reports."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from socs_mj.plots import RunPicture
from socs_mj.scenario import Scenario
from socs_mj.task import environment


@dataclass
class RunResult:
    summary: dict
    picture: RunPicture
    interrupted: bool = False  # Ctrl-C ended the run early; summary and log cover it so far


def run_episode(
    scenario: Scenario,
    seed: int | None = None,
    progress: bool = False,
    observer=None,
    explorer_factory=None,
) -> RunResult:
    """Run the scenario to its end (goal or time cap) and summarise it.

    `observer` (e.g. socs_mj.mcaplog.LogWriter) sees every control tick, the state
    after reset included, through `observer.on_tick(task, physics)`, and the summary
    through `observer.close(summary)`, which runs even when the run fails.
    `explorer_factory` picks the temporary goals (socs_mj.controller.FlockController). Ctrl-C
    ends the run early: the result, marked `interrupted`, covers the run so far.
    """
    env = environment(scenario, seed, explorer_factory)
    env.reset()
    task, physics = env.task, env.physics
    start = physics.particle_xy().copy()
    limit = 2 * scenario.supervisor.t_max
    summary: dict | None = None
    interrupted = False
    try:
        if observer is not None:
            observer.on_tick(task, physics)
        with tqdm(total=round(limit), unit="sim s", disable=not progress, leave=False) as bar:
            step = env.step()
            while True:
                if observer is not None:
                    observer.on_tick(task, physics)
                if step.last():
                    break
                step = env.step()
                bar.update(round(physics.time()) - bar.n)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if observer is not None:
            try:
                summary = _final_summary(task, physics, interrupted)
            except Exception:  # the run failed too badly to summarise; still close the log
                summary = None
            observer.close(summary)
    summary = summary or _final_summary(task, physics, interrupted)
    picture = _picture(scenario, task, physics, start, summary)
    return RunResult(summary, picture, interrupted)


def _final_summary(task, physics, interrupted: bool) -> dict:
    summary = task.summary(physics)
    if interrupted:
        summary["interrupted"] = True
    return summary


def run_title(scenario: Scenario, summary: dict) -> str:
    """The run picture's title line."""
    return (
        f"{scenario.name}  seed {summary['seed']}:  {summary['particles_delivered']}/"
        f"{summary['particles_total']} delivered, net {summary['net_score']:.1f}, "
        f"{summary['finish_time_s']:.0f} s, {summary['robots_used']} robots"
    )


def _picture(scenario: Scenario, task, physics, start: np.ndarray, summary: dict) -> RunPicture:
    metrics, controller = task.metrics, task.controller
    end = physics.particle_xy().copy()
    title = run_title(scenario, summary)
    return RunPicture(
        scenario=scenario,
        centre_path=np.asarray(metrics.centre_path),
        tracks=tuple(np.asarray(track) for track in metrics.tracks),
        temporary_goals=np.asarray(summary["temporary_goal_positions"]).reshape(-1, scenario.dims),
        sensed_cells=controller.map.obstacle_points(),
        cell=controller.map.cell,
        particles_start=start,
        particles_end=end,
        delivered=metrics.in_goal(end),
        collected=metrics.ever_collected.copy(),
        robots_end=physics.robot_xy().copy(),
        title=title,
    )
