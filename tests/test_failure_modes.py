"""The ways an untuned workspace used to defeat the flock, each pinned by a test.

Every case here failed before the generalisation work: a flock held in front of a
small rock outside the depot, a flock that never noticed it was stuck, a cage that
counted particles it only passed over, a planner path through a corner, static
particles a cage cannot lead.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from socs_mj.analysis.plots import RunPicture, draw_run
from socs_mj.analysis.workspaces import generate
from socs_mj.config import parse_scenario
from socs_mj.control.controller import FlockController
from socs_mj.control.delivery import Delivery
from socs_mj.control.stuck import AVOID_S, PROGRESS_M, STUCK_S, StuckWatch
from socs_mj.control.supervisor import Behaviour
from socs_mj.core.events import EventLog, places
from socs_mj.env.metrics import CARRY_M, EpisodeMetrics
from socs_mj.env.rollout import run_episode
from socs_mj.env.task import environment
from socs_mj.sim.layout import depot_slots

# Small triangles in rows, one just outside the depot's exit, every controller key
# left at its default.
CLUTTER = """
name = "clutter_outside_the_depot"
[arena]
size = [20.0, 20.0]
[robots]
count = 11
[depot]
center = [18.0, 1.5]
size = [3.0, 2.0]
[goal]
center = [10.0, 18.5]
radius = 1.5
[supervisor]
t_max = 400.0
[[particles.clusters]]
center = [10.0, 7.0]
count = 10
spread = 0.6
[[particles.clusters]]
center = [14.0, 11.0]
count = 10
spread = 0.6
[[particles.clusters]]
center = [18.0, 9.0]
count = 10
spread = 0.6
""" + "".join(
    f"[[obstacles]]\npolygon = [[{x - 0.5}, {y}], [{x + 0.5}, {y}], [{x}, {y + 0.9}]]\n"
    for x in (4.0, 8.0, 12.0, 16.0)
    for y in (4.6, 8.6, 12.6)
)


def centre_at(env, until_s: float) -> np.ndarray:
    """The first formation's centre once the episode reaches `until_s`."""
    time_step = env.reset()
    while not time_step.last() and env.physics.time() < until_s:
        time_step = env.step()
    return np.array(env.task.controller.state.first.centre[:2])


def test_a_flock_does_not_stall_at_a_rock_outside_the_depot():
    """It once sat at (15.8, 3.8), in front of the triangle at (16, 4.6), for the
    whole episode: potential-field equilibrium, nothing collected."""
    env = environment(parse_scenario(CLUTTER), seed=0)
    at_20 = centre_at(env, 20.0)
    env = environment(parse_scenario(CLUTTER), seed=0)
    at_60 = centre_at(env, 60.0)
    assert np.linalg.norm(at_60 - at_20) > 4.0


def test_a_robot_cut_off_from_its_slot_by_a_rock_goes_round_it():
    """clutter-13: one robot left the depot on the far side of a rock and sat behind
    it, pulled straight at its slot; the formation re-centred on it every tick and
    stood there to the hard cap (27 stuck events, 0 of 42 delivered)."""
    scenario = parse_scenario(generate("clutter", 13), "clutter-13.toml")
    env = environment(scenario, seed=0)
    start = centre_at(env, 40.0)
    time_step = env.step()
    while not time_step.last() and env.physics.time() < 120.0:
        time_step = env.step()
    later = np.array(env.task.controller.state.first.centre[:2])
    assert np.linalg.norm(later - start) > 3.0
    assert not env.task.controller.events.of_kind("stuck")


def watch_still(watch: StuckWatch, centre, target, until_s: float, start_s: float = 0.0):
    """Times (at 1 Hz) at which `watch` reports a flock held at `centre` stuck."""
    found = []
    for t in np.arange(start_s, until_s + 1e-9, 1.0):
        if watch.check(float(t), np.asarray(centre, float), np.asarray(target, float)):
            found.append(float(t))
    return found


