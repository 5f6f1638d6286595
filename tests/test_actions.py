"""Expansion, Deformation, Split and Merge: their geometry, their triggers, and whole
episodes on the scenarios made to need them (control.geometry.arc, control.actions,
control.deformation)."""

from __future__ import annotations

import itertools
import math
import statistics

import numpy as np
import pytest

from socs_mj.analysis.sweep import Run, execute
from socs_mj.config import load_scenario
from socs_mj.control import deformation
from socs_mj.control.actions import expansion, split_merge
from socs_mj.control.controller import FlockController
from socs_mj.control.exploration import TemporaryGoal
from socs_mj.control.geometry import arc as formation
from socs_mj.control.geometry.base import Sizing
from socs_mj.control.perception import SharedMap
from socs_mj.env.rollout import run_episode

SPAN = math.radians(240.0)
SIZING = Sizing(d_rmin=0.4, d_rmax=0.9, safety_radius=0.15, robot_radius=0.15, span=SPAN)


# ------------------------------------------------------------------ geometry
def test_undeformed_shape_is_the_circular_arc():
    centre = np.array([2.0, -1.0])
    assert np.array_equal(
        formation.shape_slots(centre, 0.7, 1.3, 1.3, 9, SPAN),
        formation.arc_slots(centre, 0.7, 1.3, 9, SPAN),
    )


@pytest.mark.parametrize("heading", [0.0, 1.2, -2.8])
def test_deformed_slots_lie_on_the_ellipse_at_equal_arc_length(heading):
    along, across, n = 2.4, 0.8, 9  # odd: the middle slot sits at the back
    centre = np.array([5.0, 3.0])
    slots = formation.shape_slots(centre, heading, along, across, n, SPAN)
    c, s = math.cos(heading), math.sin(heading)
    local = (slots - centre) @ np.array([[c, -s], [s, c]])
    assert np.allclose((local[:, 0] / along) ** 2 + (local[:, 1] / across) ** 2, 1.0, atol=2e-3)
    assert local[:, 0].min() == pytest.approx(-along, abs=1e-3)  # the back faces away
    assert np.abs(local[:, 1]).max() <= across + 1e-9
    # Equal arc length between neighbours: sample the ellipse finely between each pair.
    lengths = []
    for a, b in zip(local[:-1], local[1:], strict=True):
        ta, tb = np.arctan2(a[1] / across, a[0] / along), np.arctan2(b[1] / across, b[0] / along)
        ta, tb = np.unwrap([ta, tb])
        theta = np.linspace(ta, tb, 400)
        points = np.stack([along * np.cos(theta), across * np.sin(theta)], 1)
        lengths.append(np.hypot(*np.diff(points, axis=0).T).sum())
    assert np.ptp(lengths) < 0.02 * np.mean(lengths)
    total = formation.ellipse_arc_length(along, across, SPAN)
    assert sum(lengths) == pytest.approx(total, rel=5e-3)


@pytest.mark.parametrize(("load", "n", "across"), [(20, 10, 0.8), (30, 12, 1.0), (6, 6, 0.6)])
def test_stretched_arc_holds_its_load_within_the_spacing_limits(load, n, across):
    along, holds = formation.stretched_along(load, n, across, SIZING)
    assert holds
    assert along >= across
    needed = load * math.pi * 0.15**2 / formation.PACKING
    assert formation.shape_area(along, across, 0.15, 0.15, SPAN) >= needed * (1 - 1e-9)
    spacing = formation.ellipse_arc_length(along, across, SPAN) / (n - 1)
    assert SIZING.d_rmin - 1e-6 <= spacing <= SIZING.d_rmax + 1e-6


def test_too_heavy_a_load_cannot_be_stretched_through():
    along, holds = formation.stretched_along(60, 8, 0.6, SIZING)
    assert not holds
    spacing = formation.ellipse_arc_length(along, 0.6, SPAN) / 7
    assert spacing == pytest.approx(SIZING.d_rmax, rel=1e-3)  # capped at D_Rmax


def test_narrowest_across_is_the_feasibility_edge():
    widths = [formation.narrowest_across(q, 10, SIZING) for q in (5, 15, 25, 35)]
    assert widths == sorted(widths)
    for load in (15, 25, 35):
        edge = formation.narrowest_across(load, 10, SIZING)
        assert edge < formation.radius_for_load(load, 10, SIZING)
        assert formation.stretched_along(load, 10, edge + 1e-3, SIZING)[1]
        assert not formation.stretched_along(load, 10, edge - 0.02, SIZING)[1]


