"""The MCAP log: round trip, self-containment, schema decoding, crash salvage."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap

import jsonschema
import mujoco
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import Writer
from mcap_protobuf.decoder import DecoderFactory

import socs_mj
from socs_mj.cli import main
from socs_mj.config import load_scenario, parse_scenario
from socs_mj.env.rollout import run_episode
from socs_mj.io.log import (
    FORMAT,
    JSON_TOPICS,
    PROTO_TOPICS,
    LogError,
    LogWriter,
    read_log,
    salvage,
)
from socs_mj.io.log.writer import portable_source

# 8 x 8 m, 4 robots, 5 moving particles, one square obstacle: ~44 simulated seconds with
# temporary goals, a behaviour switch and map updates.
SMALL = """
name = "small_log"
seed = 3
[arena]
size = [8.0, 8.0]
[robots]
count = 4
[depot]
center = [6.5, 1.0]
size = [1.5, 1.0]
[goal]
center = [4.0, 6.5]
radius = 1.0
[particles]
motion = "pso"
[[particles.clusters]]
center = [3.0, 3.0]
count = 5
spread = 0.4
[[obstacles]]
polygon = [[4.5, 3.5], [5.5, 3.5], [5.5, 4.5], [4.5, 4.5]]
[supervisor]
t_min = 25.0
t_max = 50.0
q_min = 1
"""

OVERRIDES = {"flock.cruise_speed": 0.3}


class Recorder:
    """Observer that forwards to a LogWriter and keeps its own copy of each tick."""

    def __init__(self, writer: LogWriter):
        self.writer = writer
        self.robots, self.velocities, self.particles, self.members = [], [], [], []

    def on_tick(self, task, physics):
        self.writer.on_tick(task, physics)
        self.robots.append(physics.robot_qpos.copy())
        self.velocities.append(physics.robot_qvel.copy())
        self.particles.append(physics.particle_qpos.copy())
        self.members.append([int(i) for i in task.controller.state.members])

    def close(self, summary):
        self.writer.close(summary)


@pytest.fixture(scope="module")
def logged(tmp_path_factory):
    """One logged SMALL episode: (path, recorder, run result)."""
    path = tmp_path_factory.mktemp("log") / "run.mcap"
    scenario = parse_scenario(SMALL, "small.toml", OVERRIDES)
    recorder = Recorder(LogWriter(path, scenario, 5, OVERRIDES))
    result = run_episode(scenario, 5, observer=recorder)
    return path, recorder, result


def test_round_trip_keeps_every_tick_exactly(logged):
    path, recorder, result = logged
    log = read_log(path)
    assert log.complete and log.error == ""
    assert log.ticks == len(recorder.robots) > 100
    np.testing.assert_array_equal(log.robot_xy, np.array(recorder.robots))
    np.testing.assert_array_equal(log.robot_vel, np.array(recorder.velocities))
    np.testing.assert_array_equal(log.particle_xy, np.array(recorder.particles))
    assert [f["members"] for f in log.flock] == recorder.members
    assert log.times[0] == 0.0 and np.all(np.diff(log.times) > 0)
    assert log.summary == result.summary


def test_log_is_self_contained(logged):
    path, _, _ = logged
    log = read_log(path)
    assert log.scenario_text == SMALL
    assert log.seed == 5 and log.overrides == OVERRIDES
    assert log.metadata["format"] == FORMAT
    assert log.metadata["package_version"] == socs_mj.__version__
    assert log.metadata["mujoco_version"] == mujoco.__version__
    scenario = log.scenario()
    assert scenario.name == "small_log" and scenario.flock.cruise_speed == 0.3


def test_a_log_names_a_bundled_scenario_by_its_place_in_the_repository(tmp_path):
    """Not by this checkout's absolute path, which names a machine: the golden logs
    held `/work/...`, and re-recording them from another checkout rewrote it. A file
    of the user's own is named as it was given."""
    scenario = load_scenario("paper_fig8")
    LogWriter(tmp_path / "bundled.mcap", scenario, 0).close({})
    assert read_log(tmp_path / "bundled.mcap").metadata["scenario_source"] == (
        "tasks/paper_fig8.toml"
    )
    assert portable_source("my_lab/arena.toml") == "my_lab/arena.toml"


def test_log_records_flock_state_events_and_map(logged):
    path, _, result = logged
    log = read_log(path)
    first = log.flock[0]
    for key in ("centre", "heading", "radius", "slots", "behaviour", "temporary_goal"):
        assert key in first
    for key in ("Q", "D", "D_C", "FD", "C"):
        assert isinstance(first[key], int | float)
    kinds = [event["kind"] for event in log.events]
    assert kinds.count("temporary_goal") == result.summary["temporary_goals"]
    switched = result.summary["exploit_switch_time_s"] is not None
    assert ("behaviour" in kinds) == switched
    cells, cell = log.obstacle_cells()
    assert len(cells) > 0 and cell > 0
    centres = (cells + 0.5) * cell
    near_wall = ((centres < 0.5) | (centres > 7.5)).any(axis=1)
    near_obstacle = ((centres > [4.3, 3.3]) & (centres < [5.7, 4.7])).all(axis=1)
    assert np.all(near_wall | near_obstacle)  # the map only marks what is there
    assert log.topic_counts["/ranges"] == log.ticks


