"""Values of the potential fields, and the merge point, the merge trigger and the passage
probe in isolation: expected values computed by hand, not by the code under test."""

from __future__ import annotations

import numpy as np
import pytest

from socs_mj.config import load_scenario
from socs_mj.control.actions.split_merge import MERGE_PATIENCE, MERGE_REACH
from socs_mj.control.controller import FlockController
from socs_mj.control.deformation import CENTRING_SPEED
from socs_mj.control.exploration import TemporaryGoal
from socs_mj.control.planning import PLANNING_MARGIN
from socs_mj.control.potential import FieldGains, khatib, obstacle_repulsion, repulsion_from
from socs_mj.control.shape import LAG_SCALE, SLOT_SPEED_SHARE
from socs_mj.control.state import Passage
from socs_mj.core.vec import clip_speed


# ------------------------------------------------------------------ potential fields
def test_khatib_is_gain_times_inverse_gap_over_rho_squared():
    rho = np.array([0.0, 0.25, 0.4, 0.5, 2.0])
    # 2 (1/rho - 1/0.5) / rho^2; rho is floored at 1 mm; nothing at or beyond 0.5
    expected = [2 * (1e3 - 2) / 1e-6, 2 * (4 - 2) / 0.0625, 2 * (2.5 - 2) / 0.16, 0.0, 0.0]
    np.testing.assert_allclose([khatib(r, 0.5, 2.0) for r in rho], expected)


def test_repulsion_pushes_each_robot_straight_away_from_the_other():
    xy = np.array([[0.0, 0.0], [0.0, 1.0]])
    push = repulsion_from(xy, xy, contact=0.3, influence=1.0, gain=1.0)  # itself: no push
    k = (1 / 0.7 - 1) / 0.49  # clearance 1 - 0.3 = 0.7
    np.testing.assert_allclose(push, [[0.0, -k], [0.0, k]])


def test_repulsion_takes_a_contact_and_influence_per_other():
    xy = np.array([[0.0, 0.0]])
    others = np.array([[1.0, 0.0], [0.0, 0.5]])
    push = repulsion_from(xy, others, np.array([0.5, 0.1]), np.array([1.0, 0.3]), 1.0)
    k = (1 / 0.5 - 1) / 0.25  # the first: clearance 0.5 within 1.0; the second: 0.4 > 0.3
    np.testing.assert_allclose(push, [[-k, 0.0]])


def test_obstacle_repulsion_comes_from_the_nearest_hit_only():
    ranges = np.array([[-1.0, 0.5, 0.3], [-1.0, -1.0, -1.0]])  # -1: the ray hit nothing
    directions = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]])
    gains = FieldGains(obstacle_gain=0.03, obstacle_influence=0.45)
    push = obstacle_repulsion(ranges, directions, radius=0.1, gains=gains)
    magnitude = 0.03 * (1 / 0.2 - 1 / 0.45) / 0.2**2  # the hit 0.3 m away, 0.2 m from the shell
    np.testing.assert_allclose(push, [[magnitude, 0.0], [0.0, 0.0]])


def test_clip_speed_shortens_only_what_is_too_fast():
    velocity = np.array([[3.0, 4.0], [0.3, 0.4], [0.0, 0.0]])
    np.testing.assert_allclose(clip_speed(velocity, 1.0), [[0.6, 0.8], [0.3, 0.4], [0.0, 0.0]])


# ------------------------------------------------------------------ split and merge
@pytest.fixture
def split_flock():
    """The split_merge controller just after a split toward x = 7 and x = 13."""
    controller = FlockController(load_scenario("split_merge"), np.random.default_rng(0))
    state = controller.state
    state.formed = True
    left = TemporaryGoal(np.array([7.0, 4.9]), "cluster", np.arange(3), 0.0, 3)
    right = TemporaryGoal(np.array([13.0, 4.9]), "cluster", np.arange(3, 6), 0.0, 3)
    controller.split_merge.split(state, 0.0, controller.parking.copy(), left, right)
    a, b = state.formations
    a.centre, b.centre = np.array([7.0, 4.9]), np.array([13.0, 4.9])
    return controller


def test_the_merge_point_lies_on_the_way_to_the_goal_and_is_kept(split_flock):
    merge, subs = split_flock.split_merge, split_flock.state.formations
    point = merge.merge_point(subs).copy()
    goal = np.asarray(split_flock.scenario.goal.center)  # (10, 14.5): nothing known between
    assert abs(point[0] - 10.0) < 0.5  # as far from both sub-flocks
    middle = np.mean([sub.centre for sub in subs], axis=0)
    assert np.linalg.norm(point - goal) < np.linalg.norm(middle - goal)  # not turned back
    subs[0].centre = np.array([2.0, 2.0])
    np.testing.assert_array_equal(merge.merge_point(subs), point)  # chosen once per merge


