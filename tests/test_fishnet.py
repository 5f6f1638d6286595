"""The 3D fishing-net variant end to end: voxel planning, fish in water, runs, logs, CLI."""

from __future__ import annotations

import itertools
import json
import statistics

import numpy as np
import pytest
from rendering import renderer_or_skip
from scenarios import tiny

from socs_mj.analysis.sweep import Run, execute
from socs_mj.cli import main
from socs_mj.config import load_scenario, parse_override, parse_scenario
from socs_mj.control.controller import FlockController
from socs_mj.control.geometry import NetGeometry
from socs_mj.control.navigation.protocol import Clearance
from socs_mj.control.navigation.voxel import VoxelMap, VoxelNavigator
from socs_mj.env.rollout import run_episode
from socs_mj.env.task import environment
from socs_mj.io.log import read_log
from socs_mj.io.render import FrameRenderer
from socs_mj.sim.particles import wall_field

SHORT_SETS = [
    "supervisor.t_max=12.0",
    "supervisor.t_min=6.0",
    "particles.clusters=[{center=[6.0, 8.0, 5.0], count=20, spread=0.7}]",
]
SHORT = dict(parse_override(text) for text in SHORT_SETS)


def _walled_map() -> tuple[VoxelMap, VoxelNavigator]:
    """A 12 x 8 x 8 m bay cut by a wall at x = 6 from the seabed up to z = 3."""
    voxels = VoxelMap((12.0, 8.0, 8.0), 3.0, 0.2, 0.6)
    voxels.obstacle[30, :, :15] = True
    voxels.version += 1
    return voxels, VoxelNavigator(voxels, 0.6)


def test_the_planner_climbs_over_a_wall_it_knows():
    _, nav = _walled_map()
    start, goal = np.array([3.0, 4.0, 1.8]), np.array([9.0, 4.0, 1.8])
    waypoint = nav.waypoint(start, goal, 1.2)
    assert not np.allclose(waypoint, goal)
    assert waypoint[2] > start[2]  # the only way round is over the top
    travel = nav.travel(start, goal[None], 1.2)[0]
    assert np.isfinite(travel) and travel > np.linalg.norm(goal - start) + 2.0


def test_the_arena_box_and_obstacles_bound_the_clearance():
    _, nav = _walled_map()
    nav.blocked(1.0)  # plans refresh the clearance
    assert nav.clearance_at(np.array([3.0, 4.0, 4.0])) == pytest.approx(3.0, abs=0.6)
    assert nav.clearance_at(np.array([3.0, 4.0, 7.7])) < 0.6  # the surface
    assert nav.clearance_at(np.array([5.5, 4.0, 1.0])) < 0.6  # the wall
    reachable = nav.reachable(np.array([3.0, 4.0, 4.0]), 1.0)
    assert reachable[15, 6, 6] and not reachable[10, 6, 1]


def test_a_keep_out_ball_blocks_its_voxels():
    _, nav = _walled_map()
    ship = Clearance(0.5, keep_out=(((9.0, 4.0, 5.0), 1.5),))
    assert nav.blocked(ship)[15, 6, 8] and not nav.blocked(ship)[15, 6, 4]


def test_fish_are_pushed_off_the_seabed_the_surface_and_rocks():
    scenario = load_scenario("fishnet_3d")
    field = wall_field(scenario)
    rock = scenario.obstacles[2]  # x 17..19.5, y 4..6, z 0..5.5
    points = np.array(
        [
            [5.0, 8.0, 0.3],  # just above the seabed
            [5.0, 8.0, 7.8],  # just below the surface
            [16.9, 5.0, 3.0],  # beside the rock
            [18.0, 5.0, rock.z[1] + 0.1],  # on top of it
            [5.0, 8.0, 4.0],  # open water
        ]
    )
    push = field.at(points)
    assert push[0, 2] > 0 and push[1, 2] < 0
    assert push[2, 0] < 0 and push[3, 2] > 0
    np.testing.assert_array_equal(push[4], 0.0)


def test_a_short_3d_episode_has_the_2d_summary_and_3d_state():
    scenario = load_scenario("fishnet_3d", SHORT)
    env = environment(scenario, 0)
    env.reset()
    assert isinstance(env.task.controller.geometry, NetGeometry)
    assert env.physics.robot_qpos.shape == (16, 3)
    assert env.physics.particle_qpos.shape == (20, 3)
    result = run_episode(scenario, 0)
    flat = parse_scenario(tiny("flat", 0, [(2.0, 2.0)], 5.0, 10.0, 1))
    assert set(result.summary) == set(run_episode(flat, 0).summary)
    assert result.summary["mujoco_warnings"] == {} and not result.summary["nonfinite"]
    assert result.summary["path_length_m"] > 1.0
    assert result.centre_path.shape[1] == 3
    assert all(len(p) == 3 for p in result.summary["temporary_goal_positions"])
    depth = result.robots_end[:, 2]
    assert (depth > 0).all() and (depth < scenario.arena.size[2]).all()


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """One short 3D run through the CLI: its summary.json and its output folder."""
    out = tmp_path_factory.mktemp("fishnet") / "run"
    sets = [f"--set={text}" for text in SHORT_SETS]
    assert main(["run", "fishnet_3d", "--seed", "1", "--out", str(out), *sets]) == 0
    return json.loads((out / "summary.json").read_text()), out


