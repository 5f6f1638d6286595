"""Figure-9-style picture of a run: workspace, sensed obstacles, path, goals, particles."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle, Polygon, Rectangle  # noqa: E402

from socs_mj.scenario import Scenario  # noqa: E402


@dataclass(frozen=True)
class RunPicture:
    """Everything the run picture shows, independent of where it came from (run or log)."""

    scenario: Scenario
    centre_path: np.ndarray  # (T, 2) flock centre
    temporary_goals: np.ndarray  # (G, 2) in the order chosen
    sensed_cells: np.ndarray  # (K, 2) centres of mapped obstacle cells
    cell: float
    particles_start: np.ndarray  # (M, 2)
    particles_end: np.ndarray  # (M, 2)
    delivered: np.ndarray  # (M,) bool
    collected: np.ndarray  # (M,) bool, ever caged
    robots_end: np.ndarray  # (N, 2)
    title: str


def draw_run(picture: RunPicture, path: str | Path) -> None:
    """Write the picture to `path` (PNG)."""
    s = picture.scenario
    fig, ax = plt.subplots(figsize=(7.5, 7.5 * s.arena.size[1] / s.arena.size[0]))
    _draw_workspace(ax, s)
    if len(picture.sensed_cells):
        ax.scatter(
            *picture.sensed_cells.T,
            s=4,
            marker="s",
            color="crimson",
            label="sensed obstacle",
            zorder=3,
        )
    ax.plot(*picture.centre_path.T, color="navy", lw=1.6, label="flock centre path", zorder=4)
    _draw_particles(ax, picture)
    ax.scatter(
        *picture.robots_end.T,
        s=28,
        color="royalblue",
        edgecolor="k",
        lw=0.5,
        label="robots (end)",
        zorder=6,
    )
    for index, goal in enumerate(picture.temporary_goals, start=1):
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
    ax.set_xlim(0, s.arena.size[0])
    ax.set_ylim(0, s.arena.size[1])
    ax.set_aspect("equal")
    ax.set_title(picture.title, fontsize=10)
    ax.legend(loc="upper left", fontsize=7, framealpha=0.85, bbox_to_anchor=(1.01, 1.0))
    fig.savefig(path, dpi=130, bbox_inches="tight")
    plt.close(fig)


def _draw_workspace(ax, s: Scenario) -> None:
    for obstacle in s.obstacles:
        ax.add_patch(Polygon(obstacle.polygon, closed=True, fc="0.82", ec="0.55", lw=1, zorder=1))
    ax.add_patch(
        Circle(s.goal.center[:2], s.goal.radius, fc="palegreen", ec="green", lw=1.5, zorder=1)
    )
    ax.text(
        *s.goal.center[:2],
        "goal",
        ha="center",
        va="center",
        color="darkgreen",
        fontsize=9,
        zorder=2,
    )
    (dx, dy), (sx, sy) = s.depot.center[:2], s.depot.size[:2]
    ax.add_patch(
        Rectangle((dx - sx / 2, dy - sy / 2), sx, sy, fc="lightsteelblue", ec="steelblue", zorder=1)
    )
    ax.text(dx, dy + sy / 2 + 0.25, "depot", ha="center", color="steelblue", fontsize=9)


def _draw_particles(ax, picture: RunPicture) -> None:
    left = ~picture.delivered
    ax.scatter(*picture.particles_start.T, s=6, color="0.7", label="particles (start)", zorder=2)
    ax.scatter(
        *picture.particles_end[left].T, s=12, color="darkorange", label="left behind", zorder=5
    )
    ax.scatter(
        *picture.particles_end[picture.delivered].T,
        s=14,
        color="forestgreen",
        edgecolor="k",
        lw=0.3,
        label="delivered",
        zorder=5,
    )
