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
    ax.scatter(
        *picture.robots_end[:, a].T,
        s=28,
        color="royalblue",
        edgecolor="k",
        lw=0.5,
        label="robots (end)",
        zorder=6,
    )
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
    ax.scatter(
        *end[picture.delivered].T,
        s=14,
        color="forestgreen",
        edgecolor="k",
        lw=0.3,
        label="delivered",
        zorder=5,
    )
