"""Replaying a run from its MCAP log: its summary, the run it describes, and a
re-simulation check.

The summary is rebuilt from the per-tick state in the log with the same metrics code
the run used (socs_mj.env.metrics), so it also exists for a log cut short by a killed
run; a complete log also carries the run's own summary, and the two must agree.
"""

from __future__ import annotations

import numpy as np

from socs_mj.config import Scenario
from socs_mj.control.state import FlockOutcome
from socs_mj.core.events import Event, places
from socs_mj.env.metrics import EpisodeMetrics, summary
from socs_mj.env.policies import factory_named
from socs_mj.env.rollout import RunResult, run_episode
from socs_mj.io.log import LogError, RunLog


def recompute(log: RunLog, scenario: Scenario | None = None) -> tuple[dict, EpisodeMetrics]:
    """The summary from the logged ticks alone, and the metrics that produced it."""
    scenario = scenario or log.scenario()
    if log.ticks == 0:
        raise LogError(f"{log.path}: the log holds no complete control tick")
    metrics = EpisodeMetrics(scenario, log.seed)
    for t, robots, tick, particles in zip(
        log.times, log.robot_xy, log.flock, log.particle_xy, strict=True
    ):
        groups = [np.asarray(g, dtype=int) for g in tick.get("groups", [tick["members"]])]
        holding = not tick.get("transition", True)
        metrics.update(float(t), robots, groups, particles, tick["max_penetration_m"], holding)
    metrics.reached_goal = metrics.centre_in_goal()
    last = log.flock[-1]
    events = _events(log)
    goals = [e.data["origin"] for e in events if e.kind == "temporary_goal"]
    outcome = FlockOutcome(
        tuple(np.asarray(g, dtype=float) for g in goals),
        last["Q"],
        last["exploit_time"],
        last["exploit_reason"],
    )
    return summary(metrics, outcome, events, dict(last["warnings"])), metrics


def _events(log: RunLog) -> list[Event]:
    return [Event(e["t"], e["kind"], e["data"]) for e in log.events]


def log_summary(log: RunLog) -> dict:
    """The run's summary: as written at its end, or rebuilt from the ticks of a cut log."""
    return log.summary if log.summary is not None else recompute(log)[0]


def replayed_run(log: RunLog) -> RunResult:
    """The logged run as a RunResult, as `socs run` made it (the run picture draws it)."""
    scenario = log.scenario()
    _, metrics = recompute(log, scenario)
    cells, cell = log.obstacle_cells()
    return RunResult(
        scenario=scenario,
        summary=log_summary(log),
        metrics=metrics,
        particles_start=log.particle_xy[0],
        particles_end=log.particle_xy[-1],
        robots_end=log.robot_xy[-1],
        sensed_cells=(cells + 0.5) * cell,
        cell=cell,
        stuck_at=places(_events(log), "stuck"),
    )


class _Comparer:
    """Run observer that checks each re-simulated tick against the logged one."""

    def __init__(self, log: RunLog):
        self.log = log
        self.tick = 0
        self.mismatch: str | None = None

    def on_tick(self, task, physics) -> None:
        i = self.tick
        self.tick += 1
        if self.mismatch is not None or i >= self.log.ticks:
            return
        log = self.log
        checks = (
            ("time", np.array(physics.time()), log.times[i]),
            ("robot positions", physics.robot_qpos, log.robot_xy[i]),
            ("robot velocities", physics.robot_qvel, log.robot_vel[i]),
            ("particle positions", physics.particle_qpos, log.particle_xy[i]),
            ("flock members", np.asarray(task.controller.state.members), log.flock[i]["members"]),
        )
        for name, now, logged in checks:
            if not np.array_equal(now, logged):
                self.mismatch = f"{name} differ at tick {i} (t={float(log.times[i]):.2f} s)"
                return

    def close(self, summary) -> None:
        self.summary = summary


def _driver(summary: dict | None) -> tuple[str, object]:
    """The action mode and policy factory of a logged run (auto, None for the built-in
    model); ValueError if its policy cannot be imported here."""
    if not summary or "control" not in summary:
        return "auto", None
    return summary["control"], factory_named(summary["policy"])


def verify(log: RunLog) -> tuple[bool, str]:
    """Re-simulate the logged scenario and seed; (identical, one-line explanation).

    A run an outside policy drove (`control` and `policy` in its summary) is re-run
    with that policy, imported again by its name. A log that ends early (an
    interrupted run, or one cut short) is re-simulated only up to its last tick, so
    its ticks, and an interrupted run's summary, are compared with a re-simulation
    stopped at the same tick; the first difference stops it too.
    """
    comparer = _Comparer(log)
    finished = log.complete and log.summary is not None and not log.summary.get("interrupted")

    def stop() -> bool:  # on the first difference, or at the last tick of a log ended early
        return comparer.mismatch is not None or (not finished and comparer.tick >= log.ticks)

    try:
        control, policy = _driver(log.summary)
    except ValueError as error:
        return False, f"cannot re-run the policy that drove the run: {error}"
    result = run_episode(
        log.scenario(), log.seed, observer=comparer, stop=stop, control=control, policy=policy
    )
    if comparer.mismatch:
        return False, comparer.mismatch
    if comparer.tick != log.ticks:
        return False, f"re-simulation has {comparer.tick} ticks, the log {log.ticks}"
    if log.summary is not None and result.summary != log.summary:
        keys = [k for k in log.summary if result.summary.get(k) != log.summary[k]]
        return False, f"summaries differ in {', '.join(keys)}"
    return True, f"{log.ticks} ticks identical to the re-simulation"