def test_a_flock_without_progress_is_found_stuck_once_and_recovers():
    events = EventLog()
    watch = StuckWatch(events)
    found = watch_still(watch, (5.0, 5.0), (9.0, 9.0), until_s=2 * STUCK_S + 1)
    assert found == [STUCK_S, 2 * STUCK_S + 1]  # the watch restarts after each report
    assert not watch.check(2 * STUCK_S + 2, np.array([5.0 + PROGRESS_M, 5.0]), np.array([9.0, 9.0]))
    assert [event.kind for event in events] == ["recovered"]


def test_progress_toward_the_target_or_a_new_target_is_not_stuck():
    watch = StuckWatch(EventLog())
    target = np.array([20.0, 5.0])
    for t in range(int(3 * STUCK_S)):  # creeping 0.05 m/s: 1.5 m per STUCK_S
        assert not watch.check(float(t), np.array([0.05 * t, 5.0]), target)
    moving_goal = StuckWatch(EventLog())
    for t in range(int(3 * STUCK_S)):  # a new target every 10 s restarts the watch
        goal = np.array([9.0, 9.0 + t // 10])
        assert not moving_goal.check(float(t), np.array([5.0, 5.0]), goal)


def ring(centre, radius: float = 1.0, robots: int = 10) -> np.ndarray:
    angles = np.linspace(0.0, 2 * np.pi, robots, endpoint=False)
    return np.asarray(centre) + radius * np.column_stack([np.cos(angles), np.sin(angles)])


def test_a_cage_passing_over_particles_has_not_collected_them():
    """Static particles the cage slid over once counted as collected."""
    scenario = parse_scenario(CLUTTER)
    metrics = EpisodeMetrics(scenario, seed=0)
    hz = metrics.collect_every
    robots = np.arange(10)
    seconds = int(6 * CARRY_M)
    for tick in range(seconds * hz):  # the cage moves 3 CARRY_M east at 0.5 m/s
        centre = np.array([4.0 + 0.5 * tick / hz, 5.0])
        particles = np.zeros((scenario.particles_total, 2)) + 50.0
        particles[0] = (5.0, 5.0)  # passed over, never moves
        particles[1] = centre + (0.3, 0.0)  # carried along
        metrics.update(tick / hz, ring(centre), [robots], particles, 0.0)
    assert metrics.ever_collected[1] and not metrics.ever_collected[0]


STATIC_CLUSTER = """
name = "{name}"
[arena]
size = [12.0, 12.0]
[robots]
count = {robots}
[depot]
center = [10.0, 1.5]
size = [2.0, 2.0]
[goal]
center = [6.0, 10.0]
radius = 1.5
[supervisor]
t_max = {t_max}
[particles]
motion = "static"
[[particles.clusters]]
center = [6.0, {y}]
count = {count}
spread = {spread}
"""


@pytest.fixture(scope="module")
def static_delivery() -> dict:
    """A cluster of static particles between the depot and the goal."""
    text = STATIC_CLUSTER.format(
        name="static_cluster", robots=8, t_max=200.0, y=5.5, count=8, spread=0.4
    )
    env = environment(parse_scenario(text), seed=0)
    time_step = env.reset()
    while not time_step.last():
        time_step = env.step()
    return env.task.summary(env.physics)


def test_static_particles_are_pushed_into_the_goal(static_delivery):
    assert static_delivery["particles_delivered"] > 0


@pytest.fixture(scope="module")
def static_load() -> dict:
    """30 static particles, more than the first formation of 12 robots' C(n) times
    Expansion's EXPAND_AT: a load pushed all the way, with robots to spare."""
    text = STATIC_CLUSTER.format(
        name="static_load", robots=12, t_max=250.0, y=5.0, count=30, spread=0.5
    )
    return run_episode(parse_scenario(text), seed=0).summary


def test_a_pushed_static_load_does_not_squeeze_out_through_the_back(static_load):
    """Static particles do not collide with one another: a pushed load piles against
    the back, and its pile pressed apart two robots PUSH_GAP_SHARE = 0.7 of a
    particle's width apart, till it passed between them (0 of 30 delivered)."""
    assert static_load["particles_delivered"] >= 20


def test_a_flock_pushing_its_load_recruits_no_one(static_load):
    """A recruit's gap in a pushing formation's back lets the load out, and a recruit
    caught inside its tight ring rides at its centre."""
    events = [action["event"] for action in static_load["actions"]]
    assert "expansion_start" not in events


DEPOT_BY_THE_WALL = """
name = "depot_by_the_wall"
[arena]
size = [22.0, 23.5]
[robots]
count = 10
initial = 8
[depot]
center = [10.54, 1.05]
size = [2.8, 1.7]
[goal]
center = [8.41, 20.11]
radius = 1.9
[[particles.clusters]]
center = [17.0, 6.0]
count = 10
spread = 0.6
"""


def test_the_flock_leaves_from_the_depot_front():
    """The flock's robots start ahead of every robot left waiting on the way out: one
    that started behind a parked robot jammed, and dragged the flock back in."""
    scenario = parse_scenario(DEPOT_BY_THE_WALL)
    slots = depot_slots(scenario)
    depot = np.asarray(scenario.depot.center)
    outward = np.asarray(scenario.arena.size) / 2 - depot
    ahead = (slots - depot) @ (outward / np.linalg.norm(outward))
    controller = FlockController(scenario, np.random.default_rng(0))
    flock = controller.state.first.members
    parked = controller.state.parked(scenario.robots.count)
    assert len(parked) > 0
    assert ahead[flock].min() >= ahead[parked].max() - 1e-9


def test_plans_keep_the_flock_off_the_robots_waiting_in_the_depot():
    scenario = parse_scenario(DEPOT_BY_THE_WALL)
    controller = FlockController(scenario, np.random.default_rng(0))
    state, planner = controller.state, controller.planner
    flock = state.first
    parked = controller.parking[state.parked(scenario.robots.count)]
    planner.keep_out_for(flock, exploring=False, parked=parked)
    reach = flock.radius + 2 * scenario.robots.radius
    discs = dict(planner.keep_out)
    assert len(discs) == len(parked)
    assert all(radius >= reach - 0.05 for radius in discs.values())
    # A centre among the parked robots is led out, not further in.
    among = parked.mean(axis=0)
    waypoint = planner.navigator.waypoint(among, np.array([10.5, 12.0]), planner.clearance(0.9))
    assert np.linalg.norm(parked - waypoint, axis=1).min() >= reach - 0.3


def test_the_run_picture_marks_where_the_flock_got_stuck(tmp_path):
    events = EventLog()
    events.emit(10.0, "stuck", x=3.0, y=4.0, action="left its goal")
    events.emit(12.0, "recovered", x=4.0, y=4.0)
    assert places(events, "stuck").tolist() == [[3.0, 4.0]]
    ticks = iter(range(25))
    result = run_episode(parse_scenario(CLUTTER), 0, stop=lambda: next(ticks, None) is None)
    picture = RunPicture.of_run(result)
    assert picture.stuck_at.shape == (0, 2)  # nothing stuck in 25 ticks
    draw_run(picture, tmp_path / "clear.png")
    draw_run(replace(picture, stuck_at=np.array([[3.0, 4.0]])), tmp_path / "stuck.png")
    assert (tmp_path / "clear.png").read_bytes() != (tmp_path / "stuck.png").read_bytes()


def test_a_recruits_route_leaves_the_formations_clearance():
    """Routing a lone robot (a recruit, a detour) used to reset the planner's squeeze
    and keep-out, so the explorer's next queries saw the flock's way without them: a
    flock still recruiting found nothing reachable and stopped exploring at 12 s."""
    scenario = parse_scenario(DEPOT_BY_THE_WALL)
    controller = FlockController(scenario, np.random.default_rng(0))
    state, planner = controller.state, controller.planner
    parked = controller.parking[state.parked(scenario.robots.count)]
    planner.keep_out_for(state.first, exploring=True, parked=parked)
    planner.waypoint(state.first, np.array([10.5, 12.0]))
    before = planner.clearance(1.0)
    planner.route(parked[0], np.array([10.5, 6.0]))
    assert planner.clearance(1.0) == before


@pytest.mark.parametrize(
    "family, workspace",
    [("clutter", 7), ("clutter", 4), ("concave", 10)],
    ids=["recruiting", "penned-by-the-depot", "formed-in-a-narrow-spot"],
)
def test_a_flock_that_has_barely_left_the_depot_does_not_find_the_map_explored(family, workspace):
    """Each of these ended exploring within 30 s, with nothing collected: the explorer
    found no unexplored cell it could reach, because the recruits' routes had reset
    the flock's clearance (clutter 7), the parked robots' keep-out and the rocks
    penned the flock in by the depot (clutter 4), or only a squeezed, deformed arc
    gets out of where the flock formed (concave 10)."""
    scenario = parse_scenario(generate(family, workspace))
    env = environment(scenario, seed=0)
    time_step = env.reset()
    while env.physics.time() < 60.0 and not time_step.last():
        time_step = env.step()
    explored = [e for e in env.task.events if e.kind == "behaviour"]
    assert explored == [] and env.task.record.exploring


def test_the_run_ends_once_the_load_is_in_the_goal():
    """The robots' mean entering the goal used to end the run with the back of the
    cage still outside: on this open workspace 22 of the 72 particles ended within
    0.3 m of the goal's edge, 49 delivered."""
    scenario = parse_scenario(generate("open", 7))
    result = run_episode(scenario, 0)
    assert result.summary["reached_goal"]
    end = np.asarray(result.particles_end)[:, :2]
    past_edge = np.linalg.norm(end - scenario.goal.center, axis=1) - scenario.goal.radius
    assert np.count_nonzero((past_edge > 0.0) & (past_edge < 0.3)) <= 2
    assert result.summary["particles_delivered"] >= 0.75 * result.summary["particles_total"]


def test_a_flock_in_the_goal_holds_on_until_its_load_is_in_or_its_patience_is_spent():
    scenario = parse_scenario(DEPOT_BY_THE_WALL)
    delivery = Delivery(scenario)
    goal, radius = np.asarray(scenario.goal.center), scenario.goal.radius
    inside, outside = goal + (0.5 * radius, 0.0), goal + (1.2 * radius, 0.0)
    xy = np.array([inside, outside])
    first, both, none = np.array([True, False]), np.array([True, True]), np.zeros(2, bool)
    assert not delivery.unloaded(10.0, False, first, xy)  # not in the goal yet
    assert delivery.unloaded(10.0, True, first, xy)  # in, and so is the load
    assert delivery.unloaded(10.0, True, none, xy)  # nothing caged
    delivery = Delivery(scenario)
    assert not delivery.unloaded(10.0, True, both, xy)
    assert not delivery.unloaded(10.0 + 0.9 * delivery.patience, True, both, xy)
    assert delivery.unloaded(10.0 + delivery.patience, True, both, xy)
    assert not delivery.unloaded(30.0 + delivery.patience, False, both, xy)  # left: anew
    assert not delivery.unloaded(31.0 + delivery.patience, True, both, xy)


def test_an_exploiting_flock_stuck_again_where_squeezing_failed_keeps_out_of_that_spot():
    """Squeezing was the only way out for an exploiting flock: generated `large-0`
    squeezed 23 times at one gap and finished 77 s short of the hard cap. Stuck a second
    time before it got away, the flock keeps its centre out of the spot (the planner
    routes round it) until AVOID_S has passed."""
    scenario = parse_scenario(DEPOT_BY_THE_WALL)
    controller = FlockController(scenario, np.random.default_rng(0))
    state, planner, watch = controller.state, controller.planner, controller.stuck
    state.behaviour, state.formed = Behaviour.EXPLOITATION, True
    flock, target = state.first, np.array([10.5, 12.0])
    flock.centre = np.array([6.0, 6.0])
    found = [t for t in np.arange(0.0, 2 * STUCK_S + 1.5, 1.0)
             if watch.watch(float(t), state, target, controller.explorer)]  # fmt: skip
    assert found == [STUCK_S, 2 * STUCK_S + 1]
    kinds = [event.data["action"] for event in controller.events.of_kind("stuck")]
    assert kinds == ["squeezed", "kept out"]
    assert planner.traps == (((6.0, 6.0), round(flock.radius, 1)),)
    parked = controller.parking[state.parked(scenario.robots.count)]
    planner.keep_out_for(flock, exploring=False, parked=parked)
    assert planner.traps[0] in planner.keep_out
    watch.watch(2 * STUCK_S + 1 + AVOID_S + 1.0, state, target, controller.explorer)
    assert planner.traps == ()