def test_the_probe_measures_passages_not_single_walls():
    shared = SharedMap((10.0, 10.0), 3.0)
    shared.obstacle[:, 60] = True  # a wall along y = 6.0
    shared.obstacle[:, 38] = True  # and one along y = 3.8
    planner, steps = (np.array([10.0, 10.0]), np.full((34, 34), 9.0), 0.3), np.arange(1, 41) * 0.1
    across = shared.obstacle, shared.cell, steps
    line = np.array([2.0, 4.9]), np.array([1.0, 0.0]), 0.0, 3.0  # between the walls
    width, middle, normal = deformation._narrowest(line, planner, across, 4.0)
    assert width == pytest.approx(2.2, abs=0.1)  # the passage, measured across
    assert middle[1] == pytest.approx(4.9, abs=0.1)  # its middle
    assert np.array_equal(normal, [-0.0, 1.0])
    line = np.array([2.0, 8.0]), np.array([1.0, 0.0]), 0.0, 3.0  # the wall at y = 6.0 below
    assert deformation._narrowest(line, planner, across, 3.5)[0] == np.inf  # 3.9 across


# ------------------------------------------------------------------ triggers
def test_gaps_for_recruits_are_inner_slots_nearest_them():
    slots = formation.arc_slots(np.zeros(2), 0.0, 2.0, 9, SPAN)
    gaps = expansion.gap_slots(slots, 2.5 * slots[0], 2)
    assert gaps == (1, 2)  # next to the tip nearest the recruits, never the tip itself
    behind = expansion.gap_slots(slots, np.array([-5.0, 0.0]), 1)
    assert behind == (4,)


def _controller(name: str, overrides: dict | None = None) -> FlockController:
    controller = FlockController(load_scenario(name, overrides), np.random.default_rng(0))
    controller.state.formed = True
    return controller


def _plan_expansion(controller: FlockController, robot_xy) -> list[int]:
    return controller.expansion.plan(controller.state, robot_xy, controller.odometer.mean_speed())


def test_a_nearly_full_flock_recruits_while_there_is_time():
    controller = _controller("expansion")
    state = controller.state
    robot_xy = controller.parking.copy()
    state.collected = int(0.9 * controller.geometry.capacity(len(state.members)))
    state.critical_distance, state.distance_to_goal = 100.0, 10.0
    controller.map.explored[:, :50] = True  # a quarter of the arena explored
    controller.memory.known[:30] = True  # with 30 particles found there
    controller.memory.position[:30] = [4.0, 4.0]
    recruits = _plan_expansion(controller, robot_xy)
    assert len(recruits) == 2
    assert not set(recruits) & set(state.members.tolist())
    state.critical_distance = 12.0  # no time to spare: the trip is not worth it
    assert _plan_expansion(controller, robot_xy) == []
    state.critical_distance, state.collected = 100.0, 3  # plenty of room left: no need
    assert _plan_expansion(controller, robot_xy) == []


def test_two_dense_clusters_apart_split_the_flock():
    controller = _controller("split_merge")
    state = controller.state
    state.critical_distance = 60.0
    rng = np.random.default_rng(1)
    for first, centre in ((0, (7.0, 4.9)), (12, (13.0, 4.9))):
        ids = np.arange(first, first + 12)
        controller.memory.known[ids] = True
        controller.memory.position[ids] = np.asarray(centre) + 0.3 * rng.standard_normal((12, 2))
    plan = controller.split_merge.plan(controller.state, 10.0)
    assert plan is not None
    assert sorted(round(float(goal.position[0])) for goal in plan) == [7, 13]
    state.critical_distance = 15.0  # no time left to take both clusters home
    assert controller.split_merge.plan(controller.state, 10.0) is None
    state.critical_distance = 60.0
    state.collected = 40  # too heavy a cage to share out
    assert controller.split_merge.plan(controller.state, 10.0) is None


def test_half_flocks_too_small_for_their_clusters_do_not_split():
    controller = _controller("split_merge", {"robots.count": 7, "robots.initial": 7})
    controller.state.critical_distance = 60.0
    for first, centre in ((0, (7.0, 4.9)), (12, (13.0, 4.9))):
        ids = np.arange(first, first + 12)
        controller.memory.known[ids] = True
        controller.memory.position[ids] = np.asarray(centre)
    assert controller.geometry.capacity(3) < 12
    assert controller.split_merge.plan(controller.state, 10.0) is None


def test_each_half_of_the_arc_takes_the_goal_on_its_side():
    controller = _controller("split_merge")
    flock = controller.state.formations[0]
    robot_xy = np.zeros((12, 2))
    robot_xy[flock.members] = formation.arc_slots(flock.centre, flock.heading, 1.7, 12, SPAN)
    left = TemporaryGoal(np.array([4.0, 5.0]), "cluster", np.arange(3), 0.0, 3)
    right = TemporaryGoal(np.array([16.0, 5.0]), "cluster", np.arange(3, 6), 0.0, 3)
    for members, goal in split_merge.split_members(flock, robot_xy, right, left):
        side = robot_xy[members].mean(axis=0)[0] - flock.centre[0]
        assert np.sign(side) == np.sign(goal.position[0] - flock.centre[0])
        assert len(members) == 6