def _decoded(path):
    """(topic, schema, log_time, decoded) of every message, via mcap-protobuf-support."""
    factory, decoders = DecoderFactory(), {}
    with open(path, "rb") as stream:
        for schema, channel, message in make_reader(stream).iter_messages():
            if channel.message_encoding == "protobuf":
                if schema.id not in decoders:
                    decoders[schema.id] = factory.decoder_for("protobuf", schema)
                yield channel.topic, schema, message.log_time, decoders[schema.id](message.data)
            else:
                yield channel.topic, schema, message.log_time, json.loads(message.data)


def test_every_message_decodes_with_its_schema(logged):
    path, _, _ = logged
    seen, validators = set(), {}
    for topic, schema, log_time, body in _decoded(path):
        seen.add(topic)
        if topic in PROTO_TOPICS:
            assert schema.encoding == "protobuf"
            assert schema.name == PROTO_TOPICS[topic].DESCRIPTOR.full_name
            stamps = (
                [e.timestamp for e in body.entities]
                if topic.startswith("/scene")
                else [body.timestamp]
            )
            for stamp in stamps:
                assert stamp.seconds * 10**9 + stamp.nanos == log_time
            frames = (
                [e.frame_id for e in body.entities]
                if topic.startswith("/scene")
                else ([] if topic == "/events" else [body.frame_id])
            )
            assert set(frames) <= {"world"}
        else:
            assert schema.encoding == "jsonschema"
            if schema.id not in validators:
                body_schema = json.loads(schema.data)
                jsonschema.Draft202012Validator.check_schema(body_schema)
                validators[schema.id] = jsonschema.Draft202012Validator(body_schema)
            validators[schema.id].validate(body)
            if "timestamp" in body:
                stamp = body["timestamp"]
                assert stamp["sec"] * 10**9 + stamp["nsec"] == log_time
    assert seen == set(PROTO_TOPICS) | set(JSON_TOPICS)


def test_point_clouds_hold_the_exact_state(logged):
    path, recorder, _ = logged
    clouds = [body for topic, _, _, body in _decoded(path) if topic == "/particles"]
    assert len(clouds) == len(recorder.particles) > 0  # one per tick, none missing
    for body, particles in zip(clouds, recorder.particles, strict=True):
        assert [f.name for f in body.fields] == ["x", "y"] and body.point_stride == 16
        np.testing.assert_array_equal(
            np.frombuffer(body.data, np.float64).reshape(-1, 2), particles
        )


def test_truncated_log_is_salvaged_up_to_its_last_flush(logged, tmp_path):
    path, recorder, _ = logged
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.6)])
    log = read_log(cut)
    assert not log.complete and log.error
    assert 0 < log.ticks < len(recorder.robots)
    np.testing.assert_array_equal(log.robot_xy, np.array(recorder.robots[: log.ticks]))
    assert log.summary is None
    fixed = tmp_path / "fixed.mcap"
    assert salvage(cut, fixed) > 0
    with open(fixed, "rb") as stream:
        assert make_reader(stream).get_summary() is not None  # indexed again
    again = read_log(fixed)
    assert again.complete and again.ticks == log.ticks


KILLED_RUN = textwrap.dedent(
    """
    import os, signal, sys
    from socs_mj.io.log import LogWriter
    from socs_mj.env.rollout import run_episode
    from socs_mj.config import load_scenario

    scenario = load_scenario("paper_fig8")
    writer = LogWriter(sys.argv[1], scenario, 0)

    class KillAfter60s:
        def on_tick(self, task, physics):
            writer.on_tick(task, physics)
            if physics.time() >= 60.0:
                os.kill(os.getpid(), signal.SIGKILL)

        def close(self, summary):
            writer.close(summary)

    run_episode(scenario, 0, observer=KillAfter60s())
    """
)


def test_sigkilled_run_keeps_its_first_55_seconds(tmp_path, capsys):
    path = tmp_path / "run.mcap"
    env = dict(os.environ, MUJOCO_GL="disable")
    done = subprocess.run(
        [sys.executable, "-c", KILLED_RUN, str(path)], env=env, timeout=300, capture_output=True
    )
    assert done.returncode == -signal.SIGKILL, done.stderr.decode()[-2000:]
    log = read_log(path)
    assert not log.complete
    assert log.times[-1] >= 55.0
    assert main(["replay", str(path), "--json"]) == 0
    captured = capsys.readouterr()
    assert "cut short" in captured.err and "salvaged" in captured.err
    summary = json.loads(captured.out)
    assert summary["finish_time_s"] >= 55.0
    repaired = tmp_path / "repaired.mcap"
    assert main(["replay", str(path), "--repair", str(repaired), "--json"]) == 0
    assert read_log(repaired).complete and read_log(repaired).ticks == log.ticks
    capsys.readouterr()
    assert main(["replay", str(repaired), "--json"]) == 0
    assert "cut short" not in capsys.readouterr().err


def test_not_mcap_and_foreign_mcap_are_refused_in_one_line(tmp_path, capsys):
    text = tmp_path / "notes.mcap"
    text.write_text("hello, not an mcap file\n")
    assert main(["replay", str(text)]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "not an MCAP" in err
    foreign = tmp_path / "foreign.mcap"
    with open(foreign, "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="ros2", library="other")
        writer.finish()
    assert main(["replay", str(foreign)]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "not a socs_mj log" in err
    assert main(["replay", str(tmp_path / "missing.mcap")]) == 2
    assert len(capsys.readouterr().err.splitlines()) == 1
    with pytest.raises(LogError):
        read_log(foreign)
