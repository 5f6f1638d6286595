"""benchmarks/episode.py splits an episode's wall time between the physics and the rest."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest
from scenarios import small_flock

from socs_mj.config import parse_scenario

BENCHMARKS = Path(__file__).parents[1] / "benchmarks"
sys.path.insert(0, str(BENCHMARKS))  # episode.py imports scenes.py beside it
spec = importlib.util.spec_from_file_location("episode_benchmark", BENCHMARKS / "episode.py")
episode = importlib.util.module_from_spec(spec)
spec.loader.exec_module(episode)
sys.modules["episode"] = episode  # motion_physics.py imports it
spec = importlib.util.spec_from_file_location("motion_physics", BENCHMARKS / "motion_physics.py")
motion = importlib.util.module_from_spec(spec)
spec.loader.exec_module(motion)


def test_the_time_outside_the_physics_is_part_of_the_episode_and_the_run_is_the_same():
    scenario = parse_scenario(small_flock("small", 30.0))
    wall, sim_time, per_tick, summary = episode.time_episode(scenario, seed=0)
    ticks = round(sim_time / (scenario.sim.steps_per_control * scenario.sim.timestep))
    assert 0.0 < per_tick * ticks < wall
    plain = episode.environment(scenario, 0)
    step = plain.reset()
    while not step.last():
        step = plain.step()
    assert plain.task.summary(plain.physics) == summary  # timing the steps changes nothing


def test_the_replay_moves_exactly_as_the_episode_did_and_a_changed_input_is_caught():
    scenario = parse_scenario(small_flock("small", 20.0))
    inputs, final_qpos = episode.recorded_inputs(scenario, seed=0)
    assert inputs and {nstep for nstep, _, _ in inputs} == {scenario.sim.steps_per_control}
    assert any(ctrl.any() for _, ctrl, _ in inputs)  # the robots were driven
    assert episode.time_replay(scenario, 0, inputs, final_qpos) > 0.0
    nstep, ctrl, force = inputs[len(inputs) // 2]
    inputs[len(inputs) // 2] = (nstep, ctrl + 0.1, force)
    with pytest.raises(RuntimeError, match="did not reproduce"):
        episode.time_replay(scenario, 0, inputs, final_qpos)


def test_a_bad_override_is_one_line_and_exit_code_2(capsys):
    with pytest.raises(SystemExit) as exit_info:
        episode.main(["--set", "sim.nope=1", "--repeat", "1"])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "[sim] nope: unknown key" in err


@pytest.mark.parametrize("rays", [True, False])
def test_the_motion_legs_move_as_the_episode_did_with_the_rangefinders_on_or_off(rays):
    """The rangefinders do not act on the motion, so the replay ends where the episode
    did either way; off, they keep the readings the episode started with."""
    scenario = parse_scenario(small_flock("small", 20.0))
    inputs, final_qpos = episode.recorded_inputs(scenario, seed=0)
    start = episode.initial_physics(scenario, 0).range_data.copy()
    _, _, physics = motion.time_leg(scenario, 0, inputs, moving=True, rays=rays)
    assert (physics.data.qpos == final_qpos).all()
    assert (physics.range_data == start).all() != rays
    _, _, frozen = motion.time_leg(scenario, 0, inputs, moving=False, rays=rays)
    assert not (frozen.data.qpos == final_qpos).all()  # the frozen leg did not move
