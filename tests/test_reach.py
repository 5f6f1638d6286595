"""Reachability: the loader refuses a goal no robot can reach or one on the depot, gaps a
robot fits through stay open, and particles out of every robot's reach are found."""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pytest
from test_scenario import mutated, write

from socs_mj.config import (
    Obstacle,
    ScenarioError,
    goal_reachable,
    load_scenario,
    parse_scenario,
    reach_map,
    reachable_points,
    unreachable_particles,
)

ARENA = {
    "name": "reach",
    "arena": {"size": [10.0, 10.0]},
    "robots": {"count": 3},
    "depot": {"center": [1.5, 1.5], "size": [2.0, 2.0]},
    "goal": {"center": [8.0, 8.0], "radius": 1.0},
}
ROBOT = 0.15  # the default robot radius


def box(x0, y0, x1, y1) -> list[list[float]]:
    return [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]


def wall_with_gap(gap: float, at: float = 5.0, y: float = 5.0) -> list[dict]:
    """A wall across the arena at x = at, open between y and y + gap."""
    return [{"polygon": box(at, 0.0, at + 0.3, y)}, {"polygon": box(at, y + gap, at + 0.3, 10.0)}]


def refusal(tmp_path, changes: dict, base=ARENA) -> str:
    """The one line the loader refuses the changed arena with."""
    path = write(tmp_path, mutated(changes, base))
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"{path}: ")
    return message.removeprefix(f"{path}: ")


def loads(tmp_path, changes: dict, base=ARENA):
    return load_scenario(write(tmp_path, mutated(changes, base)))


SEALED_DEPOT = [{"polygon": [[3, 0], [3.3, 0], [3.3, 3.3], [0, 3.3], [0, 3], [3, 3]]}]
FENCED_GOAL = [
    {"polygon": box(6.5, 6.5, 9.5, 6.7)},
    {"polygon": box(6.5, 9.3, 9.5, 9.5)},
    {"polygon": box(6.5, 6.7, 6.7, 9.3)},
    {"polygon": box(9.3, 6.7, 9.5, 9.3)},
]


@pytest.mark.parametrize(
    "obstacles",
    [SEALED_DEPOT, FENCED_GOAL, wall_with_gap(0.1), wall_with_gap(0.18)],
    ids=["sealed depot", "fenced goal", "0.1 m gap", "0.18 m gap"],
)
def test_a_goal_no_robot_can_reach_is_refused(tmp_path, obstacles):
    message = refusal(tmp_path, {"obstacles": obstacles})
    assert message.startswith("[goal] center: goal (8, 8) cannot be reached from the depot")


@pytest.mark.parametrize("gap", [0.3, 0.31, 0.5, 2.0])
@pytest.mark.parametrize("offset", [0.0, 0.013, 0.037, 0.061])
def test_a_gap_a_robot_fits_through_is_open(tmp_path, gap, offset):
    s = loads(tmp_path, {"obstacles": wall_with_gap(gap, 5.0 + offset, 5.0 + offset)})
    assert goal_reachable(s, ROBOT)


def corner_wall(b: float, c: float, gap: float) -> list[dict]:
    """A 0.3 m thick wall cutting off the depot's corner along (0, b)-(c, 0), with a gap
    of `gap` across its middle (faces square to the wall)."""
    a0, a1 = np.array([0.0, b]), np.array([c, 0.0])
    along = (a1 - a0) / np.linalg.norm(a1 - a0)
    out = np.array([-along[1], along[0]])  # (b, c) / |(b, c)|: away from the corner
    grow = 1 + 0.3 / (b * c / np.hypot(b, c))  # the line scaled from the corner, 0.3 m out
    cut0, cut1 = (a0 + a1) / 2 - gap / 2 * along, (a0 + a1) / 2 + gap / 2 * along
    pieces = (
        [a0, cut0, cut0 + 0.3 * out, a0 * grow],
        [cut1, a1, a1 * grow, cut1 + 0.3 * out],
    )
    return [{"polygon": [[round(float(v), 9) for v in p] for p in piece]} for piece in pieces]