def test_sub_flocks_merge_when_close_or_after_waiting_too_long(split_flock):
    merge, state = split_flock.split_merge, split_flock.state
    a, b = state.formations
    assert not merge.ready(state, 10.0)  # still busy with their clusters
    a.merging = b.merging = True
    reach = MERGE_REACH * (a.radius + b.radius)
    b.centre = a.centre + [reach + 0.1, 0.0]
    assert not merge.ready(state, 10.0)
    assert not merge.ready(state, 10.0 + MERGE_PATIENCE)  # waiting since t = 10 s
    assert merge.ready(state, 10.1 + MERGE_PATIENCE)
    b.centre = a.centre + [reach - 0.1, 0.0]
    assert merge.ready(state, 10.0)
    b.merging = False  # one went back to its cluster: the wait starts over
    assert not merge.ready(state, 200.0) and merge.merge.since is None


# ------------------------------------------------------------------ passage probe
def _probe(walls: list[tuple[float, float]]):
    """A flock at x = 5 heading east along y = 6 toward walls across x = 7.7-8.3, each wall
    (y0, y1) marked on the shared map; the passage its deformation measures."""
    controller = FlockController(load_scenario("narrow_passage"), np.random.default_rng(0))
    shared = controller.map
    for y0, y1 in walls:
        shared.obstacle[77:83, round(y0 / shared.cell) : round(y1 / shared.cell)] = True
    shared.version += 1
    flock = controller.state.formations[0]
    flock.centre, flock.waypoint = np.array([5.0, 6.0]), np.array([12.0, 6.0])
    controller.deformation.measure(flock)
    return controller, flock.passage


def test_the_probe_finds_the_gap_between_two_walls():
    controller, passage = _probe([(0.0, 4.7), (7.3, 12.0)])  # narrow_passage's 2.6 m gap
    assert passage is not None
    clear = controller.scenario.robots.radius + PLANNING_MARGIN  # what the arc's robots need
    assert passage.half_width == pytest.approx(2.6 / 2 - clear, abs=0.1)  # to a map cell
    assert passage.middle[1] == pytest.approx(6.0, abs=0.1)
    np.testing.assert_allclose(np.abs(passage.normal), [0.0, 1.0])


@pytest.mark.parametrize("walls", [[], [(0.0, 4.7)]], ids=["open", "one wall"])
def test_one_wall_or_none_is_no_passage(walls):
    assert _probe(walls)[1] is None


@pytest.mark.parametrize("deformed", [True, False])
def test_a_deformed_arc_in_the_gap_keeps_its_passage_when_the_probe_points_into_a_wall(deformed):
    """A waypoint close by and off to a side points the probe into the wall, where it
    finds no passage; an arc that came round there lost its load. In the gap, where not
    even the tightest circle fits, a deformed arc keeps the passage it had."""
    controller, passage = _probe([(0.0, 4.7), (7.3, 12.0)])
    flock = controller.state.formations[0]
    flock.along = flock.radius + (0.5 if deformed else 0.0)
    flock.centre, flock.waypoint = np.array([8.0, 6.0]), np.array([8.3, 4.9])
    controller.navigator.clearance_at(flock.centre)  # the clearance field of the new walls
    controller.deformation.measure(flock)
    assert (flock.passage is passage) == deformed


# ------------------------------------------------------------------ turning
@pytest.mark.parametrize("radius", [1.0, 2.5, 4.0])
def test_a_turning_formation_moves_no_slot_faster_than_a_robot_can_follow(radius):
    """A wide arc turning a right angle: the slots' swing and the centre's motion
    together stay within SLOT_SPEED_SHARE of the top speed, every tick of the turn,
    and the turn still completes."""
    scenario = load_scenario("expansion")
    controller = FlockController(scenario, np.random.default_rng(0))
    shape, flock = controller.shape, controller.state.first
    flock.centre, flock.heading = np.zeros(2), 0.0
    flock.radius = flock.along = radius
    wanted = np.array([0.0, scenario.flock.cruise_speed])
    slots, top = controller.geometry.slots(flock), scenario.robots.max_speed
    for _ in range(int(40 / shape.dt)):
        velocity = shape._turn(flock, wanted)
        flock.centre = flock.centre + velocity * shape.dt
        moved = controller.geometry.slots(flock)
        fastest = np.sqrt(((moved - slots) ** 2).sum(axis=1)).max() / shape.dt
        assert fastest <= SLOT_SPEED_SHARE * top * 1.01
        slots = moved
    assert flock.heading == pytest.approx(np.pi / 2)


@pytest.mark.parametrize(
    ("name", "collected", "waits"),
    [("expansion", 12, True), ("expansion", 0, False), ("fishnet_3d", 12, False)],
)
def test_a_turn_waits_for_the_robots_a_load_holds_back(name, collected, waits):
    """A turn drags a loaded arc's tips through the particles its robots touch, and the
    load holds them back (`expansion`, seed 2: a gap of 1.03 m against D_Rmax = 0.9).
    With its robots LAG_SCALE behind their slots, it turns at half the rate, as its
    centre moves at half the speed; an empty arc, and a net, whose fish flee it
    untouched, turn as fast whatever the lag."""
    controller = FlockController(load_scenario(name), np.random.default_rng(0))
    shape, flock = controller.shape, controller.state.first
    wanted = np.zeros_like(flock.centre)
    wanted[1] = controller.scenario.flock.cruise_speed
    turned, forward = [], flock.forward  # a net heads along `forward` (None in the plane)
    for lag in (0.0, LAG_SCALE):
        flock.centre, flock.heading, flock.collected = 0 * wanted, 0.0, collected
        flock.forward = None if forward is None else np.array([1.0, 0.0, 0.0])
        shape._turn(flock, wanted, lag=lag)
        turned.append(abs(flock.heading))
    assert turned[0] > 0.0
    assert turned[1] == pytest.approx(0.5 * turned[0] if waits else turned[0])