# ------------------------------------------------------------------ episodes
def _events(summary: dict, kind: str) -> list[dict]:
    return [event for event in summary["actions"] if event["event"] == kind]


def _clean(summary: dict) -> None:
    assert summary["max_penetration_m"] <= 0.01
    assert not summary["mujoco_warnings"]
    assert not summary["nonfinite"]


def test_narrow_passage_deforms_through_the_gap_and_keeps_its_load():
    summary = run_episode(load_scenario("narrow_passage"), 0).summary
    _clean(summary)
    assert summary["reached_goal"]
    starts = _events(summary, "deformation_start")
    assert starts and len(_events(summary, "deformation_end")) == len(starts)
    caged_before = max(event["caged"] for event in starts)
    assert summary["particles_delivered"] >= 0.9 * caged_before
    assert summary["spacing_ok_share"] >= 0.95


WALL_FAR_SIDE = 8.3  # narrow_passage's wall spans x = 7.7 to 8.3; the goal lies beyond


def test_without_deformation_the_gap_stops_the_flock():
    """Seed 0 deforming is past the wall at 81 s and home at 109 s; without deformation
    it is still on the near side at 150 s (it would be at the 700 s cap too)."""
    scenario = load_scenario("narrow_passage", {"flock.deformation": False})
    ticks = itertools.count(1)
    result = run_episode(scenario, 0, stop=lambda: next(ticks) >= 150 * scenario.sim.control_hz)
    summary = result.summary
    assert not _events(summary, "deformation_start")
    assert result.centre_path[:, 0].max() < WALL_FAR_SIDE
    assert not summary["reached_goal"] and summary["particles_delivered"] == 0


def test_split_merge_splits_merges_and_delivers_both_clusters():
    result = run_episode(load_scenario("split_merge"), 0)
    summary = result.summary
    _clean(summary)
    (split,) = _events(summary, "split")
    (merge,) = _events(summary, "merge")
    assert split["time_s"] < merge["time_s"]
    assert split["robots"] == [6, 6]
    assert summary["reached_goal"]
    assert summary["particles_delivered"] > 12  # more than one cluster's worth
    whole, left, right, merged = result.tracks  # the picture draws each sub-flock
    assert {round(float(np.sign(t[:, 0].mean() - 10.0))) for t in (left, right)} == {-1, 1}
    assert np.allclose(left[0], whole[-1]) and np.allclose(right[0], whole[-1])
    assert len(merged) > 1


def test_expansion_recruits_waiting_robots_and_delivers_more():
    scenario = load_scenario("expansion")
    summary = run_episode(scenario, 0).summary
    _clean(summary)
    alone = run_episode(load_scenario("expansion", {"flock.expansion": False}), 0).summary
    assert not _events(alone, "expansion_start")
    first = alone["robots_used"]  # the initial flock: without expansion nobody joins it
    joined = _events(summary, "recruit_joined")  # how many is the seed's (7 at seed 0)
    assert joined and summary["robots_used"] == first + len(joined) <= scenario.robots.count
    assert len(_events(summary, "expansion_start")) == len(_events(summary, "expansion_end"))
    assert summary["particles_delivered"] >= 1.2 * alone["particles_delivered"]


@pytest.mark.slow
@pytest.mark.parametrize(
    ("name", "switch"),
    [("narrow_passage", "deformation"), ("split_merge", "split"), ("expansion", "expansion")],
)
def test_each_action_pays_off_over_ten_seeds(name, switch):
    """The issue's acceptance figures: seeds 0-9 with the action and without it."""
    scenario, without_it = load_scenario(name), load_scenario(name, {f"flock.{switch}": False})
    rows = execute([Run(s, seed) for s in (scenario, without_it) for seed in range(10)], jobs=2)
    runs, ablated = rows[:10], rows[10:]
    for summary in runs:
        _clean(summary)
    spacing = [s["spacing_ok_share"] for s in runs]
    assert statistics.median(spacing) >= 0.95
    assert min(spacing) >= 0.95
    delivered = statistics.median(s["particles_delivered"] for s in runs)
    without = statistics.median(s["particles_delivered"] for s in ablated)
    assert delivered > without
    if name == "expansion":
        assert delivered >= 1.2 * without
        assert all(_events(s, "recruit_joined") for s in runs)
    if name == "narrow_passage":
        assert all(s["reached_goal"] for s in runs)
        for summary in runs:  # the passage keeps what was caged before it
            start, end = _events(summary, "deformation_start"), _events(summary, "deformation_end")
            assert end[-1]["caged"] >= 0.9 * start[0]["caged"]
    if name == "split_merge":
        assert all(_events(s, "split") and _events(s, "merge") for s in runs)
