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


def run_episode(scenario: Scenario, seed: int | None = None, progress: bool = False) -> RunResult:
    """Run the scenario to its end (goal or time cap) and summarise it."""
    env = environment(scenario, seed)
    env.reset()
    task, physics = env.task, env.physics
    start = physics.particle_xy().copy()
    limit = 2 * scenario.supervisor.t_max
    with tqdm(total=round(limit), unit="sim s", disable=not progress, leave=False) as bar:
        step = env.step()
        while not step.last():
            step = env.step()
            bar.update(round(physics.time()) - bar.n)
    summary = task.summary(physics)
    return RunResult(summary, _picture(scenario, task, physics, start, summary))


def _picture(scenario: Scenario, task, physics, start: np.ndarray, summary: dict) -> RunPicture:
    metrics, controller = task.metrics, task.controller
    end = physics.particle_xy().copy()
    title = (
        f"{scenario.name}  seed {summary['seed']}:  {summary['particles_delivered']}/"
        f"{summary['particles_total']} delivered, net {summary['net_score']:.1f}, "
        f"{summary['finish_time_s']:.0f} s, {summary['robots_used']} robots"
    )
    return RunPicture(
        scenario=scenario,
        centre_path=np.asarray(metrics.centre_path),
        temporary_goals=np.asarray(summary["temporary_goal_positions"]).reshape(-1, 2),
        sensed_cells=controller.map.obstacle_points(),
        cell=controller.map.cell,
        particles_start=start,
        particles_end=end,
        delivered=metrics.in_goal(end),
        collected=metrics.ever_collected.copy(),
        robots_end=physics.robot_xy().copy(),
        title=title,
    )
