"""`socs run --live`: a WebSocket client on the Foxglove protocol sees the run's
topics with the log's schemas, and receives scene and point-cloud messages."""

from __future__ import annotations

import importlib
import json
import socket
import struct
import threading
import time

import pytest
from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from socs_mj.cli import main
from socs_mj.config import load_scenario
from socs_mj.env.rollout import run_episode
from socs_mj.io.live import LiveView
from socs_mj.io.log import LogWriter, read_log
from socs_mj.io.log.schema import JSON_TOPICS, PROTO_TOPICS

SUBPROTOCOL = "foxglove.sdk.v1"
SHORT = {"supervisor.t_max": 4.0, "supervisor.t_min": 2.0}  # 40 ticks
TOPICS = set(PROTO_TOPICS) | set(JSON_TOPICS)


def advertised(ws) -> dict[str, dict]:
    """The channels the server advertises (one message per channel), by topic."""
    channels = {}
    while set(channels) != TOPICS:
        message = json.loads(ws.recv(timeout=10))
        if message["op"] == "advertise":
            channels.update({c["topic"]: c for c in message["channels"]})
    return channels


def received(ws, ids: dict[int, str], silence_s: float = 1.0) -> dict[str, list[bytes]]:
    """Message payloads by topic until the server falls silent or closes."""
    payloads: dict[str, list[bytes]] = {}
    try:
        while True:
            message = ws.recv(timeout=silence_s)
            if isinstance(message, bytes) and message[0] == 1:  # message data
                (subscription,) = struct.unpack_from("<I", message, 1)
                payloads.setdefault(ids[subscription], []).append(message[13:])
    except (TimeoutError, ConnectionClosed):
        return payloads


def test_a_client_receives_the_logs_topics_live(tmp_path):
    scenario = load_scenario("paper_fig8", SHORT)
    live = LiveView(port=0)  # any free port
    try:
        with connect(f"ws://127.0.0.1:{live.port}", subprotocols=[SUBPROTOCOL]) as ws:
            writer = LogWriter(tmp_path / "run.mcap", scenario, 0, mirror=live)
            channels = advertised(ws)
            subscriptions = [
                {"id": i, "channelId": c["id"]} for i, c in enumerate(channels.values())
            ]
            ws.send(json.dumps({"op": "subscribe", "subscriptions": subscriptions}))
            threading.Event().wait(0.3)  # the server takes the subscription
            run_episode(scenario, 0, observer=writer)
            payloads = received(ws, dict(enumerate(channels)))
    finally:
        live.close()
    assert channels["/scene/static"]["schemaName"] == "foxglove.SceneUpdate"
    assert channels["/particles"]["schemaName"] == "foxglove.PointCloud"
    assert channels["/flock"]["encoding"] == "json"
    log = read_log(tmp_path / "run.mcap")
    assert len(payloads["/robots"]) == log.ticks == 41
    scene = SceneUpdate.FromString(payloads["/scene/static"][0])
    assert scene.entities  # arena, obstacles, depot and goal
    particles = PointCloud.FromString(payloads["/particles"][-1])
    assert len(particles.data) == particles.point_stride * scenario.particles_total
    assert SceneUpdate.FromString(payloads["/scene/flock"][-1]).entities


def test_live_needs_the_log_and_a_free_port(tmp_path, capsys):
    assert main(["run", "--live", "--no-log", "--out", str(tmp_path / "a")]) == 2
    assert "cannot go with --no-log" in capsys.readouterr().err
    busy = LiveView(port=0)
    try:
        argv = ["run", "--live", "--port", str(busy.port), "--out", str(tmp_path / "b")]
        assert main(argv) == 2
        err = capsys.readouterr().err.splitlines()
        assert len(err) == 1 and err[0].startswith(f"socs run: --port: cannot serve on {busy.port}")
        assert not (tmp_path / "b").exists()
    finally:
        busy.close()


@pytest.mark.parametrize("topic", ["/scene/static"])
def test_a_late_subscriber_still_gets_the_static_scene(tmp_path, topic):
    scenario = load_scenario("paper_fig8", SHORT)
    live = LiveView(port=0)
    try:
        writer = LogWriter(tmp_path / "run.mcap", scenario, 0, mirror=live)
        run_episode(scenario, 0, observer=writer)  # no one listening
        with connect(f"ws://127.0.0.1:{live.port}", subprotocols=[SUBPROTOCOL]) as ws:
            channel = advertised(ws)[topic]
            ws.send(
                json.dumps(
                    {"op": "subscribe", "subscriptions": [{"id": 0, "channelId": channel["id"]}]}
                )
            )
            payloads = received(ws, {0: topic})
    finally:
        live.close()
    assert len(payloads[topic]) == 1 and SceneUpdate.FromString(payloads[topic][0]).entities


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


WAITING = """
import threading
import numpy as np

GO = threading.Event()

def waiting(env):
    def act(step):
        GO.wait(60)  # until the test's client has subscribed
        return np.array([0, 0])
    return act
"""


def test_socs_run_live_streams_while_it_runs(tmp_path, monkeypatch):
    name = f"live_policy_{tmp_path.name}"
    (tmp_path / f"{name}.py").write_text(WAITING)
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    gate = importlib.import_module(name).GO  # the module the run's policy comes from
    port = free_port()
    argv = ["run", "--live", "--port", str(port), "--out", str(tmp_path / "run"), "--no-progress"]
    argv += ["--set", "supervisor.t_max=4", "--set", "supervisor.t_min=2"]
    argv += ["--control", "supervisor", "--policy", f"{name}:waiting"]
    codes = []
    run = threading.Thread(target=lambda: codes.append(main(argv)))
    run.start()
    try:
        with _connect_soon(port) as ws:
            channels = advertised(ws)
            wanted = ["/particles", "/scene/flock", "/scene/static"]
            subscriptions = [
                {"id": i, "channelId": channels[t]["id"]} for i, t in enumerate(wanted)
            ]
            ws.send(json.dumps({"op": "subscribe", "subscriptions": subscriptions}))
            threading.Event().wait(0.3)  # the server takes the subscription
            gate.set()
            payloads = received(ws, dict(enumerate(wanted)), silence_s=30)  # until it closes
    finally:
        gate.set()
        run.join()
    assert codes == [0]
    assert len(payloads["/particles"]) == read_log(tmp_path / "run" / "run.mcap").ticks == 41
    assert PointCloud.FromString(payloads["/particles"][-1]).point_stride == 16
    assert SceneUpdate.FromString(payloads["/scene/flock"][-1]).entities
    assert SceneUpdate.FromString(payloads["/scene/static"][0]).entities  # latched


def _connect_soon(port: int, patience_s: float = 20.0):
    """A client connection as soon as the run's server is up."""
    deadline = time.monotonic() + patience_s
    while True:
        try:
            return connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL])
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.02)