def test_recruits_join_the_net_and_it_grows():
    """Expansion carries over to 3D: recruits swim to gaps on the cap and join.

    fishnet_3d's net never fills (its capacity is a volume), so the expansion is
    started by hand after a minute, as the trigger would.
    """
    env = environment(load_scenario("fishnet_3d", {"robots.initial": 8}), 0)
    env.reset()
    controller, physics = env.task.controller, env.physics
    while physics.time() < 60.0:
        env.step()
    recruits = controller.state.parked(controller.scenario.robots.count)[:2]
    controller.expansion.start(controller.state, physics.time(), physics.robot_qpos, recruits)
    while physics.time() < 120.0:
        env.step()
    joined = {e.data["robot"] for e in controller.events.of_kind("recruit_joined")}
    assert joined == set(recruits)
    assert len(controller.state.members) == 10 and not controller.state.recruits
    assert controller.state.capacity == controller.geometry.capacity(10)
    assert np.isfinite(physics.robot_qpos).all()


def test_a_sweep_runs_the_3d_task_with_the_net_s_own_explorer(monkeypatch):
    """The sweep's own episode (2D's explorer fails here), cut after its first 40 s:
    by then the explorer has picked goals in the water."""

    def first_40_s(scenario, seed, explorer_factory=None):
        ticks = itertools.count(1)
        limit = 40 * scenario.sim.control_hz
        stop = lambda: next(ticks) >= limit  # noqa: E731 - asked once per tick
        return run_episode(scenario, seed, explorer_factory=explorer_factory, stop=stop)

    monkeypatch.setattr("socs_mj.analysis.sweep.run_episode", first_40_s)
    (row,) = execute([Run(load_scenario("fishnet_3d"), 0)])
    assert row["interrupted"] and row["finish_time_s"] == pytest.approx(40.0, abs=0.5)
    assert row["temporary_goals"] >= 1 and not row["nonfinite"] and not row["mujoco_warnings"]


def test_the_net_expands_but_neither_deforms_nor_splits():
    scenario = load_scenario("fishnet_3d")
    assert scenario.flock.deformation and scenario.flock.split  # asked for, yet not built
    controller = FlockController(scenario, np.random.default_rng(0))
    assert isinstance(controller.geometry, NetGeometry)
    assert controller.expansion is not None
    assert controller.deformation is None and controller.split_merge is None


def test_socs_run_and_replay_a_3d_log(run_dir, capsys):
    summary, out = run_dir
    assert (out / "run.png").stat().st_size > 10_000
    log = read_log(out / "run.mcap")
    assert log.complete and log.metadata["dims"] == "3"
    assert log.robot_xy.shape[1:] == (16, 3) and log.particle_xy.shape[1:] == (20, 3)
    assert len(log.flock[-1]["centre"]) == 3 and len(log.flock[-1]["forward"]) == 3
    assert log.summary == summary
    assert main(["replay", str(out / "run.mcap"), "--verify", "--json"]) == 0
    assert "verify passed" in capsys.readouterr().err


def test_a_3d_log_renders(run_dir):
    renderer = renderer_or_skip(lambda: FrameRenderer(read_log(run_dir[1] / "run.mcap")))
    try:
        frame = renderer.render(renderer.log.ticks - 1)
    finally:
        renderer.close()
    assert frame.shape == (renderer.frame_size[1], renderer.frame_size[0], 3)
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 50  # a scene, not a blank


@pytest.mark.slow
def test_fishnet_delivers_most_fish_over_ten_seeds():
    """Issue 5's bar: a median of 60% of the fish delivered, the ship reached within T_max."""
    scenario = load_scenario("fishnet_3d")
    runs = execute([Run(scenario, seed) for seed in range(10)], jobs=2)
    t_max = scenario.supervisor.t_max
    assert all(run["reached_goal"] and run["finish_time_s"] <= t_max for run in runs)
    share = [run["particles_delivered"] / run["particles_total"] for run in runs]
    assert statistics.median(share) >= 0.6
    assert all(run["mujoco_warnings"] == {} and not run["nonfinite"] for run in runs)