@pytest.mark.parametrize(("b", "c"), [(4.0, 8.0), (4.0, 6.0), (5.0, 5.0), (6.0, 4.0)])
def test_a_slanted_gap_two_radii_wide_is_open_and_a_narrower_one_is_shut(tmp_path, b, c):
    depot = {"depot.center": [1.0, 1.0], "depot.size": [1.2, 1.2]}
    wide = loads(tmp_path, {**depot, "obstacles": corner_wall(b, c, 2 * ROBOT)})
    assert goal_reachable(wide, ROBOT)
    refusal(tmp_path, {**depot, "obstacles": corner_wall(b, c, 1.2 * ROBOT)})


def test_a_goal_overlapping_the_depot_is_refused(tmp_path):
    on_depot = refusal(tmp_path, {"goal.center": [1.5, 1.5]})
    assert on_depot.startswith("[goal] center: goal (radius 1) overlaps the depot (0.5, 0.5)")
    assert refusal(tmp_path, {"goal.center": [3.4, 1.5]}).startswith("[goal] center: goal")
    assert loads(tmp_path, {"goal.center": [3.6, 3.6]})


MINIMAL_3D = {
    **ARENA,
    "dims": 3,
    "arena": {"size": [10.0, 10.0, 4.0]},
    "depot": {"center": [1.5, 1.5, 3.5], "size": [2.0, 2.0, 0.5]},
    "goal": {"center": [8.0, 8.0, 3.0], "radius": 1.0},
}


def test_3d_a_ball_passes_over_a_low_rock_and_not_through_a_full_wall(tmp_path):
    low = [{"polygon": box(5.0, 0.0, 5.3, 10.0), "z": [0.0, 3.6]}]
    assert loads(tmp_path, {"obstacles": low}, MINIMAL_3D)
    high = [{"polygon": box(5.0, 0.0, 5.3, 10.0), "z": [0.0, 3.8]}]
    message = refusal(tmp_path, {"obstacles": high}, MINIMAL_3D)
    assert message.startswith("[goal] center: goal (8, 8, 3) cannot be reached")


def test_3d_a_depot_the_robots_stick_out_of_is_refused(tmp_path):
    at_the_surface = {"depot.center": [1.5, 1.5, 3.95], "depot.size": [2.0, 2.0, 0.1]}
    message = refusal(tmp_path, at_the_surface, MINIMAL_3D)
    assert message.startswith("[depot] center: no room in the depot for a robot of radius 0.15")


def test_3d_a_ball_passes_under_a_floating_slab(tmp_path):
    slab = [{"polygon": box(5.0, 0.0, 5.3, 10.0), "z": [0.4, 4.0]}]
    s = loads(tmp_path, {"obstacles": slab}, MINIMAL_3D)
    assert len(reach_map(s, ROBOT).layers) >= 2


def test_unreachable_particles_are_the_ones_in_a_sealed_pocket(tmp_path):
    ring = [
        {"polygon": box(5.0, 2.0, 7.0, 2.2)},
        {"polygon": box(5.0, 3.8, 7.0, 4.0)},
        {"polygon": box(5.0, 2.2, 5.2, 3.8)},
        {"polygon": box(6.8, 2.2, 7.0, 3.8)},
    ]
    s = loads(tmp_path, {"obstacles": ring})
    particles = np.array([[6.0, 3.0], [3.0, 8.0], [0.07, 9.93], [5.1, 5.0]])
    assert unreachable_particles(s, particles).tolist() == [True, False, False, False]
    assert reachable_points(s, particles, 0.3).tolist() == [False, True, True, True]


def test_a_large_arena_is_fast():
    rng = np.random.default_rng(0)
    s = parse_scenario(
        'name = "big"\n[arena]\nsize = [40.0, 40.0]\n[robots]\ncount = 30\n'
        "[depot]\ncenter = [2.0, 2.0]\nsize = [3.0, 3.0]\n[goal]\ncenter = [37.0, 37.0]\n"
        "radius = 2.0\n"
    )
    corners = rng.uniform(6, 32, (30, 2))
    blocks = tuple(
        Obstacle(polygon=tuple(map(tuple, box(x, y, x + 1.2, y + 0.8)))) for x, y in corners
    )
    s = dataclasses.replace(s, obstacles=blocks)
    start = time.perf_counter()
    rmap = reach_map(s, ROBOT)
    assert time.perf_counter() - start < 0.1
    assert rmap.cell == ROBOT / 2 and rmap.reachable.any()
