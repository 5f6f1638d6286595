"""The physics checks fire (issue 12): NaN state gives MuJoCo's warning, a robot inside
an obstacle gives its depth, and a run whose physics fails ends with a named fault and
exit code 1. The environment's specs exist before its first reset."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest
from dm_control.rl import control
from dm_control.rl.control import PhysicsError
from scenarios import tiny
from test_mcaplog import SMALL

import socs_mj
from socs_mj.cli import main
from socs_mj.config import parse_scenario
from socs_mj.env.rollout import MAX_PENETRATION_M, physics_fault, run_episode
from socs_mj.env.task import environment
from socs_mj.io.log import LogWriter, read_log
from socs_mj.sim.physics import SocsPhysics

OBSTACLE_LEFT = 4.5  # SMALL's square obstacle spans x and y from 4.5 to 5.5


@pytest.fixture
def small_env():
    env = environment(parse_scenario(SMALL, "small.toml"), 0)
    env.reset()
    return env


def test_nan_qpos_gives_mujoco_s_bad_qpos_warning(small_env):
    physics = small_env.physics
    assert physics.warnings() == {}
    physics.data.qpos[0] = np.nan
    with pytest.raises(PhysicsError, match="mjWARN_BADQPOS"):
        physics.step()
    assert physics.warnings() == {"mjWARN_BADQPOS": 1}


def test_a_robot_inside_an_obstacle_gives_its_depth(small_env):
    physics = small_env.physics
    assert physics.robot_penetration() == 0.0
    radius = small_env.task.scenario.robots.radius
    inside = 0.05  # the robot's centre, this far past the obstacle's left face
    physics.robot_qpos[0] = (OBSTACLE_LEFT + inside, 4.0)
    physics.forward()
    assert physics.robot_penetration() == pytest.approx(radius + inside, abs=1e-6)


class _Meddler:
    """Observer that logs every tick and, after tick `at`, does `meddle(physics)`."""

    def __init__(self, writer, at, meddle):
        self.writer, self.at, self.meddle, self.ticks = writer, at, meddle, 0

    def on_tick(self, task, physics):
        self.ticks += 1
        if self.ticks == self.at:
            self.meddle(physics)
        self.writer.on_tick(task, physics)

    def close(self, summary):
        self.writer.close(summary)


def _count_warning(physics):
    physics.data.warning[int(mujoco.mjtWarning.mjWARN_CONTACTFULL)].number += 1


def test_a_warning_is_recorded_in_the_log_and_the_summary(tmp_path):
    scenario = parse_scenario(SMALL, "small.toml")
    path = tmp_path / "run.mcap"
    observer = _Meddler(LogWriter(path, scenario, 0), 3, _count_warning)
    result = run_episode(scenario, 0, observer=observer, stop=lambda: observer.ticks >= 6)
    assert result.summary["mujoco_warnings"] == {"mjWARN_CONTACTFULL": 1}
    log = read_log(path)
    assert log.flock[1]["warnings"] == {}  # ticks are counted from 1: the third has it
    assert log.flock[2]["warnings"] == log.flock[-1]["warnings"] == {"mjWARN_CONTACTFULL": 1}


def _spin(physics):
    physics.data.qvel[0] = 1e12  # past MuJoCo's limit: its next step gives up


def test_a_run_whose_physics_breaks_ends_with_a_named_fault(tmp_path):
    scenario = parse_scenario(SMALL, "small.toml")
    path = tmp_path / "run.mcap"
    result = run_episode(scenario, 0, observer=_Meddler(LogWriter(path, scenario, 0), 3, _spin))
    assert "the physics became invalid" in result.fault and "mjWARN_BADQVEL" in result.fault
    log = read_log(path)
    assert log.complete and log.summary["fault"] == result.fault and log.ticks == 3


def test_a_deep_penetration_fails_the_run_with_exit_1(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(SocsPhysics, "robot_penetration", lambda self: 0.05)
    path = tmp_path / "tiny.toml"
    path.write_text(tiny("tiny_fault", 0, [(5.6, 2.4)], t_min=1.0, t_max=2.0, q_min=1))
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--no-progress"]) == 1
    assert "fault: a robot penetrated an obstacle or wall by 0.05 m" in capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["fault"].startswith("a robot penetrated") and (out / "run.mcap").exists()


@pytest.mark.parametrize(
    ("summary", "fault"),
    [
        ({"max_penetration_m": MAX_PENETRATION_M, "nonfinite": False}, None),
        ({"max_penetration_m": 2 * MAX_PENETRATION_M, "nonfinite": False}, "penetrated"),
        ({"max_penetration_m": 0.0, "nonfinite": True}, "non-finite"),
    ],
)
def test_physics_fault_names_what_went_wrong(summary, fault):
    found = physics_fault(summary)
    assert found is None if fault is None else fault in found


def test_specs_exist_before_the_first_reset():
    env = socs_mj.load("split_merge")
    observation_spec, action_spec = env.observation_spec(), env.action_spec()
    env.reset()
    observed = control._spec_from_observation(env.task.get_observation(env.physics))
    assert observation_spec == observed and action_spec == env.action_spec()
