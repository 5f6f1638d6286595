"""Pictures of a run: the Figure-9-style workspace view (sensed obstacles, path, goals,
particles) and the time series of the supervisor's inputs, from a run or its log."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle, Polygon, Rectangle  # noqa: E402

from socs_mj.config import Scenario
from socs_mj.env.rollout import RunResult  # noqa: E402
from socs_mj.io.log import RunLog  # noqa: E402


@dataclass(frozen=True)
class RunPicture:
    """Everything the run picture shows, independent of where it came from (run or log)."""

    scenario: Scenario
    centre_path: np.ndarray  # (T, dims) flock centre: the mean of all its robots
    tracks: tuple[np.ndarray, ...]  # each formation's centre path (two while split)
    temporary_goals: np.ndarray  # (G, dims) in the order chosen
    sensed_cells: np.ndarray  # (K, dims) centres of mapped obstacle cells
    cell: float
    particles_start: np.ndarray  # (M, dims)
    particles_end: np.ndarray  # (M, dims)
    delivered: np.ndarray  # (M,) bool
    collected: np.ndarray  # (M,) bool, ever caged
    robots_end: np.ndarray  # (N, dims)
    title: str
    stuck_at: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # (S, 2)

    @classmethod
    def of_run(cls, result: RunResult) -> RunPicture:
        """The picture of a run, or of a log replayed as one (socs_mj.io.replay)."""
        scenario, metrics, summary = result.scenario, result.metrics, result.summary
        goals = np.asarray(summary["temporary_goal_positions"]).reshape(-1, scenario.dims)
        return cls(
            scenario=scenario,
            centre_path=result.centre_path,
            tracks=result.tracks,
            temporary_goals=goals,
            sensed_cells=result.sensed_cells,
            cell=result.cell,
            particles_start=result.particles_start,
            particles_end=result.particles_end,
            delivered=metrics.in_goal(result.particles_end),
            collected=metrics.ever_collected.copy(),
            robots_end=result.robots_end,
            title=run_title(scenario, summary),
            stuck_at=np.zeros((0, 2)) if result.stuck_at is None else result.stuck_at,
        )


def run_title(scenario: Scenario, summary: dict) -> str:
    """The run picture's title line."""
    return (
        f"{scenario.name}  seed {summary['seed']}:  {summary['particles_delivered']}/"
        f"{summary['particles_total']} delivered, net {summary['net_score']:.1f}, "
        f"{summary['finish_time_s']:.0f} s, {summary['robots_used']} robots"
    )


def draw_run(picture: RunPicture, path: str | Path) -> None:
    """Write the picture to `path` (PNG): the workspace from above and, in 3D, from the side."""
    s = picture.scenario
    if s.dims == 3:
        sx, sy, sz = s.arena.size
        fig, (top, side) = plt.subplots(
            2, 1, figsize=(7.5, 7.5 * (sy + sz) / sx + 0.8), height_ratios=[sy, sz]
        )
        views = ((top, (0, 1)), (side, (0, 2)))
    else:
        fig, ax = plt.subplots(figsize=(7.5, 7.5 * s.arena.size[1] / s.arena.size[0]))
        views = ((ax, (0, 1)),)
    for ax, axes in views:
        _draw_view(ax, picture, axes)
    views[0][0].set_title(picture.title, fontsize=10)
    views[0][0].legend(loc="upper left", fontsize=7, framealpha=0.85, bbox_to_anchor=(1.01, 1.0))
    fig.savefig(path, dpi=130, bbox_inches="tight")
    plt.close(fig)


def _draw_view(ax, picture: RunPicture, axes: tuple[int, int]) -> None:
    """One projection of the run onto the arena axes `axes` ((0, 1): from above)."""
    s = picture.scenario
    a = list(axes)
    if axes == (0, 1):
        _draw_workspace(ax, s)
    else:
        _draw_side(ax, s)
    cells = _inner_cells(picture)
    if len(cells):
        ax.scatter(
            *cells[:, a].T,
            s=4,
            marker="s",
            color="crimson",
            label="sensed obstacle",
            zorder=3,
        )
    for index, track in enumerate(picture.tracks):
        label = "flock centre path" if index == 0 else None
        ax.plot(*track[:, a].T, color="navy", lw=1.6, label=label, zorder=4)
    _draw_particles(ax, picture, a)
    _outlined(ax, picture.robots_end[:, a], 28, "royalblue", 0.5, "robots (end)", 6)
    _draw_goals(ax, picture, a)
    if axes == (0, 1):
        _draw_stuck(ax, picture)
    ax.set_xlim(0, s.arena.size[a[0]])
    ax.set_ylim(0, s.arena.size[a[1]])
    ax.set_aspect("equal")
    if s.dims == 3:
        ax.set_xlabel("x (m)", fontsize=8)
        ax.set_ylabel(f"{'xyz'[a[1]]} (m)", fontsize=8)
        ax.text(
            0.01,
            0.97,
            "top view" if a[1] == 1 else "side view",
            transform=ax.transAxes,
            va="top",
            fontsize=8,
            color="0.3",
            zorder=8,
        )


