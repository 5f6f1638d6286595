"""`socs replay`: a run's summary, pictures, video and re-simulation check from its MCAP log.

The summary is rebuilt from the per-tick state in the log with the same metrics code
the run used (socs_mj.metrics), so it also exists for a log cut short by a killed
run; a complete log also carries the run's own summary, and the two must agree.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from types import SimpleNamespace

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from socs_mj.mcaplog import LogError, RunLog, read_log, salvage  # noqa: E402
from socs_mj.metrics import EpisodeMetrics, summary  # noqa: E402
from socs_mj.plots import RunPicture, draw_run  # noqa: E402
from socs_mj.scenario import Scenario  # noqa: E402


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
    goals = [e["data"]["origin"] for e in log.events if e["kind"] == "temporary_goal"]
    state = SimpleNamespace(
        temporary_goals=[SimpleNamespace(origin=np.asarray(g, dtype=float)) for g in goals],
        collected=last["Q"],
        exploit_time=last["exploit_time"],
        exploit_reason=last["exploit_reason"],
        events=[(e["t"], e["kind"], e["data"]) for e in log.events],
    )
    return summary(metrics, state, dict(last["warnings"])), metrics


def log_summary(log: RunLog) -> dict:
    """The run's summary: as written at its end, or rebuilt from the ticks of a cut log."""
    return log.summary if log.summary is not None else recompute(log)[0]


def picture(log: RunLog) -> RunPicture:
    """The Figure-9 picture of the logged run (the same as the run's own run.png)."""
    from socs_mj.runner import run_title

    scenario = log.scenario()
    result, metrics = recompute(log, scenario)
    shown = log_summary(log)
    cells, cell = log.obstacle_cells()
    end = log.particle_xy[-1]
    return RunPicture(
        scenario=scenario,
        centre_path=np.asarray(metrics.centre_path),
        tracks=tuple(np.asarray(track) for track in metrics.tracks),
        temporary_goals=np.asarray(result["temporary_goal_positions"]).reshape(-1, scenario.dims),
        sensed_cells=(cells + 0.5) * cell,
        cell=cell,
        particles_start=log.particle_xy[0],
        particles_end=end,
        delivered=metrics.in_goal(end),
        collected=metrics.ever_collected.copy(),
        robots_end=log.robot_xy[-1],
        title=run_title(scenario, shown),
    )


def draw_timeseries(log: RunLog, path: str | Path) -> None:
    """Q, D, D_C and FD (with the threshold alpha) against time, and the behaviour."""
    scenario = log.scenario()
    t = log.times
    col = {key: np.array([f[key] for f in log.flock], dtype=float) for key in ("Q", "D", "D_C")}
    fd = np.array([f["FD"] for f in log.flock], dtype=float)
    capacity = np.array([f["C"] for f in log.flock], dtype=float)
    exploiting = np.array([f["behaviour_code"] for f in log.flock], dtype=float)
    fig, axes = plt.subplots(
        4, 1, figsize=(8, 8.5), sharex=True, gridspec_kw={"height_ratios": [2, 2, 2, 0.8]}
    )
    ax = axes[0]
    ax.plot(t, col["Q"], color="darkorange", label="Q(t) caged")
    ax.plot(t, capacity, color="0.4", ls="--", label="C(n) capacity")
    ax.set_ylabel("particles")
    ax.legend(loc="upper left", fontsize=8)
    ax = axes[1]
    ax.plot(t, col["D"], color="navy", label="D(t) distance to goal")
    ax.plot(t, col["D_C"], color="crimson", label="D_C(t) critical distance")
    ax.set_ylabel("m")
    ax.legend(loc="upper right", fontsize=8)
    ax = axes[2]
    ax.plot(t, fd, color="darkviolet", label="FD(t)")
    if scenario.supervisor.kind == "fuzzy":
        alpha = scenario.supervisor.alpha
        ax.axhline(alpha, color="k", ls=":", label=f"α = {alpha:g}")
    ax.set_ylim(-0.05, 1.05)
    ax.set_ylabel("FD")
    ax.legend(loc="upper right", fontsize=8)
    ax = axes[3]
    ax.fill_between(t, 0, exploiting, step="post", color="seagreen", alpha=0.6)
    ax.set_yticks([0, 1], ["explore", "exploit"])
    ax.set_ylim(-0.1, 1.1)
    ax.set_xlabel("simulated time (s)")
    for ax in axes:
        ax.grid(alpha=0.3)
    for event in log.events:
        if event["kind"] == "temporary_goal":
            axes[3].axvline(event["t"], color="darkviolet", lw=0.6, alpha=0.7)
    axes[0].set_title(f"{scenario.name}  seed {log.seed}: supervisor inputs and behaviour")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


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


def verify(log: RunLog) -> tuple[bool, str]:
    """Re-simulate the logged scenario and seed; (identical, one-line explanation)."""
    from socs_mj.runner import run_episode

    comparer = _Comparer(log)
    result = run_episode(log.scenario(), log.seed, observer=comparer)
    if comparer.mismatch:
        return False, comparer.mismatch
    if log.complete and comparer.tick != log.ticks:
        return False, f"re-simulation has {comparer.tick} ticks, the log {log.ticks}"
    if log.summary is not None and result.summary != log.summary:
        keys = [k for k in log.summary if result.summary.get(k) != log.summary[k]]
        return False, f"summaries differ in {', '.join(keys)}"
    return True, f"{log.ticks} ticks identical to the re-simulation"


def replay_main(args) -> int:
    """The `socs replay` command."""
    log = read_log(args.log)
    if not log.complete:
        last = f"{log.times[-1]:.1f}" if log.ticks else "0"
        print(
            f"socs replay: {args.log} was cut short ({log.error or 'no index'}); salvaged "
            f"{log.ticks} ticks up to t = {last} s",
            file=sys.stderr,
        )
    result = log_summary(log)
    if args.repair:
        kept = salvage(args.log, args.repair)
        print(f"socs replay: wrote {args.repair} ({kept} messages)", file=sys.stderr)
    if args.plot:
        draw_run(picture(log), args.plot)
    if args.timeseries:
        draw_timeseries(log, args.timeseries)
    if args.video:
        from socs_mj.render import RenderUnavailable, render_video

        try:
            stats = render_video(log, args.video, fps=args.fps)
        except RenderUnavailable as err:
            print(f"socs replay: --video: {err}", file=sys.stderr)
            return 1
        print(
            f"socs replay: wrote {args.video}: {stats['frames']} frames in {stats['wall_s']:.1f} s "
            f"({stats['frames_per_s']:.0f} frames/s)",
            file=sys.stderr,
        )
    status = 0
    if args.verify:
        same, why = verify(log)
        print(f"socs replay: verify {'passed' if same else 'FAILED'}: {why}", file=sys.stderr)
        status = 0 if same else 1
    if args.json:
        print(json.dumps(result))
    else:
        width = max(len(key) for key in result)
        for key, value in result.items():
            print(f"{key:<{width}}  {value}")
    return status