@pytest.mark.parametrize("exploiting", [False, True], ids=["exploring", "exploiting"])
@pytest.mark.parametrize("collected", [0, 12])
def test_a_loaded_arc_turns_before_it_moves_back_over_its_load(collected, exploiting):
    """Its particles follow the robots only as far as the robots surround them: an arc
    backing up, as its heading lagged a waypoint behind it, left those in its mouth
    (generated `rooms-12`, seed 1: 27 of 30 lost), and so did one turning for the goal
    as Exploitation began (`wall_capture.py --pockets`, `pocket32`, seed 5: 9 caged, 3
    delivered). Loaded, it turns first and moves off only along where it faces; empty,
    it moves off at once."""
    scenario = load_scenario("expansion")
    controller = FlockController(scenario, np.random.default_rng(0))
    shape, flock = controller.shape, controller.state.first
    flock.centre, flock.heading, flock.collected = np.zeros(2), 0.0, collected
    assert not shape.delivering(flock, exploiting)  # far from the goal: no pushing line
    behind = np.array([-scenario.flock.cruise_speed, 0.0])
    moved = [shape.advance(flock, behind, exploiting, collected, collected, 0.0) for _ in range(5)]
    back = -min(v[0] for v in moved)
    if collected:
        assert back == 0.0
    else:
        assert back > 0.5 * scenario.flock.cruise_speed
    assert 0.0 < abs(flock.heading) < np.pi / 2  # turning, the short way or not


@pytest.mark.parametrize("collected", [0, 20])
def test_a_loaded_arc_steps_off_an_obstacle_inside_its_loads_circle(collected):
    """Shrinking to the room by a rock squeezed a loaded arc's load out (generated
    `clutter-10`, seed 1: 27 of 50 caged lost by one rock at 290-320 s). Loaded, it
    steps away from the rock till its load's circle nearly clears it (the step slows
    as the shortfall does), and goes on along its way; empty, it keeps its line and
    shrinks to the room instead."""
    controller = FlockController(load_scenario("expansion"), np.random.default_rng(0))
    shape, flock, shared = controller.shape, controller.state.first, controller.map
    shared.obstacle[100:103, 60:140] = True  # a wall along x = 10 m, y = 6-14 m
    shared.version += 1
    flock.centre, flock.heading, flock.collected = np.array([11.3, 8.0]), np.pi / 2, collected
    flock.waypoint = np.array([11.3, 16.0])  # straight along the wall
    robot_radius = controller.scenario.robots.radius
    room = controller.navigator.clearance_at(flock.centre) - robot_radius - PLANNING_MARGIN
    holding = controller.geometry.load_radius(collected, flock.size)
    assert collected == 0 or holding > room + 0.3
    for _ in range(int(8 / shape.dt)):
        velocity = shape.velocity(flock, 0.0, False)
        shape.advance(flock, velocity, False, collected, collected, 0.0)
    assert flock.centre[1] > 9.0  # on its way
    if collected:
        assert flock.centre[0] > 11.3 + 0.3  # stepped off by most of what it fell short
        room = controller.navigator.clearance_at(flock.centre) - robot_radius - PLANNING_MARGIN
        assert room > holding - 0.2
    else:
        assert flock.centre[0] == pytest.approx(11.3)


def test_a_deformed_arc_slides_onto_its_passages_midline_without_turning():
    """A deformed arc turned for its sideways slide onto the passage's midline, across
    the passage, where its tip caught a wall and fell 0.8 m behind its slot
    (`narrow_passage`, seed 1). It slides sideways and keeps facing its way."""
    controller = FlockController(load_scenario("narrow_passage"), np.random.default_rng(0))
    shape, flock = controller.shape, controller.state.first
    flock.centre, flock.heading = np.array([5.0, 5.0]), 0.0
    flock.radius, flock.along = 0.9, 2.5
    flock.passage = Passage(1.0, np.array([5.0, 5.5]), np.array([0.0, 1.0]))
    for _ in range(5):
        flock.waypoint = flock.centre + np.array([5.0, 0.0])  # the way runs along x
        velocity = shape.velocity(flock, 0.0, False)
        shape.advance(flock, velocity, False, 0, 0, 0.0)
    assert flock.deformed
    assert flock.heading == 0.0
    assert flock.centre[0] > 5.0
    assert flock.centre[1] - 5.0 > 4 * 0.5 * CENTRING_SPEED * shape.dt  # toward the midline
