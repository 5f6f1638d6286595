"""Roll out one episode without a viewer and collect what the CLI reports."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from socs_mj.config import Scenario
from socs_mj.env.metrics import EpisodeMetrics
from socs_mj.env.task import environment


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
) -> RunResult:
    """Run the scenario to its end (goal or time cap) and summarise it.

    `observer` (e.g. socs_mj.io.log.LogWriter) sees every control tick, the state
    after reset included, through `observer.on_tick(task, physics)`, and the summary
    through `observer.close(summary)`, which runs even when the run fails.
    `explorer_factory` picks the temporary goals (socs_mj.control.controller). Ctrl-C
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
    shared_map = task.controller.map
    return RunResult(
        scenario=scenario,
        summary=summary,
        metrics=task.metrics,
        particles_start=start,
        particles_end=physics.particle_xy().copy(),
        robots_end=physics.robot_xy().copy(),
        sensed_cells=shared_map.obstacle_points(),
        cell=shared_map.cell,
        interrupted=interrupted,
    )


def _final_summary(task, physics, interrupted: bool) -> dict:
    summary = task.summary(physics)
    if interrupted:
        summary["interrupted"] = True
    return summary