def _draw_goals(ax, picture: RunPicture, a: list[int]) -> None:
    """The temporary goals, numbered in the order the flock chose them."""
    for index, goal in enumerate(picture.temporary_goals[:, a], start=1):
        ax.annotate(
            str(index),
            goal,
            color="white",
            ha="center",
            va="center",
            fontsize=8,
            weight="bold",
            bbox=dict(boxstyle="circle,pad=0.25", fc="darkviolet", ec="none"),
            zorder=7,
        )
    ax.scatter([], [], s=60, color="darkviolet", label="temporary goals (in order)")


def _draw_stuck(ax, picture: RunPicture) -> None:
    """Where the flock was found stuck (control.stuck), from above."""
    if len(picture.stuck_at):
        _outlined(ax, picture.stuck_at, 70, "red", 0.5, "found stuck", 8, marker="X")


def _inner_cells(picture: RunPicture) -> np.ndarray:
    """The sensed cells to draw: in 3D the rocks only, not the seabed, surface and walls
    that would cover both views."""
    cells = picture.sensed_cells
    if picture.scenario.dims == 2 or not len(cells):
        return cells
    size = np.asarray(picture.scenario.arena.size)
    inside = np.all((cells > 1.5 * picture.cell) & (cells < size - 1.5 * picture.cell), axis=1)
    return cells[inside]


def _draw_workspace(ax, s: Scenario) -> None:
    for obstacle in s.obstacles:
        ax.add_patch(Polygon(obstacle.polygon, closed=True, fc="0.82", ec="0.55", lw=1, zorder=1))
    _draw_goal_and_depot(ax, s, [0, 1])


def _draw_side(ax, s: Scenario) -> None:
    """The side view (x, z): rocks as their x extent by z extent, seabed and surface."""
    for obstacle in s.obstacles:
        xs = [x for x, _ in obstacle.polygon]
        (z0, z1), x0 = obstacle.z, min(xs)
        ax.add_patch(Rectangle((x0, z0), max(xs) - x0, z1 - z0, fc="0.82", ec="0.55", zorder=1))
    sx, sz = s.arena.size[0], s.arena.size[2]
    ax.axhspan(0, 0.08, color="tan", zorder=1)
    ax.plot([0, sx], [sz, sz], color="steelblue", lw=2, zorder=1)
    ax.text(sx / 2, sz - 0.3, "surface", ha="center", va="top", color="steelblue", fontsize=8)
    _draw_goal_and_depot(ax, s, [0, 2])


def _draw_goal_and_depot(ax, s: Scenario, a: list[int]) -> None:
    centre = np.asarray(s.goal.center)[a]
    ax.add_patch(Circle(centre, s.goal.radius, fc="palegreen", ec="green", lw=1.5, zorder=1))
    ax.text(*centre, "goal", ha="center", va="center", color="darkgreen", fontsize=9, zorder=2)
    (dx, dy), (sx, sy) = np.asarray(s.depot.center)[a], np.asarray(s.depot.size)[a]
    ax.add_patch(
        Rectangle((dx - sx / 2, dy - sy / 2), sx, sy, fc="lightsteelblue", ec="steelblue", zorder=1)
    )
    ax.text(dx, dy + sy / 2 + 0.25, "depot", ha="center", color="steelblue", fontsize=9)


def _draw_particles(ax, picture: RunPicture, a: list[int]) -> None:
    left = ~picture.delivered
    start, end = picture.particles_start[:, a], picture.particles_end[:, a]
    ax.scatter(*start.T, s=6, color="0.7", label="particles (start)", zorder=2)
    ax.scatter(*end[left].T, s=12, color="darkorange", label="left behind", zorder=5)
    _outlined(ax, end[picture.delivered], 14, "forestgreen", 0.3, "delivered", 5)


def _outlined(
    ax, points: np.ndarray, size: float, color: str, edge: float, label, z, marker="o"
) -> None:
    """Marks with a thin black outline, which keeps them visible on any background."""
    ax.scatter(
        *points.T, s=size, color=color, marker=marker, edgecolor="k", lw=edge, label=label, zorder=z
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
